/* Internal to the scheduler (sched*.c): the job record, the scheduler's
 * state and the helpers its files share. Not for the rest of the daemon,
 * which uses sched.h.
 *
 * One mutex (s->mu) guards the registry and every job record's mutable
 * fields; renders, PNG encodes and file writes run without it. A job's
 * spec is immutable once registered, so workers read it unlocked. Jobs
 * are reference counted: the registry, each subscriber and each worker
 * busy with the job hold one, so a deleted job lives on until the last
 * of them lets go.
 *
 * Scheduling (sched_fair.c): queued jobs start while fewer than
 * max_running jobs run (max(2, workers): enough that a short job submitted
 * behind a long one starts at once, few enough that prepared plans do not
 * pile up in memory), the client with the fewest running jobs first, and
 * a client with none running may start one even past max_running; workers
 * take frames round-robin across clients, then across a client's running
 * jobs. "Unfinished" jobs (queued or running) count against
 * max_queued_jobs, their frames not yet rendered against their client's
 * max_client_frames.
 *
 * Durability: status.json is written on every state change (and for
 * progress at most once a second); a job's "done" event is only appended
 * once its final status is on disk and no frame of it is in flight, so an
 * SSE client that saw "done" can rely on it. The frames on disk, not
 * status.json's count, are the truth about progress on recovery. */
#ifndef LBD_SCHED_INT_H
#define LBD_SCHED_INT_H

#include "server/sched/sched.h"

#include <errno.h>
#include <stdatomic.h>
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
#include "io/map.h"
#include "io/png.h"
#include "core/clock.h"
#include "server/log.h"

#define MAX_WORKERS 256
#define FRAME_LIMIT 10000	/* four-digit frame file names */
#define PROGRESS_PERSIST_S 1.0

enum { FR_TODO = 0, FR_RUNNING, FR_DONE };
enum { EV_PROGRESS = LBD_EV_PROGRESS, EV_FRAME = LBD_EV_FRAME, EV_DONE = LBD_EV_DONE };
enum { W_NONE = 0, W_PROMOTE, W_PREPARE, W_FRAME, W_EXPORT };

/* Histogram bucket bounds of frame render seconds (sched_job.c). */
#define NBUCKETS 11
extern const double lbd_bucket_le[NBUCKETS];

/* One event; its number is its index + 1, its data is formatted from the
 * job when read (a frame's events cost 16 bytes, not two JSON strings). */
typedef struct event {
	int32_t type;
	int32_t val;	/* progress: done count; frame: index */
} event;

typedef struct job job;

/* An export asked for and not yet made (sched_export.c), in its job's
 * list: queued, encoding, or failed (until the failure is reported). */
typedef struct export_task {
	struct export_task *next;
	char name[64];		/* its file in the job's folder */
	lbd_export_req req;
	uint64_t order;		/* queued: first come, first encoded */
	int running;
	char *error;		/* failed: why */
} export_task;

/* A client (sched_fair.c): its jobs in the registry, and its turn. */
typedef struct client {
	char name[LBD_CLIENT_MAX];
	int jobs;		/* records in the registry */
	int running;		/* of them running */
	uint64_t served;	/* s->serial when it last got work */
	uint64_t rr;		/* the order of its job that last got work */
} client;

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

	export_task *exports;	/* under s->mu */

	/* backend = slurm (sched_slurm.c), under s->mu */
	char slurm_id[32];	/* the array's job id, "" = not submitted */
	int slurm_resumed;	/* recovered with slurm_id: may resubmit once */
	int slurm_manifest;	/* the monitor's own: the nodes' manifest
				 * (litblit.json, io/manifest.h) is counted
				 * against max_store_bytes */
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

	pthread_t slurm_thread;		/* backend = slurm: the monitor */
	int slurm_started;
	char (*scancels)[32];		/* Slurm job ids to scancel: the
					 * monitor runs it, never a request */
	int nscancels, capscancels;
	pthread_t reaper;		/* removes deleted jobs off the HTTP path */
	int reaper_started, reaper_stop;
};

/* Prepared data a settled job gives up, freed after the lock is let go. */
typedef struct detached {
	lb_plan *plan;
	lb_image *ex;
	lb_guide *map;
} detached;

/* sched_job.c: clocks, job records, status.json, subscribers */
int lbd_status_terminal(lbd_status st);
job *lbd_job_new(const char *id, lb_spec *spec);
void lbd_job_destroy(job *j);
void lbd_job_unref(job *j);
job *lbd_job_find(lbd_sched *s, const char *id);
/* Register j for the client `name` (counted with it): 0, or -1 out of memory. */
int lbd_registry_add(lbd_sched *s, job *j, const char *name);
void lbd_registry_remove(lbd_sched *s, job *j);
void lbd_job_set_status(lbd_sched *s, job *j, lbd_status st);
void lbd_job_event(job *j, int type, int val);
void lbd_job_finish_locked(lbd_sched *s, job *j, lbd_status st, const char *msg);

int lbd_job_settle_locked(lbd_sched *s, job *j, detached *d);
double lbd_time_value(const json_t *v);
char *lbd_job_status_text_locked(const job *j);
int lbd_job_persist(lbd_sched *s, job *j);
void lbd_sub_unref(lbd_sub *sub);
void lbd_job_changed(lbd_sched *s, job *j, int write_status, int drop);

