/* k-means of the guidance on (normal, position) features: Lloyd with an
 * exact assignment step, made fast by spatial pruning (the position term
 * bounds how far a better centre can be, so a tile of pixels only tests the
 * centres near it), Hamerly's bounds (pixels whose label cannot change are
 * skipped; lower bounds move by the drift of the nearby centres only),
 * running sums, and a coarse-to-fine schedule whose samples are prefixes of
 * the tiles. This file is the driver: the bounds, the schedule, the
 * updates and the result; the state, the layout and the seeds are
 * kmeans_start.c, the exact search of a tile's pixels (SIMD distances)
 * kmeans_search.c; at wp = 0, which has no position term to prune by, the
 * centres are bucketed by a grid over normal space instead
 * (kmeans_index.c). Which pixels the bounds settle is
 * unpredictable, so the loops over pixels select them without branches:
 * mispredictions, not arithmetic, were most of the cost. */
#include "kmeans.h"
#include "kmeans_int.h"
#include "kmeans_test.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "spec.h"

#define KM_DEFAULT_MAX_ITER 40
#define KM_MIN_SAMPLE 48
#define KM_FULL_PASSES 4
/* wp = 0: the grid over normal space from this k; below it a search of
 * every centre is as fast or faster (golem 1024^2 and a full map of
 * bumps: 2x faster at k = 50, about even at 200 to 300, the grid 3x
 * faster at 500) */
#define KM_INDEX_MIN_K 256

/* Bucket the centres by the tile their position falls in (stable), and
 * set every tile's local drift: how much the last update may have lowered
 * the distance from one of its pixels to any centre. That is the largest
 * drift of the centres bucketed within KM_DRIFT_RINGS tiles of it (a
 * separable max filter over the tiles); the other centres now lie more
 * than km_cap away from the tile, whatever they were before. Local,
 * because a few centres move far more than the rest. */
static void
km_bucket(km *m)
{
	const int D = KM_DRIFT_RINGS;
	size_t ntiles = (size_t)m->tw * m->th;
	/* wp = 0: no position term, every centre in the first tile */
	float inv = m->pscale > 0.0f ? 1.0f / (m->pscale * (float)m->tile) : 0.0f;

	if (m->ng > 0) {
		/* wp = 0 with the grid over normal space */
		lb_km_index_bucket(m);
		return;
	}
	memset(m->cstart, 0, sizeof(uint32_t) * (ntiles + 1));
	for (size_t t = 0; t < ntiles; t++)
		m->tmax[t] = 0.0f;
	for (int c = 0; c < m->k; c++) {
		float fx = m->c[3][c] * inv, fy = m->c[4][c] * inv;
		int tx = fx < (float)m->tw ? (int)fx : m->tw - 1;
		int ty = fy < (float)m->th ? (int)fy : m->th - 1;
		int t;

		tx = tx < 0 ? 0 : tx >= m->tw ? m->tw - 1 : tx;
		ty = ty < 0 ? 0 : ty >= m->th ? m->th - 1 : ty;
		t = ty * m->tw + tx;
		m->cand[c] = t;
		m->cstart[t + 1]++;
		if (m->drift[c] > m->tmax[t])
			m->tmax[t] = m->drift[c];
	}
	for (size_t t = 0; t < ntiles; t++)
		m->cstart[t + 1] += m->cstart[t];
	memcpy(m->ccur, m->cstart, sizeof(uint32_t) * ntiles);
	for (int c = 0; c < m->k; c++)
		m->cidx[m->ccur[m->cand[c]]++] = (uint32_t)c;
	if (m->pscale == 0.0f) {
		for (size_t t = 0; t < ntiles; t++)
			m->tdrift[t] = m->maxdrift;
		return;
	}
	/* along rows into tdrift, then along columns back into tmax */
	for (int ty = 0; ty < m->th; ty++)
		for (int tx = 0; tx < m->tw; tx++) {
			const float *row = m->tmax + (size_t)ty * m->tw;
			float v = 0.0f;

			for (int x = tx - D; x <= tx + D; x++)
				if (x >= 0 && x < m->tw && row[x] > v)
					v = row[x];
			m->tdrift[(size_t)ty * m->tw + tx] = v;
		}
	for (int ty = 0; ty < m->th; ty++)
		for (int tx = 0; tx < m->tw; tx++) {
			float v = 0.0f;

			for (int y = ty - D; y <= ty + D; y++)
				if (y >= 0 && y < m->th && m->tdrift[(size_t)y * m->tw + tx] > v)
					v = m->tdrift[(size_t)y * m->tw + tx];
			m->tmax[(size_t)ty * m->tw + tx] = v;
		}
	memcpy(m->tdrift, m->tmax, sizeof(float) * ntiles);
}

