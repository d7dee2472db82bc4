/* The k-means driver's index of the centres for wp = 0 (kmeans.c): with
 * no position term every centre would fall in one tile, and every search
 * would test all of them. The features are then the normals' (n + 1)/2 in
 * [0, 1]^3 (near the sphere of radius 1/2 about the cube's centre), so the
 * centres are bucketed by a grid of cells over that cube instead; a tile's
 * pixels test the centres of the cells near their own box of normals, and
 * the Hamerly bounds move by the drift of the centres in the cells near
 * that box, as the position tiles do for wp > 0. The search stays exact:
 * a centre is left out only when its distance to the box, computed so
 * that it is never above the distance the search computes to any pixel in
 * the box, is above the bound. */
#include "kmeans_int.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#ifdef __SSE2__
#include <emmintrin.h>
#endif

/* Centres per cell of the shell, about: few cells to visit, few centres
 * in each. */
#define KM_INDEX_PER_CELL 4.0
#define KM_INDEX_MAX_CELLS 64	/* per axis */

static int
cmp_u64(const void *a, const void *b)
{
	uint64_t x = *(const uint64_t *)a, y = *(const uint64_t *)b;

	return (x > y) - (x < y);
}

static inline int
km_cell1(const km *m, float x)
{
	int c = (int)(x * m->ginv);

	return c < 0 ? 0 : c >= m->ng ? m->ng - 1 : c;
}

int
lb_km_index_init(km *m)
{
	size_t ntiles = (size_t)m->tw * m->th, ncells;
	uint32_t most = 1;
	/* the shell (a hemisphere of radius 1/2 for view-space normals, area
	 * pi/2) cut into cells of side 1/ng holds about 1.5 (pi/2) ng^2 of
	 * them */
	double ng = ceil(sqrt((double)m->k / KM_INDEX_PER_CELL / (1.5 * M_PI / 2.0)));

	m->ng = ng < 1.0 ? 1 : ng > KM_INDEX_MAX_CELLS ? KM_INDEX_MAX_CELLS : (int)ng;
	m->ginv = (float)m->ng;
	ncells = (size_t)m->ng * m->ng * m->ng;
	m->gstart = malloc(sizeof(uint32_t) * (ncells + 1));
	m->gcur = malloc(sizeof(uint32_t) * ncells);
	m->gdrift = malloc(sizeof(float) * ncells);
	m->gtmp = malloc(sizeof(float) * ncells);
	m->tbox = malloc(sizeof(float) * 6 * ntiles);
	m->tcap = malloc(sizeof(float) * ntiles);
	for (size_t t = 0; t < ntiles; t++)
		if (m->tstart[t + 1] - m->tstart[t] > most)
			most = m->tstart[t + 1] - m->tstart[t];
	m->gkey = malloc(sizeof(uint64_t) * most);
	/* 3 more: a 4-wide load at the end of the list */
	for (int d = 0; d < 3; d++)
		m->gc[d] = calloc((size_t)m->k + 3, sizeof(float));
	m->pkey = malloc(sizeof(uint32_t) * m->n);
	m->tord = malloc(sizeof(uint32_t) * m->n);
	m->gpos = malloc(sizeof(uint32_t) * most);
	m->glab = malloc(sizeof(int32_t) * most);
	m->gub = malloc(sizeof(float) * most);
	m->glb = malloc(sizeof(float) * most);
	if (!m->gstart || !m->gcur || !m->gdrift || !m->gtmp || !m->tbox || !m->tcap ||
	    !m->gkey || !m->pkey || !m->tord || !m->gpos || !m->gc[0] || !m->gc[1] || !m->gc[2] || !m->glab || !m->gub || !m->glb)
		return -1;
	/* every pixel's cell, as the Morton code of its three indices */
	for (uint32_t o = 0; o < m->n; o++) {
		uint32_t g = 0;

		for (int d = 0; d < 3; d++) {
			uint32_t c = (uint32_t)km_cell1(m, m->f[d][o]);

			for (int b = 0; b < 6; b++)
				g |= ((c >> b) & 1u) << (3 * b + d);
		}
		m->pkey[o] = g;
	}
	/* every tile's ranks in the order of their cells' codes (then rank),
	 * which a search walks rather than sorting its pixels */
	for (size_t t = 0; t < ntiles; t++) {
		uint32_t o0 = m->tstart[t], cnt = m->tstart[t + 1] - o0;

		for (uint32_t r = 0; r < cnt; r++)
			m->gkey[r] = (uint64_t)m->pkey[o0 + r] << 32 | r;
		qsort(m->gkey, cnt, sizeof(uint64_t), cmp_u64);
		for (uint32_t r = 0; r < cnt; r++) {
			m->tord[o0 + r] = (uint32_t)m->gkey[r];
			m->gpos[r] = 0;
		}
	}
	for (size_t t = 0; t < ntiles; t++) {
		float *b = m->tbox + t * 6;

		for (int d = 0; d < 3; d++) {
			b[d] = FLT_MAX;
			b[3 + d] = -FLT_MAX;
		}
		for (uint32_t o = m->tstart[t]; o < m->tstart[t + 1]; o++)
			for (int d = 0; d < 3; d++) {
				float v = m->f[d][o];

				b[d] = v < b[d] ? v : b[d];
				b[3 + d] = v > b[3 + d] ? v : b[3 + d];
			}
	}
	return 0;
}

