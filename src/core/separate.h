/* Exemplar preparation: rim fill, then the base/detail separation of the
 * paper's eq. 3. */
#ifndef LB_SEPARATE_H
#define LB_SEPARATE_H

#include <stdint.h>

#include "cancel.h"
#include "error.h"
#include "image.h"

/* The exemplar as the renderer uses it: s = RGB with the transparent rim
 * filled, base = Gaussian(s), detail = s - base (signed). All 3-channel. */
typedef struct lb_separated {
	lb_image *s, *base, *detail;
	/* The painted disc, fitted to the alpha (centre x, y and radius in
	 * pixels: the centroid of the pixels with alpha >= .5 and the radius
	 * of a disc of their area, less half a pixel); radius 0 when the
	 * exemplar has no alpha, or paints nothing: every pixel is painted.
	 * Detail lookups that leave it are reflected back in
	 * (lb_disc_reflect), so they read painted detail, not the rim fill. */
	float disc[3];
} lb_separated;

/* Prepare an exemplar image of 1..4 channels (gray, gray+alpha, RGB, RGBA):
 * gray is replicated to RGB; pixels with alpha == 0 take the colour of the
 * nearest pixel with alpha > 0 (exact Euclidean distance transform,
 * ties broken deterministically), a fill that exists for the base's blur;
 * then base = separable Gaussian with sigma_px = sigma * width, radius
 * ceil(3 sigma_px), clamp-to-edge (above sigma 0.1 a close and cheap
 * stand-in for it, see below); sigma = 0 gives base = s; and the
 * painted disc is fitted. An image with no opaque pixel at all is an
 * error. NULL with `err` on failure; free with lb_separated_free. */
lb_separated *lb_separated_new(const lb_image *img, double sigma, lb_error *err);

/* lb_separated_new that `stop` (cancel.h; NULL: never) ends early: the
 * rim fill polls it twice a row, the blur once a row of each
 * pass, so a canceled job or one past frame_timeout stops within a row's
 * time, whatever sigma is: NULL with an LB_ECANCELED err, nothing kept.
 *
 * Above sigma 0.1 (and 32 pixels) the base is blurred on cells of about
 * sigma_px / 8 pixels, blurred there and interpolated back, one pass a
 * direction, clamp-to-edge kept: O(w h) whatever sigma is, within a few
 * ten-thousandths of the exact Gaussian (test_separate.c); at or below,
 * it is the exact Gaussian above, bit for bit. */
lb_separated *lb_separated_new_until(const lb_image *img, double sigma,
				     const lb_cancel *stop, lb_error *err);

void lb_separated_free(lb_separated *ex);

/* The exemplar as lb_separated_new_until makes it, but for an exemplar
 * with a normal map of its own (exmap.h), whose painted area is a mask
 * rather than the alpha: every pixel takes the colour of its `nearest`
 * painted pixel (a raster index per pixel, lb_nearest_set of the mask),
 * so that the base's blur reads no background, and the disc radius is 0
 * (exmap.h's reflection outside the painted area stands for it). The
 * same rim fill as lb_separated_new's when the mask is the alpha > 0. */
lb_separated *lb_separated_new_masked_until(const lb_image *img,
					    const uint32_t *nearest, double sigma,
					    const lb_cancel *stop, lb_error *err);

/* The separation's blur of img in place at sigma (a fraction of img's
 * width), exact or on cells as lb_separated_new_until's; 0, or -1 with
 * `err` (stop, no memory). */
int lb_separation_blur(lb_image *img, double sigma, const lb_cancel *stop,
		       lb_error *err);

/* For every pixel of a w x h set, the raster index of the nearest pixel
 * with set[i] != 0 (exact Euclidean distance transform, ties broken
 * deterministically); `stop` polled twice a row.
 * 0; 1 when the set is empty (nearest untouched); -1 with `err` (no
 * memory, or stop). */
int lb_nearest_set(const uint8_t *set, int w, int h, uint32_t *nearest,
		   const lb_cancel *stop, lb_error *err);

/* The radius, in pixels, of the exact Gaussian whose work per pixel and
 * pass is what lb_separated_new's blur does for an exemplar `width`
 * pixels wide at `sigma`: ceil(3 sigma_px) where it blurs exactly, a few
 * pixels where it blurs on cells. For pricing a job's preparation. */
double lb_separated_blur_radius(int width, double sigma);

#endif
