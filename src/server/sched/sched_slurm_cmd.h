/* The Slurm commands of backend = slurm (sched_slurm_cmd.c), run without
 * s->mu. */
#ifndef LBD_SCHED_SLURM_CMD_H
#define LBD_SCHED_SLURM_CMD_H

#include <stddef.h>

#include "server/sched/sched_types.h"

/* Write worker.json (the spec with the store's absolute asset paths) and
 * slurm.sh into j's folder and submit them as `sbatch --parsable
 * --array=0-K`; the array's job id into id. 0, or -1 with err. */
int lbd_slurm_submit(lbd_sched *s, const job *j, char *id, size_t cap,
		     lb_error *err);
/* scancel the job id; a failure is logged. */
void lbd_slurm_scancel(lbd_sched *s, const char *slurm_id);
/* The first bad task state of the array in *bad ("" = none), whether
 * any task is still queued or running. -1 when squeue did not answer. */
int lbd_slurm_array_state(lbd_sched *s, const char *id, char *bad, size_t cap,
			  int *live);

#endif
