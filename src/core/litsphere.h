/* The lit-sphere map L(n) of the paper's eq. 4 and sampling of exemplar
 * layers at continuous coordinates; also the `litsphere` mode's transfer. */
#ifndef LB_LITSPHERE_H
#define LB_LITSPHERE_H

#include <math.h>

#include "image.h"
#include "spec.h"

/* The scale that takes a normal to the one the lit sphere shows: 1 for a
 * normal facing the viewer (nz >= 0); for one facing away, which the
 * painting cannot show, 1 / |(nx, ny)|, the rim normal (n projected onto
 * nz = 0), the nearest normal the painting does show, rather than its
 * mirror image; 1 again when |(nx, ny)| = 0. */
static inline __attribute__((always_inline)) float
lb_front_scale(const float *n)
{
	float r2 = n[0] * n[0] + n[1] * n[1];

	return n[2] < 0.0f && r2 > 0.0f ? 1.0f / sqrtf(r2) : 1.0f;
}

/* L(n) = (W (s nx + 1) / 2, H (1 - s ny) / 2), s = lb_front_scale(n):
 * exemplar pixel coordinates with pixel (i, j) centred at (i + .5, j + .5);
 * a back-facing normal maps to the rim. */
static inline __attribute__((always_inline)) void
lb_litsphere_uv(const float *n, int W, int H, float *u, float *v)
{
	float s = lb_front_scale(n);

	*u = (float)W * (s * n[0] + 1.0f) * 0.5f;
	*v = (float)H * (1.0f - s * n[1]) * 0.5f;
}

/* Reflect the detail lookup (u, v) that leaves the painted disc (cx, cy,
 * r) = disc back across its edge: a point at distance d > r from the
 * centre moves to distance max(2r - d, 0) on the same ray, so a patch that
 * overhangs the disc reads the painting mirrored, not the rim fill's
 * streaks. r = 0: unchanged. */
static inline __attribute__((always_inline)) void
lb_disc_reflect(const float disc[3], float *u, float *v)
{
	float dx = *u - disc[0], dy = *v - disc[1], r = disc[2];
	float d2 = dx * dx + dy * dy;

	if (d2 > r * r && r > 0.0f) {
		float d = sqrtf(d2), s = (2.0f * r - d) / d;

		s = s > 0.0f ? s : 0.0f;
		*u = disc[0] + dx * s;
		*v = disc[1] + dy * s;
	}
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
