/* backend = slurm: each running job is one Slurm job array. The monitor
 * thread writes the worker-ready job file (the spec with absolute asset
 * paths) and a task script into the job's folder, submits
 * `sbatch --parsable --array=0-K`, records the Slurm id in status.json, and
 * once a second turns the frames that appeared into progress and frame
 * events and the tasks' states (`squeue -h -j ID -t all -o %T`) into
 * failures.
 * Each task runs the worker contract (`litblit render JOB --range A-B -o
 * DIR`), whose file names are the store's frame paths. The state dir must
 * sit on storage the Slurm nodes share. After a daemon restart a job whose
 * array is still queued is monitored again; one whose array is gone with
 * frames missing is submitted again once (the CLI skips the frames that
 * are on disk, so only the missing ones render). The commands (sbatch,
 * scancel, squeue) are in sched_slurm_cmd.c. */
#include "server/sched/sched_slurm.h"

#include <fcntl.h>
#include <inttypes.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "core/clock.h"
#include "io/manifest.h"
#include "io/png.h"
#include "server/log.h"
#include "server/sched/sched_job.h"
#include "server/sched/sched_room.h"
#include "server/sched/sched_slurm_cmd.h"
#include "server/sched/sched_subs.h"

/* What the backend keeps of a job (j->be), under s->mu. */
typedef struct slurm_job {
	char id[32];		/* the array's job id, "" = not submitted */
	int resumed;		/* recovered with an id: may resubmit once */
	int manifest;		/* the monitor's own: the nodes' manifest
				 * (litblit.json, io/manifest.h) is counted
				 * against max_store_bytes */
} slurm_job;

/* The backend's own state (s->be_state). */
typedef struct slurm_state {
	pthread_t thread;	/* the monitor */
	int started;
	char (*scancels)[32];	/* Slurm job ids to scancel: the monitor
				 * runs it, never a request */
	int nscancels, capscancels;
} slurm_state;

/* j's record, made when it has none (s->mu held); NULL out of memory. */
static slurm_job *
job_rec(job *j)
{
	if (j->be == NULL)
		j->be = calloc(1, sizeof(slurm_job));
	return j->be;
}

/* Ask the monitor to scancel a job id (s->mu held), so that a cancel or
 * delete request does not wait for scancel; 0, or -1 out of memory (then
 * the caller runs it: slurm_cancel, without s->mu). */
static int
cancel_later(lbd_sched *s, const char *slurm_id)
{
	slurm_state *st = s->be_state;

	if (st->nscancels == st->capscancels) {
		int nc = st->capscancels ? st->capscancels * 2 : 8;
		char (*q)[32] = nc < INT_MAX / 2 ?
				realloc(st->scancels, (size_t)nc * sizeof *q) : NULL;

		if (q == NULL)
			return -1;
		st->scancels = q;
		st->capscancels = nc;
	}
	snprintf(st->scancels[st->nscancels++], 32, "%s", slurm_id);
	pthread_cond_broadcast(&s->idle_cv);	/* the monitor waits on it */
	return 0;
}

/* Run the scancels asked for (s->mu held on entry and exit; let go
 * while they run). */
static void
run_scancels(lbd_sched *s)
{
	slurm_state *st = s->be_state;

	while (st->nscancels > 0) {
		char id[32];

		memcpy(id, st->scancels[--st->nscancels], sizeof id);
		pthread_mutex_unlock(&s->mu);
		lbd_slurm_scancel(s, id);
		pthread_mutex_lock(&s->mu);
	}
}


/* 1 if every requested layer of frame f is on disk with a valid header. */
static int
frame_present(lbd_sched *s, const job *j, int f)
{
	for (int l = 0; l < LB_NLAYERS; l++) {
		unsigned char buf[64];
		char path[PATH_MAX];
		lb_png_info info;
		ssize_t r;
		int fd;

		if (!(j->spec.layers & LB_LAYER_BIT(l)))
			continue;
		if (lbd_store_frame_path(s->store, j->id, (lb_layer)l, f, path,
					 sizeof path) < 0 ||
		    (fd = open(path, O_RDONLY | O_CLOEXEC)) < 0)
			return 0;
		r = read(fd, buf, sizeof buf);
		close(fd);
		if (r <= 0 || lb_png_probe(buf, (size_t)r, s->cfg.max_pixels,
					   &info, NULL) < 0)
			return 0;
	}
	return 1;
}

