/* The scheduler's job records: the registry, state changes and events,
 * status.json, and the subscribers woken by new events. */
#include "server/sched/sched_int.h"

#include "core/utf8.h"

const double lbd_bucket_le[NBUCKETS] = {
	0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5, 5.0, 10.0
};

static const char *const status_names[LBD_NSTATUS] = {
	"queued", "running", "succeeded", "failed", "canceled"
};

const char *
lbd_status_name(lbd_status st)
{
	return (int)st >= 0 && st < LBD_NSTATUS ? status_names[st] : "unknown";
}

int
lbd_status_parse(const char *name, lbd_status *out)
{
	for (int i = 0; i < LBD_NSTATUS; i++)
		if (name != NULL && strcmp(name, status_names[i]) == 0) {
			*out = (lbd_status)i;
			return 0;
		}
	return -1;
}

int
lbd_status_terminal(lbd_status st)
{
	return st == LBD_SUCCEEDED || st == LBD_FAILED || st == LBD_CANCELED;
}

/* ---- job records (all under s->mu unless said otherwise) ---- */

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
	lbd_export_drop(NULL, j);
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
			lbd_export_drop(s, j);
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

json_t *
lbd_json_text(const char *s, size_t n)
{
	char *clean;
	json_t *v;

	if (s == NULL)
		return json_null();
	if (lb_utf8_valid(s, n))
		return json_stringn(s, n);
	if (n > (SIZE_MAX - 1) / 4 || (clean = malloc(4 * n + 1)) == NULL)
		return NULL;
	v = json_stringn(clean, lb_utf8_clean(clean, 4 * n + 1, s, n));
	free(clean);
	return v;
}

json_t *
lbd_sched_warnings_json(const char *warnings)
{
	json_t *a = json_array();
	const char *p = warnings;

	while (a != NULL && p != NULL && *p != '\0') {
		const char *nl = strchr(p, '\n');
		size_t n = nl ? (size_t)(nl - p) : strlen(p);

		if (json_array_append_new(a, lbd_json_text(p, n)) != 0) {
			json_decref(a);
			return NULL;
		}
		p = nl ? nl + 1 : NULL;
	}
	return a;
}

