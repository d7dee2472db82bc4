/* Animation exports (sched.h): a succeeded job's frames of one layer
 * encoded once, on the worker pool, by `litblit encode` in a child
 * process, into the job's folder. The request side (lbd_sched_export)
 * answers from the file on disk or the task in the job's list, queueing a
 * task when there is neither; a worker takes the oldest queued task
 * (lbd_export_pick) and runs the CLI (lbd_export_run). A task lives until
 * its file is made, or, failed, until its failure has been reported once,
 * so that the next request tries again. */
#include "server/sched/sched_export.h"

#include <limits.h>
#include <signal.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "core/clock.h"
#include "io/png.h"
#include "server/log.h"
#include "server/sched/sched_job.h"
#include "server/sched/sched_room.h"
#include "server/sched/sched_spawn.h"

/* "animation_<layer>[_q<Q>][_<rrggbb>].<ext>": every parameter that
 * changes the file, nothing that does not (GIF has no quality, only MP4
 * a background). */
static int
export_name(const lbd_export_req *q, char *buf, size_t cap)
{
	const char *ext = lb_anim_format_name(q->format);
	const char *layer = lb_layer_name(q->layer);
	char qs[16] = "", bg[16] = "";
	int n;

	if (ext == NULL || layer == NULL)
		return -1;
	if (q->format != LB_ANIM_GIF) {
		if (q->quality < 0)
			snprintf(qs, sizeof qs, "_qd");
		else
			snprintf(qs, sizeof qs, "_q%d", q->quality);
	}
	if (q->format == LB_ANIM_MP4)
		snprintf(bg, sizeof bg, "_%02x%02x%02x", q->background[0],
			 q->background[1], q->background[2]);
	n = snprintf(buf, cap, LBD_EXPORT_PREFIX "%s%s%s.%s", layer, qs, bg,
		     ext);
	return n > 0 && (size_t)n < cap ? 0 : -1;
}

static export_task *
find_task(const job *j, const char *name)
{
	for (export_task *t = j->exports; t != NULL; t = t->next)
		if (strcmp(t->name, name) == 0)
			return t;
	return NULL;
}

static void
unlink_task(job *j, export_task *t)
{
	for (export_task **p = &j->exports; *p != NULL; p = &(*p)->next)
		if (*p == t) {
			*p = t->next;
			break;
		}
	free(t->error);
	free(t);
}

/* What the request sees of the job and its task (s->mu held): 1 when
 * *out is the answer, 0 when the file on disk decides. */
static int
look_locked(lbd_sched *s, const char *id, const char *name, int probe,
	    lbd_export *out)
{
	job *j = lbd_job_find(s, id);
	export_task *t;

	if (j == NULL || j->deleting) {
		out->state = LBD_EXPORT_NO_JOB;
		return 1;
	}
	out->status = j->status;
	out->done = j->done;
	out->total = j->total;
	out->layers = j->spec.layers;
	if (j->status != LBD_SUCCEEDED) {
		out->state = LBD_EXPORT_NOT_READY;
		return 1;
	}
	if ((t = find_task(j, name)) == NULL)
		return 0;
	if (t->error != NULL) {
		out->state = LBD_EXPORT_FAILED;
		snprintf(out->error, sizeof out->error, "%s", t->error);
		if (!probe)	/* reported: the next request retries */
			unlink_task(j, t);
		return 1;
	}
	out->state = LBD_EXPORT_PENDING;
	out->running = t->running;
	return 1;
}

/* The client's share of the pending exports, and the job's variants:
 * `files` made, `old` of them replaceable (s->mu held): 0, or -1 with
 * LB_ELIMIT. */
static int
admit_locked(lbd_sched *s, const char *id, const lbd_export_req *req,
	     int files, int old, lb_error *err)
{
	int share = lbd_config_share(&s->cfg, LBD_EXPORTS_PENDING_MAX);
	int mine = 0, pending = 0;
	job *j = lbd_job_find(s, id);

	for (int i = 0; i < s->njobs; i++)
		for (export_task *t = s->jobs[i]->exports; t != NULL;
		     t = t->next) {
			if (t->error != NULL)
				continue;
			mine += strcmp(t->req.client, req->client) == 0;
			pending += s->jobs[i] == j;
		}
	if (share > 0 && share < LBD_EXPORTS_PENDING_MAX && mine >= share)
		return lb_error_set(err, LB_ELIMIT, NULL,
				    "this client already has %d animations being made, its share of the %d the server makes at a time (client_share %d%%), so that others keep room; retry when they are done",
				    mine, LBD_EXPORTS_PENDING_MAX,
				    s->cfg.client_share);
	/* each new one beyond LBD_EXPORTS_PER_JOB replaces an old one */
	if (files + pending >= LBD_EXPORTS_PER_JOB + old)
		return lb_error_set(err, LB_ELIMIT, NULL,
				    "job %s keeps %d animations, the most a job keeps, all made or asked for in the last %d s; ask for one of those, or for this one later",
				    id, LBD_EXPORTS_PER_JOB, LBD_EXPORT_KEEP_S);
	return 0;
}

