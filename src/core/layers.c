/* Building a frame's output rasters from its float results. */
#include "layers.h"

#include <string.h>

#include "rng.h"

lb_raster *
lb_layer_rgb(const lb_guide *g, const float *rgb, float offset, int depth,
	     lb_error *err)
{
	lb_raster *r = lb_raster_new(g->w, g->h, 4, depth, err);

	if (r == NULL)
		return NULL;
	for (uint32_t j = 0; j < g->nfg; j++) {
		size_t i = g->fg[j];

		lb_layer_put(r, i, rgb + i * 3, offset, g->alpha[i]);
	}
	return r;
}

lb_raster *
lb_layer_guidance(const lb_guide *g, const float *n, int depth, lb_error *err)
{
	lb_raster *r = lb_raster_new(g->w, g->h, 4, depth, err);

	if (r == NULL)
		return NULL;
	for (uint32_t j = 0; j < g->nfg; j++) {
		size_t i = g->fg[j];
		const float *v = n + i * 3;
		float e[3] = { v[0] * 0.5f, v[1] * 0.5f, v[2] * 0.5f };

		lb_layer_put(r, i, e, 0.5f, g->alpha[i]);
	}
	return r;
}

lb_raster *
lb_layer_clusters(const lb_guide *g, const int32_t *labels, lb_error *err)
{
	lb_raster *r = lb_raster_new(g->w, g->h, 4, 8, err);
	int w = g->w, h = g->h;

	if (r == NULL)
		return NULL;
	for (uint32_t j = 0; j < g->nfg; j++) {
		size_t i = g->fg[j];
		int x = (int)(i % (size_t)w), y = (int)(i / (size_t)w);
		int32_t l = labels[i];
		int edge = (x == 0 || labels[i - 1] != l) ||
			   (x == w - 1 || labels[i + 1] != l) ||
			   (y == 0 || labels[i - w] != l) ||
			   (y == h - 1 || labels[i + w] != l);
		unsigned char *px = r->data + i * 4;

		if (edge) {
			px[0] = 255;
			px[1] = 255;
			px[2] = 0;
		} else {
			/* a fixed, well-spread colour per label, never yellow-ish
			 * bright enough to be taken for a boundary */
			uint64_t hsh = lb_mix64((uint64_t)l * 0x51ed27u + 7u);

			px[0] = (unsigned char)(40 + (hsh & 0xff) * 170 / 255);
			px[1] = (unsigned char)(40 + ((hsh >> 8) & 0xff) * 170 / 255);
			px[2] = (unsigned char)(60 + ((hsh >> 16) & 0xff) * 195 / 255);
		}
		px[3] = lb_q8(g->alpha[i]);
	}
	return r;
}

lb_raster *
lb_layer_labels(const lb_guide *g, const int32_t *labels, lb_error *err)
{
	lb_raster *r = lb_raster_new(g->w, g->h, 1, 16, err);
	uint16_t *d;

	if (r == NULL)
		return NULL;
	d = (uint16_t *)r->data;
	for (uint32_t j = 0; j < g->nfg; j++) {
		size_t i = g->fg[j];

		d[i] = (uint16_t)((uint32_t)labels[i] % 65535u + 1u);
	}
	return r;
}
