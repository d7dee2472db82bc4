/* The durable state dir: content-addressed assets and one folder per job
 * (its spec, its status, its frames). Every write is atomic (temporary
 * file, fsync, rename), so a crash leaves either the old or the new file.
 *
 *   STATE/lock                        the daemon's: flock'd, its pid
 *   STATE/assets/<64 hex>.png
 *   STATE/owners/<64 hex>             who uploaded it: a client a line
 *   STATE/jobs/<32 hex>/spec.json     the job with defaults applied
 *   STATE/jobs/<32 hex>/status.json   status, times, error
 *   STATE/jobs/<32 hex>/<layer>_NNNN.png
 *
 * Thread-safe: the store holds only paths; the filesystem serialises. */
#ifndef LBD_STORE_H
#define LBD_STORE_H

#include <stddef.h>
#include <stdint.h>

#include "core/error.h"
#include "core/spec.h"

#define LBD_ASSET_ID_LEN 71	/* "sha256:" + 64 hex */
#define LBD_JOB_ID_LEN 32	/* 128 random bits in hex */

typedef struct lbd_store lbd_store;

/* Open (creating when missing) the state dir and its subfolders; checks
 * that it is writable. NULL with err. */
lbd_store *lbd_store_open(const char *dir, lb_error *err);
/* The same for the one process that owns the state dir (litblitd): an
 * exclusive lock on STATE/lock (store_lock.c) is taken before anything in
 * it changes and held until lbd_store_free. NULL with err; *busy is 1
 * when another process holds the lock (err names the dir and its pid). */
lbd_store *lbd_store_open_locked(const char *dir, int *busy, lb_error *err);
void lbd_store_free(lbd_store *s);
const char *lbd_store_dir(const lbd_store *s);

/* 1 if the state dir can be written right now (readyz). */
int lbd_store_writable(const lbd_store *s);

/* The id an asset of these bytes has (and gets when stored):
 * "sha256:<64 hex>". */
void lbd_store_asset_id(const void *buf, size_t len,
			char id[LBD_ASSET_ID_LEN + 1]);

/* Store a PNG by its SHA-256 (nettle). id receives "sha256:<hex>";
 * *created is 1 when it was new. 0, or -1 with err (LB_ENOSPACE when the
 * disk is full, LB_EIO otherwise). */
int lbd_store_put_asset(lbd_store *s, const void *buf, size_t len,
			char id[LBD_ASSET_ID_LEN + 1], int *created,
			lb_error *err);

/* Path of asset `id` ("sha256:<64 lowercase hex>" exactly; anything else
 * is LB_EINVAL). Does not check existence. 0 or -1 with err. */
int lbd_store_asset_path(const lbd_store *s, const char *id, char *path,
			 size_t cap, lb_error *err);

/* 1 if the asset exists, 0 if not (or the id is malformed). */
int lbd_store_asset_exists(const lbd_store *s, const char *id);

/* Asset owners (store_owner.c): the clients (lbd_auth_client's names)
 * that stored or used asset id's bytes. lbd_store_asset_own records one
 * (once; 0, or -1 with err: LB_EINVAL for a bad id or name, LB_ENOSPACE,
 * LB_EIO); lbd_store_asset_owned is 1 if `owner` is one, else 0. The
 * owners go with the asset (garbage collection, eviction). */
int lbd_store_asset_own(lbd_store *s, const char *id, const char *owner,
			lb_error *err);
int lbd_store_asset_owned(const lbd_store *s, const char *id,
			  const char *owner);

/* A new random job id (getrandom): 32 lowercase hex. 0 or -1 with err. */
int lbd_store_new_job_id(char id[LBD_JOB_ID_LEN + 1], lb_error *err);

/* 1 if `id` has the form of a job id (so it is safe in a path). */
int lbd_store_job_id_valid(const char *id);

/* Create the job's folder and write its spec.json. 0 or -1 with err. */
int lbd_store_job_create(lbd_store *s, const char *id, const char *spec_json,
			 lb_error *err);

/* Atomically write/read one of the job's JSON files ("spec.json",
 * "status.json"). Read returns a malloc'd NUL-terminated string or NULL
 * with err (LB_EIO when missing). */
int lbd_store_job_write(lbd_store *s, const char *id, const char *file,
			const char *text, lb_error *err);
char *lbd_store_job_read(const lbd_store *s, const char *id, const char *file,
			 lb_error *err);

/* The job's folder (jobs/<id> in the state dir, as the store was opened:
 * relative when state_dir is). 0, or -1 with an LB_EINVAL err for a bad
 * id. */
int lbd_store_job_dir(const lbd_store *s, const char *id, char *path,
		      size_t cap, lb_error *err);

