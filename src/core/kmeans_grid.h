/* What the surface clustering (kmeans_surface.c) and its grid
 * (kmeans_grid.c) share: cubes and their keys, the tangent axes of a
 * piece of surface, and frame 0's axes of a cube. Internal to those two
 * files. */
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

#endif
