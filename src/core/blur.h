/* Gaussian blurs of interleaved float images in place, clamp-to-edge:
 * the exact separable one (the separation's base, the guidance's
 * smoothing) and, for a large sigma, one on cells. */
#ifndef LB_BLUR_H
#define LB_BLUR_H

#include "cancel.h"
#include "error.h"
#include "image.h"

/* Separable Gaussian blur of an interleaved float image in place,
 * clamp-to-edge, radius ceil(3 sigma_px). sigma_px <= 0 leaves it as is.
 * Returns 0, or -1 with `err` when scratch memory cannot be had. */
int lb_gaussian_blur(lb_image *img, double sigma_px, lb_error *err);

/* lb_gaussian_blur polling `stop` once a row of each pass: -1 with an
 * LB_ECANCELED err when it says stop (img then half blurred: the caller
 * discards it). */
int lb_gaussian_blur_until(lb_image *img, double sigma_px,
			   const lb_cancel *stop, lb_error *err);

/* A stand-in for lb_gaussian_blur_until at a large sigma_px (the
 * separation uses it above 32 pixels): each pass averages the pixels in
 * cells of about sigma_px / 8, blurs the cells and interpolates back,
 * clamp-to-edge kept: O(w h) whatever sigma_px is, within a few
 * ten-thousandths of the exact Gaussian there (test_separate.c). Polls
 * `stop` once a row: -1 with LB_ECANCELED (img half blurred), or -1 with
 * `err` when scratch memory cannot be had. */
int lb_gaussian_blur_cells_until(lb_image *img, double sigma_px,
				 const lb_cancel *stop, lb_error *err);

/* The normalised Gaussian kernel of sigma_px: *radius = ceil(3 sigma_px),
 * 2*radius+1 weights summing to 1. Caller frees. NULL with `err`. */
float *lb_gaussian_kernel(double sigma_px, int *radius, lb_error *err);

#endif
