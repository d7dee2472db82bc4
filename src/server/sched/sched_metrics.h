/* The scheduler's metrics (sched_metrics.c, lbd_sched_stats): the bucket
 * bounds of the frame render seconds histogram. */
#ifndef LBD_SCHED_METRICS_H
#define LBD_SCHED_METRICS_H

#include "server/sched/sched_types.h"

extern const double lbd_bucket_le[NBUCKETS];

#endif
