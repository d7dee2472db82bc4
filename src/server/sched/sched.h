/* The job registry and the render scheduler: a fixed pool of worker
 * threads renders frames; jobs are started in submission order and their
 * frames handed out round-robin between running jobs, so a long job does
 * not starve a short one. Each job's prepared data (lb_plan) is made once,
 * by the first worker to reach it, shared by its frames, freed when the
 * job ends. Every state change is persisted through the store before it is
 * visible, and a restarted scheduler resumes unfinished jobs from the
 * frames already on disk. The HTTP side only reads snapshots: it never
 * renders and never waits for a render. */
#ifndef LBD_SCHED_H
#define LBD_SCHED_H

#include <stdint.h>

#include <jansson.h>

#include "core/error.h"
#include "core/spec.h"
#include "server/conf.h"
#include "server/store/store.h"

typedef enum lbd_status {
	LBD_QUEUED = 0,
	LBD_RUNNING,
	LBD_SUCCEEDED,
	LBD_FAILED,
	LBD_CANCELED,
	LBD_NSTATUS
} lbd_status;

const char *lbd_status_name(lbd_status s);
int lbd_status_parse(const char *name, lbd_status *out);

typedef struct lbd_sched lbd_sched;

/* Start the workers (config->workers, 0 = cores) and recover every job in
 * the store: finished ones are served as they are, queued and running ones
 * continue with the frames not yet on disk. NULL with err. */
lbd_sched *lbd_sched_new(lbd_store *store, const lbd_config *cfg,
			 lb_error *err);

/* Stop taking work, let running frames finish (at most timeout_s), persist,
 * join the workers, free everything. NULL is a no-op. */
void lbd_sched_free(lbd_sched *s, int timeout_s);

/* Submit a validated job whose exemplar/normals are asset ids. The
 * scheduler takes the spec's contents (the caller's spec is left
 * lb_spec_init'ed). id receives the new job's id. -1 with err:
 * LB_ELIMIT when the queue is full (429), LB_EINVAL for a spec over the
 * daemon's limits (frames, k) naming the field, LB_EIO on a store failure. */
int lbd_sched_submit(lbd_sched *s, lb_spec *spec, char id[LBD_JOB_ID_LEN + 1],
		     lb_error *err);

/* The job's status document (new reference), NULL when there is no such
 * job: {"id","name","status","progress":{"done","total"},"created_at",
 * "started_at","finished_at","error","spec","frames":[{"index","url"}]}
 * (times RFC 3339 UTC or null; urls /api/v1/jobs/<id>/frames/<n>.png). */
json_t *lbd_sched_job_json(lbd_sched *s, const char *id);

/* All jobs newest first, filtered by status when `filter` >= 0, at most
 * `limit` (<= 0: all): {"jobs":[status documents without "spec"]}. */
json_t *lbd_sched_list_json(lbd_sched *s, int filter, int limit);

/* 1 if frame f of job id is rendered (all its layers on disk), 0 if not
 * yet, -1 if there is no such job or f is out of range. */
int lbd_sched_frame_ready(lbd_sched *s, const char *id, int f);

/* Layers (LB_LAYER_BIT set) and frame count of a job; -1 if none. */
int lbd_sched_job_layers(lbd_sched *s, const char *id, unsigned *layers,
			 int *frames);

/* Cancel a queued or running job (running frames finish, no new ones
 * start). 0; 1 when it had already ended; -1 when there is no such job. */
int lbd_sched_cancel(lbd_sched *s, const char *id);

/* Cancel, wait for its running frames, then remove the job and its files.
 * 0, or -1 when there is no such job. */
int lbd_sched_delete(lbd_sched *s, const char *id);

/* Events of a job, numbered from 1 in the order they happened:
 * "progress" ({"done","total"}), "frame" ({"index","url"}), "done"
 * ({"status","error"}). A subscriber's callback is called (from a worker
 * thread, with no scheduler lock held) whenever the job has a new event;
 * it must only wake the HTTP connection (MHD_resume_connection). */
typedef void (*lbd_wake_fn)(void *ctx);
typedef struct lbd_sub lbd_sub;

/* Subscribe to job id's events. NULL if there is no such job. */
lbd_sub *lbd_sched_subscribe(lbd_sched *s, const char *id, lbd_wake_fn wake,
			     void *ctx);

/* Stop the callbacks; after it returns `wake` is never called again. */
void lbd_sched_unsubscribe(lbd_sched *s, lbd_sub *sub);

/* Append to buf (at most cap bytes, NUL-terminated) the Server-Sent Events
 * text of the job's events with number > *last, and advance *last. Returns
 * the bytes written; *ended is set once the "done" event has been
 * delivered. */
size_t lbd_sched_events(lbd_sched *s, lbd_sub *sub, uint64_t *last, char *buf,
			size_t cap, int *ended);

/* For /metrics and /readyz. */
typedef struct lbd_stats {
	int jobs[LBD_NSTATUS];
	uint64_t frames_rendered;
	int queue_depth;	/* frames waiting in queued and running jobs */
	int workers, busy;
	/* frame render seconds histogram: cumulative counts per bucket */
	double bucket_le[12];
	uint64_t bucket_count[12];
	int nbuckets;
	double render_seconds_sum;
	uint64_t render_count;
} lbd_stats;

void lbd_sched_stats(lbd_sched *s, lbd_stats *out);

/* Expire finished jobs older than the configured TTL and then unreferenced
 * assets; called periodically by the daemon. Returns jobs removed. */
int lbd_sched_expire(lbd_sched *s);

/* Write again the status.json of every job whose last write failed (disk
 * full, state dir read-only), so that once the disk takes writes the state
 * on disk says what clients were told, and a restart does not resume a job
 * that failed or was canceled. Called every few seconds by the daemon; cheap
 * when nothing is unsaved. Returns the number of jobs still unsaved. */
int lbd_sched_flush(lbd_sched *s);

#endif
