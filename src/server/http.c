/* The HTTP layer of litblitd over libmicrohttpd: the daemon, routing
 * through the static table, capped request bodies (raw or multipart),
 * the access log, and the reply helpers every handler uses. */
#include <config.h>

#include "server/http.h"

#include <errno.h>
#include <math.h>
#include <netdb.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "server/api.h"
#include "server/auth.h"

#define NONE_BODY_MAX (64 * 1024)	/* ignored body of a bodiless route */
#define DISCARD_MAX ((uint64_t)16 << 20) /* read past a limit, then close */
#define PP_BUFFER 65536
#define STOP_DRAIN_MS 1000	/* lbd_http_stop waits this long at most */
#define ADMIT_LATER 1		/* body_error: answer 404/405/401 after the body */

/* status numbers whose MHD names changed between releases */
#define ST_TOO_LARGE 413u
#define ST_UNPROCESSABLE 422u
#define ST_TOO_MANY 429u

/* ---- log ---------------------------------------------------------------- */

/* 1 when stderr is systemd's journal, which stamps every line itself */
static int
stderr_is_journal(void)
{
	static int cached = -1;
	const char *js;
	unsigned long long dev, ino;
	struct stat st;
	int v = 0;

	if (__atomic_load_n(&cached, __ATOMIC_RELAXED) >= 0)
		return cached;
	js = getenv("JOURNAL_STREAM");
	if (js != NULL && sscanf(js, "%llu:%llu", &dev, &ino) == 2 &&
	    fstat(STDERR_FILENO, &st) == 0 &&
	    (unsigned long long)st.st_dev == dev &&
	    (unsigned long long)st.st_ino == ino)
		v = 1;
	__atomic_store_n(&cached, v, __ATOMIC_RELAXED);
	return v;
}

static void
vlog(const char *fmt, va_list ap) __attribute__((format(printf, 1, 0)));

static void
vlog(const char *fmt, va_list ap)
{
	char line[2048];
	size_t n = 0, i, start;
	int k;
	struct timespec ts;
	struct tm tm;
	ssize_t w;

	k = snprintf(line, sizeof line, "litblitd: ");
	n = (size_t)k;
	if (!stderr_is_journal()) {
		clock_gettime(CLOCK_REALTIME, &ts);
		gmtime_r(&ts.tv_sec, &tm);
		n += strftime(line + n, sizeof line - n, "%Y-%m-%dT%H:%M:%S", &tm);
		k = snprintf(line + n, sizeof line - n, ".%03ldZ ",
			     ts.tv_nsec / 1000000);
		if (k > 0 && (size_t)k < sizeof line - n)
			n += (size_t)k;
	}
	start = n;
	k = vsnprintf(line + n, sizeof line - n - 1, fmt, ap);
	if (k < 0)
		k = 0;
	n += (size_t)k < sizeof line - n - 1 ? (size_t)k : sizeof line - n - 2;
	while (n > start && (line[n - 1] == '\n' || line[n - 1] == '\r'))
		n--;
	/* one line per call, whatever the message carries (paths, names) */
	for (i = start; i < n; i++)
		if ((unsigned char)line[i] < 0x20 || line[i] == 0x7f)
			line[i] = '?';
	line[n++] = '\n';
	/* one write: lines of concurrent threads do not interleave */
	do
		w = write(STDERR_FILENO, line, n);
	while (w < 0 && errno == EINTR);
}

void
lbd_log(const char *fmt, ...)
{
	va_list ap;
	int saved = errno;	/* callers may log between a failure and errno */

	va_start(ap, fmt);
	vlog(fmt, ap);
	va_end(ap);
	errno = saved;
}

/* MHD's own messages (bind failures, protocol errors) go to the same log;
 * the last one of the starting thread is kept for lbd_http_start's error. */
static _Thread_local char mhd_last_msg[256];

static void
mhd_logger(void *cls, const char *fm, va_list ap)
	__attribute__((format(printf, 2, 0)));

static void
mhd_logger(void *cls, const char *fm, va_list ap)
{
	va_list aq;
	size_t n;

	(void)cls;
	va_copy(aq, ap);
	if (vsnprintf(mhd_last_msg, sizeof mhd_last_msg, fm, aq) < 0)
		mhd_last_msg[0] = '\0';
	va_end(aq);
	n = strlen(mhd_last_msg);
	while (n > 0 && (mhd_last_msg[n - 1] == '\n' || mhd_last_msg[n - 1] == '.'))
		mhd_last_msg[--n] = '\0';
	lbd_log("libmicrohttpd: %s", mhd_last_msg);
}

