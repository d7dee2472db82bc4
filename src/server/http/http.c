/* The HTTP layer of litblitd over libmicrohttpd: the daemon, the access
 * and completion callbacks, start and stop. Routing, bodies, replies and
 * the log are in the other http_*.c files. */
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

#include "core/clock.h"

/* ---- the callbacks ------------------------------------------------------ */

static lbd_request *
request_new(lbd_http *h, struct MHD_Connection *conn, const char *url,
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
	r->http = h;
	r->app = h->app.cls;
	r->conn = conn;
	r->t_start = lb_clock_mono();
	__atomic_fetch_add(&h->live_requests, 1, __ATOMIC_RELEASE);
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
	if (r->hold_free != NULL)
		r->hold_free(r->hold);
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

/* 1 if the request announces a body (Content-Length > 0 or chunked). */
static int
has_body(lbd_request *r)
{
	const char *cl = lbd_header(r, MHD_HTTP_HEADER_CONTENT_LENGTH);
	const char *te = lbd_header(r, MHD_HTTP_HEADER_TRANSFER_ENCODING);

	return te != NULL || (cl != NULL && strspn(cl, "0 \t") != strlen(cl));
}

/* 1 when a body comes in so slowly that the client holds its connection
 * without being idle: more than request_timeout seconds since the head,
 * and under BODY_MIN_RATE bytes a second over the time past that. */
static int
body_too_slow(lbd_request *r)
{
	int t = r->http->cfg->request_timeout_s;
	double elapsed = lb_clock_mono() - r->t_start;

	return t > 0 && elapsed > t + (double)r->body_total / BODY_MIN_RATE;
}

/* Check where the request comes from, answer a CORS preflight,
 * authenticate and route; 0 when an answer was queued (*ret). */
static int
admit(lbd_request *r, enum MHD_Result *ret)
{
	if (!lbd_http_check_origin(r, ret) || lbd_http_preflight(r, ret))
		return 0;
	/* a path no public route serves is authenticated before routing:
	 * without a token, 404 and 405 would tell which routes exist */
	if (r->http->app.authorize != NULL && !lbd_http_path_public(r) &&
	    !r->http->app.authorize(r, ret))
		return 0;
	r->route = lbd_http_route(r, ret);
	if (r->route == NULL)
		return 0;
	if (!r->route->public && r->http->app.authorize != NULL &&
	    !r->http->app.authorize(r, ret))
		return 0;
	return lbd_http_check_query(r, ret);
}

/* The API error code of r->body_error. */
static const char *
body_error_code(const lbd_request *r)
{
	return r->body_error == MHD_HTTP_SERVICE_UNAVAILABLE
	       ? "out_of_memory" : lbd_http_status_name((unsigned)r->body_error);
}

static enum MHD_Result
on_access(void *cls, struct MHD_Connection *conn, const char *url,
	  const char *method, const char *version, const char *upload_data,
	  size_t *upload_data_size, void **con_cls)
{
	lbd_http *h = cls;
	lbd_request *r = *con_cls;
	enum MHD_Result ret = MHD_YES;
	int early;

	(void)version;
	lbd_http_quiet_abort = 0;
	if (r == NULL) {
		r = request_new(h, conn, url, method);
		if (r == NULL)
			return MHD_NO;
		*con_cls = r;
		lbd_http_conn_state(h->conns, conn, LBD_CONN_BODY);
		/* Without a body MHD calls again at once: answer there, which
		 * keeps the connection alive. */
		if (!has_body(r))
			return MHD_YES;
		early = expects_continue(r);
		r->route = lbd_http_find_route(r);
		/* a body from a refused host or origin, or without the
		 * credentials, is not read in: answered at once, before it
		 * comes (the client may wait for "100 Continue"), and the
		 * connection closes lingering, so that a client busy sending
		 * reads the answer rather than a reset */
		if (r->route == NULL || lbd_http_origin_status(r) != 0 ||
		    (!r->route->public && h->app.credentials_ok != NULL &&
		     !h->app.credentials_ok(r))) {
			r->route = NULL;
			if (admit(r, &ret))	/* served after all */
				(void)lbd_http_body_begin(r, early, &ret);
		} else {
			(void)lbd_http_body_begin(r, early, &ret);
		}
		if (r->status != 0)
			lbd_http_conn_linger(h->conns, conn);
		return ret;
	}
	if (*upload_data_size > 0 && body_too_slow(r)) {
		lbd_log("%s %s: body too slow (%zu bytes in %.0f s; after %d s at least %d bytes/s): closing the connection",
			r->method, r->url, r->body_total,
			lb_clock_mono() - r->t_start, h->cfg->request_timeout_s,
			BODY_MIN_RATE);
		return MHD_NO;
	}
	if (r->status != 0) {	/* answered early: drop the rest */
		if (*upload_data_size == 0)
			lbd_http_conn_state(h->conns, conn, LBD_CONN_ANSWER);
		*upload_data_size = 0;
		return MHD_YES;
	}
	if (*upload_data_size > 0) {
		int rc = lbd_http_body_take(r, upload_data, *upload_data_size);

		*upload_data_size = 0;
		if (rc == 0)
			return MHD_YES;
		/* drained as far as it is: the answer now, on the socket
		 * (MHD queues none while a body comes), then a lingering
		 * close */
		lbd_http_conn_state(h->conns, conn, LBD_CONN_ANSWER);
		lbd_http_conn_linger(h->conns, conn);
		(void)lbd_http_answer_now(r, (unsigned)r->body_error,
					  body_error_code(r), r->body_msg);
		lbd_http_quiet_abort = 1;	/* MHD's "internal error" */
		return MHD_NO;
	}
	/* the whole body is in (and, after a resume, it still is) */
	lbd_http_conn_state(h->conns, conn, LBD_CONN_ANSWER);
	if (r->route == NULL && !admit(r, &ret))
		return ret;
	lbd_http_body_end(r);
	if (r->body_error)
		return lbd_reply_error(r, (unsigned)r->body_error,
				       body_error_code(r), NULL, "%s",
				       r->body_msg);
	return r->route->fn(r);
}

static void
on_completed(void *cls, struct MHD_Connection *conn, void **con_cls,
	     enum MHD_RequestTerminationCode toe)
{
	lbd_http *h = cls;
	lbd_request *r = *con_cls;
	double ms;

	if (r == NULL)
		return;
	*con_cls = NULL;
	/* a kept-alive connection now waits for its next request head */
	lbd_http_conn_state(h->conns, conn, LBD_CONN_HEAD);
	ms = (lb_clock_mono() - r->t_start) * 1e3;
	if (r->status > 0 && r->status < 600)
		__atomic_fetch_add(&h->requests[r->status], 1, __ATOMIC_RELAXED);
	if (r->status > 0 && (toe == MHD_REQUEST_TERMINATED_COMPLETED_OK ||
			      r->answered_now))
		lbd_log("%s %s %u %.1fms%s", r->method, r->url, r->status, ms,
			r->answered_now ? " (the rest of the body refused)" : "");
	else
		lbd_log("%s %s %u %.1fms (%s)", r->method, r->url, r->status, ms,
			toe == MHD_REQUEST_TERMINATED_TIMEOUT_REACHED ? "timed out" :
			toe == MHD_REQUEST_TERMINATED_CLIENT_ABORT ? "client went away" :
			toe == MHD_REQUEST_TERMINATED_DAEMON_SHUTDOWN ? "shutting down" :
			toe == MHD_REQUEST_TERMINATED_READ_ERROR ? "read error" :
			toe == MHD_REQUEST_TERMINATED_COMPLETED_OK ? "no answer" :
			"closed with an error");
	request_free(r);
	__atomic_fetch_sub(&h->live_requests, 1, __ATOMIC_RELEASE);
}


/* ---- start and stop ----------------------------------------------------- */

int
lbd_http_start(lbd_http *h, lb_error *err)
{
	const lbd_config *c = h->cfg;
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
	if (h->app.start != NULL && h->app.start(h->app.cls, err) < 0)
		return -1;
	h->conns = lbd_http_conns_new(c, err);
	if (h->conns == NULL) {
		if (h->app.stop != NULL)
			h->app.stop(h->app.cls);
		return -1;
	}
	lbd_http_mhd_last[0] = '\0';
	MHD_set_panic_func(lbd_http_mhd_panic, NULL);
	h->mhd = MHD_start_daemon(
		flags, (uint16_t)c->listen_port, NULL, NULL, on_access, h,
		MHD_OPTION_EXTERNAL_LOGGER, lbd_http_mhd_logger, NULL,
		MHD_OPTION_SOCK_ADDR, (struct sockaddr *)&ss,
		MHD_OPTION_THREAD_POOL_SIZE, pool,
		MHD_OPTION_CONNECTION_LIMIT, (unsigned)c->max_connections,
		/* one peer address cannot take all of them */
		MHD_OPTION_PER_IP_CONNECTION_LIMIT, lbd_http_conns_per_client(c),
		MHD_OPTION_CONNECTION_TIMEOUT, (unsigned)c->request_timeout_s,
		MHD_OPTION_NOTIFY_COMPLETED, on_completed, h,
		MHD_OPTION_NOTIFY_CONNECTION, lbd_http_on_connection, h->conns,
		MHD_OPTION_UNESCAPE_CALLBACK, lbd_http_unescape, NULL,
		MHD_OPTION_END);
	if (h->mhd == NULL) {
		lbd_http_conns_free(h->conns);
		h->conns = NULL;
		if (h->app.stop != NULL)
			h->app.stop(h->app.cls);
		return lb_error_set(err, LB_EIO, "listen",
				    "cannot listen on %s%s%s:%d: %s",
				    ss.ss_family == AF_INET6 ? "[" : "",
				    c->listen_host,
				    ss.ss_family == AF_INET6 ? "]" : "",
				    c->listen_port,
				    lbd_http_mhd_last[0] != '\0' ? lbd_http_mhd_last
							    : "libmicrohttpd failed to start");
	}
	return 0;
}

int
lbd_http_port(const lbd_http *h)
{
	const union MHD_DaemonInfo *di;

	if (h->mhd == NULL)
		return -1;
	di = MHD_get_daemon_info(h->mhd, MHD_DAEMON_INFO_BIND_PORT);
	return di != NULL && di->port != 0 ? di->port : h->cfg->listen_port;
}

void
lbd_http_stop(lbd_http *h)
{
	MHD_socket lfd;
	struct timespec tick = { 0, 10 * 1000000 };
	int i;

	if (h == NULL || h->mhd == NULL)
		return;
	lfd = MHD_quiesce_daemon(h->mhd);
	/* MHD_stop_daemon aborts while a connection is suspended: let the
	 * application resume its long-lived replies, and them and whatever
	 * else is in flight end on their own first */
	if (h->app.drain != NULL)
		h->app.drain(h->app.cls);
	for (i = 0; i < STOP_DRAIN_MS / 10 &&
		    __atomic_load_n(&h->live_requests, __ATOMIC_ACQUIRE) > 0; i++)
		nanosleep(&tick, NULL);
	MHD_stop_daemon(h->mhd);
	h->mhd = NULL;
	lbd_http_conns_free(h->conns);
	h->conns = NULL;
	if (h->app.stop != NULL)
		h->app.stop(h->app.cls);
	if (lfd != MHD_INVALID_SOCKET)
		close(lfd);
}

int
lbd_http_connections(lbd_http *h)
{
	return lbd_http_conns_open(h->conns);
}

/* ---- libmicrohttpd's messages ------------------------------------------ */

/* MHD's own messages (bind failures, protocol errors) go to the same log;
 * the last one of the starting thread is kept for lbd_http_start's error. */
_Thread_local char lbd_http_mhd_last[LBD_HTTP_MHD_MSG];


_Thread_local int lbd_http_quiet_abort;

void
lbd_http_mhd_logger(void *cls, const char *fm, va_list ap)
{
	va_list aq;
	size_t n;

	(void)cls;
	/* the MHD_NO after an answer written by lbd_http_answer_now is no
	 * internal error: MHD's word for it is not logged */
	if (lbd_http_quiet_abort) {
		lbd_http_quiet_abort = 0;
		if (strncmp(fm, "Application reported internal error", 35) == 0)
			return;
	}
	va_copy(aq, ap);
	if (vsnprintf(lbd_http_mhd_last, sizeof lbd_http_mhd_last, fm, aq) < 0)
		lbd_http_mhd_last[0] = '\0';
	va_end(aq);
	n = strlen(lbd_http_mhd_last);
	while (n > 0 && (lbd_http_mhd_last[n - 1] == '\n' || lbd_http_mhd_last[n - 1] == '.'))
		lbd_http_mhd_last[--n] = '\0';
	lbd_log("libmicrohttpd: %s", lbd_http_mhd_last);
}

/* MHD's fatal errors: logged, then the process ends without a core dump
 * (the state on disk is consistent at every moment). */
void
lbd_http_mhd_panic(void *cls, const char *file, unsigned int line, const char *reason)
{
	(void)cls;
	lbd_log("libmicrohttpd fatal error at %s:%u: %s", file != NULL ? file : "?",
		line, reason != NULL ? reason : "");
	_exit(1);
}
