/* A pool of threads of its own with a bounded queue, for the work that
 * must never run on an HTTP thread and never wait behind frames: the
 * previews (preview.h) and the uploads' checks (verify.h). At most `cap`
 * tasks are taken at once (queued or running), one client at most
 * `share` of them; a task's `done` is called from the pool's thread once
 * it ran, after its place was given back, so the client it answers finds
 * room for its next one. The pool knows nothing of what it runs. */
#ifndef LBD_POOL_H
#define LBD_POOL_H

#include <stdatomic.h>
#include <stddef.h>	/* offsetof: a task back to its request */

#include "core/error.h"

typedef struct lbd_pool lbd_pool;

/* One task, in the caller's own request (the pool keeps a pointer to
 * it from submit until done was called): done and ctx, and the client
 * whose share it counts in ("" for none). */
typedef struct lbd_pool_task {
	void (*done)(void *ctx);
	void *ctx;
	char client[80];
} lbd_pool_task;

/* What the pool runs for each task, on one of its threads: `owner` as
 * given to lbd_pool_new, and the drain's flag (raised when the daemon
 * stops), for a task that can stop early. */
typedef void lbd_pool_run(void *owner, lbd_pool_task *t,
			  const atomic_int *stop);

/* Start `threads` threads taking at most `cap` tasks (>= threads), a
 * client at most `share` (share >= cap: no share). NULL with err; `what`
 * names the pool in it. */
lbd_pool *lbd_pool_new(const char *what, int threads, int cap, int share,
		       lbd_pool_run *run, void *owner, lb_error *err);

enum {
	LBD_POOL_TAKEN = 0,
	LBD_POOL_STOPPING,		/* draining: no new task */
	LBD_POOL_FULL,			/* cap tasks taken */
	LBD_POOL_SHARE			/* the client holds its share */
};

/* Take t (LBD_POOL_TAKEN) or say why not; t is the caller's again when
 * it was not taken. */
int lbd_pool_submit(lbd_pool *p, lbd_pool_task *t);

/* Tasks queued and running now. */
void lbd_pool_counts(lbd_pool *p, int *running, int *queued);

/* Refuse new tasks, raise the stop flag and wait until every task taken
 * is done (its callback returned). NULL is a no-op. */
void lbd_pool_drain(lbd_pool *p);

/* Drain, stop the threads and free. NULL is a no-op. */
void lbd_pool_free(lbd_pool *p);

#endif