/* dst = the max of src over D cells either side along one axis (stride
 * s, n cells along it) of the ng^3 grid. */
static void
km_max_filter(const km *m, const float *src, float *dst, size_t s)
{
	const int D = KM_DRIFT_RINGS, n = m->ng;
	size_t ncells = (size_t)n * n * n;

	for (size_t i = 0; i < ncells; i++) {
		int a = (int)(i / s % (size_t)n);
		float v = 0.0f;

		for (int j = a - D; j <= a + D; j++)
			if (j >= 0 && j < n) {
				float u = src[i + (size_t)(j - a) * s];

				v = u > v ? u : v;
			}
		dst[i] = v;
	}
}

void
lb_km_index_bucket(km *m)
{
	const int D = KM_DRIFT_RINGS, n = m->ng;
	size_t ncells = (size_t)n * n * n, ntiles = (size_t)m->tw * m->th;
	uint32_t *cell = (uint32_t *)m->cand;	/* scratch: centre -> cell */

	memset(m->gstart, 0, sizeof(uint32_t) * (ncells + 1));
	memset(m->gdrift, 0, sizeof(float) * ncells);
	for (int c = 0; c < m->k; c++) {
		size_t g = ((size_t)km_cell1(m, m->c[2][c]) * n +
			    (size_t)km_cell1(m, m->c[1][c])) * n +
			   (size_t)km_cell1(m, m->c[0][c]);

		cell[c] = (uint32_t)g;
		m->gstart[g + 1]++;
		if (m->drift[c] > m->gdrift[g])
			m->gdrift[g] = m->drift[c];
	}
	for (size_t g = 0; g < ncells; g++)
		m->gstart[g + 1] += m->gstart[g];
	memcpy(m->gcur, m->gstart, sizeof(uint32_t) * ncells);
	for (int c = 0; c < m->k; c++) {
		uint32_t i = m->gcur[cell[c]]++;

		m->cidx[i] = (uint32_t)c;
		for (int d = 0; d < 3; d++)
			m->gc[d][i] = m->c[d][c];
	}
	/* the drift within D cells: x, then y, then z */
	km_max_filter(m, m->gdrift, m->gtmp, 1);
	km_max_filter(m, m->gtmp, m->gdrift, (size_t)n);
	km_max_filter(m, m->gdrift, m->gtmp, (size_t)n * n);
	for (size_t t = 0; t < ntiles; t++) {
		const float *b = m->tbox + t * 6;
		int lo[3], hi[3], all = 1;
		float v = 0.0f;

		if (m->tstart[t + 1] == m->tstart[t])
			continue;
		for (int d = 0; d < 3; d++) {
			lo[d] = km_cell1(m, b[d]);
			hi[d] = km_cell1(m, b[3 + d]);
			all &= lo[d] - D <= 0 && hi[d] + D >= n - 1;
		}
		for (int z = lo[2]; z <= hi[2]; z++)
			for (int y = lo[1]; y <= hi[1]; y++) {
				const float *row = m->gtmp + ((size_t)z * n + y) * n;

				for (int x = lo[0]; x <= hi[0]; x++)
					v = row[x] > v ? row[x] : v;
			}
		m->tdrift[t] = v;
		/* a centre bucketed more than D cells from the box's cells
		 * along an axis is more than D cells from the box (less a
		 * margin for the rounding of the bucketing) */
		m->tcap[t] = all ? FLT_MAX : (float)D / m->ginv * 0.999f;
	}
}

static inline float
km_d2(const km *m, uint32_t o, int c)
{
	float a = m->f[0][o] - m->c[0][c], b = m->f[1][o] - m->c[1][c];
	float e = m->f[2][o] - m->c[2][c];

	return a * a + b * b + e * e;
}

int
lb_km_index_near(const km *m, uint32_t o)
{
	const int n = m->ng;
	int p[3], best = 0, found = 0;
	float bd = FLT_MAX, cw = 1.0f / m->ginv;

	for (int d = 0; d < 3; d++)
		p[d] = km_cell1(m, m->f[d][o]);
	for (int r = 0; r < n; r++) {
		float gap = (float)(r - 1) * cw;

		/* a start, not the nearest: the ring after the first one
		 * that holds a centre is enough */
		if (bd < FLT_MAX && (found++ > 0 || (r > 1 && gap * gap > bd)))
			break;
		for (int z = p[2] - r; z <= p[2] + r; z++) {
			if (z < 0 || z >= n)
				continue;
			for (int y = p[1] - r; y <= p[1] + r; y++) {
				int edge = abs(z - p[2]) == r || abs(y - p[1]) == r;

				if (y < 0 || y >= n)
					continue;
				for (int x = p[0] - r; x <= p[0] + r;
				     x += edge || x == p[0] + r ? 1 : 2 * r) {
					size_t g = ((size_t)z * n + y) * n;

					if (x < 0 || x >= n)
						continue;
					g += (size_t)x;
					for (uint32_t i = m->gstart[g]; i < m->gstart[g + 1]; i++) {
						int c = (int)m->cidx[i];
						float dd = km_d2(m, o, c);

						if (dd < bd) {
							bd = dd;
							best = c;
						}
					}
				}
			}
		}
	}
	return best;
}

