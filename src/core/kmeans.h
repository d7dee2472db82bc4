/* k-means clustering of the guidance for the detail transfer (the paper's
 * eq. 5) and of normals alone for posterization. */
#ifndef LB_KMEANS_H
#define LB_KMEANS_H

#include <stdint.h>

#include "cancel.h"
#include "error.h"
#include "guide.h"

/* The result of clustering a guide. Cluster c's transfer centre is nc (the
 * mean of its members' unit normals, not renormalised, so that L(nc) is the
 * mean of L over the members) and qc (the mean member position, pixel
 * centres at x + .5). Every cluster has at least one member. */
typedef struct lb_clustering {
	int w, h, k;
	int32_t *labels;	/* w*h, cluster index, -1 on the background */
	float *nc;		/* 3k */
	float *qc;		/* 2k */
	uint32_t *count;	/* k */
	int iterations;		/* Lloyd iterations run */
	/* lb_cluster_surface only (NULL otherwise): each cluster's texture
	 * origin (3k: the centre of the cube it started from, a point fixed
	 * in space) and the tangent axes of its patch's texture
	 * coordinates (6k: t1 then t2, unit, orthogonal, in the plane its
	 * positions spread in, frame 0's when frame 0 shows the cube; t1 is
	 * the world axis least along the plane's normal, projected into it,
	 * so that the axes keep their direction from frame to frame) */
	float *pc;
	float *tb;
} lb_clustering;

/* Tuning of the clustering, for the tests only: its fields are in
 * kmeans_test.h. Programs pass NULL, the defaults. */
typedef struct lb_kmeans_opts lb_kmeans_opts;

/* Cluster the foreground of guide `g` with per-pixel normals `n` (3 floats
 * per pixel, the guidance) on features ((n + 1)/2, wp p / sqrt(W H)).
 * k is clamped to the number of foreground pixels. The start is
 * deterministic: seeds fixed in image space (the first k points of the
 * Halton (2, 3) sequence on the foreground), each centre the mean features
 * of the foreground around its seed. So the clustering of R n is the
 * rotation of the clustering of n, and consecutive frames of a sequence
 * start alike: a pixel joining or leaving the foreground moves at most one
 * seed. The result depends on nothing else: no seed, no
 * thread count. NULL with `err` on failure (no foreground, no memory);
 * free with lb_clustering_free. Cost: O(iterations x pixels x nearby
 * centres). `stop` (NULL: none) is polled between iterations: a stop
 * fails the call with LB_ECANCELED. `opts`: NULL, or the tests' knobs
 * (kmeans_test.h). */
lb_clustering *lb_cluster(const lb_guide *g, const float *n, int k, double wp,
			  const lb_cancel *stop, const lb_kmeans_opts *opts,
			  lb_error *err);

/* The cubes a job's surface clustering starts from, fixed by frame 0:
 * positions are measured from `lo` in units of `unit` (the largest side
 * of frame 0's box), and space is cut into cubes of side `side` in those
 * units, chosen so that k of them hold frame 0's visible surface. */
typedef struct lb_surface_grid {
	float lo[3];
	float unit;
	float side;
	float ppu;	/* frame 0's pixels per position unit (the median
			 * distance between neighbouring pixels' positions,
			 * inverted): scales a patch's texture coordinates */
	uint32_t naxes;	/* cubes frame 0 shows, with their tangent axes: */
	uint64_t *key;	/* cube keys, ascending */
	float *axes;	/* 6 per key (t1, t2) */
} lb_surface_grid;

/* Fit the grid to map0 (g0->pos set) for k clusters; 0, or -1 with `err`
 * (out of memory). Release it with lb_surface_grid_release. */
int lb_surface_grid_fit(const lb_guide *g0, int k, lb_surface_grid *grid,
			lb_error *err);
void lb_surface_grid_release(lb_surface_grid *grid);

/* lb_cluster for a map with a position pass (g->pos): features
 * ((n + 1)/2, wp (P - grid.lo) / grid.unit), P the surface position, so
 * that clusters stick to the surface rather than to the screen. The start
 * is fixed in space: one cluster per cube of the grid that the visible
 * surface passes through, at the mean features of its pixels (cubes
 * holding under 1/20 of a cluster's share of the pixels start none). So k
 * is a target: the number of clusters follows the surface in view. Every
 * pixel then joins the nearest of the centres in the 27 cubes around its
 * own (all of them when those hold none), once, without Lloyd's updates,
 * which follow the pixels' sampling of the surface (that the view
 * changes) rather than the surface; the tests' opts->exact
 * (kmeans_test.h; programs pass NULL) runs opts->max_iter (default 200)
 * Lloyd iterations instead, for measuring. nc and qc are as
 * lb_cluster's (mean normal, mean image position); pc (the cube's
 * centre) and tb (frame 0's axes of the cube when grid holds them, else
 * this frame's) are set. NULL with `err`. */
lb_clustering *lb_cluster_surface(const lb_guide *g, const float *n,
				  const lb_surface_grid *grid, int k, double wp,
				  const lb_kmeans_opts *opts, lb_error *err);

void lb_clustering_free(lb_clustering *c);

/* Sum over the foreground of the squared feature distance of every pixel to
 * the mean features of its own cluster in `c` (the k-means objective; not
 * computed by lb_cluster, it costs a pass over the foreground). */
double lb_clustering_inertia(const lb_guide *g, const float *n, double wp,
			     const lb_clustering *c);

/* k-means of the unit normals alone (3-D), for posterization: k-means++
 * start from hashes of `seed` (rotation-equivariant: it uses distances
 * only), then Lloyd to convergence. Fills labels (w*h, -1 background) and
 * centres (3K, the normalised means). K is clamped to the foreground size;
 * the number used is returned, or -1 with `err`. */
int lb_kmeans_normals(const lb_guide *g, const float *n, int K, uint64_t seed,
		      int32_t *labels, float *centres, lb_error *err);

/* lb_kmeans_normals that `stop` ends between its iterations (-1 with an
 * LB_ECANCELED err); NULL: never. */
int lb_kmeans_normals_until(const lb_guide *g, const float *n, int K,
			    uint64_t seed, int32_t *labels, float *centres,
			    const lb_cancel *stop, lb_error *err);

#endif