/* Every centre bucketed farther than KM_DRIFT_RINGS tiles from tile
 * (tx, ty) lies more than this from it (less a margin for the rounding of
 * the bucketing); FLT_MAX when there is no such tile. */
static float
km_cap(const km *m, int tx, int ty)
{
	const int D = KM_DRIFT_RINGS;

	if (m->ng > 0)
		return m->tcap[ty * m->tw + tx];
	if (m->pscale == 0.0f ||
	    (tx - D <= 0 && tx + D >= m->tw - 1 && ty - D <= 0 && ty + D >= m->th - 1))
		return FLT_MAX;
	return (float)D * m->pscale * (float)m->tile * 0.999f;
}

static inline float
d2_pc(const km *m, uint32_t o, int c)
{
	float a = m->f[0][o] - m->c[0][c], b = m->f[1][o] - m->c[1][c];
	float e = m->f[2][o] - m->c[2][c], x = m->f[3][o] - m->c[3][c];
	float y = m->f[4][o] - m->c[4][c];

	return a * a + b * b + e * e + x * x + y * y;
}

/* The centre spatially nearest to (px, py), searching rings of tiles. */
static int
km_nearest_spatial(const km *m, float px, float py, int tx, int ty)
{
	int best = -1;
	float bd = FLT_MAX, ring = m->pscale * (float)m->tile;

	for (int r = 0; r < m->tw + m->th; r++) {
		if (best >= 0 && (float)(r - 1) * ring * (float)(r - 1) * ring > bd)
			break;
		for (int y = ty - r; y <= ty + r; y++) {
			if (y < 0 || y >= m->th)
				continue;
			for (int x = tx - r; x <= tx + r; x++) {
				if (x < 0 || x >= m->tw ||
				    (abs(x - tx) != r && abs(y - ty) != r))
					continue;
				int t = y * m->tw + x;

				for (uint32_t i = m->cstart[t]; i < m->cstart[t + 1]; i++) {
					int c = (int)m->cidx[i];
					float dx = m->c[3][c] - px, dy = m->c[4][c] - py;
					float d = dx * dx + dy * dy;

					if (d < bd || (d == bd && c < best)) {
						bd = d;
						best = c;
					}
				}
			}
		}
	}
	return best;
}

/* Of the m->todo[0..n) pixels, whose bounds are set, keep those that their
 * exact distance to their own centre does not settle either (in place);
 * *ub becomes the largest squared distance of a kept one. Returns how many
 * are kept. Branch-free: which pixels go is unpredictable. */
static uint32_t
km_settle(km *m, uint32_t n, float *ub)
{
	uint32_t kept = 0;
	float top = 0.0f;

	for (uint32_t i = 0; i < n; i++) {
		uint32_t o = m->todo[i];
		float d = d2_pc(m, o, m->lab[o]);
		int keep;

		m->ub[o] = sqrtf(d);
		keep = !(m->ub[o] < m->lb[o]);
		m->todo[kept] = o;
		kept += (uint32_t)keep;
		d *= (float)keep;
		top = d > top ? d : top;
	}
	*ub = top;
	return kept;
}

