/* k-means of the guidance on (normal, surface position) features, for maps
 * that come with a position pass: clusters that stick to the surface. The
 * start is fixed on the surface, not on the screen: space is cut into
 * cubes fitted to frame 0 (k of them hold its visible surface), and each
 * cube the visible surface passes through starts one cluster at the mean
 * features of its pixels; every pixel then joins the nearest of the
 * centres in the 27 cubes around its own, once (a window, as SLIC's:
 * the exact nearest centres cost 2.5x as much at 1024^2, the normals
 * outweighing a cube's side, and changed the orbit's flicker by 0.03). Each cluster also gets its texture
 * origin (its cube's centre) and the tangent axes of its texture
 * coordinates (frame 0's for the cubes frame 0 shows). The cubes fitted to
 * frame 0 and their axes are kmeans_grid.c, the SIMD kernel of the
 * assignment kmeans_surface_argmin.c. */
#include "kmeans.h"
#include "kmeans_grid.h"
#include "kmeans_test.h"
#include "simd.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "spec.h"

#define KS_MAX_CELLS (1u << 22)	/* grid cells of a frame at most */

typedef struct ks {
	uint32_t n;		/* foreground pixels */
	float *f[6];		/* features per foreground pixel (fg order) */
	int k;
	float *c[6];		/* centres */
	double *sum;		/* 6k */
	uint32_t *cnt;
	int32_t *lab;		/* per foreground pixel */
	/* the grid over this frame's positions, in cubes of side `side`
	 * (feature units) from integer cube `o` */
	float side;
	int64_t o[3];
	int64_t dim[3];
	uint32_t *cstart;	/* centres bucketed by cube (into `order`) */
	float *home;		/* each centre's cube's centre, in position
				 * units (the texture origin of its patch) */
	uint64_t *hkey;		/* and that cube's key (ks_key) */
	/* the steps' state (lb_cluster_surface) */
	float scale;		/* feature units per position unit */
	float lo[3], hi[3];	/* the box of the position features */
	size_t ncells;		/* cubes of the grid, + 1 for outside */
	uint32_t *cube;		/* each pixel's cube */
	uint32_t *start;	/* pixels per cube, then offsets into porder */
	uint32_t *porder;	/* the pixels by cube */
	float *fc[6];		/* their features in that order (n + a chunk
				 * of padding, zeroed, each): a cube's pixels
				 * contiguous for the start and the kernel */
	int32_t *remap;		/* cube -> its centre, -1 none */
	uint32_t *order, *fill;	/* ks_iterate's scratch */
	int *cand;
	float *cf[6];		/* the candidates' features (k each) */
	int path;		/* the assignment kernel's (LB_KS_*) */
} ks;

static void
ks_free(ks *m)
{
	for (int d = 0; d < 6; d++) {
		free(m->f[d]);
		free(m->c[d]);
		free(m->cf[d]);
		free(m->fc[d]);
	}
	free(m->sum);
	free(m->cnt);
	free(m->lab);
	free(m->cstart);
	free(m->home);
	free(m->hkey);
	free(m->order);
	free(m->fill);
	free(m->cand);
	free(m->porder);
	free(m->cube);
	free(m->start);
	free(m->remap);
}

/* Index of the cube of point (x, y, z) in the grid, or -1 outside it. */
static inline int64_t
ks_cell(const ks *m, float x, float y, float z)
{
	int64_t a = ks_cube(x, m->side) - m->o[0];
	int64_t b = ks_cube(y, m->side) - m->o[1];
	int64_t c = ks_cube(z, m->side) - m->o[2];

	if (a < 0 || b < 0 || c < 0 || a >= m->dim[0] || b >= m->dim[1] || c >= m->dim[2])
		return -1;
	return (c * m->dim[1] + b) * m->dim[0] + a;
}

/* Sort the n candidates ascending (a few dozen: insertion), so that the
 * kernel's first nearest is the lowest index among the nearest. */
static void
ks_sort_cand(int *cand, int n)
{
	for (int i = 1; i < n; i++) {
		int v = cand[i], j = i;

		for (; j > 0 && cand[j - 1] > v; j--)
			cand[j] = cand[j - 1];
		cand[j] = v;
	}
}

