/* Replies: JSON bodies and errors with stable codes, the common headers,
 * request headers and query arguments, times and URL unescaping. */
#include <config.h>

#include <arpa/inet.h>
#include <netinet/in.h>

#include "server/http/http_int.h"

#include "core/utf8.h"

#include <errno.h>
#include <math.h>
#include <netdb.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/uio.h>
#include <time.h>
#include <unistd.h>


/* ---- small helpers ------------------------------------------------------ */

void
lbd_peer(lbd_request *r, char *buf, size_t cap)
{
	const union MHD_ConnectionInfo *ci =
		MHD_get_connection_info(r->conn, MHD_CONNECTION_INFO_CLIENT_ADDRESS);
	const struct sockaddr *sa = ci != NULL ? ci->client_addr : NULL;

	if (cap == 0)
		return;
	buf[0] = '\0';
	if (sa == NULL)
		return;
	if (sa->sa_family == AF_INET)
		inet_ntop(AF_INET, &((const struct sockaddr_in *)(const void *)sa)->sin_addr,
			  buf, (socklen_t)cap);
	else if (sa->sa_family == AF_INET6)
		inet_ntop(AF_INET6, &((const struct sockaddr_in6 *)(const void *)sa)->sin6_addr,
			  buf, (socklen_t)cap);
}

const char *
lbd_header(lbd_request *r, const char *name)
{
	return MHD_lookup_connection_value(r->conn, MHD_HEADER_KIND, name);
}

const char *
lbd_query(lbd_request *r, const char *name)
{
	return MHD_lookup_connection_value(r->conn, MHD_GET_ARGUMENT_KIND, name);
}

static int
hexval(char c)
{
	if (c >= '0' && c <= '9')
		return c - '0';
	if (c >= 'a' && c <= 'f')
		return c - 'a' + 10;
	if (c >= 'A' && c <= 'F')
		return c - 'A' + 10;
	return -1;
}

/* Decode %HH escapes of the path and query, except %00: a decoded path
 * never holds a NUL byte, so nothing downstream can be cut short by one. */
size_t
lbd_http_unescape(void *cls, struct MHD_Connection *c, char *s)
{
	char *w = s;
	const char *p = s;
	int hi, lo;

	(void)cls;
	(void)c;
	while (*p != '\0') {
		if (p[0] == '%' && (hi = hexval(p[1])) >= 0 &&
		    (lo = hexval(p[2])) >= 0 && (hi | lo) != 0) {
			*w++ = (char)(hi << 4 | lo);
			p += 3;
		} else {
			*w++ = *p++;
		}
	}
	*w = '\0';
	return (size_t)(w - s);
}


/* ---- replies ------------------------------------------------------------ */

enum MHD_Result
lbd_reply(lbd_request *r, unsigned status, struct MHD_Response *resp)
{
	enum MHD_Result ret;
	const char *ct;

	if (resp == NULL)
		return MHD_NO;
	if (MHD_get_response_header(resp, "X-Content-Type-Options") == NULL)
		MHD_add_response_header(resp, "X-Content-Type-Options", "nosniff");
	if (MHD_get_response_header(resp, MHD_HTTP_HEADER_SERVER) == NULL)
		MHD_add_response_header(resp, MHD_HTTP_HEADER_SERVER,
					r->http->cfg->server_tokens ?
					"litblitd/" PACKAGE_VERSION : "litblitd");
	ct = MHD_get_response_header(resp, MHD_HTTP_HEADER_CONTENT_TYPE);
	if (MHD_get_response_header(resp, MHD_HTTP_HEADER_CACHE_CONTROL) == NULL &&
	    (ct == NULL || strncmp(ct, "application/json", 16) == 0 ||
	     status >= 400))
		MHD_add_response_header(resp, MHD_HTTP_HEADER_CACHE_CONTROL,
					"no-store");
	if (r->cors_origin != NULL &&
	    MHD_get_response_header(resp, "Access-Control-Allow-Origin") == NULL) {
		MHD_add_response_header(resp, "Access-Control-Allow-Origin",
					r->cors_origin);
		MHD_add_response_header(resp, "Access-Control-Expose-Headers",
					"Location, ETag, Retry-After, Content-Disposition");
		MHD_add_response_header(resp, "Vary", "Origin");
	}
	ret = MHD_queue_response(r->conn, status, resp);
	MHD_destroy_response(resp);
	if (ret == MHD_YES)
		r->status = status;
	return ret;
}

static const char oom_body[] =
	"{\"error\":{\"code\":\"out_of_memory\",\"message\":\"out of memory\"}}";

/* A response carrying `doc` (stolen) as compact JSON; out of memory, a
 * static error body and *status 503 instead. NULL only when MHD itself
 * cannot allocate. */
