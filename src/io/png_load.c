/* PNG decode with libpng: the header's checks (probe), decoding to a float
 * image or a guide, the check of a whole upload (verify, the chunk
 * structure), and the files. Every call owns its png_struct, its error
 * context and its jmp_buf, so any number of threads may decode at once;
 * libpng never prints (png_err.c's callbacks replace its defaults). */
#include "io/png.h"

#include <png.h>

#include <inttypes.h>
#include <stdlib.h>
#include <string.h>

#include "io/file.h"
#include "io/png_int.h"

/* Signature (8) + IHDR length, type, 13 data bytes and CRC (25). */
#define HEADER_BYTES 33
/* Largest ancillary chunk libpng may hold in memory; we discard every
 * ancillary chunk except tRNS, so this only bounds what a file can make
 * libpng read through, and leaves room for large real-world profiles. */
#define CHUNK_MALLOC_MAX ((png_alloc_size_t)8 << 20)
#define CHUNK_CACHE_MAX 64
/* A PNG file read by lb_png_read_file may be at most this large. */
#define FILE_MAX ((size_t)1 << 30)
/* What lb_png_file_info reads of a file: the header, and some. */
#define FILE_HEAD 64

static void
read_mem(png_structp png, png_bytep dst, size_t n)
{
	struct lb_png_ctx *c = png_get_io_ptr(png);

	if (n > c->len - c->pos) {
		lb_error_set(c->err, LB_EFORMAT, NULL,
			     "truncated PNG data: the data ends after %zu bytes, before the image does",
			     c->len);
		c->set = 1;
		png_error(png, "truncated");
	}
	memcpy(dst, c->buf + c->pos, n);
	c->pos += n;
}

static uint32_t
be32(const unsigned char *p)
{
	return (uint32_t)p[0] << 24 | (uint32_t)p[1] << 16 |
	       (uint32_t)p[2] << 8 | (uint32_t)p[3];
}

static const char *
color_name(int ct)
{
	switch (ct) {
	case PNG_COLOR_TYPE_GRAY:	return "gray";
	case PNG_COLOR_TYPE_GRAY_ALPHA:	return "gray+alpha";
	case PNG_COLOR_TYPE_RGB:	return "RGB";
	case PNG_COLOR_TYPE_RGB_ALPHA:	return "RGBA";
	case PNG_COLOR_TYPE_PALETTE:	return "palette";
	}
	return "unknown";
}

/* Channels after palette expansion (tRNS is not known from IHDR), or 0 when
 * the depth / colour type pair is not one the PNG specification allows. */
static int
header_channels(int depth, int ct)
{
	switch (ct) {
	case PNG_COLOR_TYPE_GRAY:
		return depth == 1 || depth == 2 || depth == 4 || depth == 8 ||
		       depth == 16 ? 1 : 0;
	case PNG_COLOR_TYPE_PALETTE:
		return depth == 1 || depth == 2 || depth == 4 || depth == 8 ?
		       3 : 0;
	case PNG_COLOR_TYPE_GRAY_ALPHA:
		return depth == 8 || depth == 16 ? 2 : 0;
	case PNG_COLOR_TYPE_RGB:
		return depth == 8 || depth == 16 ? 3 : 0;
	case PNG_COLOR_TYPE_RGB_ALPHA:
		return depth == 8 || depth == 16 ? 4 : 0;
	}
	return 0;
}

/* The header checks we state in our own words (so a user learns what is
 * wrong, not libpng's "Invalid IHDR data"); libpng then checks the rest. */
