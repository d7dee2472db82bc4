/* What renders a running job's frames: a table of functions, one per
 * backend (config "backend"): lbd_backend_local (sched_local.h, the
 * workers render them) and lbd_backend_slurm (sched_slurm.h, one Slurm
 * job array per job). The scheduler (sched_life.c, sched_worker.c,
 * sched_status.c, sched_recover.c) calls only these; what a backend keeps
 * is its own: s->be_state (made by init) and each job's j->be (one
 * malloc'd block, freed with the job). A NULL entry is a backend with
 * nothing to do at that point. */
#ifndef LBD_SCHED_BACKEND_H
#define LBD_SCHED_BACKEND_H

#include <stddef.h>

#include <jansson.h>

#include "core/error.h"
#include "server/sched/sched_types.h"

/* What a cancel must still run once s->mu is let go (cancel_now). */
typedef struct lbd_backend_cancel {
	char id[32];
} lbd_backend_cancel;

typedef struct lbd_sched_backend {
	const char *name;
	/* Its state, before the jobs are recovered: 0, or -1 with err. */
	int (*init)(lbd_sched *s, lb_error *err);
	/* Its threads, once the workers run: 0, or -1 with err. */
	int (*start)(lbd_sched *s, lb_error *err);
	/* Once s->stopping is set: end its threads. */
	void (*stop)(lbd_sched *s);
	/* Free s->be_state (after stop, or when start failed). */
	void (*free)(lbd_sched *s);
	/* A recovered job's status.json: what the backend wrote into it
	 * (s->mu held, j not yet registered). */
	void (*recover)(lbd_sched *s, job *j, const json_t *status);
	/* Its fields of j's status.json into doc (s->mu held): 0, or -1 out
	 * of memory. */
	int (*status)(const job *j, json_t *doc);
	/* j, queued or running, was canceled or deleted (s->mu held): stop
	 * what renders it without waiting: 0, or 1 when that could not be
	 * queued (out of memory) and `now` is to be run with cancel_now once
	 * s->mu is let go. */
	int (*cancel)(lbd_sched *s, job *j, lbd_backend_cancel *now);
	void (*cancel_now)(lbd_sched *s, const lbd_backend_cancel *now);
	/* A worker's turn at the running jobs (entered and left with s->mu
	 * held; it may let it go meanwhile): 1 when it did a piece of work,
	 * 0 when there was none (the worker then waits for work_cv). */
	int (*work)(lbd_sched *s);
} lbd_sched_backend;

#endif
