/* The HTTP layer of litblitd (libmicrohttpd): the daemon, a route table
 * the application gives it, per-request state, capped request bodies,
 * one access-log line per request, and the reply helpers (JSON, errors,
 * files with ETags and conditional requests) every handler uses. It knows
 * no litblit resource: the application (src/server/api) hands it its
 * routes and hooks (lbd_http_app) and reaches its own state through
 * r->app. */
#ifndef LBD_HTTP_H
#define LBD_HTTP_H

#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <jansson.h>
#include <microhttpd.h>

#include "core/error.h"
#include "server/conf.h"
#include "server/log.h"

typedef struct lbd_conns lbd_conns;	/* open connections (http_conn.c) */
typedef struct lbd_request lbd_request;
typedef struct lbd_route lbd_route;

/* What the application gives the HTTP layer: its routes, its state
 * (handed to every request as r->app) and its hooks. */
typedef struct lbd_http_app {
	const lbd_route *routes;	/* terminated by { NULL } */
	void *cls;
	/* 1 if the request may use a route that is not public; otherwise
	 * queue the refusal (*ret: what queueing returned) and return 0 */
	int (*authorize)(lbd_request *r, enum MHD_Result *ret);
	/* 1 if the request's credentials would pass authorize (checked
	 * before a body comes, nothing queued) */
	int (*credentials_ok)(lbd_request *r);
	/* before the daemon starts (0, or -1 with err) ... */
	int (*start)(void *cls, lb_error *err);
	/* ... before it stops: end the long-lived replies (suspended
	 * connections must be resumed before MHD_stop_daemon) ... */
	void (*drain)(void *cls);
	/* ... and after it stopped (may be NULL, as may start and drain) */
	void (*stop)(void *cls);
} lbd_http_app;

/* The HTTP layer's state. One per daemon; read-only after start except
 * for the atomic counters. */
typedef struct lbd_http {
	const lbd_config *cfg;		/* listen address, limits, timeouts */
	lbd_http_app app;
	struct MHD_Daemon *mhd;
	/* HTTP requests by status code for /metrics: index = code */
	uint64_t requests[600];		/* updated with __atomic builtins */
	int live_requests;		/* begun, not yet completed (atomic) */
	lbd_conns *conns;		/* from lbd_http_start to lbd_http_stop */
} lbd_http;

/* One part of a multipart/form-data body, collected in memory. */
typedef struct lbd_part {
	char *name;		/* form field name ("job", "exemplar", "normal") */
	char *filename;		/* NULL when the part is not a file */
	char *content_type;	/* may be NULL */
	unsigned char *data;
	size_t len;
} lbd_part;

#define LBD_MAX_PARTS 4096
#define LBD_MAX_PARAMS 4

/* Per-request state, created on the first callback and freed in the
 * completion callback. */
struct lbd_request {
	lbd_http *http;
	void *app;		/* the application's state (app.cls) */
	struct MHD_Connection *conn;
	const char *method;
	const char *url;
	const struct lbd_route *route;
	/* captures of {name} segments of the route pattern, in order */
	char params[LBD_MAX_PARAMS][128];
	int nparams;
	/* raw body (routes with LBD_BODY_RAW), at most cfg.max_upload_bytes */
	unsigned char *body;
	size_t body_len, body_cap;
	/* multipart body (LBD_BODY_MULTIPART) */
	struct MHD_PostProcessor *pp;
	lbd_part *parts;
	size_t nparts;
	size_t body_total;	/* bytes received so far, either kind */
	int body_error;		/* HTTP status to answer with instead (413, 400) */
	char body_msg[256];
	double t_refused;	/* CLOCK_MONOTONIC: body_error seen, 0 before */
	int answered_now;	/* answered on the socket mid-body */
	/* a handler's own state (SSE, zip streams), freed with the request */
	void *priv;
	void (*priv_free)(void *priv);
	/* a claim the application holds for the request's life, whatever
	 * its handler's state (an Idempotency-Key), let go with it */
	void *hold;
	void (*hold_free)(void *hold);
	const char *cors_origin;	/* a cors_origins Origin: CORS headers */
	unsigned status;	/* the status answered, for the log and metrics */
	double t_start;		/* CLOCK_MONOTONIC */
};

typedef enum lbd_body {
	LBD_BODY_NONE = 0,	/* none expected: up to 64 KiB is read and
				 * ignored, more is answered with 413 */
	LBD_BODY_RAW,		/* collected whole, capped */
	LBD_BODY_MULTIPART	/* multipart/form-data or raw, by Content-Type */
} lbd_body;

typedef enum MHD_Result (*lbd_handler)(lbd_request *r);

/* A route: method, a path pattern whose "{x}" segments capture into
 * r->params (a capture stops at '/' or at the literal that follows it, as
 * in "/frames/{n}.png"), how its body is read, its handler, and whether it
 * is served without a bearer token. */
