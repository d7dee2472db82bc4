/* fuzz_exr: bytes as an uploaded OpenEXR normal map or position pass.
 * The upload check (lb_exr_verify), the header probe with the auto layer
 * and a named one, the decode into a guide with the conventions a job
 * could give (signed or packed, y/z flipped, world space, perspective),
 * and the position pass decode. Aborts when the entry points disagree
 * (a file the probe refuses decodes, or a verified file's probe of its
 * first part reports another size), a guide breaks its contract (unit normals on the
 * foreground, zero elsewhere, alpha in (0, 1], fg sorted and complete),
 * an accepted file breaks a limit of exr.h (chunk bytes and ratio, tile
 * side, samples over all parts, data after the last chunk; read through
 * OpenEXRCore directly: check_limits), or a refusal has no message or is
 * an internal error. */
#include <config.h>

#include "fuzz.h"
#include "fuzz_util.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include <openexr.h>

#include "core/guide.h"
#include "io/exr.h"

/* The largest image a tiny file may describe still decodes quickly. */
#define MAX_PIXELS (1u << 20)

/* The file in memory, read by OpenEXRCore for the limits' oracle. */
struct mem {
	const uint8_t *p;
	size_t len;
};

static int64_t
mem_read(exr_const_context_t ctxt, void *ud, void *buf, uint64_t sz,
	 uint64_t off, exr_stream_error_func_ptr_t error_cb)
{
	const struct mem *m = ud;

	(void)ctxt;
	(void)error_cb;
	if (off >= m->len)
		return 0;
	if (sz > m->len - off)
		sz = m->len - off;
	memcpy(buf, m->p + off, sz);
	return (int64_t)sz;
}

static int64_t
mem_size(exr_const_context_t ctxt, void *ud)
{
	(void)ctxt;
	return (int64_t)((const struct mem *)ud)->len;
}

static void
mem_error(exr_const_context_t ctxt, exr_result_t code, const char *msg)
{
	(void)ctxt;
	(void)code;
	(void)msg;
}

/* What a file the probe (or the upload check) accepted must satisfy,
 * read independently of src/io/exr.c: every chunk of level 0 decodes to
 * at most LB_EXR_MAX_CHUNK_BYTES, the samples of all parts are at most
 * MAX_PIXELS x LB_EXR_MAX_SAMPLES_PER_PIXEL; after the upload check also:
 * each such chunk lies in the file, within LB_EXR_MAX_CHUNK_RATIO of its
 * packed size, and (one level everywhere) the last one ends no more than
 * LB_EXR_MAX_SLACK bytes before the file does. */
static void
check_limits(const uint8_t *data, size_t size, int verified)
{
	exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
	exr_context_t ctx = NULL;
	struct mem m = { data, size };
	uint64_t samples = 0, end = 0;
	int parts = 0, levels = 0;

	init.user_data = &m;
	init.read_fn = mem_read;
	init.size_fn = mem_size;
	init.error_handler_fn = mem_error;
	init.flags = EXR_CONTEXT_FLAG_DISABLE_CHUNK_RECONSTRUCTION;
	if (exr_start_read(&ctx, "<fuzz>", &init) != EXR_ERR_SUCCESS ||
	    exr_get_count(ctx, &parts) != EXR_ERR_SUCCESS)
		fz_fail("accepted, but OpenEXRCore cannot read the header");
	for (int p = 0; p < parts; p++) {
		const exr_attr_chlist_t *cl = NULL;
		exr_attr_box2i_t dw;
		exr_storage_t st;
		int32_t lines = 1, nlx = 1, nly = 1;
		uint32_t tw = 1, th = 1;
		int64_t w, h;

		if (exr_get_storage(ctx, p, &st) != EXR_ERR_SUCCESS ||
		    exr_get_data_window(ctx, p, &dw) != EXR_ERR_SUCCESS ||
		    exr_get_channels(ctx, p, &cl) != EXR_ERR_SUCCESS)
			fz_fail("accepted, but part %d has no header", p);
		w = (int64_t)dw.max.x - dw.min.x + 1;
		h = (int64_t)dw.max.y - dw.min.y + 1;
		samples += (uint64_t)(w * h) * (uint64_t)cl->num_channels;
		if (cl->num_channels == 0)
			continue;
		if (st == EXR_STORAGE_TILED) {
			exr_tile_level_mode_t lm;
			exr_tile_round_mode_t rm;

			exr_get_tile_descriptor(ctx, p, &tw, &th, &lm, &rm);
			exr_get_tile_levels(ctx, p, &nlx, &nly);
			if (tw > LB_EXR_MAX_TILE_SIDE || th > LB_EXR_MAX_TILE_SIDE)
				fz_fail("accepted tiles of %ux%u", tw, th);
		} else {
			exr_get_scanlines_per_chunk(ctx, p, &lines);
			th = (uint32_t)lines;
		}
		levels |= nlx * nly > 1;
		for (int64_t ty = 0; ty < (h + th - 1) / th; ty++)
			for (int64_t tx = 0; tx < (w + tw - 1) / tw; tx++) {
				exr_chunk_info_t ci;
				exr_result_t rv = st == EXR_STORAGE_TILED ?
					exr_read_tile_chunk_info(ctx, p, (int)tx, (int)ty,
								 0, 0, &ci) :
					exr_read_scanline_chunk_info(ctx, p,
						(int)(dw.min.y + ty * lines), &ci);

				if (rv != EXR_ERR_SUCCESS) {
					if (verified)
						fz_fail("verified, but chunk %lld,%lld of part %d does not read",
							(long long)tx, (long long)ty, p);
					continue;
				}
				if (ci.unpacked_size > LB_EXR_MAX_CHUNK_BYTES)
					fz_fail("accepted a chunk of %llu bytes",
						(unsigned long long)ci.unpacked_size);
				if (!verified)
					continue;
				if (ci.data_offset > size ||
				    ci.packed_size > size - ci.data_offset)
					fz_fail("verified a chunk outside the file");
				if (ci.packed_size == 0 ||
				    ci.unpacked_size / ci.packed_size >= LB_EXR_MAX_CHUNK_RATIO)
					fz_fail("verified a chunk of %llu bytes from %llu",
						(unsigned long long)ci.unpacked_size,
						(unsigned long long)ci.packed_size);
				if (ci.data_offset + ci.packed_size > end)
					end = ci.data_offset + ci.packed_size;
			}
	}
	if (samples > (uint64_t)MAX_PIXELS * LB_EXR_MAX_SAMPLES_PER_PIXEL)
		fz_fail("accepted %llu samples", (unsigned long long)samples);
	if (verified && !levels && end > 0 && size - end > LB_EXR_MAX_SLACK)
		fz_fail("verified %llu bytes after the last chunk",
			(unsigned long long)(size - end));
	exr_finish(&ctx);
}

