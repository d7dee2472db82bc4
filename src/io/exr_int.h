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

/* Where the library's messages go on this thread: buf (256 bytes, kept
 * for lb_exr_fail instead of the source's msg), or NULL for the source's
 * again. A decode on several threads gives each its own. (exr_src.c) */
void lb_exr_msg_sink(char *buf);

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
 * channels in want[] (half or float; -1 = none: 0), handed one row at a
 * time to `put`, with the index of the thread that decoded it.
 *
 * The library reads and decompresses each chunk (a block of scanlines, a
 * tile) into its own buffer, in the file's layout; our unpacker (not the
 * library's) takes the wanted channels, by their index, never by their
 * place in the file, straight from it into an interleaved strip of
 * display rows, half to float as the library converts. ZIP and ZIPS
 * chunks are inflated by our step (libdeflate's zlib decompressor, one a
 * thread, for the library's zlib uncompress; the predictor undone 16
 * bytes at a time), whose result the unpacker
 * reads in ZIP's own split byte order, without the library's interleave
 * pass. OpenEXRCore 3.1.5's own unpackers for parts of 3 or 4 channels
 * have two faults (swapped four-channel half to float bodies: RGBA out of
 * a file's A, B, G, R came out in file order; a fast path that writes to
 * a skipped channel's NULL pointer): neither is used.
 *
 * With threads > 1 the units (a chunk of scanlines, a row of tiles) are
 * shared out among that many threads, the caller's one of them, each with
 * its own pipeline and strip; `put` is then called from several threads
 * at once, for different rows. A decode on several threads that fails is
 * run again on one (after `restart`), so that its error is the one a
 * single thread gives. */
struct lb_exr_rows {
	exr_context_t ctx;
	const struct lb_exr_src *s;
	int part;
	int c;
	int want[4];		/* channel index of each float, -1 = none */
	int threads;		/* 0 or 1: the caller's alone */
	exr_attr_box2i_t dw, disp;
	void (*put)(void *ctx, int thread, int y, const float *row);
	void *put_ctx;
	void (*restart)(void *ctx);	/* before a decode runs again; NULL */
	int check_only;		/* decompress every chunk, unpack nothing */
	float dummy;		/* where a check's channel "goes" */
	const lb_cancel *stop;	/* polled before each chunk; NULL: never */
};

/* At most this many threads decode one part. */
#define LB_EXR_MAX_THREADS 8

/* A half (IEEE 754 binary16, as stored) as a float, as OpenEXRCore's
 * software conversion gives it (Imath's: exact, NaN payloads kept). */
float lb_exr_half_to_float(uint16_t h);

/* ZIP's predictor undone over buf[0, n): each byte the one before it plus
 * it, less 128 (mod 256), the first as it is. */
void lb_exr_zip_reconstruct(uint8_t *buf, size_t n);

/* Decode part r->part chunk by chunk into r->put (or, r->check_only, only
 * decompress every chunk). 0, or -1 with err. (exr_decode.c) */
int lb_exr_decode_rows(struct lb_exr_rows *r, lb_error *err);

#endif
