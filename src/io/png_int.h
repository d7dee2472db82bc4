/* Internal to the PNG codec (png_load.c, png_save.c, png_err.c): the
 * per-call state libpng's callbacks reach, and the error callbacks both
 * directions share. */
#ifndef LB_PNG_INT_H
#define LB_PNG_INT_H

#include <png.h>

#include <stddef.h>

#include "core/error.h"

/* Per-call state reachable from libpng's callbacks. `set` says a callback
 * already wrote the precise error, so lb_png_on_error must not overwrite
 * it. */
struct lb_png_ctx {
	lb_error *err;
	const char *what;	/* "corrupt PNG data" or "PNG encode failed" */
	int set;
	/* reading from memory */
	const unsigned char *buf;
	size_t len, pos;
	/* writing to memory */
	unsigned char *out;
	size_t outlen, outcap, outmax;
};

/* libpng's error callback (its error pointer is a struct lb_png_ctx):
 * the message into the context's err unless a callback set it already,
 * then longjmp; never returns. */
void lb_png_on_error(png_structp png, png_const_charp msg);

/* libpng's warning callback: drops the warning. */
void lb_png_on_warning(png_structp png, png_const_charp msg);

#endif
