/* Replies with files: conditional requests by entity tag (If-None-Match,
 * RFC 9110), byte ranges (Range, If-Range: one range a request, as a
 * video player seeks) and files streamed from an open descriptor. */
#include <config.h>

#include "server/http/http_int.h"

#include <inttypes.h>
#include <stdio.h>
#include <string.h>
#include <strings.h>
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

/* A decimal number of at most 18 digits at *p (advanced past it): 0, or
 * -1 when there is none. */
static int
parse_pos(const char **p, uint64_t *out)
{
	uint64_t v = 0;
	int digits = 0;

	while (**p >= '0' && **p <= '9') {
		if (++digits > 18)
			return -1;
		v = v * 10 + (uint64_t)(**p - '0');
		(*p)++;
	}
	*out = v;
	return digits > 0 ? 0 : -1;
}

/* A Range value of one byte range of a `size`-byte file (RFC 9110
 * 14.1.2): "bytes=A-B", "bytes=A-" or "bytes=-N". 1 with [*first,
 * *last] (B and N clipped to the file), 0 when it is to be ignored (not
 * bytes, several ranges, malformed: the whole file is sent), -1 when no
 * byte of it is in the file (416). */
static int
parse_range(const char *v, uint64_t size, uint64_t *first, uint64_t *last)
{
	const char *p = v;
	uint64_t a, b;

	while (*p == ' ' || *p == '\t')
		p++;
	if (strncasecmp(p, "bytes=", 6) != 0)
		return 0;
	p += 6;
	while (*p == ' ' || *p == '\t')
		p++;
	if (strchr(p, ',') != NULL)
		return 0;
	if (*p == '-') {	/* the last N bytes */
		p++;
		if (parse_pos(&p, &b) < 0)
			return 0;
		while (*p == ' ' || *p == '\t')
			p++;
		if (*p != '\0')
			return 0;
		if (b == 0 || size == 0)
			return -1;
		*first = b >= size ? 0 : size - b;
		*last = size - 1;
		return 1;
	}
	if (parse_pos(&p, &a) < 0 || *p++ != '-')
		return 0;
	b = UINT64_MAX;
	if (*p >= '0' && *p <= '9' && parse_pos(&p, &b) < 0)
		return 0;
	while (*p == ' ' || *p == '\t')
		p++;
	if (*p != '\0' || b < a)
		return 0;
	if (a >= size)
		return -1;
	*first = a;
	*last = b >= size ? size - 1 : b;
	return 1;
}

/* 416 with the file's length, as RFC 9110 asks, and the API's error. */
static enum MHD_Result
reply_unsatisfiable(lbd_request *r, uint64_t size, const char *range)
{
	char cr[48], msg[160];
	const char *hdrs[] = { MHD_HTTP_HEADER_CONTENT_RANGE, cr,
			       MHD_HTTP_HEADER_ACCEPT_RANGES, "bytes", NULL };

	snprintf(cr, sizeof cr, "bytes */%" PRIu64, size);
	snprintf(msg, sizeof msg,
		 "Range \"%.60s\": no byte of it is in the file (%" PRIu64 " bytes)",
		 range, size);
	return lbd_reply_json_hdrs(r, MHD_HTTP_RANGE_NOT_SATISFIABLE,
				   lbd_http_error_doc("range_not_satisfiable",
						      NULL, msg), hdrs);
}

enum MHD_Result
lbd_reply_file(lbd_request *r, int fd, uint64_t size, const char *content_type,
	       const char *etag, const char *cache_control,
	       const char *const *hdrs)
{
	struct MHD_Response *resp;
	const char *inm = lbd_header(r, MHD_HTTP_HEADER_IF_NONE_MATCH);
	const char *range = lbd_header(r, MHD_HTTP_HEADER_RANGE);
	const char *if_range = lbd_header(r, MHD_HTTP_HEADER_IF_RANGE);
	unsigned status = MHD_HTTP_OK;
	uint64_t first = 0, last = size > 0 ? size - 1 : 0;
	char cr[80];
	int partial = 0;

	/* If-Range: the range only of the representation the client has
	 * (an entity tag, compared strongly; a date is never ours) */
	if (range != NULL && (if_range == NULL || strcmp(if_range, etag) == 0))
		partial = parse_range(range, size, &first, &last);
	if (inm != NULL && lbd_etag_match(inm, etag)) {
		close(fd);
		resp = MHD_create_response_from_buffer(0, NULL,
						       MHD_RESPMEM_PERSISTENT);
		status = MHD_HTTP_NOT_MODIFIED;
	} else if (partial < 0) {
		close(fd);
		return reply_unsatisfiable(r, size, range);
	} else {
		/* MHD owns fd from here: it is closed when the response is
		 * destroyed (after the last byte, or when the client goes
		 * away) */
		if (partial > 0) {
			resp = MHD_create_response_from_fd_at_offset64(
				last - first + 1, fd, first);
			status = MHD_HTTP_PARTIAL_CONTENT;
			snprintf(cr, sizeof cr,
				 "bytes %" PRIu64 "-%" PRIu64 "/%" PRIu64,
				 first, last, size);
		} else {
			resp = MHD_create_response_from_fd(size, fd);
		}
		if (resp == NULL)
			close(fd);
		else if (MHD_add_response_header(resp, MHD_HTTP_HEADER_CONTENT_TYPE,
						 content_type) != MHD_YES ||
			 (partial > 0 &&
			  MHD_add_response_header(resp, MHD_HTTP_HEADER_CONTENT_RANGE,
						  cr) != MHD_YES)) {
			MHD_destroy_response(resp);
			return MHD_NO;
		}
	}
	if (resp == NULL)
		return MHD_NO;
	if (!add_cache_headers(resp, etag, cache_control) ||
	    MHD_add_response_header(resp, MHD_HTTP_HEADER_ACCEPT_RANGES,
				    "bytes") != MHD_YES) {
		MHD_destroy_response(resp);
		return MHD_NO;
	}
	return lbd_http_reply_hdrs(r, status, resp, hdrs);
}
