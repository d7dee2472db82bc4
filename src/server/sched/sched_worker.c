/* The scheduler's workers (sched_worker.h): each takes the next piece of
 * work, an export (sched_export.c), a queued job to start (sched_fair.c
 * chooses whose), else the backend's turn at the running jobs (the local
 * backend renders a frame or prepares a plan). */
#include "server/sched/sched_worker.h"

#include "core/clock.h"
#include "server/log.h"
#include "server/sched/sched_backend.h"
#include "server/sched/sched_export.h"
#include "server/sched/sched_fair.h"
#include "server/sched/sched_job.h"
#include "server/sched/sched_subs.h"

enum { W_NONE = 0, W_PROMOTE, W_EXPORT };

/* Choose the next piece of work (s->mu held): an export a client waits
 * for (sched_export.c, at most max_exports at once), else start a queued
 * job when there is room (sched_fair.c chooses whose). The chosen job
 * gets a reference. W_NONE: the backend's turn. */
static int
pick(lbd_sched *s, job **out, export_task **task)
{
	job *j;

	if (s->stopping)
		return W_NONE;
	if ((*task = lbd_export_pick(s, out)) != NULL)
		return W_EXPORT;
	if ((j = lbd_fair_promote(s)) != NULL) {
		lbd_job_set_status(s, j, LBD_RUNNING);
		j->started = lb_clock_real();
		j->last_persist = j->started;
		/* the submit's "progress 0" already says this for a new job */
		if (j->nev == 0 || j->evs[j->nev - 1].type != EV_PROGRESS ||
		    j->evs[j->nev - 1].val != j->done)
			lbd_job_event(j, EV_PROGRESS, j->done);
		j->refs++;
		*out = j;
		return W_PROMOTE;
	}
	return W_NONE;
}

void *
lbd_sched_worker(void *arg)
{
	lbd_sched *s = arg;

	pthread_mutex_lock(&s->mu);
	while (!s->stopping) {
		export_task *t = NULL;
		job *j = NULL;

		switch (pick(s, &j, &t)) {
		case W_PROMOTE:
			pthread_mutex_unlock(&s->mu);
			lbd_log("job %s running", j->id);
			lbd_job_changed(s, j, 1, 1);
			pthread_mutex_lock(&s->mu);
			break;
		case W_EXPORT:
			lbd_export_run(s, j, t);
			break;
		default:
			if (s->be->work == NULL || !s->be->work(s))
				pthread_cond_wait(&s->work_cv, &s->mu);
			break;
		}
	}
	s->alive--;
	pthread_cond_broadcast(&s->idle_cv);
	pthread_mutex_unlock(&s->mu);
	return NULL;
}