/* MHD's fatal errors: logged, then the process ends without a core dump
 * (the state on disk is consistent at every moment). */
static void
mhd_panic(void *cls, const char *file, unsigned int line, const char *reason)
{
	(void)cls;
	lbd_log("libmicrohttpd fatal error at %s:%u: %s", file != NULL ? file : "?",
		line, reason != NULL ? reason : "");
	_exit(1);
}

/* ---- small helpers ------------------------------------------------------ */

static double
now_mono(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (double)ts.tv_sec + ts.tv_nsec * 1e-9;
}

void
lbd_rfc3339(double t, char *buf, size_t cap)
{
	time_t s = (time_t)floor(t);
	struct tm tm;

	if (cap == 0)
		return;
	if (gmtime_r(&s, &tm) == NULL ||
	    strftime(buf, cap, "%Y-%m-%dT%H:%M:%SZ", &tm) == 0)
		buf[0] = '\0';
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
static size_t
unescape(void *cls, struct MHD_Connection *c, char *s)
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
					"litblitd/" PACKAGE_VERSION);
	ct = MHD_get_response_header(resp, MHD_HTTP_HEADER_CONTENT_TYPE);
	if (MHD_get_response_header(resp, MHD_HTTP_HEADER_CACHE_CONTROL) == NULL &&
	    (ct == NULL || strncmp(ct, "application/json", 16) == 0 ||
	     status >= 400))
		MHD_add_response_header(resp, MHD_HTTP_HEADER_CACHE_CONTROL,
					"no-store");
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
static struct MHD_Response *
json_response(json_t *doc, unsigned *status)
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
	struct MHD_Response *resp = json_response(doc, &status);

	if (resp == NULL)
		return MHD_NO;
	if (status == ST_TOO_MANY || status == MHD_HTTP_SERVICE_UNAVAILABLE)
		MHD_add_response_header(resp, MHD_HTTP_HEADER_RETRY_AFTER, "10");
	return lbd_reply(r, status, resp);
}

/* {"error":{"code","message","field" when given}}, NULL out of memory */
static json_t *
error_doc(const char *code, const char *field, const char *msg)
{
	json_t *e = json_pack("{s:s,s:s}", "code", code, "message", msg);

	if (e != NULL && field != NULL && field[0] != '\0')
		json_object_set_new(e, "field", json_string(field));
	return e != NULL ? json_pack("{s:o}", "error", e) : NULL;
}

static enum MHD_Result
reply_verror(lbd_request *r, unsigned status, const char *code,
	     const char *field, const char *fmt, va_list ap)
	__attribute__((format(printf, 5, 0)));

static enum MHD_Result
reply_verror(lbd_request *r, unsigned status, const char *code,
	     const char *field, const char *fmt, va_list ap)
{
	char msg[LB_ERROR_MSG_MAX + 128];

	if (vsnprintf(msg, sizeof msg, fmt, ap) < 0)
		msg[0] = '\0';
	return lbd_reply_json(r, status, error_doc(code, field, msg));
}

enum MHD_Result
lbd_reply_error(lbd_request *r, unsigned status, const char *code,
		const char *field, const char *fmt, ...)
{
	va_list ap;
	enum MHD_Result ret;

	va_start(ap, fmt);
	ret = reply_verror(r, status, code, field, fmt, ap);
	va_end(ap);
	return ret;
}

/* The stable error code of a status when the lb_error code says nothing
 * more specific. */
static const char *
status_code_name(unsigned status)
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
	default: return status >= 500 ? "internal" : "bad_request";
	}
}

