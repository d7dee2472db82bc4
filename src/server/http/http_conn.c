/* The HTTP layer's connections: how many are open (reaching
 * max_connections is logged, and so is getting below it again), and a
 * watchdog thread for two things libmicrohttpd 0.9.75 misses:
 *
 * - a request head that never completes: MHD's timeout counts idle time
 *   only, so a client trickling its request line and headers a byte a
 *   second is never idle and would hold its connection forever
 *   (slowloris). As nginx's client_header_timeout, a head must be complete
 *   within request_timeout seconds of the connection opening or of the
 *   previous answer.
 * - a client gone while its request is incomplete: when the last bytes of
 *   a cut upload and the FIN arrive together, MHD's edge-triggered epoll
 *   loop reads the bytes and never looks again, and the connection, with
 *   the partial body in memory, would linger until the idle timeout. A
 *   peek at the socket of each incomplete request sees the end of stream.
 *
 * Either way the watchdog shuts the socket down (shutdown(2), not close:
 * the socket stays MHD's) and MHD, woken, closes the connection.
 *
 * A connection answered before its request body was all in is marked
 * (lbd_http_conn_linger) and, when MHD closes it, handed to the
 * lingering close (http_linger.c). */
#include <config.h>

#include "server/http/http_int.h"

#include <errno.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <time.h>

#include "core/clock.h"

#define WATCH_EVERY_MS 500
/* A head is late this long after request_timeout: a connection that sent
 * nothing at all is MHD's to close as idle (at request_timeout exactly),
 * so only the trickling ones are this file's, and its log line is true. */
#define HEAD_GRACE_S 1.0

/* One open connection; its socket_context. Under conns.mu. */
typedef struct conn {
	struct conn *prev, *next;
	MHD_socket fd;
	double since;		/* CLOCK_MONOTONIC: in this state since */
	int state;		/* LBD_CONN_HEAD, _BODY, _ANSWER */
	int eof;		/* sweeps in a row that saw the peer's end */
	int reaped;		/* shut down by the watchdog */
	int linger;		/* answered before its body was in */
} conn;

struct lbd_conns {
	pthread_mutex_t mu;
	pthread_cond_t cv;	/* CLOCK_MONOTONIC; signalled at stop */
	conn *head;
	int open;
	int limit;		/* max_connections */
	int at_limit;		/* "limit reached" logged, "below" not yet */
	int head_timeout_s;	/* request_timeout; 0 = none */
	int stopping;
	pthread_t watchdog;
	int watchdog_started;
	lbd_linger *linger;	/* lingering closes (http_linger.c) */
};

/* 1 when the peer has closed its side: a request that is not complete
 * yet can never be. Pending bytes (MHD reads them) are not an end. */
static int
peer_closed(MHD_socket fd)
{
	char c;

	return recv(fd, &c, 1, MSG_PEEK | MSG_DONTWAIT) == 0;
}

static void *
watchdog_main(void *arg)
{
	lbd_conns *cs = arg;
	struct timespec t;

	pthread_mutex_lock(&cs->mu);
	while (!cs->stopping) {
		double now;
		int late = 0;

		clock_gettime(CLOCK_MONOTONIC, &t);
		t.tv_nsec += WATCH_EVERY_MS * 1000000L;
		if (t.tv_nsec >= 1000000000L) {
			t.tv_sec++;
			t.tv_nsec -= 1000000000L;
		}
		(void)pthread_cond_timedwait(&cs->cv, &cs->mu, &t);
		if (cs->stopping)
			break;
		now = lb_clock_mono();
		/* The entry of a connection is removed (under mu) before MHD
		 * closes its socket, so every fd here is still that
		 * connection's. */
		for (conn *c = cs->head; c != NULL; c = c->next) {
			int head_late;

			if (c->reaped || c->state == LBD_CONN_ANSWER)
				continue;
			head_late = c->state == LBD_CONN_HEAD &&
				    cs->head_timeout_s > 0 &&
				    now - c->since > cs->head_timeout_s +
						     HEAD_GRACE_S;
			/* the end seen twice, half a second apart, in the same
			 * state: not a request whose last bytes MHD is just
			 * taking in */
			c->eof = peer_closed(c->fd) ? c->eof + 1 : 0;
			if (head_late || c->eof >= 2) {
				(void)shutdown(c->fd, SHUT_RDWR);
				c->reaped = 1;
				late += head_late;
			}
		}
		if (late > 0) {
			pthread_mutex_unlock(&cs->mu);
			lbd_log("closed %d connection%s whose request head did not arrive within %d s (request_timeout)",
				late, late == 1 ? "" : "s", cs->head_timeout_s);
			pthread_mutex_lock(&cs->mu);
		}
	}
	pthread_mutex_unlock(&cs->mu);
	return NULL;
}

unsigned
lbd_http_conns_per_client(const lbd_config *c)
{
	int share = lbd_config_share(c, c->max_connections);

	if (c->max_connections_per_client > 0 &&
	    (share <= 0 || c->max_connections_per_client < share))
		share = c->max_connections_per_client;
	return share > 0 ? (unsigned)share : 0;
}