/* lbd_json_text of a whole string (NULL: JSON null). */
static json_t *
text_json(const char *s)
{
	return lbd_json_text(s, s != NULL ? strlen(s) : 0);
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

/* ---- status.json ---- */

static json_t *
time_json(double t)
{
	return t > 0 ? json_real(t) : json_null();
}

double
lbd_time_value(const json_t *v)
{
	return json_is_number(v) ? json_number_value(v) : 0;
}

char *
lbd_job_status_text_locked(const job *j)
{
	json_t *doc = json_object();
	char *text = NULL;

	if (doc == NULL)
		return NULL;
	if (json_object_set_new(doc, "status",
				json_string(lbd_status_name(j->status))) == 0 &&
	    json_object_set_new(doc, "created_at", time_json(j->created)) == 0 &&
	    json_object_set_new(doc, "started_at", time_json(j->started)) == 0 &&
	    json_object_set_new(doc, "finished_at", time_json(j->finished)) == 0 &&
	    json_object_set_new(doc, "error", text_json(j->error)) == 0 &&
	    json_object_set_new(doc, "done", json_integer(j->done)) == 0 &&
	    json_object_set_new(doc, "warnings", lbd_sched_warnings_json(j->warnings)) == 0 &&
	    (j->cl == NULL ||
	     json_object_set_new(doc, "client", text_json(j->cl->name)) == 0) &&
	    (j->slurm_id[0] == '\0' ||
	     json_object_set_new(doc, "slurm_job", text_json(j->slurm_id)) == 0))
		text = json_dumps(doc, JSON_INDENT(2) | JSON_REAL_PRECISION(17));
	json_decref(doc);
	return text;
}

/* An ended job whose status document cannot be built (out of memory):
 * it fails with a generic error, which the client sees, and its
 * status.json says so (a fixed text when even that cannot be built), so
 * a restart does not run it again. Returns the text to write, the
 * caller's to free. */
#define UNRECORDABLE "the job's status could not be recorded (out of memory); it is marked failed"

static char *
unrecordable_locked(lbd_sched *s, job *j)
{
	char buf[512], *text;
	int n;

	if (j->status != LBD_FAILED)
		lbd_job_set_status(s, j, LBD_FAILED);
	else
		j->ver++;
	free(j->error);
	j->error = strdup(UNRECORDABLE);
	lbd_log("job %s: %s", j->id, UNRECORDABLE);
	if ((text = lbd_job_status_text_locked(j)) != NULL)
		return text;
	n = snprintf(buf, sizeof buf,
		     "{\"status\": \"failed\", \"created_at\": %.17g, \"started_at\": null, \"finished_at\": %.17g, \"error\": \"%s\", \"done\": %d, \"warnings\": []}\n",
		     j->created, j->finished > 0 ? j->finished : j->created,
		     UNRECORDABLE, j->done);
	return n > 0 && (size_t)n < sizeof buf ? strdup(buf) : NULL;
}

/* Write the job's current status.json unless a newer one was written; a
 * failed write marks the job unsaved for lbd_sched_flush. Returns 1 when
 * what it wrote (or tried to) was a terminal status. Called without s->mu. */
int
lbd_job_persist(lbd_sched *s, job *j)
{
	lb_error err;
	char *text;
	uint64_t ver;
	int terminal, was;

	pthread_mutex_lock(&j->pmu);
	pthread_mutex_lock(&s->mu);
	text = lbd_job_status_text_locked(j);
	terminal = lbd_status_terminal(j->status);
	if (text == NULL && terminal && !j->removed)
		text = unrecordable_locked(s, j);
	ver = j->ver;
	pthread_mutex_unlock(&s->mu);
	if (j->removed || ver <= j->written_ver) {
		pthread_mutex_lock(&s->mu);
		j->unsaved = 0;		/* nothing newer to write */
		pthread_mutex_unlock(&s->mu);
		pthread_mutex_unlock(&j->pmu);
		free(text);
		return 0;
	}
	lb_error_clear(&err);
	if (text == NULL)
		lb_error_nomem(&err, "status.json");
	else if (lbd_store_job_write(s->store, j->id, "status.json", text,
				     &err) == 0)
		j->written_ver = ver;
	/* a failure is logged once, not at every retry of lbd_sched_flush */
	pthread_mutex_lock(&s->mu);
	was = j->unsaved;
	j->unsaved = j->written_ver != ver;
	pthread_mutex_unlock(&s->mu);
	if (j->written_ver != ver && !was)
		lbd_log("job %s: status not saved, retrying until it can be: %s",
			j->id, err.msg);
	else if (j->written_ver == ver && was)
		lbd_log("job %s: status saved (the state dir takes writes again)",
			j->id);
	pthread_mutex_unlock(&j->pmu);
	free(text);
	return terminal;
}

/* ---- subscribers ---- */

void
lbd_sub_unref(lbd_sub *sub)
{
	if (--sub->refs == 0) {
		lbd_job_unref(sub->j);
		pthread_mutex_destroy(&sub->mu);
		free(sub);
	}
}

/* Call every subscriber's wake with no scheduler lock held. */
static void
notify(lbd_sched *s, job *j)
{
	lbd_sub **list = NULL;
	size_t n = 0, k = 0;

	pthread_mutex_lock(&s->mu);
	for (lbd_sub *u = j->subs; u != NULL; u = u->next)
		n++;
	if (n > 0 && (list = malloc(n * sizeof *list)) != NULL)
		for (lbd_sub *u = j->subs; u != NULL; u = u->next) {
			u->refs++;
			list[k++] = u;
		}
	pthread_mutex_unlock(&s->mu);
	if (k == 0)
		return;
	for (size_t i = 0; i < k; i++) {
		pthread_mutex_lock(&list[i]->mu);
		if (list[i]->active)
			list[i]->wake(list[i]->ctx);
		pthread_mutex_unlock(&list[i]->mu);
	}
	pthread_mutex_lock(&s->mu);
	for (size_t i = 0; i < k; i++)
		lbd_sub_unref(list[i]);
	pthread_mutex_unlock(&s->mu);
	free(list);
}

/* After a change to j, with no lock held: lbd_job_persist its status when asked,
 * settle it, free what it gave up, wake its subscribers; then drop `drop`
 * references. */
void
lbd_job_changed(lbd_sched *s, job *j, int write_status, int drop)
{
	detached d = { NULL, NULL, NULL };
	int wrote_final = write_status ? lbd_job_persist(s, j) : 0;

	pthread_mutex_lock(&s->mu);
	if (wrote_final)
		j->final_persisted = 1;
	(void)lbd_job_settle_locked(s, j, &d);
	pthread_mutex_unlock(&s->mu);
	lb_plan_free(d.plan);
	lb_guide_free(d.map);
	lb_image_free(d.ex);
	notify(s, j);
	if (drop > 0) {
		pthread_mutex_lock(&s->mu);
		while (drop-- > 0)
			lbd_job_unref(j);
		pthread_mutex_unlock(&s->mu);
	}
}
