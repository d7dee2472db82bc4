/* Routing through the static table: path patterns with {captures},
 * 404 for unknown paths, 405 with Allow for wrong methods, auth. */
#include <config.h>

#include "server/http/http_int.h"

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
const lbd_route *
lbd_http_find_route(lbd_request *r)
{
	const lbd_route *rt;

	for (rt = r->http->app.routes; rt->method != NULL; rt++)
		if (method_matches(rt->method, r->method) &&
		    match_path(rt->pattern, r->url, r))
			return rt;
	r->nparams = 0;
	return NULL;
}

/* 1 if a public route serves r's path, with any method. */
int
lbd_http_path_public(lbd_request *r)
{
	const lbd_route *rt;
	lbd_request probe;

	for (rt = r->http->app.routes; rt->method != NULL; rt++)
		if (rt->public && match_path(rt->pattern, r->url, &probe))
			return 1;
	return 0;
}

/* 1 if `name` is one of the comma-separated names of `list`. */
static int
in_list(const char *list, const char *name)
{
	size_t n = strlen(name);

	for (const char *p = list; *p != '\0';) {
		size_t k = strcspn(p, ",");

		if (k == n && strncmp(p, name, n) == 0)
			return 1;
		p += k;
		if (*p == ',')
			p++;
	}
	return 0;
}

typedef struct query_scan {
	const char *allowed;
	const char *bad;	/* the first parameter not allowed */
} query_scan;

static enum MHD_Result
scan_arg(void *cls, enum MHD_ValueKind kind, const char *key,
	 const char *value)
{
	query_scan *q = cls;

	(void)kind;
	(void)value;
	if (q->allowed != NULL && in_list(q->allowed, key))
		return MHD_YES;
	q->bad = key;
	return MHD_NO;
}

int
lbd_http_check_query(lbd_request *r, enum MHD_Result *ret)
{
	query_scan q = { r->route->query, NULL };
	char takes[160];
	size_t n = 0;

	if (q.allowed != NULL && strcmp(q.allowed, "*") == 0)
		return 1;
	MHD_get_connection_values(r->conn, MHD_GET_ARGUMENT_KIND, scan_arg, &q);
	if (q.bad == NULL)
		return 1;
	if (q.allowed == NULL)
		*ret = lbd_reply_error(r, MHD_HTTP_BAD_REQUEST, "bad_parameter",
				       q.bad,
				       "%.64s: unknown query parameter (%s %.80s takes none)",
				       q.bad, r->route->method, r->route->pattern);
	else {
		/* "status,limit" as "status, limit" */
		for (const char *p = q.allowed; *p != '\0' && n + 3 < sizeof takes; p++) {
			takes[n++] = *p;
			if (*p == ',')
				takes[n++] = ' ';
		}
		takes[n] = '\0';
		*ret = lbd_reply_error(r, MHD_HTTP_BAD_REQUEST, "bad_parameter",
				       q.bad,
				       "%.64s: unknown query parameter (%s %.80s takes %s)",
				       q.bad, r->route->method, r->route->pattern,
				       takes);
	}
	return 0;
}

/* Find r's route; on failure queue 404, or 405 with an Allow header
 * naming the methods the path takes, and return NULL. */
const lbd_route *
lbd_http_route(lbd_request *r, enum MHD_Result *ret)
{
	const lbd_route *rt = lbd_http_find_route(r);
	const char *ms[16];
	char allow[160], msg[320];
	size_t nm = 0, an = 0, i;
	unsigned status = MHD_HTTP_METHOD_NOT_ALLOWED;
	struct MHD_Response *resp;
	lbd_request probe;

	if (rt != NULL)
		return rt;
	for (rt = r->http->app.routes; rt->method != NULL; rt++) {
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
	resp = lbd_http_json_response(lbd_http_error_doc("method_not_allowed", NULL, msg), &status);
	if (resp == NULL) {
		*ret = MHD_NO;
		return NULL;
	}
	MHD_add_response_header(resp, MHD_HTTP_HEADER_ALLOW, allow);
	*ret = lbd_reply(r, status, resp);
	return NULL;
}