int
lb_km_index_mark(km *m, const float lo[3], const float hi[3], float u)
{
	int nc = 0;

	const int n = m->ng;
	/* cells beyond this reach of the box hold no centre within u of it
	 * (a margin for the rounding of the bucketing) */
	float r = sqrtf(u) * 1.001f + 1e-6f;
	int cl[3], ch[3];
#ifdef __SSE2__
	/* per axis the gap to the box, rounded as the search's pixel -
	 * centre is (never above it), summed in the search's order: a centre
	 * is out only when its distance to every pixel of the box is above
	 * u as the search computes it */
	const __m128 L0 = _mm_set1_ps(lo[0]), L1 = _mm_set1_ps(lo[1]);
	const __m128 L2 = _mm_set1_ps(lo[2]), H0 = _mm_set1_ps(hi[0]);
	const __m128 H1 = _mm_set1_ps(hi[1]), H2 = _mm_set1_ps(hi[2]);
	const __m128 U = _mm_set1_ps(u), Z = _mm_setzero_ps();
#endif

	for (int d = 0; d < 3; d++) {
		cl[d] = km_cell1(m, lo[d] - r);
		ch[d] = km_cell1(m, hi[d] + r);
	}
	for (int z = cl[2]; z <= ch[2]; z++)
		for (int y = cl[1]; y <= ch[1]; y++) {
			size_t g = ((size_t)z * n + y) * n;
			uint32_t i1 = m->gstart[g + ch[0] + 1];

			uint32_t i = m->gstart[g + cl[0]];

			/* a row of cells' centres are contiguous in cidx, and
			 * their features in gc */
#ifdef __SSE2__
			for (; i < i1; i += 4) {
				__m128 x = _mm_loadu_ps(m->gc[0] + i);
				__m128 v = _mm_loadu_ps(m->gc[1] + i);
				__m128 e = _mm_loadu_ps(m->gc[2] + i);
				__m128 dx = _mm_max_ps(_mm_sub_ps(L0, x), _mm_sub_ps(x, H0));
				__m128 dy = _mm_max_ps(_mm_sub_ps(L1, v), _mm_sub_ps(v, H1));
				__m128 dz = _mm_max_ps(_mm_sub_ps(L2, e), _mm_sub_ps(e, H2));
				__m128 d;
				int bits;

				dx = _mm_max_ps(dx, Z);
				dy = _mm_max_ps(dy, Z);
				dz = _mm_max_ps(dz, Z);
				d = _mm_add_ps(_mm_add_ps(_mm_mul_ps(dx, dx), _mm_mul_ps(dy, dy)),
					       _mm_mul_ps(dz, dz));
				bits = _mm_movemask_ps(_mm_cmple_ps(d, U));
				/* lanes past the row's end are not in it */
				bits &= i1 - i >= 4 ? 15 : (1 << (i1 - i)) - 1;
				for (int j = 0; j < 4; j++) {
					m->cand[nc] = (int32_t)m->cidx[i + j];
					nc += (bits >> j) & 1;
				}
			}
#else
			for (; i < i1; i++) {
				float x = m->gc[0][i], v = m->gc[1][i], e = m->gc[2][i];
				float dx = lo[0] - x > x - hi[0] ? lo[0] - x : x - hi[0];
				float dy = lo[1] - v > v - hi[1] ? lo[1] - v : v - hi[1];
				float dz = lo[2] - e > e - hi[2] ? lo[2] - e : e - hi[2];
				int in;

				dx = dx > 0.0f ? dx : 0.0f;
				dy = dy > 0.0f ? dy : 0.0f;
				dz = dz > 0.0f ? dz : 0.0f;
				in = dx * dx + dy * dy + dz * dz <= u;
				m->cand[nc] = (int32_t)m->cidx[i];
				nc += in;
			}
#endif
		}
	/* in ascending index, so that ties go to the lowest as in a full
	 * scan: a long list through the bit set, a short one in place */
	if (nc > 32) {

		for (int i = 0; i < nc; i++) {
			int32_t c = m->cand[i];

			m->cmask[c / 64] |= (uint64_t)1 << (c % 64);
		}
		nc = 0;
		for (int w = 0; w < (m->k + 63) / 64; w++) {
			uint64_t bits = m->cmask[w];

			m->cmask[w] = 0;
			while (bits != 0) {
				m->cand[nc++] = w * 64 + __builtin_ctzll(bits);
				bits &= bits - 1;
			}
		}
		return nc;
	}
	for (int i = 1; i < nc; i++) {
		int32_t c = m->cand[i];
		int j = i;

		for (; j > 0 && m->cand[j - 1] > c; j--)
			m->cand[j] = m->cand[j - 1];
		m->cand[j] = c;
	}
	return nc;
}
