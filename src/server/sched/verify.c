/* litblitd's verification pool (verify.h): a thread pool (pool.h) whose
 * tasks are checks, each under its deadline, and their counts. */
#include "server/sched/verify.h"

#include <pthread.h>
#include <stdlib.h>
#include <string.h>

#include "core/clock.h"

/* A remembered verdict. */
typedef struct memo {
	unsigned char key[LBD_VERIFY_KEY_LEN];
	int used, rc;
	lb_error err;
} memo;

struct lbd_verifier {
	lbd_pool *pool;
	int timeout_s;
	pthread_mutex_t mu;		/* st, memo, next */
	lbd_verify_stats st;
	memo memo[LBD_VERIFY_MEMO_MAX];	/* replaced oldest first */
	size_t next;
};

/* A check on a pool thread: its deadline starts now. */
static void
run_one(void *owner, lbd_pool_task *t, const atomic_int *stop)
{
	lbd_verifier *v = owner;
	lbd_verify_req *req = (lbd_verify_req *)((char *)t -
						 offsetof(lbd_verify_req, task));
	double t0 = lb_clock_mono();
	lb_cancel c = { stop, v->timeout_s > 0 ? t0 + v->timeout_s : 0.0 };

	req->timed_out = 0;
	req->rc = req->run(t->ctx, &c);
	req->seconds = lb_clock_mono() - t0;
	if (req->rc != 0 && lb_cancel_timed_out(&c))
		req->timed_out = 1;
	pthread_mutex_lock(&v->mu);
	v->st.seconds += req->seconds;
	if (req->rc == 0)
		v->st.accepted++;
	else if (req->timed_out)
		v->st.timed_out++;
	else
		v->st.refused++;
	pthread_mutex_unlock(&v->mu);
}

lbd_verifier *
lbd_verifier_new(const lbd_config *cfg, lb_error *err)
{
	lbd_verifier *v = calloc(1, sizeof *v);
	int n = cfg->verify_threads, cap = n + cfg->verify_queue;

	if (v == NULL) {
		lb_error_nomem(err, "verification pool");
		return NULL;
	}
	if (n < 1 || cfg->verify_queue < 0) {
		lb_error_set(err, LB_EINVAL, "verify_threads",
			     "verify_threads: %d, verify_queue: %d (at least 1 and 0)",
			     n, cfg->verify_queue);
		free(v);
		return NULL;
	}
	v->timeout_s = cfg->verify_timeout_s;
	pthread_mutex_init(&v->mu, NULL);
	v->pool = lbd_pool_new("verification", n, cap,
			       lbd_config_share(cfg, cap), run_one, v, err);
	if (v->pool == NULL) {
		pthread_mutex_destroy(&v->mu);
		free(v);
		return NULL;
	}
	return v;
}

int
lbd_verifier_submit(lbd_verifier *v, lbd_verify_req *req, lb_error *err)
{
	int why = lbd_pool_submit(v->pool, &req->task), running, queued;

	if (why == LBD_POOL_TAKEN)
		return 0;
	if (why == LBD_POOL_STOPPING)
		return lb_error_set(err, LB_EIO, NULL,
				    "the server is shutting down");
	pthread_mutex_lock(&v->mu);
	v->st.busy_refused++;
	pthread_mutex_unlock(&v->mu);
	lbd_pool_counts(v->pool, &running, &queued);
	if (why == LBD_POOL_SHARE)
		return lb_error_set(err, LB_ELIMIT, NULL,
				    "this client already has its share of the uploads being checked or waiting (client_share of verify_threads + verify_queue, %d in all now), so that others keep room; retry when they are answered",
				    running + queued);
	return lb_error_set(err, LB_ELIMIT, NULL,
			    "%d uploads are being checked or waiting for a check (verify_threads + verify_queue); retry in a moment",
			    running + queued);
}

void
lbd_verifier_count_stored(lbd_verifier *v)
{
	pthread_mutex_lock(&v->mu);
	v->st.stored++;
	pthread_mutex_unlock(&v->mu);
}

int
lbd_verifier_memo_get(lbd_verifier *v, const unsigned char *key, int *rc,
		      lb_error *err)
{
	int found = 0;

	if (v == NULL)
		return 0;
	pthread_mutex_lock(&v->mu);
	for (size_t i = 0; i < LBD_VERIFY_MEMO_MAX && !found; i++)
		if (v->memo[i].used &&
		    memcmp(v->memo[i].key, key, LBD_VERIFY_KEY_LEN) == 0) {
			*rc = v->memo[i].rc;
			if (err != NULL)
				*err = v->memo[i].err;
			found = 1;
		}
	pthread_mutex_unlock(&v->mu);
	return found;
}

void
lbd_verifier_memo_put(lbd_verifier *v, const unsigned char *key, int rc,
		      const lb_error *err)
{
	memo *m = NULL;

	if (v == NULL)
		return;
	pthread_mutex_lock(&v->mu);
	for (size_t i = 0; i < LBD_VERIFY_MEMO_MAX && m == NULL; i++)
		if (v->memo[i].used &&
		    memcmp(v->memo[i].key, key, LBD_VERIFY_KEY_LEN) == 0)
			m = &v->memo[i];
	if (m == NULL) {
		m = &v->memo[v->next];
		v->next = (v->next + 1) % LBD_VERIFY_MEMO_MAX;
	}
	memcpy(m->key, key, LBD_VERIFY_KEY_LEN);
	m->used = 1;
	m->rc = rc;
	lb_error_clear(&m->err);
	if (rc != 0 && err != NULL)
		m->err = *err;
	pthread_mutex_unlock(&v->mu);
}

void
lbd_verifier_drain(lbd_verifier *v)
{
	if (v != NULL)
		lbd_pool_drain(v->pool);
}

void
lbd_verifier_free(lbd_verifier *v)
{
	if (v == NULL)
		return;
	lbd_pool_free(v->pool);
	pthread_mutex_destroy(&v->mu);
	free(v);
}

void
lbd_verifier_stats(lbd_verifier *v, lbd_verify_stats *out)
{
	pthread_mutex_lock(&v->mu);
	*out = v->st;
	pthread_mutex_unlock(&v->mu);
	lbd_pool_counts(v->pool, &out->running, &out->queued);
}
