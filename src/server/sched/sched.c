/* The scheduler's public side (sched.h): start and stop, submit, status
 * documents, cancel, delete, expiry, event streams and metrics. The
 * design notes are in sched_int.h. */
#include "server/sched/sched_int.h"

/* ---- life cycle ---- */

static void
free_all(lbd_sched *s)
{
	for (int i = 0; i < s->njobs; i++)
		lbd_job_unref(s->jobs[i]);
	free(s->jobs);
	free(s->threads);
	pthread_cond_destroy(&s->work_cv);
	pthread_cond_destroy(&s->idle_cv);
	pthread_mutex_destroy(&s->mu);
	pthread_mutex_destroy(&s->gc_mu);
	free(s);
}

static void
stop_workers(lbd_sched *s, int timeout_s)
{
	struct timespec dl;

	clock_gettime(CLOCK_MONOTONIC, &dl);
	dl.tv_sec += timeout_s > 0 ? timeout_s : 0;
	pthread_mutex_lock(&s->mu);
	s->stopping = 1;
	pthread_cond_broadcast(&s->work_cv);
	while (s->alive > 0)
		if (pthread_cond_timedwait(&s->idle_cv, &s->mu, &dl) == ETIMEDOUT)
			break;
	pthread_mutex_unlock(&s->mu);
}

lbd_sched *
lbd_sched_new(lbd_store *store, const lbd_config *cfg, lb_error *err)
{
	pthread_condattr_t ca;
	lbd_sched *s = calloc(1, sizeof *s);
	long cores;
	int workers;

	if (s == NULL) {
		lb_error_nomem(err, "scheduler");
		return NULL;
	}
	s->store = store;
	s->cfg = *cfg;
	pthread_mutex_init(&s->mu, NULL);
	pthread_mutex_init(&s->gc_mu, NULL);
	pthread_cond_init(&s->work_cv, NULL);
	pthread_condattr_init(&ca);
	pthread_condattr_setclock(&ca, CLOCK_MONOTONIC);
	pthread_cond_init(&s->idle_cv, &ca);
	pthread_condattr_destroy(&ca);

	workers = cfg->workers;
	if (workers <= 0) {
		cores = sysconf(_SC_NPROCESSORS_ONLN);
		workers = cores > 0 ? (int)(cores < MAX_WORKERS ? cores :
					    MAX_WORKERS) : 1;
	}
	if (workers > MAX_WORKERS)
		workers = MAX_WORKERS;
	s->max_running = workers < 2 ? 2 : workers;
	s->nworkers = workers;
	s->threads = calloc((size_t)workers, sizeof *s->threads);
	if (s->threads == NULL) {
		lb_error_nomem(err, "worker threads");
		free_all(s);
		return NULL;
	}
	pthread_mutex_lock(&s->mu);
	if (lbd_sched_recover(s, err) < 0) {
		pthread_mutex_unlock(&s->mu);
		free_all(s);
		return NULL;
	}
	pthread_mutex_unlock(&s->mu);
	for (int i = 0; i < workers; i++) {
		int e;

		pthread_mutex_lock(&s->mu);
		s->alive++;
		pthread_mutex_unlock(&s->mu);
		e = pthread_create(&s->threads[i], NULL, lbd_sched_worker, s);
		if (e != 0) {
			pthread_mutex_lock(&s->mu);
			s->alive--;
			pthread_mutex_unlock(&s->mu);
			lb_error_set(err, LB_EIO, NULL,
				     "cannot start worker thread %d: %s", i + 1,
				     LB_STRERROR(e));
			goto unwind;
		}
		s->nthreads++;
	}
	if (s->cfg.backend == LBD_BACKEND_SLURM) {
		if (pthread_create(&s->slurm_thread, NULL, lbd_slurm_monitor, s) != 0) {
			lb_error_set(err, LB_EIO, NULL,
				     "cannot start the Slurm monitor thread");
			goto unwind;
		}
		s->slurm_started = 1;
		lbd_log("scheduler: backend slurm (sbatch %s, %d frames per array task%s%s)",
			s->cfg.sbatch, s->cfg.slurm_chunk,
			s->cfg.slurm_partition[0] ? ", partition " : "",
			s->cfg.slurm_partition);
	}
	lbd_log("scheduler: %d workers, at most %d jobs running at once",
		workers, s->max_running);
	return s;
unwind:	/* a thread failed to start: stop the ones that did */
	stop_workers(s, INT_MAX / 4);
	for (int k = 0; k < s->nthreads; k++)
		pthread_join(s->threads[k], NULL);
	free_all(s);
	return NULL;
}

