/* Guides: a target's unit normals with its foreground and coverage, decoded
 * from a normal-map image, and the exemplar's canonical sphere guide. */
#ifndef LB_GUIDE_H
#define LB_GUIDE_H

#include <stdint.h>

#include "error.h"
#include "image.h"

/* A normal map as data. n holds 3 floats per pixel, unit length on the
 * foreground and (0,0,0) on the background; alpha is the coverage in [0,1]
 * (0 on the background); fg lists the foreground pixel indices in raster
 * order. x points right, y up, z towards the viewer. */
typedef struct lb_guide {
	int w, h;
	float *n;
	float *alpha;
	uint32_t *fg;
	uint32_t nfg;
	int has_alpha;	/* the source map had an alpha channel */
} lb_guide;

/* Decode a normal-map image (3 or 4 channels, values in [0,1]): n = 2v - 1,
 * y negated when `flip_y`, renormalised. Foreground is alpha > 0 when the
 * image has alpha, otherwise any pixel that is not exactly black; pixels
 * whose vector has zero length are background too. NULL with `err` on
 * failure; free with lb_guide_free. */
lb_guide *lb_guide_from_image(const lb_image *img, int flip_y, lb_error *err);

/* lb_guide_from_image one row at a time, for decoders that never hold the
 * whole image: 0 if c (samples per pixel) can be a normal map, else -1
 * with an error naming it; then put every row y of c-sample pixels (values
 * in [0,1]) into a guide from lb_guide_new (set has_alpha = c == 4), and
 * finish with lb_guide_index. */
int lb_guide_check_channels(int c, lb_error *err);
void lb_guide_put_row(lb_guide *g, int y, const float *row, int c, int flip_y);

/* The sphere guide of a w x h exemplar: pixel (x, y) inside the inscribed
 * disc has n = ((x+.5)/w*2-1, 1-(y+.5)/h*2, sqrt(1-nx^2-ny^2)); outside it is
 * background. NULL with `err` on failure. */
lb_guide *lb_guide_sphere(int w, int h, lb_error *err);

/* Allocate an empty (all background) guide. */
lb_guide *lb_guide_new(int w, int h, lb_error *err);

/* Rebuild fg/nfg from alpha (> 0 is foreground). */
void lb_guide_index(lb_guide *g);

/* Frees everything; NULL is a no-op. */
void lb_guide_free(lb_guide *g);

#endif
