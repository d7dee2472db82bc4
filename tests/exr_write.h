/* Writing OpenEXR files for the tests with OpenEXRCore itself: scanline or
 * tiled parts, half or float channels, any compression, data windows that
 * differ from the display window, one part or several. Header-only: the
 * unit tests, the fuzz seeds and tests/exrgen include it. */
#ifndef LB_TEST_EXR_WRITE_H
#define LB_TEST_EXR_WRITE_H

#include <stdint.h>
#include <string.h>

#include <openexr.h>

/* tx_chan.half of a 32-bit unsigned integer channel (an ID pass): its
 * floats are written as integers. */
#define TX_UINT 2

typedef struct tx_chan {
	const char *name;
	int half;		/* 1 half, 0 float, TX_UINT unsigned int */
	const float *data;	/* one value per data-window pixel, in rows */
} tx_chan;

typedef struct tx_part {
	const char *name;	/* NULL for a single-part file */
	const tx_chan *ch;
	int nch;
	int dw[4];		/* data window x0, y0, x1, y1; all 0 = display */
	exr_compression_t comp;
	int tiled, tw, th;
	int repeat;		/* data holds one chunk's rows, used for all */
} tx_part;

/* A chunk as it goes in the file, packed (compressed) already. */
typedef struct tx_packed {
	const void *data;
	uint64_t size;
} tx_packed;

/* Write parts (nparts >= 1) of a w x h display window to `path`, their
 * tiled parts with `levels` (EXR_TILE_ONE_LEVEL or MIPMAP_LEVELS; RIPMAP
 * too, but OpenEXRCore 3.1.5 numbers a RIP map's chunks wrong above the
 * first row of levels), every level above 0 from `upper` (one array a
 * channel, in the order of ch, laid out as level 0) or NULL for the
 * channels' data; with `packed`, tx_write_packed's; `comments` a string
 * attribute of the first part, or NULL. 0, or the library's error code. */