/* Path of the job's file `file` (a plain name: no '/', not starting with
 * '.', under 64 bytes). 0, or -1 with an LB_EINVAL err for a bad name or
 * id. */
int lbd_store_job_file_path(const lbd_store *s, const char *id,
			    const char *file, char *path, size_t cap,
			    lb_error *err);

/* Animation exports (store_export.c): files another process (the litblit
 * CLI) writes into the job's folder, named "animation_..." by the caller,
 * removed with the job. lbd_store_export_added counts one against the
 * budget once it is in place; lbd_store_export_trim removes the oldest
 * (by modification time) until at most `keep` are left, uncounting them,
 * and returns how many went. */
#define LBD_EXPORT_PREFIX "animation_"
void lbd_store_export_added(lbd_store *s, const char *path);
int lbd_store_export_trim(lbd_store *s, const char *id, int keep);
/* The job's export files: how many there are, into *n, and how many of
 * them were made more than `min_age_s` seconds ago (those a new variant
 * may replace), into *old. */
void lbd_store_export_census(lbd_store *s, const char *id, int min_age_s,
			     int *n, int *old);
/* Remove the temporary files an encode of `name` that was killed left in
 * the job's folder (".<name>.XXXXXX"); the number removed. */
int lbd_store_export_abandoned(lbd_store *s, const char *id,
			       const char *name);

/* Path of frame f's layer l: jobs/<id>/frame_NNNN.png for the final
 * layer, jobs/<id>/<layer>_NNNN.png for the others (the CLI's names; four
 * digits, as the daemon's frame limit is below 10000). 0 or -1 when it
 * does not fit `cap`. */
int lbd_store_frame_path(const lbd_store *s, const char *id, lb_layer l,
			 int f, char *path, size_t cap);

/* Write frame f's layer l atomically (counted against the budget), or
 * remove it (a frame left half written). 0 or -1 with err. */
int lbd_store_frame_write(lbd_store *s, const char *id, lb_layer l, int f,
			  const void *png, size_t len, lb_error *err);
void lbd_store_frame_remove(lbd_store *s, const char *id, lb_layer l, int f);

/* Frame f's layers `layers` (LB_LAYER_BIT) that another process wrote
 * into the job's folder (the Slurm nodes, store_budget.c): counted
 * against the budget, once, when the caller sees them complete (the
 * state dir is measured at start: frames already there then are counted
 * already). The bytes counted (0 without a budget). */
uint64_t lbd_store_frame_adopt(lbd_store *s, const char *id, unsigned layers,
			       int f);

/* The same for the job's file `file` (a plain name, as
 * lbd_store_job_file_path takes) that another process wrote: counted,
 * when it is there, by the caller that sees it once. The bytes counted (0
 * without a budget, or when it is not there). */
uint64_t lbd_store_job_file_adopt(lbd_store *s, const char *id,
				  const char *file);

/* Remove the job's folder and everything in it. 0 or -1 with err. */
int lbd_store_job_remove(lbd_store *s, const char *id, lb_error *err);

/* The ids of every job folder (for recovery), malloc'd array of malloc'd
 * strings; *n its length. 0 or -1 with err. */
int lbd_store_list_jobs(const lbd_store *s, char ***ids, int *n,
			lb_error *err);

/* Remove assets that no job's spec references and that are older than
 * `min_age_s` seconds. Returns the number removed. */
int lbd_store_gc_assets(lbd_store *s, int min_age_s);

/* The state dir's size budget, max_store_bytes (store_budget.c); 0 = no
 * budget, and nothing is counted. Setting one measures the state dir
 * (every file under it) once: -1 with err when it cannot be walked. From
 * then on the store counts what it writes and removes. */
int lbd_store_set_budget(lbd_store *s, uint64_t bytes, lb_error *err);
uint64_t lbd_store_budget(const lbd_store *s);
uint64_t lbd_store_used(const lbd_store *s);

/* Room for `bytes` more within the budget: when the files take more,
 * evict assets no job's spec names, oldest first (by upload or last use;
 * never one younger than a minute, which may be a submission's part), as
 * many as it takes. 0 (*evicted: how many went), or -1 with an
 * LB_ENOSPACE err when even that is not enough. The caller serialises it
 * with the submissions that check assets exist (the scheduler's gc lock),
 * as for lbd_store_gc_assets. */
int lbd_store_make_room(lbd_store *s, uint64_t bytes, int *evicted,
			lb_error *err);

/* Remove the hidden temporary files ("." + name + ".XXXXXX", left by a
 * process killed while writing a frame or a status) in every job folder
 * that are at least `min_age_s` seconds old. 0 at start-up, when this
 * process is the only writer; more when other hosts write frames too.
 * Returns the number removed. */
int lbd_store_sweep_job_temps(lbd_store *s, int min_age_s);

#endif