/* Join the pixels of cube `cell` (porder[pstart[cell]..]) to their
 * nearest centre among those of the 27 cubes around it (`cand`: scratch
 * for k), or among all when those hold none (lowest index on ties): the
 * candidates' features copied out (m->cf), the pixels' read where they
 * are (m->fc) a chunk at a time. */
static void
ks_assign_cube(ks *m, size_t cell, const uint32_t *order,
	       const uint32_t *pstart, const uint32_t *porder, int *cand)
{
	int64_t a = (int64_t)cell % m->dim[0];
	int64_t b = (int64_t)cell / m->dim[0] % m->dim[1];
	int64_t c = (int64_t)cell / m->dim[0] / m->dim[1];
	uint32_t lanes = lb_ks_argmin_lanes(m->path);
	int32_t bj[LB_KS_CHUNK];
	int nc = 0;

	for (int64_t z = c - 1; z <= c + 1; z++)
		for (int64_t y = b - 1; y <= b + 1; y++)
			for (int64_t x = a - 1; x <= a + 1; x++) {
				int64_t i;

				if (x < 0 || y < 0 || z < 0 || x >= m->dim[0] ||
				    y >= m->dim[1] || z >= m->dim[2])
					continue;
				i = (z * m->dim[1] + y) * m->dim[0] + x;
				for (uint32_t t = m->cstart[i]; t < m->cstart[i + 1]; t++)
					cand[nc++] = (int)order[t];
			}
	if (nc == 0)
		for (int j = 0; j < m->k; j++)
			cand[nc++] = j;
	else
		ks_sort_cand(cand, nc);
	for (int q = 0; q < nc; q++)
		for (int d = 0; d < 6; d++)
			m->cf[d][q] = m->c[d][cand[q]];
	for (uint32_t t0 = pstart[cell]; t0 < pstart[cell + 1]; t0 += LB_KS_CHUNK) {
		uint32_t nb = pstart[cell + 1] - t0 < LB_KS_CHUNK ?
			      pstart[cell + 1] - t0 : LB_KS_CHUNK;
		uint32_t np = (nb + lanes - 1) / lanes * lanes;
		const float *pf[6];

		/* the lanes past nb read the next pixels or the padding:
		 * their results are dropped */
		for (int d = 0; d < 6; d++)
			pf[d] = m->fc[d] + t0;
		lb_ks_argmin((const float *const *)m->cf, nc, pf, np, bj, m->path);
		for (uint32_t i = 0; i < nb; i++)
			m->lab[porder[t0 + i]] = bj[i] < 0 ? -1 : cand[bj[i]];
	}
}

/* Join every foreground pixel to its nearest centre among the cubes
 * around its own (the pixels grouped by cube: pstart, porder), then, when
 * `update` (the result reads the labels only, not the centres: the last
 * iteration skips it), move the centres to their means (one Lloyd
 * iteration); `order`, `fill` and `cand` are scratch (k, k + ncells + 1
 * and k). */
static void
ks_iterate(ks *m, uint32_t *order, uint32_t *fill, size_t ncells,
	   const uint32_t *pstart, const uint32_t *porder, int *cand, int update)
{
	/* the centres by cube: a counting sort into cstart and order */
	memset(m->cstart, 0, sizeof(uint32_t) * (ncells + 1));
	for (int c = 0; c < m->k; c++) {
		int64_t i = ks_cell(m, m->c[3][c], m->c[4][c], m->c[5][c]);

		fill[c] = (uint32_t)(i < 0 ? (int64_t)ncells - 1 : i);
		m->cstart[fill[c] + 1]++;
	}
	for (size_t i = 0; i < ncells; i++)
		m->cstart[i + 1] += m->cstart[i];
	{
		uint32_t *at = fill + m->k;	/* ncells cursors */

		memcpy(at, m->cstart, sizeof(uint32_t) * ncells);
		for (int c = 0; c < m->k; c++)
			order[at[fill[c]]++] = (uint32_t)c;
	}
	for (size_t i = 0; i + 1 < ncells; i++)
		if (pstart[i] < pstart[i + 1])
			ks_assign_cube(m, i, order, pstart, porder, cand);
	if (!update)
		return;
	memset(m->sum, 0, sizeof(double) * 6 * (size_t)m->k);
	memset(m->cnt, 0, sizeof(uint32_t) * (size_t)m->k);
	for (uint32_t o = 0; o < m->n; o++) {
		double *s = m->sum + (size_t)m->lab[o] * 6;

		for (int d = 0; d < 6; d++)
			s[d] += m->f[d][o];
		m->cnt[m->lab[o]]++;
	}
	for (int c = 0; c < m->k; c++)
		if (m->cnt[c] > 0)
			for (int d = 0; d < 6; d++)
				m->c[d][c] = (float)(m->sum[(size_t)c * 6 + d] / m->cnt[c]);
}

