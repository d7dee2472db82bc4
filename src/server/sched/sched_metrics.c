/* The scheduler's metrics (sched.h, lbd_sched_stats), for /metrics and
 * /readyz. */
#include "server/sched/sched_metrics.h"

#include <string.h>

const double lbd_bucket_le[NBUCKETS] = {
	0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5, 5.0, 10.0
};

void
lbd_sched_stats(lbd_sched *s, lbd_stats *out)
{
	uint64_t cum = 0;

	memset(out, 0, sizeof *out);
	pthread_mutex_lock(&s->mu);
	for (int i = 0; i < LBD_NSTATUS; i++)
		out->jobs[i] = s->count[i];
	out->frames_rendered = s->frames_rendered;
	for (int i = 0; i < s->njobs; i++) {
		const job *j = s->jobs[i];

		if (!lbd_status_terminal(j->status))
			out->queue_depth += j->total - j->done - j->running;
	}
	out->workers = s->nthreads;
	out->busy = s->busy;
	out->nbuckets = NBUCKETS;
	for (int b = 0; b < NBUCKETS; b++) {
		cum += s->hist[b];
		out->bucket_le[b] = lbd_bucket_le[b];
		out->bucket_count[b] = cum;
	}
	out->render_seconds_sum = s->render_sum;
	out->render_count = s->render_count;
	pthread_mutex_unlock(&s->mu);
}
