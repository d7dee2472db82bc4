/* The header of an OpenEXR file against our limits, before any pixel:
 * windows, channels, tiles and chunks, samples, the attributes' bytes,
 * and the decoded size against the file's. */
#include "io/exr_int.h"

#include <stdint.h>

/* The bytes a chunk of part p (w x h data window, bpp bytes a pixel over
 * all its channels) decodes to, from the header: a tile, clipped to the
 * data window, or a block of scanlines. Over the caps: -1. */
static int
check_chunk_size(exr_context_t ctx, const struct lb_exr_src *s, int p,
		 int tiled, uint64_t w, uint64_t h, uint64_t bpp, int nch,
		 lb_error *err)
{
	uint64_t cw = w, ch, bytes;
	exr_result_t rv;
	const char *what = "scanline chunk";

	if (tiled) {
		exr_tile_level_mode_t lm;
		exr_tile_round_mode_t rm;
		uint32_t tw = 0, th = 0;

		if ((rv = exr_get_tile_descriptor(ctx, p, &tw, &th, &lm, &rm)) !=
		    EXR_ERR_SUCCESS)
			return lb_exr_fail(err, s, rv, "header");
		if (tw < 1 || th < 1 || tw > LB_EXR_MAX_TILE_SIDE ||
		    th > LB_EXR_MAX_TILE_SIDE)
			return lb_error_set(err, LB_ELIMIT, "exr.chunk",
					    "part %d has tiles of %ux%u pixels; at most %d a side are read",
					    p, tw, th, LB_EXR_MAX_TILE_SIDE);
		cw = tw < w ? tw : w;
		ch = th < h ? th : h;
		what = "tile";
	} else {
		int32_t lines = 0;

		if ((rv = exr_get_scanlines_per_chunk(ctx, p, &lines)) !=
		    EXR_ERR_SUCCESS)
			return lb_exr_fail(err, s, rv, "header");
		if (lines < 1)
			return lb_error_set(err, LB_EFORMAT, NULL,
					    "part %d has %d scanlines a chunk", p,
					    (int)lines);
		ch = (uint64_t)lines < h ? (uint64_t)lines : h;
	}
	bytes = cw * ch * bpp;	/* <= 4096^2 or 65535 x 256, x 4 x 1024 */
	if (bytes > LB_EXR_MAX_CHUNK_BYTES)
		return lb_error_set(err, LB_ELIMIT, "exr.chunk",
				    "part %d: a %s of %llux%llu pixels and %d channels decodes to %llu bytes, more than the %llu MiB a chunk may; write smaller tiles or chunks, or fewer channels",
				    p, what, (unsigned long long)cw,
				    (unsigned long long)ch, nch,
				    (unsigned long long)bytes,
				    (unsigned long long)(LB_EXR_MAX_CHUNK_BYTES >> 20));
	return 0;
}

/* The size and limits of part p: the data window's pixels and bytes, its
 * samples (pixels x channels), its chunks. */
