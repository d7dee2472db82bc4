/* Internal to the store: the assets the jobs name (store_refs.c), which
 * the garbage collection and the budget's eviction keep. */
#ifndef LBD_STORE_REFS_H
#define LBD_STORE_REFS_H

#include <stddef.h>

#include "server/store/store_int.h"

/* The hex digests of every asset a job's spec.json names, sorted, a
 * malloc'd array of malloc'd strings (lbd_store_refs_free). -1 when the
 * set could not be built completely: then nothing may be removed. */
int lbd_store_refs(const lbd_store *s, char ***refs, size_t *n);
void lbd_store_refs_free(char **refs, size_t n);

#endif
