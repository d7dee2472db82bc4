/* litblitd's thread pools (pool.h): the threads, the bounded queue, the
 * clients' shares and the drain. */
#include "server/sched/pool.h"

#include <pthread.h>
#include <stdlib.h>
#include <string.h>

struct lbd_pool {
	int cap, share;
	lbd_pool_run *run;
	void *owner;
	pthread_mutex_t mu;
	pthread_cond_t cv;		/* work queued, a task done, stop */
	lbd_pool_task **queue;		/* cap slots */
	lbd_pool_task **active;		/* running: nthreads slots */
	int nq, running;
	int pending;			/* taken, `done` not yet returned */
	int stopping, draining;
	atomic_int stop;		/* raised by drain */
	pthread_t *threads;
	int nthreads;
};

static void
drop_active(lbd_pool *p, const lbd_pool_task *t)
{
	for (int i = 0; i < p->running; i++)
		if (p->active[i] == t) {
			p->active[i] = p->active[--p->running];
			return;
		}
}

static void *
worker(void *arg)
{
	lbd_pool *p = arg;

	pthread_mutex_lock(&p->mu);
	for (;;) {
		lbd_pool_task *t;

		while (p->nq == 0 && !p->stopping)
			pthread_cond_wait(&p->cv, &p->mu);
		if (p->nq == 0)
			break;
		t = p->queue[0];
		memmove(p->queue, p->queue + 1,
			(size_t)(--p->nq) * sizeof *p->queue);
		p->active[p->running++] = t;
		pthread_mutex_unlock(&p->mu);
		p->run(p->owner, t, &p->stop);
		/* the place is free before the client hears back */
		pthread_mutex_lock(&p->mu);
		drop_active(p, t);
		pthread_mutex_unlock(&p->mu);
		t->done(t->ctx);	/* t is the caller's again */
		pthread_mutex_lock(&p->mu);
		p->pending--;
		pthread_cond_broadcast(&p->cv);
	}
	pthread_mutex_unlock(&p->mu);
	return NULL;
}

lbd_pool *
lbd_pool_new(const char *what, int threads, int cap, int share,
	     lbd_pool_run *run, void *owner, lb_error *err)
{
	lbd_pool *p;

	if (threads < 1 || cap < threads) {
		lb_error_set(err, LB_EINVAL, NULL,
			     "%s: %d threads and %d places (at least 1, and a place a thread)",
			     what, threads, cap);
		return NULL;
	}
	if ((p = calloc(1, sizeof *p)) == NULL ||
	    (p->queue = calloc((size_t)cap, sizeof *p->queue)) == NULL ||
	    (p->active = calloc((size_t)threads, sizeof *p->active)) == NULL ||
	    (p->threads = calloc((size_t)threads, sizeof *p->threads)) == NULL) {
		if (p != NULL) {
			free(p->queue);
			free(p->active);
		}
		free(p);
		lb_error_nomem(err, what);
		return NULL;
	}
	p->cap = cap;
	p->share = share;
	p->run = run;
	p->owner = owner;
	atomic_init(&p->stop, 0);
	pthread_mutex_init(&p->mu, NULL);
	pthread_cond_init(&p->cv, NULL);
	for (int i = 0; i < threads; i++) {
		if (pthread_create(&p->threads[i], NULL, worker, p) != 0) {
			lb_error_set(err, LB_EIO, NULL, "cannot start %s thread %d",
				     what, i + 1);
			lbd_pool_free(p);
			return NULL;
		}
		p->nthreads++;
	}
	return p;
}

/* The tasks of client `who` queued or running (p->mu held). */
static int
client_taken(const lbd_pool *p, const char *who)
{
	int n = 0;

	for (int i = 0; i < p->nq; i++)
		n += strcmp(p->queue[i]->client, who) == 0;
	for (int i = 0; i < p->running; i++)
		n += strcmp(p->active[i]->client, who) == 0;
	return n;
}

int
lbd_pool_submit(lbd_pool *p, lbd_pool_task *t)
{
	int rc = LBD_POOL_TAKEN;

	pthread_mutex_lock(&p->mu);
	if (p->stopping || p->draining)
		rc = LBD_POOL_STOPPING;
	else if (p->nq + p->running >= p->cap)
		rc = LBD_POOL_FULL;
	else if (p->share < p->cap && t->client[0] != '\0' &&
		 client_taken(p, t->client) >= p->share)
		rc = LBD_POOL_SHARE;
	else {
		p->queue[p->nq++] = t;
		p->pending++;
		pthread_cond_signal(&p->cv);
	}
	pthread_mutex_unlock(&p->mu);
	return rc;
}

void
lbd_pool_counts(lbd_pool *p, int *running, int *queued)
{
	pthread_mutex_lock(&p->mu);
	*running = p->running;
	*queued = p->nq;
	pthread_mutex_unlock(&p->mu);
}

void
lbd_pool_drain(lbd_pool *p)
{
	if (p == NULL)
		return;
	pthread_mutex_lock(&p->mu);
	p->draining = 1;
	atomic_store(&p->stop, 1);
	while (p->pending > 0)
		pthread_cond_wait(&p->cv, &p->mu);
	pthread_mutex_unlock(&p->mu);
}

void
lbd_pool_free(lbd_pool *p)
{
	if (p == NULL)
		return;
	lbd_pool_drain(p);
	pthread_mutex_lock(&p->mu);
	p->stopping = 1;
	pthread_cond_broadcast(&p->cv);
	pthread_mutex_unlock(&p->mu);
	for (int i = 0; i < p->nthreads; i++)
		pthread_join(p->threads[i], NULL);
	pthread_cond_destroy(&p->cv);
	pthread_mutex_destroy(&p->mu);
	free(p->threads);
	free(p->queue);
	free(p->active);
	free(p);
}