static int
check_header(const unsigned char *b, size_t len, uint64_t max_pixels,
	     lb_png_info *info, lb_error *err)
{
	uint32_t w, h;
	uint64_t pixels;
	int depth, ct, ch;

	if (len == 0)
		return lb_error_set(err, LB_EFORMAT, NULL,
				    "no PNG data (empty buffer)");
	if (png_sig_cmp(b, 0, len < 8 ? len : 8) != 0)
		return lb_error_set(err, LB_EFORMAT, NULL,
				    "not a PNG file (bad signature)");
	if (len < HEADER_BYTES)
		return lb_error_set(err, LB_EFORMAT, NULL,
				    "truncated PNG data: %zu bytes, the header alone needs %d",
				    len, HEADER_BYTES);
	if (be32(b + 8) != 13 || memcmp(b + 12, "IHDR", 4) != 0)
		return lb_error_set(err, LB_EFORMAT, NULL,
				    "corrupt PNG data: the first chunk is not a 13-byte IHDR");
	w = be32(b + 16);
	h = be32(b + 20);
	depth = b[24];
	ct = b[25];
	if (w == 0 || h == 0)
		return lb_error_set(err, LB_EFORMAT, NULL,
				    "PNG %s is 0 (%" PRIu32 "x%" PRIu32 "): an image needs at least one pixel",
				    w == 0 ? "width" : "height", w, h);
	if (w > PNG_UINT_31_MAX || h > PNG_UINT_31_MAX)
		return lb_error_set(err, LB_EFORMAT, NULL,
				    "corrupt PNG data: size %" PRIu32 "x%" PRIu32 " is over the PNG maximum of 2^31-1 per side",
				    w, h);
	pixels = (uint64_t)w * h;
	if (pixels > max_pixels)
		return lb_error_set(err, LB_ELIMIT, NULL,
				    "PNG is %" PRIu32 "x%" PRIu32 " = %" PRIu64 " pixels, over the limit of %" PRIu64,
				    w, h, pixels, max_pixels);
	if (w > LB_IMAGE_MAX_SIDE || h > LB_IMAGE_MAX_SIDE)
		return lb_error_set(err, LB_ELIMIT, NULL,
				    "PNG is %" PRIu32 "x%" PRIu32 ", over the largest side of %d",
				    w, h, LB_IMAGE_MAX_SIDE);
	ch = header_channels(depth, ct);
	if (ch == 0)
		return lb_error_set(err, LB_EFORMAT, NULL,
				    "unsupported PNG: bit depth %d with colour type %d (%s)",
				    depth, ct, color_name(ct));
	if (b[26] != 0 || b[27] != 0 || b[28] > 1)
		return lb_error_set(err, LB_EFORMAT, NULL,
				    "unsupported PNG: compression %d, filter %d, interlace %d (expected 0, 0, 0 or 1)",
				    b[26], b[27], b[28]);
	info->w = (int)w;
	info->h = (int)h;
	info->channels = ch;
	info->bit_depth = depth;
	info->color_type = ct;
	info->interlaced = b[28];
	return 0;
}

/* The size limits every png_struct of ours reads under: sides as the
 * header allows, ancillary chunks bounded and (except tRNS) discarded.
 * Discarding gAMA, sRGB, iCCP and cHRM is also what keeps values as stored. */
static void
set_read_limits(png_structp png, uint64_t max_pixels)
{
	uint64_t side = max_pixels < LB_IMAGE_MAX_SIDE ? max_pixels :
			LB_IMAGE_MAX_SIDE;

	png_set_user_limits(png, (png_uint_32)side, (png_uint_32)side);
	png_set_chunk_malloc_max(png, CHUNK_MALLOC_MAX);
	png_set_chunk_cache_max(png, CHUNK_CACHE_MAX);
	png_set_keep_unknown_chunks(png, PNG_HANDLE_CHUNK_NEVER, NULL, -1);
}

static png_structp
new_read_struct(struct lb_png_ctx *c, png_infop *info)
{
	png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, c,
						 lb_png_on_error,
						 lb_png_on_warning);

	if (png == NULL)
		return NULL;
	*info = png_create_info_struct(png);
	if (*info == NULL) {
		png_destroy_read_struct(&png, NULL, NULL);
		return NULL;
	}
	return png;
}

/* Let libpng check the IHDR (its CRC, and whatever check_header does not
 * know) from the first HEADER_BYTES only: the progressive reader takes a
 * partial stream and stops when it needs more. */
static int
libpng_header(struct lb_png_ctx *c, png_structp png, png_infop info)
{
	if (setjmp(png_jmpbuf(png)))
		return -1;
	set_read_limits(png, UINT32_MAX);
	png_set_progressive_read_fn(png, NULL, NULL, NULL, NULL);
	png_process_data(png, info, (png_bytep)(uintptr_t)c->buf, HEADER_BYTES);
	if (png_get_image_width(png, info) == 0)
		return lb_error_set(c->err, LB_EINTERNAL, NULL,
				    "libpng did not read the PNG header");
	return 0;
}