lbd_conns *
lbd_http_conns_new(const lbd_config *c, lb_error *err)
{
	pthread_condattr_t ca;
	lbd_conns *cs = calloc(1, sizeof *cs);
	int e;

	if (cs == NULL) {
		lb_error_nomem(err, "connection table");
		return NULL;
	}
	cs->limit = c->max_connections;
	cs->head_timeout_s = c->request_timeout_s;
	cs->linger = lbd_http_linger_new(err);
	if (cs->linger == NULL) {
		free(cs);
		return NULL;
	}
	pthread_mutex_init(&cs->mu, NULL);
	pthread_condattr_init(&ca);
	pthread_condattr_setclock(&ca, CLOCK_MONOTONIC);
	pthread_cond_init(&cs->cv, &ca);
	pthread_condattr_destroy(&ca);
	e = pthread_create(&cs->watchdog, NULL, watchdog_main, cs);
	if (e != 0) {
		char buf[128];

		lb_error_set(err, LB_EIO, NULL,
			     "cannot start the connection watchdog thread: %s",
			     lb_strerror(e, buf, sizeof buf));
		lbd_http_conns_free(cs);
		return NULL;
	}
	cs->watchdog_started = 1;
	return cs;
}

void
lbd_http_conns_free(lbd_conns *cs)
{
	if (cs == NULL)
		return;
	if (cs->watchdog_started) {
		pthread_mutex_lock(&cs->mu);
		cs->stopping = 1;
		pthread_cond_signal(&cs->cv);
		pthread_mutex_unlock(&cs->mu);
		pthread_join(cs->watchdog, NULL);
	}
	/* MHD_stop_daemon has closed every connection: the list is empty */
	while (cs->head != NULL) {
		conn *c = cs->head;

		cs->head = c->next;
		free(c);
	}
	lbd_http_linger_free(cs->linger);
	pthread_cond_destroy(&cs->cv);
	pthread_mutex_destroy(&cs->mu);
	free(cs);
}

int
lbd_http_conns_open(lbd_conns *cs)
{
	int n;

	if (cs == NULL)
		return 0;
	pthread_mutex_lock(&cs->mu);
	n = cs->open;
	pthread_mutex_unlock(&cs->mu);
	return n;
}

void
lbd_http_on_connection(void *cls, struct MHD_Connection *mc,
		       void **socket_context,
		       enum MHD_ConnectionNotificationCode toe)
{
	lbd_conns *cs = cls;
	conn *c = *socket_context;
	int open, limit = cs->limit, said = 0;

	if (toe == MHD_CONNECTION_NOTIFY_STARTED) {
		const union MHD_ConnectionInfo *ci =
			MHD_get_connection_info(mc,
						MHD_CONNECTION_INFO_CONNECTION_FD);

		/* without memory for its entry a connection is only counted:
		 * it keeps MHD's idle timeout */
		c = ci != NULL ? calloc(1, sizeof *c) : NULL;
		pthread_mutex_lock(&cs->mu);
		open = ++cs->open;
		if (c != NULL) {
			c->fd = ci->connect_fd;
			c->since = lb_clock_mono();
			c->state = LBD_CONN_HEAD;
			c->next = cs->head;
			if (cs->head != NULL)
				cs->head->prev = c;
			cs->head = c;
		}
		if (open >= limit && !cs->at_limit)
			said = cs->at_limit = 1;
		pthread_mutex_unlock(&cs->mu);
		*socket_context = c;
		if (said)
			lbd_log("connection limit reached: %d connections open (max_connections); new ones wait in the listen queue until one closes",
				open);
		return;
	}
	pthread_mutex_lock(&cs->mu);
	open = --cs->open;
	if (c != NULL) {
		if (c->prev != NULL)
			c->prev->next = c->next;
		else
			cs->head = c->next;
		if (c->next != NULL)
			c->next->prev = c->prev;
	}
	if (cs->at_limit && open <= limit - limit / 10 - 1) {
		cs->at_limit = 0;
		said = 1;
	}
	pthread_mutex_unlock(&cs->mu);
	/* MHD closes the socket after this: a duplicate lingers */
	if (c != NULL && c->linger && !c->reaped)
		lbd_http_linger_add(cs->linger, c->fd);
	free(c);
	*socket_context = NULL;
	if (said)
		lbd_log("below the connection limit again: %d of %d connections open",
			open, limit);
}

/* The record lbd_http_on_connection made for MHD connection mc, or NULL. */
static conn *
conn_of(struct MHD_Connection *mc)
{
	const union MHD_ConnectionInfo *ci =
		MHD_get_connection_info(mc, MHD_CONNECTION_INFO_SOCKET_CONTEXT);

	return ci != NULL ? ci->socket_context : NULL;
}

void
lbd_http_conn_state(lbd_conns *cs, struct MHD_Connection *mc, int state)
{
	conn *c = conn_of(mc);

	if (cs == NULL || c == NULL)
		return;
	pthread_mutex_lock(&cs->mu);
	if (c->state != state) {
		c->state = state;
		c->since = lb_clock_mono();
		c->eof = 0;
	}
	pthread_mutex_unlock(&cs->mu);
}

void
lbd_http_conn_linger(lbd_conns *cs, struct MHD_Connection *mc)
{
	conn *c = conn_of(mc);

	if (cs == NULL || c == NULL)
		return;
	pthread_mutex_lock(&cs->mu);
	c->linger = 1;
	pthread_mutex_unlock(&cs->mu);
}
