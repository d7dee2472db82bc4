/* The guidance edits: local pseudo-light, posterize, smooth. */
#include "edits.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "kmeans.h"
#include "blur.h"

static void
renormalise(const lb_guide *g, float *n)
{
	for (uint32_t j = 0; j < g->nfg; j++) {
		float *v = n + (size_t)g->fg[j] * 3;
		float len = sqrtf(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);

		if (len > 0.0f) {
			v[0] /= len;
			v[1] /= len;
			v[2] /= len;
		} else {
			/* pushed exactly to zero: face the viewer */
			v[0] = v[1] = 0.0f;
			v[2] = 1.0f;
		}
	}
}

void
lb_edit_local(const lb_guide *g, float *n, const lb_local_op *ops, int nops)
{
	for (int i = 0; i < nops; i++) {
		const lb_local_op *op = &ops[i];
		double cx = op->x * g->w, cy = op->y * g->h, R = op->radius * g->w;
		int x0, x1, y0, y1;

		if (!(R > 0.0))
			continue;
		x0 = (int)floor(cx - R);
		x1 = (int)ceil(cx + R);
		y0 = (int)floor(cy - R);
		y1 = (int)ceil(cy + R);
		x0 = x0 < 0 ? 0 : x0;
		y0 = y0 < 0 ? 0 : y0;
		x1 = x1 > g->w - 1 ? g->w - 1 : x1;
		y1 = y1 > g->h - 1 ? g->h - 1 : y1;
		for (int y = y0; y <= y1; y++)
			for (int x = x0; x <= x1; x++) {
				size_t p = (size_t)y * g->w + x;
				double dx = x + 0.5 - cx, dy = y + 0.5 - cy;
				double r2 = (dx * dx + dy * dy) / (R * R), w;
				float *v = n + p * 3;

				if (r2 >= 1.0 || !(g->alpha[p] > 0.0f))
					continue;
				w = op->strength * (1.0 - r2) * (1.0 - r2);
				v[0] += (float)(w * op->dir[0]);
				v[1] += (float)(w * op->dir[1]);
				v[2] += (float)(w * op->dir[2]);
			}
	}
	renormalise(g, n);
}

static int
posterize(const lb_guide *g, float *n, int K, uint64_t seed,
	  const lb_cancel *stop, lb_error *err)
{
	size_t npx = (size_t)g->w * g->h;
	int32_t *labels = malloc(sizeof(int32_t) * npx);
	float *cen = malloc(sizeof(float) * 3 * (size_t)(K > 0 ? K : 1));
	int used;

	if (labels == NULL || cen == NULL) {
		free(labels);
		free(cen);
		return lb_error_nomem(err, "posterize");
	}
	used = lb_kmeans_normals_until(g, n, K, seed, labels, cen, stop, err);
	if (used > 0)
		for (uint32_t j = 0; j < g->nfg; j++) {
			uint32_t p = g->fg[j];

			memcpy(n + (size_t)p * 3, cen + labels[p] * 3, sizeof(float) * 3);
		}
	free(labels);
	free(cen);
	if (used < 0)
		return -1;
	renormalise(g, n);
	return 0;
}

int
lb_edit_posterize(const lb_guide *g, float *n, int K, uint64_t seed,
		  lb_error *err)
{
	return posterize(g, n, K, seed, NULL, err);
}

int
lb_edit_smooth(const lb_guide *g, float *n, double smooth, lb_error *err)
{
	/* normalised convolution: blur (a n, a) and divide, so background
	 * (a = 0) contributes nothing and the rim keeps its own normals */
	lb_image *acc = lb_image_new(g->w, g->h, 4, err);
	size_t npx = (size_t)g->w * g->h;

	if (acc == NULL)
		return -1;
	for (size_t p = 0; p < npx; p++) {
		float a = g->alpha[p];

		acc->px[p * 4 + 0] = a * n[p * 3 + 0];
		acc->px[p * 4 + 1] = a * n[p * 3 + 1];
		acc->px[p * 4 + 2] = a * n[p * 3 + 2];
		acc->px[p * 4 + 3] = a;
	}
	if (lb_gaussian_blur(acc, smooth * g->w, err) < 0) {
		lb_image_free(acc);
		return -1;
	}
	for (uint32_t j = 0; j < g->nfg; j++) {
		size_t p = g->fg[j];
		float wsum = acc->px[p * 4 + 3];

		if (wsum > 0.0f) {
			n[p * 3 + 0] = acc->px[p * 4 + 0] / wsum;
			n[p * 3 + 1] = acc->px[p * 4 + 1] / wsum;
			n[p * 3 + 2] = acc->px[p * 4 + 2] / wsum;
		}
	}
	lb_image_free(acc);
	renormalise(g, n);
	return 0;
}

int
lb_edits_apply(const lb_spec *spec, const lb_guide *g, float *n,
	       int with_local, lb_error *err)
{
	return lb_edits_apply_until(spec, g, n, with_local, NULL, err);
}

int
lb_edits_apply_until(const lb_spec *spec, const lb_guide *g, float *n,
		     int with_local, const lb_cancel *stop, lb_error *err)
{
	if (with_local && spec->n_local > 0)
		lb_edit_local(g, n, spec->local, spec->n_local);
	if (spec->posterize > 0 &&
	    posterize(g, n, spec->posterize, spec->seed, stop, err) < 0)
		return -1;
	if (spec->smooth > 0.0 &&
	    (lb_cancel_check(stop, err) < 0 ||
	     lb_edit_smooth(g, n, spec->smooth, err) < 0))
		return -1;
	return 0;
}
