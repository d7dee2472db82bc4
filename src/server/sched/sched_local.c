/* backend = local (sched_local.h): the workers render the frames. A
 * worker takes the next frame round-robin (sched_fair.c chooses whose),
 * prepares a job's plan once, renders, encodes and writes frames. */
#include "server/sched/sched_local.h"

#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/clock.h"
#include "core/inspect.h"
#include "core/prepare.h"
#include "io/field.h"
#include "io/map.h"
#include "io/png.h"
#include "server/log.h"
#include "server/sched/sched_assets.h"
#include "server/sched/sched_fair.h"
#include "server/sched/sched_job.h"
#include "server/sched/sched_metrics.h"
#include "server/sched/sched_room.h"
#include "server/sched/sched_subs.h"

static lb_guide *
load_map(lbd_sched *s, const job *j, int i, lb_error *err)
{
	return lbd_asset_map(s->store, &s->cfg, &j->spec, i, err);
}

/* The threads a frame's map may decode on: its worker's, and the
 * workers idle when the frame started (fewer frames to render than
 * workers: a job's last ones, a lone short job), never more than the
 * pool's size, so the cores the pool was given are not oversubscribed
 * by more than the few milliseconds a worker takes to wake. s->mu held. */
static int
decode_threads(const lbd_sched *s)
{
	int idle = s->nworkers - s->busy;

	return 1 + (idle > 0 ? idle : 0);
}

/* Add the lines of text (one a line) to j's "warnings", each once (a
 * recovered job's preparation finds them again); s->mu not held. */
static void
add_warnings(lbd_sched *s, job *j, const char *text)
{
	const char *line = text;

	pthread_mutex_lock(&s->mu);
	while (line != NULL && *line != '\0') {
		const char *end = strchr(line, '\n');
		size_t n = end != NULL ? (size_t)(end - line) : strlen(line);
		size_t old = j->warnings != NULL ? strlen(j->warnings) : 0;
		int seen = 0;

		for (const char *p = j->warnings; p != NULL && *p != '\0';) {
			const char *e = strchr(p, '\n');
			size_t m = e != NULL ? (size_t)(e - p) : strlen(p);

			if (m == n && memcmp(p, line, n) == 0)
				seen = 1;
			p = e != NULL ? e + 1 : NULL;
		}
		if (!seen) {
			char *w = realloc(j->warnings, old + n + 2);

			if (w == NULL)
				break;
			if (old > 0)
				w[old++] = '\n';
			memcpy(w + old, line, n);
			w[old + n] = '\0';
			j->warnings = w;
			lbd_log("job %s: warning: %.*s", j->id, (int)n, line);
		}
		line = end != NULL ? end + 1 : NULL;
	}
	pthread_mutex_unlock(&s->mu);
}

/* What core/inspect.h finds in `what` ("exemplar", "normals[0]", with the
 * asset id), each line prefixed with them. */
static void
add_inspected(lbd_sched *s, job *j, const char *what, const char *id,
	      char *text)
{
	char line[LB_INSPECT_WARNINGS_MAX + 160], *l, *next;

	for (l = text; l != NULL && *l != '\0'; l = next) {
		next = strchr(l, '\n');
		if (next != NULL)
			*next++ = '\0';
		snprintf(line, sizeof line, "%s: asset %s: %s", what, id, l);
		add_warnings(s, j, line);
	}
}

/* How much of the normals map 0 needs the exemplar's own normal map
 * shows, for the job's "warnings" (a job without one: nothing). */
static void
note_coverage(lbd_sched *s, job *j, const lb_plan *plan, const lb_guide *map0)
{
	char text[256];

	if (j->spec.exemplar_normals != NULL &&
	    lb_plan_coverage_warning(plan, map0, "frame 0", text,
				     sizeof text) > 0)
		add_warnings(s, j, text);
}

/* What map 0 suggests about the job's conventions and what it holds, and
 * what of it the exemplar's normal map covers, for its "warnings" (the
 * first decode of map 0; s->mu not held). */
