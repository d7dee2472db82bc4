/* k-means of unit normals alone (3-D), the clustering behind posterize:
 * a k-means++ start drawn from hashes of the seed, then spherical Lloyd
 * (centres are normalised means). */
#include "kmeans.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "rng.h"
#include "spec.h"

/* k-means++ start for normals: the first centre from a hash of the seed,
 * each next one drawn with probability proportional to the squared
 * distance to the nearest chosen centre. */
static void
kpp_normals(const lb_guide *g, const float *nrm, int K, uint64_t seed,
	    float *cen, double *dmin)
{
	uint32_t N = g->nfg;
	uint32_t first = (uint32_t)(lb_unit(lb_hash4(seed, 0x706f7374, 0, 0)) * N);
	const float *v = nrm + (size_t)g->fg[first] * 3;

	memcpy(cen, v, sizeof(float) * 3);
	for (uint32_t j = 0; j < N; j++) {
		const float *q = nrm + (size_t)g->fg[j] * 3;
		double dx = q[0] - cen[0], dy = q[1] - cen[1], dz = q[2] - cen[2];

		dmin[j] = dx * dx + dy * dy + dz * dz;
	}
	for (int c = 1; c < K; c++) {
		double total = 0.0, target, run = 0.0;
		uint32_t pick = N - 1;

		for (uint32_t j = 0; j < N; j++)
			total += dmin[j];
		target = lb_unit(lb_hash4(seed, 0x706f7374, (uint64_t)c, 1)) * total;
		for (uint32_t j = 0; j < N; j++) {
			run += dmin[j];
			if (run > target) {
				pick = j;
				break;
			}
		}
		v = nrm + (size_t)g->fg[pick] * 3;
		memcpy(cen + c * 3, v, sizeof(float) * 3);
		for (uint32_t j = 0; j < N; j++) {
			const float *q = nrm + (size_t)g->fg[j] * 3;
			double dx = q[0] - v[0], dy = q[1] - v[1], dz = q[2] - v[2];
			double d = dx * dx + dy * dy + dz * dz;

			if (d < dmin[j])
				dmin[j] = d;
		}
	}
}

int
lb_kmeans_normals(const lb_guide *g, const float *nrm, int K, uint64_t seed,
		  int32_t *labels, float *centres, lb_error *err)
{
	return lb_kmeans_normals_until(g, nrm, K, seed, labels, centres, NULL,
				       err);
}

int
lb_kmeans_normals_until(const lb_guide *g, const float *nrm, int K,
			uint64_t seed, int32_t *labels, float *centres,
			const lb_cancel *stop, lb_error *err)
{
	uint32_t N = g->nfg;
	double *dmin = NULL, *sum = NULL;
	uint32_t *cnt = NULL;

	if (N == 0)
		return lb_error_set_id(err, LB_EINVAL, LB_FIELD_ID(normals),
				       "the normal map has no foreground pixel");
	if (K < 1)
		K = 1;
	if ((uint32_t)K > N)
		K = (int)N;
	dmin = malloc(sizeof(double) * N);
	sum = malloc(sizeof(double) * 3 * (size_t)K);
	cnt = malloc(sizeof(uint32_t) * (size_t)K);
	if (dmin == NULL || sum == NULL || cnt == NULL) {
		free(dmin);
		free(sum);
		free(cnt);
		return lb_error_nomem(err, "posterize");
	}
	kpp_normals(g, nrm, K, seed, centres, dmin);
	for (size_t i = 0; i < (size_t)g->w * g->h; i++)
		labels[i] = -1;
	for (int it = 0; it < 100; it++) {
		uint32_t changed = 0;

		if (lb_cancel_check(stop, err) < 0) {
			free(dmin);
			free(sum);
			free(cnt);
			return -1;
		}

		for (uint32_t j = 0; j < N; j++) {
			uint32_t p = g->fg[j];
			const float *q = nrm + (size_t)p * 3;
			float bd = FLT_MAX;
			int bc = 0;

			for (int c = 0; c < K; c++) {
				float dx = q[0] - centres[c * 3];
				float dy = q[1] - centres[c * 3 + 1];
				float dz = q[2] - centres[c * 3 + 2];
				float d = dx * dx + dy * dy + dz * dz;

				if (d < bd) {
					bd = d;
					bc = c;
				}
			}
			if (labels[p] != bc) {
				labels[p] = bc;
				changed++;
			}
		}
		memset(sum, 0, sizeof(double) * 3 * (size_t)K);
		memset(cnt, 0, sizeof(uint32_t) * (size_t)K);
		for (uint32_t j = 0; j < N; j++) {
			uint32_t p = g->fg[j];
			const float *q = nrm + (size_t)p * 3;
			int c = labels[p];

			cnt[c]++;
			sum[c * 3] += q[0];
			sum[c * 3 + 1] += q[1];
			sum[c * 3 + 2] += q[2];
		}
		for (int c = 0; c < K; c++) {
			double len;

			if (cnt[c] == 0)
				continue;
			len = sqrt(sum[c * 3] * sum[c * 3] + sum[c * 3 + 1] * sum[c * 3 + 1] +
				   sum[c * 3 + 2] * sum[c * 3 + 2]);
			if (len <= 0.0)
				continue;
			centres[c * 3] = (float)(sum[c * 3] / len);
			centres[c * 3 + 1] = (float)(sum[c * 3 + 1] / len);
			centres[c * 3 + 2] = (float)(sum[c * 3 + 2] / len);
		}
		if (changed == 0)
			break;
	}
	free(dmin);
	free(sum);
	free(cnt);
	return K;
}
