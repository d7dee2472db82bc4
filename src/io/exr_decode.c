/* The pixels of an OpenEXR part, chunk by chunk (a block of scanlines or
 * a row of tiles), each checked from the offset table before the library
 * allocates for it, the planes it decodes to interleaved into rows. */
#include "io/exr_int.h"

#include <stdlib.h>
#include <string.h>

/* The unpack step of a pipeline that only checks: the chunk has been read
 * and decompressed (which is where damage shows), nothing is kept. */
static exr_result_t
unpack_nothing(exr_decode_pipeline_t *dec)
{
	(void)dec;
	return EXR_ERR_SUCCESS;
}

/* The library has no decoder for the part's compression (rv is
 * EXR_ERR_FEATURE_NOT_IMPLEMENTED): OpenEXRCore decodes DWAA and DWAB from
 * 3.1.10 on, Debian 12 has 3.1.5. Anything else: the library's message. */
static int
unsupported(const struct lb_exr_rows *r, exr_result_t rv, lb_error *err)
{
	exr_compression_t comp = EXR_COMPRESSION_LAST_TYPE;
	int maj = 0, min = 0, patch = 0;
	const char *extra = NULL;

	if (exr_get_compression(r->ctx, r->part, &comp) != EXR_ERR_SUCCESS ||
	    (comp != EXR_COMPRESSION_DWAA && comp != EXR_COMPRESSION_DWAB))
		return lb_exr_fail(err, r->s, rv, "decode");
	exr_get_library_version(&maj, &min, &patch, &extra);
	return lb_error_set(err, LB_EFORMAT, NULL,
			    "the file is compressed with %s, which this OpenEXR library (%d.%d.%d) cannot decode; save it with ZIP, PIZ or no compression (lossless, as normals want)",
			    comp == EXR_COMPRESSION_DWAA ? "DWAA" : "DWAB",
			    maj, min, patch);
}

/* Chunk ci of part p from the offset table, before the library allocates
 * for it: within the file, its decoded size (the header's, all channels)
 * under LB_EXR_MAX_CHUNK_BYTES, and under LB_EXR_MAX_CHUNK_RATIO times
 * its packed size (the file's). */
static int
check_chunk(const struct lb_exr_src *s, int p, const exr_chunk_info_t *ci,
	    lb_error *err)
{
	if (ci->data_offset > s->len || ci->packed_size > s->len - ci->data_offset)
		return lb_error_set(err, LB_EFORMAT, NULL,
				    "part %d: chunk %d (%llu bytes at %llu) goes past the end of the file (%zu bytes): a truncated or damaged OpenEXR file",
				    p, (int)ci->idx, (unsigned long long)ci->packed_size,
				    (unsigned long long)ci->data_offset, s->len);
	if (ci->unpacked_size > LB_EXR_MAX_CHUNK_BYTES)
		return lb_error_set(err, LB_ELIMIT, "exr.chunk",
				    "part %d: chunk %d (%dx%d pixels) decodes to %llu bytes, more than the %llu MiB a chunk may",
				    p, (int)ci->idx, (int)ci->width, (int)ci->height,
				    (unsigned long long)ci->unpacked_size,
				    (unsigned long long)(LB_EXR_MAX_CHUNK_BYTES >> 20));
	if (ci->packed_size == 0 ||
	    ci->unpacked_size / ci->packed_size >= LB_EXR_MAX_CHUNK_RATIO)
		return lb_error_set(err, LB_ELIMIT, "exr.chunk",
				    "decompression bomb: part %d, chunk %d decodes to %llu bytes from %llu (more than %d:1)",
				    p, (int)ci->idx,
				    (unsigned long long)ci->unpacked_size,
				    (unsigned long long)ci->packed_size,
				    LB_EXR_MAX_CHUNK_RATIO);
	return 0;
}

/* Decode chunk `ci` into the planes at (x0, 0), rows `stride` floats (in
 * a check, nowhere: nothing is unpacked). */
