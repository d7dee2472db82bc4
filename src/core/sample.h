/* The built-in sample, generated here so the demo needs no downloads: a
 * painted-looking lit sphere with brush strokes and the normal map of a
 * procedural shape. */
#ifndef LB_SAMPLE_H
#define LB_SAMPLE_H

#include <stdint.h>

#include "error.h"
#include "image.h"
#include "spec.h"

/* The built-in sample job, as `litblit demo` and `litblitd --demo` render
 * it: a LB_SAMPLE_SIZE^2 exemplar (seed LB_SAMPLE_SEED) and normal map,
 * LB_SAMPLE_FRAMES frames of the default lighting, these layers. */
#define LB_SAMPLE_SIZE 512
#define LB_SAMPLE_SEED 1
#define LB_SAMPLE_FRAMES 32
#define LB_SAMPLE_LAYERS (LB_LAYER_BIT(LB_LAYER_FINAL) | LB_LAYER_BIT(LB_LAYER_BASE) | \
			  LB_LAYER_BIT(LB_LAYER_DETAIL) | LB_LAYER_BIT(LB_LAYER_CLUSTERS))

/* A size x size RGBA exemplar: a lit sphere painted with strokes that follow
 * the shading, on a paper background that is transparent (alpha 0) outside
 * the disc, alpha = antialiased disc coverage. Deterministic in seed. NULL
 * with `err` on failure. */
lb_image *lb_sample_exemplar(int size, uint64_t seed, lb_error *err);

/* A w x h RGBA view-space normal map (n * .5 + .5, y up) of a procedural
 * character-like shape seen from yaw `view_deg` degrees about the vertical
 * axis; alpha = antialiased coverage, background (0,0,0,0). NULL with err. */
lb_image *lb_sample_normals(int w, int h, double view_deg, lb_error *err);

#endif
