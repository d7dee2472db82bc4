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
#include "io/anim.h"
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

/* Clients: whoever submits jobs, named by the caller (the API names a
 * client by its token or its address, lbd_auth_client). Each client's
 * unfinished jobs may hold at most max_client_frames frames not yet
 * rendered, and run at most max_client_running_jobs jobs at once (0: no
 * cap of either). The scheduler is fair between clients: a client with
 * nothing running starts its oldest queued job first (even when
 * max_running jobs of others run), and the workers take frames
 * round-robin across clients, then across a client's running jobs, so
 * that one client's flood does not starve the others. */
#define LBD_CLIENT_MAX 80	/* a client's name, with its NUL */

/* Submit a validated job whose exemplar/normals are asset ids, for
 * `client`. The scheduler takes the spec's contents (the caller's spec is
 * left lb_spec_init'ed). id receives the new job's id. -1 with err:
 * LB_ELIMIT when the queue is full or the client has its client_share
 * of it (no field; 429), or, with the field
 * "frames", when the job's frames would put its client over
 * max_client_frames (429); LB_EINVAL for a spec over the daemon's limits
 * (frames, k) naming the field; LB_EIO on a store failure. */
int lbd_sched_submit(lbd_sched *s, const char *client, lb_spec *spec,
		     char id[LBD_JOB_ID_LEN + 1], lb_error *err);

/* 0 if `client` may submit `frames` more frames, else -1 with the
 * LB_ELIMIT err lbd_sched_submit gives: the check made before a
 * multipart submission stores its parts. */
int lbd_sched_check_quota(lbd_sched *s, const char *client, int frames,
			  lb_error *err);

/* The daemon's limits that lbd_sched_submit checks first (frames, k,
 * posterize, normals given), without the assets: 0, or -1 with an
 * LB_EINVAL err naming the field. */
int lbd_sched_check(const lbd_sched *s, const lb_spec *spec, lb_error *err);

/* What a job costs, in the unit of max_job_cost (about 30 ms of one
 * core: a megapixel-frame of one layer, the unit the budget always had),
 * term by term; the factors are measured by tests/bench/cost.py and
 * tabled in litblitd(8). */
typedef struct lbd_cost {
	double total;		/* the sum of the terms below */
	double maps;		/* the frames' megapixels x (layers written +
				 * the mode's own work: multilayer's k / 100,
				 * styleblit's search) */
	double clustering;	/* multilayer at wp near 0: x k (the tile
				 * search cannot prune) */
	double edits;		/* posterize (x levels), smooth (x its blur
				 * radius in pixels) */
	double output;		/* the layers' PNG encode past 8 bits at
				 * level 1: bit_depth 16, compression */
	double exemplar;	/* its preparation: exemplar megapixels x the
				 * blur radius sigma gives, once a job */
	double exemplar_normals;	/* with exemplar_normals: its decode
				 * and lookup, exemplar megapixels (the
				 * map has the exemplar's size), once a
				 * job */
	const char *biggest;	/* the name of the largest term ("maps",
				 * "clustering", "edits", "output",
				 * "exemplar", "exemplar_normals"), static */
} lbd_cost;

/* The cost of a job whose frames' maps hold mpix_frames megapixels in all
 * (every frame's own map: a rotation job's frames x its map's, a
 * sequence's sum over its maps), map_w pixels wide (the smooth edit's
 * radius is a fraction of it), with an exemplar of ex_w x ex_h (0 x 0:
 * not known, not counted) into *out. */
void lbd_job_cost(const lb_spec *spec, double mpix_frames, int map_w,
		  int ex_w, int ex_h, lbd_cost *out);

/* 0 if the job is within max_job_cost (0: no budget), else -1 with an
 * LB_EINVAL err naming the job's cost, its biggest term and the budget.
 * As if every frame's map were w x h, the exemplar ex_w x ex_h (0 x 0:
 * not counted): the check of a multipart job before its parts are
 * stored; the submission checks the stored maps, every one. */
int lbd_sched_check_cost(const lbd_sched *s, const lb_spec *spec, int w,
			 int h, int ex_w, int ex_h, lb_error *err);

