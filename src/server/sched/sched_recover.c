/* Recovery at start-up: every job folder of the state dir back into the
 * registry, unfinished ones resumed from the frames already on disk. */
#include "server/sched/sched_recover.h"

#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "core/clock.h"
#include "io/file.h"
#include "io/job.h"
#include "io/map.h"
#include "io/png.h"
#include "server/log.h"
#include "server/sched/sched_backend.h"
#include "server/sched/sched_job.h"
#include "server/sched/sched_status.h"
#include "server/sched/sched_subs.h"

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
	int mw = 0, mh = 0, have_size = 0, said = 0;

	for (int f = 0; f < j->total; f++) {
		char path[PATH_MAX], mpath[PATH_MAX];
		lb_png_info fi;
		lb_error ferr;
		int ok;

		if (j->status == LBD_SUCCEEDED) {
			j->fstate[f] = FR_DONE;
			j->done++;
			continue;
		}
		if (lbd_store_frame_path(s->store, j->id, j->last_layer, f, path,
					 sizeof path) < 0 || !file_exists(path))
			continue;
		if (lbd_status_terminal(j->status)) {
			ok = 1;
		} else {
			int i = j->spec.n_normals > 1 ? f : 0;

			lb_error_clear(&ferr);
			if (i > 0 || !have_size) {
				have_size = lbd_store_asset_path(s->store,
					j->spec.normals[i], mpath, sizeof mpath,
					NULL) == 0 &&
					lb_map_file_info(mpath, &j->spec,
							 s->cfg.max_pixels,
							 &mw, &mh, &ferr) == 0;
			}
			ok = have_size &&
			     lb_png_file_info(path, s->cfg.max_pixels, &fi,
					      &ferr) == 0 &&
			     fi.w == mw && fi.h == mh;
			/* a map's error once a job (a one-map job's is every
			 * frame's), a frame's each time */
			if (ferr.code != LB_OK && (have_size || !said++))
				lbd_log("job %s: frame %d rendered again: %s",
					j->id, f, ferr.msg);
		}
		if (ok) {
			j->fstate[f] = FR_DONE;
			j->done++;
		}
	}
}

/* status.json's warnings back into j->warnings, one a line. */
static void
read_warnings(job *j, const json_t *a)
{
	size_t i, len = 0;
	const json_t *v;
	char *text;

	json_array_foreach(a, i, v)
		len += json_string_length(v) + 1;
	if (len == 0 || (text = calloc(1, len)) == NULL)
		return;
	len = 0;
	json_array_foreach(a, i, v) {
		size_t n = json_string_length(v);

		if (!json_is_string(v))
			continue;
		if (len > 0)
			text[len++] = '\n';
		memcpy(text + len, json_string_value(v), n);
		len += n;
	}
	text[len] = '\0';
	j->warnings = text;
}

/* A job's recovered record and the client it was submitted by. */
typedef struct recovered {
	job *j;
	char client[LBD_CLIENT_MAX];
} recovered;

/* status.json into j and rec->client ("unknown" for a job written before
 * jobs had clients, or without a readable status). */
