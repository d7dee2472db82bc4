/* Replies with files: conditional requests by entity tag (If-None-Match,
 * RFC 9110) and files streamed from an open descriptor. */
#include <config.h>

#include "server/http/http_int.h"

#include <string.h>
#include <unistd.h>

/* 1 if an If-None-Match value (a list of entity tags, or "*") names
 * `etag`; weak tags compare by their opaque part, as RFC 9110 asks of
 * If-None-Match. */
int
lbd_etag_match(const char *inm, const char *etag)
{
	size_t n = strlen(etag);
	const char *p = inm;

	while (*p != '\0') {
		const char *start, *end;

		while (*p == ' ' || *p == '\t' || *p == ',')
			p++;
		if (*p == '\0')
			break;
		if (*p == '*')
			return 1;
		if (p[0] == 'W' && p[1] == '/')
			p += 2;
		start = p;
		if (*p == '"') {
			p++;
			while (*p != '\0' && *p != '"')
				p++;
			if (*p == '"')
				p++;
		} else {
			while (*p != '\0' && *p != ',')
				p++;
		}
		end = p;
		while (end > start && (end[-1] == ' ' || end[-1] == '\t'))
			end--;
		if ((size_t)(end - start) == n && memcmp(start, etag, n) == 0)
			return 1;
		while (*p != '\0' && *p != ',')
			p++;
	}
	return 0;
}

static int
add_cache_headers(struct MHD_Response *resp, const char *etag,
		  const char *cache_control)
{
	return MHD_add_response_header(resp, MHD_HTTP_HEADER_ETAG,
				       etag) == MHD_YES &&
	       MHD_add_response_header(resp, MHD_HTTP_HEADER_CACHE_CONTROL,
				       cache_control) == MHD_YES;
}

enum MHD_Result
lbd_reply_file(lbd_request *r, int fd, uint64_t size, const char *content_type,
	       const char *etag, const char *cache_control,
	       const char *const *hdrs)
{
	struct MHD_Response *resp;
	const char *inm = lbd_header(r, MHD_HTTP_HEADER_IF_NONE_MATCH);
	unsigned status = MHD_HTTP_OK;

	if (inm != NULL && lbd_etag_match(inm, etag)) {
		close(fd);
		resp = MHD_create_response_from_buffer(0, NULL,
						       MHD_RESPMEM_PERSISTENT);
		status = MHD_HTTP_NOT_MODIFIED;
	} else {
		/* MHD owns fd from here: it is closed when the response is
		 * destroyed (after the last byte, or when the client goes
		 * away) */
		resp = MHD_create_response_from_fd(size, fd);
		if (resp == NULL)
			close(fd);
		else if (MHD_add_response_header(resp, MHD_HTTP_HEADER_CONTENT_TYPE,
						 content_type) != MHD_YES) {
			MHD_destroy_response(resp);
			return MHD_NO;
		}
	}
	if (resp == NULL)
		return MHD_NO;
	if (!add_cache_headers(resp, etag, cache_control)) {
		MHD_destroy_response(resp);
		return MHD_NO;
	}
	return lbd_http_reply_hdrs(r, status, resp, hdrs);
}