int
lbd_sched_export(lbd_sched *s, const char *id, const lbd_export_req *req,
		 lbd_export *out, lb_error *err)
{
	char frame[PATH_MAX];
	lb_png_info info;
	lb_error ferr;
	lb_anim_opts o;
	struct stat st;
	export_task *t;
	double fps, mpix_frames;
	int decided, files, old;
	job *j;

	memset(out, 0, sizeof *out);
	if (export_name(req, out->name, sizeof out->name) < 0)
		return lb_error_set(err, LB_EINVAL, "format",
				    "not an animation format or layer");
	pthread_mutex_lock(&s->mu);
	decided = look_locked(s, id, out->name, req->probe, out);
	j = decided ? NULL : lbd_job_find(s, id);
	fps = j != NULL ? j->spec.fps : 0;
	pthread_mutex_unlock(&s->mu);
	if (decided)
		return 0;
	if (!(out->layers & LB_LAYER_BIT(req->layer))) {
		out->state = LBD_EXPORT_NO_LAYER;
		return 0;
	}
	if (lbd_store_job_file_path(s->store, id, out->name, out->path,
				    sizeof out->path, err) < 0)
		return -1;
	if (stat(out->path, &st) == 0 && S_ISREG(st.st_mode)) {
		out->state = LBD_EXPORT_READY;
		return 0;
	}
	if (req->probe) {
		out->state = LBD_EXPORT_NOT_MADE;
		return 0;
	}

	/* what the format can hold, and the budget, from frame 0's header */
	lb_error_clear(&ferr);
	if (lbd_store_frame_path(s->store, id, req->layer, 0, frame,
				 sizeof frame) < 0 ||
	    lb_png_file_info(frame, s->cfg.max_pixels, &info, &ferr) < 0) {
		/* the file and why into the log: an answer names no path */
		if (ferr.code != LB_OK)
			lbd_log("job %s: export: %s", id, ferr.msg);
		return lb_error_set(err, LB_EIO, NULL,
				    "job %s: cannot read its frame 0 (%s layer)",
				    id, lb_layer_name(req->layer));
	}
	lb_anim_opts_init(&o);
	o.format = req->format;
	o.fps = fps;
	o.quality = req->quality;
	memcpy(o.background, req->background, 3);
	if (lb_anim_check(info.w, info.h, &o, err) < 0) {
		const char *name = lb_anim_format_name(req->format);

		if (strncmp(err->msg, name, strlen(name)) != 0)
			lb_error_prefix(err, "%s: ", name);
		return -1;
	}
	mpix_frames = (double)info.w * info.h / 1e6 * out->total;
	if (s->cfg.max_job_cost > 0 && mpix_frames > s->cfg.max_job_cost)
		return lb_error_set(err, LB_EINVAL, NULL,
				    "the animation costs %.0f (megapixels x frames: %d frames of %dx%d), over the daemon's budget max_job_cost %d",
				    mpix_frames, out->total, info.w, info.h,
				    s->cfg.max_job_cost);

	/* the job's folder is read before s->mu is taken */
	lbd_store_export_census(s->store, id, LBD_EXPORT_KEEP_S, &files, &old);
	pthread_mutex_lock(&s->mu);
	if (look_locked(s, id, out->name, 0, out)) {	/* it changed meanwhile */
		pthread_mutex_unlock(&s->mu);
		return 0;
	}
	if (s->exports_queued + s->exports_running >= LBD_EXPORTS_PENDING_MAX) {
		pthread_mutex_unlock(&s->mu);
		return lb_error_set(err, LB_ELIMIT, NULL,
				    "%d animations are being made; try again shortly",
				    LBD_EXPORTS_PENDING_MAX);
	}
	if (admit_locked(s, id, req, files, old, err) < 0) {
		pthread_mutex_unlock(&s->mu);
		return -1;
	}
	if ((t = calloc(1, sizeof *t)) == NULL) {
		pthread_mutex_unlock(&s->mu);
		return lb_error_nomem(err, "export");
	}
	j = lbd_job_find(s, id);
	memcpy(t->name, out->name, sizeof t->name);
	t->req = *req;
	t->order = ++s->export_order;
	t->next = j->exports;
	j->exports = t;
	s->exports_queued++;
	pthread_cond_broadcast(&s->work_cv);
	pthread_mutex_unlock(&s->mu);
	out->state = LBD_EXPORT_PENDING;
	return 0;
}