/* The exemplar's normal map of spec (asset spec->exemplar_normals), w x h,
 * with png_channels (0: an EXR, whose layer its probe checked) against
 * the exemplar's ex_w x ex_h (0 x 0: unknown, not compared): 0, or -1
 * with an LB_EINVAL err naming exemplar_normals, the asset and both sizes
 * (or the gray PNG). The check of a multipart job before its parts are
 * stored; the submission checks the stored file's header. */
int lbd_sched_check_exn(const lb_spec *spec, int png_channels, int w, int h,
			int ex_w, int ex_h, lb_error *err);

/* A job as its clients see it, copied out under the scheduler's lock:
 * plain values, no document. Release with lbd_job_view_release. */
typedef struct lbd_job_view {
	char id[LBD_JOB_ID_LEN + 1];
	char *name;		/* the job's name, or NULL */
	lbd_status status;
	int deleting;		/* deleted; its files go once its frames in
				 * progress have ended */
	int done, total;	/* frames rendered, frames in all */
	double created, started, finished;	/* CLOCK_REALTIME; 0 = not yet */
	char *error;		/* NULL: none */
	char *warnings;		/* one per line, or NULL */
	unsigned char *rendered;	/* total flags: 1 = frame on disk */
	json_t *spec;		/* with_spec: the complete job document
				 * (lb_job_to_json), else NULL */
} lbd_job_view;

/* The view of job id: 1, 0 when there is no such job, -1 out of memory.
 * A deleted job is seen (deleting set) until its files are gone. */
int lbd_sched_job_view(lbd_sched *s, const char *id, int with_spec,
		       lbd_job_view *out);

/* Views of all jobs newest first, filtered by status when `filter` >= 0,
 * at most `limit` (<= 0: all), without their specs: *out is a malloc'd
 * array of *n (release each, then free it). 0, or -1 out of memory. */
int lbd_sched_job_views(lbd_sched *s, int filter, int limit,
			lbd_job_view **out, int *n);

void lbd_job_view_release(lbd_job_view *v);

/* Where a page of the job list starts: after the job created at
 * `created` (CLOCK_REALTIME) with id `id`, in the list's order (newest
 * first, ties by id, descending). Both are fixed for a job's life, so a
 * page's successor holds neither a job twice nor skips one while jobs
 * are added (they come before it) or removed. */
typedef struct lbd_page_key {
	double created;
	char id[LBD_JOB_ID_LEN + 1];
} lbd_page_key;

/* A page of lbd_sched_job_views_of: the jobs after `after` (NULL: from
 * the newest), at most `limit` (1..), *more = 1 when others follow. */
int lbd_sched_job_page(lbd_sched *s, const char *client, int filter,
		       int limit, const lbd_page_key *after,
		       lbd_job_view **out, int *n, int *more);

/* Ownership (the API's, see lbd_auth_scope): lbd_sched_job_views_of is
 * lbd_sched_job_views of `client`'s jobs only (NULL: everyone's);
 * lbd_sched_job_owner is 1 if job id exists (as lbd_sched_job_view sees
 * it) and was submitted by `client`, else 0; lbd_sched_client_uses_asset
 * is 1 if one of `client`'s jobs names asset id (exemplar,
 * exemplar_normals, normals, guide.position), else 0. */
int lbd_sched_job_views_of(lbd_sched *s, const char *client, int filter,
			   int limit, lbd_job_view **out, int *n);
int lbd_sched_job_owner(lbd_sched *s, const char *id, const char *client);
int lbd_sched_client_uses_asset(lbd_sched *s, const char *client,
				const char *id);

/* Warnings, one per line (NULL: none), as a JSON array of strings (the
 * form status.json keeps them in); new reference, NULL out of memory. */
json_t *lbd_sched_warnings_json(const char *warnings);

/* s[0..n) as a JSON string made valid UTF-8 by core/utf8.h's lb_utf8_clean
 * (JSON null for NULL): the way every string from outside enters a status
 * document or an event; new reference, NULL only out of memory. */
