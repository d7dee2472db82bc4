/* Internal to the store (store*.c): the state dir's layout, the store's
 * state, and the leaf helpers every store file uses: names and paths
 * (store_path.c) and the byte counter of the budget (store_count.c),
 * which call nothing else of the store. Everything else uses store.h.
 *
 * The store's files call one way, never back: store_gc.c and
 * store_budget.c -> store_refs.c (the assets the jobs name) -> store.c
 * (assets, jobs, frames) -> store_lock.c; store_gc.c and store_budget.c
 * -> store_owner.c (its upkeep, store_owner.h); store_export.c ->
 * store.c; and every one of them -> these helpers.
 */
#ifndef LBD_STORE_INT_H
#define LBD_STORE_INT_H

#include <limits.h>
#include <stdatomic.h>
#include <stddef.h>
#include <stdint.h>

#define ASSET_PREFIX "sha256:"
#define ASSET_PREFIX_LEN 7
#define HEX_LEN 64
/* Largest spec.json / status.json read back: a 2000-map sequence of asset
 * ids is ~150 KB, far below. */
#define JOB_FILE_MAX ((size_t)16 << 20)
/* A crashed upload leaves a hidden temporary file in assets/; one this old
 * is certainly abandoned. */
#define STALE_TEMP_S 3600
/* A job folder being removed is first renamed to this prefix + id. */
#define TRASH_PREFIX ".trash-"

/* An asset younger than this is never evicted for the budget: it may be
 * a multipart submission's part, stored a moment before its job. */
#define EVICT_MIN_AGE_S 60

/* as in store.h, which this header does not need */
typedef struct lbd_store lbd_store;

struct lbd_store {
	char dir[PATH_MAX];
	char assets[PATH_MAX];
	char jobs[PATH_MAX];
	char owners[PATH_MAX];		/* who uploaded each asset */
	uint64_t budget;		/* max_store_bytes; 0 = none */
	_Atomic uint64_t used;		/* bytes of the files in the state
					 * dir, kept with a budget only */
	int lock_fd;			/* STATE/lock held (flock), or -1 */
};

/* store_count.c: count bytes written into / removed from the state dir
 * (no-ops without a budget). */
void lbd_store_count(lbd_store *s, uint64_t bytes);
void lbd_store_uncount(lbd_store *s, uint64_t bytes);
/* 1 for a file the budget leaves out, neither measured nor uncounted:
 * the Slurm tasks' logs (slurm-N.out), which the nodes write and which
 * nothing here sees grow. */
int lbd_store_uncounted(const char *name);

/* store_path.c: the file of the asset with SHA-256 `hex` (64 digits): 0,
 * or -1 when the path is longer than cap. */
int lbd_store_asset_file(const lbd_store *s, const char *hex, char *path,
			 size_t cap);

/* snprintf into a fixed buffer; -1 when it does not fit. */
int lbd_store_fmt_path(char *buf, size_t cap, const char *fmt, ...)
	__attribute__((format(printf, 3, 4)));

/* 1 if s[0..n) is lowercase hexadecimal. */
int lbd_store_hex_ok(const char *s, size_t n);

/* 1 if id is "sha256:" and 64 lowercase hex digits. */
int lbd_store_asset_id_ok(const char *id);

/* qsort/bsearch comparison of two char * (strcmp). */
int lbd_store_cmp_str(const void *a, const void *b);

#endif
