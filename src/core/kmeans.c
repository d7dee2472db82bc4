/* k-means of the guidance on (normal, position) features: Lloyd with an
 * exact assignment step, made fast by spatial pruning (the position term
 * bounds how far a better centre can be, so a tile of pixels only tests the
 * centres near it), Hamerly's bounds (pixels whose label cannot change are
 * skipped), running sums, SSE2 distances, and a coarse-to-fine schedule. */
#include "kmeans.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#ifdef __SSE2__
#include <emmintrin.h>
#endif

#define KM_DEFAULT_MAX_ITER 40
#define KM_LANES 4
#define KM_MIN_SAMPLE 48
#define KM_FULL_PASSES 4

/* Working state of one clustering call. Pixels are stored tile by tile
 * (structure of arrays) so a tile's features are contiguous. */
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
	int32_t *cand;			/* scratch candidate list (k) */
	float *cf[5];			/* candidates' features, padded */
	double *sum;			/* 5k accumulators */
	uint32_t *cnt;
	float *ub, *lb;			/* per pixel bounds (distances), lb < 0:
					 * none yet */
	uint32_t *todo;			/* scratch: a tile's pixels to search */
	float *drift, maxdrift;		/* centre moves of the last update */
	uint32_t sum_step;		/* sample the sums are for, 0: none */
} km;

static void
km_free(km *m)
{
	for (int d = 0; d < 5; d++) {
		free(m->f[d]);
		free(m->c[d]);
		free(m->cf[d]);
	}
	free(m->pix);
	free(m->lab);
	free(m->tstart);
	free(m->cstart);
	free(m->cidx);
	free(m->ccur);
	free(m->cand);
	free(m->sum);
	free(m->cnt);
	free(m->ub);
	free(m->lb);
	free(m->todo);
	free(m->drift);
}

/* Hilbert curve: distance d along a curve over an n x n grid (n a power of
 * two) to (x, y). */
static void
hilbert_d2xy(uint32_t n, uint32_t d, uint32_t *x, uint32_t *y)
{
	uint32_t rx, ry, t = d;

	*x = *y = 0;
	for (uint32_t s = 1; s < n; s *= 2) {
		rx = 1 & (t / 2);
		ry = 1 & (t ^ rx);
		if (ry == 0) {
			if (rx == 1) {
				*x = s - 1 - *x;
				*y = s - 1 - *y;
			}
			uint32_t tmp = *x;
			*x = *y;
			*y = tmp;
		}
		*x += s * rx;
		*y += s * ry;
		t /= 4;
	}
}

static int
km_alloc(km *m, const lb_guide *g, int k, lb_error *err)
{
	size_t n = g->nfg, ntiles;

	m->w = g->w;
	m->h = g->h;
	m->k = k;
	m->n = g->nfg;
	/* tiles about one cluster spacing wide: candidate lists stay short */
	m->tile = (int)lround(sqrt((double)n / k));
	if (m->tile < 8)
		m->tile = 8;
	if (m->tile > 256)
		m->tile = 256;
	m->tw = (g->w + m->tile - 1) / m->tile;
	m->th = (g->h + m->tile - 1) / m->tile;
	ntiles = (size_t)m->tw * m->th;
	for (int d = 0; d < 5; d++) {
		m->f[d] = malloc(sizeof(float) * n);
		m->c[d] = malloc(sizeof(float) * k);
		m->cf[d] = malloc(sizeof(float) * (k + KM_LANES));
		if (!m->f[d] || !m->c[d] || !m->cf[d])
			goto nomem;
	}
	m->pix = malloc(sizeof(uint32_t) * n);
	m->lab = malloc(sizeof(int32_t) * n);
	m->tstart = calloc(ntiles + 1, sizeof(uint32_t));
	m->cstart = malloc(sizeof(uint32_t) * (ntiles + 1));
	m->cidx = malloc(sizeof(uint32_t) * k);
	m->ccur = malloc(sizeof(uint32_t) * (ntiles + 1));
	m->cand = malloc(sizeof(int32_t) * k);
	m->sum = malloc(sizeof(double) * 5 * k);
	m->cnt = malloc(sizeof(uint32_t) * k);
	m->ub = malloc(sizeof(float) * n);
	m->lb = malloc(sizeof(float) * n);
	m->todo = malloc(sizeof(uint32_t) * n);
	m->drift = malloc(sizeof(float) * k);
	if (!m->pix || !m->lab || !m->tstart || !m->cstart || !m->cidx || !m->ccur ||
	    !m->cand || !m->sum || !m->cnt ||
	    !m->ub || !m->lb || !m->todo || !m->drift)
		goto nomem;
	return 0;
nomem:
	return lb_error_nomem(err, "clustering");
}

