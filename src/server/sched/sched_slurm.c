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
 * are on disk, so only the missing ones render). */
#include "server/sched/sched_int.h"

#include <inttypes.h>
#include <sys/stat.h>

#include "io/manifest.h"

#define OUT_CAP 4096

/* Run argv, its stdout and stderr into out (NUL-terminated, truncated).
 * The exit status, or -1 when it could not run or was killed. */
static int
run(char *const argv[], char *out, size_t cap)
{
	lbd_spawn_result res;

	if (lbd_spawn(argv, 1, out, cap, NULL, NULL, &res) < 0)
		return -1;
	return res.signal == 0 ? res.status : -1;
}

/* The job's folder, absolute: the nodes run in another directory. */
static int
job_dir(lbd_sched *s, const job *j, char *dir, size_t cap)
{
	char path[PATH_MAX], *abs;

	if (lbd_store_job_dir(s->store, j->id, path, sizeof path, NULL) < 0 ||
	    (abs = realpath(path, NULL)) == NULL)
		return -1;
	if (snprintf(dir, cap, "%s", abs) >= (int)cap) {
		free(abs);
		return -1;
	}
	free(abs);
	return 0;
}

/* An absolute path of an asset, malloc'd, or NULL with err. */
static char *
asset_abs(lbd_sched *s, const char *field, const char *id, lb_error *err)
{
	char path[PATH_MAX], *abs;

	if (lbd_asset_path(s->store, field, id, path, sizeof path, err) < 0)
		return NULL;
	if ((abs = realpath(path, NULL)) == NULL)
		lb_error_set(err, LB_EIO, field, "%s: asset %s is missing", field,
			     id);
	return abs;
}

/* worker.json in the job's folder: the spec with the store's absolute
 * asset paths. */
static int
write_worker_job(lbd_sched *s, const job *j, lb_error *err)
{
	lb_spec w = j->spec;	/* shallow: only read by lb_job_to_json */
	char **maps, **pos, *ex, *text = NULL, field[48];
	json_t *doc;
	int rc = -1, n = j->spec.n_normals;

	maps = calloc((size_t)n, sizeof *maps);
	pos = calloc((size_t)j->spec.n_position + 1, sizeof *pos);
	if (maps == NULL || pos == NULL) {
		free(maps);
		free(pos);
		return lb_error_nomem(err, "worker job");
	}
	ex = asset_abs(s, "exemplar", j->spec.exemplar, err);
	if (ex == NULL)
		goto out;
	for (int i = 0; i < n; i++) {
		lbd_normals_field(field, sizeof field, n, i);
		if ((maps[i] = asset_abs(s, field, j->spec.normals[i], err)) == NULL)
			goto out;
	}
	for (int i = 0; i < j->spec.n_position; i++) {
		snprintf(field, sizeof field, "guide.position[%d]", i);
		if ((pos[i] = asset_abs(s, field, j->spec.position[i], err)) == NULL)
			goto out;
	}
	w.exemplar = ex;
	w.normals = maps;
	w.position = pos;
	if ((doc = lb_job_to_json(&w)) == NULL) {
		lb_error_nomem(err, "worker job");
		goto out;
	}
	text = json_dumps(doc, JSON_INDENT(2) | JSON_REAL_PRECISION(17));
	json_decref(doc);
	if (text == NULL) {
		lb_error_nomem(err, "worker job");
		goto out;
	}
	/* through the store: counted against max_store_bytes */
	rc = lbd_store_job_write(s->store, j->id, "worker.json", text, err);
out:
	free(text);
	free(ex);
	for (int i = 0; i < n; i++)
		free(maps[i]);
	free(maps);
	for (int i = 0; i < j->spec.n_position; i++)
		free(pos[i]);
	free(pos);
	return rc;
}

/* The litblit CLI the tasks run: slurm_litblit, else litblit_cli. */
static int
litblit_path(lbd_sched *s, char *out, size_t cap)
{
	const char *cli = s->cfg.slurm_litblit[0] != '\0' ?
			  s->cfg.slurm_litblit : s->cfg.litblit_cli;

	return snprintf(out, cap, "%s", cli) < (int)cap ? 0 : -1;
}