/* Step 1: the features of every foreground pixel, (n + 1)/2 and the
 * position in units of frame 0's box weighted as the image position is
 * (wp across the figure), and their box. 0, or -1 out of memory. */
static int
ks_features(ks *m, const lb_guide *g, const float *nrm,
	    const lb_surface_grid *grid, double wp)
{
	for (int d = 0; d < 3; d++) {
		m->lo[d] = FLT_MAX;
		m->hi[d] = -FLT_MAX;
	}
	m->scale = (float)wp / grid->unit;
	m->n = g->nfg;
	for (int d = 0; d < 6; d++)
		if ((m->f[d] = malloc(sizeof(float) * m->n)) == NULL)
			return -1;
	m->lab = malloc(sizeof(int32_t) * m->n);
	if (m->lab == NULL)
		return -1;
	for (uint32_t j = 0; j < m->n; j++) {
		uint32_t p = g->fg[j];
		const float *v = nrm + (size_t)p * 3;
		float q[3];

		for (int d = 0; d < 3; d++)
			q[d] = (g->pos[(size_t)p * 3 + d] - grid->lo[d]) * m->scale;
		for (int d = 0; d < 3; d++) {
			m->f[d][j] = (v[d] + 1.0f) * 0.5f;
			m->f[d + 3][j] = isfinite(q[d]) ? q[d] : 0.0f;
			/* not fminf, fmaxf: calls into libm, and the
			 * features are finite */
			m->lo[d] = m->f[d + 3][j] < m->lo[d] ? m->f[d + 3][j] : m->lo[d];
			m->hi[d] = m->f[d + 3][j] > m->hi[d] ? m->f[d + 3][j] : m->hi[d];
		}
	}
	return 0;
}

/* Step 2: the job's cubes (frame 0's), in feature units, over this
 * frame's box: m->side, o, dim and ncells (+ 1, a last bucket for
 * centres outside the grid). 0, or -1 with `err` when the positions
 * spread over too many cubes. */
static int
ks_cells(ks *m, const lb_surface_grid *grid, double wp, lb_error *err)
{
	size_t ncells = 1;

	m->side = (float)wp * grid->side;
	if (m->side <= 0.0f)	/* wp = 0: position plays no part */
		m->side = FLT_MAX;
	for (int d = 0; d < 3; d++) {
		m->o[d] = m->side < FLT_MAX ? ks_cube(m->lo[d], m->side) : 0;
		m->dim[d] = m->side < FLT_MAX ? ks_cube(m->hi[d], m->side) - m->o[d] + 1 : 1;
		if (m->dim[d] < 1 || m->dim[d] > (int64_t)KS_MAX_CELLS)
			m->dim[d] = 1;
		ncells *= (size_t)m->dim[d];
		if (ncells > KS_MAX_CELLS)
			return lb_error_set_id(err, LB_EINVAL, LB_FIELD_ID(position),
					       "the positions spread over more than %u cubes of the clustering (frame 0's box does not fit this frame)",
					       KS_MAX_CELLS);
	}
	m->ncells = ncells + 1;
	return 0;
}

/* The cube of each of the n points (x, y, z): ks_cell's, 0 outside the
 * grid. Cloned for AVX2, whose floorf is an instruction rather than a
 * call into libm (the same value: floor is exact). */
LB_SIMD_CLONES static void
ks_bin_cubes(const float *x, const float *y, const float *z, uint32_t n,
	     float side, const int64_t o[3], const int64_t dim[3], uint32_t *cube)
{
	for (uint32_t j = 0; j < n; j++) {
		int64_t a = ks_cube(x[j], side) - o[0];
		int64_t b = ks_cube(y[j], side) - o[1];
		int64_t c = ks_cube(z[j], side) - o[2];
		int out = a < 0 || b < 0 || c < 0 || a >= dim[0] || b >= dim[1] ||
			  c >= dim[2];

		cube[j] = out ? 0u : (uint32_t)((c * dim[1] + b) * dim[0] + a);
	}
}

