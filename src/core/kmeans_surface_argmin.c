/* The surface clustering's assignment kernel (kmeans_surface.c): a chunk
 * of a cube's pixels against the centres of the cubes around it, 4 (SSE2)
 * or 8 (AVX2, when the CPU has it) pixels at a time against one centre,
 * with the scalar loop it replaced kept as the reference. Every path
 * computes each distance with the same operations in the same order (no
 * FMA: the build sets -ffp-contract=off), so all give the same bits. */
#include "kmeans_grid.h"

#include <float.h>

#ifdef __SSE2__
#include <emmintrin.h>
#endif
#if defined(__GNUC__) && defined(__x86_64__)
#include <immintrin.h>
#define KS_AVX2 1
#endif

/* The reference: for each pixel the first candidate at the least
 * squared distance, the sum running over the features in order from 0
 * (0 + v0 v0 is v0 v0: a square is never -0). */
static void
ks_argmin_scalar(const float *const cf[6], int nc, const float *const pf[6],
		 uint32_t np, int32_t *bj)
{
	for (uint32_t i = 0; i < np; i++) {
		float best = FLT_MAX;
		int32_t bi = -1;

		for (int j = 0; j < nc; j++) {
			float s = 0.0f;

			for (int d = 0; d < 6; d++) {
				float v = pf[d][i] - cf[d][j];

				s += v * v;
			}
			if (s < best) {
				best = s;
				bi = j;
			}
		}
		bj[i] = bi;
	}
}

#ifdef __SSE2__
/* Four pixels at a time; np a multiple of 4. */
static void
ks_argmin_sse2(const float *const cf[6], int nc, const float *const pf[6],
	       uint32_t np, int32_t *bj)
{
	const __m128i one = _mm_set1_epi32(1);

	for (uint32_t i = 0; i < np; i += 4) {
		const __m128 P0 = _mm_loadu_ps(pf[0] + i), P1 = _mm_loadu_ps(pf[1] + i);
		const __m128 P2 = _mm_loadu_ps(pf[2] + i), P3 = _mm_loadu_ps(pf[3] + i);
		const __m128 P4 = _mm_loadu_ps(pf[4] + i), P5 = _mm_loadu_ps(pf[5] + i);
		__m128 b = _mm_set1_ps(FLT_MAX);
		__m128i bi = _mm_set1_epi32(-1), idx = _mm_setzero_si128();

		for (int j = 0; j < nc; j++) {
			__m128 a0 = _mm_sub_ps(P0, _mm_set1_ps(cf[0][j]));
			__m128 a1 = _mm_sub_ps(P1, _mm_set1_ps(cf[1][j]));
			__m128 a2 = _mm_sub_ps(P2, _mm_set1_ps(cf[2][j]));
			__m128 a3 = _mm_sub_ps(P3, _mm_set1_ps(cf[3][j]));
			__m128 a4 = _mm_sub_ps(P4, _mm_set1_ps(cf[4][j]));
			__m128 a5 = _mm_sub_ps(P5, _mm_set1_ps(cf[5][j]));
			__m128 d = _mm_mul_ps(a0, a0);
			__m128i lt;

			d = _mm_add_ps(d, _mm_mul_ps(a1, a1));
			d = _mm_add_ps(d, _mm_mul_ps(a2, a2));
			d = _mm_add_ps(d, _mm_mul_ps(a3, a3));
			d = _mm_add_ps(d, _mm_mul_ps(a4, a4));
			d = _mm_add_ps(d, _mm_mul_ps(a5, a5));
			lt = _mm_castps_si128(_mm_cmplt_ps(d, b));
			b = _mm_min_ps(d, b);	/* d < b ? d : b */
			bi = _mm_or_si128(_mm_and_si128(lt, idx), _mm_andnot_si128(lt, bi));
			idx = _mm_add_epi32(idx, one);
		}
		_mm_storeu_si128((__m128i *)(bj + i), bi);
	}
}
#endif

#ifdef KS_AVX2
/* Eight pixels at a time; np a multiple of 8. */
__attribute__((target("avx2"))) static void
ks_argmin_avx2(const float *const cf[6], int nc, const float *const pf[6],
	       uint32_t np, int32_t *bj)
{
	const __m256i one = _mm256_set1_epi32(1);

	for (uint32_t i = 0; i < np; i += 8) {
		const __m256 P0 = _mm256_loadu_ps(pf[0] + i), P1 = _mm256_loadu_ps(pf[1] + i);
		const __m256 P2 = _mm256_loadu_ps(pf[2] + i), P3 = _mm256_loadu_ps(pf[3] + i);
		const __m256 P4 = _mm256_loadu_ps(pf[4] + i), P5 = _mm256_loadu_ps(pf[5] + i);
		__m256 b = _mm256_set1_ps(FLT_MAX);
		__m256i bi = _mm256_set1_epi32(-1), idx = _mm256_setzero_si256();

		for (int j = 0; j < nc; j++) {
			__m256 a0 = _mm256_sub_ps(P0, _mm256_broadcast_ss(cf[0] + j));
			__m256 a1 = _mm256_sub_ps(P1, _mm256_broadcast_ss(cf[1] + j));
			__m256 a2 = _mm256_sub_ps(P2, _mm256_broadcast_ss(cf[2] + j));
			__m256 a3 = _mm256_sub_ps(P3, _mm256_broadcast_ss(cf[3] + j));
			__m256 a4 = _mm256_sub_ps(P4, _mm256_broadcast_ss(cf[4] + j));
			__m256 a5 = _mm256_sub_ps(P5, _mm256_broadcast_ss(cf[5] + j));
			__m256 d = _mm256_mul_ps(a0, a0), lt;

			d = _mm256_add_ps(d, _mm256_mul_ps(a1, a1));
			d = _mm256_add_ps(d, _mm256_mul_ps(a2, a2));
			d = _mm256_add_ps(d, _mm256_mul_ps(a3, a3));
			d = _mm256_add_ps(d, _mm256_mul_ps(a4, a4));
			d = _mm256_add_ps(d, _mm256_mul_ps(a5, a5));
			lt = _mm256_cmp_ps(d, b, _CMP_LT_OQ);
			b = _mm256_min_ps(d, b);
			bi = _mm256_castps_si256(_mm256_blendv_ps(_mm256_castsi256_ps(bi),
								  _mm256_castsi256_ps(idx), lt));
			idx = _mm256_add_epi32(idx, one);
		}
		_mm256_storeu_si256((__m256i *)(bj + i), bi);
	}
}
#endif

int
lb_ks_argmin_best(void)
{
#ifdef KS_AVX2
	if (__builtin_cpu_supports("avx2"))
		return LB_KS_AVX2;
#endif
#ifdef __SSE2__
	return LB_KS_SSE2;
#else
	return LB_KS_SCALAR;
#endif
}

uint32_t
lb_ks_argmin_lanes(int path)
{
	return path == LB_KS_AVX2 ? 8 : path == LB_KS_SSE2 ? 4 : 1;
}

void
lb_ks_argmin(const float *const cf[6], int nc, const float *const pf[6],
	     uint32_t np, int32_t *bj, int path)
{
#ifdef KS_AVX2
	if (path == LB_KS_AVX2) {
		ks_argmin_avx2(cf, nc, pf, np, bj);
		return;
	}
#endif
#ifdef __SSE2__
	if (path == LB_KS_SSE2) {
		ks_argmin_sse2(cf, nc, pf, np, bj);
		return;
	}
#endif
	ks_argmin_scalar(cf, nc, pf, np, bj);
}
