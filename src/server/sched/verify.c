/* litblitd's verification pool (verify.h): its threads, its bounded
 * queue, and each check's deadline. */
#include "server/sched/sched_int.h"
#include "server/sched/verify.h"

struct lbd_verifier {
	int timeout_s;
	int cap;			/* verify_threads + verify_queue */
	int share;			/* of cap, one client's */
	pthread_mutex_t mu;
	pthread_cond_t cv;		/* work queued, a check done, stop */
	lbd_verify_req **queue;		/* cap slots */
	lbd_verify_req **active;	/* running: nthreads slots */
	int nq;				/* queued, not started */
	int taken;			/* queued or running, `done` not yet
					 * returned: drain waits for them */
	int running;
	int stopping, draining;
	atomic_int stop;		/* raised by drain: running checks end */
	pthread_t *threads;
	int nthreads;
	lbd_verify_stats st;
};

static void
run_one(lbd_verifier *v, lbd_verify_req *req)
{
	double t0 = lb_clock_mono();
	lb_cancel c = { &v->stop, v->timeout_s > 0 ? t0 + v->timeout_s : 0.0 };

	req->timed_out = 0;
	req->rc = req->run(req->ctx, &c);
	req->seconds = lb_clock_mono() - t0;
	if (req->rc != 0 && lb_cancel_timed_out(&c))
		req->timed_out = 1;
}

static void *
worker(void *arg)
{
	lbd_verifier *v = arg;

	pthread_mutex_lock(&v->mu);
	for (;;) {
		lbd_verify_req *req;

		while (v->nq == 0 && !v->stopping)
			pthread_cond_wait(&v->cv, &v->mu);
		if (v->nq == 0)
			break;
		req = v->queue[0];
		memmove(v->queue, v->queue + 1,
			(size_t)(--v->nq) * sizeof *v->queue);
		v->active[v->running++] = req;
		pthread_mutex_unlock(&v->mu);
		run_one(v, req);
		pthread_mutex_lock(&v->mu);
		for (int i = 0; i < v->running; i++)
			if (v->active[i] == req) {
				v->active[i] = v->active[--v->running];
				break;
			}
		v->st.seconds += req->seconds;
		if (req->rc == 0)
			v->st.accepted++;
		else if (req->timed_out)
			v->st.timed_out++;
		else
			v->st.refused++;
		pthread_mutex_unlock(&v->mu);
		req->done(req->ctx);	/* req is the caller's again */
		pthread_mutex_lock(&v->mu);
		v->taken--;
		pthread_cond_broadcast(&v->cv);
	}
	pthread_mutex_unlock(&v->mu);
	return NULL;
}

lbd_verifier *
lbd_verifier_new(const lbd_config *cfg, lb_error *err)
{
	lbd_verifier *v = calloc(1, sizeof *v);
	int n = cfg->verify_threads;

	if (v == NULL || n < 1 || cfg->verify_queue < 0 ||
	    (v->queue = calloc((size_t)n + (size_t)cfg->verify_queue,
			       sizeof *v->queue)) == NULL ||
	    (v->active = calloc((size_t)n, sizeof *v->active)) == NULL ||
	    (v->threads = calloc((size_t)n, sizeof *v->threads)) == NULL) {
		if (v != NULL) {
			free(v->queue);
			free(v->active);
		}
		free(v);
		if (n < 1 || cfg->verify_queue < 0)
			lb_error_set(err, LB_EINVAL, "verify_threads",
				     "verify_threads: %d, verify_queue: %d (at least 1 and 0)",
				     n, cfg->verify_queue);
		else
			lb_error_nomem(err, "verification pool");
		return NULL;
	}
	v->timeout_s = cfg->verify_timeout_s;
	v->cap = n + cfg->verify_queue;
	v->share = lbd_config_share(cfg, v->cap);
	atomic_init(&v->stop, 0);
	pthread_mutex_init(&v->mu, NULL);
	pthread_cond_init(&v->cv, NULL);
	for (int i = 0; i < n; i++) {
		if (pthread_create(&v->threads[i], NULL, worker, v) != 0) {
			lb_error_set(err, LB_EIO, NULL,
				     "cannot start verification thread %d", i + 1);
			lbd_verifier_free(v);
			return NULL;
		}
		v->nthreads++;
	}
	return v;
}

/* The checks of client `who` queued or running (v->mu held). */
static int
client_taken(const lbd_verifier *v, const char *who)
{
	int n = 0;

	for (int i = 0; i < v->nq; i++)
		n += strcmp(v->queue[i]->client, who) == 0;
	for (int i = 0; i < v->running; i++)
		n += strcmp(v->active[i]->client, who) == 0;
	return n;
}

int
lbd_verifier_submit(lbd_verifier *v, lbd_verify_req *req, lb_error *err)
{
	int rc = 0;

	pthread_mutex_lock(&v->mu);
	if (v->stopping || v->draining) {
		rc = lb_error_set(err, LB_EIO, NULL, "the server is shutting down");
	} else if (v->nq + v->running >= v->cap) {
		v->st.busy_refused++;
		rc = lb_error_set(err, LB_ELIMIT, NULL,
				  "%d uploads are being checked or waiting for a check (verify_threads + verify_queue); retry in a moment",
				  v->nq + v->running);
	} else if (v->share < v->cap && client_taken(v, req->client) >= v->share) {
		v->st.busy_refused++;
		rc = lb_error_set(err, LB_ELIMIT, NULL,
				  "this client already has %d uploads being checked or waiting, its share of the %d the server takes at once (client_share of verify_threads + verify_queue), so that others keep room; retry when they are answered",
				  v->share, v->cap);
	} else {
		v->queue[v->nq++] = req;
		v->taken++;
		pthread_cond_signal(&v->cv);
	}
	pthread_mutex_unlock(&v->mu);
	return rc;
}

void
lbd_verifier_count_stored(lbd_verifier *v)
{
	pthread_mutex_lock(&v->mu);
	v->st.stored++;
	pthread_mutex_unlock(&v->mu);
}

void
lbd_verifier_drain(lbd_verifier *v)
{
	if (v == NULL)
		return;
	pthread_mutex_lock(&v->mu);
	v->draining = 1;
	atomic_store(&v->stop, 1);
	while (v->taken > 0)
		pthread_cond_wait(&v->cv, &v->mu);
	pthread_mutex_unlock(&v->mu);
}

void
lbd_verifier_free(lbd_verifier *v)
{
	if (v == NULL)
		return;
	lbd_verifier_drain(v);
	pthread_mutex_lock(&v->mu);
	v->stopping = 1;
	pthread_cond_broadcast(&v->cv);
	pthread_mutex_unlock(&v->mu);
	for (int i = 0; i < v->nthreads; i++)
		pthread_join(v->threads[i], NULL);
	pthread_cond_destroy(&v->cv);
	pthread_mutex_destroy(&v->mu);
	free(v->threads);
	free(v->queue);
	free(v->active);
	free(v);
}

void
lbd_verifier_stats(lbd_verifier *v, lbd_verify_stats *out)
{
	pthread_mutex_lock(&v->mu);
	*out = v->st;
	out->running = v->running;
	out->queued = v->nq;
	pthread_mutex_unlock(&v->mu);
}
