/* OpenEXR input with OpenEXRCore: the reader's API (probe, decode to a
 * guide or an image, the header alone). The file as the library's source
 * is exr_src.c's, the header's checks exr_header.c's, the choice of layer
 * exr_channels.c's, the chunks' decoding exr_decode.c's, an upload's
 * verification exr_verify.c's. */
#include "io/exr.h"

#include <stdlib.h>
#include <string.h>

#include <openexr.h>

#include "io/exr_int.h"
#include "io/png.h"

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
