/* OpenEXR decode with OpenEXRCore: header checks, the choice of layer and
 * alpha channel, and chunk-by-chunk decoding into rows of floats. */
#include "exr.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <openexr.h>

#include "core/cancel.h"
#include "core/utf8.h"
#include "io/png.h"

/* The file in memory, and the library's last message for our error. */
struct src {
	const unsigned char *p;
	size_t len;
	char msg[256];
};

static int64_t
src_read(exr_const_context_t ctxt, void *ud, void *buf, uint64_t sz,
	 uint64_t off, exr_stream_error_func_ptr_t error_cb)
{
	struct src *s = ud;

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
	return (int64_t)((struct src *)ud)->len;
}

static void
src_error(exr_const_context_t ctxt, exr_result_t code, const char *msg)
{
	void *ud = NULL;

	(void)code;
	if (exr_get_user_data(ctxt, &ud) == EXR_ERR_SUCCESS && ud != NULL)
		snprintf(((struct src *)ud)->msg, sizeof ((struct src *)ud)->msg,
			 "%s", msg);
}

/* An error of the library as ours: its message when it gave one. */
static int
exr_fail(lb_error *err, const struct src *s, exr_result_t rv, const char *what)
{
	return lb_error_set(err, rv == EXR_ERR_OUT_OF_MEMORY ? LB_ENOMEM : LB_EFORMAT,
			    NULL, "OpenEXR %s: %s", what,
			    s->msg[0] ? s->msg : exr_get_default_error_message(rv));
}

static int
open_mem(struct src *s, const void *buf, size_t len, exr_context_t *ctx,
	 lb_error *err)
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
		return exr_fail(err, s, rv, "header");
	}
	return 0;
}

int
lb_exr_is(const void *buf, size_t len)
{
	static const unsigned char magic[4] = { 0x76, 0x2f, 0x31, 0x01 };

	return buf != NULL && len >= 4 && memcmp(buf, magic, 4) == 0;
}

/* ---- the header ---- */

static const char *
chan_name(const exr_attr_chlist_t *cl, int i)
{
	return cl->entries[i].name.str;
}

static int
find_chan(const exr_attr_chlist_t *cl, const char *name)
{
	for (int i = 0; i < cl->num_channels; i++)
		if (strcmp(chan_name(cl, i), name) == 0)
			return i;
	return -1;
}

/* Channels `prefix`.X/Y/Z (or R/G/B, either case; bare names for "") of
 * one part into idx; 0 when all three are there. */
static int
find_xyz(const exr_attr_chlist_t *cl, const char *prefix, int idx[3])
{
	static const char *const sets[][3] = {
		{ "X", "Y", "Z" }, { "R", "G", "B" },
		{ "x", "y", "z" }, { "r", "g", "b" }
	};
	char name[LB_EXR_NAME_MAX + 4];

	for (size_t s = 0; s < sizeof sets / sizeof sets[0]; s++) {
		int k;

		for (k = 0; k < 3; k++) {
			snprintf(name, sizeof name, "%s%s%s", prefix,
				 prefix[0] ? "." : "", sets[s][k]);
			if ((idx[k] = find_chan(cl, name)) < 0)
				break;
		}
		if (k == 3)
			return 0;
	}
	return -1;
}

/* The layer of channel i: its name up to the last '.', "" for none. */
static size_t
layer_of(const char *chan)
{
	const char *dot = strrchr(chan, '.');

	return dot != NULL ? (size_t)(dot - chan) : 0;
}

enum match { MATCH_ANY, MATCH_EXACT, MATCH_SUFFIX };

/* Whether `layer` (n bytes) is `want` (EXACT), ends in ".want" (SUFFIX:
 * a view layer's), or either. */
static int
layer_matches(const char *layer, size_t n, const char *want, enum match m)
{
	size_t w = strlen(want);

	if (m != MATCH_SUFFIX && n == w && memcmp(layer, want, n) == 0)
		return 1;
	return m != MATCH_EXACT && n > w && layer[n - w - 1] == '.' &&
	       memcmp(layer + n - w, want, w) == 0;
}

struct choice {
	int part;
	int xyz[3];
	int alpha;
	char layer[LB_EXR_NAME_MAX];
};