static inline int
tx_write_any(const char *path, int w, int h, const tx_part *parts, int nparts,
	     exr_tile_level_mode_t levels, const float *const *upper,
	     const tx_packed *packed, int npacked, const char *comments)
{
	exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
	exr_context_t f = NULL;
	exr_result_t rv;

	rv = exr_start_write(&f, path, EXR_WRITE_FILE_DIRECTLY, &init);
	if (rv != EXR_ERR_SUCCESS)
		return rv;
	for (int p = 0; p < nparts && rv == EXR_ERR_SUCCESS; p++) {
		const tx_part *tp = &parts[p];
		exr_attr_box2i_t disp, dw;
		exr_attr_v2f_t centre;
		int idx;

		memset(&disp, 0, sizeof disp);
		memset(&centre, 0, sizeof centre);
		disp.max.x = w - 1;
		disp.max.y = h - 1;
		dw = disp;
		if (tp->dw[0] | tp->dw[1] | tp->dw[2] | tp->dw[3]) {
			dw.min.x = tp->dw[0];
			dw.min.y = tp->dw[1];
			dw.max.x = tp->dw[2];
			dw.max.y = tp->dw[3];
		}
		rv = exr_add_part(f, tp->name ? tp->name : (nparts > 1 ? "part" : NULL),
				  tp->tiled ? EXR_STORAGE_TILED : EXR_STORAGE_SCANLINE,
				  &idx);
		if (rv == EXR_ERR_SUCCESS)
			rv = exr_initialize_required_attr(f, idx, &disp, &dw, 1.f,
							  &centre, 1.f,
							  EXR_LINEORDER_INCREASING_Y,
							  tp->comp);
		for (int c = 0; c < tp->nch && rv == EXR_ERR_SUCCESS; c++)
			rv = exr_add_channel(f, idx, tp->ch[c].name,
					     tp->ch[c].half == TX_UINT ? EXR_PIXEL_UINT :
					     tp->ch[c].half ? EXR_PIXEL_HALF : EXR_PIXEL_FLOAT,
					     EXR_PERCEPTUALLY_LINEAR, 1, 1);
		if (rv == EXR_ERR_SUCCESS && tp->tiled)
			rv = exr_set_tile_descriptor(f, idx, (uint32_t)tp->tw,
						     (uint32_t)tp->th,
						     levels,
						     EXR_TILE_ROUND_DOWN);
		if (rv == EXR_ERR_SUCCESS && comments != NULL && p == 0)
			rv = exr_attr_set_string(f, idx, "comments", comments);
	}
	if (rv == EXR_ERR_SUCCESS)
		rv = exr_write_header(f);
	for (int p = 0; p < nparts && rv == EXR_ERR_SUCCESS && packed != NULL; p++) {
		/* every chunk of level 0 as given, packed: bombs and damage */
		const tx_part *tp = &parts[p];
		exr_attr_box2i_t dw;
		int32_t lpc = 1;
		int dww, dwh, nx = 1, ny, n = 0;

		exr_get_data_window(f, p, &dw);
		dww = dw.max.x - dw.min.x + 1;
		dwh = dw.max.y - dw.min.y + 1;
		if (tp->tiled) {
			nx = (dww + tp->tw - 1) / tp->tw;
			ny = (dwh + tp->th - 1) / tp->th;
		} else {
			exr_get_scanlines_per_chunk(f, p, &lpc);
			ny = (dwh + lpc - 1) / lpc;
		}
		for (int ty = 0; ty < ny && rv == EXR_ERR_SUCCESS; ty++)
			for (int tx = 0; tx < nx && rv == EXR_ERR_SUCCESS; tx++, n++) {
				const tx_packed *c = &packed[n < npacked ? n : npacked - 1];

				rv = tp->tiled ?
				     exr_write_tile_chunk(f, p, tx, ty, 0, 0, c->data, c->size) :
				     exr_write_scanline_chunk(f, p, dw.min.y + ty * lpc,
							      c->data, c->size);
			}
	}
	for (int p = 0; p < nparts && rv == EXR_ERR_SUCCESS && packed == NULL; p++) {
		const tx_part *tp = &parts[p];
		exr_encode_pipeline_t enc;
		exr_attr_box2i_t dw;
		int first = 1, dww, dwh, ny, nx, step, nlx = 1, nly = 1;

		memset(&enc, 0, sizeof enc);
		exr_get_data_window(f, p, &dw);
		dww = dw.max.x - dw.min.x + 1;
		dwh = dw.max.y - dw.min.y + 1;
		if (tp->tiled && levels != EXR_TILE_ONE_LEVEL)
			exr_get_tile_levels(f, p, &nlx, &nly);
		for (int l = 0; l < nlx * nly && rv == EXR_ERR_SUCCESS; l++) {
			int lx = l % nlx, ly = l / nlx, lw = dww, lh = dwh;

			if (levels == EXR_TILE_MIPMAP_LEVELS && lx != ly)
				continue;
			if (l > 0)
				exr_get_level_sizes(f, p, lx, ly, &lw, &lh);
			if (tp->tiled) {
				nx = (lw + tp->tw - 1) / tp->tw;
				ny = (lh + tp->th - 1) / tp->th;
				step = tp->th;
			} else {
				int32_t lpc = 1;

				exr_get_scanlines_per_chunk(f, p, &lpc);
				nx = 1;
				step = lpc;
				ny = (dwh + lpc - 1) / lpc;
			}
			for (int ty = 0; ty < ny && rv == EXR_ERR_SUCCESS; ty++)
				for (int tx = 0; tx < nx && rv == EXR_ERR_SUCCESS; tx++) {
					exr_chunk_info_t ci;
					size_t off;

					if (tp->tiled) {
						rv = exr_write_tile_chunk_info(f, p, tx, ty, lx, ly,
									       &ci);
						off = (size_t)tx * tp->tw +
						      (tp->repeat ? 0 : (size_t)ty * tp->th * dww);
					} else {
						rv = exr_write_scanline_chunk_info(f, p,
							dw.min.y + ty * step, &ci);
						off = tp->repeat ? 0 : (size_t)ty * step * dww;
					}
					if (rv != EXR_ERR_SUCCESS)
						break;
					rv = first ? exr_encoding_initialize(f, p, &ci, &enc)
						   : exr_encoding_update(f, p, &ci, &enc);
					if (rv != EXR_ERR_SUCCESS)
						break;
					for (int i = 0; i < enc.channel_count; i++) {
						exr_coding_channel_info_t *ch = &enc.channels[i];

						for (int c = 0; c < tp->nch; c++) {
							if (strcmp(tp->ch[c].name, ch->channel_name) != 0)
								continue;
							ch->encode_from_ptr = (const uint8_t *)
								((l > 0 && upper ? upper[c]
										     : tp->ch[c].data) + off);
							ch->user_pixel_stride = 4;
							ch->user_line_stride = dww * 4;
							ch->user_bytes_per_element = 4;
							ch->user_data_type = EXR_PIXEL_FLOAT;
						}
					}
					if (first) {
						rv = exr_encoding_choose_default_routines(f, p, &enc);
						first = 0;
						if (rv != EXR_ERR_SUCCESS)
							break;
					}
					rv = exr_encoding_run(f, p, &enc);
				}
		}
		if (!first)
			exr_encoding_destroy(f, &enc);
	}
	if (rv != EXR_ERR_SUCCESS) {
		exr_finish(&f);
		return rv;
	}
	return exr_finish(&f);
}

static inline int
tx_write_levels(const char *path, int w, int h, const tx_part *parts, int nparts,
		exr_tile_level_mode_t levels, const float *const *upper)
{
	return tx_write_any(path, w, h, parts, nparts, levels, upper, NULL, 0, NULL);
}

/* Write parts of one level each whose chunks are given packed, chunk i of
 * each part from packed[i] (the last one for the chunks after npacked),
 * the channels' data unused: files that claim what their chunks don't
 * hold. 0, or the library's error code. */
static inline int
tx_write_packed(const char *path, int w, int h, const tx_part *parts, int nparts,
		const tx_packed *packed, int npacked)
{
	return tx_write_any(path, w, h, parts, nparts, EXR_TILE_ONE_LEVEL, NULL,
			    packed, npacked, NULL);
}

/* Write parts of one level each, the first with a "comments" string
 * attribute. */
static inline int
tx_write_comments(const char *path, int w, int h, const tx_part *parts,
		  int nparts, const char *comments)
{
	return tx_write_any(path, w, h, parts, nparts, EXR_TILE_ONE_LEVEL, NULL,
			    NULL, 0, comments);
}

/* Write parts of one level each: tx_write_levels. */
static inline int
tx_write(const char *path, int w, int h, const tx_part *parts, int nparts)
{
	return tx_write_levels(path, w, h, parts, nparts, EXR_TILE_ONE_LEVEL, NULL);
}

#endif
