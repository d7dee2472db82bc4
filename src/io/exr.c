/* OpenEXR input with OpenEXRCore: the file in memory as the library's
 * source, and the reader's API (probe, decode to a guide or an image, the
 * header alone). The header's checks are exr_header.c's, the choice of
 * layer exr_channels.c's, the chunks' decoding exr_decode.c's, an
 * upload's verification exr_verify.c's. */
#include "io/exr.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <openexr.h>

#include "io/exr_int.h"
#include "io/png.h"

static int64_t
src_read(exr_const_context_t ctxt, void *ud, void *buf, uint64_t sz,
	 uint64_t off, exr_stream_error_func_ptr_t error_cb)
{
	struct lb_exr_src *s = ud;

	(void)ctxt;
	(void)error_cb;
	if (off >= s->len)
		return 0;
	if (sz > s->len - off)
		sz = s->len - off;
	memcpy(buf, s->p + off, sz);
	return (int64_t)sz;
}

static int64_t
src_size(exr_const_context_t ctxt, void *ud)
{
	(void)ctxt;
	return (int64_t)((struct lb_exr_src *)ud)->len;
}

static void
src_error(exr_const_context_t ctxt, exr_result_t code, const char *msg)
{
	void *ud = NULL;

	(void)code;
	if (exr_get_user_data(ctxt, &ud) == EXR_ERR_SUCCESS && ud != NULL) {
		struct lb_exr_src *s = ud;

		snprintf(s->msg, sizeof s->msg, "%s", msg);
	}
}

/* An error of the library as ours: its message when it gave one. */
int
lb_exr_fail(lb_error *err, const struct lb_exr_src *s, exr_result_t rv,
	    const char *what)
{
	return lb_error_set(err, rv == EXR_ERR_OUT_OF_MEMORY ? LB_ENOMEM : LB_EFORMAT,
			    NULL, "OpenEXR %s: %s", what,
			    s->msg[0] ? s->msg : exr_get_default_error_message(rv));
}

int
lb_exr_open(struct lb_exr_src *s, const void *buf, size_t len,
	    exr_context_t *ctx, lb_error *err)
{
	exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
	exr_result_t rv;

	s->p = buf;
	s->len = len;
	s->msg[0] = '\0';
	if (!lb_exr_is(buf, len))
		return lb_error_set(err, LB_EFORMAT, NULL,
				    "not an OpenEXR file (bad magic number)");
	init.user_data = s;
	init.read_fn = src_read;
	init.size_fn = src_size;
	init.error_handler_fn = src_error;
	init.max_image_width = LB_IMAGE_MAX_SIDE;
	init.max_image_height = LB_IMAGE_MAX_SIDE;
	init.max_tile_width = LB_IMAGE_MAX_SIDE;
	init.max_tile_height = LB_IMAGE_MAX_SIDE;
	init.flags = EXR_CONTEXT_FLAG_DISABLE_CHUNK_RECONSTRUCTION;
	rv = exr_start_read(ctx, "<memory>", &init);
	if (rv != EXR_ERR_SUCCESS) {
		exr_finish(ctx);
		return lb_exr_fail(err, s, rv, "header");
	}
	return 0;
}

int
lb_exr_is(const void *buf, size_t len)
{
	static const unsigned char magic[4] = { 0x76, 0x2f, 0x31, 0x01 };

	return buf != NULL && len >= 4 && memcmp(buf, magic, 4) == 0;
}


int
lb_exr_probe(const void *buf, size_t len, uint64_t max_pixels,
	     const char *layer, lb_exr_info *info, lb_error *err)
{
	exr_context_t ctx = NULL;
	struct lb_exr_src s;
	struct lb_exr_choice c;
	lb_exr_info tmp;
	int rc;

	if (max_pixels == 0)
		max_pixels = LB_PNG_DEFAULT_MAX_PIXELS;
	if (lb_exr_open(&s, buf, len, &ctx, err) != 0)
		return -1;
	rc = lb_exr_choose(ctx, &s, max_pixels, layer, &c, info ? info : &tmp,
			   err);
	exr_finish(&ctx);
	return rc;
}


/* ---- pixels ---- */

/* What a decode into a guide fills: the guide (made once the header is
 * known) and the conversion of its rows. */