static int
decode_chunk(struct lb_exr_rows *r, exr_decode_pipeline_t *dec, int *first,
	     const exr_chunk_info_t *ci, int x0, size_t stride, lb_error *err)
{
	exr_result_t rv;

	if (lb_cancel_check(r->stop, err) != 0 ||
	    check_chunk(r->s, r->part, ci, err) != 0)
		return -1;
	rv = *first ? exr_decoding_initialize(r->ctx, r->part, ci, dec)
		    : exr_decoding_update(r->ctx, r->part, ci, dec);
	if (rv != EXR_ERR_SUCCESS)
		return lb_exr_fail(err, r->s, rv, "decode");
	for (int i = 0, spare = r->c; i < dec->channel_count; i++) {
		exr_coding_channel_info_t *ch = &dec->channels[i];
		int k;

		for (k = 0; k < r->c && r->want[k] != i; k++)
			;
		ch->decode_to_ptr = NULL;
		if (r->check_only) {
			/* One channel "filled", into a type it is not stored
			 * in: the library then never reads an uncompressed
			 * chunk straight into the pointer (it does when every
			 * channel is filled as stored), and unpack_nothing
			 * writes nothing. */
			if (i == 0) {
				ch->user_data_type = ch->data_type == EXR_PIXEL_HALF ?
						     EXR_PIXEL_FLOAT : EXR_PIXEL_HALF;
				ch->user_bytes_per_element =
					ch->user_data_type == EXR_PIXEL_HALF ? 2 : 4;
				ch->user_pixel_stride = ch->user_bytes_per_element;
				ch->user_line_stride = 0;
				ch->decode_to_ptr = (uint8_t *)&r->dummy;
			}
			continue;
		}
		if (k < r->c) {
			ch->user_bytes_per_element = sizeof(float);
			ch->user_data_type = EXR_PIXEL_FLOAT;
		} else if (spare < r->planes) {
			/* not wanted, but filled (see lb_exr_rows), as stored */
			k = spare++;
			ch->user_bytes_per_element = ch->bytes_per_element;
			ch->user_data_type = ch->data_type;
		} else {
			continue;
		}
		/* bytes_per_element <= 4: a plane of floats holds it */
		ch->decode_to_ptr = (uint8_t *)(r->strip + k * r->plane) +
				    (size_t)x0 * ch->user_bytes_per_element;
		ch->user_pixel_stride = ch->user_bytes_per_element;
		ch->user_line_stride = (int32_t)(stride * ch->user_bytes_per_element);
	}
	if (*first) {
		rv = exr_decoding_choose_default_routines(r->ctx, r->part, dec);
		if (rv != EXR_ERR_SUCCESS)
			return lb_exr_fail(err, r->s, rv, "decode");
		r->decompress = dec->decompress_fn;
		*first = 0;
	}
	/* A chunk that compression did not shrink is stored as it is (the
	 * C++ library's rule, reading and writing): B44 of float channels,
	 * which it leaves alone, for one. OpenEXRCore 3.1.5 runs B44's
	 * decoder over such a chunk all the same and scrambles it. */
	dec->decompress_fn = ci->packed_size == ci->unpacked_size ? NULL : r->decompress;
	if (r->check_only)
		dec->unpack_and_convert_fn = unpack_nothing;
	rv = exr_decoding_run(r->ctx, r->part, dec);
	if (rv == EXR_ERR_FEATURE_NOT_IMPLEMENTED)
		return unsupported(r, rv, err);
	if (rv != EXR_ERR_SUCCESS)
		return lb_exr_fail(err, r->s, rv, "decode");
	return 0;
}

/* Hand strip lines [0, n) of data-window line y0 on to `put` as display
 * rows, the planes interleaved (the data window may be smaller, larger or
 * offset). */
