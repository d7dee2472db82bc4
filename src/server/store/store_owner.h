/* Internal to the store: the owners files' upkeep (store_owner.c), for
 * the garbage collection and the budget's eviction; store.h has what the
 * rest of the daemon uses of them. */
#ifndef LBD_STORE_OWNER_H
#define LBD_STORE_OWNER_H

#include "server/store/store_int.h"

/* Remove the owners file of the asset <hex> (with the asset); remove
 * those whose asset is gone and that are at least min_age_s old,
 * returning how many went. */
void lbd_store_owners_drop(lbd_store *s, const char *hex);
int lbd_store_owners_sweep(lbd_store *s, int min_age_s);

#endif
