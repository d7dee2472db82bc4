/* What the scheduler shows of its jobs, copied out under its lock: job
 * views, whether a frame is ready, event subscriptions and the events
 * themselves, and the metrics. */
#include <config.h>

#include "server/sched/sched_int.h"

#include "core/utf8.h"

#include <stdlib.h>
#include <string.h>

/* ---- job views ---- */

/* Copy of a string made valid UTF-8 (core/utf8.h), or NULL for NULL;
 * *bad set when it fails. Every string of a view or an event comes
 * through here, so the documents made of them can always be built. */
static char *
dup_or_null(const char *v, int *bad)
{
	char *d = lb_utf8_dup(v);

	*bad |= v != NULL && d == NULL;
	return d;
}

static int
view_locked(const job *j, int with_spec, lbd_job_view *v)
{
	int bad = 0;

	memset(v, 0, sizeof *v);
	memcpy(v->id, j->id, sizeof v->id);
	v->name = dup_or_null(j->spec.name, &bad);
	v->status = j->status;
	v->deleting = j->deleting;
	v->done = j->done;
	v->total = j->total;
	v->created = j->created;
	v->started = j->started;
	v->finished = j->finished;
	v->error = dup_or_null(j->error, &bad);
	v->warnings = dup_or_null(j->warnings, &bad);
	v->rendered = malloc(j->total > 0 ? (size_t)j->total : 1);
	bad |= v->rendered == NULL;
	for (int f = 0; f < j->total && v->rendered != NULL; f++)
		v->rendered[f] = j->fstate[f] == FR_DONE;
	if (with_spec) {
		v->spec = lb_job_to_json(&j->spec);
		bad |= v->spec == NULL;
	}
	if (bad) {
		lbd_job_view_release(v);
		return -1;
	}
	return 0;
}

void
lbd_job_view_release(lbd_job_view *v)
{
	if (v == NULL)
		return;
	free(v->name);
	free(v->error);
	free(v->warnings);
	free(v->rendered);
	json_decref(v->spec);
	memset(v, 0, sizeof *v);
}

int
lbd_sched_job_view(lbd_sched *s, const char *id, int with_spec,
		   lbd_job_view *out)
{
	int rc = 0;
	job *j;

	pthread_mutex_lock(&s->mu);
	j = lbd_job_find(s, id);
	if (j != NULL && (!j->deleting || j->remove_pending))
		rc = view_locked(j, with_spec, out) < 0 ? -1 : 1;
	pthread_mutex_unlock(&s->mu);
	return rc;
}

int
lbd_sched_job_views(lbd_sched *s, int filter, int limit, lbd_job_view **out,
		    int *n)
{
	return lbd_sched_job_views_of(s, NULL, filter, limit, out, n);
}

int
lbd_sched_job_owner(lbd_sched *s, const char *id, const char *owner)
{
	int rc;
	job *j;

	pthread_mutex_lock(&s->mu);
	j = lbd_job_find(s, id);
	rc = j != NULL && (!j->deleting || j->remove_pending) &&
	     strcmp(j->cl->name, owner) == 0;
	pthread_mutex_unlock(&s->mu);
	return rc;
}

static int
names_asset(const lb_spec *sp, const char *id)
{
	if (sp->exemplar != NULL && strcmp(sp->exemplar, id) == 0)
		return 1;
	for (int i = 0; i < sp->n_normals; i++)
		if (sp->normals[i] != NULL && strcmp(sp->normals[i], id) == 0)
			return 1;
	for (int i = 0; i < sp->n_position && sp->position != NULL; i++)
		if (sp->position[i] != NULL && strcmp(sp->position[i], id) == 0)
			return 1;
	return 0;
}

int
lbd_sched_client_uses_asset(lbd_sched *s, const char *owner, const char *id)
{
	int rc = 0;

	pthread_mutex_lock(&s->mu);
	for (int i = 0; i < s->njobs && !rc; i++) {
		const job *j = s->jobs[i];

		rc = !j->deleting && strcmp(j->cl->name, owner) == 0 &&
		     names_asset(&j->spec, id);
	}
	pthread_mutex_unlock(&s->mu);
	return rc;
}