static inline int
tile_of(const km *m, uint32_t pix)
{
	int x = (int)(pix % (uint32_t)m->w), y = (int)(pix / (uint32_t)m->w);

	return (y / m->tile) * m->tw + x / m->tile;
}

/* Lay the foreground out tile by tile (counting sort, raster order inside
 * a tile) and compute the features. */
static void
km_features(km *m, const lb_guide *g, const float *nrm, double wp)
{
	size_t ntiles = (size_t)m->tw * m->th;
	uint32_t *fill = m->ccur;

	m->pscale = (float)(wp / sqrt((double)g->w * g->h));
	memset(m->tstart, 0, sizeof(uint32_t) * (ntiles + 1));
	for (uint32_t j = 0; j < m->n; j++)
		m->tstart[tile_of(m, g->fg[j]) + 1]++;
	for (size_t t = 0; t < ntiles; t++)
		m->tstart[t + 1] += m->tstart[t];
	memcpy(fill, m->tstart, sizeof(uint32_t) * ntiles);
	for (uint32_t j = 0; j < m->n; j++) {
		uint32_t p = g->fg[j], o = fill[tile_of(m, p)]++;
		const float *v = nrm + (size_t)p * 3;

		m->pix[o] = p;
		m->f[0][o] = (v[0] + 1.0f) * 0.5f;
		m->f[1][o] = (v[1] + 1.0f) * 0.5f;
		m->f[2][o] = (v[2] + 1.0f) * 0.5f;
		m->f[3][o] = ((float)(p % (uint32_t)g->w) + 0.5f) * m->pscale;
		m->f[4][o] = ((float)(p / (uint32_t)g->w) + 0.5f) * m->pscale;
	}
}

/* Seeds: k foreground pixels evenly spaced along a Hilbert curve through
 * the foreground, traversed block by block. Depends on the mask only. */
static int
km_seed(km *m, const lb_guide *g, lb_error *err)
{
	const int B = 8;
	int bw = (g->w + B - 1) / B, bh = (g->h + B - 1) / B;
	uint32_t side = 1, *bcount;
	uint32_t *where = m->cidx;	/* seed j -> raster pixel, scratch */
	int j = 0;
	uint64_t seen = 0;

	while (side < (uint32_t)bw || side < (uint32_t)bh)
		side *= 2;
	bcount = calloc((size_t)bw * bh, sizeof(uint32_t));
	if (bcount == NULL)
		return lb_error_nomem(err, "clustering seeds");
	for (uint32_t i = 0; i < m->n; i++) {
		uint32_t p = g->fg[i];
		int x = (int)(p % (uint32_t)g->w), y = (int)(p / (uint32_t)g->w);

		bcount[(y / B) * bw + x / B]++;
	}
	for (uint64_t d = 0; d < (uint64_t)side * side && j < m->k; d++) {
		uint32_t bx, by, c;

		hilbert_d2xy(side, (uint32_t)d, &bx, &by);
		if (bx >= (uint32_t)bw || by >= (uint32_t)bh)
			continue;
		c = bcount[by * bw + bx];
		/* seed j sits at foreground rank floor((j + .5) n / k) */
		while (j < m->k) {
			uint64_t rank = ((uint64_t)(2 * j + 1) * m->n) / (2 * (uint64_t)m->k);
			uint64_t r;

			if (rank >= seen + c)
				break;
			r = rank - seen;
			/* the r-th foreground pixel of the block in raster order */
			for (int y = (int)by * B; y < (int)(by + 1) * B && y < g->h; y++)
				for (int x = (int)bx * B; x < (int)(bx + 1) * B && x < g->w; x++) {
					size_t i = (size_t)y * g->w + x;

					if (g->alpha[i] > 0.0f && r-- == 0)
						where[j] = (uint32_t)i;
				}
			j++;
		}
		seen += c;
	}
	free(bcount);
	m->k = j;
	/* centre features = the seed pixel's features; find them through
	 * the raster (m->pix maps tile order -> raster) */
	for (int c = 0; c < m->k; c++) {
		uint32_t p = where[c];
		int t = tile_of(m, p);

		for (uint32_t o = m->tstart[t]; o < m->tstart[t + 1]; o++)
			if (m->pix[o] == p) {
				for (int d = 0; d < 5; d++)
					m->c[d][c] = m->f[d][o];
				break;
			}
	}
	return 0;
}