enum MHD_Result
lbd_reply_lb_error(lbd_request *r, unsigned status, const lb_error *err)
{
	const char *code;

	switch (err->code) {
	case LB_EINVAL:
		if (status == 0)
			status = ST_UNPROCESSABLE;
		code = status == ST_UNPROCESSABLE ? "invalid_job"
							       : status_code_name(status);
		break;
	case LB_EFORMAT:
		if (status == 0)
			status = MHD_HTTP_BAD_REQUEST;
		code = status == MHD_HTTP_BAD_REQUEST &&
		       (strstr(err->msg, "PNG") != NULL ||
			strstr(err->msg, "png") != NULL) ? "bad_png"
							 : status_code_name(status);
		break;
	case LB_ELIMIT:
		if (status == 0)
			status = ST_TOO_LARGE;
		code = status_code_name(status);
		break;
	case LB_ENOMEM:
		if (status == 0)
			status = MHD_HTTP_SERVICE_UNAVAILABLE;
		code = status == MHD_HTTP_SERVICE_UNAVAILABLE ? "out_of_memory"
							      : status_code_name(status);
		break;
	case LB_EIO:
		if (status == 0)
			status = MHD_HTTP_INTERNAL_SERVER_ERROR;
		code = status >= 500 ? "store_failed" : status_code_name(status);
		break;
	default:
		if (status == 0)
			status = MHD_HTTP_INTERNAL_SERVER_ERROR;
		code = status_code_name(status);
		break;
	}
	if (status >= 500)
		lbd_log("%s %s: %u %s: %s", r->method, r->url, status, code,
			err->msg);
	return lbd_reply_error(r, status, code, err->field, "%s",
			       err->msg[0] != '\0' ? err->msg
						   : lb_errcode_name(err->code));
}

/* ---- routing ------------------------------------------------------------ */

/* Match one path segment [s, s+n) against one pattern segment [p, p+m):
 * a literal, or literal prefix "{name}" literal suffix. */
static int
match_segment(const char *p, size_t m, const char *s, size_t n, lbd_request *r)
{
	const char *open = memchr(p, '{', m), *close;
	size_t pre, suf, cap;

	if (open == NULL)
		return m == n && memcmp(p, s, n) == 0;
	close = memchr(open, '}', m - (size_t)(open - p));
	if (close == NULL)
		return 0;
	pre = (size_t)(open - p);
	suf = m - (size_t)(close + 1 - p);
	if (n < pre + suf + 1 || memcmp(p, s, pre) != 0 ||
	    memcmp(close + 1, s + n - suf, suf) != 0)
		return 0;
	cap = n - pre - suf;
	if (r->nparams >= LBD_MAX_PARAMS || cap >= sizeof r->params[0])
		return 0;
	memcpy(r->params[r->nparams], s + pre, cap);
	r->params[r->nparams][cap] = '\0';
	r->nparams++;
	return 1;
}

/* 1 if url matches pattern (captures into r->params), 0 if not. */
static int
match_path(const char *pattern, const char *url, lbd_request *r)
{
	const char *p = pattern, *s = url;

	r->nparams = 0;
	for (;;) {
		const char *pe, *se;

		if (*p != '/' || *s != '/')
			return 0;
		p++;
		s++;
		pe = p + strcspn(p, "/");
		se = s + strcspn(s, "/");
		if (!match_segment(p, (size_t)(pe - p), s, (size_t)(se - s), r))
			return 0;
		p = pe;
		s = se;
		if (*p == '\0' && *s == '\0')
			return 1;
		if (*p == '\0' || *s == '\0')
			return 0;
	}
}

static int
method_matches(const char *route_method, const char *method)
{
	return strcmp(route_method, method) == 0 ||
	       (strcmp(method, MHD_HTTP_METHOD_HEAD) == 0 &&
		strcmp(route_method, MHD_HTTP_METHOD_GET) == 0);
}

/* r's route (captures in r->params), or NULL. Queues nothing. */
static const lbd_route *
find_route(lbd_request *r)
{
	const lbd_route *rt;

	for (rt = lbd_routes; rt->method != NULL; rt++)
		if (method_matches(rt->method, r->method) &&
		    match_path(rt->pattern, r->url, r))
			return rt;
	r->nparams = 0;
	return NULL;
}

/* Find r's route; on failure queue 404, or 405 with an Allow header
 * naming the methods the path takes, and return NULL. */