/* Feature distance between pixels o and q, rounded up a little. */
static inline float
km_dist_pp(const km *m, uint32_t o, uint32_t q)
{
	float d = 0.0f;

	for (int i = 0; i < 5; i++) {
		float v = m->f[i][o] - m->f[i][q];

		d += v * v;
	}
	return sqrtf(d) * 1.0001f + 1e-7f;
}

/* Assign the sample of every `step`-th pixel of each tile to its nearest
 * centre, exactly. Pixels whose bounds (Hamerly's: an upper bound on the
 * distance to their own centre, a lower bound on every other, both moved by
 * the centres' drift) prove the label cannot change are skipped; the
 * search covers the rest. The pixels of the last pass's sample have
 * bounds; those new to the sample (the pass after a coarser level) take
 * their label and bounds from the coarser sample's pixel before them in
 * the tile (its rank rounded down), widened by the distance between the two
 * (the triangle inequality), and are searched only when that does not
 * settle them. Returns the number of labels that changed, counting every
 * pixel new to the sample. */
static uint64_t
km_assign(km *m, uint32_t step)
{
	uint64_t changed = 0;
	uint32_t bstep = m->bound_step;

	km_bucket(m);
	for (int ty = 0; ty < m->th; ty++)
		for (int tx = 0; tx < m->tw; tx++) {
			int t = ty * m->tw + tx;
			uint32_t o0 = m->tstart[t], cnt = m->tstart[t + 1] - o0;
			uint32_t o1 = o0 + km_prefix(cnt, step);
			uint32_t ob = bstep > 0 ? o0 + km_prefix(cnt, bstep) : o0;
			uint32_t ntodo = 0;
			float ub;

			/* the pixels with bounds: move them by the drift */
			if (ob > o0) {
				float tdrift = m->tdrift[t], cap = km_cap(m, tx, ty);

				for (uint32_t o = o0; o < ob; o++) {
					float u = m->ub[o] + m->drift[m->lab[o]];
					float l = m->lb[o] - tdrift;

					l = l < cap ? l : cap;
					m->ub[o] = u;
					m->lb[o] = l;
					m->todo[ntodo] = o;
					ntodo += !(u < l);
				}
				ntodo = km_settle(m, ntodo, &ub);
				if (ntodo > 0)
					changed += lb_km_search(m, tx, ty, ntodo, ub, step);
			}
			if (ob == o1)
				continue;
			/* the pixels new to the sample */
			ntodo = 0;
			ub = 0.0f;
			if (bstep == 0) {
				/* nothing assigned yet: start from the centre
				 * spatially nearest to the tile (wp = 0 with
				 * the grid: the search finds its own start) */
				if (m->ng > 0) {
					for (uint32_t o = o0; o < o1; o++)
						m->todo[ntodo++] = o;
					changed += lb_km_search(m, tx, ty, ntodo, 0.0f, step);
					continue;
				}
				float x0 = (float)(tx * m->tile) * m->pscale;
				float y0 = (float)(ty * m->tile) * m->pscale;
				float x1 = (float)((tx + 1) * m->tile) * m->pscale;
				float y1 = (float)((ty + 1) * m->tile) * m->pscale;
				int ref = km_nearest_spatial(m, (x0 + x1) * 0.5f,
							     (y0 + y1) * 0.5f, tx, ty);

				for (uint32_t o = o0; o < o1; o++) {
					float d = d2_pc(m, o, ref);

					m->todo[ntodo++] = o;
					ub = d > ub ? d : ub;
				}
				changed += lb_km_search(m, tx, ty, ntodo, ub, step);
				continue;
			}
			for (uint32_t r0 = 0; r0 < cnt; r0 += bstep) {
				uint32_t q = o0 + km_slot(r0, cnt);

				for (uint32_t r = r0 + step; r < r0 + bstep && r < cnt; r += step) {
					uint32_t o = o0 + km_slot(r, cnt);
					float dq = km_dist_pp(m, o, q);

					m->lab[o] = m->lab[q];
					m->ub[o] = m->ub[q] + dq;
					m->lb[o] = m->lb[q] - dq;
					m->todo[ntodo] = o;
					ntodo += !(m->ub[o] < m->lb[o]);
					changed++;
				}
			}
			ntodo = km_settle(m, ntodo, &ub);
			/* counted above already */
			if (ntodo > 0)
				(void)lb_km_search(m, tx, ty, ntodo, ub, step);
		}
	m->bound_step = step;
	return changed;
}