export_task *
lbd_export_pick(lbd_sched *s, job **out)
{
	export_task *best = NULL;
	job *bj = NULL;

	if (s->exports_queued == 0 || s->exports_running >= s->cfg.max_exports)
		return NULL;
	for (int i = 0; i < s->njobs; i++) {
		job *j = s->jobs[i];

		if (j->deleting)
			continue;
		for (export_task *t = j->exports; t != NULL; t = t->next)
			if (!t->running && t->error == NULL &&
			    (best == NULL || t->order < best->order)) {
				best = t;
				bj = j;
			}
	}
	if (best == NULL)
		return NULL;
	best->running = 1;
	s->exports_queued--;
	s->exports_running++;
	bj->inflight++;
	bj->refs++;
	s->busy++;
	*out = bj;
	return best;
}

void
lbd_export_drop(lbd_sched *s, job *j)
{
	while (j->exports != NULL) {
		export_task *t = j->exports;

		if (s != NULL && !t->running && t->error == NULL)
			s->exports_queued--;
		unlink_task(j, t);
	}
}

/* ---- the encode ---- */

typedef struct watch {
	lbd_sched *s;
	job *j;
	double deadline;	/* CLOCK_MONOTONIC; 0 = none */
	int timed_out;
} watch;

static int
should_stop(void *ctx)
{
	watch *w = ctx;
	int stopping;

	if (atomic_load(&w->j->stop))
		return 1;
	if (w->deadline > 0 && lb_clock_mono() > w->deadline) {
		w->timed_out = 1;
		return 1;
	}
	pthread_mutex_lock(&w->s->mu);
	stopping = w->s->stopping;
	pthread_mutex_unlock(&w->s->mu);
	return stopping;
}

/* The CLI's last message line, its "litblit: " taken off and the job's
 * folder (a path of the daemon's) named as the job. */
static void
cli_message(const char *out, const char *dir, const char *id, char *msg,
	    size_t cap)
{
	const char *end = out + strlen(out), *start, *hit;
	size_t dl = strlen(dir), used = 0;
	char line[LB_ERROR_MSG_MAX];

	while (end > out && (end[-1] == '\n' || end[-1] == ' '))
		end--;
	start = end;
	while (start > out && start[-1] != '\n')
		start--;
	snprintf(line, sizeof line, "%.*s", (int)(end - start), start);
	start = strncmp(line, "litblit: ", 9) == 0 ? line + 9 : line;
	msg[0] = '\0';
	while ((hit = strstr(start, dir)) != NULL && used + 1 < cap) {
		const char *after = hit + dl;
		int n;

		if (*after == '/')	/* a file of the job: its own name */
			n = snprintf(msg + used, cap - used, "%.*s",
				     (int)(hit - start), start);
		else
			n = snprintf(msg + used, cap - used, "%.*sjob %s",
				     (int)(hit - start), start, id);
		if (n < 0)
			break;
		used += (size_t)n < cap - used ? (size_t)n : cap - used - 1;
		start = *after == '/' ? after + 1 : after;
	}
	if (used + 1 < cap)
		snprintf(msg + used, cap - used, "%s", start);
}

/* Make t's file: 0, 1 when a task before this one had made it (a request
 * saw no file a moment before that task ended), or -1 with err (the
 * message names the format). */
