/* Internal to the OpenEXR reader (exr*.c): the file in memory behind the
 * library's context, the layer a decode reads, the rows it decodes, and
 * the steps the files share. Each step fills the caller's lb_error. */
#ifndef LB_EXR_INT_H
#define LB_EXR_INT_H

#include <stddef.h>
#include <stdint.h>

#include <openexr.h>

#include "core/cancel.h"
#include "core/error.h"
#include "io/exr.h"

/* The file in memory, and the library's last message for our error. */
struct lb_exr_src {
	const unsigned char *p;
	size_t len;
	char msg[256];
};

/* An error of the library as ours (LB_EFORMAT, LB_ENOMEM): "OpenEXR
 * WHAT: " and its message when it gave one. Returns -1. (exr_src.c) */
int lb_exr_fail(lb_error *err, const struct lb_exr_src *s, exr_result_t rv,
		const char *what);

/* Open the EXR in buf for reading its header into *ctx, s its source (the
 * caller's, for as long as ctx lives). 0, or -1 with err (ctx finished).
 * (exr_src.c) */
int lb_exr_open(struct lb_exr_src *s, const void *buf, size_t len,
		exr_context_t *ctx, lb_error *err);

/* The header's checks and limits (lb_exr_probe's list) over every part
 * (part < 0) or one, then the bomb check; fills info's size, parts,
 * channels and bit depth. 0, or -1 with err. (exr_header.c) */
int lb_exr_check_header(exr_context_t ctx, const struct lb_exr_src *s,
			uint64_t max_pixels, int part, lb_exr_info *info,
			lb_error *err);

/* The channels a decode reads: part, the x, y, z components' and the
 * alpha's indices in its channel list (alpha -1: none), their layer. */
struct lb_exr_choice {
	int part;
	int xyz[3];
	int alpha;
	char layer[LB_EXR_NAME_MAX];
};

/* lb_exr_probe on an open context: the header checked, the layer and its
 * alpha chosen into *c, info filled. 0, or -1 with err. (exr_channels.c) */
int lb_exr_choose(exr_context_t ctx, const struct lb_exr_src *s,
		  uint64_t max_pixels, const char *layer,
		  struct lb_exr_choice *c, lb_exr_info *info, lb_error *err);

/* Rows of the display window as they are decoded: `c` floats a pixel, the
 * channels in want[] (-1 = none: 0), handed one row at a time to `put`.
 *
 * The library decodes each wanted channel into a plane of its own (one
 * float a pixel), found by the channel's index, never by its place in the
 * file; this code interleaves the planes into rows. OpenEXRCore picks a
 * specialised unpacker for parts of 3 or 4 channels from the layout of the
 * output pointers, and 3.1.5 has two faults there: its four-channel half
 * to float unpackers for interleaved output have swapped bodies (RGBA out
 * of a file's A, B, G, R, most EXRs, came out in file order: alpha = R),
 * and it takes a fast path without checking that every channel is filled
 * (a skipped channel's NULL pointer is written to). So: planes, which
 * match no interleaved layout; and in a part of 4 channels or fewer, the
 * channels not wanted are decoded too, in their own type, into planes of
 * their own, which leaves the library either a complete planar half to
 * float layout (whose unpacker is right) or its generic unpacker. */
struct lb_exr_rows {
	exr_context_t ctx;
	const struct lb_exr_src *s;
	int part;
	int c;
	int want[4];		/* channel index of each float, -1 = none */
	exr_attr_box2i_t dw, disp;
	float *strip;		/* lines of the data window: planes */
	size_t plane;		/* floats a plane: dw width x lines */
	int planes;		/* c, and one a channel not wanted (<= 4) */
	exr_result_t (*decompress)(exr_decode_pipeline_t *);	/* the library's */
	float *row;		/* one display row: disp width x c */
	void (*put)(void *ctx, int y, const float *row);
	void *put_ctx;
	int check_only;		/* decompress every chunk, unpack nothing */
	float dummy;		/* where a check's channel "goes" */
	const lb_cancel *stop;	/* polled before each chunk; NULL: never */
};

/* Decode part r->part chunk by chunk into r->put (or, r->check_only, only
 * decompress every chunk). 0, or -1 with err. (exr_decode.c) */
int lb_exr_decode_rows(struct lb_exr_rows *r, lb_error *err);

#endif