struct MHD_Response *
lbd_http_json_response(json_t *doc, unsigned *status)
{
	struct MHD_Response *resp;
	char *text = doc != NULL ? json_dumps(doc, JSON_COMPACT) : NULL;

	json_decref(doc);
	if (text == NULL) {
		resp = MHD_create_response_from_buffer(sizeof oom_body - 1,
						       (void *)oom_body,
						       MHD_RESPMEM_PERSISTENT);
		*status = MHD_HTTP_SERVICE_UNAVAILABLE;
	} else {
		resp = MHD_create_response_from_buffer(strlen(text), text,
						       MHD_RESPMEM_MUST_FREE);
		if (resp == NULL)
			free(text);
	}
	if (resp != NULL &&
	    MHD_add_response_header(resp, MHD_HTTP_HEADER_CONTENT_TYPE,
				    "application/json") != MHD_YES) {
		MHD_destroy_response(resp);
		resp = NULL;
	}
	return resp;
}

enum MHD_Result
lbd_reply_json(lbd_request *r, unsigned status, json_t *doc)
{
	struct MHD_Response *resp = lbd_http_json_response(doc, &status);

	if (resp == NULL)
		return MHD_NO;
	if (status == ST_TOO_MANY || status == MHD_HTTP_SERVICE_UNAVAILABLE ||
	    status == ST_INSUFFICIENT_STORAGE)
		MHD_add_response_header(resp, MHD_HTTP_HEADER_RETRY_AFTER, "10");
	return lbd_reply(r, status, resp);
}

void
lbd_http_utf8_clean(const char *in, char *out, size_t cap)
{
	lb_utf8_clean(out, cap, in, strlen(in));
}

/* {"error":{"code","message","field" when given}}, NULL out of memory.
 * The message and the field may carry bytes a client sent: they are made
 * valid UTF-8 first, which JSON needs. */
json_t *
lbd_http_error_doc(const char *code, const char *field, const char *msg)
{
	char m[LB_ERROR_MSG_MAX * 2 + 256], f[LB_ERROR_FIELD_MAX * 4];
	json_t *e;

	lbd_http_utf8_clean(msg, m, sizeof m);
	e = json_pack("{s:s,s:s}", "code", code, "message", m);
	if (e != NULL && field != NULL && field[0] != '\0') {
		lbd_http_utf8_clean(field, f, sizeof f);
		json_object_set_new(e, "field", json_string(f));
	}
	return e != NULL ? json_pack("{s:o}", "error", e) : NULL;
}

/* libmicrohttpd 0.9.75 queues no response while a request body is still
 * coming (MHD_queue_response fails until the body has ended), and ending
 * the request without one makes it close the connection silently. So an
 * answer that cannot wait for the body's end is written here, on the
 * socket MHD reads from, with the headers lbd_reply gives every answer:
 * MHD writes nothing on it before the body has ended, and the caller's
 * MHD_NO makes it close the connection without writing (lingering: the
 * caller has marked it). The answer is short and the send buffer empty
 * (MHD sends nothing while it reads a request), so it goes in one
 * non-blocking send. */
int
lbd_http_answer_now(lbd_request *r, unsigned status, const char *code,
		    const char *msg)
{
	const union MHD_ConnectionInfo *ci =
		MHD_get_connection_info(r->conn, MHD_CONNECTION_INFO_CONNECTION_FD);
	const char *reason = MHD_get_reason_phrase_for(status);
	char head[1024], cors[512] = "";
	char *text;
	json_t *doc = lbd_http_error_doc(code, NULL, msg);
	size_t tlen;
	int n, rc = -1;

	text = doc != NULL ? json_dumps(doc, JSON_COMPACT) : NULL;
	json_decref(doc);
	if (ci == NULL || text == NULL) {
		free(text);
		return -1;
	}
	tlen = strlen(text);
	if (r->cors_origin != NULL) {
		n = snprintf(cors, sizeof cors,
			     "Access-Control-Allow-Origin: %s\r\n"
			     "Access-Control-Expose-Headers: Location, ETag, Retry-After, Content-Disposition\r\n"
			     "Vary: Origin\r\n", r->cors_origin);
		if (n < 0 || n >= (int)sizeof cors)
			cors[0] = '\0';
	}
	n = snprintf(head, sizeof head,
		     "HTTP/1.1 %u %s\r\n"
		     "Connection: close\r\n"
		     "Content-Type: application/json\r\n"
		     "Content-Length: %zu\r\n"
		     "Cache-Control: no-store\r\n"
		     "X-Content-Type-Options: nosniff\r\n"
		     "Server: %s\r\n"
		     "%s\r\n",
		     status, reason != NULL && reason[0] != '\0' ? reason : "Error",
		     tlen,
		     r->http->cfg->server_tokens ? "litblitd/" PACKAGE_VERSION
						 : "litblitd",
		     cors);
	if (n > 0 && n < (int)sizeof head) {
		struct iovec iov[2] = { { head, (size_t)n }, { text, tlen } };
		struct msghdr mh;
		ssize_t sent;

		memset(&mh, 0, sizeof mh);
		mh.msg_iov = iov;
		mh.msg_iovlen = 2;
		do
			sent = sendmsg(ci->connect_fd, &mh,
				       MSG_NOSIGNAL | MSG_DONTWAIT);
		while (sent < 0 && errno == EINTR);
		if (sent == (ssize_t)((size_t)n + tlen)) {
			rc = 0;
			r->status = status;
			r->answered_now = 1;
		}
	}
	free(text);
	return rc;
}