static void
emit_lines(struct lb_exr_rows *r, int y0, int n)
{
	int dww = r->dw.max.x - r->dw.min.x + 1;
	int dispw = r->disp.max.x - r->disp.min.x + 1;
	int x0 = r->dw.min.x > r->disp.min.x ? r->dw.min.x : r->disp.min.x;
	int x1 = r->dw.max.x < r->disp.max.x ? r->dw.max.x : r->disp.max.x;

	for (int l = 0; l < n; l++) {
		int y = y0 + l;

		if (y < r->disp.min.y || y > r->disp.max.y)
			continue;
		/* background where the data window does not reach */
		if (x0 > r->disp.min.x || x1 < r->disp.max.x)
			memset(r->row, 0, (size_t)dispw * r->c * sizeof(float));
		for (int k = 0; x1 >= x0 && k < r->c; k++) {
			const float *in = r->strip + k * r->plane + (size_t)l * dww +
					  (size_t)(x0 - r->dw.min.x);
			float *out = r->row + (size_t)(x0 - r->disp.min.x) * r->c + k;

			for (int x = x0; x <= x1; x++, out += r->c)
				*out = *in++;
		}
		r->put(r->put_ctx, y - r->disp.min.y, r->row);
	}
}

/* Display rows outside the data window: background. */
static void
emit_empty(struct lb_exr_rows *r)
{
	int dispw = r->disp.max.x - r->disp.min.x + 1;

	memset(r->row, 0, (size_t)dispw * r->c * sizeof(float));
	for (int y = r->disp.min.y; y <= r->disp.max.y; y++)
		if (y < r->dw.min.y || y > r->dw.max.y)
			r->put(r->put_ctx, y - r->disp.min.y, r->row);
}

/* The part's windows (every part's, not only the one the header check
 * read) and chunks into r: tiles of *tw x *th, or *lines scanlines a
 * chunk (for tiles, the lines a row of tiles covers), and the planes a
 * strip holds. */
static int
rows_layout(struct lb_exr_rows *r, exr_storage_t *st, int32_t *lines,
	    uint32_t *tw, uint32_t *th, lb_error *err)
{
	exr_result_t rv;
	int dww, dwh;

	exr_get_data_window(r->ctx, r->part, &r->dw);
	exr_get_display_window(r->ctx, r->part, &r->disp);
	exr_get_storage(r->ctx, r->part, st);
	dww = r->dw.max.x - r->dw.min.x + 1;
	dwh = r->dw.max.y - r->dw.min.y + 1;
	if ((int64_t)r->disp.max.x - r->disp.min.x + 1 > LB_IMAGE_MAX_SIDE ||
	    (int64_t)r->disp.max.y - r->disp.min.y + 1 > LB_IMAGE_MAX_SIDE ||
	    r->disp.max.x < r->disp.min.x || r->disp.max.y < r->disp.min.y ||
	    dww < 1 || dwh < 1 || dww > LB_IMAGE_MAX_SIDE || dwh > LB_IMAGE_MAX_SIDE)
		return lb_error_set(err, LB_ELIMIT, NULL,
				    "part %d: a window is empty or over %d pixels a side",
				    r->part, LB_IMAGE_MAX_SIDE);
	if (*st == EXR_STORAGE_TILED) {
		exr_tile_level_mode_t lm;
		exr_tile_round_mode_t rm;

		rv = exr_get_tile_descriptor(r->ctx, r->part, tw, th, &lm, &rm);
		if (rv != EXR_ERR_SUCCESS)
			return lb_exr_fail(err, r->s, rv, "header");
		if (*tw == 0 || *th == 0 || *tw > LB_IMAGE_MAX_SIDE ||
		    *th > LB_IMAGE_MAX_SIDE)
			return lb_error_set(err, LB_EFORMAT, NULL,
					    "tile size %ux%u", *tw, *th);
		*lines = (int32_t)(*th < (uint32_t)dwh ? *th : (uint32_t)dwh);
	} else {
		rv = exr_get_scanlines_per_chunk(r->ctx, r->part, lines);
		if (rv != EXR_ERR_SUCCESS || *lines < 1 || *lines > 256)
			return lb_exr_fail(err, r->s, rv, "header");
	}
	{
		const exr_attr_chlist_t *cl = NULL;

		if ((rv = exr_get_channels(r->ctx, r->part, &cl)) != EXR_ERR_SUCCESS ||
		    cl == NULL)
			return lb_exr_fail(err, r->s, rv, "header");
		r->planes = cl->num_channels <= 4 && cl->num_channels > r->c ?
			    cl->num_channels : r->c;
	}
	r->plane = (size_t)dww * (size_t)*lines;
	return 0;
}

