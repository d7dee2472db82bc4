/* Animation exports of a job (sched_export.c): the tasks asked for, and
 * their encode on the worker pool. */
#ifndef LBD_SCHED_EXPORT_H
#define LBD_SCHED_EXPORT_H

#include "server/sched/sched_types.h"

/* An export asked for and not yet made, in its job's list (j->exports):
 * queued, encoding, or failed (until the failure is reported). */
typedef struct export_task {
	struct export_task *next;
	char name[64];		/* its file in the job's folder */
	lbd_export_req req;
	uint64_t order;		/* queued: first come, first encoded */
	int running;
	char *error;		/* failed: why */
} export_task;

/* The oldest queued export of a job not being deleted, when fewer than
 * max_exports encode (NULL: none to start); then, entered and left with
 * s->mu held, the encode of `t` (marked running, j referenced and counted
 * in flight by the caller). lbd_export_drop frees a job's tasks,
 * uncounting the queued ones (s->mu held: the job is being removed or
 * destroyed; s NULL: nothing to uncount). */
export_task *lbd_export_pick(lbd_sched *s, job **j);
void lbd_export_run(lbd_sched *s, job *j, export_task *t);
void lbd_export_drop(lbd_sched *s, job *j);

#endif