struct lbd_route {
	const char *method;
	const char *pattern;
	lbd_body body;
	lbd_handler fn;
	int public;
	/* the query parameters it takes, comma-separated ("status,limit");
	 * NULL: none; "*": any (the form's pages). Any other is answered 400
	 * bad_parameter naming it, before the handler runs. */
	const char *query;
};

/* Start libmicrohttpd on cfg->listen_host:listen_port (internal polling
 * thread pool, epoll when available, suspend/resume allowed, connection
 * limit and timeout from the config) serving app's routes: a known path
 * with another method gets 405 with an Allow header, an unknown path 404.
 * The caller sets h->cfg and h->app first; the rest starts zeroed. 0, or -1
 * with err (app.start's, or the listening's). */
int lbd_http_start(lbd_http *h, lb_error *err);

/* The port the daemon listens on (the one the kernel picked when the
 * config said 0); -1 before lbd_http_start. */
int lbd_http_port(const lbd_http *h);

/* Stop accepting, call app.drain, give requests in flight up to a second,
 * close every connection, then call app.stop. NULL or not started: a
 * no-op. */
void lbd_http_stop(lbd_http *h);

/* HTTP connections open right now (for /metrics). */
int lbd_http_connections(lbd_http *h);

/* Reply helpers. Each queues a response (with the given status, a JSON or
 * other body, and the common headers) and records r->status; they return
 * what MHD_queue_response returned. `doc` is stolen. */
enum MHD_Result lbd_reply_json(lbd_request *r, unsigned status, json_t *doc);

/* {"error":{"code":code,"message":...,"field":field or absent}} */
enum MHD_Result lbd_reply_error(lbd_request *r, unsigned status,
				const char *code, const char *field,
				const char *fmt, ...)
	__attribute__((format(printf, 5, 6)));

/* lbd_reply_error plus extra headers (as lbd_reply_json_hdrs': name,
 * value, ..., NULL), such as a 429's or 503's Retry-After. */
enum MHD_Result lbd_reply_error_hdrs(lbd_request *r, unsigned status,
				     const char *const *hdrs, const char *code,
				     const char *field, const char *fmt, ...)
	__attribute__((format(printf, 6, 7)));

/* Copy `in` into out (cap bytes, NUL-terminated) as valid UTF-8: a byte
 * that belongs to no whole character becomes the text "\xNN", and a cut
 * falls on a character's boundary (core/utf8.h's lb_utf8_clean, the
 * project's one cleaning). */
void lbd_http_utf8_clean(const char *in, char *out, size_t cap);

/* The error code an error reply of `status` carries when nothing more
 * specific is known ("not_found", "too_large", ...). */
const char *lbd_http_status_name(unsigned status);

/* A response built by the caller (file, callback, buffer): adds the common
 * headers, queues it, destroys the reference, records the status. */
enum MHD_Result lbd_reply(lbd_request *r, unsigned status,
			  struct MHD_Response *resp);

/* lbd_reply_json plus extra headers: `hdrs` = NULL-terminated name,
 * value, name, value, ... (may be NULL). `doc` is stolen; NULL answers
 * 503 "out_of_memory". */
enum MHD_Result lbd_reply_json_hdrs(lbd_request *r, unsigned status,
				    json_t *doc, const char *const *hdrs);

/* 1 if the request's media type (Content-Type before any ';',
 * case-insensitive) is `type`; 0 otherwise or when absent. */
int lbd_content_type_is(lbd_request *r, const char *type);

/* 1 if an If-None-Match value `inm` (a list of entity tags, or "*")
 * names `etag` (quotes included), weak tags compared by their opaque
 * part as RFC 9110 asks (http_file.c). */
int lbd_etag_match(const char *inm, const char *etag);

/* Serve `size` bytes of the open regular file fd (taken: closed on every
 * path) with Content-Type, the entity tag `etag` ("\"...\"" included),
 * Cache-Control and the extra headers `hdrs` (as lbd_reply_json_hdrs'); a
 * request whose If-None-Match names etag gets 304 with the same headers
 * but Content-Type, and no body. A Range of one byte range (RFC 9110;
 * with If-Range, only when it names etag) gets 206 with Content-Range,
 * one with no byte in the file 416 "range_not_satisfiable"; several
 * ranges get the whole file. Accept-Ranges: bytes. HEAD is answered with
 * the headers and no body (http_file.c). */
enum MHD_Result lbd_reply_file(lbd_request *r, int fd, uint64_t size,
			       const char *content_type, const char *etag,
			       const char *cache_control,
			       const char *const *hdrs);

/* The peer's address as text ("127.0.0.1", "::1") into buf; "" when
 * unknown. */
void lbd_peer(lbd_request *r, char *buf, size_t cap);

/* Request header / query argument, NULL when absent. */
const char *lbd_header(lbd_request *r, const char *name);
const char *lbd_query(lbd_request *r, const char *name);

#endif
