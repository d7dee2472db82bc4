/* A job's subscribers and its events as they read them (sched_subs.c). */
#ifndef LBD_SCHED_SUBS_H
#define LBD_SCHED_SUBS_H

#include "server/sched/sched_types.h"

/* After a change to j, with no lock held: lbd_job_persist its status when
 * asked, settle it, free what it gave up, wake its subscribers; then drop
 * `drop` references. */
void lbd_job_changed(lbd_sched *s, job *j, int write_status, int drop);

#endif