/* Step 3: each pixel's cube (m->cube) and the pixels per cube
 * (m->start[i + 1]). 0, or -1 out of memory. */
static int
ks_bin_pixels(ks *m)
{
	m->cube = malloc(sizeof(uint32_t) * m->n);
	m->start = calloc(m->ncells + 1, sizeof(uint32_t));
	if (m->cube == NULL || m->start == NULL)
		return -1;
	if (m->side < FLT_MAX)
		ks_bin_cubes(m->f[3], m->f[4], m->f[5], m->n, m->side, m->o, m->dim,
			     m->cube);
	else
		memset(m->cube, 0, sizeof(uint32_t) * m->n);
	for (uint32_t j = 0; j < m->n; j++)
		m->start[m->cube[j] + 1]++;
	return 0;
}

/* The centres' buffers for m->k of them, and the cube remap. 0, or -1 out
 * of memory. */
static int
ks_alloc_centres(ks *m)
{
	int nc = m->k;

	for (int d = 0; d < 6; d++)
		if ((m->c[d] = calloc((size_t)nc, sizeof(float))) == NULL)
			return -1;
	m->sum = calloc((size_t)nc * 6, sizeof(double));
	m->cnt = calloc((size_t)nc, sizeof(uint32_t));
	m->remap = malloc(sizeof(int32_t) * m->ncells);
	if (m->sum == NULL || m->cnt == NULL || m->remap == NULL)
		return -1;
	m->home = malloc(sizeof(float) * 3 * (size_t)m->k);
	m->hkey = malloc(sizeof(uint64_t) * (size_t)m->k);
	if (m->home == NULL || m->hkey == NULL)
		return -1;
	return 0;
}

/* Centre c's home: cube i, by its key and its centre in position units. */
static void
ks_home(ks *m, int c, size_t i, const lb_surface_grid *grid)
{
	int64_t x = (int64_t)i % m->dim[0];
	int64_t y = (int64_t)i / m->dim[0] % m->dim[1];
	int64_t z = (int64_t)i / m->dim[0] / m->dim[1];
	int64_t cc[3] = { x, y, z };

	m->hkey[c] = ks_key(x + m->o[0], y + m->o[1], z + m->o[2]);
	for (int d = 0; d < 3; d++)
		m->home[c * 3 + d] = m->side < FLT_MAX ?
			((float)(cc[d] + m->o[d]) + 0.5f) * m->side / m->scale + grid->lo[d] :
			grid->lo[d];
}

/* Pixels of cube i (m->start holds the offsets into porder). */
static inline uint32_t
ks_npx(const ks *m, size_t i)
{
	return m->start[i + 1] - m->start[i];
}

/* Number the cubes holding at least minpx pixels (m->remap, -1 for the
 * others, all 0 when none does) and set each one's home: its centre, in
 * position units, and its key. */
static void
ks_homes(ks *m, uint32_t minpx, const lb_surface_grid *grid)
{
	int nc = 0;
	size_t fullest = 0;

	for (size_t i = 0; i < m->ncells; i++) {
		m->remap[i] = ks_npx(m, i) >= minpx ? nc++ : -1;
		if (ks_npx(m, i) > ks_npx(m, fullest))
			fullest = i;
		if (m->remap[i] >= 0)
			ks_home(m, m->remap[i], i, grid);
	}
	/* no cube holds enough pixels: one centre for all of them, at home
	 * in the fullest cube (the first of those, deterministically) */
	if (nc == 0) {
		for (size_t i = 0; i < m->ncells; i++)
			m->remap[i] = 0;
		if (m->ncells > 0) {
			ks_home(m, 0, fullest, grid);
		} else {
			m->hkey[0] = 0;
			for (int d = 0; d < 3; d++)
				m->home[d] = grid->lo[d];
		}
	}
}