static const lbd_route *
route_request(lbd_request *r, enum MHD_Result *ret)
{
	const lbd_route *rt = find_route(r);
	const char *ms[16];
	char allow[160], msg[320];
	size_t nm = 0, an = 0, i;
	unsigned status = MHD_HTTP_METHOD_NOT_ALLOWED;
	struct MHD_Response *resp;
	lbd_request probe;

	if (rt != NULL)
		return rt;
	for (rt = lbd_routes; rt->method != NULL; rt++) {
		const char *add[2] = { rt->method, NULL };
		size_t k;

		if (!match_path(rt->pattern, r->url, &probe))
			continue;
		if (strcmp(rt->method, MHD_HTTP_METHOD_GET) == 0)
			add[1] = MHD_HTTP_METHOD_HEAD;
		for (k = 0; k < 2 && add[k] != NULL; k++) {
			for (i = 0; i < nm && strcmp(ms[i], add[k]) != 0; i++)
				;
			if (i == nm && nm < sizeof ms / sizeof ms[0])
				ms[nm++] = add[k];
		}
	}
	if (nm == 0) {
		*ret = lbd_reply_error(r, MHD_HTTP_NOT_FOUND, "not_found", NULL,
				       "no such endpoint: %s (see GET /api/v1/info and doc/api.md)",
				       r->url);
		return NULL;
	}
	allow[0] = '\0';
	for (i = 0; i < nm; i++) {
		int k = snprintf(allow + an, sizeof allow - an, "%s%s",
				 i > 0 ? ", " : "", ms[i]);

		if (k < 0 || (size_t)k >= sizeof allow - an)
			break;
		an += (size_t)k;
	}
	snprintf(msg, sizeof msg, "%s is not allowed on %s (allowed: %s)",
		 r->method, r->url, allow);
	resp = json_response(error_doc("method_not_allowed", NULL, msg), &status);
	if (resp == NULL) {
		*ret = MHD_NO;
		return NULL;
	}
	MHD_add_response_header(resp, MHD_HTTP_HEADER_ALLOW, allow);
	*ret = lbd_reply(r, status, resp);
	return NULL;
}

/* ---- request bodies ----------------------------------------------------- */

static size_t
body_limit(const lbd_request *r)
{
	return r->route->body == LBD_BODY_NONE ? NONE_BODY_MAX
					       : r->srv->cfg.max_upload_bytes;
}

static void
body_too_large(lbd_request *r)
{
	size_t lim = body_limit(r);

	r->body_error = ST_TOO_LARGE;
	if (r->route->body == LBD_BODY_NONE)
		snprintf(r->body_msg, sizeof r->body_msg,
			 "%s %s takes no body; a body is larger than the limit of %zu bytes",
			 r->method, r->route->pattern, lim);
	else
		snprintf(r->body_msg, sizeof r->body_msg,
			 "body is larger than the limit of %zu bytes (max_upload_bytes)",
			 lim);
	/* stop holding what came so far */
	free(r->body);
	r->body = NULL;
	r->body_len = r->body_cap = 0;
}

/* Smallest power of two >= n (n > 0), at least 4 KiB; 0 on overflow. */
static size_t
grow_cap(size_t n)
{
	size_t c = 4096;

	while (c < n) {
		if (c > SIZE_MAX / 2)
			return 0;
		c *= 2;
	}
	return c;
}

/* Append to a buffer whose capacity is grow_cap(len): *data is
 * reallocated only when the power-of-two size class changes. */
static int
append(unsigned char **data, size_t *len, size_t *capp, const char *src,
       size_t n)
{
	size_t need = *len + n + 1;	/* +1: NUL after the data, for text */
	size_t cap = capp != NULL ? *capp : (*len > 0 ? grow_cap(*len + 1) : 0);

	if (need > cap) {
		size_t nc = grow_cap(need);
		unsigned char *p;

		if (nc == 0)
			return -1;
		p = realloc(*data, nc);
		if (p == NULL)
			return -1;
		*data = p;
		if (capp != NULL)
			*capp = nc;
	}
	memcpy(*data + *len, src, n);
	*len += n;
	(*data)[*len] = '\0';
	return 0;
}

static char *
dup_or_null(const char *s)
{
	return s != NULL ? strdup(s) : NULL;
}

