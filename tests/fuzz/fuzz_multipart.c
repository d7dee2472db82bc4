/* fuzz_multipart: bytes as the multipart/form-data body of a job
 * submission, POST /api/v1/jobs with the token and a Content-Length, sent
 * to the real daemon: libmicrohttpd's post processor on a real connection,
 * litblitd's part collection (http_body.c), then the submission of the
 * parts (api_jobs.c: the job part, exemplar and normal uploads, asset
 * storage, validation, the scheduler). The boundary is "lbfuzz" unless
 * the input starts with a line "boundary=...\n" (or "\r\n"): then that line
 * is the Content-Type's parameter, as written, and the body follows it.
 * The marks of fuzz_daemon.h are expanded in the body. */
#include <config.h>

#include "fuzz.h"
#include "fuzz_daemon.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define DEFAULT_PARAM "boundary=lbfuzz"
#define PARAM_MAX 200

int
LLVMFuzzerInitialize(int *argc, char ***argv)
{
	(void)argc;
	(void)argv;
	fz_daemon_start();
	return 0;
}

int
LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	char param[PARAM_MAX + 1] = DEFAULT_PARAM, head[512];
	const uint8_t *body = data;
	size_t blen = size, hlen;
	unsigned char *req, *xbody;
	size_t xlen;
	fz_reply r;
	int n;

	if (size > 9 && memcmp(data, "boundary=", 9) == 0) {
		const uint8_t *nl = memchr(data, '\n', size < PARAM_MAX ? size :
					   PARAM_MAX);

		if (nl != NULL) {
			size_t pl = (size_t)(nl - data);

			body = nl + 1;
			blen = size - pl - 1;
			if (pl > 0 && data[pl - 1] == '\r')
				pl--;
			/* a header value holds no NUL, CR or LF */
			for (size_t i = 0; i < pl; i++)
				if (data[i] == '\0' || data[i] == '\r')
					return 0;
			memcpy(param, data, pl);
			param[pl] = '\0';
		}
	}
	xbody = fz_daemon_expand(body, blen, &xlen);
	n = snprintf(head, sizeof head,
		     "POST /api/v1/jobs HTTP/1.1\r\n"
		     "Host: 127.0.0.1\r\n"
		     "Authorization: Bearer " FZ_TOKEN "\r\n"
		     "Content-Type: multipart/form-data; %s\r\n"
		     "Content-Length: %zu\r\n"
		     "\r\n", param, xlen);
	hlen = n > 0 && (size_t)n < sizeof head ? (size_t)n : 0;
	req = hlen > 0 ? malloc(hlen + xlen + 1) : NULL;
	if (req != NULL) {
		memcpy(req, head, hlen);
		memcpy(req + hlen, xbody, xlen);
		fz_daemon_send(req, hlen + xlen, &r);
	}
	free(req);
	free(xbody);
	return 0;
}