/* Step 5, the start: one centre per cube the surface passes through, at
 * the mean features of its pixels; cubes with very few pixels (grazing
 * the surface) start none, and their pixels join a neighbour. 0, or -1
 * out of memory. */
static int
ks_start(ks *m, int k, const lb_surface_grid *grid)
{
	uint32_t minpx = m->n / (20u * (uint32_t)k);
	int nc = 0;

	if (minpx < 3)
		minpx = 3;
	for (size_t i = 0; i < m->ncells; i++)
		nc += ks_npx(m, i) >= minpx;
	m->k = nc > 0 ? nc : 1;
	if (ks_alloc_centres(m) < 0)
		return -1;
	ks_homes(m, minpx, grid);
	if (nc == 0) {
		/* one centre for all: its sums in the pixels' order */
		for (uint32_t j = 0; j < m->n; j++) {
			for (int d = 0; d < 6; d++)
				m->sum[d] += m->f[d][j];
			m->cnt[0]++;
		}
	} else {
		/* a centre per cube: its pixels are contiguous in fc, in
		 * their own order, so the sums add in the same order */
		for (size_t i = 0; i < m->ncells; i++) {
			int c = m->remap[i];

			if (c < 0)
				continue;
			double a[6] = { 0, 0, 0, 0, 0, 0 };

			/* six sums side by side: each is a chain of
			 * dependent adds */
			for (uint32_t t = m->start[i]; t < m->start[i + 1]; t++)
				for (int d = 0; d < 6; d++)
					a[d] += m->fc[d][t];
			for (int d = 0; d < 6; d++)
				m->sum[(size_t)c * 6 + d] = a[d];
			m->cnt[c] = ks_npx(m, i);
		}
	}
	for (int c = 0; c < m->k; c++)
		for (int d = 0; d < 6; d++)
			m->c[d][c] = m->cnt[c] > 0 ?
				     (float)(m->sum[(size_t)c * 6 + d] / m->cnt[c]) : 0.0f;
	return 0;
}

/* Step 4, the pixels by cube: m->start becomes the offsets into
 * m->porder, and m->fc their features in that order (stable: a cube's
 * pixels in their own order). 0, or -1 out of memory. */
static int
ks_sort_pixels(ks *m)
{
	uint32_t *at = malloc(sizeof(uint32_t) * m->ncells);

	m->porder = malloc(sizeof(uint32_t) * m->n);
	for (int d = 0; d < 6; d++) {
		m->fc[d] = malloc(sizeof(float) * ((size_t)m->n + LB_KS_CHUNK));
		if (m->fc[d] == NULL) {
			free(at);
			return -1;
		}
		memset(m->fc[d] + m->n, 0, sizeof(float) * LB_KS_CHUNK);
	}
	if (at == NULL || m->porder == NULL) {
		free(at);
		return -1;
	}
	for (size_t i = 0; i < m->ncells; i++)
		m->start[i + 1] += m->start[i];
	memcpy(at, m->start, sizeof(uint32_t) * m->ncells);
	for (uint32_t j = 0; j < m->n; j++) {
		uint32_t t = at[m->cube[j]]++;

		m->porder[t] = j;
		for (int d = 0; d < 6; d++)
			m->fc[d][t] = m->f[d][j];
	}
	free(at);
	return 0;
}

/* Step 6's scratch (ks_iterate's). 0, or -1 out of memory. */
static int
ks_alloc_iterate(ks *m)
{
	m->cstart = calloc(m->ncells + 1, sizeof(uint32_t));
	m->order = malloc(sizeof(uint32_t) * (size_t)m->k);
	m->fill = malloc(sizeof(uint32_t) * ((size_t)m->k + m->ncells + 1));
	m->cand = malloc(sizeof(int) * (size_t)m->k);
	if (m->cstart == NULL || m->order == NULL || m->fill == NULL ||
	    m->cand == NULL)
		return -1;
	for (int d = 0; d < 6; d++)
		if ((m->cf[d] = malloc(sizeof(float) * (size_t)m->k)) == NULL)
			return -1;
	return 0;
}

/* Per cluster (14 sums each, into acc): the normals, the image position
 * (pixel centres), the position from grid->lo and its second moments;
 * m->cnt its members. */