/* dir/slurm.sh: frames task*chunk .. +chunk-1 of the job. */
static int
write_script(lbd_sched *s, const job *j, const char *dir, lb_error *err)
{
	char cli[PATH_MAX], path[PATH_MAX], text[3 * PATH_MAX + 512];
	int chunk = s->cfg.slurm_chunk, n;

	if (litblit_path(s, cli, sizeof cli) < 0)
		return lb_error_set(err, LB_EINVAL, NULL,
				    "cannot find the litblit CLI (set slurm_litblit)");
	if (strchr(cli, '\'') != NULL || strchr(dir, '\'') != NULL)
		return lb_error_set(err, LB_EINVAL, NULL,
				    "paths with a single quote are not supported");
	n = snprintf(text, sizeof text,
		     "#!/bin/sh\n"
		     "# litblitd job %s: frames T*%d .. T*%d+%d of %d per array task T\n"
		     "a=$((SLURM_ARRAY_TASK_ID * %d))\n"
		     "b=$((a + %d))\n"
		     "[ \"$b\" -ge %d ] && b=%d\n"
		     "exec '%s' render '%s/worker.json' --range \"$a-$b\" -o '%s' --progress plain\n",
		     j->id, chunk, chunk, chunk - 1, j->total, chunk, chunk - 1,
		     j->total, j->total - 1, cli, dir, dir);
	if (n < 0 || n >= (int)sizeof text ||
	    snprintf(path, sizeof path, "%s/slurm.sh", dir) >= (int)sizeof path)
		return lb_error_set(err, LB_EINVAL, NULL, "job folder path too long");
	if (lbd_store_job_write(s->store, j->id, "slurm.sh", text, err) < 0)
		return -1;
	if (chmod(path, 0755) < 0)
		return lb_error_set(err, LB_EIO, NULL, "chmod %s: %s", path,
				    LB_STRERROR(errno));
	return 0;
}

/* Submit j's array; its id into id. 0, or -1 with err. */
static int
submit(lbd_sched *s, const job *j, char *id, size_t cap, lb_error *err)
{
	char dir[PATH_MAX], arr[64], outp[PATH_MAX + 32], script[PATH_MAX + 16];
	char name[64], out[OUT_CAP];
	char *argv[12];
	int k = 0, tasks = (j->total + s->cfg.slurm_chunk - 1) / s->cfg.slurm_chunk;
	size_t n;

	if (job_dir(s, j, dir, sizeof dir) < 0)
		return lb_error_set(err, LB_EIO, NULL, "job folder missing");
	if (write_worker_job(s, j, err) < 0 || write_script(s, j, dir, err) < 0)
		return -1;
	snprintf(arr, sizeof arr, "--array=0-%d", tasks - 1);
	snprintf(name, sizeof name, "--job-name=litblit-%.12s", j->id);
	if (snprintf(outp, sizeof outp, "--output=%s/slurm-%%a.out", dir) >=
	    (int)sizeof outp ||
	    snprintf(script, sizeof script, "%s/slurm.sh", dir) >= (int)sizeof script)
		return lb_error_set(err, LB_EINVAL, NULL, "job folder path too long");
	argv[k++] = s->cfg.sbatch;
	argv[k++] = "--parsable";
	argv[k++] = arr;
	argv[k++] = name;
	argv[k++] = outp;
	if (s->cfg.slurm_partition[0] != '\0') {
		argv[k++] = "-p";
		argv[k++] = s->cfg.slurm_partition;
	}
	argv[k++] = script;
	argv[k] = NULL;
	if (run(argv, out, sizeof out) != 0) {
		out[strcspn(out, "\n")] = '\0';
		return lb_error_set(err, LB_EIO, NULL, "sbatch failed: %s", out);
	}
	/* --parsable: "ID" or "ID;CLUSTER" */
	n = strspn(out, "0123456789");
	if (n == 0 || n >= cap)
		return lb_error_set(err, LB_EIO, NULL,
				    "sbatch printed no job id: %.200s", out);
	memcpy(id, out, n);
	id[n] = '\0';
	return 0;
}

void
lbd_slurm_cancel(lbd_sched *s, const char *slurm_id)
{
	char out[OUT_CAP], id[32];
	char *argv[3];

	snprintf(id, sizeof id, "%s", slurm_id);
	argv[0] = s->cfg.scancel;
	argv[1] = id;
	argv[2] = NULL;
	if (run(argv, out, sizeof out) != 0)
		lbd_log("slurm: scancel %s failed: %.200s", id, out);
	else
		lbd_log("slurm: scancel %s", id);
}

int
lbd_slurm_cancel_later(lbd_sched *s, const char *slurm_id)
{
	if (s->nscancels == s->capscancels) {
		int nc = s->capscancels ? s->capscancels * 2 : 8;
		char (*q)[32] = nc < INT_MAX / 2 ?
				realloc(s->scancels, (size_t)nc * sizeof *q) : NULL;

		if (q == NULL)
			return -1;
		s->scancels = q;
		s->capscancels = nc;
	}
	snprintf(s->scancels[s->nscancels++], 32, "%s", slurm_id);
	pthread_cond_broadcast(&s->idle_cv);	/* the monitor waits on it */
	return 0;
}

/* Run the scancels asked for (s->mu held on entry and exit; let go
 * while they run). */
static void
run_scancels(lbd_sched *s)
{
	while (s->nscancels > 0) {
		char id[32];

		memcpy(id, s->scancels[--s->nscancels], sizeof id);
		pthread_mutex_unlock(&s->mu);
		lbd_slurm_cancel(s, id);
		pthread_mutex_lock(&s->mu);
	}
}

/* The first bad task state of the array in *bad ("" = none), whether
 * any task is still queued or running. -1 when squeue did not answer. */
