/* The exact search of the k-means driver (kmeans.c): a tile's pixels
 * against the centres near it, SIMD distances (SSE2, or AVX2 when the CPU
 * has it: the same bits, lane by lane, no FMA) with the lowest index
 * winning ties, as in a full scan. */
#include "kmeans_int.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>

#ifdef __SSE2__
#include <emmintrin.h>
#endif
/* an AVX2 search too, chosen at run time */
#if defined(__GNUC__) && defined(__x86_64__)
#include <immintrin.h>
#define KM_AVX2 1
#endif

#define KM_CHUNK 64	/* pixels a search copies out at a time (a
			 * multiple of the SIMD width, 8) */

/* Index of the lowest set bit of x != 0. */
static inline int
km_ctz64(uint64_t x)
{
#if defined(__GNUC__)
	return __builtin_ctzll(x);
#else
	int n = 0;

	while ((x & 1) == 0) {
		x >>= 1;
		n++;
	}
	return n;
#endif
}

/* Squared distance from a point to an axis-aligned rectangle; the same
 * bits as the case analysis, without branches. */
static inline float
rect_d2(float x, float y, float x0, float y0, float x1, float y1)
{
	float dx = x0 - x > x - x1 ? x0 - x : x - x1;
	float dy = y0 - y > y - y1 ? y0 - y : y - y1;

	dx = dx > 0.0f ? dx : 0.0f;
	dy = dy > 0.0f ? dy : 0.0f;
	return dx * dx + dy * dy;
}

/* For each of the np pixels (a multiple of 4; features pf) the nearest of
 * the nc candidates (features cf): its index into them, the lowest on
 * ties, and the squared distances to it and to the second nearest. The
 * SSE2 path takes 4 pixels at a time against one candidate (no reduction
 * across lanes) and evaluates the same expression in the same order as the
 * scalar one, so both give the same bits. */
static void
km_argmin(float *const cf[5], int nc, float pf[5][KM_CHUNK], uint32_t np,
	  int32_t *bj, float *bd, float *sd)
{
	const float *restrict c0 = cf[0], *restrict c1 = cf[1];
	const float *restrict c2 = cf[2], *restrict c3 = cf[3];
	const float *restrict c4 = cf[4];
#ifdef __SSE2__
	const __m128i one = _mm_set1_epi32(1);

	for (uint32_t i = 0; i < np; i += 4) {
		const __m128 P0 = _mm_loadu_ps(pf[0] + i), P1 = _mm_loadu_ps(pf[1] + i);
		const __m128 P2 = _mm_loadu_ps(pf[2] + i), P3 = _mm_loadu_ps(pf[3] + i);
		const __m128 P4 = _mm_loadu_ps(pf[4] + i);
		__m128 b = _mm_set1_ps(FLT_MAX), s = b;
		__m128i bi = _mm_setzero_si128(), idx = bi;

		for (int j = 0; j < nc; j++) {
			__m128 a = _mm_sub_ps(P0, _mm_set1_ps(c0[j]));
			__m128 v = _mm_sub_ps(P1, _mm_set1_ps(c1[j]));
			__m128 e = _mm_sub_ps(P2, _mm_set1_ps(c2[j]));
			__m128 x = _mm_sub_ps(P3, _mm_set1_ps(c3[j]));
			__m128 y = _mm_sub_ps(P4, _mm_set1_ps(c4[j]));
			__m128 d = _mm_mul_ps(a, a);

			d = _mm_add_ps(d, _mm_mul_ps(v, v));
			d = _mm_add_ps(d, _mm_mul_ps(e, e));
			d = _mm_add_ps(d, _mm_mul_ps(x, x));
			d = _mm_add_ps(d, _mm_mul_ps(y, y));
			/* strictly smaller replaces the best (so the lowest
			 * index wins ties); the loser feeds the second */
			__m128 lt = _mm_cmplt_ps(d, b);
			s = _mm_min_ps(s, _mm_max_ps(d, b));
			b = _mm_min_ps(b, d);
			bi = _mm_or_si128(_mm_and_si128(_mm_castps_si128(lt), idx),
					  _mm_andnot_si128(_mm_castps_si128(lt), bi));
			idx = _mm_add_epi32(idx, one);
		}
		_mm_storeu_ps(bd + i, b);
		_mm_storeu_ps(sd + i, s);
		_mm_storeu_si128((__m128i *)(bj + i), bi);
	}
#else
	for (uint32_t i = 0; i < np; i++) {
		float b = FLT_MAX, s = FLT_MAX;
		int32_t bi = 0;

		for (int j = 0; j < nc; j++) {
			float a = pf[0][i] - c0[j], v = pf[1][i] - c1[j];
			float e = pf[2][i] - c2[j], x = pf[3][i] - c3[j];
			float y = pf[4][i] - c4[j];
			float d = a * a + v * v + e * e + x * x + y * y;

			if (d < b) {
				s = b;
				b = d;
				bi = j;
			} else if (d < s) {
				s = d;
			}
		}
		bd[i] = b;
		sd[i] = s;
		bj[i] = bi;
	}
#endif
}

