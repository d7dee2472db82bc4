/* The state of one k-means call of the guidance (kmeans.c): its buffers,
 * the foreground laid out tile by tile with its features, and the
 * deterministic start (seeds fixed in image space, each centre the mean
 * features around its seed). */
#include "kmeans.h"
#include "kmeans_int.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define KM_SEED_WIN 2	/* seed window half-side, pixels */

void
lb_km_free(km *m)
{
	for (int d = 0; d < 5; d++) {
		free(m->f[d]);
		free(m->c[d]);
		free(m->cf[d]);
	}
	for (int d = 0; d < 3; d++)
		free(m->gc[d]);
	free(m->pix);
	free(m->lab);
	free(m->tstart);
	free(m->cstart);
	free(m->cidx);
	free(m->ccur);
	free(m->tdrift);
	free(m->tmax);
	free(m->cmask);
	free(m->cand);
	free(m->sum);
	free(m->cnt);
	free(m->ub);
	free(m->lb);
	free(m->todo);
	free(m->drift);
	free(m->gstart);
	free(m->gcur);
	free(m->gdrift);
	free(m->gtmp);
	free(m->tbox);
	free(m->tcap);
	free(m->gkey);
	free(m->pkey);
	free(m->tord);
	free(m->gpos);
	free(m->glab);
	free(m->gub);
	free(m->glb);
	free(m->txof);
}

int
lb_km_alloc(km *m, const lb_guide *g, int k, lb_error *err)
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
		m->cf[d] = malloc(sizeof(float) * k);
		if (!m->f[d] || !m->c[d] || !m->cf[d])
			goto nomem;
	}
	m->pix = malloc(sizeof(uint32_t) * n);
	m->lab = malloc(sizeof(int32_t) * n);
	m->tstart = calloc(ntiles + 1, sizeof(uint32_t));
	m->cstart = malloc(sizeof(uint32_t) * (ntiles + 1));
	m->cidx = calloc((size_t)k + 3, sizeof(uint32_t));	/* as cand */
	m->ccur = malloc(sizeof(uint32_t) * (ntiles + 1));
	m->tdrift = malloc(sizeof(float) * ntiles);
	m->tmax = malloc(sizeof(float) * ntiles);
	m->cmask = calloc(((size_t)k + 63) / 64, sizeof(uint64_t));
	/* 3 more: the index's 4-wide appends (kmeans_index.c) */
	m->cand = malloc(sizeof(int32_t) * ((size_t)k + 3));
	m->sum = malloc(sizeof(double) * 5 * k);
	m->cnt = malloc(sizeof(uint32_t) * k);
	m->ub = malloc(sizeof(float) * n);
	m->lb = malloc(sizeof(float) * n);
	m->todo = malloc(sizeof(uint32_t) * n);
	m->drift = calloc(k, sizeof(float));
	m->txof = malloc(sizeof(uint32_t) * (size_t)g->w);
	if (!m->txof || !m->pix || !m->lab || !m->tstart || !m->cstart || !m->cidx || !m->ccur ||
	    !m->tdrift || !m->tmax || !m->cmask || !m->cand || !m->sum || !m->cnt ||
	    !m->ub || !m->lb || !m->todo || !m->drift)
		goto nomem;
	return 0;
nomem:
	return lb_error_nomem(err, "clustering");
}

/* Lay the foreground out tile by tile (counting sort, samples first inside
 * a tile as km_slot says) and compute the features. */
void
lb_km_features(km *m, const lb_guide *g, const float *nrm, double wp)
{
	size_t ntiles = (size_t)m->tw * m->th;
	uint32_t *fill = m->ccur;
	uint32_t *tof = m->todo;	/* scratch: tile of each fg pixel */
	uint32_t w = (uint32_t)g->w, tile = (uint32_t)m->tile, y = 0;
	uint32_t row0 = 0, trow = 0;	/* the walk's row: first pixel, tile row */

	m->pscale = (float)(wp / sqrt((double)g->w * g->h));
	/* the tile column of every x, so that the walk divides once a row
	 * rather than twice a pixel (the divisions were half of this) */
	for (uint32_t x = 0; x < w; x++)
		m->txof[x] = x / tile;
	memset(m->tstart, 0, sizeof(uint32_t) * (ntiles + 1));
	for (uint32_t j = 0; j < m->n; j++) {
		uint32_t p = g->fg[j];

		if (p >= row0 + w) {
			row0 = km_row(p, w, &y) * w;
			trow = y / tile * (uint32_t)m->tw;
		}
		tof[j] = trow + m->txof[p - row0];
		m->tstart[tof[j] + 1]++;
	}
	for (size_t t = 0; t < ntiles; t++)
		m->tstart[t + 1] += m->tstart[t];
	memset(fill, 0, sizeof(uint32_t) * ntiles);
	y = 0;
	for (uint32_t j = 0; j < m->n; j++) {
		uint32_t p = g->fg[j], py = km_row(p, w, &y), t = tof[j];
		uint32_t o = m->tstart[t] +
		    km_slot(fill[t]++, m->tstart[t + 1] - m->tstart[t]);
		const float *v = nrm + (size_t)p * 3;

		m->pix[o] = p;
		m->f[0][o] = (v[0] + 1.0f) * 0.5f;
		m->f[1][o] = (v[1] + 1.0f) * 0.5f;
		m->f[2][o] = (v[2] + 1.0f) * 0.5f;
		m->f[3][o] = ((float)(p - py * w) + 0.5f) * m->pscale;
		m->f[4][o] = ((float)py + 0.5f) * m->pscale;
	}
}