/* sched_fair.c: clients and the fair choice of work (s->mu held).
 * lbd_client_get finds or makes the named client and counts a job for
 * it (NULL out of memory); lbd_client_put uncounts one, dropping the
 * client with its last job. */
client *lbd_client_get(lbd_sched *s, const char *name);
void lbd_client_put(lbd_sched *s, client *c);
/* Frames not yet rendered of the client's unfinished jobs. */
long long lbd_client_frames(const lbd_sched *s, const client *c);
/* Those of the named client plus `frames` within max_client_frames: 0,
 * or -1 with lbd_sched_submit's LB_ELIMIT err for it. */
int lbd_client_quota_locked(lbd_sched *s, const char *name, int frames,
			    lb_error *err);
/* The named client's unfinished jobs below its client_share of
 * max_queued_jobs (lbd_config_share): 0, or -1 with an LB_ELIMIT err
 * (no field) naming the share. */
int lbd_client_share_locked(lbd_sched *s, const char *name, lb_error *err);
/* The queued job to start next, or NULL. */
job *lbd_fair_promote(lbd_sched *s);
/* The running job to give a worker next (a frame, or its preparation),
 * or NULL; the client's and the job's turns are taken. */
job *lbd_fair_next(lbd_sched *s);
/* A running job a worker can take something of: a frame left to render
 * and its plan ready, or its preparation not yet begun. Advances
 * next_todo past frames done. */
int lbd_job_has_work(lbd_sched *s, job *j);

/* sched_export.c: the oldest queued export of a job not being deleted,
 * when fewer than max_exports encode (NULL: none to start); then,
 * entered and left with s->mu held, the encode of `t` (marked running,
 * j referenced and counted in flight by the caller). lbd_export_drop
 * frees a job's tasks, uncounting the queued ones (s->mu held: the job
 * is being removed or destroyed). */
export_task *lbd_export_pick(lbd_sched *s, job **j);
void lbd_export_run(lbd_sched *s, job *j, export_task *t);
void lbd_export_drop(lbd_sched *s, job *j);

/* sched_work.c: the workers */
void lbd_normals_field(char *buf, size_t cap, int n_normals, int i);
/* sched_check.c: lbd_sched_check, the cost budget, and the job's assets
 * in the store (present; a PNG normal map in color). 0, or -1 with err. */
int lbd_sched_check_limits(lbd_sched *s, const lb_spec *spec, lb_error *err);

/* sched_assets.c: a job's assets. The path of asset id, its bytes (at
 * most max_upload_bytes), the exemplar decoded, normal map i decoded by
 * the spec's guide conventions with its position pass; err names the
 * field and the asset id, never a path. */
int lbd_asset_path(lbd_store *store, const char *field, const char *id,
		   char *path, size_t cap, lb_error *err);
int lbd_asset_bytes(lbd_store *store, const lbd_config *cfg, const char *field,
		    const char *id, unsigned char **buf, size_t *len,
		    lb_error *err);
lb_image *lbd_asset_exemplar(lbd_store *store, const lbd_config *cfg,
			     const char *id, lb_error *err);
lb_guide *lbd_asset_map(lbd_store *store, const lbd_config *cfg,
			const lb_spec *spec, int i, lb_error *err);
void *lbd_sched_worker(void *arg);

/* sched_slurm.c: backend = slurm. The monitor thread submits each
 * running job as one sbatch --array, turns the frames that appear into
 * progress and frame events and Slurm's task states into failures; it
 * returns when s->stopping is set, after the scancels asked for. 
 * lbd_slurm_cancel_later (s->mu held) asks the monitor to scancel a job
 * id, so that a cancel or delete request does not wait for scancel; 0, or
 * -1 out of memory (then the caller runs it: lbd_slurm_cancel, without
 * s->mu). */
void *lbd_slurm_monitor(void *arg);
int lbd_slurm_cancel_later(lbd_sched *s, const char *slurm_id);
void lbd_slurm_cancel(lbd_sched *s, const char *slurm_id);

/* sched_spawn.c: run argv[0] (searched in PATH when it has no '/') with
 * stdin on /dev/null, stderr (and stdout when with_stdout, else
 * /dev/null) into out (its first cap - 1 bytes, NUL-terminated), a clean
 * signal state, no other descriptor of the daemon, and
 * LITBLIT_DIE_WITH=<our pid> in its environment. While it runs,
 * `stop` (when not NULL) is asked every 100 ms; once it answers 1 the
 * child is killed (SIGKILL). 0 with *res once it has ended, or -1 when it
 * could not be started or waited for (out says why). */
typedef struct lbd_spawn_result {
	int status;	/* its exit status, when it exited */
	int signal;	/* the signal that ended it, else 0 */
	int stopped;	/* `stop` asked for it to be killed */
} lbd_spawn_result;
int lbd_spawn(char *const argv[], int with_stdout, char *out, size_t cap,
	      int (*stop)(void *ctx), void *ctx, lbd_spawn_result *res);

/* sched_recover.c: start-up */
int lbd_sched_recover(lbd_sched *s, lb_error *err);

#endif
