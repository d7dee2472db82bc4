/* The checks of a submission (sched_check.c): lbd_sched_check, the cost
 * budget, and the job's assets in the store. */
#ifndef LBD_SCHED_CHECK_H
#define LBD_SCHED_CHECK_H

#include "server/sched/sched_types.h"

#define FRAME_LIMIT 10000	/* four-digit frame file names */

/* lbd_sched_check, the cost budget, and the job's assets in the store
 * (present; a PNG normal map in color; the exemplar's normal map one
 * litblit reads, of the exemplar's size). 0, or -1 with err. */
int lbd_sched_check_limits(lbd_sched *s, const lb_spec *spec, lb_error *err);

#endif
