/* The cubes a job's surface clustering (kmeans_surface.c) starts from,
 * fitted to frame 0: their side (bisected so that k of them hold frame
 * 0's visible surface), frame 0's pixels per position unit, and the
 * tangent axes of the cubes frame 0 shows. */
#include "kmeans.h"
#include "kmeans_grid.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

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

/* The side in [lo, hi] (geometric bisection, 24 steps) where the number
 * of full cubes falls to k: the smallest side with at most k of them. */
static float
ks_bisect(const float *pts, uint32_t n, float lo, float hi, uint32_t minpx,
	  uint64_t *key, uint32_t *cnt, int k)
{
	for (int it = 0; it < 24; it++) {
		float mid = sqrtf(lo * hi);

		if (ks_occupied(pts, n, mid, minpx, key, cnt) > (uint32_t)k)
			lo = mid;
		else
			hi = mid;
	}
	return hi;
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
void
lb_ks_tangents(const double C[9], float tb[6])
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
		lb_ks_tangents(C, grid->axes + (size_t)grid->naxes * 6);
		grid->naxes++;
	}
	free(mb);
	return 0;
}

/* Frame 0's axes of the cube `key`, or NULL when frame 0 does not show it. */
const float *
lb_ks_axes_of(const lb_surface_grid *grid, uint64_t key)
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
	hi = ks_bisect(pts, n, lo, hi, minpx, key, cnt, k);
	/* The count of full cubes is not monotone: it rises from 0 (cubes
	 * too small to hold minpx points each) to its peak, then falls. The
	 * bisection assumes the falling side; when the surface is sparse in
	 * position units (a flat uv box: few pixels per unit of v) it ends
	 * in the rising one with about no full cube. Then: the peak, by a
	 * scan, and the bisection above it. (A fit that found half of k or
	 * more is kept as it was.) */
	if (ks_occupied(pts, n, hi, minpx, key, cnt) * 2 < (uint32_t)k) {
		float peak = hi;
		uint32_t best = 0;

		for (float sd = 1e-3f; sd <= 1.0f; sd *= 1.25f) {
			uint32_t c = ks_occupied(pts, n, sd, minpx, key, cnt);

			if (c != UINT32_MAX && c > best) {
				best = c;
				peak = sd;
			}
		}
		hi = peak;
		if (best > (uint32_t)k) {
			hi = ks_bisect(pts, n, peak, 1.0f, minpx, key, cnt, k);
		}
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