/* Add the run of pixels from o (before o1) that share o's label to the
 * sums, in registers (the same additions in the same order as the search's
 * km_move pixel by pixel, without a store to load per addition); returns the end
 * of the run. */
static uint32_t
km_sum_run(km *m, uint32_t o, uint32_t o1)
{
	int c = m->lab[o];
	double *a, s0, s1, s2, s3, s4;
	uint32_t r = o;

	if (c < 0) {
		while (o < o1 && m->lab[o] == c)
			o++;
		return o;
	}
	a = m->sum + (size_t)c * 5;
	s0 = a[0], s1 = a[1], s2 = a[2], s3 = a[3], s4 = a[4];
	for (; o < o1 && m->lab[o] == c; o++) {
		s0 += m->f[0][o];
		s1 += m->f[1][o];
		s2 += m->f[2][o];
		s3 += m->f[3][o];
		s4 += m->f[4][o];
	}
	a[0] = s0;
	a[1] = s1;
	a[2] = s2;
	a[3] = s3;
	a[4] = s4;
	m->cnt[c] += o - r;
	return o;
}

/* Move every centre to the mean of its assigned pixels (those visited with
 * `step`); a centre left with no pixel stays where it is. The sums are
 * rebuilt when the sample changes and kept up to date by km_assign after
 * that, so a pass costs the changed pixels only. */
static void
km_update(km *m, uint32_t step)
{
	if (m->sum_step != step) {
		memset(m->sum, 0, sizeof(double) * 5 * (size_t)m->k);
		memset(m->cnt, 0, sizeof(uint32_t) * (size_t)m->k);
		for (size_t t = 0; t < (size_t)m->tw * m->th; t++) {
			uint32_t o0 = m->tstart[t];
			uint32_t o1 = o0 + km_prefix(m->tstart[t + 1] - o0, step);

			for (uint32_t o = o0; o < o1;)
				o = km_sum_run(m, o, o1);
		}
		m->sum_step = step;
	}
	m->maxdrift = 0.0f;
	for (int c = 0; c < m->k; c++) {
		float dd = 0.0f;

		if (m->cnt[c] > 0)
			for (int d = 0; d < 5; d++) {
				float v = (float)(m->sum[(size_t)c * 5 + d] / m->cnt[c]);
				float diff = v - m->c[d][c];

				dd += diff * diff;
				m->c[d][c] = v;
			}
		/* rounded up a little: the bounds must stay bounds */
		m->drift[c] = sqrtf(dd) * 1.0001f + 1e-7f;
		if (m->drift[c] > m->maxdrift)
			m->maxdrift = m->drift[c];
	}
}

/* Final centres in the transfer's units, empty clusters dropped and the
 * rest renumbered in order. */
