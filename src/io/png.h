/* PNG decode and encode with libpng: every size checked from the header
 * before a pixel is allocated, one error context per call (thread-safe). */
#ifndef LB_PNG_H
#define LB_PNG_H

#include <stddef.h>
#include <stdint.h>

#include "core/error.h"
#include "core/guide.h"
#include "core/image.h"

#define LB_PNG_DEFAULT_MAX_PIXELS 16777216u
#define LB_PNG_DEFAULT_LEVEL 1

/* What a PNG header says. channels counts samples after palette expansion
 * (palette -> 3, or 4 with tRNS); bit_depth is the stored depth (1..16).
 * tRNS follows IHDR, so lb_png_probe reports channels without it, while
 * lb_png_decode reports what it decoded (tRNS adds alpha to any type). */
typedef struct lb_png_info {
	int w, h;
	int channels;	/* 1 gray, 2 gray+alpha, 3 RGB, 4 RGBA */
	int bit_depth;
	int color_type;	/* PNG_COLOR_TYPE_* as stored */
	int interlaced;
} lb_png_info;

/* Read only the header of a PNG in memory and check it: signature, IHDR,
 * dimensions 1.. and w*h <= max_pixels (0 = the default limit). 0, or -1
 * with an LB_EFORMAT / LB_ELIMIT error that names the problem. */
int lb_png_probe(const void *buf, size_t len, uint64_t max_pixels,
		 lb_png_info *info, lb_error *err);

/* Decode a whole PNG in memory to a float image with samples in [0, 1]
 * exactly as stored (no gamma, sRGB or ICC conversion: sample / (2^depth - 1),
 * 16-bit precision kept). Palette expands to RGB(A), low depths to 8 bits.
 * Refuses before allocating pixels: bad signature, w or h 0, w*h over
 * max_pixels (0 = default), truncated or corrupt data, oversize chunks.
 * `info` (may be NULL) receives the header. NULL with `err` on failure;
 * the caller frees the image with lb_image_free. */
lb_image *lb_png_decode(const void *buf, size_t len, uint64_t max_pixels,
			lb_png_info *info, lb_error *err);

/* Decode a normal map straight into its guide, converted by `cv` (NULL:
 * packed, y up: lb_guide_from_image of lb_png_decode's image, same bits),
 * one row at a time, without the whole float image: 3 or 4 channels, else
 * an error naming the count. NULL with `err` on failure; free with
 * lb_guide_free. */
lb_guide *lb_png_decode_guide(const void *buf, size_t len, uint64_t max_pixels,
			      const lb_guide_conv *cv, lb_png_info *info,
			      lb_error *err);

/* Check a whole PNG in memory as lb_png_decode does (header, every row,
 * CRCs, through IEND) without keeping the pixels: one row of memory (the
 * whole stored image for an interlaced file). For uploads that are stored,
 * not rendered, yet. 0, or -1 with the error lb_png_decode would give. */
int lb_png_verify(const void *buf, size_t len, uint64_t max_pixels,
		  lb_png_info *info, lb_error *err);

/* The chunk structure of a PNG file as an upload must have it: every
 * chunk whole, nothing after IEND, ancillary chunks (text, private data)
 * of at most max_ancillary bytes in all. 0, or -1 with LB_EFORMAT or
 * LB_ELIMIT. The pixels are lb_png_verify's. */
int lb_png_check_container(const void *buf, size_t len, size_t max_ancillary,
			   lb_error *err);

/* Encode a raster (1..4 channels, 8 or 16 bit) as PNG at zlib `level`
 * (0..9). On success *out is a malloc'd buffer the caller frees and *outlen
 * its size; on failure -1 with `err` and *out untouched. */
int lb_png_encode(const lb_raster *r, int level, unsigned char **out,
		  size_t *outlen, lb_error *err);

/* Read and decode a PNG file (at most 1 GiB of file). NULL with `err`
 * naming the path on failure. */
lb_image *lb_png_read_file(const char *path, uint64_t max_pixels,
			   lb_png_info *info, lb_error *err);

/* The header of a PNG file, from its first bytes, checked as lb_png_probe
 * checks it. 0, or -1 with an error naming the path: LB_EIO (it cannot be
 * opened or read), or lb_png_probe's (not a PNG, truncated, over
 * max_pixels: "PATH: not a PNG file (bad signature)"). */
int lb_png_file_info(const char *path, uint64_t max_pixels, lb_png_info *info,
		     lb_error *err);

/* Encode and write atomically (lb_file_write_atomic). 0 or -1 with `err`
 * naming the path. */
int lb_png_write_file(const char *path, const lb_raster *r, int level,
		      lb_error *err);

#endif
