/* The error and warning callbacks of every png_struct of ours, reading or
 * writing: libpng never prints. */
#include "io/png_int.h"

#include <string.h>

/* libpng calls this on a fatal error; it must not return. */
void
lb_png_on_error(png_structp png, png_const_charp msg)
{
	struct lb_png_ctx *c = png_get_error_ptr(png);

	if (!c->set) {
		if (strstr(msg, "memory") != NULL)
			lb_error_nomem(c->err, "PNG codec");
		else if (strstr(msg, "too large") != NULL ||
			 strstr(msg, "limit") != NULL)
			/* png_set_user_limits / png_set_chunk_malloc_max */
			lb_error_set(c->err, LB_ELIMIT, NULL,
				     "PNG data over a size limit: %s", msg);
		else
			lb_error_set(c->err, LB_EFORMAT, NULL, "%s: %s",
				     c->what, msg);
		c->set = 1;
	}
	png_longjmp(png, 1);
}

/* Warnings (ancillary CRC errors, benign oddities) are not the caller's
 * business and must not reach stderr. */
void
lb_png_on_warning(png_structp png, png_const_charp msg)
{
	(void)png;
	(void)msg;
}