static lb_clustering *
km_result(km *m, const lb_guide *g, const float *nrm, lb_error *err)
{
	lb_clustering *out = calloc(1, sizeof *out);
	size_t npx = (size_t)g->w * g->h;
	int32_t *remap = NULL;
	double *acc = NULL;
	int k = 0;
	uint32_t w = (uint32_t)g->w, y = 0;

	if (out == NULL)
		goto nomem;
	out->w = g->w;
	out->h = g->h;
	out->labels = malloc(sizeof(int32_t) * npx);
	remap = malloc(sizeof(int32_t) * (size_t)m->k);
	acc = calloc((size_t)m->k * 5, sizeof(double));
	if (out->labels == NULL || remap == NULL || acc == NULL)
		goto nomem;
	for (size_t i = 0; i < npx; i++)
		out->labels[i] = -1;
	for (uint32_t o = 0; o < m->n; o++)
		out->labels[m->pix[o]] = m->lab[o];
	memset(m->cnt, 0, sizeof(uint32_t) * (size_t)m->k);
	/* the sums in raster order; a run of pixels of one cluster is summed
	 * in registers (the same additions in the same order) */
	for (uint32_t j = 0; j < g->nfg;) {
		int c = out->labels[g->fg[j]];
		double *a = acc + (size_t)c * 5;
		double s0 = a[0], s1 = a[1], s2 = a[2], s3 = a[3], s4 = a[4];
		uint32_t j0 = j;

		for (; j < g->nfg && out->labels[g->fg[j]] == c; j++) {
			uint32_t p = g->fg[j], py = km_row(p, w, &y);
			const float *v = nrm + (size_t)p * 3;

			s0 += v[0];
			s1 += v[1];
			s2 += v[2];
			s3 += (double)(p - py * w) + 0.5;
			s4 += (double)py + 0.5;
		}
		a[0] = s0;
		a[1] = s1;
		a[2] = s2;
		a[3] = s3;
		a[4] = s4;
		m->cnt[c] += j - j0;
	}
	for (int c = 0; c < m->k; c++)
		remap[c] = m->cnt[c] > 0 ? k++ : -1;
	out->k = k;
	out->nc = malloc(sizeof(float) * 3 * (size_t)k);
	out->qc = malloc(sizeof(float) * 2 * (size_t)k);
	out->count = malloc(sizeof(uint32_t) * (size_t)k);
	if (out->nc == NULL || out->qc == NULL || out->count == NULL)
		goto nomem;
	for (int c = 0; c < m->k; c++) {
		int r = remap[c];
		const double *a = acc + (size_t)c * 5;

		if (r < 0)
			continue;
		out->count[r] = m->cnt[c];
		out->nc[r * 3 + 0] = (float)(a[0] / m->cnt[c]);
		out->nc[r * 3 + 1] = (float)(a[1] / m->cnt[c]);
		out->nc[r * 3 + 2] = (float)(a[2] / m->cnt[c]);
		out->qc[r * 2 + 0] = (float)(a[3] / m->cnt[c]);
		out->qc[r * 2 + 1] = (float)(a[4] / m->cnt[c]);
	}
	if (k < m->k)
		for (uint32_t j = 0; j < g->nfg; j++)
			out->labels[g->fg[j]] = remap[out->labels[g->fg[j]]];
	free(remap);
	free(acc);
	return out;
nomem:
	free(remap);
	free(acc);
	lb_clustering_free(out);
	lb_error_nomem(err, "clustering result");
	return NULL;
}

/* The reference: Lloyd on all pixels until no label changes, at most
 * max_iter assignments (*it counts them). 0, or -1 with `err` when `stop`
 * asks. */
static int
km_run_exact(km *m, int max_iter, const lb_cancel *stop, int *it,
	     lb_error *err)
{
	while (*it < max_iter) {
		uint64_t ch;

		if (lb_cancel_check(stop, err) < 0)
			return -1;
		ch = km_assign(m, 1);

		(*it)++;
		if (ch == 0)
			break;
		km_update(m, 1);
	}
	return 0;
}

/* Coarse to fine: Lloyd on 1/16, then 1/4 of the pixels (while a
 * cluster still gets >= KM_MIN_SAMPLE of them) until few labels
 * change, then on all of them; the last assignment is exact. *it counts
 * the assignments. 0, or -1 with `err` when `stop` asks. */
