/* fuzz_http: bytes as everything a client sends on one connection (request
 * line, headers, body; several requests when it pipelines) to the real
 * daemon: MHD's parser, then litblitd's access and completion callbacks,
 * body reading, routing, auth and every handler. The marks @JOB@,
 * @EXEMPLAR@ and @NORMAL@ name a rendered job and its assets (see
 * fuzz_daemon.h); the token is FZ_TOKEN. Aborts on a reply that is not
 * HTTP, on a 500 and on a connection left hanging (fz_daemon_send). */
#include <config.h>

#include "fuzz.h"
#include "fuzz_daemon.h"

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
	fz_reply r;

	fz_daemon_exchange(data, size, &r);
	return 0;
}
