/* The scheduler's job records: made and freed, the registry, state
 * changes and events (all under s->mu unless said otherwise). */
#include "server/sched/sched_job.h"

#include <limits.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "core/clock.h"
#include "core/utf8.h"
#include "server/log.h"
#include "server/sched/sched_fair.h"

job *
lbd_job_new(const char *id, lb_spec *spec)
{
	job *j = calloc(1, sizeof *j);

	if (j == NULL)
		return NULL;
	if (spec->frames < 1 ||
	    (j->fstate = calloc((size_t)spec->frames, 1)) == NULL ||
	    pthread_mutex_init(&j->pmu, NULL) != 0) {
		free(j->fstate);
		free(j);
		return NULL;
	}
	memcpy(j->id, id, LBD_JOB_ID_LEN + 1);
	j->spec = *spec;	/* takes its heap contents */
	lb_spec_init(spec);
	j->total = j->spec.frames;
	j->last_layer = LB_LAYER_FINAL;
	if (!(j->spec.layers & LB_LAYER_BIT(LB_LAYER_FINAL)))
		for (int l = 0; l < LB_NLAYERS; l++)
			if (j->spec.layers & LB_LAYER_BIT(l))
				j->last_layer = (lb_layer)l;
	j->refs = 1;
	return j;
}

void
lbd_job_destroy(job *j)
{
	lb_plan_free(j->plan);
	lb_guide_free(j->map);
	lb_image_free(j->ex);
	lb_spec_free(&j->spec);
	free(j->fstate);
	free(j->evs);
	free(j->error);
	free(j->fail_pending);
	free(j->warnings);
	free(j->be);
	pthread_mutex_destroy(&j->pmu);
	free(j);
}

void
lbd_job_unref(job *j)
{
	if (--j->refs == 0)
		lbd_job_destroy(j);
}

job *
lbd_job_find(lbd_sched *s, const char *id)
{
	if (id == NULL)
		return NULL;
	for (int i = 0; i < s->njobs; i++)
		if (strcmp(s->jobs[i]->id, id) == 0)
			return s->jobs[i];
	return NULL;
}

int
lbd_registry_add(lbd_sched *s, job *j, const char *name)
{
	if (s->njobs == s->capjobs) {
		int nc = s->capjobs ? s->capjobs * 2 : 64;
		job **nj;

		if (nc > INT_MAX / 2 ||
		    (nj = realloc(s->jobs, (size_t)nc * sizeof *nj)) == NULL)
			return -1;
		s->jobs = nj;
		s->capjobs = nc;
	}
	if ((j->cl = lbd_client_get(s, name)) == NULL)
		return -1;
	j->order = ++s->next_order;
	s->jobs[s->njobs++] = j;
	s->count[j->status]++;
	j->cl->running += j->status == LBD_RUNNING;
	return 0;
}

void
lbd_registry_remove(lbd_sched *s, job *j)
{
	for (int i = 0; i < s->njobs; i++)
		if (s->jobs[i] == j) {
			memmove(s->jobs + i, s->jobs + i + 1,
				(size_t)(s->njobs - i - 1) * sizeof *s->jobs);
			s->njobs--;
			s->count[j->status]--;
			j->cl->running -= j->status == LBD_RUNNING;
			lbd_client_put(s, j->cl);
			j->cl = NULL;
			return;
		}
}

void
lbd_job_set_status(lbd_sched *s, job *j, lbd_status st)
{
	s->count[j->status]--;
	if (j->cl != NULL)
		j->cl->running += (st == LBD_RUNNING) - (j->status == LBD_RUNNING);
	if (st == LBD_CANCELED)
		atomic_store(&j->stop, 1);	/* its frames in flight stop */
	j->status = st;
	s->count[st]++;
	j->ver++;
	pthread_cond_broadcast(&s->work_cv);
}

/* An event that cannot be stored for lack of memory is dropped: the
 * status document stays right and SSE clients see the next one. */
void
lbd_job_event(job *j, int type, int val)
{
	if (j->nev == j->evcap) {
		size_t nc = j->evcap ? j->evcap * 2 : 16;
		event *ne = nc < SIZE_MAX / sizeof *ne ?
			    realloc(j->evs, nc * sizeof *ne) : NULL;

		if (ne == NULL)
			return;
		j->evs = ne;
		j->evcap = nc;
	}
	j->evs[j->nev].type = type;
	j->evs[j->nev].val = val;
	j->nev++;
}

/* Move a queued or running job to a terminal status. */
void
lbd_job_finish_locked(lbd_sched *s, job *j, lbd_status st, const char *msg)
{
	lbd_job_set_status(s, j, st);
	j->finished = lb_clock_real();
	j->final_persisted = 0;
	free(j->error);
	j->error = lb_utf8_dup(msg);	/* valid UTF-8 for every document */
	switch (st) {
	case LBD_SUCCEEDED:
		lbd_log("job %s succeeded (%d frames in %.1f s)", j->id,
			j->total, j->finished - (j->started > 0 ? j->started :
						 j->created));
		break;
	case LBD_FAILED:
		lbd_log("job %s failed: %s", j->id, msg ? msg : "");
		break;
	default:
		lbd_log("job %s canceled (%d of %d frames rendered)", j->id,
			j->done, j->total);
		break;
	}
}


/* Once a job has ended, its final status is on disk and none of its frames
 * is in flight: the "done" event, and its prepared data goes. */
int
lbd_job_settle_locked(lbd_sched *s, job *j, detached *d)
{
	int emitted = 0;

	if (!lbd_status_terminal(j->status) || j->inflight > 0)
		return 0;
	if (j->final_persisted && !j->done_emitted) {
		lbd_job_event(j, EV_DONE, 0);
		j->done_emitted = 1;
		emitted = 1;
	}
	d->plan = j->plan;
	d->ex = j->ex;
	d->map = j->map;
	j->plan = NULL;
	j->ex = NULL;
	j->map = NULL;
	pthread_cond_broadcast(&s->idle_cv);
	return emitted;
}
