/* Internal to the HTTP layer (http*.c): limits, status numbers and the
 * helpers its files share. Handlers use http.h. */
#ifndef LBD_HTTP_INT_H
#define LBD_HTTP_INT_H

#include "server/http/http.h"

#define NONE_BODY_MAX (64 * 1024)	/* ignored body of a bodiless route */
/* A body refused while it streams in (past max_upload_bytes, a malformed
 * multipart) is read and dropped for at most DISCARD_MAX bytes past the
 * limit and DRAIN_S seconds, then answered and the connection closed. */
#define DISCARD_MAX ((uint64_t)16 << 20)
#define DRAIN_S 2.0
/* Lingering close (http_linger.c) of a connection answered before its
 * body was all in: what the client still sends is read and dropped for
 * at most LINGER_BYTES and LINGER_S seconds, LINGER_MAX at once. */
#define LINGER_BYTES ((uint64_t)16 << 20)
#define LINGER_S 2.0
#define LINGER_MAX 64
#define PP_BUFFER 65536
#define STOP_DRAIN_MS 1000	/* lbd_http_stop waits this long at most */

/* status numbers whose MHD names changed between releases */
#define ST_TOO_LARGE 413u
#define ST_UNPROCESSABLE 422u
#define ST_TOO_MANY 429u
#define ST_INSUFFICIENT_STORAGE 507u

/* fm is MHD's printf format: the attribute lets -Wformat-nonliteral
 * (clang's -Wformat=2) accept its use with vsnprintf */
void lbd_http_mhd_logger(void *cls, const char *fm, va_list ap)
	__attribute__((format(printf, 2, 0)));
void lbd_http_mhd_panic(void *cls, const char *file, unsigned int line, const char *reason);
size_t lbd_http_unescape(void *cls, struct MHD_Connection *c, char *s);
struct MHD_Response *lbd_http_json_response(json_t *doc, unsigned *status);
/* Add the NULL-terminated name, value pairs `hdrs` (may be NULL) to resp
 * and queue it with lbd_reply; resp is destroyed on a failure. */
enum MHD_Result lbd_http_reply_hdrs(lbd_request *r, unsigned status,
				    struct MHD_Response *resp,
				    const char *const *hdrs);
json_t *lbd_http_error_doc(const char *code, const char *field, const char *msg);
const lbd_route *lbd_http_find_route(lbd_request *r);
const lbd_route *lbd_http_route(lbd_request *r, enum MHD_Result *ret);

/* 1 when every query parameter of r is one r->route takes; else queue
 * 400 bad_parameter naming the first that is not (*ret) and return 0. */
int lbd_http_check_query(lbd_request *r, enum MHD_Result *ret);
int lbd_http_path_public(lbd_request *r);
int lbd_http_body_begin(lbd_request *r, int early, enum MHD_Result *ret);
int lbd_http_body_take(lbd_request *r, const char *data, size_t size);
void lbd_http_body_end(lbd_request *r);

/* A request body must keep coming at this average rate (bytes a second)
 * once request_timeout seconds have passed since its head, or the
 * connection is closed: a trickle is not idle, so MHD's timeout misses it
 * (as Apache's mod_reqtimeout MinRate). */
#define BODY_MIN_RATE 1024

/* http_conn.c: the connection table and its watchdog (request heads late
 * by more than request_timeout, clients gone mid-request).
 * lbd_http_on_connection is MHD's MHD_OPTION_NOTIFY_CONNECTION callback
 * with the table as cls; lbd_http_conn_state tells the watchdog where a
 * connection's request is. */
enum { LBD_CONN_HEAD = 0,	/* waiting for a request head */
       LBD_CONN_BODY,		/* the head is in, the body is coming */
       LBD_CONN_ANSWER };	/* the request is whole: being answered */
lbd_conns *lbd_http_conns_new(const lbd_config *c, lb_error *err);
/* The connections one peer address may hold (MHD's per-IP limit): its
 * client_share of max_connections, and at most max_connections_per_client
 * when that is set, so that one address never takes the last one. */
unsigned lbd_http_conns_per_client(const lbd_config *c);
void lbd_http_conns_free(lbd_conns *cs);
int lbd_http_conns_open(lbd_conns *cs);
void lbd_http_on_connection(void *cls, struct MHD_Connection *mc,
			    void **socket_context,
			    enum MHD_ConnectionNotificationCode toe);
void lbd_http_conn_state(lbd_conns *cs, struct MHD_Connection *mc, int state);
/* The connection's request was answered (or is being refused) before
 * its body was all in: close it in stages when MHD closes it. */
void lbd_http_conn_linger(lbd_conns *cs, struct MHD_Connection *mc);

/* http_linger.c: the lingering close of such connections, one thread.
 * lbd_http_linger_add duplicates fd (MHD still closes its own) and
 * drains and closes the duplicate; free closes what is left. */
typedef struct lbd_linger lbd_linger;
lbd_linger *lbd_http_linger_new(lb_error *err);
void lbd_http_linger_free(lbd_linger *l);
void lbd_http_linger_add(lbd_linger *l, int fd);

/* http_reply.c: answer a request whose body is still coming, which MHD
 * cannot queue a response for: status and the JSON error {code, msg}
 * written on the socket directly (Connection: close), r->status set; the
 * caller then returns MHD_NO, and MHD closes the connection (lingering,
 * see above). 0, or -1 when it could not be written whole. */
int lbd_http_answer_now(lbd_request *r, unsigned status, const char *code,
			const char *msg);

/* http_origin.c: 1 if the request's Host and, for a state-changing
 * method, its Origin and Sec-Fetch-Site may be served (and r->cors_origin
 * set for a cors_origins origin); else 421 or 403 is queued (*ret) and 0
 * returned. */
int lbd_http_check_origin(lbd_request *r, enum MHD_Result *ret);

/* The same verdict without an answer: 0 (served), 421 or 403. */
unsigned lbd_http_origin_status(lbd_request *r);

/* http_origin.c: 1 if r is a CORS preflight (OPTIONS with Origin and
 * Access-Control-Request-Method), answered (*ret): 204 with the
 * Access-Control-Allow-* headers for a cors_origins origin, else 403. */
int lbd_http_preflight(lbd_request *r, enum MHD_Result *ret);

/* The last message libmicrohttpd logged on this thread (why a start
 * failed); http_log.c. */
#define LBD_HTTP_MHD_MSG 256
extern _Thread_local char lbd_http_mhd_last[LBD_HTTP_MHD_MSG];
/* Set by the access handler when it returns MHD_NO after answering on
 * the socket: the logger drops MHD's next "internal error" line. */
extern _Thread_local int lbd_http_quiet_abort;

#endif
