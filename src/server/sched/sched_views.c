/* What the scheduler shows of its jobs, copied out under its lock: job
 * views, whose a job is, whether a frame is ready; the events are in
 * sched_subs.c, the metrics in sched_metrics.c. */
#include <config.h>

#include "server/sched/sched_views.h"

#include <stdlib.h>
#include <string.h>

#include "core/utf8.h"
#include "io/job.h"
#include "server/sched/sched_job.h"

/* ---- job views ---- */

char *
lbd_view_dup(const char *v, int *bad)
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
	v->name = lbd_view_dup(j->spec.name, &bad);
	v->status = j->status;
	v->deleting = j->deleting;
	v->done = j->done;
	v->total = j->total;
	v->created = j->created;
	v->started = j->started;
	v->finished = j->finished;
	v->error = lbd_view_dup(j->error, &bad);
	v->warnings = lbd_view_dup(j->warnings, &bad);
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
	if (sp->exemplar_normals != NULL &&
	    strcmp(sp->exemplar_normals, id) == 0)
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

/* The list's order: newest first, ties by id, descending. */
static int
key_before(double ca, const char *ia, double cb, const char *ib)
{
	if (ca != cb)
		return ca > cb;
	return strcmp(ia, ib) > 0;
}

static int
cmp_jobs(const void *a, const void *b)
{
	const job *ja = *(const job *const *)a, *jb = *(const job *const *)b;

	if (key_before(ja->created, ja->id, jb->created, jb->id))
		return -1;
	return key_before(jb->created, jb->id, ja->created, ja->id) ? 1 : 0;
}

int
lbd_sched_job_page(lbd_sched *s, const char *owner, int filter, int limit,
		   const lbd_page_key *after, lbd_job_view **out, int *n,
		   int *more)
{
	lbd_job_view *v = NULL;
	const job **pick = NULL;
	int rc = 0, np = 0;

	*out = NULL;
	*n = 0;
	*more = 0;
	pthread_mutex_lock(&s->mu);
	if (s->njobs > 0) {
		pick = malloc(sizeof *pick * (size_t)s->njobs);
		v = malloc(sizeof *v * (size_t)s->njobs);
		if (pick == NULL || v == NULL)
			rc = -1;
	}
	for (int i = 0; i < s->njobs && rc == 0; i++) {
		const job *j = s->jobs[i];

		if (j->deleting || (filter >= 0 && (int)j->status != filter) ||
		    (owner != NULL && strcmp(j->cl->name, owner) != 0))
			continue;
		if (after != NULL &&
		    !key_before(after->created, after->id, j->created, j->id))
			continue;
		pick[np++] = j;
	}
	if (rc == 0 && np > 0)
		qsort(pick, (size_t)np, sizeof *pick, cmp_jobs);
	for (int i = 0; i < np && rc == 0; i++) {
		if (limit > 0 && *n >= limit) {
			*more = 1;
			break;
		}
		if (view_locked(pick[i], 0, &v[*n]) < 0)
			rc = -1;
		else
			(*n)++;
	}
	pthread_mutex_unlock(&s->mu);
	free(pick);
	if (rc < 0) {
		for (int i = 0; i < *n; i++)
			lbd_job_view_release(&v[i]);
		free(v);
		v = NULL;
		*n = 0;
		*more = 0;
	}
	*out = v;
	return rc;
}

int
lbd_sched_job_views_of(lbd_sched *s, const char *owner, int filter,
		       int limit, lbd_job_view **out, int *n)
{
	int more;

	return lbd_sched_job_page(s, owner, filter, limit, NULL, out, n, &more);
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