json_t *lbd_json_text(const char *s, size_t n);

/* 1 if frame f of job id is rendered (all its layers on disk), 0 if not
 * yet, -1 if there is no such job or f is out of range. */
int lbd_sched_frame_ready(lbd_sched *s, const char *id, int f);

/* Layers (LB_LAYER_BIT set) and frame count of a job; -1 if none. */
int lbd_sched_job_layers(lbd_sched *s, const char *id, unsigned *layers,
			 int *frames);

/* Animation exports (sched_export.c): one layer of a succeeded job's
 * frames as an animated WebP, an MP4, a WebM or a GIF at the job's fps.
 * Each is made once, on the worker pool, by the litblit CLI (`litblit
 * encode`, config litblit_cli) in a child process, so that the codec
 * libraries stay out of the daemon; it is written into the job's folder
 * under a temporary name and renamed (a file there is complete), kept
 * while the job is (at most LBD_EXPORTS_PER_JOB a job: the oldest goes
 * first) and removed with it. At most max_exports encode at once; they go
 * ahead of frames, so an export a client waits for is not stuck behind a
 * queue of renders, and never take more than that many workers.
 * An encode that takes longer than frame_timeout is killed and fails. */
#define LBD_EXPORTS_PER_JOB 8
#define LBD_EXPORTS_PENDING_MAX 32	/* queued and encoding, all jobs; one
					 * client's share of them is
					 * lbd_config_share's */
/* A variant is replaced by another only once it is this old, so that a
 * client asking for a ninth variant, then the first again, ... gets 429,
 * not an encode each time. */
#define LBD_EXPORT_KEEP_S 600

typedef struct lbd_export_req {
	lb_anim_format format;
	lb_layer layer;
	int quality;			/* -1 (the format's default) or 0..100;
					 * GIF has none: ignored */
	unsigned char background[3];	/* MP4 only: what the frames'
					 * transparency is put on */
	char client[LBD_CLIENT_MAX];	/* who asks: its pending exports
					 * count against its share */
	int probe;			/* HEAD: say where it stands, never
					 * queue it (LBD_EXPORT_NOT_MADE) */
} lbd_export_req;

typedef enum lbd_export_state {
	LBD_EXPORT_NO_JOB = 0,	/* no such job */
	LBD_EXPORT_NOT_READY,	/* the job has not succeeded (status, done,
				 * total) */
	LBD_EXPORT_NO_LAYER,	/* the job does not render req's layer
				 * (layers) */
	LBD_EXPORT_PENDING,	/* queued, or encoding (running) */
	LBD_EXPORT_READY,	/* path: the file */
	LBD_EXPORT_FAILED,	/* the encode failed: error; the next request
				 * starts it again */
	LBD_EXPORT_NOT_MADE	/* a probe: neither made nor pending */
} lbd_export_state;

typedef struct lbd_export {
	lbd_export_state state;
	lbd_status status;
	int done, total;
	unsigned layers;
	int running;
	char name[64];		/* the file's name in the job's folder */
	char path[4096];
	char error[LB_ERROR_MSG_MAX];
} lbd_export;

/* Where export `req` of job id stands, queueing its encode when it is
 * neither made nor under way: 0 with *out, or -1 with err: LB_EINVAL
 * naming the field when the format cannot hold the job's frames (a GIF
 * over 50 fps, an MP4 over 16384 pixels a side) or the animation is over
 * max_job_cost (megapixels x frames, the budget's unit for one layer);
 * LB_ELIMIT when LBD_EXPORTS_PENDING_MAX are pending, when req->client
 * has its share of them pending, or when the job keeps
 * LBD_EXPORTS_PER_JOB variants all younger than LBD_EXPORT_KEEP_S; LB_EIO
 * when the frames cannot be read. A probe (req->probe) queues nothing
 * and leaves a failure to be reported to the next GET. */
int lbd_sched_export(lbd_sched *s, const char *id, const lbd_export_req *req,
		     lbd_export *out, lb_error *err);

