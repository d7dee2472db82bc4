/* Internal to the store (store*.c): the state dir's layout and the
 * helpers its files share. Everything else uses store.h. */
#ifndef LBD_STORE_INT_H
#define LBD_STORE_INT_H

#include "server/store/store.h"

#include <limits.h>
#include <stddef.h>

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

struct lbd_store {
	char dir[PATH_MAX];
	char assets[PATH_MAX];
	char jobs[PATH_MAX];
};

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
