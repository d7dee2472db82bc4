/* The lit-sphere map L(n) of the paper's eq. 4 and sampling of exemplar
 * layers at continuous coordinates; also the `litsphere` mode's transfer. */
#ifndef LB_LITSPHERE_H
#define LB_LITSPHERE_H

#include "image.h"
#include "spec.h"

/* L(n) = (W (nx + 1) / 2, H (1 - ny) / 2): exemplar pixel coordinates with
 * pixel (i, j) centred at (i + .5, j + .5). */
static inline void
lb_litsphere_uv(const float *n, int W, int H, float *u, float *v)
{
	*u = (float)W * (n[0] + 1.0f) * 0.5f;
	*v = (float)H * (1.0f - n[1]) * 0.5f;
}

/* Sample the 3-channel image at continuous (u, v) into rgb[3]. nearest:
 * pixel clamp(floor(u), 0, size - 1); bilinear: at (u - .5, v - .5) with
 * clamp-to-edge. */
void lb_sample3(const lb_image *img, float u, float v, lb_sampling how,
		float rgb[3]);

#endif