static int
encode(lbd_sched *s, job *j, const export_task *t, watch *w, lb_error *err)
{
	const lbd_export_req *q = &t->req;
	const char *fmt = lb_anim_format_name(q->format);
	char dir[PATH_MAX], path[PATH_MAX], frame[PATH_MAX];
	char fps[32], quality[16], bg[16], out[2048], msg[LB_ERROR_MSG_MAX];
	char *argv[16];
	lbd_spawn_result res;
	struct stat st;
	int n = 0;

	if (lbd_store_job_dir(s->store, j->id, dir, sizeof dir, NULL) < 0 ||
	    lbd_store_job_file_path(s->store, j->id, t->name, path,
				    sizeof path, NULL) < 0 ||
	    lbd_store_frame_path(s->store, j->id, q->layer, 0, frame,
				 sizeof frame) < 0)
		return lb_error_set(err, LB_EINTERNAL, NULL,
				    "%s: the job's paths do not fit", fmt);
	if (stat(path, &st) == 0)
		return 1;
	/* room for about the frames' size (a lossless WebP's) */
	(void)lbd_store_export_trim(s->store, j->id, LBD_EXPORTS_PER_JOB - 1);
	if (stat(frame, &st) == 0 &&
	    lbd_sched_make_room(s, (uint64_t)st.st_size * (uint64_t)j->total,
				err) < 0)
		return -1;

	snprintf(fps, sizeof fps, "%.17g", j->spec.fps);
	snprintf(quality, sizeof quality, "%d", q->quality);
	snprintf(bg, sizeof bg, "%02x%02x%02x", q->background[0],
		 q->background[1], q->background[2]);
	argv[n++] = s->cfg.litblit_cli;
	argv[n++] = "encode";
	argv[n++] = dir;
	argv[n++] = "-o";
	argv[n++] = path;
	argv[n++] = "--layer";
	argv[n++] = (char *)lb_layer_name(q->layer);
	argv[n++] = "--fps";
	argv[n++] = fps;
	if (q->format != LB_ANIM_GIF) {
		argv[n++] = "--quality";
		argv[n++] = quality;
	}
	if (q->format == LB_ANIM_MP4) {
		argv[n++] = "--background";
		argv[n++] = bg;
	}
	argv[n] = NULL;
	if (lbd_spawn(argv, 0, out, sizeof out, should_stop, w, &res) < 0)
		return lb_error_set(err, LB_EIO, NULL, "%s: %s (litblit_cli)",
				    fmt, out);
	if (res.stopped || res.signal != 0)	/* its temporary file stays */
		lbd_store_export_abandoned(s->store, j->id, t->name);
	if (res.stopped) {
		if (w->timed_out)
			return lb_error_set(err, LB_ECANCELED, NULL,
					    "%s: the encode took longer than frame_timeout (%d s)",
					    fmt, s->cfg.frame_timeout_s);
		return lb_error_set(err, LB_ECANCELED, NULL,
				    "%s: stopped: the job was deleted or the daemon is stopping",
				    fmt);
	}
	if (res.signal != 0)
		return lb_error_set(err, LB_EINTERNAL, NULL,
				    "%s: litblit encode was killed by signal %d (%s)",
				    fmt, res.signal, strsignal(res.signal));
	if (res.status != 0) {
		cli_message(out, dir, j->id, msg, sizeof msg);
		return lb_error_set(err, LB_EIO, NULL,
				    "%s: litblit encode failed (exit status %d): %s",
				    fmt, res.status,
				    msg[0] != '\0' ? msg : "no message");
	}
	if (stat(path, &st) != 0 || !S_ISREG(st.st_mode))
		return lb_error_set(err, LB_EIO, NULL,
				    "%s: litblit encode succeeded but wrote no file",
				    fmt);
	lbd_store_export_added(s->store, path);
	return 0;
}

void
lbd_export_run(lbd_sched *s, job *j, export_task *t)
{
	watch w = { s, j, 0.0, 0 };
	lb_anim_format f = t->req.format;
	double t0, dt;
	lb_error err;
	int rc;

	pthread_mutex_unlock(&s->mu);
	lb_error_clear(&err);
	t0 = lb_clock_mono();
	if (s->cfg.frame_timeout_s > 0)
		w.deadline = t0 + s->cfg.frame_timeout_s;
	rc = encode(s, j, t, &w, &err);
	dt = lb_clock_mono() - t0;
	if (rc == 0)
		lbd_log("job %s: %s made in %.2f s", j->id, t->name, dt);
	else if (rc < 0)
		lbd_log("job %s: %s failed: %s", j->id, t->name, err.msg);

	pthread_mutex_lock(&s->mu);
	s->exports_running--;
	if (rc == 0)
		s->export_stats.ok[f]++;
	else if (rc < 0)
		s->export_stats.failed[f]++;
	if (rc <= 0)
		s->export_stats.seconds[f] += dt;
	t->running = 0;
	if (rc >= 0 || (t->error = strdup(err.msg)) == NULL)
		unlink_task(j, t);
	j->inflight--;
	s->busy--;
	if (j->inflight == 0)	/* a deletion may wait for it */
		pthread_cond_broadcast(&s->idle_cv);
	pthread_cond_broadcast(&s->work_cv);	/* the next export may start */
	lbd_job_unref(j);
}

void
lbd_sched_export_stats(lbd_sched *s, lbd_export_stats *out)
{
	pthread_mutex_lock(&s->mu);
	*out = s->export_stats;
	out->queued = s->exports_queued;
	out->running = s->exports_running;
	pthread_mutex_unlock(&s->mu);
}