int
lb_png_probe(const void *buf, size_t len, uint64_t max_pixels,
	     lb_png_info *info, lb_error *err)
{
	struct lb_png_ctx c = { .err = err, .what = "corrupt PNG data",
			 .buf = buf, .len = len };
	lb_png_info hdr;
	png_structp png;
	png_infop pinfo;
	int rc;

	if (max_pixels == 0)
		max_pixels = LB_PNG_DEFAULT_MAX_PIXELS;
	if (buf == NULL)
		len = 0;
	if (check_header(buf, len, max_pixels, &hdr, err) < 0)
		return -1;
	png = new_read_struct(&c, &pinfo);
	if (png == NULL)
		return lb_error_nomem(err, "PNG reader");
	rc = libpng_header(&c, png, pinfo);
	png_destroy_read_struct(&png, &pinfo, NULL);
	if (rc < 0)
		return -1;
	if (info != NULL)
		*info = hdr;
	return 0;
}

/* One decode. Lives in the caller's frame so that what decode_run
 * allocates after setjmp is still known when libpng longjmps back. */
struct dec {
	struct lb_png_ctx c;
	png_structp png;
	png_infop info;
	lb_png_info hdr;
	uint64_t max_pixels;
	unsigned char *raw;	/* one row, or the whole image when interlaced */
	png_bytep *rows;
	int keep;	/* what to make of the pixels: */
#define DEC_CHECK 0	/* nothing: check the whole stream */
#define DEC_IMAGE 1	/* a float image */
#define DEC_GUIDE 2	/* a normal map's guide, row by row */
	lb_image *img;
	lb_guide *g;
	float *rowf;	/* DEC_GUIDE: one row of floats */
	const lb_guide_conv *cv;
};

/* Convert one decoded row (8-bit, or 16-bit big-endian as libpng delivers
 * it) to floats: sample / 255 or / 65535, the value as stored. */
static void
row_to_float(const unsigned char *src, float *dst, size_t n, int depth,
	     const float *lut8)
{
	if (depth == 8) {
		for (size_t i = 0; i < n; i++)
			dst[i] = lut8[src[i]];
	} else {
		for (size_t i = 0; i < n; i++) {
			unsigned v = (unsigned)src[2 * i] << 8 | src[2 * i + 1];

			dst[i] = (float)v / 65535.0f;
		}
	}
}

/* Deliver decoded row y to what the decode makes. */
static void
put_row(struct dec *d, int y, const unsigned char *src, size_t nsamp, int ch,
	int depth, const float *lut8)
{
	if (d->keep == DEC_IMAGE) {
		row_to_float(src, d->img->px + (size_t)y * nsamp, nsamp, depth, lut8);
	} else if (d->keep == DEC_GUIDE) {
		row_to_float(src, d->rowf, nsamp, depth, lut8);
		lb_guide_put_row(d->g, y, d->rowf, ch, d->cv);
	}
}

/* What the decode makes, for ch channels of nsamp samples a row. */
static int
dec_alloc(struct dec *d, int ch, size_t nsamp)
{
	if (d->keep == DEC_IMAGE) {
		d->img = lb_image_new(d->hdr.w, d->hdr.h, ch, d->c.err);
		if (d->img == NULL)
			return -1;
	} else if (d->keep == DEC_GUIDE) {
		if (lb_guide_check_channels(ch, d->c.err) < 0)
			return -1;
		d->g = lb_guide_new(d->hdr.w, d->hdr.h, d->c.err);
		if (d->g == NULL)
			return -1;
		d->g->has_alpha = ch == 4;
		d->rowf = malloc(sizeof(float) * nsamp);
		if (d->rowf == NULL)
			return lb_error_nomem(d->c.err, "PNG rows");
	}
	return 0;
}