#ifdef KM_AVX2
/* km_argmin 8 pixels at a time (np a multiple of 8): the same operations
 * lane by lane (no FMA), so the same bits. */
__attribute__((target("avx2"))) static void
km_argmin_avx2(float *const cf[5], int nc, float pf[5][KM_CHUNK], uint32_t np,
	       int32_t *bj, float *bd, float *sd)
{
	const float *restrict c0 = cf[0], *restrict c1 = cf[1];
	const float *restrict c2 = cf[2], *restrict c3 = cf[3];
	const float *restrict c4 = cf[4];
	const __m256i one = _mm256_set1_epi32(1);

	for (uint32_t i = 0; i < np; i += 8) {
		const __m256 P0 = _mm256_loadu_ps(pf[0] + i), P1 = _mm256_loadu_ps(pf[1] + i);
		const __m256 P2 = _mm256_loadu_ps(pf[2] + i), P3 = _mm256_loadu_ps(pf[3] + i);
		const __m256 P4 = _mm256_loadu_ps(pf[4] + i);
		__m256 b = _mm256_set1_ps(FLT_MAX), s = b;
		__m256i bi = _mm256_setzero_si256(), idx = bi;

		for (int j = 0; j < nc; j++) {
			__m256 a = _mm256_sub_ps(P0, _mm256_broadcast_ss(c0 + j));
			__m256 v = _mm256_sub_ps(P1, _mm256_broadcast_ss(c1 + j));
			__m256 e = _mm256_sub_ps(P2, _mm256_broadcast_ss(c2 + j));
			__m256 x = _mm256_sub_ps(P3, _mm256_broadcast_ss(c3 + j));
			__m256 y = _mm256_sub_ps(P4, _mm256_broadcast_ss(c4 + j));
			__m256 d = _mm256_mul_ps(a, a);

			d = _mm256_add_ps(d, _mm256_mul_ps(v, v));
			d = _mm256_add_ps(d, _mm256_mul_ps(e, e));
			d = _mm256_add_ps(d, _mm256_mul_ps(x, x));
			d = _mm256_add_ps(d, _mm256_mul_ps(y, y));
			__m256 lt = _mm256_cmp_ps(d, b, _CMP_LT_OQ);
			s = _mm256_min_ps(s, _mm256_max_ps(d, b));
			b = _mm256_min_ps(b, d);
			bi = _mm256_castps_si256(_mm256_blendv_ps(_mm256_castsi256_ps(bi),
								  _mm256_castsi256_ps(idx), lt));
			idx = _mm256_add_epi32(idx, one);
		}
		_mm256_storeu_ps(bd + i, b);
		_mm256_storeu_ps(sd + i, s);
		_mm256_storeu_si256((__m256i *)(bj + i), bi);
	}
}
#endif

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

/* Pixel o's search result: its label c and bounds (ub, lb), the running
 * sums moved when they are kept at this step; 1 when its label changed. */
static inline uint64_t
km_take(km *m, uint32_t o, int c, float ub, float lb, uint32_t step)
{
	m->ub[o] = ub;
	m->lb[o] = lb;
	if (m->lab[o] == c)
		return 0;
	if (m->sum_step == step)
		km_move(m, o, m->lab[o], c);
	m->lab[o] = c;
	return 1;
}

/* The candidates marked in m->cmask into m->cand and m->cf, in ascending
 * index (so ties go to the lowest, as in a full scan), clearing the
 * mask; returns their number. */
