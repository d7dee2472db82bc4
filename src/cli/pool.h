/* A small pthread pool for the CLI: workers take the next item of a range
 * until it is done or one of them fails. */
#ifndef LB_CLI_POOL_H
#define LB_CLI_POOL_H

#include "core/error.h"

/* Work on one item. Returns 0, or a nonzero status (the CLI passes its exit
 * status) with `err` filled. Called concurrently from several threads with
 * different items; each call gets its own `err`. */
typedef int (*lb_pool_fn)(void *ctx, int item, lb_error *err);

/* Run fn on every item first..last (inclusive) on up to `threads` threads
 * (the calling thread is one of them). Items are handed out in increasing
 * order, one at a time. After the first failure no new item is started; the
 * items already running finish. Returns 0 when every item succeeded,
 * otherwise the first failure's status with its error copied to `err` and
 * the item to *failed (may be NULL). */
int lb_pool_run(int threads, int first, int last, lb_pool_fn fn, void *ctx,
		lb_error *err, int *failed);

/* Called from an item's fn: how many of the `threads` lb_pool_run was
 * given work on no item now (fewer items left than threads: a range of
 * one frame on two threads), for an item that can use them for a while
 * (a map's decode on that many more threads). 0 outside a pool. */
int lb_pool_spare(void);

#endif