static enum MHD_Result
on_part(void *cls, enum MHD_ValueKind kind, const char *key,
	const char *filename, const char *content_type,
	const char *transfer_encoding, const char *data, uint64_t off,
	size_t size)
{
	lbd_request *r = cls;
	lbd_part *p = r->nparts > 0 ? &r->parts[r->nparts - 1] : NULL;

	(void)kind;
	(void)transfer_encoding;
	if (r->body_error)
		return MHD_NO;
	if (key == NULL)
		key = "";
	/* a part starts at offset 0; an empty first call of the same part
	 * may precede its data */
	if (off == 0 && !(p != NULL && p->len == 0 && strcmp(p->name, key) == 0 &&
			  (p->filename == NULL) == (filename == NULL))) {
		if (r->nparts >= LBD_MAX_PARTS) {
			r->body_error = ST_TOO_LARGE;
			snprintf(r->body_msg, sizeof r->body_msg,
				 "multipart body has more than %d parts",
				 LBD_MAX_PARTS);
			return MHD_NO;
		}
		/* capacity is the power of two >= nparts: grow at 0, 1, 2, 4... */
		if ((r->nparts & (r->nparts - 1)) == 0) {
			size_t nc = r->nparts == 0 ? 1 : r->nparts * 2;
			lbd_part *np = realloc(r->parts, nc * sizeof *np);

			if (np == NULL)
				goto nomem;
			r->parts = np;
		}
		p = &r->parts[r->nparts];
		memset(p, 0, sizeof *p);
		r->nparts++;
		p->name = strdup(key);
		p->filename = dup_or_null(filename);
		p->content_type = dup_or_null(content_type);
		if (p->name == NULL || (filename != NULL && p->filename == NULL) ||
		    (content_type != NULL && p->content_type == NULL))
			goto nomem;
	}
	if (size > 0 && append(&p->data, &p->len, NULL, data, size) < 0)
		goto nomem;
	return MHD_YES;
nomem:
	r->body_error = MHD_HTTP_SERVICE_UNAVAILABLE;
	snprintf(r->body_msg, sizeof r->body_msg,
		 "out of memory while reading the multipart body");
	return MHD_NO;
}

static int
is_multipart(const char *ct)
{
	while (ct != NULL && (*ct == ' ' || *ct == '\t'))
		ct++;
	return ct != NULL && strncasecmp(ct, "multipart/form-data", 19) == 0;
}

/* First call of a request with a body: set up its reading. A body over
 * the limit is refused at once when the client waits for "100 Continue"
 * (it has sent nothing yet) or announces far too much; otherwise it is
 * read and dropped, so that the client, busy sending, reads the 413
 * rather than a reset connection. 1 to go on, 0 when a response was
 * queued (*ret). */
static int
begin_body(lbd_request *r, int early, enum MHD_Result *ret)
{
	const char *cl = lbd_header(r, MHD_HTTP_HEADER_CONTENT_LENGTH);
	size_t lim = body_limit(r);
	unsigned long long n = 0;

	if (cl != NULL) {
		char *end;

		errno = 0;
		n = strtoull(cl, &end, 10);
		if (errno != 0 || n > lim) {
			body_too_large(r);
			if (!early && errno == 0 && n - lim <= DISCARD_MAX)
				return 1;
			*ret = lbd_reply_error(r, ST_TOO_LARGE, "too_large", NULL,
					       "%s", r->body_msg);
			return 0;
		}
	}
	if (r->route->body == LBD_BODY_MULTIPART &&
	    is_multipart(lbd_header(r, MHD_HTTP_HEADER_CONTENT_TYPE))) {
		r->pp = MHD_create_post_processor(r->conn, PP_BUFFER, on_part, r);
		if (r->pp == NULL) {
			*ret = lbd_reply_error(r, MHD_HTTP_BAD_REQUEST, "bad_request",
					       NULL,
					       "multipart/form-data without a usable boundary");
			return 0;
		}
	} else if (r->route->body != LBD_BODY_NONE && n > 0) {
		/* reserve what Content-Length announced, already checked */
		r->body_cap = grow_cap((size_t)n + 1);
		r->body = r->body_cap > 0 ? malloc(r->body_cap) : NULL;
		if (r->body == NULL)
			r->body_cap = 0;
	}
	return 1;
}

/* A piece of the body. Never queues a response (MHD allows that only
 * before or after the body); errors are kept in r->body_error. */
