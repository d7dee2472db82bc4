/* The scheduler's life cycle (sched.h): start and stop, submit, cancel,
 * delete, expiry and the flush of unsaved status files; what it shows of
 * its jobs is in sched_views.c, the design notes in sched_types.h. The
 * frames are rendered by the backend the configuration names
 * (sched_backend.h). */
#include <errno.h>
#include <inttypes.h>
#include <limits.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "core/clock.h"
#include "io/job.h"
#include "server/log.h"
#include "server/sched/sched_backend.h"
#include "server/sched/sched_check.h"
#include "server/sched/sched_export.h"
#include "server/sched/sched_fair.h"
#include "server/sched/sched_job.h"
#include "server/sched/sched_local.h"
#include "server/sched/sched_recover.h"
#include "server/sched/sched_room.h"
#include "server/sched/sched_slurm.h"
#include "server/sched/sched_status.h"
#include "server/sched/sched_subs.h"
#include "server/sched/sched_worker.h"

#define MAX_WORKERS 256

/* What a new job's spec.json and status.json take, about: the room a
 * submission needs within max_store_bytes. */
#define JOB_FILES_BYTES 16384

/* ---- life cycle ---- */

static void
free_all(lbd_sched *s)
{
	for (int i = 0; i < s->njobs; i++) {
		lbd_export_drop(NULL, s->jobs[i]);
		lbd_job_unref(s->jobs[i]);
	}
	free(s->jobs);
	for (int i = 0; i < s->nclients; i++)
		free(s->clients[i]);
	free(s->clients);
	free(s->threads);
	if (s->be->free != NULL)
		s->be->free(s);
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
	/* what renders stops within a stage (the frames in flight, a
	 * preparation, an export) instead of running to its end: a running
	 * job stays running on disk, and the restart renders those frames */
	for (int i = 0; i < s->njobs; i++)
		if (s->jobs[i]->status == LBD_RUNNING)
			atomic_store(&s->jobs[i]->stop, 1);
	pthread_cond_broadcast(&s->work_cv);
	while (s->alive > 0)
		if (pthread_cond_timedwait(&s->idle_cv, &s->mu, &dl) == ETIMEDOUT)
			break;
	pthread_mutex_unlock(&s->mu);
}

static void stop_reaper(lbd_sched *s);

/* The removal of a deleted job once nothing of it renders (s->mu not
 * held): out of the registry, its folder gone, its subscribers told; the
 * deleter's reference goes with it. */
static void
remove_job(lbd_sched *s, job *j, const char *how)
{
	lb_error err;

	pthread_mutex_lock(&s->mu);
	lbd_export_drop(s, j);
	lbd_registry_remove(s, j);
	pthread_mutex_unlock(&s->mu);
	lb_error_clear(&err);
	pthread_mutex_lock(&j->pmu);
	j->removed = 1;
	if (lbd_store_job_remove(s->store, j->id, &err) < 0)
		lbd_log("job %s: %s", j->id, err.msg);
	pthread_mutex_unlock(&j->pmu);
	lbd_log("job %s %s", j->id, how);
	/* subscribers see the "done" event; then the registry's and the
	 * deleter's references go */
	lbd_job_changed(s, j, 0, 2);
}

/* The reaper: removes the jobs deleted while frames of theirs rendered,
 * once those have ended, so that a DELETE answers at once instead of
 * waiting in an HTTP thread. Woken by idle_cv (a job's in-flight count
 * reached 0, a deletion queued, the end). */
static void *
reaper(void *arg)
{
	lbd_sched *s = arg;

	pthread_mutex_lock(&s->mu);
	for (;;) {
		job *ready = NULL;

		for (int i = 0; i < s->njobs && ready == NULL; i++)
			if (s->jobs[i]->remove_pending && s->jobs[i]->inflight == 0)
				ready = s->jobs[i];
		if (ready != NULL) {
			ready->remove_pending = 0;
			pthread_mutex_unlock(&s->mu);
			remove_job(s, ready, ready->remove_how);
			pthread_mutex_lock(&s->mu);
			continue;
		}
		if (s->reaper_stop)
			break;
		pthread_cond_wait(&s->idle_cv, &s->mu);
	}
	pthread_mutex_unlock(&s->mu);
	return NULL;
}

/* After the workers: the removals they held up are done, then the reaper
 * ends. */