static int
km_gather(km *m)
{
	int nc = 0;

	for (int w = 0; w < (m->k + 63) / 64; w++) {
		uint64_t bits = m->cmask[w];

		m->cmask[w] = 0;
		while (bits != 0) {
			int c = w * 64 + km_ctz64(bits);

			bits &= bits - 1;
			m->cand[nc] = c;
			for (int d = 0; d < 5; d++)
				m->cf[d][nc] = m->c[d][c];
			nc++;
		}
	}
	return nc;
}

/* The nearest of the nc candidates (m->cf) to each of the nb <= KM_CHUNK
 * pixels at offsets os: their features copied out, padded to a multiple
 * of the SIMD width with the last one, then the SIMD argmin (bj, bd, sd
 * as km_argmin's). */
static void
km_chunk_argmin(const km *m, int nc, const uint32_t *os, uint32_t nb,
		int32_t *bj, float *bd, float *sd)
{
	float pf[5][KM_CHUNK];
	uint32_t lanes = m->avx2 ? 8 : 4;
	uint32_t np = (nb + lanes - 1) / lanes * lanes;

	for (uint32_t i = 0; i < np; i++) {
		uint32_t o = os[i < nb ? i : nb - 1];

		for (int d = 0; d < 5; d++)
			pf[d][i] = m->f[d][o];
	}
#ifdef KM_AVX2
	if (m->avx2)
		km_argmin_avx2(m->cf, nc, pf, np, bj, bd, sd);
	else
#endif
		km_argmin(m->cf, nc, pf, np, bj, bd, sd);
}

/* lb_km_search at wp = 0 with the grid over normal space (kmeans_index.c;
 * `ub` unused): the pixels grouped by the cell of their normal, each group
 * against the centres near its box of normals, within the largest squared
 * distance of one of its pixels to its current centre (for pixels without
 * one, the first pass, to the centre nearest to the group's first pixel,
 * lb_km_index_near). The results are applied in the pixels' order in
 * m->todo, as the tile search applies them, so that the running sums
 * take the same additions in the same order. */
static uint64_t
km_search_index(km *m, int t, uint32_t ntodo, uint32_t step)
{
	uint64_t changed = 0, *key = m->gkey;
	float bd[KM_CHUNK], sd[KM_CHUNK];
	int32_t bj[KM_CHUNK];
	/* a group's box: 1.5 cells' side at most along each axis */
	float span = 1.5f / m->ginv;

	uint32_t o0 = m->tstart[t], cnt = m->tstart[t + 1] - o0, nk = 0;

	/* sorted by the Morton code of the pixel's cell (neighbours in the
	 * order are near in normal space), then rank in m->todo: the tile's
	 * order (lb_km_index_init) less the pixels not to search */
	for (uint32_t i = 0; i < ntodo; i++)
		m->gpos[m->todo[i] - o0] = i + 1;
	for (uint32_t j = 0; j < cnt; j++) {
		uint32_t r = m->tord[o0 + j], i = m->gpos[r];

		m->gpos[r] = 0;
		key[nk] = (uint64_t)m->pkey[o0 + r] << 32 | (i - 1);
		nk += i > 0;
	}
	for (uint32_t g0 = 0, g1; g0 < ntodo; g0 = g1) {
		float lo[3] = { FLT_MAX, FLT_MAX, FLT_MAX };
		float hi[3] = { -FLT_MAX, -FLT_MAX, -FLT_MAX };
		float u = 0.0f, rub;
		int ref = -1, nc;

		/* a group: the next pixels in the order while their box
		 * stays within `span` */
		for (g1 = g0; g1 < ntodo; g1++) {
			uint32_t o = m->todo[(uint32_t)key[g1]];
			int c = m->lab[o], wide = 0;
			float a, b, e, d, l[3], h[3];

			for (int j = 0; j < 3; j++) {
				float v = m->f[j][o];

				l[j] = v < lo[j] ? v : lo[j];
				h[j] = v > hi[j] ? v : hi[j];
				wide |= h[j] - l[j] > span;
			}
			if (wide && g1 > g0)
				break;
			for (int j = 0; j < 3; j++) {
				lo[j] = l[j];
				hi[j] = h[j];
			}
			if (c < 0) {
				if (ref < 0)
					ref = lb_km_index_near(m, o);
				c = ref;
			}
			/* the search's distance: (x, y) are 0 at wp = 0 */
			a = m->f[0][o] - m->c[0][c];
			b = m->f[1][o] - m->c[1][c];
			e = m->f[2][o] - m->c[2][c];
			d = a * a + b * b + e * e;
			u = d > u ? d : u;
		}
		/* the slack of the tile search */
		u = u * 1.0001f + 1e-12f;
		rub = sqrtf(u);
		nc = lb_km_index_mark(m, lo, hi, u);
		for (int j = 0; j < nc; j++)
			for (int d = 0; d < 5; d++)
				m->cf[d][j] = m->c[d][m->cand[j]];
		for (uint32_t i0 = g0; i0 < g1; i0 += KM_CHUNK) {
			uint32_t nb = g1 - i0 < KM_CHUNK ? g1 - i0 : KM_CHUNK;
			uint32_t os[KM_CHUNK];

			for (uint32_t i = 0; i < nb; i++)
				os[i] = m->todo[(uint32_t)key[i0 + i]];
			km_chunk_argmin(m, nc, os, nb, bj, bd, sd);
			for (uint32_t i = 0; i < nb; i++) {
				uint32_t r = (uint32_t)key[i0 + i];
				float s = sqrtf(sd[i]);

				m->glab[r] = m->cand[bj[i]];
				m->gub[r] = sqrtf(bd[i]);
				/* centres left out are farther than sqrt(u) */
				m->glb[r] = s < rub ? s : rub;
			}
		}
	}
	for (uint32_t i = 0; i < ntodo; i++)
		changed += km_take(m, m->todo[i], m->glab[i], m->gub[i],
				   m->glb[i], step);
	return changed;
}

