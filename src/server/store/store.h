/* The durable state dir: content-addressed assets and one folder per job
 * (its spec, its status, its frames). Every write is atomic (temporary
 * file, fsync, rename), so a crash leaves either the old or the new file.
 *
 *   STATE/assets/<64 hex>.png
 *   STATE/jobs/<32 hex>/spec.json     the job with defaults applied
 *   STATE/jobs/<32 hex>/status.json   status, times, error
 *   STATE/jobs/<32 hex>/<layer>_NNNN.png
 *
 * Thread-safe: the store holds only paths; the filesystem serialises. */
#ifndef LBD_STORE_H
#define LBD_STORE_H

#include <stddef.h>

#include "core/error.h"
#include "core/spec.h"

#define LBD_ASSET_ID_LEN 71	/* "sha256:" + 64 hex */
#define LBD_JOB_ID_LEN 32	/* 128 random bits in hex */

typedef struct lbd_store lbd_store;

/* Open (creating when missing) the state dir and its subfolders; checks
 * that it is writable. NULL with err. */
lbd_store *lbd_store_open(const char *dir, lb_error *err);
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

/* Path of frame f's layer l: jobs/<id>/frame_NNNN.png for the final
 * layer, jobs/<id>/<layer>_NNNN.png for the others (the CLI's names; four
 * digits, as the daemon's frame limit is below 10000). 0 or -1 when it
 * does not fit `cap`. */
int lbd_store_frame_path(const lbd_store *s, const char *id, lb_layer l,
			 int f, char *path, size_t cap);

/* Remove the job's folder and everything in it. 0 or -1 with err. */
int lbd_store_job_remove(lbd_store *s, const char *id, lb_error *err);

/* The ids of every job folder (for recovery), malloc'd array of malloc'd
 * strings; *n its length. 0 or -1 with err. */
int lbd_store_list_jobs(const lbd_store *s, char ***ids, int *n,
			lb_error *err);

/* Remove assets that no job's spec references and that are older than
 * `min_age_s` seconds. Returns the number removed. */
int lbd_store_gc_assets(lbd_store *s, int min_age_s);

/* Remove the hidden temporary files ("." + name + ".XXXXXX", left by a
 * process killed while writing a frame or a status) in every job folder
 * that are at least `min_age_s` seconds old. 0 at start-up, when this
 * process is the only writer; more when other hosts write frames too.
 * Returns the number removed. */
int lbd_store_sweep_job_temps(lbd_store *s, int min_age_s);

#endif