/* Submit running job j's array (a reference held, s->mu not held). */
static void
submit_job(lbd_sched *s, job *j, slurm_job *sj)
{
	char id[32];
	lb_error err;
	int q;

	lb_error_clear(&err);
	if (lbd_slurm_submit(s, j, id, sizeof id, &err) < 0) {
		pthread_mutex_lock(&s->mu);
		if (j->status == LBD_RUNNING)
			lbd_job_finish_locked(s, j, LBD_FAILED, err.msg);
		pthread_mutex_unlock(&s->mu);
		lbd_log("job %s: %s", j->id, err.msg);
		lbd_job_changed(s, j, 1, 0);
		return;
	}
	pthread_mutex_lock(&s->mu);
	snprintf(sj->id, sizeof sj->id, "%s", id);
	j->ver++;
	q = j->status == LBD_RUNNING;
	pthread_mutex_unlock(&s->mu);
	lbd_log("job %s: Slurm job %s", j->id, id);
	if (!q)		/* canceled while it was being submitted */
		lbd_slurm_scancel(s, id);
	lbd_job_changed(s, j, 1, 0);
}

/* The frames of j its nodes wrote since the last look, malloc'd (*n of
 * them; NULL out of memory), counted with the state dir; *over when they
 * take it past its budget. */
static int *
fresh_frames(lbd_sched *s, job *j, slurm_job *sj, int *n, int *over)
{
	int nfresh = 0, *fresh;
	lb_error err;

	if ((fresh = malloc((size_t)j->total * sizeof *fresh)) == NULL)
		return NULL;
	for (int f = 0; f < j->total; f++)
		if (j->fstate[f] == FR_TODO && frame_present(s, j, f))
			fresh[nfresh++] = f;
	/* the nodes' frames count against max_store_bytes as the workers'
	 * do: counted once seen whole; past the budget, unreferenced assets
	 * are evicted, and when that is not enough the job fails as a local
	 * frame would (its array is canceled) */
	*over = 0;
	for (int i = 0; i < nfresh; i++)
		(void)lbd_store_frame_adopt(s->store, j->id, j->spec.layers,
					    fresh[i]);
	/* and the manifest the first node wrote before its first frame */
	if (nfresh > 0 && !sj->manifest &&
	    lbd_store_job_file_adopt(s->store, j->id, LB_MANIFEST_NAME) > 0)
		sj->manifest = 1;
	if (nfresh > 0 && lbd_store_budget(s->store) > 0) {
		lb_error_clear(&err);
		*over = lbd_sched_make_room(s, 0, &err) < 0;
	}
	*n = nfresh;
	return fresh;
}

