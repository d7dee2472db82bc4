/* Decoding normal-map images into unit normals and building sphere guides. */
#include "guide.h"

#include <math.h>
#include <stdlib.h>

lb_guide *
lb_guide_new(int w, int h, lb_error *err)
{
	lb_guide *g;
	size_t npx, bytes;

	if (w <= 0 || h <= 0 || w > LB_IMAGE_MAX_SIDE || h > LB_IMAGE_MAX_SIDE) {
		lb_error_set(err, LB_ELIMIT, NULL,
			     "normal map size %dx%d is outside 1..%d per side",
			     w, h, LB_IMAGE_MAX_SIDE);
		return NULL;
	}
	npx = (size_t)w * h;
	if (lb_size_mul(npx, 3, sizeof(float), LB_IMAGE_MAX_BYTES, &bytes, err) < 0)
		return NULL;
	g = calloc(1, sizeof *g);
	if (g == NULL)
		goto nomem;
	g->w = w;
	g->h = h;
	g->n = calloc(npx * 3, sizeof(float));
	g->alpha = calloc(npx, sizeof(float));
	g->fg = malloc(npx * sizeof(uint32_t));
	if (g->n == NULL || g->alpha == NULL || g->fg == NULL)
		goto nomem;
	return g;
nomem:
	lb_guide_free(g);
	lb_error_nomem(err, "normal map");
	return NULL;
}

void
lb_guide_free(lb_guide *g)
{
	if (g == NULL)
		return;
	free(g->n);
	free(g->alpha);
	free(g->fg);
	free(g);
}

void
lb_guide_index(lb_guide *g)
{
	size_t npx = (size_t)g->w * g->h;
	uint32_t m = 0;

	for (size_t i = 0; i < npx; i++)
		if (g->alpha[i] > 0.0f)
			g->fg[m++] = (uint32_t)i;
	g->nfg = m;
}

void
lb_guide_put_row(lb_guide *g, int y, const float *row, int c, int flip_y)
{
	size_t i0 = (size_t)y * g->w;

	for (int x = 0; x < g->w; x++) {
		const float *v = row + (size_t)x * c;
		size_t i = i0 + x;
		float a = c == 4 ? v[3] : 1.0f;
		double nx, ny, nz, len;

		if (c == 3 && v[0] == 0.0f && v[1] == 0.0f && v[2] == 0.0f)
			continue;
		if (!(a > 0.0f))
			continue;
		nx = 2.0 * v[0] - 1.0;
		ny = 2.0 * v[1] - 1.0;
		nz = 2.0 * v[2] - 1.0;
		if (flip_y)
			ny = -ny;
		len = sqrt(nx * nx + ny * ny + nz * nz);
		if (!(len > 1e-12))
			continue;
		g->n[i * 3 + 0] = (float)(nx / len);
		g->n[i * 3 + 1] = (float)(ny / len);
		g->n[i * 3 + 2] = (float)(nz / len);
		g->alpha[i] = a;
	}
}

int
lb_guide_check_channels(int c, lb_error *err)
{
	if (c == 3 || c == 4)
		return 0;
	return lb_error_set(err, LB_EFORMAT, NULL,
			    "a normal map needs RGB or RGBA samples, this image has %d channel%s",
			    c, c == 1 ? "" : "s");
}

lb_guide *
lb_guide_from_image(const lb_image *img, int flip_y, lb_error *err)
{
	lb_guide *g;

	if (lb_guide_check_channels(img->c, err) < 0)
		return NULL;
	g = lb_guide_new(img->w, img->h, err);
	if (g == NULL)
		return NULL;
	g->has_alpha = img->c == 4;
	for (int y = 0; y < img->h; y++)
		lb_guide_put_row(g, y, img->px + (size_t)y * img->w * img->c, img->c,
				 flip_y);
	lb_guide_index(g);
	return g;
}

lb_guide *
lb_guide_sphere(int w, int h, lb_error *err)
{
	lb_guide *g = lb_guide_new(w, h, err);

	if (g == NULL)
		return NULL;
	for (int y = 0; y < h; y++)
		for (int x = 0; x < w; x++) {
			double nx = (x + 0.5) / w * 2.0 - 1.0;
			double ny = 1.0 - (y + 0.5) / h * 2.0;
			double d2 = nx * nx + ny * ny;
			size_t i = (size_t)y * w + x;

			if (d2 >= 1.0)
				continue;
			g->n[i * 3 + 0] = (float)nx;
			g->n[i * 3 + 1] = (float)ny;
			g->n[i * 3 + 2] = (float)sqrt(1.0 - d2);
			g->alpha[i] = 1.0f;
		}
	lb_guide_index(g);
	return g;
}