static void
stop_reaper(lbd_sched *s)
{
	if (!s->reaper_started)
		return;
	pthread_mutex_lock(&s->mu);
	s->reaper_stop = 1;
	pthread_cond_broadcast(&s->idle_cv);
	pthread_mutex_unlock(&s->mu);
	pthread_join(s->reaper, NULL);
	s->reaper_started = 0;
}

/* The workers' pool size: config workers, 0 = the cores. */
static int
worker_count(const lbd_config *cfg)
{
	int workers = cfg->workers;
	long cores;

	if (workers <= 0) {
		cores = sysconf(_SC_NPROCESSORS_ONLN);
		workers = cores > 0 ? (int)(cores < MAX_WORKERS ? cores :
					    MAX_WORKERS) : 1;
	}
	if (workers > MAX_WORKERS)
		workers = MAX_WORKERS;
	return workers;
}

lbd_sched *
lbd_sched_new(lbd_store *store, const lbd_config *cfg, lb_error *err)
{
	pthread_condattr_t ca;
	lbd_sched *s = calloc(1, sizeof *s);
	int workers;

	if (s == NULL) {
		lb_error_nomem(err, "scheduler");
		return NULL;
	}
	s->store = store;
	s->cfg = *cfg;
	s->be = cfg->backend == LBD_BACKEND_SLURM ? &lbd_backend_slurm :
		&lbd_backend_local;
	pthread_mutex_init(&s->mu, NULL);
	pthread_mutex_init(&s->gc_mu, NULL);
	pthread_cond_init(&s->work_cv, NULL);
	pthread_condattr_init(&ca);
	pthread_condattr_setclock(&ca, CLOCK_MONOTONIC);
	pthread_cond_init(&s->idle_cv, &ca);
	pthread_condattr_destroy(&ca);

	workers = worker_count(cfg);
	s->max_running = workers < 2 ? 2 : workers;
	s->nworkers = workers;
	s->threads = calloc((size_t)workers, sizeof *s->threads);
	if (s->threads == NULL) {
		lb_error_nomem(err, "worker threads");
		free_all(s);
		return NULL;
	}
	if (s->be->init != NULL && s->be->init(s, err) < 0) {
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
	if (pthread_create(&s->reaper, NULL, reaper, s) != 0) {
		lb_error_set(err, LB_EIO, NULL, "cannot start the reaper thread");
		goto unwind;
	}
	s->reaper_started = 1;
	if (s->be->start != NULL && s->be->start(s, err) < 0)
		goto unwind;
	lbd_log("scheduler: %d workers, at most %d jobs running at once",
		workers, s->max_running);
	return s;
unwind:	/* a thread failed to start: stop the ones that did */
	stop_workers(s, INT_MAX / 4);
	for (int k = 0; k < s->nthreads; k++)
		pthread_join(s->threads[k], NULL);
	stop_reaper(s);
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
	if (s->be->stop != NULL)
		s->be->stop(s);
	pthread_mutex_lock(&s->mu);
	left = s->alive;
	pthread_mutex_unlock(&s->mu);
	if (left == 0)
		stop_reaper(s);
	/* Every job's status as it is now. A running job stays "running"
	 * on disk, so the next start resumes it from its frames on disk. */
	for (int i = 0; i < s->njobs; i++) {
		job *j = s->jobs[i];

		int gone;

		pthread_mutex_lock(&s->mu);
		if (!lbd_status_terminal(j->status))
			j->ver++;	/* the latest progress count */
		gone = j->deleting;	/* its removal was held up */
		pthread_mutex_unlock(&s->mu);
		if (!gone)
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

/* Write spec.json and the queued status.json. */
static int
store_new_job(lbd_sched *s, const char *id, const char *client_name,
	      const lb_spec *spec, double created, lb_error *err)
{
	json_t *doc = lb_job_to_json(spec);
	char *text = doc ? json_dumps(doc, JSON_INDENT(2)) : NULL;
	client c;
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
	memset(&c, 0, sizeof c);
	snprintf(c.name, sizeof c.name, "%s", client_name);
	tmp.status = LBD_QUEUED;
	tmp.created = created;
	tmp.cl = &c;
	text = lbd_job_status_text_locked(s, &tmp);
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
lbd_sched_submit(lbd_sched *s, const char *client_name, lb_spec *spec,
		 char id[LBD_JOB_ID_LEN + 1], lb_error *err)
{
	double created = lb_clock_real();
	int unfinished, frames = spec->frames;
	job *j;

	pthread_mutex_lock(&s->gc_mu);
	if (lbd_sched_check_limits(s, spec, err) < 0)
		goto fail_gc;
	/* a job's files: its spec and status, then frames (each makes its
	 * own room when it is written) */
	if (lbd_sched_make_room_locked(s, JOB_FILES_BYTES, err) < 0)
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
	/* gc_mu serialises submissions: no other is between its quota
	 * check and its registration */
	if (lbd_client_share_locked(s, client_name, err) < 0 ||
	    lbd_client_quota_locked(s, client_name, frames, err) < 0) {
		pthread_mutex_unlock(&s->mu);
		goto fail_gc;
	}
	s->reserved++;
	pthread_mutex_unlock(&s->mu);

	if (lbd_store_new_job_id(id, err) < 0 ||
	    store_new_job(s, id, client_name, spec, created, err) < 0)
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
	if (lbd_registry_add(s, j, client_name) < 0) {
		pthread_mutex_unlock(&s->mu);
		*spec = j->spec;	/* give it back untouched */
		lb_spec_init(&j->spec);
		lbd_job_destroy(j);
		(void)lbd_store_job_remove(s->store, id, NULL);
		pthread_mutex_unlock(&s->gc_mu);
		return lb_error_nomem(err, "job registry");
	}
	/* logged before a worker can see it, so "queued" precedes "running" */
	lbd_log("job %s queued (%d frames, client %s)", id, frames, client_name);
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

/* ---- cancel, delete, expire ---- */

/* Job id with s->mu held, or NULL (and the lock not held) when there is
 * no such job or it is being deleted. */
static job *
lock_live(lbd_sched *s, const char *id)
{
	job *j;

	pthread_mutex_lock(&s->mu);
	j = lbd_job_find(s, id);
	if (j == NULL || j->deleting) {
		pthread_mutex_unlock(&s->mu);
		return NULL;
	}
	return j;
}

/* j's backend stops what renders it (s->mu held, let go on return). */
static void
cancel_unlock(lbd_sched *s, job *j)
{
	lbd_backend_cancel now;
	int later = s->be->cancel != NULL && s->be->cancel(s, j, &now) == 1;

	pthread_mutex_unlock(&s->mu);
	if (later)
		s->be->cancel_now(s, &now);
}

int
lbd_sched_cancel(lbd_sched *s, const char *id)
{
	job *j;

	if ((j = lock_live(s, id)) == NULL)
		return -1;
	if (lbd_status_terminal(j->status)) {
		pthread_mutex_unlock(&s->mu);
		return 1;
	}
	lbd_job_finish_locked(s, j, LBD_CANCELED, NULL);
	j->refs++;
	cancel_unlock(s, j);
	lbd_job_changed(s, j, 1, 1);
	return 0;
}

static int
delete_job(lbd_sched *s, const char *id, const char *how)
{
	int active;
	job *j;

	if ((j = lock_live(s, id)) == NULL)
		return -1;
	j->deleting = 1;
	atomic_store(&j->stop, 1);	/* an export of it stops too */
	j->refs++;
	active = !lbd_status_terminal(j->status);
	if (active) {
		lbd_job_finish_locked(s, j, LBD_CANCELED, NULL);
		cancel_unlock(s, j);
	} else {
		pthread_mutex_unlock(&s->mu);
	}
	if (active)
		lbd_job_changed(s, j, 1, 0);

	pthread_mutex_lock(&s->mu);
	if (j->inflight > 0) {
		/* frames of it still render: the reaper (running from
		 * lbd_sched_new to lbd_sched_free) removes it when they have
		 * ended; the caller does not wait */
		j->remove_pending = 1;
		j->remove_how = how;
		pthread_cond_broadcast(&s->idle_cv);
		pthread_mutex_unlock(&s->mu);
		return 0;
	}
	pthread_mutex_unlock(&s->mu);
	remove_job(s, j, how);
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
	/* then the assets no job uses, once asset_ttl has passed since
	 * their upload (or their last use) */
	gone = lbd_store_gc_assets(s->store, s->cfg.asset_ttl_s);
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