/* Point i of the van der Corput sequence in base b: i's digits mirrored
 * about the radix point. */
static double
km_radical_inverse(uint32_t i, uint32_t b)
{
	double f = 1.0, r = 0.0;

	while (i > 0) {
		f /= b;
		r += f * (double)(i % b);
		i /= b;
	}
	return r;
}

/* Seeds fixed in image space: the first k points of the Halton (2, 3)
 * sequence over the image that fall on distinct foreground pixels (when
 * the sequence runs long, as on a tiny foreground, the rest are taken at
 * even ranks of the foreground pixels left). A pixel joining or leaving
 * the foreground moves at most one seed, so consecutive frames of a
 * sequence start from the same points wherever the figure stays put
 * (seeds at foreground ranks would all shift). Each centre starts at the
 * mean features of the foreground pixels in the (2 KM_SEED_WIN + 1)^2
 * window around its seed, not at one pixel's noisy normal; the features
 * are linear in the normal, so the start of R n is the rotation of that
 * of n. Depends on the guide and the normals only. */
int
lb_km_seed(km *m, const lb_guide *g, const float *nrm, lb_error *err)
{
	const int W = g->w, H = g->h;
	size_t npx = (size_t)W * H;
	uint8_t *used = calloc((npx + 7) / 8, 1);
	uint32_t *where = m->cidx;	/* seed j -> raster pixel, scratch */
	uint64_t tries = 16 * (uint64_t)m->k * npx / m->n + 1024;
	int j = 0;

	if (used == NULL)
		return lb_error_nomem(err, "clustering seeds");
	if (tries > (1u << 26))
		tries = 1u << 26;
	for (uint32_t i = 1; j < m->k && i <= tries; i++) {
		int x = (int)(km_radical_inverse(i, 2) * W);
		int y = (int)(km_radical_inverse(i, 3) * H);
		size_t p = (size_t)(y < H ? y : H - 1) * W + (x < W ? x : W - 1);

		if (!(g->alpha[p] > 0.0f) || (used[p / 8] >> (p % 8)) & 1)
			continue;
		used[p / 8] |= (uint8_t)(1u << (p % 8));
		where[j++] = (uint32_t)p;
	}
	/* the rest, if any, evenly among the unused foreground pixels */
	if (j < m->k) {
		uint64_t left = m->n - (uint32_t)j, need = (uint64_t)(m->k - j), u = 0;

		for (uint32_t r = 0; r < m->n && j < m->k; r++) {
			uint32_t p = g->fg[r];

			if ((used[p / 8] >> (p % 8)) & 1)
				continue;
			if ((u + 1) * need / left != u * need / left)
				where[j++] = p;
			u++;
		}
	}
	free(used);
	m->k = j;
	for (int c = 0; c < m->k; c++) {
		int px = (int)(where[c] % (uint32_t)W), py = (int)(where[c] / (uint32_t)W);
		double acc[5] = { 0 };
		int cnt = 0;

		for (int y = py - KM_SEED_WIN; y <= py + KM_SEED_WIN; y++)
			for (int x = px - KM_SEED_WIN; x <= px + KM_SEED_WIN; x++) {
				size_t q = (size_t)y * W + x;
				const float *v = nrm + q * 3;

				if (x < 0 || y < 0 || x >= W || y >= H || !(g->alpha[q] > 0.0f))
					continue;
				acc[0] += (v[0] + 1.0f) * 0.5f;
				acc[1] += (v[1] + 1.0f) * 0.5f;
				acc[2] += (v[2] + 1.0f) * 0.5f;
				acc[3] += ((float)x + 0.5f) * m->pscale;
				acc[4] += ((float)y + 0.5f) * m->pscale;
				cnt++;
			}
		for (int d = 0; d < 5; d++)
			m->c[d][c] = (float)(acc[d] / cnt);
	}
	return 0;
}