static int
decode_run(struct dec *d)
{
	size_t rowbytes, nsamp, rawbytes;
	int passes, ch, depth, ct;
	float lut8[256];

	if (setjmp(png_jmpbuf(d->png)))
		return -1;
	set_read_limits(d->png, d->max_pixels);
	png_set_read_fn(d->png, &d->c, read_mem);
	png_read_info(d->png, d->info);
	if ((int)png_get_image_width(d->png, d->info) != d->hdr.w ||
	    (int)png_get_image_height(d->png, d->info) != d->hdr.h)
		return lb_error_set(d->c.err, LB_EINTERNAL, NULL,
				    "libpng read a different PNG header");

	/* Expansions only: nothing that touches gamma or colour. 16-bit stays
	 * big-endian (row_to_float composes it), so no png_set_swap. */
	ct = png_get_color_type(d->png, d->info);
	if (ct == PNG_COLOR_TYPE_PALETTE)
		png_set_palette_to_rgb(d->png);
	if (ct == PNG_COLOR_TYPE_GRAY && png_get_bit_depth(d->png, d->info) < 8)
		png_set_expand_gray_1_2_4_to_8(d->png);
	if (png_get_valid(d->png, d->info, PNG_INFO_tRNS))
		png_set_tRNS_to_alpha(d->png);
	passes = png_set_interlace_handling(d->png);
	png_read_update_info(d->png, d->info);

	ch = png_get_channels(d->png, d->info);
	depth = png_get_bit_depth(d->png, d->info);
	rowbytes = png_get_rowbytes(d->png, d->info);
	nsamp = (size_t)d->hdr.w * (size_t)ch;
	if (ch < 1 || ch > 4 || (depth != 8 && depth != 16) ||
	    rowbytes != nsamp * (size_t)(depth / 8))
		return lb_error_set(d->c.err, LB_EINTERNAL, NULL,
				    "PNG decodes to %d channels of %d bits, %zu bytes a row",
				    ch, depth, rowbytes);

	/* Pixel memory, only now that the header has passed every check. */
	if (dec_alloc(d, ch, nsamp) < 0)
		return -1;
	if (lb_size_mul(rowbytes, passes > 1 ? (size_t)d->hdr.h : 1, 1,
			LB_IMAGE_MAX_BYTES, &rawbytes, d->c.err) < 0)
		return -1;
	d->raw = malloc(rawbytes);
	if (d->raw == NULL)
		return lb_error_nomem(d->c.err, "PNG rows");
	for (int i = 0; i < 256; i++)
		lut8[i] = (float)i / 255.0f;

	if (passes > 1) {
		/* Adam7 fills rows over 7 passes: the whole image is needed. */
		d->rows = malloc((size_t)d->hdr.h * sizeof *d->rows);
		if (d->rows == NULL)
			return lb_error_nomem(d->c.err, "PNG row pointers");
		for (int y = 0; y < d->hdr.h; y++)
			d->rows[y] = d->raw + (size_t)y * rowbytes;
		png_read_image(d->png, d->rows);
		for (int y = 0; y < d->hdr.h; y++)
			put_row(d, y, d->rows[y], nsamp, ch, depth, lut8);
	} else {
		for (int y = 0; y < d->hdr.h; y++) {
			png_read_row(d->png, d->raw, NULL);
			put_row(d, y, d->raw, nsamp, ch, depth, lut8);
		}
	}
	/* Through IEND: catches a bad CRC or Adler-32 in the last IDAT and
	 * a file cut after the pixel data. */
	png_read_end(d->png, NULL);
	d->hdr.channels = ch;
	if (d->keep == DEC_GUIDE)
		lb_guide_index(d->g);
	return 0;
}

/* Decode into what `d` asks for (keep, flip_y); on success the result is
 * moved to *img or *g. See lb_png_decode. */