/* Bucket the centres by the tile their position falls in (stable). */
static void
km_bucket(km *m)
{
	size_t ntiles = (size_t)m->tw * m->th;
	/* wp = 0: no position term, every centre in the first tile */
	float inv = m->pscale > 0.0f ? 1.0f / (m->pscale * (float)m->tile) : 0.0f;

	memset(m->cstart, 0, sizeof(uint32_t) * (ntiles + 1));
	for (int c = 0; c < m->k; c++) {
		float fx = m->c[3][c] * inv, fy = m->c[4][c] * inv;
		int tx = fx < (float)m->tw ? (int)fx : m->tw - 1;
		int ty = fy < (float)m->th ? (int)fy : m->th - 1;

		tx = tx < 0 ? 0 : tx >= m->tw ? m->tw - 1 : tx;
		ty = ty < 0 ? 0 : ty >= m->th ? m->th - 1 : ty;
		m->cand[c] = ty * m->tw + tx;
		m->cstart[ty * m->tw + tx + 1]++;
	}
	for (size_t t = 0; t < ntiles; t++)
		m->cstart[t + 1] += m->cstart[t];
	memcpy(m->ccur, m->cstart, sizeof(uint32_t) * ntiles);
	for (int c = 0; c < m->k; c++)
		m->cidx[m->ccur[m->cand[c]]++] = (uint32_t)c;
}

