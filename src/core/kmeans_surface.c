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
 * coordinates (frame 0's for the cubes frame 0 shows). */
#include "kmeans.h"
#include "kmeans_test.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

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
} ks;

static void
ks_free(ks *m)
{
	for (int d = 0; d < 6; d++) {
		free(m->f[d]);
		free(m->c[d]);
	}
	free(m->sum);
	free(m->cnt);
	free(m->lab);
	free(m->cstart);
	free(m->home);
	free(m->hkey);
}

static inline int64_t
ks_cube(float v, float side)
{
	return (int64_t)floorf(v / side);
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

static inline float
ks_d2(const ks *m, uint32_t o, int c)
{
	float s = 0.0f;

	for (int d = 0; d < 6; d++) {
		float v = m->f[d][o] - m->c[d][c];

		s += v * v;
	}
	return s;
}

/* Join the pixels of cube `cell` (porder[pstart[cell]..]) to their
 * nearest centre among those of the 27 cubes around it (`cand`: scratch
 * for k), or among all when those hold none (lowest index on ties). */
static void
ks_assign_cube(ks *m, size_t cell, const uint32_t *order,
	       const uint32_t *pstart, const uint32_t *porder, int *cand)
{
	int64_t a = (int64_t)cell % m->dim[0];
	int64_t b = (int64_t)cell / m->dim[0] % m->dim[1];
	int64_t c = (int64_t)cell / m->dim[0] / m->dim[1];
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
	for (uint32_t t = pstart[cell]; t < pstart[cell + 1]; t++) {
		uint32_t o = porder[t];
		float best = FLT_MAX;
		int bi = -1;

		for (int q = 0; q < nc; q++) {
			float d = ks_d2(m, o, cand[q]);

			if (d < best || (d == best && cand[q] < bi)) {
				best = d;
				bi = cand[q];
			}
		}
		m->lab[o] = bi;
	}
}

/* Join every foreground pixel to its nearest centre among the cubes
 * around its own (the pixels grouped by cube: pstart, porder), then move
 * the centres to their means (one Lloyd iteration); `order`, `fill` and
 * `cand` are scratch (k, k + ncells + 1 and k). */
static void
ks_iterate(ks *m, uint32_t *order, uint32_t *fill, size_t ncells,
	   const uint32_t *pstart, const uint32_t *porder, int *cand)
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

/* A cube's integer coordinates as one key (21 bits each, biased). */
static inline uint64_t
ks_key(int64_t a, int64_t b, int64_t c)
{
	return ((uint64_t)(a + (1 << 20)) & 0x1fffff) << 42 |
	       ((uint64_t)(b + (1 << 20)) & 0x1fffff) << 21 |
	       ((uint64_t)(c + (1 << 20)) & 0x1fffff);
}

/* Number of cubes of side `side` (position units) that hold at least
 * `minpx` of the n points (x, y, z interleaved); `tab` is scratch of
 * KS_FIT_SLOTS keys and counts. */
#define KS_FIT_SLOTS (1u << 18)
static uint32_t
ks_occupied(const float *pts, uint32_t n, float side, uint32_t minpx,
	    uint64_t *key, uint32_t *cnt)
{
	uint32_t full = 0, used = 0;

	memset(cnt, 0, sizeof(uint32_t) * KS_FIT_SLOTS);
	for (uint32_t i = 0; i < n; i++) {
		uint64_t kk = ks_key(ks_cube(pts[i * 3], side), ks_cube(pts[i * 3 + 1], side),
				     ks_cube(pts[i * 3 + 2], side));
		uint32_t h = (uint32_t)((kk * 0x9E3779B97F4A7C15ull) >> 46);

		while (cnt[h] != 0 && key[h] != kk)
			h = (h + 1) & (KS_FIT_SLOTS - 1);
		if (cnt[h] == 0) {
			if (++used > KS_FIT_SLOTS / 2)
				return UINT32_MAX;	/* far more than wanted */
			key[h] = kk;
		}
		if (++cnt[h] == minpx)
			full++;
	}
	return full;
}

static int
ks_cmpf(const void *a, const void *b)
{
	float x = *(const float *)a, y = *(const float *)b;

	return (x > y) - (x < y);
}

/* Tangent axes t1, t2 (into tb[6]) of the plane a cluster's positions
 * spread in (covariance C, row-major): its normal v is the eigenvector of
 * C's least eigenvalue (Jacobi rotations); t1 is the world axis least
 * along v, projected into the plane; t2 = v x t1. */
static void
ks_tangents(const double C[9], float tb[6])
{
	double A[9], V[9] = { 1, 0, 0, 0, 1, 0, 0, 0, 1 }, v[3], t[3], len;
	int least = 0, ax = 0;

	memcpy(A, C, sizeof A);
	for (int sweep = 0; sweep < 8; sweep++)
		for (int pq = 0; pq < 3; pq++) {
			int P = pq == 2 ? 1 : 0, Q = pq == 0 ? 1 : 2;
			double apq = A[P * 3 + Q], th, c, s;

			if (fabs(apq) < 1e-300)
				continue;
			th = 0.5 * atan2(2.0 * apq, A[Q * 3 + Q] - A[P * 3 + P]);
			c = cos(th);
			s = sin(th);
			for (int i = 0; i < 3; i++) {	/* A = A J */
				double ip = A[i * 3 + P], iq = A[i * 3 + Q];

				A[i * 3 + P] = c * ip - s * iq;
				A[i * 3 + Q] = s * ip + c * iq;
			}
			for (int i = 0; i < 3; i++) {	/* A = J^T A */
				double pi = A[P * 3 + i], qi = A[Q * 3 + i];

				A[P * 3 + i] = c * pi - s * qi;
				A[Q * 3 + i] = s * pi + c * qi;
			}
			for (int i = 0; i < 3; i++) {	/* V = V J */
				double ip = V[i * 3 + P], iq = V[i * 3 + Q];

				V[i * 3 + P] = c * ip - s * iq;
				V[i * 3 + Q] = s * ip + c * iq;
			}
		}
	for (int i = 1; i < 3; i++)
		least = A[i * 4] < A[least * 4] ? i : least;
	for (int i = 0; i < 3; i++)
		v[i] = V[i * 3 + least];
	for (int i = 1; i < 3; i++)
		ax = fabs(v[i]) < fabs(v[ax]) ? i : ax;
	for (int i = 0; i < 3; i++)
		t[i] = (i == ax ? 1.0 : 0.0) - v[ax] * v[i];
	len = sqrt(t[0] * t[0] + t[1] * t[1] + t[2] * t[2]);
	if (!(len > 1e-12)) {	/* no plane: world axes */
		t[0] = 1.0, t[1] = t[2] = 0.0, len = 1.0;
		v[0] = v[1] = 0.0, v[2] = 1.0;
	}
	for (int i = 0; i < 3; i++)
		tb[i] = (float)(t[i] / len);
	tb[3] = (float)(v[1] * tb[2] - v[2] * tb[1]);
	tb[4] = (float)(v[2] * tb[0] - v[0] * tb[2]);
	tb[5] = (float)(v[0] * tb[1] - v[1] * tb[0]);
}

/* Frame 0's tangent axes of every cube it shows well (enough pixels to
 * start a cluster): the plane of the cube's piece of surface, measured
 * once, so that a patch's texture coordinates do not turn as the view
 * changes which of its points are seen (on the orbit: 13.5 against 15.9
 * with axes measured per frame). */
typedef struct ks_member {
	uint64_t key;
	uint32_t j;
} ks_member;

static int
ks_cmpm(const void *a, const void *b)
{
	const ks_member *x = a, *y = b;

	if (x->key != y->key)
		return (x->key > y->key) - (x->key < y->key);
	return (x->j > y->j) - (x->j < y->j);
}

static int
ks_fit_axes(const lb_guide *g0, int k, lb_surface_grid *grid)
{
	ks_member *mb = malloc(sizeof(ks_member) * g0->nfg);
	uint32_t minpx = g0->nfg / (20u * (uint32_t)(k > 0 ? k : 1)), nk = 0;

	if (mb == NULL)
		return -1;
	minpx = minpx < 3 ? 3 : minpx;
	for (uint32_t j = 0; j < g0->nfg; j++) {
		const float *q = g0->pos + (size_t)g0->fg[j] * 3;
		int64_t c[3];

		for (int d = 0; d < 3; d++) {
			float v = (q[d] - grid->lo[d]) / grid->unit;

			c[d] = isfinite(v) ? ks_cube(v, grid->side) : 0;
		}
		mb[j].key = ks_key(c[0], c[1], c[2]);
		mb[j].j = j;
	}
	qsort(mb, g0->nfg, sizeof *mb, ks_cmpm);
	for (uint32_t a = 0, b; a < g0->nfg; a = b) {
		for (b = a; b < g0->nfg && mb[b].key == mb[a].key; b++)
			;
		nk += b - a >= minpx;
	}
	grid->key = malloc(sizeof(uint64_t) * (nk ? nk : 1));
	grid->axes = malloc(sizeof(float) * 6 * (nk ? nk : 1));
	if (grid->key == NULL || grid->axes == NULL) {
		free(mb);
		return -1;
	}
	for (uint32_t a = 0, b; a < g0->nfg; a = b) {
		double mu[3] = { 0, 0, 0 }, C[9] = { 0 };
		const float *o = g0->pos + (size_t)g0->fg[mb[a].j] * 3;

		for (b = a; b < g0->nfg && mb[b].key == mb[a].key; b++)
			;
		if (b - a < minpx)
			continue;
		/* the covariance, about the cube's first point */
		for (uint32_t i = a; i < b; i++) {
			const float *q = g0->pos + (size_t)g0->fg[mb[i].j] * 3;
			double r[3] = { q[0] - o[0], q[1] - o[1], q[2] - o[2] };

			for (int d = 0; d < 3; d++) {
				mu[d] += r[d];
				for (int e = 0; e < 3; e++)
					C[d * 3 + e] += r[d] * r[e];
			}
		}
		for (int d = 0; d < 3; d++)
			mu[d] /= (double)(b - a);
		for (int d = 0; d < 3; d++)
			for (int e = 0; e < 3; e++)
				C[d * 3 + e] = C[d * 3 + e] / (double)(b - a) - mu[d] * mu[e];
		grid->key[grid->naxes] = mb[a].key;
		ks_tangents(C, grid->axes + (size_t)grid->naxes * 6);
		grid->naxes++;
	}
	free(mb);
	return 0;
}

/* Frame 0's axes of the cube `key`, or NULL when frame 0 does not show it. */
static const float *
ks_axes_of(const lb_surface_grid *grid, uint64_t key)
{
	uint32_t lo = 0, hi = grid->naxes;

	while (lo < hi) {
		uint32_t mid = lo + (hi - lo) / 2;

		if (grid->key[mid] < key)
			lo = mid + 1;
		else
			hi = mid;
	}
	return lo < grid->naxes && grid->key[lo] == key ? grid->axes + (size_t)lo * 6 : NULL;
}

int
lb_surface_grid_fit(const lb_guide *g0, int k, lb_surface_grid *grid,
		    lb_error *err)
{
	float box[6], lo = 1e-3f, hi = 1.0f;
	uint32_t step = g0->nfg > 200000 ? g0->nfg / 100000 : 1, n = 0;
	uint32_t minpx;
	float *pts = NULL;
	uint64_t *key = NULL;
	uint32_t *cnt = NULL;

	memset(grid, 0, sizeof *grid);
	lb_guide_position_box(g0, box);
	grid->unit = 0.0f;
	for (int d = 0; d < 3; d++) {
		grid->lo[d] = box[d];
		grid->unit = fmaxf(grid->unit, box[d + 3] - box[d]);
	}
	if (!(grid->unit > 0.0f) || !isfinite(grid->unit))
		grid->unit = 1.0f;
	/* the guess for a round figure filling its box, kept when the fit
	 * below cannot run */
	grid->side = 1.5f / sqrtf((float)(k > 0 ? k : 1));
	grid->ppu = 0.0f;
	if (g0->nfg == 0)
		return 0;
	pts = malloc(sizeof(float) * 3 * (g0->nfg / step + 1));
	key = malloc(sizeof(uint64_t) * KS_FIT_SLOTS);
	cnt = malloc(sizeof(uint32_t) * KS_FIT_SLOTS);
	if (pts == NULL || key == NULL || cnt == NULL)
		goto nomem;
	for (uint32_t j = 0; j < g0->nfg; j += step, n++)
		for (int d = 0; d < 3; d++)
			pts[n * 3 + d] = (g0->pos[(size_t)g0->fg[j] * 3 + d] - grid->lo[d]) /
					 grid->unit;
	minpx = n / (20u * (uint32_t)(k > 0 ? k : 1));
	minpx = minpx < 3 ? 3 : minpx;
	/* the number of cubes falls as they grow: bisect (in log) for k */
	for (int it = 0; it < 24; it++) {
		float mid = sqrtf(lo * hi);

		if (ks_occupied(pts, n, mid, minpx, key, cnt) > (uint32_t)k)
			lo = mid;
		else
			hi = mid;
	}
	grid->side = hi;
	/* pixels per position unit: the median distance between the
	 * positions of horizontally neighbouring covered pixels */
	{
		float *dd = pts;	/* reused: n >= the pairs sampled */
		uint32_t nd = 0;

		for (uint32_t j = 0; j + 1 < g0->nfg && nd < n; j += step) {
			uint32_t a = g0->fg[j], b = g0->fg[j + 1];
			const float *pa = g0->pos + (size_t)a * 3, *pb = g0->pos + (size_t)b * 3;
			float dx = pa[0] - pb[0], dy = pa[1] - pb[1], dz = pa[2] - pb[2];

			if (b != a + 1 || g0->alpha[a] < 0.99f || g0->alpha[b] < 0.99f)
				continue;
			dd[nd++] = sqrtf(dx * dx + dy * dy + dz * dz);
		}
		if (nd > 0) {
			qsort(dd, nd, sizeof(float), ks_cmpf);
			if (dd[nd / 2] > 0.0f)
				grid->ppu = 1.0f / dd[nd / 2];
		}
	}
	if (ks_fit_axes(g0, k, grid) < 0)
		goto nomem;
	free(pts);
	free(key);
	free(cnt);
	return 0;
nomem:
	free(pts);
	free(key);
	free(cnt);
	lb_surface_grid_release(grid);
	return lb_error_nomem(err, "surface grid");
}

void
lb_surface_grid_release(lb_surface_grid *grid)
{
	free(grid->key);
	free(grid->axes);
	grid->key = NULL;
	grid->axes = NULL;
	grid->naxes = 0;
}

lb_clustering *
lb_cluster_surface(const lb_guide *g, const float *nrm,
		   const lb_surface_grid *grid, int k, double wp,
		   const lb_kmeans_opts *opts, lb_error *err)
{
	ks m;
	lb_clustering *out = NULL;
	uint32_t *order = NULL, *fill = NULL, *cube = NULL, *start = NULL;
	uint32_t *porder = NULL;
	int *cand = NULL;
	int32_t *remap = NULL;
	float scale, lo[3] = { FLT_MAX, FLT_MAX, FLT_MAX };
	float hi[3] = { -FLT_MAX, -FLT_MAX, -FLT_MAX };
	size_t ncells = 1, npx = (size_t)g->w * g->h;
	int full_iters = opts && opts->exact ? (opts->max_iter > 0 ? opts->max_iter : 200) : 1;

	memset(&m, 0, sizeof m);
	if (g->nfg == 0 || g->pos == NULL) {
		lb_error_set(err, LB_EINVAL, "normals", g->nfg == 0 ?
			     "normals: the normal map has no foreground pixel" :
			     "guide.position: the map has no position pass");
		return NULL;
	}
	if (k < 1) {
		lb_error_set(err, LB_EINVAL, "params.k", "params.k: must be at least 1");
		return NULL;
	}
	/* positions in units of frame 0's box, weighted as the image
	 * position is: wp across the figure */
	scale = (float)wp / grid->unit;
	m.n = g->nfg;
	for (int d = 0; d < 6; d++)
		if ((m.f[d] = malloc(sizeof(float) * m.n)) == NULL)
			goto nomem;
	m.lab = malloc(sizeof(int32_t) * m.n);
	if (m.lab == NULL)
		goto nomem;
	for (uint32_t j = 0; j < m.n; j++) {
		uint32_t p = g->fg[j];
		const float *v = nrm + (size_t)p * 3;
		float q[3];

		for (int d = 0; d < 3; d++)
			q[d] = (g->pos[(size_t)p * 3 + d] - grid->lo[d]) * scale;
		for (int d = 0; d < 3; d++) {
			m.f[d][j] = (v[d] + 1.0f) * 0.5f;
			m.f[d + 3][j] = isfinite(q[d]) ? q[d] : 0.0f;
			lo[d] = fminf(lo[d], m.f[d + 3][j]);
			hi[d] = fmaxf(hi[d], m.f[d + 3][j]);
		}
	}
	/* the job's cubes (frame 0's), in feature units */
	m.side = (float)wp * grid->side;
	if (m.side <= 0.0f)	/* wp = 0: position plays no part */
		m.side = FLT_MAX;
	for (int d = 0; d < 3; d++) {
		m.o[d] = m.side < FLT_MAX ? ks_cube(lo[d], m.side) : 0;
		m.dim[d] = m.side < FLT_MAX ? ks_cube(hi[d], m.side) - m.o[d] + 1 : 1;
		if (m.dim[d] < 1 || m.dim[d] > (int64_t)KS_MAX_CELLS)
			m.dim[d] = 1;
		ncells *= (size_t)m.dim[d];
		if (ncells > KS_MAX_CELLS) {
			lb_error_set(err, LB_EINVAL, "guide.position",
				     "guide.position: the positions spread over more than %u cubes of the clustering (frame 0's box does not fit this frame)",
				     KS_MAX_CELLS);
			goto out;
		}
	}
	ncells += 1;	/* a last bucket for centres outside the grid */
	/* the start: one centre per cube the surface passes through, at the
	 * mean features of its pixels; cubes with very few pixels (grazing
	 * the surface) start none, and their pixels join a neighbour */
	cube = malloc(sizeof(uint32_t) * m.n);
	start = calloc(ncells + 1, sizeof(uint32_t));
	if (cube == NULL || start == NULL)
		goto nomem;
	for (uint32_t j = 0; j < m.n; j++) {
		int64_t i = m.side < FLT_MAX ? ks_cell(&m, m.f[3][j], m.f[4][j], m.f[5][j]) : 0;

		cube[j] = (uint32_t)(i < 0 ? 0 : i);
		start[cube[j] + 1]++;
	}
	{
		uint32_t minpx = m.n / (20u * (uint32_t)k);
		int nc = 0;

		if (minpx < 3)
			minpx = 3;
		for (size_t i = 0; i < ncells; i++)
			nc += start[i + 1] >= minpx;
		if (nc == 0)
			nc = 1;
		m.k = nc;
		for (int d = 0; d < 6; d++)
			if ((m.c[d] = calloc((size_t)nc, sizeof(float))) == NULL)
				goto nomem;
		m.sum = calloc((size_t)nc * 6, sizeof(double));
		m.cnt = calloc((size_t)nc, sizeof(uint32_t));
		remap = malloc(sizeof(int32_t) * ncells);
		if (m.sum == NULL || m.cnt == NULL || remap == NULL)
			goto nomem;
		m.home = malloc(sizeof(float) * 3 * (size_t)m.k);
		m.hkey = malloc(sizeof(uint64_t) * (size_t)m.k);
		if (m.home == NULL || m.hkey == NULL)
			goto nomem;
		nc = 0;
		for (size_t i = 0; i < ncells; i++) {
			remap[i] = start[i + 1] >= minpx ? nc++ : -1;
			if (remap[i] >= 0) {
				/* the cube's centre, in position units */
				int64_t x = (int64_t)i % m.dim[0];
				int64_t y = (int64_t)i / m.dim[0] % m.dim[1];
				int64_t z = (int64_t)i / m.dim[0] / m.dim[1];
				int64_t cc[3] = { x, y, z };

				m.hkey[remap[i]] = ks_key(x + m.o[0], y + m.o[1], z + m.o[2]);
				for (int d = 0; d < 3; d++)
					m.home[remap[i] * 3 + d] = m.side < FLT_MAX ?
						((float)(cc[d] + m.o[d]) + 0.5f) * m.side / scale + grid->lo[d] :
						grid->lo[d];
			}
		}
		if (nc == 0)
			for (size_t i = 0; i < ncells; i++)
				remap[i] = 0;
		for (uint32_t j = 0; j < m.n; j++) {
			int c = remap[cube[j]];

			if (c < 0)
				continue;
			for (int d = 0; d < 6; d++)
				m.sum[(size_t)c * 6 + d] += m.f[d][j];
			m.cnt[c]++;
		}
		for (int c = 0; c < m.k; c++)
			for (int d = 0; d < 6; d++)
				m.c[d][c] = m.cnt[c] > 0 ?
					    (float)(m.sum[(size_t)c * 6 + d] / m.cnt[c]) : 0.0f;
	}
	m.cstart = calloc(ncells + 1, sizeof(uint32_t));
	order = malloc(sizeof(uint32_t) * (size_t)m.k);
	fill = malloc(sizeof(uint32_t) * ((size_t)m.k + ncells + 1));
	cand = malloc(sizeof(int) * (size_t)m.k);
	porder = malloc(sizeof(uint32_t) * m.n);
	if (m.cstart == NULL || order == NULL || fill == NULL || cand == NULL ||
	    porder == NULL)
		goto nomem;
	/* the pixels by cube: start[] becomes the offsets into porder */
	for (size_t i = 0; i < ncells; i++)
		start[i + 1] += start[i];
	memcpy(fill, start, sizeof(uint32_t) * ncells);
	for (uint32_t j = 0; j < m.n; j++)
		porder[fill[cube[j]]++] = j;
	/* One assignment to the cubes' centres; Lloyd's updates would follow
	 * the pixels' sampling of the surface, which the view changes, not
	 * the surface: on a Blender orbit, 95 % of the surface points kept
	 * their cluster from frame to frame after one assignment, 90 % after
	 * 2 + 1 iterations, 82 % after 8 + 3. opts->exact: Lloyd to the end
	 * (for measuring). */
	ks_iterate(&m, order, fill, ncells, start, porder, cand);
	for (int i = 1; i < full_iters; i++)
		ks_iterate(&m, order, fill, ncells, start, porder, cand);
	/* the result, in the transfer's units, empty clusters dropped */
	out = calloc(1, sizeof *out);
	if (out == NULL)
		goto nomem;
	out->w = g->w;
	out->h = g->h;
	out->labels = malloc(sizeof(int32_t) * npx);
	if (out->labels == NULL)
		goto nomem;
	for (size_t i = 0; i < npx; i++)
		out->labels[i] = -1;
	{
		double *acc = calloc((size_t)m.k * 14, sizeof(double));
		int32_t *re = malloc(sizeof(int32_t) * (size_t)m.k);
		int kk = 0;

		if (acc == NULL || re == NULL) {
			free(acc);
			free(re);
			goto nomem;
		}
		memset(m.cnt, 0, sizeof(uint32_t) * (size_t)m.k);
		for (uint32_t j = 0; j < m.n; j++) {
			uint32_t p = g->fg[j];
			const float *v = nrm + (size_t)p * 3;
			const float *q = g->pos + (size_t)p * 3;
			double *a = acc + (size_t)m.lab[j] * 14, r[3];

			a[0] += v[0];
			a[1] += v[1];
			a[2] += v[2];
			a[3] += (double)(p % (uint32_t)g->w) + 0.5;
			a[4] += (double)(p / (uint32_t)g->w) + 0.5;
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
			m.cnt[m.lab[j]]++;
		}
		for (int c = 0; c < m.k; c++)
			re[c] = m.cnt[c] > 0 ? kk++ : -1;
		out->k = kk;
		out->nc = malloc(sizeof(float) * 3 * (size_t)kk);
		out->qc = malloc(sizeof(float) * 2 * (size_t)kk);
		out->count = malloc(sizeof(uint32_t) * (size_t)kk);
		out->pc = malloc(sizeof(float) * 3 * (size_t)kk);
		out->tb = malloc(sizeof(float) * 6 * (size_t)kk);
		if (out->nc == NULL || out->qc == NULL || out->count == NULL ||
		    out->pc == NULL || out->tb == NULL) {
			free(acc);
			free(re);
			goto nomem;
		}
		for (int c = 0; c < m.k; c++) {
			int r = re[c];
			const double *a = acc + (size_t)c * 14;
			double mu[3], C[9];

			if (r < 0)
				continue;
			out->count[r] = m.cnt[c];
			for (int d = 0; d < 3; d++) {
				mu[d] = a[5 + d] / m.cnt[c];
				/* the texture origin: the cube's centre, which
				 * stays put, not the members' mean, which moves
				 * as the view changes which of them are seen
				 * (on the orbit: 15.9 against 17.5) */
				out->pc[r * 3 + d] = m.home[c * 3 + d];
			}
			C[0] = a[8] / m.cnt[c] - mu[0] * mu[0];
			C[4] = a[9] / m.cnt[c] - mu[1] * mu[1];
			C[8] = a[10] / m.cnt[c] - mu[2] * mu[2];
			C[1] = C[3] = a[11] / m.cnt[c] - mu[0] * mu[1];
			C[2] = C[6] = a[12] / m.cnt[c] - mu[0] * mu[2];
			C[5] = C[7] = a[13] / m.cnt[c] - mu[1] * mu[2];
			/* frame 0's axes of the cluster's cube, when it
			 * shows the cube; else this frame's */
			{
				const float *ax = ks_axes_of(grid, m.hkey[c]);

				if (ax != NULL)
					memcpy(out->tb + (size_t)r * 6, ax, sizeof(float) * 6);
				else
					ks_tangents(C, out->tb + (size_t)r * 6);
			}
			for (int d = 0; d < 3; d++)
				out->nc[r * 3 + d] = (float)(a[d] / m.cnt[c]);
			out->qc[r * 2] = (float)(a[3] / m.cnt[c]);
			out->qc[r * 2 + 1] = (float)(a[4] / m.cnt[c]);
		}
		for (uint32_t j = 0; j < m.n; j++)
			out->labels[g->fg[j]] = re[m.lab[j]];
		out->iterations = full_iters;
		free(acc);
		free(re);
	}
	goto out;
nomem:
	lb_clustering_free(out);
	out = NULL;
	lb_error_nomem(err, "surface clustering");
out:
	free(order);
	free(fill);
	free(cand);
	free(porder);
	free(cube);
	free(start);
	free(remap);
	ks_free(&m);
	return out;
}