static int
decode(struct dec *dp, const void *buf, size_t len, uint64_t max_pixels,
       lb_png_info *info, lb_image **img, lb_guide **g, lb_error *err)
{
	struct dec d = *dp;
	int rc = -1;

	d.c = (struct lb_png_ctx){ .err = err, .what = "corrupt PNG data",
			    .buf = buf, .len = len };
	if (max_pixels == 0)
		max_pixels = LB_PNG_DEFAULT_MAX_PIXELS;
	d.max_pixels = max_pixels;
	if (lb_png_probe(buf, len, max_pixels, &d.hdr, err) < 0)
		return -1;
	d.png = new_read_struct(&d.c, &d.info);
	if (d.png == NULL)
		return lb_error_nomem(err, "PNG reader");
	if (decode_run(&d) == 0) {
		if (img != NULL) {
			*img = d.img;
			d.img = NULL;
		}
		if (g != NULL) {
			*g = d.g;
			d.g = NULL;
		}
		if (info != NULL)
			*info = d.hdr;
		rc = 0;
	}
	png_destroy_read_struct(&d.png, &d.info, NULL);
	free(d.rows);
	free(d.raw);
	free(d.rowf);
	lb_image_free(d.img);
	lb_guide_free(d.g);
	return rc;
}

lb_image *
lb_png_decode(const void *buf, size_t len, uint64_t max_pixels,
	      lb_png_info *info, lb_error *err)
{
	struct dec d = { .keep = DEC_IMAGE };
	lb_image *img = NULL;

	return decode(&d, buf, len, max_pixels, info, &img, NULL, err) == 0 ? img : NULL;
}

lb_guide *
lb_png_decode_guide(const void *buf, size_t len, uint64_t max_pixels,
		    const lb_guide_conv *cv, lb_png_info *info, lb_error *err)
{
	struct dec d = { .keep = DEC_GUIDE, .cv = cv };
	lb_guide *g = NULL;

	return decode(&d, buf, len, max_pixels, info, NULL, &g, err) == 0 ? g : NULL;
}

int
lb_png_verify(const void *buf, size_t len, uint64_t max_pixels,
	      lb_png_info *info, lb_error *err)
{
	struct dec d = { .keep = DEC_CHECK };

	return decode(&d, buf, len, max_pixels, info, NULL, NULL, err);
}

int
lb_png_check_container(const void *buf, size_t len, size_t max_ancillary,
		       lb_error *err)
{
	static const unsigned char sig[8] = { 137, 80, 78, 71, 13, 10, 26, 10 };
	const unsigned char *b = buf;
	size_t at = 8, anc = 0;

	if (len < 8 || memcmp(b, sig, 8) != 0)
		return lb_error_set(err, LB_EFORMAT, NULL, "not a PNG file");
	while (len - at >= 12) {
		uint32_t n = be32(b + at);
		const unsigned char *t = b + at + 4;

		if (n > 0x7fffffffu || n > len - at - 12)
			return lb_error_set(err, LB_EFORMAT, NULL,
					    "PNG chunk at byte %zu runs past the end", at);
		at += 12 + (size_t)n;
		if (memcmp(t, "IEND", 4) == 0) {
			if (at != len)
				return lb_error_set(err, LB_EFORMAT, NULL,
						    "%zu bytes after the PNG's IEND chunk",
						    len - at);
			return 0;
		}
		if (t[0] & 0x20) {	/* ancillary: lowercase first letter */
			anc += 12 + (size_t)n;
			if (anc > max_ancillary)
				return lb_error_set(err, LB_ELIMIT, NULL,
						    "PNG ancillary chunks over %zu bytes (text, private data: strip them)",
						    max_ancillary);
		}
	}
	return lb_error_set(err, LB_EFORMAT, NULL, "PNG has no IEND chunk");
}

/* ---- the file ---- */

lb_image *
lb_png_read_file(const char *path, uint64_t max_pixels, lb_png_info *info,
		 lb_error *err)
{
	unsigned char *buf;
	size_t len;
	lb_image *img;

	if (lb_file_read(path, FILE_MAX, &buf, &len, err) < 0)
		return NULL;
	img = lb_png_decode(buf, len, max_pixels, info, err);
	free(buf);
	if (img == NULL)
		lb_error_name_file(err, path, LB_PATH_BARE);
	return img;
}

int
lb_png_file_info(const char *path, uint64_t max_pixels, lb_png_info *info,
		 lb_error *err)
{
	unsigned char buf[FILE_HEAD];
	size_t len;

	if (lb_file_read_head(path, buf, sizeof buf, &len, err) < 0)
		return -1;
	if (lb_png_probe(buf, len, max_pixels, info, err) < 0) {
		lb_error_name_file(err, path, LB_PATH_BARE);
		return -1;
	}
	return 0;
}

