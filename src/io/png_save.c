/* PNG encode with libpng: one png_struct, error context and jmp_buf per
 * call, so any number of threads may encode at once. */
#include "io/png.h"

#include <png.h>
#include <zlib.h>

#include <stdlib.h>
#include <string.h>

#include "io/file.h"
#include "io/png_int.h"

static void
write_mem(png_structp png, png_bytep src, size_t n)
{
	struct lb_png_ctx *c = png_get_io_ptr(png);

	if (n > c->outcap - c->outlen) {
		size_t need, cap;
		unsigned char *p;

		if (n > c->outmax - c->outlen) {
			lb_error_set(c->err, LB_ELIMIT, NULL,
				     "PNG encode failed: output over %zu bytes",
				     c->outmax);
			c->set = 1;
			png_error(png, "output too large");
		}
		need = c->outlen + n;
		cap = c->outcap ? c->outcap : 65536;
		while (cap < need)
			cap = cap > c->outmax / 2 ? c->outmax : cap * 2;
		p = realloc(c->out, cap);
		if (p == NULL) {
			lb_error_nomem(c->err, "PNG output");
			c->set = 1;
			png_error(png, "out of memory");
		}
		c->out = p;
		c->outcap = cap;
	}
	memcpy(c->out + c->outlen, src, n);
	c->outlen += n;
}

static void
flush_mem(png_structp png)
{
	(void)png;
}

/* Filters and zlib strategy per level and depth, chosen by measurement at
 * 1024x1024 (medians of 21 runs; the PNG I/O report of issue 2 has the
 * table). 8-bit RGBA, a shaded disc with +-2 levels of noise on a
 * transparent background:
 *   level 1  UP + Z_RLE             29 ms   782 KB
 *   level 2  adaptive + Z_RLE       68 ms   755 KB
 *   level 6  adaptive + Z_FILTERED 398 ms   803 KB   (= libpng's default)
 *   libpng's default filters and strategy at level 1:  73 ms, 971 KB
 * After the UP filter, renders are runs at distance 1 (flat and slowly
 * varying areas) broken by noise that defeats LZ77, so zlib's RLE matcher is
 * both the fastest and about as small as level 6; it ignores the level, so
 * levels 2..3 spend the extra time on libpng's adaptive filter choice.
 * 16-bit data is different: smooth 16-bit normals repeat at the pixel
 * stride, not at distance 1 (level 1, UP: 30 ms, 709 KB with zlib's own
 * matcher, 1320 KB with Z_RLE), and the adaptive heuristic picks worse
 * filters than UP at every level (615 vs 462 KB at level 6), so 16-bit uses
 * UP with zlib's matcher at the caller's level. Level 0 stores the rows. */
static void
set_compression(png_structp png, int level, int depth)
{
	png_set_compression_level(png, level);
	if (level == 0) {
		png_set_filter(png, PNG_FILTER_TYPE_BASE, PNG_FILTER_NONE);
	} else if (depth == 16) {
		png_set_filter(png, PNG_FILTER_TYPE_BASE, PNG_FILTER_UP);
	} else if (level == 1) {
		png_set_filter(png, PNG_FILTER_TYPE_BASE, PNG_FILTER_UP);
		png_set_compression_strategy(png, Z_RLE);
	} else if (level <= 3) {
		png_set_filter(png, PNG_FILTER_TYPE_BASE, PNG_ALL_FILTERS);
		png_set_compression_strategy(png, Z_RLE);
	} else {
		png_set_filter(png, PNG_FILTER_TYPE_BASE, PNG_ALL_FILTERS);
		png_set_compression_strategy(png, Z_FILTERED);
	}
}

static int
host_is_little_endian(void)
{
	const uint16_t one = 1;

	return *(const unsigned char *)&one == 1;
}