static void
read_status(lbd_sched *s, job *j, recovered *rec)
{
	char path[PATH_MAX];
	json_error_t jerr;
	lb_error rerr;
	char *text;
	json_t *doc;
	const char *err;
	lbd_status st;
	int got;

	lb_error_clear(&rerr);
	text = lbd_store_job_read(s->store, j->id, "status.json", &rerr);
	got = text != NULL;
	doc = got ? json_loads(text, 0, &jerr) : NULL;
	free(text);
	if (!got &&
	    (lbd_store_job_file_path(s->store, j->id, "status.json", path,
				     sizeof path, NULL) != 0 ||
	     !file_exists(path))) {
		/* none yet: the daemon stopped as the job was submitted */
		lbd_log("job %s: no status.json; queued again", j->id);
		j->status = LBD_QUEUED;
		j->created = lb_clock_real();
		j->ver = 1;	/* written when recovery ends */
		return;
	}
	if (!json_is_object(doc) ||
	    lbd_status_parse(json_string_value(json_object_get(doc, "status")),
			     &st) < 0) {
		/* one there that cannot be read: what the job was is
		 * unknown, so it is not run again (a status that breaks the
		 * reading would break it at every start), and says why */
		if (!got) {
			/* the log says why; the client, who is not shown
			 * paths in the state dir, what kind of failure */
			lbd_log("job %s: status.json: %s", j->id, rerr.msg);
			lb_error_set(&rerr, rerr.code, NULL, "%s error",
				     lb_errcode_name(rerr.code));
		} else if (doc == NULL) {
			lb_error_set(&rerr, LB_EFORMAT, NULL,
				     "not JSON: line %d, column %d: %s",
				     jerr.line, jerr.column, jerr.text);
		} else {
			lb_error_set(&rerr, LB_EFORMAT, NULL,
				     "no known \"status\"");
		}
		lb_error_prefix(&rerr, "status.json could not be read at restart (");
		lb_error_set(&rerr, LB_EFORMAT, NULL,
			     "%s); the job is marked failed and not run again",
			     rerr.msg);
		lbd_log("job %s: %s", j->id, rerr.msg);
		j->status = LBD_FAILED;
		j->created = j->finished = lb_clock_real();
		j->error = strdup(rerr.msg);
		j->ver = 1;	/* written when recovery ends */
		json_decref(doc);
		return;
	}
	j->status = st;
	if (json_is_string(json_object_get(doc, "client")))
		snprintf(rec->client, sizeof rec->client, "%s",
			 json_string_value(json_object_get(doc, "client")));
	j->created = lbd_time_value(json_object_get(doc, "created_at"));
	j->started = lbd_time_value(json_object_get(doc, "started_at"));
	j->finished = lbd_time_value(json_object_get(doc, "finished_at"));
	if (j->created <= 0)
		j->created = lb_clock_real();
	if (s->be->recover != NULL)
		s->be->recover(s, j, doc);
	err = json_string_value(json_object_get(doc, "error"));
	if (err != NULL)
		j->error = strdup(err);
	read_warnings(j, json_object_get(doc, "warnings"));
	json_decref(doc);
}

static job *
recover_one(lbd_sched *s, const char *id, recovered *rec)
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
	j = lbd_job_new(id, &spec);
	lb_spec_free(&spec);
	if (j == NULL) {
		lbd_log("job %s: skipped: out of memory", id);
		return NULL;
	}
	read_status(s, j, rec);
	scan_frames(s, j);
	j->written_ver = 0;
	for (int f = 0; f < j->total; f++)
		if (j->fstate[f] == FR_DONE)
			lbd_job_event(j, EV_FRAME, f);
	lbd_job_event(j, EV_PROGRESS, j->done);
	if (lbd_status_terminal(j->status)) {
		lbd_job_event(j, EV_DONE, 0);
		j->done_emitted = j->final_persisted = 1;
	}
	return j;
}

static int
cmp_created(const void *a, const void *b)
{
	const job *x = ((const recovered *)a)->j, *y = ((const recovered *)b)->j;

	if (x->created != y->created)
		return x->created < y->created ? -1 : 1;
	return strcmp(x->id, y->id);
}

int
lbd_sched_recover(lbd_sched *s, lb_error *err)
{
	char **ids = NULL;
	recovered *list;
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
		job *j;

		snprintf(list[k].client, sizeof list[k].client, "unknown");
		if ((j = recover_one(s, ids[i], &list[k])) != NULL)
			list[k++].j = j;
		free(ids[i]);
	}
	free(ids);
	if (k > 1)
		qsort(list, (size_t)k, sizeof *list, cmp_created);
	for (int i = 0; i < k; i++) {
		job *j = list[i].j;
		int finish = !lbd_status_terminal(j->status) && j->done == j->total;

		if (lbd_registry_add(s, j, list[i].client) < 0) {
			lbd_log("job %s: skipped: out of memory", j->id);
			lbd_job_destroy(j);
			continue;
		}
		if (finish)	/* every frame was on disk already */
			lbd_job_finish_locked(s, j, LBD_SUCCEEDED, NULL);
		if (j->ver > 0 || finish) {
			pthread_mutex_unlock(&s->mu);
			lbd_job_changed(s, j, 1, 0);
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