void
lbd_sched_free(lbd_sched *s, int timeout_s)
{
	int left;

	if (s == NULL)
		return;
	stop_workers(s, timeout_s);
	if (s->slurm_started) {	/* it sees stopping within a second */
		pthread_join(s->slurm_thread, NULL);
		s->slurm_started = 0;
	}
	pthread_mutex_lock(&s->mu);
	left = s->alive;
	pthread_mutex_unlock(&s->mu);
	/* Every job's status as it is now. A running job stays "running"
	 * on disk, so the next start resumes it from its frames on disk. */
	for (int i = 0; i < s->njobs; i++) {
		job *j = s->jobs[i];

		pthread_mutex_lock(&s->mu);
		if (!lbd_status_terminal(j->status))
			j->ver++;	/* the latest progress count */
		pthread_mutex_unlock(&s->mu);
		lbd_job_persist(s, j);
	}
	if (left > 0) {
		/* Freeing what a busy worker still reads would be worse than
		 * leaking it in a process that is about to exit; the frames it
		 * writes are atomic either way. */
		lbd_log("scheduler: %d workers still busy after %d s; not waiting",
			left, timeout_s);
		return;
	}
	for (int i = 0; i < s->nthreads; i++)
		pthread_join(s->threads[i], NULL);
	free_all(s);
}

/* ---- submit ---- */

static int
check_asset(lbd_sched *s, const char *field, const char *id, lb_error *err)
{
	char path[PATH_MAX];

	if (id == NULL)
		return lb_error_set(err, LB_EINVAL, field, "%s: is required",
				    field);
	if (lbd_job_asset_path(s, field, id, path, sizeof path, err) < 0)
		return -1;
	if (!lbd_store_asset_exists(s->store, id))
		return lb_error_set(err, LB_EINVAL, field, "%s: no asset %s",
				    field, id);
	return 0;
}

static int
check_limits(lbd_sched *s, const lb_spec *spec, lb_error *err)
{
	int max_frames = s->cfg.max_frames < FRAME_LIMIT ? s->cfg.max_frames :
			 FRAME_LIMIT;

	if (spec->frames > max_frames)
		return lb_error_set(err, LB_EINVAL, "frames",
				    "frames: must be at most %d on this server",
				    max_frames);
	/* max_k bounds the k-means a job runs: the clustering of the
	 * multilayer mode (the only one that reads params.k) and the
	 * posterize edit of any mode */
	if (spec->mode == LB_MODE_MULTILAYER && spec->k > s->cfg.max_k)
		return lb_error_set(err, LB_EINVAL, "params.k",
				    "params.k: must be at most %d on this server",
				    s->cfg.max_k);
	if (spec->posterize > s->cfg.max_k)
		return lb_error_set(err, LB_EINVAL, "edits.posterize",
				    "edits.posterize: must be at most %d on this server (max_k)",
				    s->cfg.max_k);
	if (spec->n_normals < 1 || spec->normals == NULL)
		return lb_error_set(err, LB_EINVAL, "normals",
				    "normals: is required");
	if (check_asset(s, "exemplar", spec->exemplar, err) < 0)
		return -1;
	for (int i = 0; i < spec->n_normals; i++) {
		char field[32];

		lbd_normals_field(field, sizeof field, spec->n_normals, i);
		if (check_asset(s, field, spec->normals[i], err) < 0)
			return -1;
	}
	return 0;
}

/* Write spec.json and the queued status.json. */
static int
store_new_job(lbd_sched *s, const char *id, const lb_spec *spec,
	      double created, lb_error *err)
{
	json_t *doc = lb_job_to_json(spec);
	char *text = doc ? json_dumps(doc, JSON_INDENT(2)) : NULL;
	job tmp;
	int rc;

	json_decref(doc);
	if (text == NULL)
		return lb_error_nomem(err, "job document");
	rc = lbd_store_job_create(s->store, id, text, err);
	free(text);
	if (rc < 0)
		return -1;
	memset(&tmp, 0, sizeof tmp);
	tmp.status = LBD_QUEUED;
	tmp.created = created;
	text = lbd_job_status_text_locked(&tmp);
	if (text == NULL) {
		lb_error_nomem(err, "job status");
		rc = -1;
	} else {
		rc = lbd_store_job_write(s->store, id, "status.json", text, err);
	}
	free(text);
	if (rc < 0)
		(void)lbd_store_job_remove(s->store, id, NULL);
	return rc;
}