/* One look at one running job (a reference held, s->mu not held). */
static void
step(lbd_sched *s, job *j)
{
	char id[32], bad[64], msg[LB_ERROR_MSG_MAX + 64];
	int write = 0, live = 0, q, resumed, *fresh;
	int nfresh = 0, over, cancel_now = 0, failed_over = 0;
	slurm_job *sj;

	pthread_mutex_lock(&s->mu);
	/* no record for lack of memory: looked at again in a second */
	if (j->status != LBD_RUNNING || j->deleting || (sj = job_rec(j)) == NULL) {
		pthread_mutex_unlock(&s->mu);
		return;
	}
	snprintf(id, sizeof id, "%s", sj->id);
	resumed = sj->resumed;
	pthread_mutex_unlock(&s->mu);
	if (id[0] == '\0') {
		submit_job(s, j, sj);
		return;
	}

	/* the queue first, then the frames: a frame written in between
	 * is not taken for missing */
	q = lbd_slurm_array_state(s, id, bad, sizeof bad, &live);
	if ((fresh = fresh_frames(s, j, sj, &nfresh, &over)) == NULL)
		return;
	pthread_mutex_lock(&s->mu);
	if (j->status != LBD_RUNNING) {
		pthread_mutex_unlock(&s->mu);
		free(fresh);
		return;
	}
	for (int i = 0; i < nfresh; i++) {
		j->fstate[fresh[i]] = FR_DONE;
		j->done++;
		s->frames_rendered++;
		lbd_job_event(j, EV_PROGRESS, j->done);
		lbd_job_event(j, EV_FRAME, fresh[i]);
	}
	free(fresh);
	if (j->done == j->total) {
		lbd_job_finish_locked(s, j, LBD_SUCCEEDED, NULL);
		write = 1;
	} else if (over) {
		snprintf(msg, sizeof msg,
			 "Slurm job %s: the frames its nodes wrote take the state dir past its budget (max_store_bytes %" PRIu64 ", %" PRIu64 " in use, no unreferenced asset left to evict; %d of %d frames rendered); delete finished jobs or raise max_store_bytes",
			 id, lbd_store_budget(s->store),
			 lbd_store_used(s->store), j->done, j->total);
		lbd_job_finish_locked(s, j, LBD_FAILED, msg);
		if (cancel_later(s, id) < 0)
			cancel_now = 1;
		failed_over = 1;
		write = 1;
	} else if (q == 0 && bad[0] != '\0') {
		snprintf(msg, sizeof msg, "Slurm job %s: a task ended %s (%d of %d frames rendered)",
			 id, bad, j->done, j->total);
		lbd_job_finish_locked(s, j, LBD_FAILED, msg);
		write = 1;
	} else if (q == 0 && !live && resumed) {
		/* the array ended while the daemon was away: once more */
		sj->id[0] = '\0';
		sj->resumed = 0;
		j->ver++;
		write = 1;
		lbd_log("job %s: Slurm job %s is gone with %d frames missing; submitting again",
			j->id, id, j->total - j->done);
	} else if (q == 0 && !live) {
		snprintf(msg, sizeof msg, "Slurm job %s finished with %d of %d frames missing",
			 id, j->total - j->done, j->total);
		lbd_job_finish_locked(s, j, LBD_FAILED, msg);
		write = 1;
	} else if (nfresh > 0 && lb_clock_real() - j->last_persist >= PROGRESS_PERSIST_S) {
		j->last_persist = lb_clock_real();
		j->ver++;
		write = 1;
	}
	if (q == 0 && live)
		sj->resumed = 0;	/* seen queued: the array is ours */
	pthread_mutex_unlock(&s->mu);
	if (cancel_now)
		lbd_slurm_scancel(s, id);
	if (failed_over)
		lbd_log("job %s: %s", j->id, msg);
	if (write || nfresh > 0)
		lbd_job_changed(s, j, write, 0);
}

/* The monitor thread: submits each running job as one sbatch --array,
 * turns the frames that appear into progress and frame events and
 * Slurm's task states into failures; it returns when s->stopping is set,
 * after the scancels asked for. */
static void *
monitor(void *arg)
{
	lbd_sched *s = arg;
	job **list = NULL;
	int cap = 0;

	pthread_mutex_lock(&s->mu);
	while (!s->stopping) {
		struct timespec dl;
		int n = 0;

		if (cap < s->njobs) {
			job **nl = realloc(list, (size_t)s->njobs * sizeof *nl);

			if (nl != NULL) {
				list = nl;
				cap = s->njobs;
			}
		}
		for (int i = 0; i < s->njobs && n < cap; i++)
			if (s->jobs[i]->status == LBD_RUNNING && !s->jobs[i]->deleting) {
				list[n++] = s->jobs[i];
				s->jobs[i]->refs++;
				s->jobs[i]->inflight++;	/* delete waits for us */
			}
		pthread_mutex_unlock(&s->mu);
		for (int i = 0; i < n; i++) {
			job *j = list[i];
			int settled;

			step(s, j);
			pthread_mutex_lock(&s->mu);
			if (--j->inflight == 0)
				pthread_cond_broadcast(&s->idle_cv);
			settled = lbd_status_terminal(j->status);
			if (!settled)
				lbd_job_unref(j);
			pthread_mutex_unlock(&s->mu);
			if (settled)	/* its "done" waited for us */
				lbd_job_changed(s, j, 0, 1);
		}
		pthread_mutex_lock(&s->mu);
		run_scancels(s);
		if (s->stopping)
			break;
		clock_gettime(CLOCK_MONOTONIC, &dl);
		dl.tv_sec += 1;
		(void)pthread_cond_timedwait(&s->idle_cv, &s->mu, &dl);
		run_scancels(s);
	}
	run_scancels(s);
	pthread_mutex_unlock(&s->mu);
	free(list);
	return NULL;
}

