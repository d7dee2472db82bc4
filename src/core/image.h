/* In-memory images: float images for computation (lb_image) and 8/16-bit
 * rasters ready for encoding (lb_raster). */
#ifndef LB_IMAGE_H
#define LB_IMAGE_H

#include <stddef.h>
#include <stdint.h>

#include "error.h"

/* Largest image any litblit buffer may hold, whatever a caller's own limit. */
#define LB_IMAGE_MAX_SIDE 65535
#define LB_IMAGE_MAX_BYTES ((size_t)1 << 34)

/* A float image, `c` interleaved channels (1..4) per pixel, values used as
 * stored (no gamma), row-major, no padding: px[(y * w + x) * c + ch]. */
typedef struct lb_image {
	int w, h, c;
	float *px;
} lb_image;

/* Allocate a zeroed w x h x c image. Returns NULL and fills `err` on a bad
 * size or allocation failure. Free with lb_image_free. */
lb_image *lb_image_new(int w, int h, int c, lb_error *err);

/* Deep copy; NULL with `err` on failure. */
lb_image *lb_image_dup(const lb_image *img, lb_error *err);

/* Frees the image and its pixels; NULL is a no-op. */
void lb_image_free(lb_image *img);

/* An integer raster: `channels` (1..4) samples of `depth` bits (8 or 16) per
 * pixel. 16-bit samples are uint16_t in host byte order. stride is in bytes. */
typedef struct lb_raster {
	int w, h, channels, depth;
	size_t stride;
	unsigned char *data;
} lb_raster;

/* Allocate a zeroed raster; NULL with `err` on a bad size or no memory.
 * Free with lb_raster_free. */
lb_raster *lb_raster_new(int w, int h, int channels, int depth, lb_error *err);

/* Frees the raster and its samples; NULL is a no-op. */
void lb_raster_free(lb_raster *r);

/* A float image quantised (lb_q8 / lb_q16) into a new raster of the same
 * size and channels, depth 8 or 16. NULL with err. */
lb_raster *lb_raster_from_image(const lb_image *img, int depth, lb_error *err);

/* Quantise v in [0,1] (clamped) to 8 or 16 bits, round to nearest. */
/* Written so the compiler emits maxss/minss (no branch, no libm call);
 * NaN maps to 0. */
static inline float
lb_clamp01(float v)
{
	float c = v > 0.0f ? v : 0.0f;

	return c < 1.0f ? c : 1.0f;
}

static inline uint8_t
lb_q8(float v)
{
	return (uint8_t)(lb_clamp01(v) * 255.0f + 0.5f);
}

static inline uint16_t
lb_q16(float v)
{
	return (uint16_t)(lb_clamp01(v) * 65535.0f + 0.5f);
}

#endif
