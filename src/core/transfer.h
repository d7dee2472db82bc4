/* The per-pixel transfer of the multilayer and litsphere modes: the base
 * from the lit-sphere map (eq. 4) plus the detail at the cluster's offset
 * (eq. 6), written straight into the frame's output rasters. */
#ifndef LB_TRANSFER_H
#define LB_TRANSFER_H

#include <stdint.h>

#include "error.h"
#include "guide.h"
#include "image.h"
#include "separate.h"
#include "spec.h"

/* Fixed-point unit of the packed exemplar layers: 1.0 = 255 * 128, so an
 * 8-bit output sample is (v + 64) >> 7 and seven bits below the output's
 * precision are kept through the sum of base and detail. */
#define LB_FIX_ONE 32640

/* Exemplar layers packed for the fast path (nearest sampling, 8-bit
 * output): 4 int16 per texel (R, G, B, 0), row-major. `base` is the base
 * layer (the exemplar itself for litsphere) and `detail` = exemplar - base
 * (NULL for litsphere). Each layer's value is rounded so that its own 8-bit
 * output equals lb_q8 of the float layer, which keeps the self-
 * reconstruction exact: base + detail at one texel is the exemplar's
 * 8-bit value. */
typedef struct lb_texels {
	int w, h;
	float disc[3];	/* the exemplar's painted disc (lb_separated) */
	int16_t *base;
	int16_t *detail;
} lb_texels;

/* Pack the exemplar's layers; `litsphere` packs the exemplar alone. NULL
 * with `err` on failure; free with lb_texels_free. */
lb_texels *lb_texels_new(const lb_separated *ex, int litsphere, lb_error *err);

/* Pack layers that need not come from one lb_separated: base texels from
 * b and, when s is non-NULL, detail texels fix(s) - fix(sb), each as
 * lb_texels_new rounds them (lb_texels_new is this with b = sb = the
 * base, s the exemplar; or b = the exemplar for litsphere). The exemplar
 * normals' plan passes its virtual lit sphere as b and the painting and
 * its own base, reflected outside the painted area, as s and sb. All
 * 3-channel, one size. */
lb_texels *lb_texels_new_layers(const lb_image *b, const lb_image *s,
				const lb_image *sb, const float disc[3],
				lb_error *err);

void lb_texels_free(lb_texels *t);

/* A one-map job's foreground packed for the fixed-point path: per
 * foreground pixel, in the guide's fg order, its unrotated normal, its
 * cluster and its output alpha, so a frame reads one array in order rather
 * than three frame-sized ones. */
typedef struct lb_fgpel {
	float x, y, z;
	uint16_t label;
	uint8_t a8;	/* lb_q8 of the coverage */
	uint8_t pad;
} lb_fgpel;

/* Pack g's foreground with normals n (3 floats per pixel) and clusters
 * `labels` (NULL: none, 0 in the pack; every label < 65536). NULL with
 * `err`; release with free. */
lb_fgpel *lb_fgpack_new(const lb_guide *g, const float *n,
			const int32_t *labels, lb_error *err);

/* One frame's transfer. */
typedef struct lb_transfer {
	const lb_separated *ex;	/* float layers: bilinear or 16-bit output */
	const lb_texels *tex;	/* packed layers, or NULL */
	lb_sampling sampling;
	float alpha;		/* eq. 6's alpha */
	int litsphere;		/* T = S at L(n) */
	const lb_guide *g;
	const float *n;		/* 3 floats per pixel */
	const float *R;		/* 9: the guidance is normalise(R n); NULL: n */
	const int32_t *labels;	/* multilayer: cluster of every pixel */
	const lb_fgpel *pack;	/* or NULL: n, labels and the coverage for
				 * the fixed-point path, packed */
	const float *uc;	/* per cluster L(n_c) - alpha q_c */
	const float *tc;	/* or NULL: per pixel (2 floats) the texture
				 * coordinates that alpha scales in place of
				 * the pixel centre (surface clusters) */
} lb_transfer;

/* Write every foreground pixel of the layers that are non-NULL among
 * layer[LB_LAYER_FINAL], [BASE], [DETAIL] and [GUIDANCE] (RGBA rasters of
 * the guide's size, zeroed by the caller: the background stays
 * transparent). With packed texels the fixed-point path runs, which the
 * caller may ask for only with nearest sampling and 8-bit rasters (it
 * reads no float layer); otherwise the float one. */
void lb_transfer_run(const lb_transfer *t, lb_raster *const layer[LB_NLAYERS]);

#endif
