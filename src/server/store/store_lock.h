/* Internal to the store: the state dir's lock (store_lock.c), which only
 * store.c's open and free use. */
#ifndef LBD_STORE_LOCK_H
#define LBD_STORE_LOCK_H

#include "core/error.h"
#include "server/store/store_int.h"

/* LBD_STORE_LOCK_FILE in the state dir. Take: 0 (s->lock_fd set), or -1
 * with err; *busy is 1 when another process holds it (err names the dir,
 * the file and the pid in it). */
#define LBD_STORE_LOCK_FILE "lock"
int lbd_store_lock_take(lbd_store *s, int *busy, lb_error *err);
void lbd_store_lock_release(lbd_store *s);

#endif
