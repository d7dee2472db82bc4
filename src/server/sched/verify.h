/* The verification pool of litblitd: uploads (POST /api/v1/assets, the
 * files of a multipart job or preview) are checked, every chunk of an
 * EXR decoded, on verify_threads threads of their own, never on an HTTP
 * thread. At most verify_threads + verify_queue checks are taken at once;
 * one more is refused (the caller answers 429). Each check runs under a
 * deadline of verify_timeout seconds from its start, handed to it as an
 * lb_cancel, whose flag is also raised when the daemon stops. The pool
 * (pool.h) knows nothing of what it checks: the caller gives the
 * function. */
#ifndef LBD_VERIFY_H
#define LBD_VERIFY_H

#include <stdint.h>

#include "core/cancel.h"
#include "core/error.h"
#include "server/conf.h"
#include "server/sched/pool.h"

typedef struct lbd_verifier lbd_verifier;

/* One check asked for. The caller fills run (called on a pool thread
 * with task.ctx and the deadline; its return is the result: 0 accepted,
 * -1 refused, with the caller's own error in its ctx), task.done (called
 * from the pool's thread once run returned), task.ctx and task.client
 * (lbd_auth_client: its share). The verifier sets timed_out (run
 * stopped at the deadline: lb_cancel_check said so) and seconds; it
 * touches the request no more once `done` was called. */
typedef struct lbd_verify_req {
	int (*run)(void *ctx, const lb_cancel *cancel);
	lbd_pool_task task;	/* done, ctx (run's too) and the client */
	/* results */
	int rc;
	int timed_out;
	double seconds;
} lbd_verify_req;

/* Start cfg->verify_threads threads. NULL with err. */
lbd_verifier *lbd_verifier_new(const lbd_config *cfg, lb_error *err);

/* Take req (0), or -1 with err: LB_ELIMIT when verify_threads +
 * verify_queue checks are taken, or req->client's share of them
 * (client_share), LB_EIO when stopping. */
int lbd_verifier_submit(lbd_verifier *v, lbd_verify_req *req, lb_error *err);

/* Count an upload answered without a check: its bytes were stored (and
 * checked) before. For /metrics. */
void lbd_verifier_count_stored(lbd_verifier *v);

/* A memo of the verdicts of checks that depend only on immutable
 * bytes and a few settings (the exemplar's normal map decoded by its
 * exemplar_guide: sched_assets.h, lbd_exn_memo_key), so that the same
 * file with the same settings is decoded once: LBD_VERIFY_MEMO_MAX of
 * them (about 0.5 KiB each), the oldest replaced first. The caller
 * remembers only verdicts on the file (not "out of memory").
 * lbd_verifier_memo_get: 1 with the verdict (*rc 0 accepted, -1 refused
 * with *err, when err is not NULL), or 0 when none is remembered.
 * Thread-safe; v NULL: nothing is remembered. */
#define LBD_VERIFY_KEY_LEN 32
#define LBD_VERIFY_MEMO_MAX 256
int lbd_verifier_memo_get(lbd_verifier *v, const unsigned char *key, int *rc,
			  lb_error *err);
void lbd_verifier_memo_put(lbd_verifier *v, const unsigned char *key, int rc,
			   const lb_error *err);

/* Refuse new checks, stop those running (their cancel's flag) and wait
 * until every check taken is done (its callback called). NULL is a
 * no-op. */
void lbd_verifier_drain(lbd_verifier *v);

/* Stop the threads; after lbd_verifier_drain. NULL is a no-op. */
void lbd_verifier_free(lbd_verifier *v);

/* For /metrics. */
typedef struct lbd_verify_stats {
	uint64_t accepted, refused, timed_out;	/* checks run, by result */
	uint64_t busy_refused;	/* not taken: the pool was full, or the
				 * client's share of it */
	uint64_t stored;	/* answered from the store, not checked */
	double seconds;		/* the checks' wall time, summed */
	int running, queued;
} lbd_verify_stats;

void lbd_verifier_stats(lbd_verifier *v, lbd_verify_stats *out);

#endif
