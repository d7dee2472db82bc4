/* Start-up (sched_recover.c): every job folder of the state dir back
 * into the registry, unfinished ones resumed from the frames on disk. */
#ifndef LBD_SCHED_RECOVER_H
#define LBD_SCHED_RECOVER_H

#include "server/sched/sched_types.h"

/* With s->mu held (let go while a job's status is written): 0, or -1
 * with err when the state dir cannot be listed. */
int lbd_sched_recover(lbd_sched *s, lb_error *err);

#endif