static void
ks_accumulate(ks *m, const lb_guide *g, const float *nrm,
	      const lb_surface_grid *grid, double *acc)
{
	uint32_t y = 0, w = (uint32_t)g->w;

	memset(m->cnt, 0, sizeof(uint32_t) * (size_t)m->k);
	for (uint32_t j = 0; j < m->n; j++) {
		uint32_t p = g->fg[j];
		const float *v = nrm + (size_t)p * 3;
		const float *q = g->pos + (size_t)p * 3;
		double *a = acc + (size_t)m->lab[j] * 14, r[3];

		a[0] += v[0];
		a[1] += v[1];
		a[2] += v[2];
		/* fg is in raster order: walk the rows, no division */
		while (p >= (y + 1) * w)
			y++;
		a[3] += (double)(p - y * w) + 0.5;
		a[4] += (double)y + 0.5;
		for (int d = 0; d < 3; d++) {
			r[d] = (double)q[d] - grid->lo[d];
			a[5 + d] += r[d];
		}
		a[8] += r[0] * r[0];
		a[9] += r[1] * r[1];
		a[10] += r[2] * r[2];
		a[11] += r[0] * r[1];
		a[12] += r[0] * r[2];
		a[13] += r[1] * r[2];
		m->cnt[m->lab[j]]++;
	}
}

/* Cluster c (its sums `a`) as the result's cluster r: its count, texture
 * origin and axes, mean normal and image position. */
static void
ks_cluster_out(const ks *m, const lb_surface_grid *grid, const double *a,
	       int c, int r, lb_clustering *out)
{
	double mu[3], C[9];

	out->count[r] = m->cnt[c];
	for (int d = 0; d < 3; d++) {
		mu[d] = a[5 + d] / m->cnt[c];
		/* the texture origin: the cube's centre, which
		 * stays put, not the members' mean, which moves
		 * as the view changes which of them are seen
		 * (on the orbit: 15.9 against 17.5) */
		out->pc[r * 3 + d] = m->home[c * 3 + d];
	}
	C[0] = a[8] / m->cnt[c] - mu[0] * mu[0];
	C[4] = a[9] / m->cnt[c] - mu[1] * mu[1];
	C[8] = a[10] / m->cnt[c] - mu[2] * mu[2];
	C[1] = C[3] = a[11] / m->cnt[c] - mu[0] * mu[1];
	C[2] = C[6] = a[12] / m->cnt[c] - mu[0] * mu[2];
	C[5] = C[7] = a[13] / m->cnt[c] - mu[1] * mu[2];
	/* frame 0's axes of the cluster's cube, when it
	 * shows the cube; else this frame's */
	{
		const float *ax = lb_ks_axes_of(grid, m->hkey[c]);

		if (ax != NULL)
			memcpy(out->tb + (size_t)r * 6, ax, sizeof(float) * 6);
		else
			lb_ks_tangents(C, out->tb + (size_t)r * 6);
	}
	for (int d = 0; d < 3; d++)
		out->nc[r * 3 + d] = (float)(a[d] / m->cnt[c]);
	out->qc[r * 2] = (float)(a[3] / m->cnt[c]);
	out->qc[r * 2 + 1] = (float)(a[4] / m->cnt[c]);
}

/* Step 7, the result, in the transfer's units, empty clusters dropped:
 * NULL out of memory. */