/* Exports by format, for /metrics. */
typedef struct lbd_export_stats {
	uint64_t ok[LB_ANIM_NFORMATS], failed[LB_ANIM_NFORMATS];
	double seconds[LB_ANIM_NFORMATS];	/* of the encodes that ended */
	int queued, running;
} lbd_export_stats;

void lbd_sched_export_stats(lbd_sched *s, lbd_export_stats *out);

/* Cancel a queued or running job (running frames finish, no new ones
 * start). 0; 1 when it had already ended; -1 when there is no such job. */
int lbd_sched_cancel(lbd_sched *s, const char *id);

/* Cancel the job, then remove it and its files: at once when nothing of
 * it renders, else (deleting, in its view) by the scheduler's reaper once
 * its frames in progress have ended; the caller never waits for them.
 * 0, or -1 when there is no such job. */
int lbd_sched_delete(lbd_sched *s, const char *id);

/* Events of a job, numbered from 1 in the order they happened: progress
 * (frames done), a frame rendered (its index), done (the job ended). A
 * subscriber's callback is called (from a worker thread, with no
 * scheduler lock held) whenever the job has a new event; it must only
 * wake the HTTP connection (MHD_resume_connection). */
typedef void (*lbd_wake_fn)(void *ctx);
typedef struct lbd_sub lbd_sub;

enum { LBD_EV_PROGRESS = 0, LBD_EV_FRAME, LBD_EV_DONE };

/* One event as plain values: for done, the job's status, error and
 * warnings when it is read (copies: lbd_event_release). */
typedef struct lbd_event {
	uint64_t id;		/* 1, 2, ... */
	int type;		/* LBD_EV_* */
	int val;		/* progress: frames done; frame: its index */
	int total;		/* the job's frames */
	char job_id[LBD_JOB_ID_LEN + 1];
	lbd_status status;	/* done: the job's status, error, warnings */
	char *error;
	char *warnings;		/* one per line, or NULL */
} lbd_event;

/* Subscribe to job id's events. NULL if there is no such job. */
lbd_sub *lbd_sched_subscribe(lbd_sched *s, const char *id, lbd_wake_fn wake,
			     void *ctx);

/* Stop the callbacks; after it returns `wake` is never called again. */
void lbd_sched_unsubscribe(lbd_sched *s, lbd_sub *sub);

/* Event number `last` + 1 of sub's job into *ev: 1, 0 when it has not
 * happened yet, -1 out of memory. *ended is set when every event has
 * happened and `last` + 1 is past the done event. */
int lbd_sched_event(lbd_sched *s, lbd_sub *sub, uint64_t last, lbd_event *ev,
		    int *ended);

void lbd_event_release(lbd_event *ev);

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

/* A client with unfinished jobs, for /metrics. */
typedef struct lbd_client_stats {
	char name[LBD_CLIENT_MAX];
	int queued, running;	/* jobs */
	long long frames;	/* frames not yet rendered of those jobs */
} lbd_client_stats;

/* Every client with unfinished jobs: *out is a malloc'd array of *n
 * (free it). 0, or -1 out of memory. */
int lbd_sched_client_stats(lbd_sched *s, lbd_client_stats **out, int *n);

/* Expire finished jobs older than job_ttl, then assets no job refers to
 * that are older than asset_ttl; called periodically by the daemon.
 * Returns jobs removed. */
int lbd_sched_expire(lbd_sched *s);

/* Room for `bytes` more in the state dir within max_store_bytes, made by
 * evicting unreferenced assets oldest first (lbd_store_make_room, in step
 * with the submissions' asset checks): 0, or -1 with an LB_ENOSPACE err
 * (507). A no-op without a budget. Uploads and frame writes call it. */
int lbd_sched_make_room(lbd_sched *s, uint64_t bytes, lb_error *err);

/* Write again the status.json of every job whose last write failed (disk
 * full, state dir read-only), so that once the disk takes writes the state
 * on disk says what clients were told, and a restart does not resume a job
 * that failed or was canceled. Called every few seconds by the daemon; cheap
 * when nothing is unsaved. Returns the number of jobs still unsaved. */
int lbd_sched_flush(lbd_sched *s);

#endif
