/* The CLI's worker pool: a mutex-guarded counter hands out items, the first
 * failure stops the handing out. */
#include "cli/pool.h"

#include <pthread.h>
#include <stdlib.h>

typedef struct pool {
	pthread_mutex_t lock;
	int next, last;
	int status;		/* first failure's, 0 while none */
	int failed;
	lb_error err;
	lb_pool_fn fn;
	void *ctx;
	int threads;		/* asked for, before the cap at the items */
	int active;		/* items being worked on */
} pool;

/* The pool of this thread's item, for lb_pool_spare. */
static _Thread_local pool *current;

/* The next item to work on, or -1 when done or stopped. */
static int
take(pool *p)
{
	int item = -1;

	pthread_mutex_lock(&p->lock);
	if (p->status == 0 && p->next <= p->last) {
		item = p->next++;
		p->active++;
	}
	pthread_mutex_unlock(&p->lock);
	return item;
}

int
lb_pool_spare(void)
{
	pool *p = current;
	int n;

	if (p == NULL)
		return 0;
	pthread_mutex_lock(&p->lock);
	n = p->threads - p->active;
	pthread_mutex_unlock(&p->lock);
	return n > 0 ? n : 0;
}

static void *
worker(void *arg)
{
	pool *p = arg;
	int item;

	current = p;
	while ((item = take(p)) >= 0) {
		lb_error err;
		int st;

		lb_error_clear(&err);
		st = p->fn(p->ctx, item, &err);
		pthread_mutex_lock(&p->lock);
		p->active--;
		if (st == 0) {
			pthread_mutex_unlock(&p->lock);
			continue;
		}
		if (p->status == 0) {
			p->status = st;
			p->failed = item;
			p->err = err;
		}
		pthread_mutex_unlock(&p->lock);
	}
	current = NULL;
	return NULL;
}

int
lb_pool_run(int threads, int first, int last, lb_pool_fn fn, void *ctx,
	    lb_error *err, int *failed)
{
	pool p;
	pthread_t *tids = NULL;
	int started = 0, items = last - first + 1;

	if (items <= 0)
		return 0;
	p.threads = threads > 1 ? threads : 1;
	p.active = 0;
	if (threads > items)
		threads = items;
	if (threads < 1)
		threads = 1;
	if (pthread_mutex_init(&p.lock, NULL) != 0) {
		lb_error_set(err, LB_EINTERNAL, NULL,
			     "cannot initialise the worker pool");
		return 1;
	}
	p.next = first;
	p.last = last;
	p.status = 0;
	p.failed = -1;
	p.fn = fn;
	p.ctx = ctx;
	lb_error_clear(&p.err);
	if (threads > 1)
		tids = calloc((size_t)threads - 1, sizeof *tids);
	/* a thread that cannot be started leaves its share to the others */
	for (int i = 0; tids != NULL && i < threads - 1; i++) {
		if (pthread_create(&tids[i], NULL, worker, &p) != 0)
			break;
		started++;
	}
	worker(&p);
	for (int i = 0; i < started; i++)
		pthread_join(tids[i], NULL);
	free(tids);
	pthread_mutex_destroy(&p.lock);
	if (p.status != 0) {
		if (err != NULL)
			*err = p.err;
		if (failed != NULL)
			*failed = p.failed;
	}
	return p.status;
}