static void
note_conventions(lbd_sched *s, job *j, const lb_plan *plan,
		 const lb_guide *map0)
{
	char text[LB_INSPECT_WARNINGS_MAX > 2 * LB_GUIDE_WARNING_MAX ?
		  LB_INSPECT_WARNINGS_MAX : 2 * LB_GUIDE_WARNING_MAX];
	char field[32];

	lbd_normals_field(field, sizeof field, j->spec.n_normals, 0);
	if (lb_inspect_map_warnings(map0, text, sizeof text) > 0)
		add_inspected(s, j, field, j->spec.normals[0], text);
	if (lb_guide_warning(lb_guide_conventions(map0), &j->spec, text,
			     sizeof text) > 0)
		add_warnings(s, j, text);
	note_coverage(s, j, plan, map0);
}

/* What the exemplar and its normal map (exn, NULL: none) look like, for
 * the job's "warnings". */
static void
note_exemplar(lbd_sched *s, job *j, const lb_image *ex, const lb_guide *exn)
{
	char text[LB_INSPECT_WARNINGS_MAX];

	/* a painting with a map of its own need not be a lit sphere */
	if (exn == NULL &&
	    lb_inspect_exemplar_warnings(ex, text, sizeof text) > 0)
		add_inspected(s, j, "exemplar", j->spec.exemplar, text);
	/* its conventions (a map that holds no normals is refused by its
	 * decode), naming exemplar_guide's keys */
	if (exn != NULL &&
	    lb_map_exemplar_warnings(exn, &j->spec, text, sizeof text) > 0)
		add_inspected(s, j, "exemplar_normals", j->spec.exemplar_normals,
			      text);
}

/* lb_prepare_plan's inputs for the daemon: the job's stored assets. */
typedef struct prep_ctx {
	lbd_sched *s;
	const job *j;
} prep_ctx;

static lb_image *
prep_exemplar(void *ctx, lb_error *err)
{
	prep_ctx *c = ctx;

	return lbd_asset_exemplar(c->s->store, &c->s->cfg, c->j->spec.exemplar,
				  err);
}

static lb_guide *
prep_exemplar_normals(void *ctx, lb_error *err)
{
	prep_ctx *c = ctx;

	return lbd_asset_exemplar_normals(c->s->store, &c->s->cfg, &c->j->spec,
					  err);
}

static lb_guide *
prep_map(void *ctx, lb_error *err)
{
	prep_ctx *c = ctx;

	return load_map(c->s, c->j, 0, err);
}

/* The job's plan, from its exemplar and the exemplar's normal map (into
 * *exn, the caller's to free; NULL when the job has none), and its map for
 * a one-map job, on a thread of its own with more than one worker; the
 * exemplar's error, if any, is the one reported. */
static int
prepare_inputs(lbd_sched *s, job *j, detached *out, lb_guide **exn,
	       lb_error *err)
{
	prep_ctx c = { s, j };
	lb_cancel stop = { &j->stop, 0.0 };
	lb_prepare_inputs in = {
		.ctx = &c, .exemplar = prep_exemplar, .map = prep_map,
		.stop = &stop,
		/* NULL: the sphere, as before */
		.exemplar_normals = j->spec.exemplar_normals != NULL ?
				    prep_exemplar_normals : NULL,
	};
	double t0 = lb_clock_mono();
	lb_prepared p;
	int rc;

	if (s->cfg.frame_timeout_s > 0)
		stop.deadline = t0 + s->cfg.frame_timeout_s;

	out->plan = lb_plan_alloc(&j->spec, err);
	if (out->plan == NULL)
		return -1;
	rc = lb_prepare_plan(out->plan, s->nworkers, &in, &p);
	out->ex = p.ex;
	out->map = p.map;
	*exn = p.exn;	/* the plan keeps a copy of what it needs */
	if (rc < 0) {
		*err = *lb_prepared_error(&p);
		if (err->code == LB_ECANCELED && lb_cancel_timed_out(&stop))
			lb_error_set(err, LB_ECANCELED, NULL,
				     "the preparation stopped after %.0f s: it took longer than frame_timeout (%d s)",
				     lb_clock_mono() - t0, s->cfg.frame_timeout_s);
		return -1;
	}
	/* a sequence with position passes: every frame's surface clustering
	 * measures in frame 0's box */
	if (j->spec.n_normals > 1 && j->spec.n_position > 0) {
		lb_guide *map0 = load_map(s, j, 0, err);

		if (map0 == NULL)
			return -1;
		rc = lb_plan_set_surface(out->plan, map0, err);
		lb_guide_free(map0);
	}
	return rc;
}

