/* Turning a frame's float results into the output rasters (layers). The
 * background is transparent (all samples 0) in every RGBA layer. */
#ifndef LB_LAYERS_H
#define LB_LAYERS_H

#include <stdint.h>

#include "guide.h"
#include "image.h"

/* Store one pixel of an RGBA raster (8 or 16 bit): rgb + offset and alpha,
 * each clamped to [0, 1]. */
static inline __attribute__((always_inline)) void
lb_layer_put(lb_raster *r, size_t i, const float rgb[3], float offset,
	     float alpha)
{
	if (r->depth == 16) {
		uint16_t *d = (uint16_t *)r->data + i * 4;

		d[0] = lb_q16(rgb[0] + offset);
		d[1] = lb_q16(rgb[1] + offset);
		d[2] = lb_q16(rgb[2] + offset);
		d[3] = lb_q16(alpha);
	} else {
		unsigned char *d = r->data + i * 4;

		d[0] = lb_q8(rgb[0] + offset);
		d[1] = lb_q8(rgb[1] + offset);
		d[2] = lb_q8(rgb[2] + offset);
		d[3] = lb_q8(alpha);
	}
}

/* RGBA raster of 3-float colours plus `offset` (0.5 for the signed detail
 * layer), clamped to [0, 1]; alpha = the guide's coverage. NULL with err. */
lb_raster *lb_layer_rgb(const lb_guide *g, const float *rgb, float offset,
			int depth, lb_error *err);

/* RGBA 8-bit pseudo-colour of cluster labels (a fixed colour per label
 * from a hash), with boundary pixels (a 4-neighbour has another label or is
 * background) in yellow (255, 255, 0), as the paper's Fig. 8a. */
lb_raster *lb_layer_clusters(const lb_guide *g, const int32_t *labels,
			     lb_error *err);

/* 16-bit grey: label + 1 (wrapping past 65535 as (label % 65535) + 1),
 * 0 on the background. */
lb_raster *lb_layer_labels(const lb_guide *g, const int32_t *labels,
			   lb_error *err);

/* RGBA encoded guidance: (n + 1) / 2 per channel (y as stored: up), alpha
 * the coverage. */
lb_raster *lb_layer_guidance(const lb_guide *g, const float *n, int depth,
			     lb_error *err);

#endif