static int
take_body(lbd_request *r, const char *data, size_t size)
{
	size_t lim = r->body_error == ADMIT_LATER ? 0 : body_limit(r);

	r->body_total += size;
	if (r->body_error) {
		/* drain a bounded amount so the client can read our answer */
		return r->body_total <= lim || r->body_total - lim <= DISCARD_MAX
		       ? 0 : -1;
	}
	if (r->body_total > lim) {
		body_too_large(r);
		if (r->pp != NULL) {
			MHD_destroy_post_processor(r->pp);
			r->pp = NULL;
		}
		return 0;
	}
	if (r->route->body == LBD_BODY_NONE)
		return 0;
	if (r->pp != NULL) {
		if (MHD_post_process(r->pp, data, size) != MHD_YES &&
		    !r->body_error) {
			r->body_error = MHD_HTTP_BAD_REQUEST;
			snprintf(r->body_msg, sizeof r->body_msg,
				 "malformed multipart/form-data body");
		}
		return 0;
	}
	if (append(&r->body, &r->body_len, &r->body_cap, data, size) < 0) {
		r->body_error = MHD_HTTP_SERVICE_UNAVAILABLE;
		snprintf(r->body_msg, sizeof r->body_msg,
			 "out of memory while reading the body");
		free(r->body);
		r->body = NULL;
		r->body_len = r->body_cap = 0;
	}
	return 0;
}

/* The body is complete: finish the post processor. */
static void
end_body(lbd_request *r)
{
	if (r->pp == NULL)
		return;
	if (MHD_destroy_post_processor(r->pp) != MHD_YES && !r->body_error) {
		r->body_error = MHD_HTTP_BAD_REQUEST;
		snprintf(r->body_msg, sizeof r->body_msg,
			 "truncated or malformed multipart/form-data body");
	}
	r->pp = NULL;
}

/* ---- the callbacks ------------------------------------------------------ */

static lbd_request *
request_new(lbd_server *srv, struct MHD_Connection *conn, const char *url,
	    const char *method)
{
	size_t ul = strlen(url), ml = strlen(method);
	lbd_request *r;
	char *s;

	if (ul > 8192 || ml > 64)
		return NULL;
	r = calloc(1, sizeof *r + ul + ml + 2);
	if (r == NULL)
		return NULL;
	/* our own copies: MHD's strings live in its connection buffer */
	s = (char *)(r + 1);
	memcpy(s, url, ul + 1);
	r->url = s;
	memcpy(s + ul + 1, method, ml + 1);
	r->method = s + ul + 1;
	r->srv = srv;
	r->conn = conn;
	r->t_start = now_mono();
	__atomic_fetch_add(&srv->live_requests, 1, __ATOMIC_RELEASE);
	return r;
}

static void
request_free(lbd_request *r)
{
	size_t i;

	if (r == NULL)
		return;
	if (r->priv_free != NULL)
		r->priv_free(r->priv);
	if (r->pp != NULL)
		MHD_destroy_post_processor(r->pp);
	for (i = 0; i < r->nparts; i++) {
		free(r->parts[i].name);
		free(r->parts[i].filename);
		free(r->parts[i].content_type);
		free(r->parts[i].data);
	}
	free(r->parts);
	free(r->body);
	free(r);
}

/* 1 if the client sent "Expect: 100-continue": it waits for our go
 * before sending the body. */
static int
expects_continue(lbd_request *r)
{
	const char *e = lbd_header(r, MHD_HTTP_HEADER_EXPECT);

	return e != NULL && strcasecmp(e, "100-continue") == 0;
}

/* Content-Length, or 0 when absent (chunked) or unreadable. */
static uint64_t
declared_length(lbd_request *r)
{
	const char *cl = lbd_header(r, MHD_HTTP_HEADER_CONTENT_LENGTH);

	return cl != NULL ? strtoull(cl, NULL, 10) : 0;
}

/* 1 if the request announces a body (Content-Length > 0 or chunked). */
static int
has_body(lbd_request *r)
{
	const char *cl = lbd_header(r, MHD_HTTP_HEADER_CONTENT_LENGTH);
	const char *te = lbd_header(r, MHD_HTTP_HEADER_TRANSFER_ENCODING);

	return te != NULL || (cl != NULL && strspn(cl, "0 \t") != strlen(cl));
}

/* Route and authenticate; 0 when an answer was queued (*ret). */
static int
admit(lbd_request *r, enum MHD_Result *ret)
{
	r->route = route_request(r, ret);
	if (r->route == NULL)
		return 0;
	if (!r->route->public && !lbd_auth_request(r, ret))
		return 0;
	return 1;
}