/* The first layer (in channel order, part by part) that matches `want`
 * ("" = plain R, G, B) and has three components; 0 when found. A part
 * whose name matches takes its bare channels too. */
static int
choose_layer(exr_context_t ctx, int parts, const char *want, enum match m,
	     struct choice *c)
{
	for (int p = 0; p < parts; p++) {
		const exr_attr_chlist_t *cl = NULL;
		const char *pname = NULL;

		if (exr_get_channels(ctx, p, &cl) != EXR_ERR_SUCCESS || cl == NULL)
			continue;
		if (want[0] == '\0') {
			if (find_xyz(cl, "", c->xyz) == 0)
				goto found_bare;
			continue;
		}
		for (int i = 0; i < cl->num_channels; i++) {
			const char *name = chan_name(cl, i);
			size_t n = layer_of(name);

			if (n == 0 || n >= LB_EXR_NAME_MAX ||
			    !layer_matches(name, n, want, m))
				continue;
			memcpy(c->layer, name, n);
			c->layer[n] = '\0';
			if (find_xyz(cl, c->layer, c->xyz) == 0) {
				c->part = p;
				return 0;
			}
		}
		if (exr_get_name(ctx, p, &pname) == EXR_ERR_SUCCESS &&
		    pname != NULL && layer_matches(pname, strlen(pname), want, m) &&
		    find_xyz(cl, "", c->xyz) == 0)
			goto found_bare;
		continue;
found_bare:
		c->part = p;
		c->layer[0] = '\0';
		return 0;
	}
	return -1;
}

/* Alpha of the chosen layer: <layer>.A, <view layer>.Combined.A, A. */
static void
choose_alpha(const exr_attr_chlist_t *cl, struct choice *c)
{
	char name[LB_EXR_NAME_MAX * 2];
	size_t vl = layer_of(c->layer);

	c->alpha = -1;
	if (c->layer[0] != '\0') {
		snprintf(name, sizeof name, "%s.A", c->layer);
		if ((c->alpha = find_chan(cl, name)) >= 0)
			return;
		snprintf(name, sizeof name, "%.*s%sCombined.A", (int)vl, c->layer,
			 vl > 0 ? "." : "");
		if ((c->alpha = find_chan(cl, name)) >= 0)
			return;
	}
	c->alpha = find_chan(cl, "A");
}

/* "a, b, c": the distinct layers of every part (bare channel names for
 * channels outside a layer), for the message of a missing one. */
static void
list_layers(exr_context_t ctx, int parts, char *buf, size_t size)
{
	size_t used = 0;

	buf[0] = '\0';
	for (int p = 0; p < parts; p++) {
		const exr_attr_chlist_t *cl = NULL;

		if (exr_get_channels(ctx, p, &cl) != EXR_ERR_SUCCESS || cl == NULL)
			continue;
		for (int i = 0; i < cl->num_channels; i++) {
			const char *name = chan_name(cl, i);
			size_t n = layer_of(name);
			char item[LB_EXR_NAME_MAX + 2];
			int r;

			if (n == 0)
				n = strlen(name);
			snprintf(item, sizeof item, "%.*s", (int)n, name);
			/* listed already? the channels of a layer are adjacent */
			if (i > 0) {
				const char *prev = chan_name(cl, i - 1);
				size_t pn = layer_of(prev);

				if (pn == 0)
					pn = strlen(prev);
				if (pn == n && memcmp(prev, name, n) == 0)
					continue;
			}
			r = snprintf(buf + used, size - used, "%s%s",
				     used > 0 ? ", " : "", item);
			if (r < 0 || (size_t)r >= size - used) {
				if (size >= 4)	/* cut between characters */
					memcpy(buf + lb_utf8_cut(buf, size - 4), "...", 4);
				return;
			}
			used += (size_t)r;
		}
	}
}

/* The bytes a chunk of part p (w x h data window, bpp bytes a pixel over
 * all its channels) decodes to, from the header: a tile, clipped to the
 * data window, or a block of scanlines. Over the caps: -1. */