static enum MHD_Result
reply_verror(lbd_request *r, unsigned status, const char *const *hdrs,
	     const char *code, const char *field, const char *fmt, va_list ap)
	__attribute__((format(printf, 6, 0)));

static enum MHD_Result
reply_verror(lbd_request *r, unsigned status, const char *const *hdrs,
	     const char *code, const char *field, const char *fmt, va_list ap)
{
	char msg[LB_ERROR_MSG_MAX + 128];

	if (vsnprintf(msg, sizeof msg, fmt, ap) < 0)
		msg[0] = '\0';
	if (hdrs == NULL)	/* the default Retry-After of a 429, 503, 507 */
		return lbd_reply_json(r, status,
				      lbd_http_error_doc(code, field, msg));
	return lbd_reply_json_hdrs(r, status,
				   lbd_http_error_doc(code, field, msg), hdrs);
}

enum MHD_Result
lbd_reply_error(lbd_request *r, unsigned status, const char *code,
		const char *field, const char *fmt, ...)
{
	va_list ap;
	enum MHD_Result ret;

	va_start(ap, fmt);
	ret = reply_verror(r, status, NULL, code, field, fmt, ap);
	va_end(ap);
	return ret;
}

enum MHD_Result
lbd_reply_error_hdrs(lbd_request *r, unsigned status,
		     const char *const *hdrs, const char *code,
		     const char *field, const char *fmt, ...)
{
	va_list ap;
	enum MHD_Result ret;

	va_start(ap, fmt);
	ret = reply_verror(r, status, hdrs, code, field, fmt, ap);
	va_end(ap);
	return ret;
}

/* The stable error code of a status when the lb_error code says nothing
 * more specific. */
const char *
lbd_http_status_name(unsigned status)
{
	switch (status) {
	case 400: return "bad_request";
	case 401: return "unauthorized";
	case 403: return "forbidden";
	case 404: return "not_found";
	case 405: return "method_not_allowed";
	case 409: return "conflict";
	case 413: return "too_large";
	case 415: return "unsupported_media_type";
	case 422: return "invalid_job";
	case 429: return "queue_full";
	case 503: return "unavailable";
	case 507: return "insufficient_storage";
	default: return status >= 500 ? "internal" : "bad_request";
	}
}

enum MHD_Result
lbd_reply_json_hdrs(lbd_request *r, unsigned status, json_t *doc,
			const char *const *hdrs)
{
	struct MHD_Response *resp;
	char *text;
	size_t n;

	if (doc == NULL)
		return lbd_reply_error(r, MHD_HTTP_SERVICE_UNAVAILABLE,
				       "out_of_memory", NULL,
				       "out of memory building the reply");
	text = json_dumps(doc, JSON_COMPACT);
	json_decref(doc);
	if (text == NULL)
		return lbd_reply_error(r, MHD_HTTP_SERVICE_UNAVAILABLE,
				       "out_of_memory", NULL,
				       "out of memory building the reply");
	n = strlen(text);
	/* json_dumps allocates with malloc (jansson's default allocator),
	 * which is what MHD_RESPMEM_MUST_FREE requires. */
	resp = MHD_create_response_from_buffer(n, text, MHD_RESPMEM_MUST_FREE);
	if (resp == NULL) {
		free(text);
		return MHD_NO;
	}
	if (MHD_add_response_header(resp, MHD_HTTP_HEADER_CONTENT_TYPE,
				    "application/json") != MHD_YES) {
		MHD_destroy_response(resp);
		return MHD_NO;
	}
	return lbd_http_reply_hdrs(r, status, resp, hdrs);
}

enum MHD_Result
lbd_http_reply_hdrs(lbd_request *r, unsigned status, struct MHD_Response *resp,
		    const char *const *hdrs)
{
	for (; hdrs != NULL && hdrs[0] != NULL; hdrs += 2)
		if (MHD_add_response_header(resp, hdrs[0], hdrs[1]) != MHD_YES) {
			MHD_destroy_response(resp);
			return MHD_NO;
		}
	return lbd_reply(r, status, resp);
}

int
lbd_content_type_is(lbd_request *r, const char *type)
{
	const char *ct = lbd_header(r, MHD_HTTP_HEADER_CONTENT_TYPE);
	size_t n = strlen(type), end;

	if (ct == NULL)
		return 0;
	while (*ct == ' ' || *ct == '\t')
		ct++;
	if (strncasecmp(ct, type, n) != 0)
		return 0;
	end = n;
	while (ct[end] == ' ' || ct[end] == '\t')
		end++;
	return ct[end] == '\0' || ct[end] == ';';
}