static enum MHD_Result
on_access(void *cls, struct MHD_Connection *conn, const char *url,
	  const char *method, const char *version, const char *upload_data,
	  size_t *upload_data_size, void **con_cls)
{
	lbd_server *srv = cls;
	lbd_request *r = *con_cls;
	enum MHD_Result ret = MHD_YES;
	int early;

	(void)version;
	if (r == NULL) {
		r = request_new(srv, conn, url, method);
		if (r == NULL)
			return MHD_NO;
		*con_cls = r;
		/* Without a body MHD calls again at once: answer there, which
		 * keeps the connection alive. */
		if (!has_body(r))
			return MHD_YES;
		early = expects_continue(r);
		r->route = find_route(r);
		if (r->route == NULL ||
		    (!r->route->public && r->srv->tokens != NULL &&
		     !lbd_auth_match(r->srv->tokens,
				     lbd_header(r, MHD_HTTP_HEADER_AUTHORIZATION)))) {
			/* refuse the body before it comes when the client waits
			 * for "100 Continue"; otherwise read and drop it first */
			if (early || declared_length(r) > DISCARD_MAX) {
				r->route = NULL;
				(void)admit(r, &ret);
				return ret;
			}
			r->body_error = ADMIT_LATER;
			return MHD_YES;
		}
		(void)begin_body(r, early, &ret);
		return ret;
	}
	if (r->status != 0) {	/* answered early: drop the rest */
		*upload_data_size = 0;
		return MHD_YES;
	}
	if (*upload_data_size > 0) {
		int rc = take_body(r, upload_data, *upload_data_size);

		*upload_data_size = 0;
		return rc < 0 ? MHD_NO : MHD_YES;
	}
	/* the whole body is in (and, after a resume, it still is) */
	if (r->body_error == ADMIT_LATER) {
		r->route = NULL;
		r->body_error = 0;
	}
	if (r->route == NULL && !admit(r, &ret))
		return ret;
	end_body(r);
	if (r->body_error)
		return lbd_reply_error(r, (unsigned)r->body_error,
				       r->body_error == MHD_HTTP_SERVICE_UNAVAILABLE
				       ? "out_of_memory"
				       : status_code_name((unsigned)r->body_error),
				       NULL, "%s", r->body_msg);
	return r->route->fn(r);
}

static void
on_completed(void *cls, struct MHD_Connection *conn, void **con_cls,
	     enum MHD_RequestTerminationCode toe)
{
	lbd_server *srv = cls;
	lbd_request *r = *con_cls;
	double ms;

	(void)conn;
	if (r == NULL)
		return;
	*con_cls = NULL;
	ms = (now_mono() - r->t_start) * 1e3;
	if (r->status > 0 && r->status < 600)
		__atomic_fetch_add(&srv->requests[r->status], 1, __ATOMIC_RELAXED);
	if (r->status > 0 && toe == MHD_REQUEST_TERMINATED_COMPLETED_OK)
		lbd_log("%s %s %u %.1fms", r->method, r->url, r->status, ms);
	else
		lbd_log("%s %s %u %.1fms (%s)", r->method, r->url, r->status, ms,
			toe == MHD_REQUEST_TERMINATED_TIMEOUT_REACHED ? "timed out" :
			toe == MHD_REQUEST_TERMINATED_CLIENT_ABORT ? "client went away" :
			toe == MHD_REQUEST_TERMINATED_DAEMON_SHUTDOWN ? "shutting down" :
			toe == MHD_REQUEST_TERMINATED_READ_ERROR ? "read error" :
			toe == MHD_REQUEST_TERMINATED_COMPLETED_OK ? "no answer" :
			"closed with an error");
	request_free(r);
	__atomic_fetch_sub(&srv->live_requests, 1, __ATOMIC_RELEASE);
}

/* ---- start and stop ----------------------------------------------------- */