static int
check_chunk_size(exr_context_t ctx, const struct src *s, int p, int tiled,
		 uint64_t w, uint64_t h, uint64_t bpp, int nch, lb_error *err)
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
			return exr_fail(err, s, rv, "header");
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
			return exr_fail(err, s, rv, "header");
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
check_part(exr_context_t ctx, const struct src *s, int p, uint64_t max_pixels,
	   uint64_t *decoded, uint64_t *samples, lb_error *err)
{
	const exr_attr_chlist_t *cl = NULL;
	exr_attr_box2i_t dw;
	exr_storage_t st;
	exr_result_t rv;
	uint64_t w, h, bpp = 0;

	if ((rv = exr_get_storage(ctx, p, &st)) != EXR_ERR_SUCCESS ||
	    (rv = exr_get_data_window(ctx, p, &dw)) != EXR_ERR_SUCCESS ||
	    (rv = exr_get_channels(ctx, p, &cl)) != EXR_ERR_SUCCESS)
		return exr_fail(err, s, rv, "header");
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
static int
check_header(exr_context_t ctx, const struct src *s, uint64_t max_pixels,
	     int part, lb_exr_info *info, lb_error *err)
{
	exr_attr_box2i_t disp;
	exr_result_t rv;
	uint64_t w, h, decoded = 0, samples = 0;
	int parts = 0;

	if ((rv = exr_get_count(ctx, &parts)) != EXR_ERR_SUCCESS ||
	    (rv = exr_get_display_window(ctx, 0, &disp)) != EXR_ERR_SUCCESS)
		return exr_fail(err, s, rv, "header");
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

static int
probe(exr_context_t ctx, const struct src *s, uint64_t max_pixels,
      const char *layer, struct choice *c, lb_exr_info *info, lb_error *err)
{
	static const struct {
		const char *name;
		enum match m;
	} autos[] = {
		{ "Normal", MATCH_SUFFIX }, { "Normal", MATCH_EXACT },
		{ "N", MATCH_EXACT }, { "", MATCH_EXACT }
	};
	const exr_attr_chlist_t *cl = NULL;
	exr_storage_t st;
	int found = -1;

	memset(info, 0, sizeof *info);
	memset(c, 0, sizeof *c);
	if (check_header(ctx, s, max_pixels, -1, info, err) != 0)
		return -1;
	if (layer != NULL && layer[0] != '\0') {
		found = choose_layer(ctx, info->parts, layer, MATCH_ANY, c);
	} else {
		for (size_t i = 0; found != 0 && i < sizeof autos / sizeof autos[0]; i++)
			found = choose_layer(ctx, info->parts, autos[i].name,
					     autos[i].m, c);
	}
	if (found != 0) {
		char list[LB_ERROR_MSG_MAX / 2];

		list_layers(ctx, info->parts, list, sizeof list);
		if (layer != NULL && layer[0] != '\0')
			return lb_error_set(err, LB_EFORMAT, "guide.layer",
					    "no layer \"%s\" (layers: %s)", layer, list);
		return lb_error_set(err, LB_EFORMAT, "guide.layer",
				    "no normal layer (*.Normal, Normal, N or R,G,B; layers: %s); name one in guide.layer",
				    list);
	}
	exr_get_channels(ctx, c->part, &cl);
	for (int k = 0; k < 3; k++) {
		const exr_attr_chlist_entry_t *e = &cl->entries[c->xyz[k]];

		if (e->pixel_type == EXR_PIXEL_UINT)
			return lb_error_set(err, LB_EFORMAT, NULL,
					    "channel %s holds 32-bit integers; normals need half or float channels",
					    e->name.str);
		if (e->x_sampling != 1 || e->y_sampling != 1)
			return lb_error_set(err, LB_EFORMAT, NULL,
					    "channel %s is subsampled (%dx%d)",
					    e->name.str, e->x_sampling, e->y_sampling);
		snprintf(info->chan[k], sizeof info->chan[k], "%s", e->name.str);
	}
	choose_alpha(cl, c);
	if (c->alpha >= 0) {
		const exr_attr_chlist_entry_t *e = &cl->entries[c->alpha];

		if (e->pixel_type == EXR_PIXEL_UINT || e->x_sampling != 1 ||
		    e->y_sampling != 1)
			c->alpha = -1;	/* not a coverage: ignore it */
		else
			snprintf(info->alpha, sizeof info->alpha, "%s", e->name.str);
	}
	/* the image is the chosen part's display window (parts may differ) */
	{
		exr_attr_box2i_t disp;
		uint64_t w, h;

		if (exr_get_display_window(ctx, c->part, &disp) != EXR_ERR_SUCCESS ||
		    disp.max.x < disp.min.x || disp.max.y < disp.min.y)
			return lb_error_set(err, LB_EFORMAT, NULL,
					    "part %d has no display window", c->part);
		w = (uint64_t)((int64_t)disp.max.x - disp.min.x + 1);
		h = (uint64_t)((int64_t)disp.max.y - disp.min.y + 1);
		if (w > LB_IMAGE_MAX_SIDE || h > LB_IMAGE_MAX_SIDE ||
		    w * h > max_pixels)
			return lb_error_set(err, LB_ELIMIT, NULL,
					    "image is %llux%llu, over the limit of %llu pixels",
					    (unsigned long long)w, (unsigned long long)h,
					    (unsigned long long)max_pixels);
		info->w = (int)w;
		info->h = (int)h;
	}
	exr_get_storage(ctx, c->part, &st);
	info->part = c->part;
	info->tiled = st == EXR_STORAGE_TILED;
	snprintf(info->layer, sizeof info->layer, "%s", c->layer);
	return 0;
}

int
lb_exr_probe(const void *buf, size_t len, uint64_t max_pixels,
	     const char *layer, lb_exr_info *info, lb_error *err)
{
	exr_context_t ctx = NULL;
	struct src s;
	struct choice c;
	lb_exr_info tmp;
	int rc;

	if (max_pixels == 0)
		max_pixels = LB_PNG_DEFAULT_MAX_PIXELS;
	if (open_mem(&s, buf, len, &ctx, err) != 0)
		return -1;
	rc = probe(ctx, &s, max_pixels, layer, &c, info ? info : &tmp, err);
	exr_finish(&ctx);
	return rc;
}

/* ---- pixels ---- */

/* Rows of the display window as they are decoded: `c` floats a pixel, the
 * channels in want[] (-1 = none: 0), handed one row at a time to `put`.
 *
 * The library decodes each wanted channel into a plane of its own (one
 * float a pixel), found by the channel's index, never by its place in the
 * file; this code interleaves the planes into rows. OpenEXRCore picks a
 * specialised unpacker for parts of 3 or 4 channels from the layout of the
 * output pointers, and 3.1.5 has two faults there: its four-channel half
 * to float unpackers for interleaved output have swapped bodies (RGBA out
 * of a file's A, B, G, R, most EXRs, came out in file order: alpha = R),
 * and it takes a fast path without checking that every channel is filled
 * (a skipped channel's NULL pointer is written to). So: planes, which
 * match no interleaved layout; and in a part of 4 channels or fewer, the
 * channels not wanted are decoded too, in their own type, into planes of
 * their own, which leaves the library either a complete planar half to
 * float layout (whose unpacker is right) or its generic unpacker. */
struct rows {
	exr_context_t ctx;
	const struct src *s;
	int part;
	int c;
	int want[4];		/* channel index of each float, -1 = none */
	exr_attr_box2i_t dw, disp;
	float *strip;		/* lines of the data window: planes */
	size_t plane;		/* floats a plane: dw width x lines */
	int planes;		/* c, and one a channel not wanted (<= 4) */
	exr_result_t (*decompress)(exr_decode_pipeline_t *);	/* the library's */
	float *row;		/* one display row: disp width x c */
	void (*put)(void *ctx, int y, const float *row);
	void *put_ctx;
	int check_only;		/* decompress every chunk, unpack nothing */
	float dummy;		/* where a check's channel "goes" */
	const lb_cancel *stop;	/* polled before each chunk; NULL: never */
};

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
unsupported(const struct rows *r, exr_result_t rv, lb_error *err)
{
	exr_compression_t comp = EXR_COMPRESSION_LAST_TYPE;
	int maj = 0, min = 0, patch = 0;
	const char *extra = NULL;

	if (exr_get_compression(r->ctx, r->part, &comp) != EXR_ERR_SUCCESS ||
	    (comp != EXR_COMPRESSION_DWAA && comp != EXR_COMPRESSION_DWAB))
		return exr_fail(err, r->s, rv, "decode");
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
check_chunk(const struct src *s, int p, const exr_chunk_info_t *ci,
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
decode_chunk(struct rows *r, exr_decode_pipeline_t *dec, int *first,
	     const exr_chunk_info_t *ci, int x0, size_t stride, lb_error *err)
{
	exr_result_t rv;

	if (lb_cancel_check(r->stop, err) != 0 ||
	    check_chunk(r->s, r->part, ci, err) != 0)
		return -1;
	rv = *first ? exr_decoding_initialize(r->ctx, r->part, ci, dec)
		    : exr_decoding_update(r->ctx, r->part, ci, dec);
	if (rv != EXR_ERR_SUCCESS)
		return exr_fail(err, r->s, rv, "decode");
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
			/* not wanted, but filled (see struct rows), as stored */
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
			return exr_fail(err, r->s, rv, "decode");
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
		return exr_fail(err, r->s, rv, "decode");
	return 0;
}

/* Hand strip lines [0, n) of data-window line y0 on to `put` as display
 * rows, the planes interleaved (the data window may be smaller, larger or
 * offset). */
static void
emit_lines(struct rows *r, int y0, int n)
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
emit_empty(struct rows *r)
{
	int dispw = r->disp.max.x - r->disp.min.x + 1;

	memset(r->row, 0, (size_t)dispw * r->c * sizeof(float));
	for (int y = r->disp.min.y; y <= r->disp.max.y; y++)
		if (y < r->dw.min.y || y > r->dw.max.y)
			r->put(r->put_ctx, y - r->disp.min.y, r->row);
}

static int
decode_rows(struct rows *r, lb_error *err)
{
	exr_decode_pipeline_t dec = EXR_DECODE_PIPELINE_INITIALIZER;
	exr_storage_t st;
	exr_result_t rv;
	int dww, dwh, first = 1, rc = -1;
	int32_t lines = 0;
	uint32_t tw = 0, th = 0;
	size_t strip_px, dispw;

	exr_get_data_window(r->ctx, r->part, &r->dw);
	exr_get_display_window(r->ctx, r->part, &r->disp);
	exr_get_storage(r->ctx, r->part, &st);
	dww = r->dw.max.x - r->dw.min.x + 1;
	dwh = r->dw.max.y - r->dw.min.y + 1;
	/* every part's windows, not only the one the header check read */
	if ((int64_t)r->disp.max.x - r->disp.min.x + 1 > LB_IMAGE_MAX_SIDE ||
	    (int64_t)r->disp.max.y - r->disp.min.y + 1 > LB_IMAGE_MAX_SIDE ||
	    r->disp.max.x < r->disp.min.x || r->disp.max.y < r->disp.min.y ||
	    dww < 1 || dwh < 1 || dww > LB_IMAGE_MAX_SIDE || dwh > LB_IMAGE_MAX_SIDE)
		return lb_error_set(err, LB_ELIMIT, NULL,
				    "part %d: a window is empty or over %d pixels a side",
				    r->part, LB_IMAGE_MAX_SIDE);
	dispw = (size_t)(r->disp.max.x - r->disp.min.x + 1);
	if (st == EXR_STORAGE_TILED) {
		exr_tile_level_mode_t lm;
		exr_tile_round_mode_t rm;

		rv = exr_get_tile_descriptor(r->ctx, r->part, &tw, &th, &lm, &rm);
		if (rv != EXR_ERR_SUCCESS)
			return exr_fail(err, r->s, rv, "header");
		if (tw == 0 || th == 0 || tw > LB_IMAGE_MAX_SIDE || th > LB_IMAGE_MAX_SIDE)
			return lb_error_set(err, LB_EFORMAT, NULL,
					    "tile size %ux%u", tw, th);
		lines = (int32_t)(th < (uint32_t)dwh ? th : (uint32_t)dwh);
	} else {
		rv = exr_get_scanlines_per_chunk(r->ctx, r->part, &lines);
		if (rv != EXR_ERR_SUCCESS || lines < 1 || lines > 256)
			return exr_fail(err, r->s, rv, "header");
	}
	{
		const exr_attr_chlist_t *cl = NULL;

		if ((rv = exr_get_channels(r->ctx, r->part, &cl)) != EXR_ERR_SUCCESS ||
		    cl == NULL)
			return exr_fail(err, r->s, rv, "header");
		r->planes = cl->num_channels <= 4 && cl->num_channels > r->c ?
			    cl->num_channels : r->c;
	}
	strip_px = (size_t)dww * (size_t)lines;
	r->plane = strip_px;
	/* a check keeps no pixels: no strip, whatever the tiles' size */
	if (!r->check_only) {
		r->strip = malloc(strip_px * r->planes * sizeof(float));
		r->row = malloc(dispw * r->c * sizeof(float));
		if (r->strip == NULL || r->row == NULL) {
			lb_error_nomem(err, "EXR rows");
			goto out;
		}
	}
	if (!r->check_only)
		emit_empty(r);
	if (st == EXR_STORAGE_TILED) {
		int ntx = (int)((dww + tw - 1) / tw), nty = (int)((dwh + th - 1) / th);

		for (int ty = 0; ty < nty; ty++) {
			int n = 0;

			if (r->strip != NULL)
				memset(r->strip, 0, strip_px * r->planes * sizeof(float));
			for (int tx = 0; tx < ntx; tx++) {
				exr_chunk_info_t ci;

				rv = exr_read_tile_chunk_info(r->ctx, r->part, tx, ty,
							      0, 0, &ci);
				if (rv != EXR_ERR_SUCCESS) {
					exr_fail(err, r->s, rv, "tile");
					goto out;
				}
				if (ci.height > lines || (int64_t)tx * tw + ci.width > dww) {
					lb_error_set(err, LB_EFORMAT, NULL,
						     "tile %d,%d is larger than its place", tx, ty);
					goto out;
				}
				if (decode_chunk(r, &dec, &first, &ci, (int)(tx * tw),
						 (size_t)dww, err) != 0)
					goto out;
				n = ci.height;
			}
			if (!r->check_only)
				emit_lines(r, r->dw.min.y + ty * (int)th, n);
		}
	} else {
		for (int y = r->dw.min.y; y <= r->dw.max.y; y += lines) {
			exr_chunk_info_t ci;

			rv = exr_read_scanline_chunk_info(r->ctx, r->part, y, &ci);
			if (rv != EXR_ERR_SUCCESS) {
				exr_fail(err, r->s, rv, "scanlines");
				goto out;
			}
			if (ci.start_y != y || ci.height < 1 || ci.height > lines ||
			    ci.width != dww) {
				lb_error_set(err, LB_EFORMAT, NULL,
					     "scanline chunk at y %d is %dx%d at %d",
					     y, ci.width, ci.height, ci.start_y);
				goto out;
			}
			if (decode_chunk(r, &dec, &first, &ci, 0, (size_t)dww,
					 err) != 0)
				goto out;
			if (!r->check_only)
				emit_lines(r, y, ci.height);
		}
	}
	rc = 0;
out:
	if (!first)
		exr_decoding_destroy(r->ctx, &dec);
	free(r->strip);
	free(r->row);
	r->strip = r->row = NULL;
	return rc;
}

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
	struct src s;
	struct choice c;
	lb_exr_info tmp;
	struct rows r;
	int rc = -1;

	if (info == NULL)
		info = &tmp;
	if (max_pixels == 0)
		max_pixels = LB_PNG_DEFAULT_MAX_PIXELS;
	if (open_mem(&s, buf, len, &ctx, err) != 0)
		return -1;
	if (probe(ctx, &s, max_pixels, layer, &c, info, err) != 0 ||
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
	rc = decode_rows(&r, err);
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

/* ---- verification of an upload ---- */

/* Where the chunks of a file lie: each one's bytes, its own header
 * included, [start, end); and where the offset tables start. */
struct span {
	uint64_t start, end;
};

struct layout {
	uint64_t header;	/* where the offset tables start */
	struct span *chunk;	/* room for every chunk of every part */
	size_t nchunks, room;
};

static int
span_cmp(const void *a, const void *b)
{
	const struct span *x = a, *y = b;

	return x->start < y->start ? -1 : x->start > y->start;
}

static uint32_t
le32(const unsigned char *p)
{
	return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 |
	       (uint32_t)p[3] << 24;
}

/* The end of the headers, read from the bytes (the library keeps no
 * offsets): after the magic and version, each header is attributes (name
 * NUL, type NUL, int32 size, value) up to a NUL; a multi-part file ends
 * its list of headers with an empty one. 0 when it does not parse, which
 * the library would have refused already. */
static uint64_t
headers_end(const struct src *s, int parts)
{
	uint64_t o = 8;
	int multipart = (s->p[5] & 0x10) != 0;	/* the version's flags */

	for (int h = 0; h < parts; h++) {
		for (;;) {
			int strings = 0;

			if (o >= s->len)
				return 0;
			if (s->p[o] == 0) {	/* end of this header */
				o++;
				break;
			}
			while (strings < 2 && o < s->len)
				if (s->p[o++] == 0)
					strings++;
			if (strings < 2 || s->len - o < 4)
				return 0;
			if (le32(s->p + o) > s->len - o - 4)
				return 0;
			o += 4 + (uint64_t)le32(s->p + o);
		}
	}
	if (multipart) {	/* the empty header closing the list */
		if (o >= s->len || s->p[o] != 0)
			return 0;
		o++;
	}
	return o;
}

/* Every chunk of part p, found through its offset table at *table. A
 * chunk starts with [its part,] y or tile x, y, level x, y, then its
 * packed size. */
static int
layout_part(exr_context_t ctx, const struct src *s, int p, int multipart,
	    uint64_t *table, struct layout *l, lb_error *err)
{
	exr_storage_t st;
	exr_result_t rv;
	int32_t count = 0;
	uint64_t head;

	if ((rv = exr_get_storage(ctx, p, &st)) != EXR_ERR_SUCCESS ||
	    (rv = exr_get_chunk_count(ctx, p, &count)) != EXR_ERR_SUCCESS)
		return exr_fail(err, s, rv, "header");
	head = (multipart ? 4 : 0) + (st == EXR_STORAGE_TILED ? 20 : 8);
	if (count < 0 || (uint64_t)count > (s->len - *table) / 8)
		return lb_error_set(err, LB_EFORMAT, NULL,
				    "part %d: the offset table of %d chunks goes past the end of the file: a truncated or damaged OpenEXR file",
				    p, (int)count);
	for (int32_t i = 0; i < count; i++) {
		const unsigned char *e = s->p + *table + 8 * (uint64_t)i;
		uint64_t off = (uint64_t)le32(e) | (uint64_t)le32(e + 4) << 32, size;

		if (off > s->len || s->len - off < head ||
		    (size = le32(s->p + off + head - 4)) > s->len - off - head)
			return lb_error_set(err, LB_EFORMAT, NULL,
					    "part %d: chunk %d (at byte %llu) lies outside the file (%zu bytes): a truncated or damaged OpenEXR file",
					    p, (int)i, (unsigned long long)off, s->len);
		if (l->nchunks == l->room)	/* counted in check_layout */
			return lb_error_set(err, LB_EINTERNAL, NULL,
					    "EXR layout: more chunks than counted");
		l->chunk[l->nchunks].start = off;
		l->chunk[l->nchunks++].end = off + head + size;
	}
	*table += 8 * (uint64_t)count;
	return 0;
}

/* The file is its header, offset tables and chunks, one after the other:
 * no more than LB_EXR_MAX_SLACK bytes after the last chunk or between
 * any two, none that two chunks share, and a header no larger than
 * LB_EXR_MAX_HEADER_BYTES. */
static int
check_layout(exr_context_t ctx, const struct src *s, int parts, lb_error *err)
{
	struct layout l;
	uint64_t table, gap = 0, end;
	int rc = -1;

	memset(&l, 0, sizeof l);
	l.header = table = headers_end(s, parts);
	if (table == 0)
		return lb_error_set(err, LB_EFORMAT, NULL, "the header does not parse");
	if (l.header > LB_EXR_MAX_HEADER_BYTES)
		return lb_error_set(err, LB_EFORMAT, "exr.header",
				    "the header takes %llu bytes, more than the %zu allowed",
				    (unsigned long long)l.header, LB_EXR_MAX_HEADER_BYTES);
	for (int p = 0; p < parts; p++) {
		int32_t n = 0;

		if (exr_get_chunk_count(ctx, p, &n) == EXR_ERR_SUCCESS && n > 0)
			l.room += (size_t)n;
	}
	/* each has an 8-byte entry in the file's tables */
	if (l.room > s->len / 8)
		return lb_error_set(err, LB_EFORMAT, NULL,
				    "the parts have %zu chunks, more than a %zu-byte file can index",
				    l.room, s->len);
	if (l.room == 0)
		return 0;
	l.chunk = malloc(l.room * sizeof *l.chunk);
	if (l.chunk == NULL)
		return lb_error_nomem(err, "EXR chunk list");
	for (int p = 0; p < parts; p++)
		if (layout_part(ctx, s, p, (s->p[5] & 0x10) != 0, &table, &l,
				err) != 0)
			goto out;
	qsort(l.chunk, l.nchunks, sizeof *l.chunk, span_cmp);
	end = table;
	for (size_t i = 0; i < l.nchunks; i++) {
		if (l.chunk[i].start < end) {
			lb_error_set(err, LB_EFORMAT, NULL,
				     "a chunk at byte %llu overlaps %s (which ends at byte %llu)",
				     (unsigned long long)l.chunk[i].start,
				     i == 0 ? "the offset tables" : "another chunk",
				     (unsigned long long)end);
			goto out;
		}
		gap += l.chunk[i].start - end;
		end = l.chunk[i].end;
	}
	if (s->len - end > LB_EXR_MAX_SLACK) {
		lb_error_set(err, LB_EFORMAT, "exr.trailing",
			     "%llu bytes follow the last chunk, which ends at byte %llu of %zu; an OpenEXR file ends with its pixels",
			     (unsigned long long)(s->len - end),
			     (unsigned long long)end, s->len);
		goto out;
	}
	if (gap > LB_EXR_MAX_SLACK) {
		lb_error_set(err, LB_EFORMAT, "exr.trailing",
			     "%llu bytes between the chunks belong to none of them",
			     (unsigned long long)gap);
		goto out;
	}
	rc = 0;
out:
	free(l.chunk);
	return rc;
}

static void
put_nothing(void *ctx, int y, const float *row)
{
	(void)ctx;
	(void)y;
	(void)row;
}

int
lb_exr_verify(const void *buf, size_t len, uint64_t max_pixels,
	      lb_exr_info *info, lb_error *err)
{
	return lb_exr_verify_until(buf, len, max_pixels, NULL, info, err);
}

int
lb_exr_verify_until(const void *buf, size_t len, uint64_t max_pixels,
		    const lb_cancel *stop, lb_exr_info *info, lb_error *err)
{
	exr_context_t ctx = NULL;
	struct src s;
	lb_exr_info tmp;
	int rc = -1;

	if (info == NULL)
		info = &tmp;
	memset(info, 0, sizeof *info);
	if (max_pixels == 0)
		max_pixels = LB_PNG_DEFAULT_MAX_PIXELS;
	if (open_mem(&s, buf, len, &ctx, err) != 0)
		return -1;
	if (check_header(ctx, &s, max_pixels, -1, info, err) != 0 ||
	    check_layout(ctx, &s, info->parts, err) != 0)
		goto out;
	for (int p = 0; p < info->parts; p++) {
		const exr_attr_chlist_t *cl = NULL;
		struct rows r;

		memset(&r, 0, sizeof r);
		exr_get_channels(ctx, p, &cl);
		r.ctx = ctx;
		r.s = &s;
		r.part = p;
		/* every chunk read and decompressed, nothing unpacked */
		r.c = 1;
		r.want[0] = 0;
		r.check_only = 1;
		r.stop = stop;
		r.put = put_nothing;
		if (cl == NULL || cl->num_channels == 0)
			continue;
		if (decode_rows(&r, err) != 0)
			goto out;
	}
	rc = 0;
out:
	exr_finish(&ctx);
	return rc;
}

int
lb_exr_header(const void *buf, size_t len, uint64_t max_pixels,
	      lb_exr_info *info, lb_error *err)
{
	exr_context_t ctx = NULL;
	struct src s;
	int rc;

	memset(info, 0, sizeof *info);
	if (max_pixels == 0)
		max_pixels = LB_PNG_DEFAULT_MAX_PIXELS;
	if (open_mem(&s, buf, len, &ctx, err) != 0)
		return -1;
	rc = check_header(ctx, &s, max_pixels, -1, info, err);
	exr_finish(&ctx);
	return rc;
}