static int
check_part(exr_context_t ctx, const struct lb_exr_src *s, int p,
	   uint64_t max_pixels, uint64_t *decoded, uint64_t *samples,
	   lb_error *err)
{
	const exr_attr_chlist_t *cl = NULL;
	exr_attr_box2i_t dw;
	exr_storage_t st;
	exr_result_t rv;
	uint64_t w, h, bpp = 0;

	if ((rv = exr_get_storage(ctx, p, &st)) != EXR_ERR_SUCCESS ||
	    (rv = exr_get_data_window(ctx, p, &dw)) != EXR_ERR_SUCCESS ||
	    (rv = exr_get_channels(ctx, p, &cl)) != EXR_ERR_SUCCESS)
		return lb_exr_fail(err, s, rv, "header");
	if (st != EXR_STORAGE_SCANLINE && st != EXR_STORAGE_TILED)
		return lb_error_set(err, LB_EFORMAT, NULL,
				    "part %d holds deep data, not an image", p);
	if (cl->num_channels > LB_EXR_MAX_CHANNELS)
		return lb_error_set(err, LB_ELIMIT, "exr.channels",
				    "part %d has %d channels, more than the %d a part may have",
				    p, cl->num_channels, LB_EXR_MAX_CHANNELS);
	w = (uint64_t)((int64_t)dw.max.x - dw.min.x + 1);
	h = (uint64_t)((int64_t)dw.max.y - dw.min.y + 1);
	if (dw.max.x < dw.min.x || dw.max.y < dw.min.y ||
	    w > LB_IMAGE_MAX_SIDE || h > LB_IMAGE_MAX_SIDE || w * h > max_pixels)
		return lb_error_set(err, LB_ELIMIT, NULL,
				    "data window of part %d is %lldx%lld, over the limit of %llu pixels",
				    p, (long long)w, (long long)h,
				    (unsigned long long)max_pixels);
	for (int i = 0; i < cl->num_channels; i++) {
		const exr_attr_chlist_entry_t *e = &cl->entries[i];

		if (e->x_sampling < 1 || e->y_sampling < 1)
			return lb_error_set(err, LB_EFORMAT, NULL,
					    "channel %s has sampling %dx%d",
					    e->name.str, e->x_sampling, e->y_sampling);
		bpp += e->pixel_type == EXR_PIXEL_HALF ? 2 : 4;
	}
	if (cl->num_channels > 0 &&
	    check_chunk_size(ctx, s, p, st == EXR_STORAGE_TILED, w, h, bpp,
			     cl->num_channels, err) != 0)
		return -1;
	*decoded += w * h * bpp;
	*samples += w * h * (uint64_t)cl->num_channels;
	return 0;
}

/* The bytes attribute a takes in the header, about: its name, type and
 * value (the variable-sized ones exactly). */
static uint64_t
attr_bytes(const exr_attribute_t *a)
{
	uint64_t n = (uint64_t)a->name_length + a->type_name_length + 6;

	switch (a->type) {
	case EXR_ATTR_STRING:
		return n + (a->string ? (uint64_t)a->string->length : 0);
	case EXR_ATTR_STRING_VECTOR:
		if (a->stringvector != NULL)
			for (int i = 0; i < a->stringvector->n_strings; i++)
				n += 4 + (uint64_t)a->stringvector->strings[i].length;
		return n;
	case EXR_ATTR_OPAQUE:
		return n + (a->opaque ? (uint64_t)a->opaque->size : 0);
	case EXR_ATTR_PREVIEW:
		return n + (a->preview ? 8 + (uint64_t)a->preview->width *
					     a->preview->height * 4 : 0);
	case EXR_ATTR_FLOAT_VECTOR:
		return n + (a->floatvector ? 4 * (uint64_t)a->floatvector->length : 0);
	case EXR_ATTR_CHLIST:
		if (a->chlist != NULL)
			for (int i = 0; i < a->chlist->num_channels; i++)
				n += 17 + (uint64_t)a->chlist->entries[i].name.length;
		return n;
	default:
		return n + 72;	/* the largest fixed one, m44d: 128; most 4..32 */
	}
}

/* The attributes of every part against LB_EXR_MAX_HEADER_BYTES, naming
 * the largest when over. */
