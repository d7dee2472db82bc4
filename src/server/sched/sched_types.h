/* The scheduler's state (sched*.c): the job record, its events, its
 * client, and struct lbd_sched. Types only: the functions on them are in
 * the headers of the files that own them (sched_job.h, sched_fair.h,
 * sched_status.h, sched_subs.h, ...). Not for the rest of the daemon,
 * which uses sched.h.
 *
 * One mutex (s->mu) guards the registry and every job record's mutable
 * fields; renders, PNG encodes and file writes run without it. A job's
 * spec is immutable once registered, so workers read it unlocked. Jobs
 * are reference counted: the registry, each subscriber and each worker
 * busy with the job hold one, so a deleted job lives on until the last
 * of them lets go.
 *
 * The frames are rendered by a backend (sched_backend.h): the workers'
 * own threads (sched_local.c) or a Slurm cluster (sched_slurm.c). What a
 * backend keeps of a job or of itself is its own (j->be, s->be_state);
 * nothing else reads it. */
#ifndef LBD_SCHED_TYPES_H
#define LBD_SCHED_TYPES_H

#include "server/sched/sched.h"

#include <pthread.h>
#include <stdatomic.h>
#include <stddef.h>
#include <stdint.h>

#include "core/plan.h"

#define PROGRESS_PERSIST_S 1.0	/* progress goes to status.json at most
				 * once a second */

enum { FR_TODO = 0, FR_RUNNING, FR_DONE };
enum { EV_PROGRESS = LBD_EV_PROGRESS, EV_FRAME = LBD_EV_FRAME, EV_DONE = LBD_EV_DONE };

/* Histogram buckets of frame render seconds (sched_metrics.h). */
#define NBUCKETS 11

/* One event; its number is its index + 1, its data is formatted from the
 * job when read (a frame's events cost 16 bytes, not two JSON strings). */
typedef struct event {
	int32_t type;
	int32_t val;	/* progress: done count; frame: index */
} event;

typedef struct job job;

/* A client (sched_fair.c): its jobs in the registry, and its turn. */
typedef struct client {
	char name[LBD_CLIENT_MAX];
	int jobs;		/* records in the registry */
	int running;		/* of them running */
	uint64_t served;	/* s->serial when it last got work */
	uint64_t rr;		/* the order of its job that last got work */
} client;

struct export_task;		/* sched_export.h */
struct lbd_sched_backend;		/* sched_backend.h */

struct job {
	char id[LBD_JOB_ID_LEN + 1];
	uint64_t order;		/* submission order */
	client *cl;		/* who submitted it; set before it is
				 * registered, held while it is */
	atomic_int stop;	/* canceled or deleted: its frames in flight
				 * stop at their next stage (lb_cancel) */
	lb_spec spec;		/* immutable once registered */
	int total;
	lb_layer last_layer;	/* written last: "frame exists" */

	lbd_status status;
	double created, started, finished;	/* CLOCK_REALTIME, 0 = unset */
	char *error;
	char *fail_pending;	/* a frame failed while others were still
				 * rendering: the job fails with this message
				 * once the last of them has ended, so that a
				 * failed job's folder no longer changes */
	char *warnings;		/* about the maps' conventions, one a line */
	unsigned char *fstate;
	int done, running, next_todo;
	int inflight;		/* frames rendering plus a preparation */
	int preparing;
	int final_persisted;	/* the terminal status is on disk */
	int done_emitted;
	int deleting;
	int remove_pending;	/* deleted while frames rendered: the reaper
				 * removes it once inflight is 0 */
	const char *remove_how;	/* "deleted", "expired": for the log */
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
	int unsaved;		/* under s->mu: the last write failed (disk
				 * full, read-only); lbd_sched_flush retries */

	struct export_task *exports;	/* under s->mu */

	void *be;		/* the backend's record of the job, under
				 * s->mu: one malloc'd block, NULL until the
				 * backend makes one, freed with the job */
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
	client **clients;		/* those with jobs in the registry */
	int nclients, capclients;
	uint64_t serial;		/* work handed out, for the clients' turns */
	int count[LBD_NSTATUS];
	uint64_t next_order, rr;
	int reserved;			/* submits past the queue check */
	int max_running;
	int stopping;

	pthread_t *threads;
	int nthreads, alive, busy;
	int nworkers;		/* the pool's size, set before it starts */

	/* exports (sched_export.c), under mu */
	int exports_queued, exports_running;
	uint64_t export_order;
	lbd_export_stats export_stats;

	uint64_t frames_rendered;
	uint64_t hist[NBUCKETS];
	double render_sum;
	uint64_t render_count;

	const struct lbd_sched_backend *be;	/* what renders the frames */
	void *be_state;			/* the backend's own, from its init */
	pthread_t reaper;		/* removes deleted jobs off the HTTP path */
	int reaper_started, reaper_stop;
};

static inline int
lbd_status_terminal(lbd_status st)
{
	return st == LBD_SUCCEEDED || st == LBD_FAILED || st == LBD_CANCELED;
}

#endif