int
lbd_sched_submit(lbd_sched *s, lb_spec *spec, char id[LBD_JOB_ID_LEN + 1],
		 lb_error *err)
{
	double created = lb_clock_real();
	int unfinished, frames = spec->frames;
	job *j;

	pthread_mutex_lock(&s->gc_mu);
	if (check_limits(s, spec, err) < 0)
		goto fail_gc;
	pthread_mutex_lock(&s->mu);
	unfinished = s->count[LBD_QUEUED] + s->count[LBD_RUNNING] + s->reserved;
	if (s->stopping) {
		pthread_mutex_unlock(&s->mu);
		lb_error_set(err, LB_EIO, NULL, "the server is shutting down");
		goto fail_gc;
	}
	if (unfinished >= s->cfg.max_queued_jobs) {
		pthread_mutex_unlock(&s->mu);
		lb_error_set(err, LB_ELIMIT, NULL,
			     "the queue is full (%d unfinished jobs, the limit); retry later",
			     unfinished);
		goto fail_gc;
	}
	s->reserved++;
	pthread_mutex_unlock(&s->mu);

	if (lbd_store_new_job_id(id, err) < 0 ||
	    store_new_job(s, id, spec, created, err) < 0)
		goto fail_reserved;
	j = lbd_job_new(id, spec);
	if (j == NULL) {
		(void)lbd_store_job_remove(s->store, id, NULL);
		lb_error_nomem(err, "job");
		goto fail_reserved;
	}
	j->status = LBD_QUEUED;
	j->created = created;
	j->ver = j->written_ver = 1;
	lbd_job_event(j, EV_PROGRESS, 0);
	pthread_mutex_lock(&s->mu);
	s->reserved--;
	if (lbd_registry_add(s, j) < 0) {
		pthread_mutex_unlock(&s->mu);
		*spec = j->spec;	/* give it back untouched */
		lb_spec_init(&j->spec);
		lbd_job_destroy(j);
		(void)lbd_store_job_remove(s->store, id, NULL);
		pthread_mutex_unlock(&s->gc_mu);
		return lb_error_nomem(err, "job registry");
	}
	/* logged before a worker can see it, so "queued" precedes "running" */
	lbd_log("job %s queued (%d frames)", id, frames);
	pthread_cond_broadcast(&s->work_cv);
	pthread_mutex_unlock(&s->mu);
	pthread_mutex_unlock(&s->gc_mu);
	return 0;
fail_reserved:
	pthread_mutex_lock(&s->mu);
	s->reserved--;
	pthread_mutex_unlock(&s->mu);
fail_gc:
	pthread_mutex_unlock(&s->gc_mu);
	return -1;
}

/* ---- status documents ---- */

/* Copy of a string, or NULL for NULL; *bad set when it fails. */
static char *
dup_or_null(const char *v, int *bad)
{
	char *d = v != NULL ? strdup(v) : NULL;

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
	if (j != NULL && !j->deleting)
		rc = view_locked(j, with_spec, out) < 0 ? -1 : 1;
	pthread_mutex_unlock(&s->mu);
	return rc;
}

int
lbd_sched_job_views(lbd_sched *s, int filter, int limit, lbd_job_view **out,
		    int *n)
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

		if (j->deleting || (filter >= 0 && (int)j->status != filter))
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

/* ---- cancel, delete, expire ---- */

int
lbd_sched_cancel(lbd_sched *s, const char *id)
{
	char sid[32];
	job *j;

	pthread_mutex_lock(&s->mu);
	j = lbd_job_find(s, id);
	if (j == NULL || j->deleting) {
		pthread_mutex_unlock(&s->mu);
		return -1;
	}
	if (lbd_status_terminal(j->status)) {
		pthread_mutex_unlock(&s->mu);
		return 1;
	}
	lbd_job_finish_locked(s, j, LBD_CANCELED, NULL);
	j->refs++;
	snprintf(sid, sizeof sid, "%s", j->slurm_id);
	pthread_mutex_unlock(&s->mu);
	if (sid[0] != '\0')
		lbd_slurm_cancel(s, sid);
	lbd_job_changed(s, j, 1, 1);
	return 0;
}

