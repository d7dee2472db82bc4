/* Live previews for litblitd (POST /api/v1/preview): one frame of a job
 * at a reduced size (core/preview.h), rendered by the previewer's own
 * threads, never by an HTTP thread and never queued behind frames. At
 * most max_previews render at once; one more is refused (the caller
 * answers 429). What a preview prepares (the inputs made smaller, the
 * separated exemplar, the clustered map) is kept in an LRU cache bounded
 * by preview_cache_bytes and shared by every client, so that a change of
 * the lighting, alpha, anchor_grid or the light spots re-renders without
 * reading or preparing anything again. A preparation larger than the
 * whole cache is refused before it starts (LB_ELIMIT naming
 * preview_cache_bytes), and a preview that runs past preview_timeout,
 * preparing included, stops (LB_ECANCELED naming it) and frees its
 * thread. */
#ifndef LBD_PREVIEW_H
#define LBD_PREVIEW_H

#include <stddef.h>
#include <stdint.h>

#include "core/error.h"
#include "core/spec.h"
#include "server/conf.h"
#include "server/sched/pool.h"
#include "server/store/store.h"

typedef struct lbd_previewer lbd_previewer;

/* One preview asked for. The caller fills spec (asset ids as references;
 * the request takes its contents), frame and size, and task.done and
 * task.ctx: done is called from the previewer's thread once the result
 * is in: then png/len
 * (malloc'd, the caller frees) or err are set, with `cached` (the
 * preparation came from the cache) and the seconds it took. The previewer
 * touches the request no more once `done` was called. */
typedef struct lbd_preview_req {
	lb_spec spec;
	int frame, size;
	lbd_pool_task task;	/* done and ctx; no client: no share */
	/* results */
	unsigned char *png;
	size_t len;
	int ok;
	lb_error err;
	int cached;
	double prepare_s, render_s;	/* prepare_s: 0 when cached */
} lbd_preview_req;

/* Start max_previews threads. NULL with err. */
lbd_previewer *lbd_previewer_new(lbd_store *store, const lbd_config *cfg,
				 lb_error *err);

/* Take req (0), or -1 with err: LB_ELIMIT when max_previews are
 * rendering, LB_EIO when stopping. */
int lbd_previewer_submit(lbd_previewer *pv, lbd_preview_req *req,
			 lb_error *err);

/* Refuse new requests and wait until those taken are done (their
 * callbacks called). */
void lbd_previewer_drain(lbd_previewer *pv);

/* Stop the threads and free the cache; after lbd_previewer_drain. NULL
 * is a no-op. */
void lbd_previewer_free(lbd_previewer *pv);

/* For /metrics. */
typedef struct lbd_preview_stats {
	uint64_t rendered, failed, refused;
	uint64_t hits, misses;
	double seconds;			/* the previews' wall time, summed */
	size_t cache_bytes, cache_entries;
	int busy;
} lbd_preview_stats;

void lbd_previewer_stats(lbd_previewer *pv, lbd_preview_stats *out);

#endif