uint64_t
lb_km_search(km *m, int tx, int ty, uint32_t ntodo, float ub, uint32_t step)
{
	uint64_t changed = 0;
	float cell = m->pscale * (float)m->tile;
	float x0 = (float)(tx * m->tile) * m->pscale;
	float y0 = (float)(ty * m->tile) * m->pscale;
	float x1 = (float)((tx + 1) * m->tile) * m->pscale;
	float y1 = (float)((ty + 1) * m->tile) * m->pscale;
	float bd[KM_CHUNK], sd[KM_CHUNK], rub;
	int32_t bj[KM_CHUNK];
	int nc, R, xlo, xhi, ylo, yhi;

	if (m->ng > 0)
		return km_search_index(m, ty * m->tw + tx, ntodo, step);
	/* a little slack so rounding cannot drop the true winner */
	ub = ub * 1.0001f + 1e-12f;
	rub = sqrtf(ub);
	/* rings of tiles to search; all of them when the position term is
	 * (nearly) zero */
	if (rub < cell * (float)(m->tw + m->th))
		R = (int)ceilf(rub / cell) + 1;
	else
		R = m->tw + m->th;
	xlo = tx - R > 0 ? tx - R : 0;
	xhi = tx + R < m->tw - 1 ? tx + R : m->tw - 1;
	ylo = ty - R > 0 ? ty - R : 0;
	yhi = ty + R < m->th - 1 ? ty + R : m->th - 1;
	/* the candidates as a set of centre indices: a row of tiles' centres
	 * are contiguous in cidx */
	for (int y = ylo; y <= yhi; y++) {
		uint32_t i1 = m->cstart[y * m->tw + xhi + 1];

		for (uint32_t i = m->cstart[y * m->tw + xlo]; i < i1; i++) {
			uint32_t c = m->cidx[i];
			int in = rect_d2(m->c[3][c], m->c[4][c], x0, y0, x1, y1) <= ub;

			m->cmask[c / 64] |= (uint64_t)in << (c % 64);
		}
	}
	nc = km_gather(m);
	/* KM_CHUNK pixels at a time */
	for (uint32_t i0 = 0; i0 < ntodo; i0 += KM_CHUNK) {
		uint32_t nb = ntodo - i0 < KM_CHUNK ? ntodo - i0 : KM_CHUNK;

		km_chunk_argmin(m, nc, m->todo + i0, nb, bj, bd, sd);
		for (uint32_t i = 0; i < nb; i++) {
			uint32_t o = m->todo[i0 + i];
			int c = m->cand[bj[i]];
			float s = sqrtf(sd[i]);

			/* centres left out are farther than sqrt(ub) */
			changed += km_take(m, o, c, sqrtf(bd[i]),
					   s < rub ? s : rub, step);
		}
	}
	return changed;
}

int
lb_km_search_avx2(void)
{
#ifdef KM_AVX2
	return __builtin_cpu_supports("avx2");
#else
	return 0;
#endif
}