static int
delete_job(lbd_sched *s, const char *id, const char *how)
{
	char sid[32];
	lb_error err;
	int active;
	job *j;

	pthread_mutex_lock(&s->mu);
	j = lbd_job_find(s, id);
	if (j == NULL || j->deleting) {
		pthread_mutex_unlock(&s->mu);
		return -1;
	}
	j->deleting = 1;
	j->refs++;
	active = !lbd_status_terminal(j->status);
	if (active)
		lbd_job_finish_locked(s, j, LBD_CANCELED, NULL);
	snprintf(sid, sizeof sid, "%s", active ? j->slurm_id : "");
	pthread_mutex_unlock(&s->mu);
	if (sid[0] != '\0')
		lbd_slurm_cancel(s, sid);
	if (active)
		lbd_job_changed(s, j, 1, 0);

	pthread_mutex_lock(&s->mu);
	while (j->inflight > 0)
		pthread_cond_wait(&s->idle_cv, &s->mu);
	lbd_registry_remove(s, j);
	pthread_mutex_unlock(&s->mu);

	lb_error_clear(&err);
	pthread_mutex_lock(&j->pmu);
	j->removed = 1;
	if (lbd_store_job_remove(s->store, j->id, &err) < 0)
		lbd_log("job %s: %s", j->id, err.msg);
	pthread_mutex_unlock(&j->pmu);
	lbd_log("job %s %s", j->id, how);
	/* subscribers see the "done" event; then the registry's and our
	 * references go */
	lbd_job_changed(s, j, 0, 2);
	return 0;
}

int
lbd_sched_delete(lbd_sched *s, const char *id)
{
	return delete_job(s, id, "deleted");
}

int
lbd_sched_expire(lbd_sched *s)
{
	char (*ids)[LBD_JOB_ID_LEN + 1] = NULL;
	int n = 0, removed = 0, ttl = s->cfg.job_ttl_s, gone;
	double cutoff = lb_clock_real() - ttl;

	if (ttl <= 0)
		return 0;	/* keep jobs forever */
	pthread_mutex_lock(&s->mu);
	if (s->njobs > 0)
		ids = malloc((size_t)s->njobs * sizeof *ids);
	for (int i = 0; ids != NULL && i < s->njobs; i++) {
		const job *j = s->jobs[i];

		if (lbd_status_terminal(j->status) && !j->deleting &&
		    j->finished <= cutoff)
			memcpy(ids[n++], j->id, LBD_JOB_ID_LEN + 1);
	}
	pthread_mutex_unlock(&s->mu);
	for (int i = 0; i < n; i++)
		if (delete_job(s, ids[i], "expired") == 0)
			removed++;
	free(ids);
	pthread_mutex_lock(&s->gc_mu);
	gone = lbd_store_gc_assets(s->store, ttl);
	pthread_mutex_unlock(&s->gc_mu);
	if (gone > 0)
		lbd_log("removed %d unreferenced assets", gone);
	return removed;
}

int
lbd_sched_flush(lbd_sched *s)
{
	job **list = NULL;
	int n = 0, left = 0;

	pthread_mutex_lock(&s->mu);
	for (int i = 0; i < s->njobs; i++)
		n += s->jobs[i]->unsaved && !s->jobs[i]->deleting;
	if (n > 0 && (list = malloc((size_t)n * sizeof *list)) != NULL) {
		n = 0;
		for (int i = 0; i < s->njobs; i++) {
			job *j = s->jobs[i];

			if (j->unsaved && !j->deleting) {
				j->refs++;
				list[n++] = j;
			}
		}
	}
	pthread_mutex_unlock(&s->mu);
	if (list == NULL)
		return n;
	for (int i = 0; i < n; i++)
		(void)lbd_job_persist(s, list[i]);
	pthread_mutex_lock(&s->mu);
	for (int i = 0; i < n; i++) {
		left += list[i]->unsaved;
		lbd_job_unref(list[i]);
	}
	pthread_mutex_unlock(&s->mu);
	free(list);
	return left;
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