/* Entered and left with s->mu held; j was marked preparing. */
static void
do_prepare(lbd_sched *s, job *j)
{
	detached d = { NULL, NULL, NULL };
	lb_guide *exn = NULL;
	lb_error err;
	int rc, failed = 0;

	pthread_mutex_unlock(&s->mu);
	lb_error_clear(&err);
	rc = prepare_inputs(s, j, &d, &exn, &err);
	if (rc == 0 && d.ex != NULL)
		note_exemplar(s, j, d.ex, exn);
	lb_guide_free(exn);
	if (rc == 0 && d.map != NULL)
		note_conventions(s, j, d.plan, d.map);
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
		/* stopped by the daemon's shutdown: still running on disk,
		 * prepared again after the restart */
		if (j->status == LBD_RUNNING &&
		    !(s->stopping && err.code == LB_ECANCELED)) {
			lb_field_name(&err);	/* a core error names its field */
			lbd_job_finish_locked(s, j, LBD_FAILED, err.msg);
			failed = 1;
		}
	}
	pthread_cond_broadcast(&s->work_cv);	/* its frames are ready */
	if (j->inflight == 0)	/* a deletion may wait for it */
		pthread_cond_broadcast(&s->idle_cv);
	pthread_mutex_unlock(&s->mu);
	lbd_job_changed(s, j, failed, 1);
	pthread_mutex_lock(&s->mu);
}

/* Render frame f and write its layers, the last one last. A frame is all
 * its layers or none: when one cannot be written (disk full), the layers
 * already written are removed again, so a failed frame takes no space.
 * `stop` ends it early (LB_ECANCELED): the job canceled, or the frame
 * past frame_timeout. */
static int
render_frame(lbd_sched *s, job *j, const lb_plan *plan, int f, int threads,
	     const lb_cancel *stop, lb_error *err)
{
	lb_guide *map = NULL;
	lb_frame fr;
	unsigned written = 0;
	int rc = -1;

	if (lb_plan_is_sequence(plan)) {
		map = lbd_asset_map_threads(s->store, &s->cfg, &j->spec, f,
					    threads, err);
		if (map == NULL)
			return -1;
		if (f == 0)
			note_conventions(s, j, plan, map);
	}
	memset(&fr, 0, sizeof fr);
	if (lb_plan_render_until(plan, f, map, stop, &fr, err) < 0) {
		lb_guide_free(map);
		return -1;
	}
	for (int k = 0; k <= LB_NLAYERS; k++) {
		lb_layer l = k < LB_NLAYERS ? (lb_layer)k : j->last_layer;
		unsigned char *png = NULL;
		size_t len = 0;
		int w;

		if (k < LB_NLAYERS && l == j->last_layer)
			continue;	/* written after the others */
		if (!(j->spec.layers & LB_LAYER_BIT(l)))
			continue;
		if (lb_cancel_check(stop, err) < 0)	/* between encodes */
			goto out;
		if (fr.layer[l] == NULL) {
			lb_error_set(err, LB_EINTERNAL, NULL,
				     "the renderer produced no '%s' layer",
				     lb_layer_name(l));
			goto out;
		}
		if (lb_png_encode(fr.layer[l], j->spec.compression, &png, &len,
				  err) < 0)
			goto out;
		w = lbd_sched_make_room(s, len, err);
		if (w == 0)
			w = lbd_store_frame_write(s->store, j->id, l, f, png, len,
						  err);
		free(png);
		if (w < 0)
			goto out;
		written |= LB_LAYER_BIT(l);
	}
	rc = 0;
out:
	for (int l = 0; rc < 0 && l < LB_NLAYERS; l++)
		if (written & LB_LAYER_BIT(l))
			lbd_store_frame_remove(s->store, j->id, (lb_layer)l, f);
	lb_frame_release(&fr);
	lb_guide_free(map);
	return rc;
}

