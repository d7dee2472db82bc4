/* OpenEXR input with OpenEXRCore, the C API of OpenEXR 3: the normal and
 * position passes 3D packages render (Blender's multilayer files first),
 * as guides and float images. Every limit is checked from the header
 * before a pixel is decoded; one library context per call (thread-safe). */
#ifndef LB_EXR_H
#define LB_EXR_H

#include <stddef.h>
#include <stdint.h>

#include "core/cancel.h"
#include "core/error.h"
#include "core/guide.h"
#include "core/image.h"

/* At most this many channels in a part (Blender's busiest view layer has
 * a few dozen). Over it: LB_ELIMIT, field "exr.channels". */
#define LB_EXR_MAX_CHANNELS 1024
/* A chunk (a tile, or a block of scanlines) decodes as one buffer of all
 * its channels, whichever are read: every compression codes them as one
 * stream. So its decoded size is what one decode holds (twice, with the
 * library's scratch buffer), and is capped from the header, before any
 * pixel: LB_ELIMIT, field "exr.chunk". Writers make small chunks:
 * OpenImageIO and most renderers 64x64 tiles (1024 float channels: 16
 * MiB), Blender 16 or 32 scanlines (8K wide, 32 lines, 64 float
 * channels: 60 MiB). */
#define LB_EXR_MAX_CHUNK_BYTES ((uint64_t)64 << 20)
/* Tiles at most this many pixels a side (writers use 16..512). */
#define LB_EXR_MAX_TILE_SIDE 4096
/* One chunk decodes to at most this many times its packed bytes: deflate
 * tops out at ~1032:1, PXR24 packs floats into 24 bits before it
 * (x 4/3: ~1376:1), RLE 64:1, B44 11:1. Over it: LB_ELIMIT, "exr.chunk". */
#define LB_EXR_MAX_CHUNK_RATIO 1400
/* The samples of a file, data-window pixels x channels summed over every
 * part, at most max_pixels x this: what a check of every chunk decodes
 * (a 1080p frame with 512 channels, a max_pixels one with 64).
 * LB_ELIMIT, field "exr.samples". */
#define LB_EXR_MAX_SAMPLES_PER_PIXEL 64
/* The header's attributes (names, values) of all parts together, at most
 * this many bytes; renderers write a few KB (Blender's: under 1 KB).
 * LB_EFORMAT, field "exr.header", naming the largest attribute. */
#define LB_EXR_MAX_HEADER_BYTES ((size_t)1 << 20)
/* Bytes of a file that belong to no chunk (after the last one, or between
 * two) that lb_exr_verify lets pass; more: LB_EFORMAT, "exr.trailing". */
#define LB_EXR_MAX_SLACK 64
/* A header whose pixels decode to more than this many times the file's
 * size is refused as a decompression bomb. ZIP's own ceiling is ~1032:1;
 * a render with a mostly empty background compresses to 10..200:1. */
#define LB_EXR_MAX_RATIO 1100
#define LB_EXR_NAME_MAX 256

/* What lb_exr_probe found: the image size (the display window), and the
 * part and channels it reads. layer is "" for plain R, G, B. */
typedef struct lb_exr_info {
	int w, h;
	int parts;
	int part;
	int tiled;
	int channels;	/* of the first part */
	int bit_depth;	/* 16 (half) or 32 (float): its widest channel */
	char layer[LB_EXR_NAME_MAX];
	char chan[3][LB_EXR_NAME_MAX];	/* x, y, z (or R, G, B) */
	char alpha[LB_EXR_NAME_MAX];	/* "" when the file has none */
} lb_exr_info;

/* Whether buf starts with the OpenEXR magic number (76 2f 31 01). */
int lb_exr_is(const void *buf, size_t len);

