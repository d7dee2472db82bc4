/* backend = slurm (sched_slurm.c): each running job is one Slurm job
 * array. */
#ifndef LBD_SCHED_SLURM_H
#define LBD_SCHED_SLURM_H

#include "server/sched/sched_backend.h"

extern const lbd_sched_backend lbd_backend_slurm;

#endif
