/* Animation files from frames: animated WebP (libwebp's WebPAnimEncoder),
 * MP4 (H.264, libx264) and WebM (VP9 with alpha, libvpx) through FFmpeg's
 * libavcodec/libavformat, and GIF (libavcodec's encoder, one palette per
 * animation from libavfilter's palettegen/paletteuse). One writer per
 * call chain; writers share no state, so threads may each write one.
 * The names, defaults and checks (anim_format.c) need none of the codec
 * libraries, which only lb_anim_open and what follows it link. */
#ifndef LB_ANIM_H
#define LB_ANIM_H

#include "core/error.h"
#include "core/image.h"

typedef enum lb_anim_format {
	LB_ANIM_WEBP = 0,
	LB_ANIM_MP4,
	LB_ANIM_WEBM,
	LB_ANIM_GIF,
	LB_ANIM_NFORMATS
} lb_anim_format;

/* "webp", "mp4", "webm" or "gif", case-insensitive: 0, or -1 with an
 * LB_EINVAL error naming the accepted ones. *out is untouched on failure. */
int lb_anim_format_parse(const char *name, lb_anim_format *out, lb_error *err);

/* The format a file name's extension names ("out.WebP" -> webp), as
 * lb_anim_format_parse; the error names the path when it has no extension
 * or an unknown one. */
int lb_anim_format_from_path(const char *path, lb_anim_format *out,
			     lb_error *err);

/* "webp", "mp4", "webm", "gif"; NULL for a value out of range. Static. */
const char *lb_anim_format_name(lb_anim_format f);

/* "image/webp", "video/mp4", "video/webm", "image/gif"; NULL out of range. */
const char *lb_anim_mime(lb_anim_format f);

/* Largest fps lb_anim_open takes; GIF, whose delays are hundredths of a
 * second that players stretch below 2/100 s, takes at most
 * LB_ANIM_GIF_MAX_FPS. */
#define LB_ANIM_MAX_FPS 1000.0
#define LB_ANIM_GIF_MAX_FPS 50.0

/* How to write: lb_anim_opts_init gives the defaults. */
typedef struct lb_anim_opts {
	lb_anim_format format;
	double fps;		/* > 0; frame i starts at i / fps seconds */
	/* -1: the format's default: WebP lossless; MP4 CRF 18; WebM CRF 24.
	 * 0..100, higher = better: WebP lossy at that quality (alpha kept
	 * lossless); MP4 CRF 51 (0) .. 1 (100); WebM CRF 63 (0) .. 0 (100).
	 * GIF has no quality: any value is accepted and ignored. */
	int quality;
	unsigned char background[3];	/* RGB the MP4 (no alpha) is put on */
	/* times the animation plays, 0 = forever (WebP, GIF; a video's
	 * player decides) */
	int loop;
} lb_anim_opts;

/* WebP, 24 fps, quality -1, white background, loop 0 (forever). */
void lb_anim_opts_init(lb_anim_opts *o);

/* A background colour as written by users: "RRGGBB" in hex, a leading '#'
 * allowed ("ffffff" is white). 0 with rgb set, or -1 (rgb untouched). */
int lb_anim_parse_background(const char *s, unsigned char rgb[3]);

/* The checks lb_anim_open makes before anything is allocated or opened
 * (below): 0, or -1 with an LB_EINVAL err naming the value and its
 * bounds (field "fps", "quality", "loop", "format" where it is one). */
int lb_anim_check(int w, int h, const lb_anim_opts *o, lb_error *err);

typedef struct lb_anim lb_anim;

/* Start writing an animation of w x h frames to `path` as `o` says. The
 * file is created (or truncated) now and complete after lb_anim_close;
 * the caller makes it atomic by passing a temporary name and renaming it
 * (lb_anim_close syncs the file first). Checked before any allocation: w
 * and h in 1..LB_IMAGE_MAX_SIDE (H.264 and VP9: the codec's own limit,
 * 16384 and 65536), fps in (0, LB_ANIM_MAX_FPS] (GIF: at most
 * LB_ANIM_GIF_MAX_FPS), quality -1 or 0..100, loop 0..65535.
 * MP4 and WebM store 4:2:0 chroma, which needs even sizes: an odd width or
 * height is padded to the next even one by repeating the last column or
 * row (the video is then one pixel wider or taller); WebP and GIF keep the
 * size as is. Returns the writer, which the caller ends with lb_anim_close
 * or lb_anim_abort; NULL with err (LB_EINVAL for a bad argument, LB_EIO /
 * LB_ENOSPACE naming the path, LB_ENOMEM, LB_EFORMAT when the codec
 * library refuses, with its reason) and nothing left open. A GIF keeps
 * its frames in an unnamed temporary file (in path's folder when the
 * filesystem allows, else in TMPDIR) until lb_anim_close, which needs
 * them twice (palette, then frames). FFmpeg's log goes to a per-thread
 * buffer that error messages quote; nothing is printed. */
lb_anim *lb_anim_open(const char *path, int w, int h, const lb_anim_opts *o,
		      lb_error *err);

/* Add the next frame: a raster (1 gray, 2 gray+alpha, 3 RGB, 4 RGBA
 * channels; depth 8 or 16, scaled to 8 bits) of the size given at open.
 * Alpha is straight (not premultiplied); without it frames are opaque.
 * The frame is only read. 0, or -1 with err (LB_EINVAL for a wrong size,
 * channel count or depth: the writer stays usable; any other error leaves
 * it only fit for lb_anim_abort). Identical consecutive WebP frames are
 * stored by libwebp as one frame of their summed duration. */
int lb_anim_add(lb_anim *a, const lb_raster *frame, lb_error *err);

/* Finish the file: flush the encoder, write the trailer (or assemble the
 * WebP, or encode the GIF's frames on its palette), fsync. At least one
 * frame must have been added. 0, or -1 with err (the file is then
 * incomplete: the caller removes it). Frees `a` either way. */
int lb_anim_close(lb_anim *a, lb_error *err);

/* Free a writer without finishing its file (the caller removes the file).
 * NULL is a no-op. */
void lb_anim_abort(lb_anim *a);

#endif