/* Read the header of an EXR in memory, check its limits (display window
 * 1..65535 a side and w*h <= max_pixels, 0 = LB_PNG_DEFAULT_MAX_PIXELS;
 * the data window likewise; at most LB_EXR_MAX_CHANNELS channels; tiles
 * and chunks against LB_EXR_MAX_TILE_SIDE and LB_EXR_MAX_CHUNK_BYTES; the
 * samples of all parts against max_pixels x LB_EXR_MAX_SAMPLES_PER_PIXEL;
 * the attributes against LB_EXR_MAX_HEADER_BYTES; the decoded size
 * against the file's) and choose the layer: `layer` a prefix
 * ("ViewLayer.Normal", or "Normal", which also matches a view layer's
 * "*.Normal"), NULL or "" for the first of *.Normal, Normal, N, then R,G,B;
 * components X,Y,Z or R,G,B (either case). Alpha: <layer>.A, then <view
 * layer>.Combined.A, then A. 0, or -1 with an LB_EFORMAT / LB_ELIMIT error;
 * a missing layer lists those the file has ('no layer "Normal" (layers:
 * ViewLayer.Combined, ViewLayer.Depth)'). */
int lb_exr_probe(const void *buf, size_t len, uint64_t max_pixels,
		 const char *layer, lb_exr_info *info, lb_error *err);

/* Decode the chosen layer straight into a guide, converted by `cv`, a
 * strip of scanlines or a row of tiles at a time. Every channel is found
 * by its name, whatever its place in the file (a plain RGBA file holds
 * A, B, G, R); half and float channels in any mix; a channel of 32-bit
 * integers is refused when it holds the normals ('channel R holds 32-bit
 * integers; ...'), not read when it is the alpha or another pass; every
 * compression the library decodes (DWAA and DWAB, which OpenEXRCore 3.1.5
 * cannot, are refused by name); scanline and tiled (level 0 of MIP and RIP
 * maps), single and multi-part files. Pixels of the display window outside
 * the data window are background. NULL with `err`; free with
 * lb_guide_free. */
lb_guide *lb_exr_decode_guide(const void *buf, size_t len, uint64_t max_pixels,
			      const char *layer, const lb_guide_conv *cv,
			      lb_exr_info *info, lb_error *err);

/* lb_exr_decode_guide on up to `threads` threads (<= 1: the caller's
 * alone; at most 8), the caller's one of them: the chunks shared out, each
 * thread with its own decoding buffers (memory: that many times one
 * thread's). The guide, its counts and any error are the same whatever
 * the count. */
lb_guide *lb_exr_decode_guide_threads(const void *buf, size_t len,
				      uint64_t max_pixels, const char *layer,
				      const lb_guide_conv *cv, int threads,
				      lb_exr_info *info, lb_error *err);

/* The chosen layer as a float image of its 3 channels, plus alpha as a
 * fourth when the file has one (a position pass). NULL with `err`; free
 * with lb_image_free. */
lb_image *lb_exr_decode(const void *buf, size_t len, uint64_t max_pixels,
			const char *layer, lb_exr_info *info, lb_error *err);

/* Check an upload: the header and its limits, that the file is its header
 * and chunks and nothing else (no more than LB_EXR_MAX_SLACK bytes outside
 * them: a store keeps uploads verbatim), and that every chunk of every
 * part decodes (each checked against LB_EXR_MAX_CHUNK_BYTES and
 * LB_EXR_MAX_CHUNK_RATIO before it is decoded), without choosing a layer
 * or keeping pixels: memory stays about 2 x LB_EXR_MAX_CHUNK_BYTES,
 * whatever the file. 0, or -1 with the error a decode would give, or the
 * layout's (LB_EFORMAT, field "exr.trailing"). */
int lb_exr_verify(const void *buf, size_t len, uint64_t max_pixels,
		  lb_exr_info *info, lb_error *err);

/* lb_exr_verify that polls `stop` (NULL: never) before each chunk it
 * decodes: for a verification with a deadline, or one a shutdown stops.
 * -1 with LB_ECANCELED when it stopped (lb_cancel_check's message). A
 * check of a file within the limits above decodes at most
 * max_pixels x LB_EXR_MAX_SAMPLES_PER_PIXEL samples (4 GiB of float
 * pixels at the default max_pixels): the deadline is what bounds its
 * time. */
int lb_exr_verify_until(const void *buf, size_t len, uint64_t max_pixels,
			const lb_cancel *stop, lb_exr_info *info, lb_error *err);

/* The header and its limits only, as lb_exr_verify checks them (no layer
 * chosen, no chunk read): info's size, parts, channels and bit depth. 0,
 * or -1 with err. */
int lb_exr_header(const void *buf, size_t len, uint64_t max_pixels,
		  lb_exr_info *info, lb_error *err);

#endif
