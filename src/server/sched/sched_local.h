/* backend = local (sched_local.c): the workers render the frames. */
#ifndef LBD_SCHED_LOCAL_H
#define LBD_SCHED_LOCAL_H

#include "server/sched/sched_backend.h"

extern const lbd_sched_backend lbd_backend_local;

#endif