static int
array_state(lbd_sched *s, const char *id, char *bad, size_t cap, int *live)
{
	char out[OUT_CAP], jid[32];
	char *argv[9], *line, *next;
	int rc;

	bad[0] = '\0';
	*live = 0;
	snprintf(jid, sizeof jid, "%s", id);
	argv[0] = s->cfg.squeue;
	argv[1] = "-h";
	argv[2] = "-j";
	argv[3] = jid;
	argv[4] = "-t";		/* the ended tasks too, while Slurm keeps them */
	argv[5] = "all";
	argv[6] = "-o";
	argv[7] = "%T";
	argv[8] = NULL;
	rc = run(argv, out, sizeof out);
	if (rc != 0)	/* a purged id is an error: "Invalid job id" */
		return strstr(out, "nvalid job id") != NULL ? 0 : -1;
	for (line = out; *line != '\0'; line = next) {
		size_t len = strcspn(line, "\n");

		next = line[len] != '\0' ? line + len + 1 : line + len;
		line[len] = '\0';
		line[strcspn(line, " \r")] = '\0';
		if (strcmp(line, "FAILED") == 0 || strcmp(line, "CANCELLED") == 0 ||
		    strcmp(line, "TIMEOUT") == 0 || strcmp(line, "NODE_FAIL") == 0 ||
		    strcmp(line, "OUT_OF_MEMORY") == 0 ||
		    strcmp(line, "BOOT_FAIL") == 0 || strcmp(line, "DEADLINE") == 0 ||
		    strcmp(line, "PREEMPTED") == 0) {
			if (bad[0] == '\0')
				snprintf(bad, cap, "%.20s", line);
		} else if (strcmp(line, "COMPLETED") != 0 && line[0] != '\0') {
			*live = 1;
		}
	}
	return 0;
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

/* One look at one running job (a reference held, s->mu not held). */
static void
step(lbd_sched *s, job *j)
{
	char id[32], bad[64], msg[LB_ERROR_MSG_MAX + 64];
	int write = 0, live = 0, q, resumed, *fresh;
	int nfresh = 0, over, cancel_now = 0, failed_over = 0;
	lb_error err;

	pthread_mutex_lock(&s->mu);
	if (j->status != LBD_RUNNING || j->deleting) {
		pthread_mutex_unlock(&s->mu);
		return;
	}
	snprintf(id, sizeof id, "%s", j->slurm_id);
	resumed = j->slurm_resumed;
	pthread_mutex_unlock(&s->mu);

	if (id[0] == '\0') {
		lb_error_clear(&err);
		if (submit(s, j, id, sizeof id, &err) < 0) {
			pthread_mutex_lock(&s->mu);
			if (j->status == LBD_RUNNING)
				lbd_job_finish_locked(s, j, LBD_FAILED, err.msg);
			pthread_mutex_unlock(&s->mu);
			lbd_log("job %s: %s", j->id, err.msg);
			lbd_job_changed(s, j, 1, 0);
			return;
		}
		pthread_mutex_lock(&s->mu);
		snprintf(j->slurm_id, sizeof j->slurm_id, "%s", id);
		j->ver++;
		q = j->status == LBD_RUNNING;
		pthread_mutex_unlock(&s->mu);
		lbd_log("job %s: Slurm job %s", j->id, id);
		if (!q)		/* canceled while it was being submitted */
			lbd_slurm_cancel(s, id);
		lbd_job_changed(s, j, 1, 0);
		return;
	}

	/* the queue first, then the frames: a frame written in between
	 * is not taken for missing */
	q = array_state(s, id, bad, sizeof bad, &live);
	if ((fresh = malloc((size_t)j->total * sizeof *fresh)) == NULL)
		return;
	for (int f = 0; f < j->total; f++)
		if (j->fstate[f] == FR_TODO && frame_present(s, j, f))
			fresh[nfresh++] = f;
	/* the nodes' frames count against max_store_bytes as the workers'
	 * do: counted once seen whole; past the budget, unreferenced assets
	 * are evicted, and when that is not enough the job fails as a local
	 * frame would (its array is canceled) */
	over = 0;
	for (int i = 0; i < nfresh; i++)
		(void)lbd_store_frame_adopt(s->store, j->id, j->spec.layers,
					    fresh[i]);
	/* and the manifest the first node wrote before its first frame */
	if (nfresh > 0 && !j->slurm_manifest &&
	    lbd_store_job_file_adopt(s->store, j->id, LB_MANIFEST_NAME) > 0)
		j->slurm_manifest = 1;
	if (nfresh > 0 && lbd_store_budget(s->store) > 0) {
		lb_error_clear(&err);
		over = lbd_sched_make_room(s, 0, &err) < 0;
	}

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
		if (lbd_slurm_cancel_later(s, id) < 0)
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
		j->slurm_id[0] = '\0';
		j->slurm_resumed = 0;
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
		j->slurm_resumed = 0;	/* seen queued: the array is ours */
	pthread_mutex_unlock(&s->mu);
	if (cancel_now)
		lbd_slurm_cancel(s, id);
	if (failed_over)
		lbd_log("job %s: %s", j->id, msg);
	if (write || nfresh > 0)
		lbd_job_changed(s, j, write, 0);
}

void *
lbd_slurm_monitor(void *arg)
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
