/* The Slurm commands of backend = slurm (sched_slurm_cmd.h): sbatch with
 * the job's worker-ready job file (the spec with absolute asset paths)
 * and its task script, scancel, and squeue for the tasks' states. */
#include "server/sched/sched_slurm_cmd.h"

#include <errno.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "io/job.h"
#include "server/log.h"
#include "server/sched/sched_assets.h"
#include "server/sched/sched_spawn.h"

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
 * asset paths (exemplar, exemplar_normals, normals, guide.position). */
static int
write_worker_job(lbd_sched *s, const job *j, lb_error *err)
{
	lb_spec w = j->spec;	/* shallow: only read by lb_job_to_json */
	char **maps, **pos, *ex, *exn = NULL, *text = NULL, field[48];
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
	if (j->spec.exemplar_normals != NULL &&
	    (exn = asset_abs(s, "exemplar_normals", j->spec.exemplar_normals,
			     err)) == NULL)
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
	w.exemplar_normals = exn;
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
	free(exn);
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

int
lbd_slurm_submit(lbd_sched *s, const job *j, char *id, size_t cap,
		 lb_error *err)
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
lbd_slurm_scancel(lbd_sched *s, const char *slurm_id)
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
lbd_slurm_array_state(lbd_sched *s, const char *id, char *bad, size_t cap,
		      int *live)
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