struct guide_out {
	lb_guide *g;
	const lb_guide_conv *cv;
};

static void
put_guide(void *ctx, int y, const float *row)
{
	struct guide_out *o = ctx;

	lb_guide_put_row(o->g, y, row, o->g->has_alpha ? 4 : 3, o->cv);
}

/* Probe, then decode the chosen channels row by row into `put`. */
static int
decode(const void *buf, size_t len, uint64_t max_pixels, const char *layer,
       lb_exr_info *info, int (*make)(void *, const lb_exr_info *, lb_error *),
       void (*put)(void *, int, const float *), void *put_ctx, lb_error *err)
{
	exr_context_t ctx = NULL;
	struct lb_exr_src s;
	struct lb_exr_choice c;
	lb_exr_info tmp;
	struct lb_exr_rows r;
	int rc = -1;

	if (info == NULL)
		info = &tmp;
	if (max_pixels == 0)
		max_pixels = LB_PNG_DEFAULT_MAX_PIXELS;
	if (lb_exr_open(&s, buf, len, &ctx, err) != 0)
		return -1;
	if (lb_exr_choose(ctx, &s, max_pixels, layer, &c, info, err) != 0 ||
	    make(put_ctx, info, err) != 0)
		goto out;
	memset(&r, 0, sizeof r);
	r.ctx = ctx;
	r.s = &s;
	r.part = c.part;
	r.c = c.alpha >= 0 ? 4 : 3;
	for (int k = 0; k < 3; k++)
		r.want[k] = c.xyz[k];
	r.want[3] = c.alpha;
	r.put = put;
	r.put_ctx = put_ctx;
	rc = lb_exr_decode_rows(&r, err);
out:
	exr_finish(&ctx);
	return rc;
}

static int
make_guide(void *ctx, const lb_exr_info *info, lb_error *err)
{
	struct guide_out *o = ctx;

	o->g = lb_guide_new(info->w, info->h, err);
	if (o->g == NULL)
		return -1;
	o->g->has_alpha = info->alpha[0] != '\0';
	return 0;
}

lb_guide *
lb_exr_decode_guide(const void *buf, size_t len, uint64_t max_pixels,
		    const char *layer, const lb_guide_conv *cv,
		    lb_exr_info *info, lb_error *err)
{
	static const lb_guide_conv def = { .signed_values = 1, .fg_by_length = 1 };
	struct guide_out o = { NULL, cv != NULL ? cv : &def };

	if (decode(buf, len, max_pixels, layer, info, make_guide, put_guide, &o,
		   err) != 0) {
		lb_guide_free(o.g);
		return NULL;
	}
	lb_guide_index(o.g);
	return o.g;
}

static int
make_image(void *ctx, const lb_exr_info *info, lb_error *err)
{
	lb_image **img = ctx;

	*img = lb_image_new(info->w, info->h, info->alpha[0] ? 4 : 3, err);
	return *img != NULL ? 0 : -1;
}

static void
put_image(void *ctx, int y, const float *row)
{
	lb_image *img = *(lb_image **)ctx;

	memcpy(img->px + (size_t)y * img->w * img->c, row,
	       (size_t)img->w * img->c * sizeof(float));
}

lb_image *
lb_exr_decode(const void *buf, size_t len, uint64_t max_pixels,
	      const char *layer, lb_exr_info *info, lb_error *err)
{
	lb_image *img = NULL;

	if (decode(buf, len, max_pixels, layer, info, make_image, put_image,
		   &img, err) != 0) {
		lb_image_free(img);
		return NULL;
	}
	return img;
}

int
lb_exr_header(const void *buf, size_t len, uint64_t max_pixels,
	      lb_exr_info *info, lb_error *err)
{
	exr_context_t ctx = NULL;
	struct lb_exr_src s;
	int rc;

	memset(info, 0, sizeof *info);
	if (max_pixels == 0)
		max_pixels = LB_PNG_DEFAULT_MAX_PIXELS;
	if (lb_exr_open(&s, buf, len, &ctx, err) != 0)
		return -1;
	rc = lb_exr_check_header(ctx, &s, max_pixels, -1, info, err);
	exr_finish(&ctx);
	return rc;
}
