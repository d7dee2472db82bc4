/* What the surface clustering (kmeans_surface.c), its grid
 * (kmeans_grid.c) and its assignment kernel (kmeans_surface_argmin.c)
 * share: cubes and their keys, the tangent axes of a piece of surface,
 * frame 0's axes of a cube, and the nearest of a cube's candidate
 * centres to a chunk of its pixels. Internal to those files. */
#ifndef LB_KMEANS_GRID_H
#define LB_KMEANS_GRID_H

#include <math.h>
#include <stdint.h>

#include "kmeans.h"

/* The integer cube of coordinate v in cubes of side `side`. */
static inline int64_t
ks_cube(float v, float side)
{
	return (int64_t)floorf(v / side);
}

/* A cube's integer coordinates as one key (21 bits each, biased). */
static inline uint64_t
ks_key(int64_t a, int64_t b, int64_t c)
{
	return ((uint64_t)(a + (1 << 20)) & 0x1fffff) << 42 |
	       ((uint64_t)(b + (1 << 20)) & 0x1fffff) << 21 |
	       ((uint64_t)(c + (1 << 20)) & 0x1fffff);
}

/* Tangent axes t1, t2 (into tb[6]) of the plane a cluster's positions
 * spread in (covariance C, row-major): its normal v is the eigenvector of
 * C's least eigenvalue (Jacobi rotations); t1 is the world axis least
 * along v, projected into the plane; t2 = v x t1. */
void lb_ks_tangents(const double C[9], float tb[6]);

/* Frame 0's axes of the cube `key` (6 floats: t1, t2), or NULL when frame
 * 0 does not show it. */
const float *lb_ks_axes_of(const lb_surface_grid *grid, uint64_t key);

/* The assignment kernel: pixels a call takes at most (a multiple of 8,
 * the widest SIMD path's lanes), and its paths. */
#define LB_KS_CHUNK 64
enum { LB_KS_SCALAR, LB_KS_SSE2, LB_KS_AVX2 };

/* The fastest path this build and CPU run. */
int lb_ks_argmin_best(void);

/* Pixels a path takes at a time (np must be a multiple of it). */
uint32_t lb_ks_argmin_lanes(int path);

/* For each of the np <= LB_KS_CHUNK pixels (features pf[d][0..np)) the
 * nearest of the nc >= 1 candidates (features cf, 6 arrays of nc): into bj, its
 * index among them, the first at the least squared distance (so, with
 * the candidates in ascending centre index, the lowest centre on ties),
 * -1 when every distance is FLT_MAX or more. Every path gives the same
 * bits. */
void lb_ks_argmin(const float *const cf[6], int nc, const float *const pf[6],
		  uint32_t np, int32_t *bj, int path);

#endif