/* The libpng part of one encode; writes into c->out. */
static int
encode_run(struct lb_png_ctx *c, png_structp png, png_infop info,
	   const lb_raster *r, int level)
{
	static const int types[5] = { 0, PNG_COLOR_TYPE_GRAY,
		PNG_COLOR_TYPE_GRAY_ALPHA, PNG_COLOR_TYPE_RGB,
		PNG_COLOR_TYPE_RGB_ALPHA };

	if (setjmp(png_jmpbuf(png)))
		return -1;
	png_set_write_fn(png, c, write_mem, flush_mem);
	png_set_IHDR(png, info, (png_uint_32)r->w, (png_uint_32)r->h,
		     r->depth, types[r->channels], PNG_INTERLACE_NONE,
		     PNG_COMPRESSION_TYPE_BASE, PNG_FILTER_TYPE_BASE);
	set_compression(png, level, r->depth);
	png_write_info(png, info);
	/* PNG stores 16-bit samples big-endian; ours are in host order. */
	if (r->depth == 16 && host_is_little_endian())
		png_set_swap(png);
	for (int y = 0; y < r->h; y++)
		png_write_row(png, r->data + (size_t)y * r->stride);
	png_write_end(png, NULL);
	return 0;
}

int
lb_png_encode(const lb_raster *r, int level, unsigned char **out,
	      size_t *outlen, lb_error *err)
{
	struct lb_png_ctx c = { .err = err, .what = "PNG encode failed" };
	size_t rowbytes, raw;
	png_structp png;
	png_infop info;
	int rc;

	if (r == NULL || r->data == NULL || r->w < 1 || r->h < 1 ||
	    r->w > LB_IMAGE_MAX_SIDE || r->h > LB_IMAGE_MAX_SIDE ||
	    r->channels < 1 || r->channels > 4 ||
	    (r->depth != 8 && r->depth != 16))
		return lb_error_set(err, LB_EINVAL, NULL,
				    "cannot encode raster %dx%d, %d channels, %d bits: expected 1..%d per side, 1..4 channels, 8 or 16 bits",
				    r ? r->w : 0, r ? r->h : 0,
				    r ? r->channels : 0, r ? r->depth : 0,
				    LB_IMAGE_MAX_SIDE);
	rowbytes = (size_t)r->w * (size_t)r->channels * (size_t)(r->depth / 8);
	if (r->stride < rowbytes)
		return lb_error_set(err, LB_EINVAL, NULL,
				    "cannot encode raster: stride %zu is under the %zu bytes of a row",
				    r->stride, rowbytes);
	if (level < 0 || level > 9)
		return lb_error_set(err, LB_EINVAL, NULL,
				    "PNG compression level %d is outside 0..9", level);
	/* Stored deflate never grows data by more than ~0.1% plus the filter
	 * byte per row and chunk framing; 1/64 is ample. */
	if (lb_size_mul(rowbytes + 1, (size_t)r->h, 1, LB_IMAGE_MAX_BYTES,
			&raw, err) < 0)
		return -1;
	c.outmax = raw + raw / 64 + 65536;

	png = png_create_write_struct(PNG_LIBPNG_VER_STRING, &c, lb_png_on_error,
				      lb_png_on_warning);
	if (png == NULL)
		return lb_error_nomem(err, "PNG writer");
	info = png_create_info_struct(png);
	if (info == NULL) {
		png_destroy_write_struct(&png, NULL);
		return lb_error_nomem(err, "PNG writer");
	}
	rc = encode_run(&c, png, info, r, level);
	png_destroy_write_struct(&png, &info);
	if (rc < 0) {
		free(c.out);
		return -1;
	}
	if (c.outcap > c.outlen + c.outlen / 4) {
		unsigned char *p = realloc(c.out, c.outlen);

		if (p != NULL)
			c.out = p;
	}
	*out = c.out;
	*outlen = c.outlen;
	return 0;
}

/* ---- the file ---- */

int
lb_png_write_file(const char *path, const lb_raster *r, int level,
		  lb_error *err)
{
	unsigned char *buf = NULL;
	size_t len = 0;
	int rc;

	if (lb_png_encode(r, level, &buf, &len, err) < 0) {
		lb_error_name_file(err, path, LB_PATH_BARE);
		return -1;
	}
	rc = lb_file_write_atomic(path, buf, len, err);
	free(buf);
	return rc;
}
