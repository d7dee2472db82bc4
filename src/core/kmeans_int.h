/* What the k-means driver (kmeans.c) and its search kernels
 * (kmeans_search.c) share: the working state of one clustering call and the
 * exact search of a tile's pixels. Internal to those two files. */
#ifndef LB_KMEANS_INT_H
#define LB_KMEANS_INT_H

#include <stdint.h>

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
} km;

/* Search the m->todo[0..ntodo) pixels of tile (tx, ty) for their nearest
 * centre, exactly: a centre whose position alone is farther from the tile
 * than `ub` (the largest squared distance of one of them to its current
 * centre) cannot win. Sets their bounds and labels (and the running sums
 * when they are for `step`); returns the number of labels that changed.
 * Uses AVX2 when m->avx2 is set, SSE2 (or scalar code) otherwise: the same
 * bits. */
uint64_t lb_km_search(km *m, int tx, int ty, uint32_t ntodo, float ub,
		      uint32_t step);

/* 1 when this build has the AVX2 search and the CPU runs it, else 0. */
int lb_km_search_avx2(void);

#endif
