/* What the k-means driver (kmeans.c), its start (kmeans_start.c) and its
 * search kernels (kmeans_search.c) share: the working state of one
 * clustering call, its layout, and the exact search of a tile's pixels.
 * Internal to those files. */
#ifndef LB_KMEANS_INT_H
#define LB_KMEANS_INT_H

#include <stdint.h>

#include "error.h"
#include "guide.h"

#define KM_DRIFT_RINGS 2	/* cells (tiles or normal cells) a local
				 * drift covers around its own */

/* Working state of one clustering call. Pixels are stored tile by tile
 * (structure of arrays) so a tile's features are contiguous; inside a tile
 * every 16th pixel (raster order) comes first, then the rest of every 4th,
 * then the others (km_slot), so a pass over a coarse sample reads a prefix
 * of each tile rather than a stride through all of it. */
typedef struct km {
	int w, h, k;
	uint32_t n;			/* foreground pixels */
	float *f[5];			/* features, tile order */
	uint32_t *pix;			/* raster index, tile order */
	int32_t *lab;			/* label, tile order */
	int tile, tw, th;		/* tile side in pixels, tiles across/down */
	uint32_t *txof;			/* w: the tile column of each x */
	uint32_t *tstart;		/* tw*th + 1 offsets into tile order */
	float pscale;			/* feature units per pixel: wp / sqrt(WH) */
	float *c[5];			/* centres */
	uint32_t *cstart, *cidx;	/* centres bucketed by tile */
	uint32_t *ccur;			/* per-tile fill cursor */
	float *tdrift, *tmax;		/* per tile: local drift (km_bucket),
					 * scratch */
	uint64_t *cmask;		/* scratch candidate set, k bits */
	int32_t *cand;			/* scratch candidate list (k) */
	float *cf[5];			/* candidates' features */
	double *sum;			/* 5k accumulators */
	uint32_t *cnt;
	float *ub, *lb;			/* per pixel bounds (distances) */
	uint32_t *todo;			/* scratch: a tile's pixels to search */
	float *drift, maxdrift;		/* centre moves of the last update */
	uint32_t sum_step;		/* sample the sums are for, 0: none */
	uint32_t bound_step;		/* sample the bounds are for, 0: none */
	int avx2;			/* the CPU has AVX2: search with it */
	/* wp = 0: the centres bucketed by a grid over normal space instead
	 * of by tile (kmeans_index.c); ng 0: no grid */
	int ng;				/* cells per axis of [0, 1]^3 */
	float ginv;			/* cells per feature unit (ng) */
	uint32_t *gstart;		/* ng^3 + 1 offsets into cidx */
	uint32_t *gcur;			/* per-cell fill cursor */
	float *gc[3];			/* centres' normal features, in cidx
					 * order */
	float *gdrift, *gtmp;		/* per cell: drift, filtered; scratch */
	float *tbox;			/* per tile: its pixels' normal
					 * features' box, lo[3] then hi[3] */
	float *tcap;			/* per tile: km_cap */
	uint64_t *gkey;			/* scratch, a tile's pixels at most:
					 * a search's (cell, rank) keys, */
	uint32_t *pkey;			/* per pixel: its cell's Morton code */
	uint32_t *tord;			/* per tile: its ranks by pkey */
	uint32_t *gpos;			/* scratch, a tile's pixels: 0 */
	int32_t *glab;			/* its labels, */
	float *gub, *glb;		/* its bounds */
} km;

/* Pixels of a tile of `cnt` in the sample of every `step`-th one (step 1,
 * 4 or 16): the ranks 0 mod step, laid out first by km_slot. */
static inline uint32_t
km_prefix(uint32_t cnt, uint32_t step)
{
	return (cnt + step - 1) / step;
}

/* Walking the foreground list (raster order) without a division per
 * pixel: the row of pixel p, given the walk's row so far (start at 0). */
static inline uint32_t
km_row(uint32_t p, uint32_t w, uint32_t *y)
{
	while (p >= (*y + 1) * w)
		(*y)++;
	return *y;
}

/* Slot of the tile's r-th pixel (raster order) among its `cnt`: the pixels
 * of rank 0 mod 16 first, then the other ranks 0 mod 4, then the rest, each
 * group in raster order. So the samples of the coarse levels (every 16th,
 * every 4th pixel of a tile) are prefixes of the tile, and a coarse pass
 * reads only their cache lines. */
static inline uint32_t
km_slot(uint32_t r, uint32_t cnt)
{
	if (r % 16 == 0)
		return r / 16;
	if (r % 4 == 0)
		return km_prefix(cnt, 16) + r / 4 - r / 16 - 1;
	return km_prefix(cnt, 4) + r - (r + 3) / 4;
}

/* The buffers of a call for guide g and k centres (m zeroed first): 0, or
 * -1 with `err` (out of memory); lb_km_free releases them (m's own
 * struct is the caller's). */
int lb_km_alloc(km *m, const lb_guide *g, int k, lb_error *err);
void lb_km_free(km *m);

/* Lay the foreground out tile by tile (counting sort, samples first inside
 * a tile as km_slot says) and compute the features: ((n + 1)/2, wp p /
 * sqrt(W H)). */
void lb_km_features(km *m, const lb_guide *g, const float *nrm, double wp);

/* The start: m->k centres (fewer on a tiny foreground, m->k lowered) at
 * the mean features around seeds fixed in image space; 0, or -1 with
 * `err`. */
int lb_km_seed(km *m, const lb_guide *g, const float *nrm, lb_error *err);

/* Search the m->todo[0..ntodo) pixels of tile (tx, ty) for their nearest
 * centre, exactly: a centre whose position alone is farther from the tile
 * than `ub` (the largest squared distance of one of them to its current
 * centre) cannot win. Sets their bounds and labels (and the running sums
 * when they are for `step`); returns the number of labels that changed.
 * Uses AVX2 when m->avx2 is set, SSE2 (or scalar code) otherwise: the same
 * bits. */
uint64_t lb_km_search(km *m, int tx, int ty, uint32_t ntodo, float ub,
		      uint32_t step);

/* The grid over normal space for wp = 0 (m->pscale 0; features laid out):
 * its buffers and every tile's box. 0, or -1 when out of memory (the
 * caller says so); lb_km_free releases it. */
int lb_km_index_init(km *m);

/* Bucket the centres by grid cell (stable: ascending index within a
 * cell) and set every tile's local drift (m->tdrift: the largest drift of
 * the centres bucketed within KM_DRIFT_RINGS cells of the tile's box) and
 * m->tcap (every other centre lies farther than it from the box). */
void lb_km_index_bucket(km *m);

/* A centre near pixel o in normal space (the nearest of those in the
 * first ring of cells around its own that holds one and the ring after:
 * not always the nearest): a start whose distance bounds a search. */
int lb_km_index_near(const km *m, uint32_t o);

/* List in m->cand, in ascending index, every centre whose squared
 * distance to the box lo..hi (normal features) may be at most u: a
 * superset of those whose distance to a pixel in the box, as the search
 * computes it, is. Returns their number. */
int lb_km_index_mark(km *m, const float lo[3], const float hi[3], float u);

/* 1 when this build has the AVX2 search and the CPU runs it, else 0. */
int lb_km_search_avx2(void);

#endif
