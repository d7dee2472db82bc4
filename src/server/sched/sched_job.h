/* The scheduler's job records (sched_job.c): made, found, registered,
 * moved between states, given events; all under s->mu unless said
 * otherwise. */
#ifndef LBD_SCHED_JOB_H
#define LBD_SCHED_JOB_H

#include "server/sched/sched_types.h"

/* Prepared data a settled job gives up, freed after the lock is let go. */
typedef struct detached {
	lb_plan *plan;
	lb_image *ex;
	lb_guide *map;
} detached;

/* A record of spec (its contents taken, spec left lb_spec_init'ed) with
 * one reference, or NULL out of memory. */
job *lbd_job_new(const char *id, lb_spec *spec);
void lbd_job_destroy(job *j);
void lbd_job_unref(job *j);
job *lbd_job_find(lbd_sched *s, const char *id);
/* Register j for the client `name` (counted with it): 0, or -1 out of memory. */
int lbd_registry_add(lbd_sched *s, job *j, const char *name);
void lbd_registry_remove(lbd_sched *s, job *j);
void lbd_job_set_status(lbd_sched *s, job *j, lbd_status st);
void lbd_job_event(job *j, int type, int val);
/* Move a queued or running job to a terminal status. */
void lbd_job_finish_locked(lbd_sched *s, job *j, lbd_status st, const char *msg);
/* Once a job has ended, its final status is on disk and none of its
 * frames is in flight: the "done" event (1 when it was appended now),
 * and its prepared data into d. */
int lbd_job_settle_locked(lbd_sched *s, job *j, detached *d);

#endif
