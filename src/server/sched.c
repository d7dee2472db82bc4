/* The job registry and the render scheduler of litblitd.
 *
 * One mutex (s->mu) guards the registry and every job record's mutable
 * fields; renders, PNG encodes and file writes run without it. A job's
 * spec is immutable once registered, so workers read it unlocked. Jobs
 * are reference counted: the registry, each subscriber and each worker
 * busy with the job hold one, so a deleted job lives on until the last
 * of them lets go.
 *
 * Scheduling: queued jobs start in submission order while fewer than
 * max_running jobs run (max(2, workers): enough that a short job submitted
 * behind a long one starts at once, few enough that prepared plans do not
 * pile up in memory); workers take frames round-robin between running
 * jobs. "Unfinished" jobs (queued or running) count against
 * max_queued_jobs.
 *
 * Durability: status.json is written on every state change (and for
 * progress at most once a second); a job's "done" event is only appended
 * once its final status is on disk and no frame of it is in flight, so an
 * SSE client that saw "done" can rely on it. The frames on disk, not
 * status.json's count, are the truth about progress on recovery. */
#include "server/sched.h"

#include <errno.h>
#include <fcntl.h>
#include <inttypes.h>
#include <limits.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "core/plan.h"
#include "io/file.h"
#include "io/job.h"
#include "io/png.h"
#include "server/http.h"	/* lbd_log, lbd_rfc3339 */

#define MAX_WORKERS 256
#define FRAME_LIMIT 10000	/* four-digit frame file names */
#define PROGRESS_PERSIST_S 1.0

enum { FR_TODO = 0, FR_RUNNING, FR_DONE };
enum { EV_PROGRESS = 0, EV_FRAME, EV_DONE };
enum { W_NONE = 0, W_PROMOTE, W_PREPARE, W_FRAME };

/* Histogram bucket bounds of frame render seconds. */
static const double bucket_le[] = {
	0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5, 5.0, 10.0
};
#define NBUCKETS ((int)(sizeof bucket_le / sizeof bucket_le[0]))

/* One event; its number is its index + 1, its data is formatted from the
 * job when read (a frame's events cost 16 bytes, not two JSON strings). */
typedef struct event {
	int32_t type;
	int32_t val;	/* progress: done count; frame: index */
} event;

typedef struct job job;

struct lbd_sub {
	job *j;
	lbd_wake_fn wake;
	void *ctx;
	pthread_mutex_t mu;	/* held while wake runs */
	int active;		/* under mu */
	int refs;		/* under s->mu: the subscriber's and notifiers' */
	lbd_sub *next;		/* in j->subs, under s->mu */
};

struct job {
	char id[LBD_JOB_ID_LEN + 1];
	uint64_t order;		/* submission order */
	lb_spec spec;		/* immutable once registered */
	int total;
	lb_layer last_layer;	/* written last: "frame exists" */

	lbd_status status;
	double created, started, finished;	/* CLOCK_REALTIME, 0 = unset */
	char *error;
	unsigned char *fstate;
	int done, running, next_todo;
	int inflight;		/* frames rendering plus a preparation */
	int preparing;
	int final_persisted;	/* the terminal status is on disk */
	int done_emitted;
	int deleting;
	int refs;
	double last_persist;

	/* prepared data, shared read-only by the job's frames */
	lb_plan *plan;
	lb_image *ex;
	lb_guide *map;

	event *evs;
	size_t nev, evcap;
	lbd_sub *subs;

	/* status.json writes are serialised and never go backwards */
	pthread_mutex_t pmu;
	uint64_t ver;		/* under s->mu */
	uint64_t written_ver;	/* under pmu */
	int removed;		/* under pmu: the folder is gone */
};

struct lbd_sched {
	lbd_store *store;
	lbd_config cfg;
	pthread_mutex_t mu;
	pthread_cond_t work_cv;		/* new work, or stopping */
	pthread_cond_t idle_cv;		/* a job's in-flight count hit 0, a
					 * worker exited (CLOCK_MONOTONIC) */
	pthread_mutex_t gc_mu;		/* submit's asset checks vs. gc */

	job **jobs;			/* by submission order */
	int njobs, capjobs;
	int count[LBD_NSTATUS];
	uint64_t next_order, rr;
	int reserved;			/* submits past the queue check */
	int max_running;
	int stopping;

	pthread_t *threads;
	int nthreads, alive, busy;