/* A tiled part, a row of tiles at a time (tw x th, a row `lines` high),
 * each row emitted once its tiles are in. */
static int
decode_tiles(struct lb_exr_rows *r, exr_decode_pipeline_t *dec, int *first,
	     int32_t lines, uint32_t tw, uint32_t th, lb_error *err)
{
	int dww = r->dw.max.x - r->dw.min.x + 1;
	int dwh = r->dw.max.y - r->dw.min.y + 1;
	int ntx = (int)((dww + tw - 1) / tw), nty = (int)((dwh + th - 1) / th);
	exr_result_t rv;

	for (int ty = 0; ty < nty; ty++) {
		int n = 0;

		if (r->strip != NULL)
			memset(r->strip, 0, r->plane * r->planes * sizeof(float));
		for (int tx = 0; tx < ntx; tx++) {
			exr_chunk_info_t ci;

			rv = exr_read_tile_chunk_info(r->ctx, r->part, tx, ty,
						      0, 0, &ci);
			if (rv != EXR_ERR_SUCCESS)
				return lb_exr_fail(err, r->s, rv, "tile");
			if (ci.height > lines || (int64_t)tx * tw + ci.width > dww)
				return lb_error_set(err, LB_EFORMAT, NULL,
						    "tile %d,%d is larger than its place", tx, ty);
			if (decode_chunk(r, dec, first, &ci, (int)(tx * tw),
					 (size_t)dww, err) != 0)
				return -1;
			n = ci.height;
		}
		if (!r->check_only)
			emit_lines(r, r->dw.min.y + ty * (int)th, n);
	}
	return 0;
}

/* A scanline part, a chunk of up to `lines` scanlines at a time. */
static int
decode_scanlines(struct lb_exr_rows *r, exr_decode_pipeline_t *dec,
		 int *first, int32_t lines, lb_error *err)
{
	int dww = r->dw.max.x - r->dw.min.x + 1;
	exr_result_t rv;

	for (int y = r->dw.min.y; y <= r->dw.max.y; y += lines) {
		exr_chunk_info_t ci;

		rv = exr_read_scanline_chunk_info(r->ctx, r->part, y, &ci);
		if (rv != EXR_ERR_SUCCESS)
			return lb_exr_fail(err, r->s, rv, "scanlines");
		if (ci.start_y != y || ci.height < 1 || ci.height > lines ||
		    ci.width != dww)
			return lb_error_set(err, LB_EFORMAT, NULL,
					    "scanline chunk at y %d is %dx%d at %d",
					    y, ci.width, ci.height, ci.start_y);
		if (decode_chunk(r, dec, first, &ci, 0, (size_t)dww, err) != 0)
			return -1;
		if (!r->check_only)
			emit_lines(r, y, ci.height);
	}
	return 0;
}

int
lb_exr_decode_rows(struct lb_exr_rows *r, lb_error *err)
{
	exr_decode_pipeline_t dec = EXR_DECODE_PIPELINE_INITIALIZER;
	exr_storage_t st;
	int first = 1, rc = -1;
	int32_t lines = 0;
	uint32_t tw = 0, th = 0;
	size_t dispw;

	if (rows_layout(r, &st, &lines, &tw, &th, err) != 0)
		return -1;
	dispw = (size_t)(r->disp.max.x - r->disp.min.x + 1);
	/* a check keeps no pixels: no strip, whatever the tiles' size */
	if (!r->check_only) {
		r->strip = malloc(r->plane * r->planes * sizeof(float));
		r->row = malloc(dispw * r->c * sizeof(float));
		if (r->strip == NULL || r->row == NULL) {
			lb_error_nomem(err, "EXR rows");
			goto out;
		}
		emit_empty(r);
	}
	if (st == EXR_STORAGE_TILED)
		rc = decode_tiles(r, &dec, &first, lines, tw, th, err);
	else
		rc = decode_scanlines(r, &dec, &first, lines, err);
out:
	if (!first)
		exr_decoding_destroy(r->ctx, &dec);
	free(r->strip);
	free(r->row);
	r->strip = r->row = NULL;
	return rc;
}
