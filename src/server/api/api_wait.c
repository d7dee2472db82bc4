/* Waiting without polling (RFC 7240's Prefer: wait=N, or ?wait=N, N at
 * most 60): GET /api/v1/jobs/{id} answers when the job ends, and GET
 * .../animation.{format} when the file is made, or after N seconds with
 * the answer of that moment. The connection is suspended meanwhile, so
 * it holds no HTTP thread (it still counts against max_connections, as
 * libmicrohttpd counts a suspended connection, and against
 * max_event_streams, which it shares with the event streams' room): a
 * job's waiter is resumed by the scheduler's wake (a new event of the
 * job), an animation's by a timer four times a second, and either by the
 * timer at its deadline. The handler, called again, looks once more and
 * either answers or suspends again. */
#include <config.h>

#include <errno.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "core/clock.h"
#include "server/api/api.h"

#define POLL_S 0.25	/* an animation's look again */

struct lbd_wait {
	lbd_wait *prev, *next;	/* the server's list (ws->lock) */
	lbd_waits *ws;
	lbd_sched *sched;
	struct MHD_Connection *conn;
	lbd_sub *sub;		/* a job's events (NULL: polled), set before
				 * it is listed */
	int polled;		/* an animation's: looked at by the timer */
	double deadline;	/* lb_clock_mono() */
	double next_poll;	/* polled: when to look again */
	int seconds;		/* N, for Preference-Applied */

	pthread_mutex_t lock;	/* the fields below */
	int suspended;		/* suspended, not resumed yet */
	int pending;		/* woken since the handler last looked */
	int closing;		/* the daemon is stopping: answer now */
	int finished;		/* being freed: never resume again */
};

struct lbd_waits {
	pthread_mutex_t lock;
	pthread_cond_t cond;	/* the timer's sleep */
	lbd_wait *head;
	int n;
	int max;		/* max_event_streams */
	int closed;
	int quit;
	pthread_t timer;
};

/* Resume w if (and only if) it is suspended, noting why. */
static void
poke(lbd_wait *w, int closing)
{
	pthread_mutex_lock(&w->lock);
	if (!w->finished) {
		w->pending = 1;
		if (closing)
			w->closing = 1;
		if (w->suspended) {
			w->suspended = 0;
			MHD_resume_connection(w->conn);
		}
	}
	pthread_mutex_unlock(&w->lock);
}

static void
wake(void *ctx)
{
	poke(ctx, 0);
}

/* The timer: resume the waiters whose deadline passed and the polled
 * ones due a look, then sleep until the next of either. */
static void *
timer_main(void *arg)
{
	lbd_waits *ws = arg;

	pthread_mutex_lock(&ws->lock);
	while (!ws->quit) {
		double now = lb_clock_mono(), next = now + 60;
		struct timespec t;

		for (lbd_wait *w = ws->head; w != NULL; w = w->next) {
			double due = w->polled && w->next_poll < w->deadline ?
				     w->next_poll : w->deadline;

			if (due <= now) {
				if (w->polled)
					w->next_poll = now + POLL_S;
				poke(w, 0);
				due = w->polled ? w->next_poll : now + 1;
			}
			if (due < next)
				next = due;
		}
		clock_gettime(CLOCK_MONOTONIC, &t);
		{
			double wait = next - now;
			long ns = t.tv_nsec + (long)((wait - (long)wait) * 1e9);

			t.tv_sec += (time_t)wait + ns / 1000000000L;
			t.tv_nsec = ns % 1000000000L;
		}
		/* one sleep, then look again: a signal is a new waiter */
		if (!ws->quit)
			(void)pthread_cond_timedwait(&ws->cond, &ws->lock, &t);
	}
	pthread_mutex_unlock(&ws->lock);
	return NULL;
}

int
lbd_api_waits_start(lbd_server *srv, lb_error *err)
{
	lbd_waits *ws = calloc(1, sizeof *ws);
	pthread_condattr_t ca;
	int ok = ws != NULL && pthread_mutex_init(&ws->lock, NULL) == 0;

	if (ok) {
		ok = pthread_condattr_init(&ca) == 0;
		if (ok) {
			ok = pthread_condattr_setclock(&ca, CLOCK_MONOTONIC) == 0 &&
			     pthread_cond_init(&ws->cond, &ca) == 0;
			pthread_condattr_destroy(&ca);
		}
		if (ok && pthread_create(&ws->timer, NULL, timer_main, ws) != 0) {
			pthread_cond_destroy(&ws->cond);
			ok = 0;
		}
		if (!ok)
			pthread_mutex_destroy(&ws->lock);
	}
	if (!ok) {
		free(ws);
		return lb_error_set(err, LB_EIO, NULL,
				    "cannot start the waits' timer");
	}
	ws->max = srv->cfg.max_event_streams;
	srv->waits = ws;
	return 0;
}

void
lbd_api_waits_close_all(lbd_server *srv)
{
	lbd_waits *ws = srv->waits;

	if (ws == NULL)
		return;
	pthread_mutex_lock(&ws->lock);
	ws->closed = 1;
	for (lbd_wait *w = ws->head; w != NULL; w = w->next)
		poke(w, 1);
	pthread_mutex_unlock(&ws->lock);
}