static int
check_attrs(exr_context_t ctx, int parts, lb_error *err)
{
	uint64_t total = 0, big = 0;
	const exr_attribute_t *largest = NULL;
	int lpart = 0;

	for (int p = 0; p < parts; p++) {
		int32_t n = 0;

		if (exr_get_attribute_count(ctx, p, &n) != EXR_ERR_SUCCESS)
			continue;
		for (int32_t i = 0; i < n; i++) {
			const exr_attribute_t *a = NULL;
			uint64_t b;

			if (exr_get_attribute_by_index(ctx, p, EXR_ATTR_LIST_FILE_ORDER,
						       i, &a) != EXR_ERR_SUCCESS ||
			    a == NULL)
				continue;
			b = attr_bytes(a);
			total += b;
			if (b > big) {
				big = b;
				largest = a;
				lpart = p;
			}
		}
	}
	if (total > LB_EXR_MAX_HEADER_BYTES)
		return lb_error_set(err, LB_EFORMAT, "exr.header",
				    "the header's attributes take %llu bytes, more than the %zu allowed; the largest is \"%.64s\" (%.32s) of part %d, %llu bytes",
				    (unsigned long long)total, LB_EXR_MAX_HEADER_BYTES,
				    largest ? largest->name : "?",
				    largest ? largest->type_name : "?", lpart,
				    (unsigned long long)big);
	return 0;
}

/* Header checks over every part (parts < 0) or one, then the bomb check. */
int
lb_exr_check_header(exr_context_t ctx, const struct lb_exr_src *s,
		    uint64_t max_pixels, int part, lb_exr_info *info,
		    lb_error *err)
{
	exr_attr_box2i_t disp;
	exr_result_t rv;
	uint64_t w, h, decoded = 0, samples = 0;
	int parts = 0;

	if ((rv = exr_get_count(ctx, &parts)) != EXR_ERR_SUCCESS ||
	    (rv = exr_get_display_window(ctx, 0, &disp)) != EXR_ERR_SUCCESS)
		return lb_exr_fail(err, s, rv, "header");
	w = (uint64_t)((int64_t)disp.max.x - disp.min.x + 1);
	h = (uint64_t)((int64_t)disp.max.y - disp.min.y + 1);
	if (disp.max.x < disp.min.x || disp.max.y < disp.min.y)
		return lb_error_set(err, LB_EFORMAT, NULL,
				    "display window is empty");
	if (w > LB_IMAGE_MAX_SIDE || h > LB_IMAGE_MAX_SIDE || w * h > max_pixels)
		return lb_error_set(err, LB_ELIMIT, NULL,
				    "image is %llux%llu, over the limit of %llu pixels",
				    (unsigned long long)w, (unsigned long long)h,
				    (unsigned long long)max_pixels);
	if (check_attrs(ctx, parts, err) != 0)
		return -1;
	for (int p = 0; p < parts; p++)
		if ((part < 0 || p == part) &&
		    check_part(ctx, s, p, max_pixels, &decoded, &samples, err) != 0)
			return -1;
	if (max_pixels <= UINT64_MAX / LB_EXR_MAX_SAMPLES_PER_PIXEL &&
	    samples > max_pixels * LB_EXR_MAX_SAMPLES_PER_PIXEL)
		return lb_error_set(err, LB_ELIMIT, "exr.samples",
				    "the file's %d part%s hold %llu samples (pixels x channels), more than max_pixels (%llu) x %d; write fewer channels or parts",
				    parts, parts == 1 ? "" : "s",
				    (unsigned long long)samples,
				    (unsigned long long)max_pixels,
				    LB_EXR_MAX_SAMPLES_PER_PIXEL);
	if (decoded > (uint64_t)LB_EXR_MAX_RATIO * s->len)
		return lb_error_set(err, LB_ELIMIT, NULL,
				    "decompression bomb: %llu bytes of pixels from a %zu-byte file (more than %d:1)",
				    (unsigned long long)decoded, s->len,
				    LB_EXR_MAX_RATIO);
	info->w = (int)w;
	info->h = (int)h;
	info->parts = parts;
	{
		const exr_attr_chlist_t *cl = NULL;

		if (exr_get_channels(ctx, 0, &cl) == EXR_ERR_SUCCESS && cl != NULL) {
			info->channels = cl->num_channels;
			for (int i = 0; i < cl->num_channels; i++)
				if (cl->entries[i].pixel_type != EXR_PIXEL_HALF)
					info->bit_depth = 32;
			if (info->bit_depth == 0)
				info->bit_depth = 16;
		}
	}
	return 0;
}

