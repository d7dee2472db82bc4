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
 * known), the conversion of its rows, and for each decoding thread a copy
 * of the guide's struct (the same pixels, its own counts of the samples,
 * summed into the guide's at the end: rows of several threads at once
 * count no sample twice or never). */
struct guide_out {
	lb_guide *g;
	const lb_guide_conv *cv;
	lb_guide shard[LB_EXR_MAX_THREADS];
};

static void
put_guide(void *ctx, int thread, int y, const float *row)
{
	struct guide_out *o = ctx;

	lb_guide_put_row(&o->shard[thread], y, row, o->g->has_alpha ? 4 : 3, o->cv);
}

static void
restart_guide(void *ctx)
{
	struct guide_out *o = ctx;

	for (int t = 0; t < LB_EXR_MAX_THREADS; t++)
		memset(&o->shard[t].stats, 0, sizeof o->shard[t].stats);
}

/* The threads' counts into the guide's. */
static void
sum_stats(struct guide_out *o)
{
	lb_guide_stats *st = &o->g->stats;

	for (int t = 0; t < LB_EXR_MAX_THREADS; t++) {
		const lb_guide_stats *s = &o->shard[t].stats;

		st->covered += s->covered;
		st->off_unit += s->off_unit;
		st->fringe += s->fringe;
		st->fit[0] += s->fit[0];
		st->fit[1] += s->fit[1];
	}
}

/* Probe, then decode the chosen channels row by row into `put`. */
static int
decode(const void *buf, size_t len, uint64_t max_pixels, const char *layer,
       int threads, lb_exr_info *info,
       int (*make)(void *, const lb_exr_info *, lb_error *),
       void (*put)(void *, int, int, const float *), void (*restart)(void *),
       void *put_ctx, lb_error *err)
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
	r.threads = threads;
	r.put = put;
	r.restart = restart;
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
	for (int t = 0; t < LB_EXR_MAX_THREADS; t++)
		o->shard[t] = *o->g;	/* its stats are zeros */
	return 0;
}

lb_guide *
lb_exr_decode_guide_threads(const void *buf, size_t len, uint64_t max_pixels,
			    const char *layer, const lb_guide_conv *cv,
			    int threads, lb_exr_info *info, lb_error *err)
{
	static const lb_guide_conv def = { .signed_values = 1, .fg_by_length = 1 };
	struct guide_out *o = calloc(1, sizeof *o);
	lb_guide *g;

	if (o == NULL) {
		lb_error_nomem(err, "EXR guide");
		return NULL;
	}
	o->cv = cv != NULL ? cv : &def;
	if (decode(buf, len, max_pixels, layer, threads, info, make_guide,
		   put_guide, restart_guide, o, err) != 0) {
		lb_guide_free(o->g);
		free(o);
		return NULL;
	}
	g = o->g;
	sum_stats(o);
	free(o);
	lb_guide_index(g);
	return g;
}

lb_guide *
lb_exr_decode_guide(const void *buf, size_t len, uint64_t max_pixels,
		    const char *layer, const lb_guide_conv *cv,
		    lb_exr_info *info, lb_error *err)
{
	return lb_exr_decode_guide_threads(buf, len, max_pixels, layer, cv, 1,
					   info, err);
}

static int
make_image(void *ctx, const lb_exr_info *info, lb_error *err)
{
	lb_image **img = ctx;

	*img = lb_image_new(info->w, info->h, info->alpha[0] ? 4 : 3, err);
	return *img != NULL ? 0 : -1;
}

static void
put_image(void *ctx, int thread, int y, const float *row)
{
	lb_image *img = *(lb_image **)ctx;

	(void)thread;
	memcpy(img->px + (size_t)y * img->w * img->c, row,
	       (size_t)img->w * img->c * sizeof(float));
}

lb_image *
lb_exr_decode(const void *buf, size_t len, uint64_t max_pixels,
	      const char *layer, lb_exr_info *info, lb_error *err)
{
	lb_image *img = NULL;

	if (decode(buf, len, max_pixels, layer, 1, info, make_image, put_image,
		   NULL, &img, err) != 0) {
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