static lb_clustering *
ks_result(ks *m, const lb_guide *g, const float *nrm,
	  const lb_surface_grid *grid, int iterations)
{
	size_t npx = (size_t)g->w * g->h;
	lb_clustering *out = calloc(1, sizeof *out);
	double *acc = NULL;
	int32_t *re = NULL;
	int kk = 0;

	if (out == NULL)
		return NULL;
	out->w = g->w;
	out->h = g->h;
	out->labels = malloc(sizeof(int32_t) * npx);
	if (out->labels == NULL)
		goto nomem;
	for (size_t i = 0; i < npx; i++)
		out->labels[i] = -1;
	acc = calloc((size_t)m->k * 14, sizeof(double));
	re = malloc(sizeof(int32_t) * (size_t)m->k);
	if (acc == NULL || re == NULL)
		goto nomem;
	ks_accumulate(m, g, nrm, grid, acc);
	for (int c = 0; c < m->k; c++)
		re[c] = m->cnt[c] > 0 ? kk++ : -1;
	out->k = kk;
	out->nc = malloc(sizeof(float) * 3 * (size_t)kk);
	out->qc = malloc(sizeof(float) * 2 * (size_t)kk);
	out->count = malloc(sizeof(uint32_t) * (size_t)kk);
	out->pc = malloc(sizeof(float) * 3 * (size_t)kk);
	out->tb = malloc(sizeof(float) * 6 * (size_t)kk);
	if (out->nc == NULL || out->qc == NULL || out->count == NULL ||
	    out->pc == NULL || out->tb == NULL)
		goto nomem;
	for (int c = 0; c < m->k; c++)
		if (re[c] >= 0)
			ks_cluster_out(m, grid, acc + (size_t)c * 14, c, re[c], out);
	for (uint32_t j = 0; j < m->n; j++)
		out->labels[g->fg[j]] = re[m->lab[j]];
	out->iterations = iterations;
	free(acc);
	free(re);
	return out;
nomem:
	free(acc);
	free(re);
	lb_clustering_free(out);
	return NULL;
}

/* This thread's CPU seconds, for opts->stage_cpu. */
static double
ks_cpu(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
	return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

/* Add the CPU time since *t to opts->stage_cpu[i] (when asked) and
 * restart *t. */
static void
ks_stage(const lb_kmeans_opts *opts, int i, double *t)
{
	double now;

	if (opts == NULL || opts->stage_cpu == NULL)
		return;
	now = ks_cpu();
	opts->stage_cpu[i] += now - *t;
	*t = now;
}

lb_clustering *
lb_cluster_surface(const lb_guide *g, const float *nrm,
		   const lb_surface_grid *grid, int k, double wp,
		   const lb_kmeans_opts *opts, lb_error *err)
{
	ks m;
	lb_clustering *out = NULL;
	int full_iters = opts && opts->exact ? (opts->max_iter > 0 ? opts->max_iter : 200) : 1;
	double t = opts && opts->stage_cpu ? ks_cpu() : 0.0;

	memset(&m, 0, sizeof m);
	m.path = opts && opts->scalar ? LB_KS_SCALAR :
		 opts && opts->sse2_only ? LB_KS_SSE2 : lb_ks_argmin_best();
	if (opts && opts->sse2_only && lb_ks_argmin_best() == LB_KS_SCALAR)
		m.path = LB_KS_SCALAR;
	if (g->nfg == 0 || g->pos == NULL) {
		lb_error_set_id(err, LB_EINVAL, g->nfg == 0 ?
				LB_FIELD_ID(normals) : LB_FIELD_ID(position), "%s",
				g->nfg == 0 ? "the normal map has no foreground pixel" :
				"the map has no position pass");
		return NULL;
	}
	if (k < 1) {
		lb_error_set_id(err, LB_EINVAL, LB_FIELD_ID(k), "must be at least 1");
		return NULL;
	}
	if (ks_features(&m, g, nrm, grid, wp) < 0)
		goto nomem;
	ks_stage(opts, 0, &t);
	if (ks_cells(&m, grid, wp, err) < 0)
		goto out;
	if (ks_bin_pixels(&m) < 0 || ks_sort_pixels(&m) < 0 ||
	    ks_start(&m, k, grid) < 0 || ks_alloc_iterate(&m) < 0)
		goto nomem;
	ks_stage(opts, 1, &t);
	/* Step 6: one assignment to the cubes' centres; Lloyd's updates
	 * would follow the pixels' sampling of the surface, which the view
	 * changes, not the surface: on a Blender orbit, 95 % of the surface
	 * points kept their cluster from frame to frame after one
	 * assignment, 90 % after 2 + 1 iterations, 82 % after 8 + 3.
	 * opts->exact: Lloyd to the end (for measuring). */
	for (int i = 0; i < full_iters; i++)
		ks_iterate(&m, m.order, m.fill, m.ncells, m.start, m.porder,
			   m.cand, i + 1 < full_iters);
	ks_stage(opts, 2, &t);
	out = ks_result(&m, g, nrm, grid, full_iters);
	ks_stage(opts, 3, &t);
	if (out != NULL)
		goto out;
nomem:
	lb_error_nomem(err, "surface clustering");
out:
	ks_free(&m);
	return out;
}
