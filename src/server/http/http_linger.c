/* Lingering close: a connection whose request was answered before its
 * body was all in is closed in stages, as RFC 9112 section 9.6 asks and
 * nginx does (lingering_close). libmicrohttpd 0.9.75 sends the answer,
 * shuts down its side for writing and closes the socket; a close with
 * unread bytes in the receive buffer, or with more of them arriving,
 * makes the kernel send a reset, and a client still sending its body
 * then often reads "connection reset by peer" instead of the answer.
 *
 * So when MHD tells that such a connection is closed (http_conn.c), the
 * socket is duplicated first (F_DUPFD_CLOEXEC: MHD's close then drops one
 * reference only; MHD removes the socket from its epoll set itself) and
 * handed here: one thread reads and drops what the client still sends
 * until it closes its side, at most LINGER_BYTES bytes and LINGER_S
 * seconds, and at most LINGER_MAX connections at once (past that a
 * connection is closed at once, as before). Only then is the socket
 * closed. */
#define _GNU_SOURCE 1	/* pipe2 */
#include <config.h>

#include "server/http/http_int.h"

#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>

#include "core/clock.h"

typedef struct lingering {
	int fd;
	double until;		/* CLOCK_MONOTONIC */
	uint64_t left;		/* bytes still read and dropped */
} lingering;

struct lbd_linger {
	pthread_mutex_t mu;
	lingering socks[LINGER_MAX];
	int n;
	int wake[2];		/* a pipe: new sockets, stop */
	int stopping;
	pthread_t thread;
};

static void
poke(lbd_linger *l)
{
	char c = 1;

	/* a full pipe has a wake-up pending already */
	(void)!write(l->wake[1], &c, 1);
}

/* Read and drop what is there; 1 when the socket is done with (the peer
 * closed, an error, the bound reached). */
static int
drain_some(lingering *g)
{
	char buf[65536];

	for (;;) {
		size_t want = g->left < sizeof buf ? (size_t)g->left : sizeof buf;
		ssize_t n;

		if (want == 0)
			return 1;
		n = recv(g->fd, buf, want, MSG_DONTWAIT);
		if (n > 0) {
			g->left -= (uint64_t)n;
			continue;
		}
		if (n < 0 && errno == EINTR)
			continue;
		return !(n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK));
	}
}

static void *
linger_main(void *arg)
{
	lbd_linger *l = arg;
	struct pollfd pf[LINGER_MAX + 1];
	lingering mine[LINGER_MAX];

	pthread_mutex_lock(&l->mu);
	while (!l->stopping) {
		int n = l->n, timeout = -1;
		double now = lb_clock_mono();

		memcpy(mine, l->socks, (size_t)n * sizeof *mine);
		pthread_mutex_unlock(&l->mu);
		pf[0].fd = l->wake[0];
		pf[0].events = POLLIN;
		for (int i = 0; i < n; i++) {
			int ms = (int)((mine[i].until - now) * 1e3) + 1;

			pf[i + 1].fd = mine[i].fd;
			pf[i + 1].events = POLLIN;
			if (timeout < 0 || ms < timeout)
				timeout = ms < 0 ? 0 : ms;
		}
		(void)poll(pf, (nfds_t)n + 1, timeout);
		if (pf[0].revents & POLLIN) {
			char buf[64];

			while (read(l->wake[0], buf, sizeof buf) > 0)
				;
		}
		now = lb_clock_mono();
		pthread_mutex_lock(&l->mu);
		/* only this thread removes entries: mine[0..n) are still
		 * l->socks[0..n), in order, with new ones after them */
		for (int i = n - 1; i >= 0; i--) {
			lingering *g = &l->socks[i];
			int done = now >= g->until;

			if (!done && (pf[i + 1].revents & (POLLIN | POLLERR | POLLHUP)))
				done = drain_some(g);
			if (done) {
				close(g->fd);
				/* the last one moves here: one at an index
				 * below i is not touched, and a new one
				 * (never polled yet) is looked at next round */
				l->socks[i] = l->socks[--l->n];
			}
		}
	}
	pthread_mutex_unlock(&l->mu);
	return NULL;
}

lbd_linger *
lbd_http_linger_new(lb_error *err)
{
	lbd_linger *l = calloc(1, sizeof *l);
	int e;

	if (l == NULL) {
		lb_error_nomem(err, "lingering close");
		return NULL;
	}
	if (pipe2(l->wake, O_CLOEXEC | O_NONBLOCK) < 0) {
		lb_error_set(err, LB_EIO, NULL,
			     "cannot create the lingering-close pipe: %s",
			     LB_STRERROR(errno));
		free(l);
		return NULL;
	}
	pthread_mutex_init(&l->mu, NULL);
	e = pthread_create(&l->thread, NULL, linger_main, l);
	if (e != 0) {
		lb_error_set(err, LB_EIO, NULL,
			     "cannot start the lingering-close thread: %s",
			     LB_STRERROR(e));
		close(l->wake[0]);
		close(l->wake[1]);
		pthread_mutex_destroy(&l->mu);
		free(l);
		return NULL;
	}
	return l;
}

void
lbd_http_linger_free(lbd_linger *l)
{
	if (l == NULL)
		return;
	pthread_mutex_lock(&l->mu);
	l->stopping = 1;
	pthread_mutex_unlock(&l->mu);
	poke(l);
	pthread_join(l->thread, NULL);
	for (int i = 0; i < l->n; i++)
		close(l->socks[i].fd);
	close(l->wake[0]);
	close(l->wake[1]);
	pthread_mutex_destroy(&l->mu);
	free(l);
}

void
lbd_http_linger_add(lbd_linger *l, int fd)
{
	int dup_fd;

	if (l == NULL || fd < 0)
		return;
	dup_fd = fcntl(fd, F_DUPFD_CLOEXEC, 0);
	if (dup_fd < 0)
		return;		/* MHD's close is all there is */
	/* the answer is out: the FIN follows it (MHD may have sent it) */
	(void)shutdown(dup_fd, SHUT_WR);
	pthread_mutex_lock(&l->mu);
	if (l->stopping || l->n == LINGER_MAX) {
		pthread_mutex_unlock(&l->mu);
		close(dup_fd);
		return;
	}
	l->socks[l->n].fd = dup_fd;
	l->socks[l->n].until = lb_clock_mono() + LINGER_S;
	l->socks[l->n].left = LINGER_BYTES;
	l->n++;
	pthread_mutex_unlock(&l->mu);
	poke(l);
}