void
lbd_api_waits_stop(lbd_server *srv)
{
	lbd_waits *ws = srv->waits;

	if (ws == NULL)
		return;
	pthread_mutex_lock(&ws->lock);
	ws->quit = 1;
	pthread_cond_signal(&ws->cond);
	pthread_mutex_unlock(&ws->lock);
	pthread_join(ws->timer, NULL);
	pthread_cond_destroy(&ws->cond);
	pthread_mutex_destroy(&ws->lock);
	free(ws);
	srv->waits = NULL;
}

/* The request's end: off the list, no more wakes. */
static void
wait_free(void *p)
{
	lbd_wait *w = p;
	lbd_waits *ws = w->ws;

	if (w->sub != NULL)
		lbd_sched_unsubscribe(w->sched, w->sub);
	pthread_mutex_lock(&ws->lock);
	if (w->prev != NULL)
		w->prev->next = w->next;
	else if (ws->head == w)
		ws->head = w->next;
	if (w->next != NULL)
		w->next->prev = w->prev;
	ws->n--;
	pthread_mutex_unlock(&ws->lock);
	pthread_mutex_lock(&w->lock);
	w->finished = 1;
	pthread_mutex_unlock(&w->lock);
	pthread_mutex_destroy(&w->lock);
	free(w);
}

/* N of "Prefer: wait=N" (among other preferences: "respond-async,
 * wait=10") or of ?wait=N: 0..60; -1 none; -2 malformed. */
static int
wait_seconds(lbd_request *r, const char **what)
{
	const char *pref = lbd_header(r, "Prefer"), *q = lbd_query(r, "wait");
	const char *v = NULL;
	long n = 0;

	*what = "wait";
	if (q != NULL) {
		v = q;
	} else if (pref != NULL) {
		for (const char *p = pref; (p = strstr(p, "wait")) != NULL; p += 4) {
			const char *e = p + 4;

			if ((p == pref || strchr(" \t,;", p[-1]) != NULL) &&
			    *e == '=') {
				v = e + 1;
				*what = "Prefer";
				break;
			}
		}
		if (v == NULL)
			return -1;
	} else {
		return -1;
	}
	if (*v < '0' || *v > '9')
		return -2;
	for (; *v >= '0' && *v <= '9'; v++)
		if ((n = n * 10 + (*v - '0')) > 3600)
			return -2;
	if (*v != '\0' && strchr(" \t,;", *v) == NULL)
		return -2;
	return n > LBD_WAIT_MAX_S ? LBD_WAIT_MAX_S : (int)n;
}

int
lbd_api_wait(lbd_request *r, const char *job_id, int done,
	     enum MHD_Result *ret)
{
	lbd_server *srv = lbd_srv(r);
	lbd_wait *w = r->priv_free == wait_free ? r->priv : NULL;
	const char *what;
	int n;

	if (w == NULL) {
		if (r->priv != NULL || srv->waits == NULL)
			return 0;	/* the handler's own state, or no timer */
		n = wait_seconds(r, &what);
		if (n == -2) {
			*ret = lbd_reply_error(r, MHD_HTTP_BAD_REQUEST,
					       "bad_parameter", what,
					       "%s: wait must be a number of seconds, 0 to %d (\"Prefer: wait=10\" or ?wait=10)",
					       what, LBD_WAIT_MAX_S);
			return -1;
		}
		if (n <= 0 || done)
			return 0;
		if ((w = calloc(1, sizeof *w)) == NULL ||
		    pthread_mutex_init(&w->lock, NULL) != 0) {
			free(w);
			return 0;	/* today's answer */
		}
		w->ws = srv->waits;
		w->sched = srv->sched;
		w->conn = r->conn;
		w->seconds = n;
		w->deadline = lb_clock_mono() + n;
		w->next_poll = lb_clock_mono() + POLL_S;
		w->polled = job_id == NULL;
		/* subscribed before it is listed (a wake before then only
		 * marks it pending): the timer reads what is set here */
		if (job_id != NULL &&
		    (w->sub = lbd_sched_subscribe(srv->sched, job_id, wake, w)) == NULL) {
			pthread_mutex_destroy(&w->lock);
			free(w);
			return 0;	/* the job went meanwhile */
		}
		pthread_mutex_lock(&w->ws->lock);
		if (w->ws->closed || w->ws->n >= w->ws->max) {
			pthread_mutex_unlock(&w->ws->lock);
			if (w->sub != NULL)
				lbd_sched_unsubscribe(srv->sched, w->sub);
			pthread_mutex_destroy(&w->lock);
			free(w);
			return 0;	/* no room to wait: today's answer */
		}
		w->next = w->ws->head;
		if (w->next != NULL)
			w->next->prev = w;
		w->ws->head = w;
		w->ws->n++;
		pthread_cond_signal(&w->ws->cond);	/* a new deadline */
		pthread_mutex_unlock(&w->ws->lock);
		r->priv = w;
		r->priv_free = wait_free;
		return 2;	/* look again: an event may have come first */
	}
	if (done || lb_clock_mono() >= w->deadline)
		return 0;
	pthread_mutex_lock(&w->lock);
	if (w->closing) {
		pthread_mutex_unlock(&w->lock);
		return 0;
	}
	if (w->pending) {
		w->pending = 0;
		pthread_mutex_unlock(&w->lock);
		return 2;
	}
	w->suspended = 1;
	MHD_suspend_connection(w->conn);
	pthread_mutex_unlock(&w->lock);
	*ret = MHD_YES;
	return 1;
}

int
lbd_api_waited(const lbd_request *r)
{
	const lbd_wait *w = r->priv_free == wait_free ? r->priv : NULL;

	return w != NULL ? w->seconds : 0;
}