int
lbd_sched_job_views_of(lbd_sched *s, const char *owner, int filter,
		       int limit, lbd_job_view **out, int *n)
{
	lbd_job_view *v;
	int rc = 0;

	*out = NULL;
	*n = 0;
	pthread_mutex_lock(&s->mu);
	v = malloc(sizeof *v * (size_t)(s->njobs > 0 ? s->njobs : 1));
	if (v == NULL)
		rc = -1;
	for (int i = s->njobs - 1; i >= 0 && rc == 0; i--) {
		const job *j = s->jobs[i];

		if (j->deleting || (filter >= 0 && (int)j->status != filter) ||
		    (owner != NULL && strcmp(j->cl->name, owner) != 0))
			continue;
		if (limit > 0 && *n >= limit)
			break;
		if (view_locked(j, 0, &v[*n]) < 0)
			rc = -1;
		else
			(*n)++;
	}
	pthread_mutex_unlock(&s->mu);
	if (rc < 0 && v != NULL) {
		for (int i = 0; i < *n; i++)
			lbd_job_view_release(&v[i]);
		free(v);
		v = NULL;
		*n = 0;
	}
	*out = v;
	return rc;
}

int
lbd_sched_frame_ready(lbd_sched *s, const char *id, int f)
{
	int rc = -1;
	job *j;

	pthread_mutex_lock(&s->mu);
	j = lbd_job_find(s, id);
	if (j != NULL && !j->deleting && f >= 0 && f < j->total)
		rc = j->fstate[f] == FR_DONE;
	pthread_mutex_unlock(&s->mu);
	return rc;
}

int
lbd_sched_job_layers(lbd_sched *s, const char *id, unsigned *layers,
		     int *frames)
{
	int rc = -1;
	job *j;

	pthread_mutex_lock(&s->mu);
	j = lbd_job_find(s, id);
	if (j != NULL && !j->deleting) {
		*layers = j->spec.layers;
		*frames = j->total;
		rc = 0;
	}
	pthread_mutex_unlock(&s->mu);
	return rc;
}

/* ---- events ---- */

lbd_sub *
lbd_sched_subscribe(lbd_sched *s, const char *id, lbd_wake_fn wake, void *ctx)
{
	lbd_sub *sub;
	job *j;

	pthread_mutex_lock(&s->mu);
	j = lbd_job_find(s, id);
	if (j == NULL || j->deleting || (sub = calloc(1, sizeof *sub)) == NULL) {
		pthread_mutex_unlock(&s->mu);
		return NULL;
	}
	if (pthread_mutex_init(&sub->mu, NULL) != 0) {
		pthread_mutex_unlock(&s->mu);
		free(sub);
		return NULL;
	}
	sub->j = j;
	sub->wake = wake;
	sub->ctx = ctx;
	sub->active = 1;
	sub->refs = 1;
	sub->next = j->subs;
	j->subs = sub;
	j->refs++;
	pthread_mutex_unlock(&s->mu);
	return sub;
}

void
lbd_sched_unsubscribe(lbd_sched *s, lbd_sub *sub)
{
	if (sub == NULL)
		return;
	pthread_mutex_lock(&s->mu);
	for (lbd_sub **p = &sub->j->subs; *p != NULL; p = &(*p)->next)
		if (*p == sub) {
			*p = sub->next;
			break;
		}
	pthread_mutex_unlock(&s->mu);
	/* waits for a wake in progress; none starts after this */
	pthread_mutex_lock(&sub->mu);
	sub->active = 0;
	pthread_mutex_unlock(&sub->mu);
	pthread_mutex_lock(&s->mu);
	lbd_sub_unref(sub);
	pthread_mutex_unlock(&s->mu);
}

int
lbd_sched_event(lbd_sched *s, lbd_sub *sub, uint64_t last, lbd_event *ev,
		int *ended)
{
	job *j = sub->j;
	int rc = 0, bad = 0;

	memset(ev, 0, sizeof *ev);
	pthread_mutex_lock(&s->mu);
	*ended = j->done_emitted && last >= j->nev;
	if (last < j->nev) {
		const event *e = &j->evs[last];

		ev->id = last + 1;
		ev->type = e->type;
		ev->val = e->val;
		ev->total = j->total;
		memcpy(ev->job_id, j->id, sizeof ev->job_id);
		if (e->type == EV_DONE) {
			ev->status = j->status;
			ev->error = dup_or_null(j->error, &bad);
			ev->warnings = dup_or_null(j->warnings, &bad);
		}
		rc = bad ? -1 : 1;
	}
	pthread_mutex_unlock(&s->mu);
	if (bad)
		lbd_event_release(ev);
	return rc;
}

void
lbd_event_release(lbd_event *ev)
{
	if (ev == NULL)
		return;
	free(ev->error);
	free(ev->warnings);
	ev->error = ev->warnings = NULL;
}

/* ---- metrics ---- */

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