	uint64_t frames_rendered;
	uint64_t hist[NBUCKETS];
	double render_sum;
	uint64_t render_count;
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

static int
is_terminal(lbd_status st)
{
	return st == LBD_SUCCEEDED || st == LBD_FAILED || st == LBD_CANCELED;
}

static double
now_real(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_REALTIME, &ts);
	return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

static double
now_mono(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

/* ---- job records (all under s->mu unless said otherwise) ---- */

static job *
job_new(const char *id, lb_spec *spec)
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

static void
job_destroy(job *j)
{
	lb_plan_free(j->plan);
	lb_guide_free(j->map);
	lb_image_free(j->ex);
	lb_spec_free(&j->spec);
	free(j->fstate);
	free(j->evs);
	free(j->error);
	pthread_mutex_destroy(&j->pmu);
	free(j);
}

static void
job_unref(job *j)
{
	if (--j->refs == 0)
		job_destroy(j);
}

static job *
find_job(lbd_sched *s, const char *id)
{
	if (id == NULL)
		return NULL;
	for (int i = 0; i < s->njobs; i++)
		if (strcmp(s->jobs[i]->id, id) == 0)
			return s->jobs[i];
	return NULL;
}

static int
registry_add(lbd_sched *s, job *j)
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
	j->order = ++s->next_order;
	s->jobs[s->njobs++] = j;
	s->count[j->status]++;
	return 0;
}

static void
registry_remove(lbd_sched *s, job *j)
{
	for (int i = 0; i < s->njobs; i++)
		if (s->jobs[i] == j) {
			memmove(s->jobs + i, s->jobs + i + 1,
				(size_t)(s->njobs - i - 1) * sizeof *s->jobs);
			s->njobs--;
			s->count[j->status]--;
			return;
		}
}

static void
set_status(lbd_sched *s, job *j, lbd_status st)
{
	s->count[j->status]--;
	j->status = st;
	s->count[st]++;
	j->ver++;
	pthread_cond_broadcast(&s->work_cv);
}

/* An event that cannot be stored for lack of memory is dropped: the
 * status document stays right and SSE clients see the next one. */
static void
add_event(job *j, int type, int val)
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
static void
finish_locked(lbd_sched *s, job *j, lbd_status st, const char *msg)
{
	set_status(s, j, st);
	j->finished = now_real();
	j->final_persisted = 0;
	free(j->error);
	j->error = msg != NULL ? strdup(msg) : NULL;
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

/* Prepared data a settled job gives up, freed after the lock is let go. */
typedef struct detached {
	lb_plan *plan;
	lb_image *ex;
	lb_guide *map;
} detached;

/* Once a job has ended, its final status is on disk and none of its frames
 * is in flight: the "done" event, and its prepared data goes. */
static int
settle_locked(lbd_sched *s, job *j, detached *d)
{
	int emitted = 0;

	if (!is_terminal(j->status) || j->inflight > 0)
		return 0;
	if (j->final_persisted && !j->done_emitted) {
		add_event(j, EV_DONE, 0);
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

static double
time_value(const json_t *v)
{
	return json_is_number(v) ? json_number_value(v) : 0;
}

static char *
status_text_locked(const job *j)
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
	    json_object_set_new(doc, "error", j->error ? json_string(j->error) :
				json_null()) == 0 &&
	    json_object_set_new(doc, "done", json_integer(j->done)) == 0)
		text = json_dumps(doc, JSON_INDENT(2) | JSON_REAL_PRECISION(17));
	json_decref(doc);
	return text;
}

/* Write the job's current status.json unless a newer one was written.
 * Returns 1 when what it wrote (or tried to) was a terminal status. Called
 * without s->mu. */
static int
persist(lbd_sched *s, job *j)
{
	lb_error err;
	char *text;
	uint64_t ver;
	int terminal;

	pthread_mutex_lock(&j->pmu);
	pthread_mutex_lock(&s->mu);
	text = status_text_locked(j);
	ver = j->ver;
	terminal = is_terminal(j->status);
	pthread_mutex_unlock(&s->mu);
	if (j->removed || ver <= j->written_ver) {
		pthread_mutex_unlock(&j->pmu);
		free(text);
		return 0;
	}
	lb_error_clear(&err);
	if (text == NULL)
		lbd_log("job %s: cannot write status.json: out of memory", j->id);
	else if (lbd_store_job_write(s->store, j->id, "status.json", text,
				     &err) < 0)
		lbd_log("job %s: %s", j->id, err.msg);
	else
		j->written_ver = ver;
	pthread_mutex_unlock(&j->pmu);
	free(text);
	return terminal;
}

/* ---- subscribers ---- */

static void
sub_unref(lbd_sub *sub)
{
	if (--sub->refs == 0) {
		job_unref(sub->j);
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
		sub_unref(list[i]);
	pthread_mutex_unlock(&s->mu);
	free(list);
}

/* After a change to j, with no lock held: persist its status when asked,
 * settle it, free what it gave up, wake its subscribers; then drop `drop`
 * references. */
static void
job_changed(lbd_sched *s, job *j, int write_status, int drop)
{
	detached d = { NULL, NULL, NULL };
	int wrote_final = write_status ? persist(s, j) : 0;

	pthread_mutex_lock(&s->mu);
	if (wrote_final)
		j->final_persisted = 1;
	(void)settle_locked(s, j, &d);
	pthread_mutex_unlock(&s->mu);
	lb_plan_free(d.plan);
	lb_guide_free(d.map);
	lb_image_free(d.ex);
	notify(s, j);
	if (drop > 0) {
		pthread_mutex_lock(&s->mu);
		while (drop-- > 0)
			job_unref(j);
		pthread_mutex_unlock(&s->mu);
	}
}

/* ---- the work ---- */

/* Prefix err's message with "field: " and make it the error's field. */
static int
field_error(lb_error *err, const char *field)
{
	char msg[LB_ERROR_MSG_MAX];

	if (err == NULL)
		return -1;
	snprintf(msg, sizeof msg, "%s", err->msg);
	return lb_error_set(err, err->code, field, "%s: %s", field, msg);
}

/* "normals" for a one-map job, "normals[i]" for a sequence. */
static void
normals_field(char *buf, size_t cap, int n_normals, int i)
{
	if (n_normals > 1)
		snprintf(buf, cap, "normals[%d]", i);
	else
		snprintf(buf, cap, "normals");
}

static int
asset_path(lbd_sched *s, const char *field, const char *id, char *path,
	   size_t cap, lb_error *err)
{
	if (lbd_store_asset_path(s->store, id, path, cap, err) < 0)
		return field_error(err, field);
	return 0;
}

/* Decode a normal-map asset into a guide; err names the field. */
static lb_guide *
load_map(lbd_sched *s, const job *j, int i, lb_error *err)
{
	char field[32], path[PATH_MAX];
	lb_image *img;
	lb_guide *g;

	normals_field(field, sizeof field, j->spec.n_normals, i);
	if (asset_path(s, field, j->spec.normals[i], path, sizeof path, err) < 0)
		return NULL;
	img = lb_png_read_file(path, s->cfg.max_pixels, NULL, err);
	if (img == NULL) {
		field_error(err, field);
		return NULL;
	}
	g = lb_guide_from_image(img, j->spec.flip_y, err);
	lb_image_free(img);
	if (g == NULL)
		field_error(err, field);
	return g;
}

/* The job's plan, from its exemplar (and its map for a one-map job). */
static int
prepare_inputs(lbd_sched *s, const job *j, detached *out, lb_error *err)
{
	char path[PATH_MAX];

	if (asset_path(s, "exemplar", j->spec.exemplar, path, sizeof path,
		       err) < 0)
		return -1;
	out->ex = lb_png_read_file(path, s->cfg.max_pixels, NULL, err);
	if (out->ex == NULL)
		return field_error(err, "exemplar");
	if (j->spec.n_normals == 1 &&
	    (out->map = load_map(s, j, 0, err)) == NULL)
		return -1;
	out->plan = lb_plan_new(&j->spec, out->ex, out->map, err);
	return out->plan != NULL ? 0 : -1;
}

/* Entered and left with s->mu held; j was marked preparing. */
static void
do_prepare(lbd_sched *s, job *j)
{
	detached d = { NULL, NULL, NULL };
	lb_error err;
	int rc, failed = 0;

	pthread_mutex_unlock(&s->mu);
	lb_error_clear(&err);
	rc = prepare_inputs(s, j, &d, &err);
	pthread_mutex_lock(&s->mu);
	j->preparing = 0;
	j->inflight--;
	s->busy--;
	if (rc == 0) {
		j->plan = d.plan;
		j->ex = d.ex;
		j->map = d.map;
	} else {
		lb_plan_free(d.plan);
		lb_guide_free(d.map);
		lb_image_free(d.ex);
		if (j->status == LBD_RUNNING) {
			finish_locked(s, j, LBD_FAILED, err.msg);
			failed = 1;
		}
	}
	pthread_cond_broadcast(&s->work_cv);	/* its frames are ready */
	pthread_mutex_unlock(&s->mu);
	job_changed(s, j, failed, 1);
	pthread_mutex_lock(&s->mu);
}

/* Render frame f and write its layers, the last one last. */
static int
render_frame(lbd_sched *s, const job *j, const lb_plan *plan, int f,
	     lb_error *err)
{
	lb_guide *map = NULL;
	lb_frame fr;
	int rc = -1;

	if (lb_plan_is_sequence(plan) && (map = load_map(s, j, f, err)) == NULL)
		return -1;
	memset(&fr, 0, sizeof fr);
	if (lb_plan_render(plan, f, map, &fr, err) < 0) {
		lb_guide_free(map);
		return -1;
	}
	for (int k = 0; k <= LB_NLAYERS; k++) {
		lb_layer l = k < LB_NLAYERS ? (lb_layer)k : j->last_layer;
		unsigned char *png = NULL;
		size_t len = 0;
		char path[PATH_MAX];
		int w;

		if (k < LB_NLAYERS && l == j->last_layer)
			continue;	/* written after the others */
		if (!(j->spec.layers & LB_LAYER_BIT(l)))
			continue;
		if (fr.layer[l] == NULL) {
			lb_error_set(err, LB_EINTERNAL, NULL,
				     "the renderer produced no '%s' layer",
				     lb_layer_name(l));
			goto out;
		}
		if (lbd_store_frame_path(s->store, j->id, l, f, path,
					 sizeof path) < 0) {
			lb_error_set(err, LB_EINTERNAL, NULL,
				     "frame path does not fit");
			goto out;
		}
		if (lb_png_encode(fr.layer[l], j->spec.compression, &png, &len,
				  err) < 0)
			goto out;
		w = lb_file_write_atomic(path, png, len, err);
		free(png);
		if (w < 0)
			goto out;
	}
	rc = 0;
out:
	lb_frame_release(&fr);
	lb_guide_free(map);
	return rc;
}

/* Entered and left with s->mu held; frame f of j was marked running. */
static void
do_frame(lbd_sched *s, job *j, int f)
{
	const lb_plan *plan = j->plan;
	lb_error err;
	double t0, dt, now;
	int rc, write = 0;

	pthread_mutex_unlock(&s->mu);
	lb_error_clear(&err);
	t0 = now_mono();
	rc = render_frame(s, j, plan, f, &err);
	dt = now_mono() - t0;
	now = now_real();
	pthread_mutex_lock(&s->mu);
	j->running--;
	j->inflight--;
	s->busy--;
	if (rc == 0) {
		int b = 0;

		j->fstate[f] = FR_DONE;
		j->done++;
		s->frames_rendered++;
		while (b < NBUCKETS && dt > bucket_le[b])
			b++;
		if (b < NBUCKETS)
			s->hist[b]++;
		s->render_sum += dt;
		s->render_count++;
		add_event(j, EV_PROGRESS, j->done);
		add_event(j, EV_FRAME, f);
		if (j->status == LBD_RUNNING && j->done == j->total) {
			finish_locked(s, j, LBD_SUCCEEDED, NULL);
			write = 1;
		} else if (j->status == LBD_RUNNING &&
			   now - j->last_persist >= PROGRESS_PERSIST_S) {
			j->last_persist = now;
			j->ver++;
			write = 1;
		}
	} else {
		char msg[LB_ERROR_MSG_MAX + 32];

		j->fstate[f] = FR_TODO;
		if (f < j->next_todo)
			j->next_todo = f;
		if (j->status == LBD_RUNNING) {
			snprintf(msg, sizeof msg, "frame %d: %s", f, err.msg);
			finish_locked(s, j, LBD_FAILED, msg);
			write = 1;
		}
	}
	if (j->inflight == 0)
		pthread_cond_broadcast(&s->idle_cv);
	pthread_mutex_unlock(&s->mu);
	job_changed(s, j, write, 1);
	pthread_mutex_lock(&s->mu);
}

static int
next_todo(job *j)
{
	while (j->next_todo < j->total && j->fstate[j->next_todo] != FR_TODO)
		j->next_todo++;
	return j->next_todo < j->total ? j->next_todo : -1;
}

/* Choose the next piece of work (s->mu held): start the oldest queued job
 * when there is room, else a frame of the running job after the last one
 * served, else that job's preparation. The chosen job gets a reference. */
static int
pick(lbd_sched *s, job **out, int *frame)
{
	int n = s->njobs, start = 0;

	if (s->stopping)
		return W_NONE;
	if (s->count[LBD_RUNNING] < s->max_running && s->count[LBD_QUEUED] > 0)
		for (int i = 0; i < n; i++) {
			job *j = s->jobs[i];

			if (j->status != LBD_QUEUED || j->deleting)
				continue;
			set_status(s, j, LBD_RUNNING);
			j->started = now_real();
			j->last_persist = j->started;
			/* the submit's "progress 0" already says this for a new job */
			if (j->nev == 0 || j->evs[j->nev - 1].type != EV_PROGRESS ||
			    j->evs[j->nev - 1].val != j->done)
				add_event(j, EV_PROGRESS, j->done);
			j->refs++;
			*out = j;
			return W_PROMOTE;
		}
	while (start < n && s->jobs[start]->order <= s->rr)
		start++;
	for (int k = 0; k < n; k++) {
		job *j = s->jobs[(start + k) % n];
		int f;

		if (j->status != LBD_RUNNING || j->deleting)
			continue;
		if (j->plan == NULL) {
			if (j->preparing || next_todo(j) < 0)
				continue;
			j->preparing = 1;
			j->inflight++;
			j->refs++;
			s->busy++;
			*out = j;
			return W_PREPARE;
		}
		if ((f = next_todo(j)) < 0)
			continue;
		j->fstate[f] = FR_RUNNING;
		j->running++;
		j->inflight++;
		j->refs++;
		s->busy++;
		s->rr = j->order;
		*out = j;
		*frame = f;
		return W_FRAME;
	}
	return W_NONE;
}

static void *
worker_main(void *arg)
{
	lbd_sched *s = arg;

	pthread_mutex_lock(&s->mu);
	while (!s->stopping) {
		job *j = NULL;
		int f = -1;

		switch (pick(s, &j, &f)) {
		case W_PROMOTE:
			pthread_mutex_unlock(&s->mu);
			lbd_log("job %s running", j->id);
			job_changed(s, j, 1, 1);
			pthread_mutex_lock(&s->mu);
			break;
		case W_PREPARE:
			do_prepare(s, j);
			break;
		case W_FRAME:
			do_frame(s, j, f);
			break;
		default:
			pthread_cond_wait(&s->work_cv, &s->mu);
			break;
		}
	}
	s->alive--;
	pthread_cond_broadcast(&s->idle_cv);
	pthread_mutex_unlock(&s->mu);
	return NULL;
}

/* ---- recovery ---- */

/* Size of a PNG file from its header (the first bytes only). */
static int
png_file_size(const char *path, uint64_t max_pixels, int *w, int *h)
{
	unsigned char buf[64];
	lb_png_info info;
	size_t got = 0;
	int fd = open(path, O_RDONLY | O_CLOEXEC);

	if (fd < 0)
		return -1;
	while (got < sizeof buf) {
		ssize_t r = read(fd, buf + got, sizeof buf - got);

		if (r < 0 && errno == EINTR)
			continue;
		if (r <= 0)
			break;
		got += (size_t)r;
	}
	close(fd);
	if (lb_png_probe(buf, got, max_pixels, &info, NULL) < 0)
		return -1;
	*w = info.w;
	*h = info.h;
	return 0;
}

static int
file_exists(const char *path)
{
	return access(path, F_OK) == 0;
}

/* Which frames of j are on disk. An unfinished job's frames are checked
 * (the last layer, written last, is there with the map's size); a
 * finished job's are taken as its status says. */
static void
scan_frames(lbd_sched *s, job *j)
{
	int mw = 0, mh = 0, have_size = 0;

	for (int f = 0; f < j->total; f++) {
		char path[PATH_MAX], mpath[PATH_MAX];
		int w, h, ok;

		if (j->status == LBD_SUCCEEDED) {
			j->fstate[f] = FR_DONE;
			j->done++;
			continue;
		}
		if (lbd_store_frame_path(s->store, j->id, j->last_layer, f, path,
					 sizeof path) < 0 || !file_exists(path))
			continue;
		if (is_terminal(j->status)) {
			ok = 1;
		} else {
			int i = j->spec.n_normals > 1 ? f : 0;

			if (i > 0 || !have_size) {
				have_size = lbd_store_asset_path(s->store,
					j->spec.normals[i], mpath, sizeof mpath,
					NULL) == 0 &&
					png_file_size(mpath, s->cfg.max_pixels,
						      &mw, &mh) == 0;
			}
			ok = have_size &&
			     png_file_size(path, s->cfg.max_pixels, &w, &h) == 0 &&
			     w == mw && h == mh;
		}
		if (ok) {
			j->fstate[f] = FR_DONE;
			j->done++;
		}
	}
}

static void
read_status(lbd_sched *s, job *j)
{
	char *text = lbd_store_job_read(s->store, j->id, "status.json", NULL);
	json_t *doc = text ? json_loads(text, 0, NULL) : NULL;
	const char *err;
	lbd_status st;

	free(text);
	if (!json_is_object(doc) ||
	    lbd_status_parse(json_string_value(json_object_get(doc, "status")),
			     &st) < 0) {
		lbd_log("job %s: no readable status.json; queued again", j->id);
		j->status = LBD_QUEUED;
		j->created = now_real();
		j->ver = 1;	/* written when recovery ends */
		json_decref(doc);
		return;
	}
	j->status = st;
	j->created = time_value(json_object_get(doc, "created_at"));
	j->started = time_value(json_object_get(doc, "started_at"));
	j->finished = time_value(json_object_get(doc, "finished_at"));
	if (j->created <= 0)
		j->created = now_real();
	err = json_string_value(json_object_get(doc, "error"));
	if (err != NULL)
		j->error = strdup(err);
	json_decref(doc);
}

static job *
recover_one(lbd_sched *s, const char *id)
{
	lb_error err;
	lb_spec spec;
	char *text;
	job *j;

	lb_error_clear(&err);
	text = lbd_store_job_read(s->store, id, "spec.json", &err);
	if (text == NULL) {
		lbd_log("job %s: skipped: %s", id, err.msg);
		return NULL;
	}
	if (lb_job_parse(text, strlen(text), &spec, 1, NULL, NULL, &err) < 0) {
		lbd_log("job %s: skipped: spec.json: %s", id, err.msg);
		free(text);
		return NULL;
	}
	free(text);
	j = job_new(id, &spec);
	lb_spec_free(&spec);
	if (j == NULL) {
		lbd_log("job %s: skipped: out of memory", id);
		return NULL;
	}
	read_status(s, j);
	scan_frames(s, j);
	j->written_ver = 0;
	for (int f = 0; f < j->total; f++)
		if (j->fstate[f] == FR_DONE)
			add_event(j, EV_FRAME, f);
	add_event(j, EV_PROGRESS, j->done);
	if (is_terminal(j->status)) {
		add_event(j, EV_DONE, 0);
		j->done_emitted = j->final_persisted = 1;
	}
	return j;
}

static int
cmp_created(const void *a, const void *b)
{
	const job *x = *(job *const *)a, *y = *(job *const *)b;

	if (x->created != y->created)
		return x->created < y->created ? -1 : 1;
	return strcmp(x->id, y->id);
}

static int
recover(lbd_sched *s, lb_error *err)
{
	char **ids = NULL;
	job **list;
	int n = 0, k = 0, left[LBD_NSTATUS] = { 0 };

	if (lbd_store_list_jobs(s->store, &ids, &n, err) < 0)
		return -1;
	list = calloc(n > 0 ? (size_t)n : 1, sizeof *list);
	if (list == NULL) {
		for (int i = 0; i < n; i++)
			free(ids[i]);
		free(ids);
		return lb_error_nomem(err, "job list");
	}
	for (int i = 0; i < n; i++) {
		job *j = recover_one(s, ids[i]);

		if (j != NULL)
			list[k++] = j;
		free(ids[i]);
	}
	free(ids);
	if (k > 1)
		qsort(list, (size_t)k, sizeof *list, cmp_created);
	for (int i = 0; i < k; i++) {
		job *j = list[i];
		int finish = !is_terminal(j->status) && j->done == j->total;

		if (registry_add(s, j) < 0) {
			lbd_log("job %s: skipped: out of memory", j->id);
			job_destroy(j);
			continue;
		}
		if (finish)	/* every frame was on disk already */
			finish_locked(s, j, LBD_SUCCEEDED, NULL);
		if (j->ver > 0 || finish) {
			pthread_mutex_unlock(&s->mu);
			job_changed(s, j, 1, 0);
			pthread_mutex_lock(&s->mu);
		}
		left[j->status]++;
	}
	free(list);
	lbd_log("recovered %d jobs (%d queued, %d running, %d finished)", k,
		left[LBD_QUEUED], left[LBD_RUNNING],
		left[LBD_SUCCEEDED] + left[LBD_FAILED] + left[LBD_CANCELED]);
	return 0;
}

/* ---- life cycle ---- */

static void
free_all(lbd_sched *s)
{
	for (int i = 0; i < s->njobs; i++)
		job_unref(s->jobs[i]);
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
	s->threads = calloc((size_t)workers, sizeof *s->threads);
	if (s->threads == NULL) {
		lb_error_nomem(err, "worker threads");
		free_all(s);
		return NULL;
	}
	pthread_mutex_lock(&s->mu);
	if (recover(s, err) < 0) {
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
		e = pthread_create(&s->threads[i], NULL, worker_main, s);
		if (e != 0) {
			char buf[128];

			pthread_mutex_lock(&s->mu);
			s->alive--;
			pthread_mutex_unlock(&s->mu);
			lb_error_set(err, LB_EIO, NULL,
				     "cannot start worker thread %d: %s", i + 1,
				     strerror_r(e, buf, sizeof buf) == 0 ? buf :
				     "error");
			stop_workers(s, INT_MAX / 4);
			for (int k = 0; k < s->nthreads; k++)
				pthread_join(s->threads[k], NULL);
			free_all(s);
			return NULL;
		}
		s->nthreads++;
	}
	lbd_log("scheduler: %d workers, at most %d jobs running at once",
		workers, s->max_running);
	return s;
}

void
lbd_sched_free(lbd_sched *s, int timeout_s)
{
	int left;

	if (s == NULL)
		return;
	stop_workers(s, timeout_s);
	pthread_mutex_lock(&s->mu);
	left = s->alive;
	pthread_mutex_unlock(&s->mu);
	/* Every job's status as it is now. A running job stays "running"
	 * on disk, so the next start resumes it from its frames on disk. */
	for (int i = 0; i < s->njobs; i++) {
		job *j = s->jobs[i];

		pthread_mutex_lock(&s->mu);
		if (!is_terminal(j->status))
			j->ver++;	/* the latest progress count */
		pthread_mutex_unlock(&s->mu);
		persist(s, j);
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
	if (asset_path(s, field, id, path, sizeof path, err) < 0)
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
	if (spec->k > s->cfg.max_k)
		return lb_error_set(err, LB_EINVAL, "params.k",
				    "params.k: must be at most %d on this server",
				    s->cfg.max_k);
	if (spec->n_normals < 1 || spec->normals == NULL)
		return lb_error_set(err, LB_EINVAL, "normals",
				    "normals: is required");
	if (check_asset(s, "exemplar", spec->exemplar, err) < 0)
		return -1;
	for (int i = 0; i < spec->n_normals; i++) {
		char field[32];

		normals_field(field, sizeof field, spec->n_normals, i);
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
	text = status_text_locked(&tmp);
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
	double created = now_real();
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
	j = job_new(id, spec);
	if (j == NULL) {
		(void)lbd_store_job_remove(s->store, id, NULL);
		lb_error_nomem(err, "job");
		goto fail_reserved;
	}
	j->status = LBD_QUEUED;
	j->created = created;
	j->ver = j->written_ver = 1;
	add_event(j, EV_PROGRESS, 0);
	pthread_mutex_lock(&s->mu);
	s->reserved--;
	if (registry_add(s, j) < 0) {
		pthread_mutex_unlock(&s->mu);
		*spec = j->spec;	/* give it back untouched */
		lb_spec_init(&j->spec);
		job_destroy(j);
		(void)lbd_store_job_remove(s->store, id, NULL);
		pthread_mutex_unlock(&s->gc_mu);
		return lb_error_nomem(err, "job registry");
	}
	pthread_cond_broadcast(&s->work_cv);
	pthread_mutex_unlock(&s->mu);
	pthread_mutex_unlock(&s->gc_mu);
	lbd_log("job %s queued (%d frames)", id, frames);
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

static json_t *
time_doc(double t)
{
	char buf[40];

	if (t <= 0)
		return json_null();
	lbd_rfc3339(t, buf, sizeof buf);
	return json_string(buf);
}

static json_t *
frame_url(const job *j, int f)
{
	char url[96];

	snprintf(url, sizeof url, "/api/v1/jobs/%s/frames/%d.png", j->id, f);
	return json_string(url);
}

static json_t *
job_doc_locked(const job *j, int with_spec)
{
	json_t *doc = json_object(), *prog = json_object(), *frames = json_array();
	int bad = doc == NULL || prog == NULL || frames == NULL;

	if (!bad) {
		bad |= json_object_set_new(prog, "done", json_integer(j->done));
		bad |= json_object_set_new(prog, "total", json_integer(j->total));
		for (int f = 0; f < j->total && !bad; f++) {
			json_t *o;

			if (j->fstate[f] != FR_DONE)
				continue;
			o = json_pack("{s:i,s:o}", "index", f, "url",
				      frame_url(j, f));
			bad |= json_array_append_new(frames, o);
		}
		bad |= json_object_set_new(doc, "id", json_string(j->id));
		bad |= json_object_set_new(doc, "name", json_string(j->spec.name));
		bad |= json_object_set_new(doc, "status",
					   json_string(lbd_status_name(j->status)));
		bad |= json_object_set_new(doc, "progress", prog);
		prog = NULL;
		bad |= json_object_set_new(doc, "created_at", time_doc(j->created));
		bad |= json_object_set_new(doc, "started_at", time_doc(j->started));
		bad |= json_object_set_new(doc, "finished_at",
					   time_doc(j->finished));
		bad |= json_object_set_new(doc, "error", j->error ?
					   json_string(j->error) : json_null());
		if (with_spec)
			bad |= json_object_set_new(doc, "spec",
						   lb_job_to_json(&j->spec));
		bad |= json_object_set_new(doc, "frames", frames);
		frames = NULL;
	}
	json_decref(prog);
	json_decref(frames);
	if (bad) {
		json_decref(doc);
		return NULL;
	}
	return doc;
}

json_t *
lbd_sched_job_json(lbd_sched *s, const char *id)
{
	json_t *doc = NULL;
	job *j;

	pthread_mutex_lock(&s->mu);
	j = find_job(s, id);
	if (j != NULL && !j->deleting)
		doc = job_doc_locked(j, 1);
	pthread_mutex_unlock(&s->mu);
	return doc;
}

json_t *
lbd_sched_list_json(lbd_sched *s, int filter, int limit)
{
	json_t *doc = json_object(), *list = json_array();
	int n = 0, bad = doc == NULL || list == NULL;

	pthread_mutex_lock(&s->mu);
	for (int i = s->njobs - 1; i >= 0 && !bad; i--) {
		const job *j = s->jobs[i];

		if (j->deleting || (filter >= 0 && (int)j->status != filter))
			continue;
		if (limit > 0 && n >= limit)
			break;
		bad |= json_array_append_new(list, job_doc_locked(j, 0));
		n++;
	}
	pthread_mutex_unlock(&s->mu);
	if (!bad) {
		bad = json_object_set_new(doc, "jobs", list);
		list = NULL;
	}
	json_decref(list);
	if (bad) {
		json_decref(doc);
		return NULL;
	}
	return doc;
}

int
lbd_sched_frame_ready(lbd_sched *s, const char *id, int f)
{
	int rc = -1;
	job *j;

	pthread_mutex_lock(&s->mu);
	j = find_job(s, id);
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
	j = find_job(s, id);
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
	job *j;

	pthread_mutex_lock(&s->mu);
	j = find_job(s, id);
	if (j == NULL || j->deleting) {
		pthread_mutex_unlock(&s->mu);
		return -1;
	}
	if (is_terminal(j->status)) {
		pthread_mutex_unlock(&s->mu);
		return 1;
	}
	finish_locked(s, j, LBD_CANCELED, NULL);
	j->refs++;
	pthread_mutex_unlock(&s->mu);
	job_changed(s, j, 1, 1);
	return 0;
}

static int
delete_job(lbd_sched *s, const char *id, const char *how)
{
	lb_error err;
	int active;
	job *j;

	pthread_mutex_lock(&s->mu);
	j = find_job(s, id);
	if (j == NULL || j->deleting) {
		pthread_mutex_unlock(&s->mu);
		return -1;
	}
	j->deleting = 1;
	j->refs++;
	active = !is_terminal(j->status);
	if (active)
		finish_locked(s, j, LBD_CANCELED, NULL);
	pthread_mutex_unlock(&s->mu);
	if (active)
		job_changed(s, j, 1, 0);

	pthread_mutex_lock(&s->mu);
	while (j->inflight > 0)
		pthread_cond_wait(&s->idle_cv, &s->mu);
	registry_remove(s, j);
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
	job_changed(s, j, 0, 2);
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
	double cutoff = now_real() - ttl;

	if (ttl <= 0)
		return 0;	/* keep jobs forever */
	pthread_mutex_lock(&s->mu);
	if (s->njobs > 0)
		ids = malloc((size_t)s->njobs * sizeof *ids);
	for (int i = 0; ids != NULL && i < s->njobs; i++) {
		const job *j = s->jobs[i];

		if (is_terminal(j->status) && !j->deleting &&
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

/* ---- events ---- */

lbd_sub *
lbd_sched_subscribe(lbd_sched *s, const char *id, lbd_wake_fn wake, void *ctx)
{
	lbd_sub *sub;
	job *j;

	pthread_mutex_lock(&s->mu);
	j = find_job(s, id);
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
	sub_unref(sub);
	pthread_mutex_unlock(&s->mu);
}

/* The data line of event i, into buf; its length or -1 when it does not
 * fit. */
static int
event_data(const job *j, const event *e, char *buf, size_t cap)
{
	json_t *doc;
	char *text;
	int n;

	switch (e->type) {
	case EV_PROGRESS:
		n = snprintf(buf, cap, "{\"done\":%d,\"total\":%d}", e->val,
			     j->total);
		break;
	case EV_FRAME:
		n = snprintf(buf, cap,
			     "{\"index\":%d,\"url\":\"/api/v1/jobs/%s/frames/%d.png\"}",
			     e->val, j->id, e->val);
		break;
	default:
		doc = json_pack("{s:s,s:o}", "status",
				lbd_status_name(j->status), "error",
				j->error ? json_string(j->error) : json_null());
		text = doc ? json_dumps(doc, JSON_COMPACT) : NULL;
		json_decref(doc);
		n = text ? snprintf(buf, cap, "%s", text) : -1;
		free(text);
		break;
	}
	return n < 0 || (size_t)n >= cap ? -1 : n;
}

size_t
lbd_sched_events(lbd_sched *s, lbd_sub *sub, uint64_t *last, char *buf,
		 size_t cap, int *ended)
{
	static const char *const names[] = { "progress", "frame", "done" };
	size_t used = 0;
	job *j = sub->j;

	*ended = 0;
	if (cap == 0)
		return 0;
	buf[0] = '\0';
	pthread_mutex_lock(&s->mu);
	for (uint64_t i = *last; i < j->nev; i++) {
		const event *e = &j->evs[i];
		char data[LB_ERROR_MSG_MAX * 8 + 256];	/* an escaped error */
		int n = event_data(j, e, data, sizeof data);
		int m;

		if (n < 0)
			break;
		m = snprintf(buf + used, cap - used,
			     "id: %" PRIu64 "\nevent: %s\ndata: %s\n\n", i + 1,
			     names[e->type], data);
		if (m < 0 || (size_t)m >= cap - used) {
			buf[used] = '\0';
			break;
		}
		used += (size_t)m;
		*last = i + 1;
	}
	*ended = j->done_emitted && *last >= j->nev;
	pthread_mutex_unlock(&s->mu);
	return used;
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

		if (!is_terminal(j->status))
			out->queue_depth += j->total - j->done - j->running;
	}
	out->workers = s->nthreads;
	out->busy = s->busy;
	out->nbuckets = NBUCKETS;
	for (int b = 0; b < NBUCKETS; b++) {
		cum += s->hist[b];
		out->bucket_le[b] = bucket_le[b];
		out->bucket_count[b] = cum;
	}
	out->render_seconds_sum = s->render_sum;
	out->render_count = s->render_count;
	pthread_mutex_unlock(&s->mu);
}