/* Squared distance from a point to an axis-aligned rectangle. */
static inline float
rect_d2(float x, float y, float x0, float y0, float x1, float y1)
{
	float dx = x < x0 ? x0 - x : x > x1 ? x - x1 : 0.0f;
	float dy = y < y0 ? y0 - y : y > y1 ? y - y1 : 0.0f;

	return dx * dx + dy * dy;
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

/* Index of the nearest of n (a multiple of KM_LANES) candidates, the
 * lowest on ties, with the squared distances of the nearest and the
 * second nearest. The SSE2 path evaluates the same expression in the same
 * order as the scalar one, so both give the same bits. */
static inline int
km_argmin(float *const cf[5], int n, float f0, float f1, float f2, float f3,
	  float f4, float *best, float *second)
{
	const float *restrict c0 = cf[0], *restrict c1 = cf[1];
	const float *restrict c2 = cf[2], *restrict c3 = cf[3];
	const float *restrict c4 = cf[4];
#ifdef __SSE2__
	const __m128 F0 = _mm_set1_ps(f0), F1 = _mm_set1_ps(f1);
	const __m128 F2 = _mm_set1_ps(f2), F3 = _mm_set1_ps(f3);
	const __m128 F4 = _mm_set1_ps(f4);
	__m128 bd = _mm_set1_ps(FLT_MAX), sd = bd;
	__m128i bi = _mm_setzero_si128(), idx = _mm_setr_epi32(0, 1, 2, 3);
	const __m128i four = _mm_set1_epi32(4);
	float vb[4], vs[4];
	int32_t ib[4];
	int bj;

	for (int j = 0; j < n; j += 4) {
		__m128 a = _mm_sub_ps(F0, _mm_loadu_ps(c0 + j));
		__m128 b = _mm_sub_ps(F1, _mm_loadu_ps(c1 + j));
		__m128 e = _mm_sub_ps(F2, _mm_loadu_ps(c2 + j));
		__m128 x = _mm_sub_ps(F3, _mm_loadu_ps(c3 + j));
		__m128 y = _mm_sub_ps(F4, _mm_loadu_ps(c4 + j));
		__m128 d = _mm_mul_ps(a, a);

		d = _mm_add_ps(d, _mm_mul_ps(b, b));
		d = _mm_add_ps(d, _mm_mul_ps(e, e));
		d = _mm_add_ps(d, _mm_mul_ps(x, x));
		d = _mm_add_ps(d, _mm_mul_ps(y, y));
		/* per lane: strictly smaller replaces the best (so the lowest
		 * index of a lane wins ties); the loser feeds the second */
		__m128 lt = _mm_cmplt_ps(d, bd);
		sd = _mm_min_ps(sd, _mm_max_ps(d, bd));
		bd = _mm_min_ps(bd, d);
		bi = _mm_or_si128(_mm_and_si128(_mm_castps_si128(lt), idx),
				  _mm_andnot_si128(_mm_castps_si128(lt), bi));
		idx = _mm_add_epi32(idx, four);
	}
	_mm_storeu_ps(vb, bd);
	_mm_storeu_ps(vs, sd);
	_mm_storeu_si128((__m128i *)ib, bi);
	bj = 0;
	for (int l = 1; l < 4; l++)
		if (vb[l] < vb[bj] || (vb[l] == vb[bj] && ib[l] < ib[bj]))
			bj = l;
	*best = vb[bj];
	*second = FLT_MAX;
	for (int l = 0; l < 4; l++) {
		float c = l == bj ? vs[l] : vb[l];

		if (c < *second)
			*second = c;
	}
	return ib[bj];
#else
	float bd = FLT_MAX, sd = FLT_MAX;
	int bj = 0;

	for (int j = 0; j < n; j++) {
		float a = f0 - c0[j], b = f1 - c1[j], e = f2 - c2[j];
		float x = f3 - c3[j], y = f4 - c4[j];
		float d = a * a + b * b + e * e + x * x + y * y;

		if (d < bd) {
			sd = bd;
			bd = d;
			bj = j;
		} else if (d < sd) {
			sd = d;
		}
	}
	*best = bd;
	*second = sd;
	return bj;
#endif
}

/* Move pixel o's features from cluster `from` (-1: none) to `to` in the
 * running sums. */
static inline void
km_move(km *m, uint32_t o, int from, int to)
{
	double *a = m->sum + (size_t)to * 5;

	for (int d = 0; d < 5; d++)
		a[d] += m->f[d][o];
	m->cnt[to]++;
	if (from >= 0) {
		double *b = m->sum + (size_t)from * 5;

		for (int d = 0; d < 5; d++)
			b[d] -= m->f[d][o];
		m->cnt[from]--;
	}
}

/* Assign every `step`-th pixel of each tile to its nearest centre, exactly:
 * a centre whose position alone is farther from the tile than the worst
 * current distance of the tile's pixels cannot win. Pixels whose bounds
 * (Hamerly's: an upper bound on the distance to their own centre, a lower
 * bound on every other, both moved by the centres' drift) prove the label
 * cannot change are skipped. Every pixel visited here must have been
 * visited by the previous pass too, or have no bounds yet. Returns the
 * number of labels that changed. */
static uint64_t
km_assign(km *m, uint32_t step)
{
	uint64_t changed = 0;
	float cell = m->pscale * (float)m->tile;

	km_bucket(m);
	for (int ty = 0; ty < m->th; ty++)
		for (int tx = 0; tx < m->tw; tx++) {
			int t = ty * m->tw + tx;
			uint32_t o0 = m->tstart[t], o1 = m->tstart[t + 1], ntodo = 0;
			float x0 = (float)(tx * m->tile) * m->pscale;
			float y0 = (float)(ty * m->tile) * m->pscale;
			float x1 = (float)((tx + 1) * m->tile) * m->pscale;
			float y1 = (float)((ty + 1) * m->tile) * m->pscale;
			float ub = 0.0f, rub;
			int ref = -1, nc = 0, R;

			for (uint32_t o = o0; o < o1; o += step) {
				int c = m->lab[o];
				float d;

				if (c >= 0 && m->lb[o] >= 0.0f) {
					float u = m->ub[o] + m->drift[c];
					float l = m->lb[o] - m->maxdrift;

					if (u < l) {
						m->ub[o] = u;
						m->lb[o] = l;
						continue;
					}
					d = d2_pc(m, o, c);
					m->ub[o] = sqrtf(d);
					if (m->ub[o] < l) {
						m->lb[o] = l;
						continue;
					}
				} else {
					if (c < 0) {
						if (ref < 0)
							ref = km_nearest_spatial(m, (x0 + x1) * 0.5f,
										 (y0 + y1) * 0.5f, tx, ty);
						c = ref;
					}
					d = d2_pc(m, o, c);
				}
				m->todo[ntodo++] = o;
				if (d > ub)
					ub = d;
			}
			if (ntodo == 0)
				continue;
			/* a little slack so rounding cannot drop the true winner */
			ub = ub * 1.0001f + 1e-12f;
			rub = sqrtf(ub);
			/* rings of tiles to search; all of them when the position
			 * term is (nearly) zero */
			if (rub < cell * (float)(m->tw + m->th))
				R = (int)ceilf(rub / cell) + 1;
			else
				R = m->tw + m->th;
			for (int y = ty - R; y <= ty + R; y++) {
				if (y < 0 || y >= m->th)
					continue;
				for (int x = tx - R; x <= tx + R; x++) {
					if (x < 0 || x >= m->tw)
						continue;
					int u = y * m->tw + x;

					for (uint32_t i = m->cstart[u]; i < m->cstart[u + 1]; i++) {
						int c = (int)m->cidx[i];

						if (rect_d2(m->c[3][c], m->c[4][c], x0, y0, x1, y1) <= ub)
							m->cand[nc++] = c;
					}
				}
			}
			/* ascending index: ties go to the lowest, as a full scan would
			 * (insertion sort: the lists are short and nearly sorted) */
			for (int j = 1; j < nc; j++) {
				int32_t v = m->cand[j];
				int i = j - 1;

				while (i >= 0 && m->cand[i] > v) {
					m->cand[i + 1] = m->cand[i];
					i--;
				}
				m->cand[i + 1] = v;
			}
			for (int j = 0; j < nc; j++)
				for (int d = 0; d < 5; d++)
					m->cf[d][j] = m->c[d][m->cand[j]];
			/* pad to a multiple of KM_LANES with far-away centres so the
			 * distance loop has no remainder and vectorises */
			int ncp = (nc + KM_LANES - 1) / KM_LANES * KM_LANES;

			for (int j = nc; j < ncp; j++)
				for (int d = 0; d < 5; d++)
					m->cf[d][j] = 1e18f;
			for (uint32_t i = 0; i < ntodo; i++) {
				uint32_t o = m->todo[i];
				float bd, sd;
				int bj = km_argmin(m->cf, ncp, m->f[0][o], m->f[1][o],
						   m->f[2][o], m->f[3][o], m->f[4][o],
						   &bd, &sd);

				/* centres left out are farther than sqrt(ub) */
				m->ub[o] = sqrtf(bd);
				sd = sqrtf(sd);
				m->lb[o] = sd < rub ? sd : rub;
				if (m->lab[o] != m->cand[bj]) {
					if (m->sum_step == step)
						km_move(m, o, m->lab[o], m->cand[bj]);
					m->lab[o] = m->cand[bj];
					changed++;
				}
			}
		}
	return changed;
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
		for (size_t t = 0; t < (size_t)m->tw * m->th; t++)
			for (uint32_t o = m->tstart[t]; o < m->tstart[t + 1]; o += step)
				if (m->lab[o] >= 0)
					km_move(m, o, -1, m->lab[o]);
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
 * rest renumbered in order; the inertia from the same sums. */
static lb_clustering *
km_result(km *m, const lb_guide *g, const float *nrm, lb_error *err)
{
	lb_clustering *out = calloc(1, sizeof *out);
	size_t npx = (size_t)g->w * g->h;
	int32_t *remap = NULL;
	double *acc = NULL;
	int k = 0;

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
	for (uint32_t j = 0; j < g->nfg; j++) {
		uint32_t p = g->fg[j];
		int c = out->labels[p];
		const float *v = nrm + (size_t)p * 3;
		double *a = acc + (size_t)c * 5;

		m->cnt[c]++;
		a[0] += v[0];
		a[1] += v[1];
		a[2] += v[2];
		a[3] += (double)(p % (uint32_t)g->w) + 0.5;
		a[4] += (double)(p / (uint32_t)g->w) + 0.5;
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

lb_clustering *
lb_cluster(const lb_guide *g, const float *nrm, int k, double wp,
	   const lb_kmeans_opts *opts, lb_error *err)
{
	km m;
	lb_clustering *out = NULL;
	int max_iter = opts && opts->max_iter > 0 ? opts->max_iter : KM_DEFAULT_MAX_ITER;
	int exact = opts && opts->exact;
	int it = 0;

	memset(&m, 0, sizeof m);
	if (g->nfg == 0) {
		lb_error_set(err, LB_EINVAL, "normals",
			     "normals: the normal map has no foreground pixel");
		return NULL;
	}
	if (k < 1) {
		lb_error_set(err, LB_EINVAL, "params.k", "params.k: must be at least 1");
		return NULL;
	}
	if ((uint32_t)k > g->nfg)
		k = (int)g->nfg;
	if (km_alloc(&m, g, k, err) < 0)
		goto out;
	km_features(&m, g, nrm, wp);
	if (km_seed(&m, g, err) < 0)
		goto out;
	for (uint32_t o = 0; o < m.n; o++) {
		m.lab[o] = -1;
		m.lb[o] = -1.0f;
	}
	if (exact) {
		max_iter = opts->max_iter > 0 ? opts->max_iter : 1000;
		while (it < max_iter) {
			uint64_t ch = km_assign(&m, 1);

			it++;
			if (ch == 0)
				break;
			km_update(&m, 1);
		}
	} else {
		/* Coarse to fine: Lloyd on 1/16, then 1/4 of the pixels (while a
		 * cluster still gets >= KM_MIN_SAMPLE of them) until few labels
		 * change, then on all of them; the last assignment is exact. */
		uint32_t step = 1;
		int budget[3] = { 24, 12, 0 }, level = 0;

		while (step < 16 && m.n / (step * 4) >= KM_MIN_SAMPLE * (uint32_t)m.k)
			step *= 4;
		level = step == 16 ? 0 : step == 4 ? 1 : 2;
		for (; step > 1; step /= 4, level++) {
			for (int i = 0; i < budget[level] && it < max_iter - 2; i++) {
				uint64_t ch = km_assign(&m, step);

				it++;
				km_update(&m, step);
				if (ch * 200 <= (uint64_t)m.n / step)
					break;
			}
		}
		for (int i = 0; i < KM_FULL_PASSES && it < max_iter; i++) {
			uint64_t ch = km_assign(&m, 1);

			it++;
			if (ch * 1000 <= (uint64_t)m.n)
				break;
			km_update(&m, 1);
		}
	}
	out = km_result(&m, g, nrm, err);
	if (out != NULL) {
		out->iterations = it;
		out->inertia = lb_clustering_inertia(g, nrm, wp, out);
	}
out:
	km_free(&m);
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