/* Entered and left with s->mu held; frame f of j was marked running. */
static void
do_frame(lbd_sched *s, job *j, int f)
{
	const lb_plan *plan = j->plan;
	lb_cancel stop = { &j->stop, 0.0 };
	lb_error err;
	double t0, dt, now;
	int rc, write = 0, threads = decode_threads(s);

	pthread_mutex_unlock(&s->mu);
	lb_error_clear(&err);
	t0 = lb_clock_mono();
	if (s->cfg.frame_timeout_s > 0)
		stop.deadline = t0 + s->cfg.frame_timeout_s;
	rc = render_frame(s, j, plan, f, threads, &stop, &err);
	dt = lb_clock_mono() - t0;
	if (rc < 0 && err.code == LB_ECANCELED && lb_cancel_timed_out(&stop))
		lb_error_set(&err, LB_ECANCELED, NULL,
			     "stopped after %.0f s: it took longer than frame_timeout (%d s)",
			     dt, s->cfg.frame_timeout_s);
	now = lb_clock_real();
	pthread_mutex_lock(&s->mu);
	j->running--;
	j->inflight--;
	s->busy--;
	if (rc == 0) {
		int b = 0;

		j->fstate[f] = FR_DONE;
		j->done++;
		s->frames_rendered++;
		while (b < NBUCKETS && dt > lbd_bucket_le[b])
			b++;
		if (b < NBUCKETS)
			s->hist[b]++;
		s->render_sum += dt;
		s->render_count++;
		lbd_job_event(j, EV_PROGRESS, j->done);
		lbd_job_event(j, EV_FRAME, f);
		if (j->status == LBD_RUNNING && j->done == j->total) {
			lbd_job_finish_locked(s, j, LBD_SUCCEEDED, NULL);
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
		/* a frame stopped by the shutdown is rendered after the
		 * restart: no failure */
		if (j->status == LBD_RUNNING && j->fail_pending == NULL &&
		    !(s->stopping && err.code == LB_ECANCELED)) {
			lb_field_name(&err);	/* a core error names its field */
			snprintf(msg, sizeof msg, "frame %d: %s", f, err.msg);
			/* the frames still rendering finish (or fail and
			 * remove what they wrote) before the job says so */
			if (j->inflight > 0)
				j->fail_pending = strdup(msg);
			if (j->fail_pending == NULL) {
				lbd_job_finish_locked(s, j, LBD_FAILED, msg);
				write = 1;
			}
		}
	}
	if (j->fail_pending != NULL && j->inflight == 0) {
		if (j->status == LBD_RUNNING) {
			lbd_job_finish_locked(s, j, LBD_FAILED, j->fail_pending);
			write = 1;
		}
		free(j->fail_pending);
		j->fail_pending = NULL;
	}
	if (j->inflight == 0)
		pthread_cond_broadcast(&s->idle_cv);
	pthread_mutex_unlock(&s->mu);
	lbd_job_changed(s, j, write, 1);
	pthread_mutex_lock(&s->mu);
}

/* A running job a worker can take something of: a frame left to render
 * and its plan ready, or its preparation not yet begun. Advances
 * next_todo past frames done. */
static int
has_work(lbd_sched *s, job *j)
{
	(void)s;
	if (j->status != LBD_RUNNING || j->deleting || j->fail_pending)
		return 0;
	while (j->next_todo < j->total && j->fstate[j->next_todo] != FR_TODO)
		j->next_todo++;
	if (j->next_todo >= j->total)
		return 0;
	return j->plan != NULL || !j->preparing;
}

/* A worker's turn (s->mu held): a frame or the preparation of the running
 * job whose turn it is (sched_fair.c chooses it), with a reference. */
static int
local_work(lbd_sched *s)
{
	job *j;
	int f;

	if ((j = lbd_fair_next(s, has_work)) == NULL)
		return 0;
	j->inflight++;
	j->refs++;
	s->busy++;
	if (j->plan == NULL) {
		j->preparing = 1;
		do_prepare(s, j);
		return 1;
	}
	f = j->next_todo;	/* has_work found it */
	j->fstate[f] = FR_RUNNING;
	j->running++;
	do_frame(s, j, f);
	return 1;
}

const lbd_sched_backend lbd_backend_local = {
	.name = "local",
	.work = local_work,
};