/* ---- the backend's table ---- */

static int
slurm_init(lbd_sched *s, lb_error *err)
{
	if ((s->be_state = calloc(1, sizeof(slurm_state))) == NULL)
		return lb_error_nomem(err, "Slurm backend");
	return 0;
}

static int
slurm_start(lbd_sched *s, lb_error *err)
{
	slurm_state *st = s->be_state;

	if (pthread_create(&st->thread, NULL, monitor, s) != 0)
		return lb_error_set(err, LB_EIO, NULL,
				    "cannot start the Slurm monitor thread");
	st->started = 1;
	lbd_log("scheduler: backend slurm (sbatch %s, %d frames per array task%s%s)",
		s->cfg.sbatch, s->cfg.slurm_chunk,
		s->cfg.slurm_partition[0] ? ", partition " : "",
		s->cfg.slurm_partition);
	return 0;
}

static void
slurm_stop(lbd_sched *s)
{
	slurm_state *st = s->be_state;

	if (st->started) {	/* it sees stopping within a second */
		pthread_join(st->thread, NULL);
		st->started = 0;
	}
}

static void
slurm_free(lbd_sched *s)
{
	slurm_state *st = s->be_state;

	if (st != NULL)
		free(st->scancels);
	free(st);
	s->be_state = NULL;
}

/* status.json's "slurm_job": the array to monitor again (or, gone,
 * submit again once). */
static void
slurm_recover(lbd_sched *s, job *j, const json_t *status)
{
	const char *id = json_string_value(json_object_get(status, "slurm_job"));
	char path[PATH_MAX];
	slurm_job *sj;

	if (id == NULL || strlen(id) >= sizeof sj->id ||
	    strspn(id, "0123456789") != strlen(id))
		return;
	if ((sj = job_rec(j)) == NULL) {
		lbd_log("job %s: Slurm job %s forgotten: out of memory", j->id, id);
		return;
	}
	snprintf(sj->id, sizeof sj->id, "%s", id);
	sj->resumed = 1;
	/* a manifest there already was measured with the state dir */
	sj->manifest = lbd_store_job_file_path(s->store, j->id,
					       LB_MANIFEST_NAME, path,
					       sizeof path, NULL) == 0 &&
		       access(path, F_OK) == 0;
}

static int
slurm_status(const job *j, json_t *doc)
{
	const slurm_job *sj = j->be;

	if (sj == NULL || sj->id[0] == '\0')
		return 0;
	return json_object_set_new(doc, "slurm_job",
				   lbd_json_text(sj->id, strlen(sj->id)));
}

static int
slurm_cancel_job(lbd_sched *s, job *j, lbd_backend_cancel *now)
{
	const slurm_job *sj = j->be;

	if (sj == NULL || sj->id[0] == '\0' || cancel_later(s, sj->id) == 0)
		return 0;
	snprintf(now->id, sizeof now->id, "%s", sj->id);
	return 1;
}

static void
slurm_cancel_now(lbd_sched *s, const lbd_backend_cancel *now)
{
	lbd_slurm_scancel(s, now->id);
}

const lbd_sched_backend lbd_backend_slurm = {
	.name = "slurm",
	.init = slurm_init,
	.start = slurm_start,
	.stop = slurm_stop,
	.free = slurm_free,
	.recover = slurm_recover,
	.status = slurm_status,
	.cancel = slurm_cancel_job,
	.cancel_now = slurm_cancel_now,
};