static int
km_run_fast(km *m, int max_iter, const lb_cancel *stop, int *it,
	    lb_error *err)
{
	uint32_t step = 1;
	int budget[3] = { 24, 12, 0 }, level = 0;

	while (step < 16 && m->n / (step * 4) >= KM_MIN_SAMPLE * (uint32_t)m->k)
		step *= 4;
	level = step == 16 ? 0 : step == 4 ? 1 : 2;
	for (; step > 1; step /= 4, level++) {
		for (int i = 0; i < budget[level] && *it < max_iter - 2; i++) {
			uint64_t ch;

			if (lb_cancel_check(stop, err) < 0)
				return -1;
			ch = km_assign(m, step);

			(*it)++;
			km_update(m, step);
			if (ch * 200 <= (uint64_t)m->n / step)
				break;
		}
	}
	for (int i = 0; i < KM_FULL_PASSES && *it < max_iter; i++) {
		uint64_t ch;

		if (lb_cancel_check(stop, err) < 0)
			return -1;
		ch = km_assign(m, 1);

		(*it)++;
		if (ch * 1000 <= (uint64_t)m->n)
			break;
		km_update(m, 1);
	}
	return 0;
}

lb_clustering *
lb_cluster(const lb_guide *g, const float *nrm, int k, double wp,
	   const lb_cancel *stop, const lb_kmeans_opts *opts, lb_error *err)
{
	km m;
	lb_clustering *out = NULL;
	int max_iter = opts && opts->max_iter > 0 ? opts->max_iter : KM_DEFAULT_MAX_ITER;
	int exact = opts && opts->exact;
	int it = 0, rc;

	memset(&m, 0, sizeof m);
	if (g->nfg == 0) {
		lb_error_set_id(err, LB_EINVAL, LB_FIELD_ID(normals),
				"the normal map has no foreground pixel");
		return NULL;
	}
	if (k < 1) {
		lb_error_set_id(err, LB_EINVAL, LB_FIELD_ID(k), "must be at least 1");
		return NULL;
	}
	if ((uint32_t)k > g->nfg)
		k = (int)g->nfg;
	if (lb_km_alloc(&m, g, k, err) < 0)
		goto out;
	m.avx2 = !(opts && opts->sse2_only) && lb_km_search_avx2();
	lb_km_features(&m, g, nrm, wp);
	if (m.pscale == 0.0f && (opts && opts->index != 0 ? opts->index > 0 :
				 k >= KM_INDEX_MIN_K) &&
	    lb_km_index_init(&m) < 0) {
		lb_error_nomem(err, "clustering index");
		goto out;
	}
	if (lb_km_seed(&m, g, nrm, err) < 0)
		goto out;
	for (uint32_t o = 0; o < m.n; o++)
		m.lab[o] = -1;
	if (exact)
		rc = km_run_exact(&m, opts->max_iter > 0 ? opts->max_iter : 1000,
				  stop, &it, err);
	else
		rc = km_run_fast(&m, max_iter, stop, &it, err);
	if (rc < 0)
		goto out;
	out = km_result(&m, g, nrm, err);
	if (out != NULL)
		out->iterations = it;
out:
	lb_km_free(&m);
	return out;
}

void
lb_clustering_free(lb_clustering *c)
{
	if (c == NULL)
		return;
	free(c->labels);
	free(c->nc);
	free(c->qc);
	free(c->count);
	free(c->pc);
	free(c->tb);
	free(c);
}

double
lb_clustering_inertia(const lb_guide *g, const float *nrm, double wp,
		      const lb_clustering *c)
{
	double s = wp / sqrt((double)g->w * g->h), total = 0.0;

	for (uint32_t j = 0; j < g->nfg; j++) {
		uint32_t p = g->fg[j];
		int l = c->labels[p];
		const float *v = nrm + (size_t)p * 3;
		/* feature means: (nc + 1)/2 and s qc */
		double a = 0.5 * (v[0] - c->nc[l * 3 + 0]);
		double b = 0.5 * (v[1] - c->nc[l * 3 + 1]);
		double e = 0.5 * (v[2] - c->nc[l * 3 + 2]);
		double x = s * ((double)(p % (uint32_t)g->w) + 0.5 - c->qc[l * 2]);
		double y = s * ((double)(p / (uint32_t)g->w) + 0.5 - c->qc[l * 2 + 1]);

		total += a * a + b * b + e * e + x * x + y * y;
	}
	return total;
}
