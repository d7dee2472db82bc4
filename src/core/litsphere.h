/* The lit-sphere map L(n) of the paper's eq. 4 and sampling of exemplar
 * layers at continuous coordinates; also the `litsphere` mode's transfer. */
#ifndef LB_LITSPHERE_H
#define LB_LITSPHERE_H

#include "image.h"
#include "spec.h"

/* L(n) = (W (nx + 1) / 2, H (1 - ny) / 2): exemplar pixel coordinates with
 * pixel (i, j) centred at (i + .5, j + .5). */
static inline __attribute__((always_inline)) void
lb_litsphere_uv(const float *n, int W, int H, float *u, float *v)
{
	*u = (float)W * (n[0] + 1.0f) * 0.5f;
	*v = (float)H * (1.0f - n[1]) * 0.5f;
}

/* Bilinear sample of a 3-channel image at (u - .5, v - .5), clamp-to-edge. */
void lb_sample3_bilinear(const lb_image *img, float u, float v, float rgb[3]);

/* Index of the pixel containing continuous coordinate u: clamp(floor(u), 0,
 * size - 1); NaN gives 0. */
static inline __attribute__((always_inline)) int
lb_pixel_index(float u, int size)
{
	if (!(u >= 0.0f))
		return 0;
	if (u >= (float)size)
		return size - 1;
	return (int)u;
}

/* Sample the 3-channel image at continuous (u, v) into rgb[3]. nearest:
 * pixel clamp(floor(u), 0, size - 1); bilinear: at (u - .5, v - .5) with
 * clamp-to-edge. Inline: it is the inner loop of every transfer. */
static inline __attribute__((always_inline)) void
lb_sample3(const lb_image *img, float u, float v, lb_sampling how,
	   float rgb[3])
{
	if (how == LB_SAMPLING_NEAREST) {
		const float *p = img->px +
				 ((size_t)lb_pixel_index(v, img->h) * img->w +
				  lb_pixel_index(u, img->w)) * 3;

		rgb[0] = p[0];
		rgb[1] = p[1];
		rgb[2] = p[2];
		return;
	}
	lb_sample3_bilinear(img, u, v, rgb);
}

#endif