static void
check_guide(const lb_guide *g, const lb_exr_info *info)
{
	if (g->w != info->w || g->h != info->h)
		fz_fail("guide %dx%d of a %dx%d header", g->w, g->h, info->w,
			info->h);
	fz_check_guide(g);
}

int
LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	static const char *const layers[] = { NULL, "Normal", "N", "" };
	lb_exr_info info, vinfo;
	lb_error err;
	lb_guide_conv cv;
	unsigned char last = size > 0 ? data[size - 1] : 0;
	int probed, verified;
	const char *layer = layers[last & 3];

	lb_error_clear(&err);
	verified = lb_exr_verify(data, size, MAX_PIXELS, &vinfo, &err) == 0;
	if (!verified)
		fz_check_error("lb_exr_verify", &err);
	else
		check_limits(data, size, 1);
	lb_error_clear(&err);
	probed = lb_exr_probe(data, size, MAX_PIXELS, layer, &info, &err) == 0;
	if (probed)
		check_limits(data, size, 0);
	if (!probed) {
		fz_check_error("lb_exr_probe", &err);
	} else if (verified && info.part == 0 &&
		   (info.w != vinfo.w || info.h != vinfo.h)) {
		/* verify reports the first part's window, a probe its layer's */
		fz_fail("probe %dx%d, verify %dx%d", info.w, info.h, vinfo.w,
			vinfo.h);
	}

	/* conventions from the input's last byte */
	memset(&cv, 0, sizeof cv);
	cv.signed_values = !(last & 4);
	cv.fg_by_length = 1;
	cv.flip_y = (last >> 3) & 1;
	cv.flip_z = (last >> 4) & 1;
	if (last & 32) {
		/* a camera turned about y by 40 degrees */
		double c = cos(0.7), s = sin(0.7);
		double m[9] = { c, 0, -s, 0, 1, 0, s, 0, c };

		cv.rotate = 1;
		memcpy(cv.m, m, sizeof m);
	}
	if (last & 64) {
		cv.perspective = 1;
		cv.tan_half_fov = tan(0.6);
	}
	lb_error_clear(&err);
	{
		lb_exr_info dinfo;
		lb_guide *g = lb_exr_decode_guide(data, size, MAX_PIXELS, layer, &cv,
						  &dinfo, &err);

		if (g == NULL) {
			fz_check_error("lb_exr_decode_guide", &err);
		} else {
			if (!probed)
				fz_fail("the probe refused what decodes: %s", err.msg);
			check_guide(g, &dinfo);
			lb_guide_free(g);
		}
	}
	lb_error_clear(&err);
	{
		lb_image *img = lb_exr_decode(data, size, MAX_PIXELS, layer, NULL,
					      &err);

		if (img == NULL) {
			fz_check_error("lb_exr_decode", &err);
		} else {
			if (!probed || img->w != info.w || img->h != info.h ||
			    (img->c != 3 && img->c != 4))
				fz_fail("decoded %dx%dx%d, probe %dx%d (%s)", img->w,
					img->h, img->c, info.w, info.h,
					probed ? "ok" : "refused");
			lb_image_free(img);
		}
	}
	return 0;
}
