/* Exemplar preparation: rim fill, then the base/detail separation of the
 * paper's eq. 3. */
#ifndef LB_SEPARATE_H
#define LB_SEPARATE_H

#include "error.h"
#include "image.h"

/* The exemplar as the renderer uses it: s = RGB with the transparent rim
 * filled, base = Gaussian(s), detail = s - base (signed). All 3-channel. */
typedef struct lb_exemplar {
	lb_image *s, *base, *detail;
} lb_exemplar;

/* Prepare an exemplar image of 1..4 channels (gray, gray+alpha, RGB, RGBA):
 * gray is replicated to RGB; pixels with alpha == 0 take the colour of the
 * nearest pixel with alpha > 0 (exact Euclidean distance transform,
 * ties broken deterministically); then base = separable Gaussian with sigma_px = sigma
 * * width, radius ceil(3 sigma_px), clamp-to-edge; sigma = 0 gives base = s.
 * An image with no opaque pixel at all is an error. NULL with `err` on
 * failure; free with lb_exemplar_free. */
lb_exemplar *lb_exemplar_new(const lb_image *img, double sigma, lb_error *err);

void lb_exemplar_free(lb_exemplar *ex);

/* Separable Gaussian blur of an interleaved float image in place,
 * clamp-to-edge, radius ceil(3 sigma_px). sigma_px <= 0 leaves it as is.
 * Returns 0, or -1 with `err` when scratch memory cannot be had. */
int lb_gaussian_blur(lb_image *img, double sigma_px, lb_error *err);

/* The normalised Gaussian kernel of sigma_px: *radius = ceil(3 sigma_px),
 * 2*radius+1 weights summing to 1. Caller frees. NULL with `err`. */
float *lb_gaussian_kernel(double sigma_px, int *radius, lb_error *err);

#endif