int
lbd_http_start(lbd_server *srv, lb_error *err)
{
	const lbd_config *c = &srv->cfg;
	struct addrinfo hints, *ai = NULL;
	struct sockaddr_storage ss;
	char port[16];
	const char *host = c->listen_host;
	unsigned flags, pool;
	long ncpu;
	int rc;

	if (strcmp(host, "localhost") == 0)
		host = "127.0.0.1";
	snprintf(port, sizeof port, "%d", c->listen_port);
	memset(&hints, 0, sizeof hints);
	hints.ai_family = AF_UNSPEC;
	hints.ai_socktype = SOCK_STREAM;
	hints.ai_flags = AI_NUMERICHOST | AI_NUMERICSERV | AI_PASSIVE;
	rc = getaddrinfo(host, port, &hints, &ai);
	if (rc != 0 || ai == NULL || ai->ai_addrlen > sizeof ss) {
		if (ai != NULL)
			freeaddrinfo(ai);
		return lb_error_set(err, LB_EINVAL, "listen",
				    "listen: %s:%d: %s", c->listen_host,
				    c->listen_port,
				    rc != 0 ? gai_strerror(rc) : "no address");
	}
	memset(&ss, 0, sizeof ss);
	memcpy(&ss, ai->ai_addr, ai->ai_addrlen);
	freeaddrinfo(ai);

	flags = MHD_USE_INTERNAL_POLLING_THREAD | MHD_ALLOW_SUSPEND_RESUME |
		MHD_USE_ITC | MHD_USE_ERROR_LOG;
	flags |= MHD_is_feature_supported(MHD_FEATURE_EPOLL) == MHD_YES
		 ? MHD_USE_EPOLL : MHD_USE_AUTO;
	if (ss.ss_family == AF_INET6) {
		static const struct in6_addr any = IN6ADDR_ANY_INIT;
		const struct sockaddr_in6 *s6 = (const struct sockaddr_in6 *)&ss;

		/* "[::]" serves IPv4 too, as operators expect of "any" */
		flags |= memcmp(&s6->sin6_addr, &any, sizeof any) == 0
			 ? MHD_USE_DUAL_STACK : MHD_USE_IPv6;
	}
	ncpu = sysconf(_SC_NPROCESSORS_ONLN);
	pool = ncpu < 2 ? 2 : ncpu > 4 ? 4 : (unsigned)ncpu;
	mhd_last_msg[0] = '\0';
	MHD_set_panic_func(mhd_panic, NULL);
	srv->mhd = MHD_start_daemon(
		flags, (uint16_t)c->listen_port, NULL, NULL, on_access, srv,
		MHD_OPTION_EXTERNAL_LOGGER, mhd_logger, NULL,
		MHD_OPTION_SOCK_ADDR, (struct sockaddr *)&ss,
		MHD_OPTION_THREAD_POOL_SIZE, pool,
		MHD_OPTION_CONNECTION_LIMIT, (unsigned)c->max_connections,
		MHD_OPTION_CONNECTION_TIMEOUT, (unsigned)c->request_timeout_s,
		MHD_OPTION_NOTIFY_COMPLETED, on_completed, srv,
		MHD_OPTION_UNESCAPE_CALLBACK, unescape, NULL,
		MHD_OPTION_END);
	if (srv->mhd == NULL)
		return lb_error_set(err, LB_EIO, "listen",
				    "cannot listen on %s%s%s:%d: %s",
				    ss.ss_family == AF_INET6 ? "[" : "",
				    c->listen_host,
				    ss.ss_family == AF_INET6 ? "]" : "",
				    c->listen_port,
				    mhd_last_msg[0] != '\0' ? mhd_last_msg
							    : "libmicrohttpd failed to start");
	return 0;
}

int
lbd_http_port(const lbd_server *srv)
{
	const union MHD_DaemonInfo *di;

	if (srv->mhd == NULL)
		return -1;
	di = MHD_get_daemon_info(srv->mhd, MHD_DAEMON_INFO_BIND_PORT);
	return di != NULL && di->port != 0 ? di->port : srv->cfg.listen_port;
}

void
lbd_http_stop(lbd_server *srv)
{
	MHD_socket lfd;
	struct timespec tick = { 0, 10 * 1000000 };
	int i;

	if (srv == NULL || srv->mhd == NULL)
		return;
	lfd = MHD_quiesce_daemon(srv->mhd);
	/* MHD_stop_daemon aborts while a connection is suspended: resume
	 * the event streams and let them, and whatever else is in flight,
	 * end on their own first */
	lbd_api_events_close_all(srv);
	for (i = 0; i < STOP_DRAIN_MS / 10 &&
		    __atomic_load_n(&srv->live_requests, __ATOMIC_ACQUIRE) > 0; i++)
		nanosleep(&tick, NULL);
	MHD_stop_daemon(srv->mhd);
	srv->mhd = NULL;
	if (lfd != MHD_INVALID_SOCKET)
		close(lfd);
}
