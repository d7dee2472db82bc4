/* PNG decode/encode and PNG files: exact round trips, every PNG form the
 * decoder expands, every refusal with its message (file.c's own tests are
 * in test_file.c). The PNGs are made here with libpng (crafted chunks via
 * png_write_chunk, which computes the CRCs). */
#include "testutil.h"

#include <dirent.h>
#include <errno.h>
#include <pthread.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include <png.h>

#include "io/file.h"
#include "io/png.h"

/* ---- making PNGs with libpng ---- */

typedef struct membuf {
	unsigned char *p;
	size_t len, cap;
} membuf;

static void
mb_write_raw(membuf *b, const void *d, size_t n)
{
	if (b->len + n > b->cap) {
		while (b->len + n > b->cap)
			b->cap = b->cap ? 2 * b->cap : 4096;
		b->p = realloc(b->p, b->cap);
		assert_non_null(b->p);
	}
	memcpy(b->p + b->len, d, n);
	b->len += n;
}

static void
mb_write(png_structp png, png_bytep d, size_t n)
{
	mb_write_raw(png_get_io_ptr(png), d, n);
}

static void
mb_flush(png_structp png)
{
	(void)png;
}

/* What a test PNG holds; `rows` are packed exactly as PNG stores them
 * (big-endian 16-bit, low depths packed MSB first). */
typedef struct pngspec {
	int w, h, depth, ct, interlace;
	const unsigned char *rows;
	size_t rowbytes;
	const png_color *pal;
	int npal;
	const unsigned char *trans;	/* palette alpha */
	int ntrans;
	const png_color_16 *trans_color;	/* gray / RGB tRNS */
	int colour_chunks;	/* add gAMA 1/2.2, sRGB, cHRM */
} pngspec;

static membuf
make_png(const pngspec *s)
{
	membuf b = { 0 };
	png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING,
						  NULL, NULL, NULL);
	png_infop info = png_create_info_struct(png);
	png_bytep *rows = malloc((size_t)s->h * sizeof *rows);

	assert_non_null(png);
	assert_non_null(info);
	assert_non_null(rows);
	if (setjmp(png_jmpbuf(png)))
		fail_msg("libpng failed to write the test PNG");
	png_set_write_fn(png, &b, mb_write, mb_flush);
	png_set_IHDR(png, info, (png_uint_32)s->w, (png_uint_32)s->h,
		     s->depth, s->ct, s->interlace, PNG_COMPRESSION_TYPE_BASE,
		     PNG_FILTER_TYPE_BASE);
	if (s->pal != NULL)
		png_set_PLTE(png, info, s->pal, s->npal);
	if (s->trans != NULL || s->trans_color != NULL)
		png_set_tRNS(png, info, s->trans, s->ntrans, s->trans_color);
	if (s->colour_chunks) {
		png_set_gAMA(png, info, 1.0 / 2.2);
		png_set_sRGB(png, info, PNG_sRGB_INTENT_PERCEPTUAL);
		png_set_cHRM(png, info, 0.3127, 0.329, 0.64, 0.33, 0.3, 0.6,
			     0.15, 0.06);
	}
	png_write_info(png, info);
	if (s->interlace)
		png_set_interlace_handling(png);
	for (int y = 0; y < s->h; y++)
		rows[y] = (png_bytep)(uintptr_t)(s->rows + (size_t)y * s->rowbytes);
	png_write_image(png, rows);
	png_write_end(png, NULL);
	png_destroy_write_struct(&png, &info);
	free(rows);
	return b;
}

/* A PNG from raw chunks: the signature, an IHDR with the given fields and,
 * when idat != NULL, one IDAT holding those bytes, then IEND. */
static membuf
craft_png(uint32_t w, uint32_t h, int depth, int ct, int interlace,
	  const unsigned char *idat, size_t idat_len)
{
	membuf b = { 0 };
	png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING,
						  NULL, NULL, NULL);
	unsigned char ihdr[13] = {
		(unsigned char)(w >> 24), (unsigned char)(w >> 16),
		(unsigned char)(w >> 8), (unsigned char)w,
		(unsigned char)(h >> 24), (unsigned char)(h >> 16),
		(unsigned char)(h >> 8), (unsigned char)h,
		(unsigned char)depth, (unsigned char)ct, 0, 0,
		(unsigned char)interlace
	};

	assert_non_null(png);
	if (setjmp(png_jmpbuf(png)))
		fail_msg("libpng failed to write crafted chunks");
	png_set_write_fn(png, &b, mb_write, mb_flush);
	png_write_sig(png);
	png_write_chunk(png, (png_const_bytep)"IHDR", ihdr, sizeof ihdr);
	if (idat != NULL) {
		png_write_chunk(png, (png_const_bytep)"IDAT", idat, idat_len);
		png_write_chunk(png, (png_const_bytep)"IEND", NULL, 0);
	}
	png_destroy_write_struct(&png, NULL);
	return b;
}

/* A plain valid 8-bit RGB PNG of w x h with a deterministic pattern (noisy
 * enough that its IDAT data is long); *pixels, if asked, gets the samples. */
static membuf
rgb_png(int w, int h, unsigned char **pixels)
{
	size_t rb = (size_t)w * 3;
	unsigned char *px = malloc(rb * h);
	pngspec s = { .w = w, .h = h, .depth = 8, .ct = PNG_COLOR_TYPE_RGB,
		      .rowbytes = rb };
	uint32_t seed = 99;
	membuf b;

	assert_non_null(px);
	for (size_t i = 0; i < rb * h; i++) {
		seed = seed * 1664525u + 1013904223u;
		px[i] = (unsigned char)(i % 3 == 0 ? i * 7 : seed >> 24);
	}
	s.rows = px;
	b = make_png(&s);
	if (pixels != NULL)
		*pixels = px;
	else
		free(px);
	return b;
}

/* Offset of the first chunk of `type` in a PNG, or -1. */
static long
chunk_offset(const membuf *b, const char *type)
{
	size_t off = 8;

	while (off + 8 <= b->len) {
		uint32_t n = (uint32_t)b->p[off] << 24 | (uint32_t)b->p[off + 1] << 16 |
			     (uint32_t)b->p[off + 2] << 8 | b->p[off + 3];

		if (memcmp(b->p + off + 4, type, 4) == 0)
			return (long)off;
		off += 12 + (size_t)n;
	}
	return -1;
}

/* Decoding must fail with `code` and a message holding every `want`. */
static void
expect_refusal(const void *buf, size_t len, uint64_t max, lb_errcode code,
	       const char *want1, const char *want2)
{
	lb_error err;
	lb_image *img;

	lb_error_clear(&err);
	img = lb_png_decode(buf, len, max, NULL, &err);
	if (img != NULL)
		fail_msg("decode accepted data that should be refused (%s)", want1);
	if (err.code != code || strstr(err.msg, want1) == NULL ||
	    (want2 != NULL && strstr(err.msg, want2) == NULL))
		fail_msg("got code %s \"%s\", wanted %s with \"%s\" / \"%s\"",
			 lb_errcode_name(err.code), err.msg,
			 lb_errcode_name(code), want1, want2 ? want2 : "");
	/* the upload check refuses the same data with the same words */
	lb_error_clear(&err);
	if (lb_png_verify(buf, len, max, NULL, &err) == 0)
		fail_msg("verify accepted data that should be refused (%s)", want1);
	if (err.code != code || strstr(err.msg, want1) == NULL ||
	    (want2 != NULL && strstr(err.msg, want2) == NULL))
		fail_msg("verify: got code %s \"%s\", wanted %s with \"%s\"",
			 lb_errcode_name(err.code), err.msg,
			 lb_errcode_name(code), want1);
}

/* ---- round trips ---- */

static void
fill_raster(lb_raster *r, unsigned seed)
{
	uint32_t s = seed * 2654435761u + 7u;
	size_t n = (size_t)r->w * r->channels;

	for (int y = 0; y < r->h; y++) {
		unsigned char *row = r->data + (size_t)y * r->stride;

		for (size_t i = 0; i < n; i++) {
			s = s * 1664525u + 1013904223u;
			if (r->depth == 8)
				row[i] = i == 0 ? 0 : i == 1 ? 255 : (uint8_t)(s >> 24);
			else
				((uint16_t *)(void *)row)[i] = i == 0 ? 0 :
					i == 1 ? 65535 : (uint16_t)(s >> 16);
		}
	}
}

static void
check_decoded(const lb_raster *r, const lb_image *img)
{
	size_t n = (size_t)r->w * r->channels;

	assert_int_equal(img->w, r->w);
	assert_int_equal(img->h, r->h);
	assert_int_equal(img->c, r->channels);
	for (int y = 0; y < r->h; y++) {
		const unsigned char *row = r->data + (size_t)y * r->stride;

		for (size_t i = 0; i < n; i++) {
			float want = r->depth == 8 ? (float)row[i] / 255.0f :
				(float)((const uint16_t *)(const void *)row)[i] / 65535.0f;

			if (img->px[(size_t)y * n + i] != want)
				fail_msg("sample %zu of row %d: got %.9g, want %.9g",
					 i, y, img->px[(size_t)y * n + i], want);
		}
	}
}

static void
test_round_trip_all_formats(void **state)
{
	static const int want_ct[5] = { 0, PNG_COLOR_TYPE_GRAY,
		PNG_COLOR_TYPE_GRAY_ALPHA, PNG_COLOR_TYPE_RGB,
		PNG_COLOR_TYPE_RGB_ALPHA };
	static const int levels[4] = { 0, 1, 6, 9 };

	(void)state;
	for (int depth = 8; depth <= 16; depth += 8)
		for (int c = 1; c <= 4; c++)
			for (int li = 0; li < 4; li++) {
				lb_raster *r = lb_raster_new(37, 23, c, depth, NULL);
				unsigned char *png = NULL;
				size_t len = 0;
				lb_png_info info;
				lb_error err;
				lb_image *img;

				assert_non_null(r);
				fill_raster(r, (unsigned)(c * 10 + depth + li));
				assert_int_equal(lb_png_encode(r, levels[li], &png,
							       &len, &err), 0);
				assert_true(len > 33);
				assert_int_equal(png_sig_cmp(png, 0, 8), 0);
				img = lb_png_decode(png, len, 0, &info, &err);
				if (img == NULL)
					fail_msg("decode: %s", err.msg);
				check_decoded(r, img);
				assert_int_equal(info.w, 37);
				assert_int_equal(info.h, 23);
				assert_int_equal(info.channels, c);
				assert_int_equal(info.bit_depth, depth);
				assert_int_equal(info.color_type, want_ct[c]);
				assert_int_equal(info.interlaced, 0);
				assert_int_equal(lb_png_verify(png, len, 0, &info, &err), 0);
				assert_int_equal(info.channels, c);
				lb_image_free(img);
				free(png);
				lb_raster_free(r);
			}
}

/* Rows with padding past the samples: the padding must not leak in. */
static void
test_encode_honours_stride(void **state)
{
	lb_raster *tight = lb_raster_new(13, 9, 3, 16, NULL);
	lb_raster wide = { 13, 9, 3, 16, 13 * 6 + 10, NULL };
	unsigned char *a = NULL, *b = NULL;
	size_t alen = 0, blen = 0;
	lb_error err;

	(void)state;
	assert_non_null(tight);
	fill_raster(tight, 5);
	wide.data = malloc(wide.stride * wide.h);
	assert_non_null(wide.data);
	memset(wide.data, 0xa5, wide.stride * wide.h);
	for (int y = 0; y < 9; y++)
		memcpy(wide.data + y * wide.stride, tight->data + y * tight->stride,
		       tight->stride);
	assert_int_equal(lb_png_encode(tight, 1, &a, &alen, &err), 0);
	assert_int_equal(lb_png_encode(&wide, 1, &b, &blen, &err), 0);
	assert_int_equal(alen, blen);
	assert_memory_equal(a, b, alen);
	free(a);
	free(b);
	free(wide.data);
	lb_raster_free(tight);
}

static void
test_encode_refusals(void **state)
{
	lb_raster *r = lb_raster_new(4, 4, 4, 8, NULL);
	unsigned char *out = (unsigned char *)"untouched";
	size_t len = 0;
	lb_error err;

	(void)state;
	assert_non_null(r);
	assert_int_equal(lb_png_encode(r, 10, &out, &len, &err), -1);
	assert_int_equal(err.code, LB_EINVAL);
	assert_non_null(strstr(err.msg, "level 10"));
	assert_int_equal(lb_png_encode(r, -1, &out, &len, &err), -1);
	r->channels = 5;
	assert_int_equal(lb_png_encode(r, 1, &out, &len, &err), -1);
	assert_non_null(strstr(err.msg, "5 channels"));
	r->channels = 4;
	r->depth = 12;
	assert_int_equal(lb_png_encode(r, 1, &out, &len, &err), -1);
	assert_non_null(strstr(err.msg, "12 bits"));
	r->depth = 8;
	r->stride = 15;
	assert_int_equal(lb_png_encode(r, 1, &out, &len, &err), -1);
	assert_non_null(strstr(err.msg, "stride 15"));
	assert_string_equal((const char *)out, "untouched");
	lb_raster_free(r);
}

/* ---- forms the decoder expands ---- */

static void
test_palette_with_trns(void **state)
{
	static const png_color pal[5] = {
		{ 255, 0, 0 }, { 0, 255, 0 }, { 0, 0, 255 }, { 10, 20, 30 },
		{ 200, 100, 50 }
	};
	static const unsigned char trans[2] = { 0, 128 };
	/* 7 x 3 at 4 bits: indices i % 5, two per byte, MSB first. */
	unsigned char rows[3 * 4] = { 0 };
	pngspec s = { .w = 7, .h = 3, .depth = 4, .ct = PNG_COLOR_TYPE_PALETTE,
		      .rows = rows, .rowbytes = 4, .pal = pal, .npal = 5,
		      .trans = trans, .ntrans = 2 };
	lb_png_info info;
	lb_error err;
	membuf b;
	lb_image *img;

	(void)state;
	for (int y = 0; y < 3; y++)
		for (int x = 0; x < 7; x++) {
			int idx = (y * 7 + x) % 5;

			rows[y * 4 + x / 2] |= (unsigned char)(idx << (x % 2 ? 0 : 4));
		}
	b = make_png(&s);
	img = lb_png_decode(b.p, b.len, 0, &info, &err);
	if (img == NULL)
		fail_msg("%s", err.msg);
	assert_int_equal(img->c, 4);
	assert_int_equal(info.channels, 4);
	assert_int_equal(info.bit_depth, 4);
	assert_int_equal(info.color_type, PNG_COLOR_TYPE_PALETTE);
	for (int y = 0; y < 3; y++)
		for (int x = 0; x < 7; x++) {
			int idx = (y * 7 + x) % 5;
			const float *p = img->px + (size_t)(y * 7 + x) * 4;
			float a = idx < 2 ? trans[idx] / 255.0f : 1.0f;

			assert_true(p[0] == pal[idx].red / 255.0f);
			assert_true(p[1] == pal[idx].green / 255.0f);
			assert_true(p[2] == pal[idx].blue / 255.0f);
			assert_true(p[3] == a);
		}
	lb_image_free(img);
	free(b.p);

	/* Without tRNS a palette decodes to RGB. */
	s.trans = NULL;
	s.ntrans = 0;
	b = make_png(&s);
	img = lb_png_decode(b.p, b.len, 0, &info, &err);
	assert_non_null(img);
	assert_int_equal(img->c, 3);
	assert_true(img->px[3 * 3 + 0] == 10 / 255.0f);	/* pixel 3: index 3 */
	lb_image_free(img);
	free(b.p);
}

static void
test_low_depth_gray(void **state)
{
	/* 1 bit: 11 x 2, alternate bits; 2 bit: 5 x 1, values 0..3, 1. */
	unsigned char one[2 * 2] = { 0xaa, 0xa0, 0x55, 0x40 };
	unsigned char two[2] = { 0x1b, 0x40 };	/* 00 01 10 11 | 01 */
	pngspec s1 = { .w = 11, .h = 2, .depth = 1, .ct = PNG_COLOR_TYPE_GRAY,
		       .rows = one, .rowbytes = 2 };
	pngspec s2 = { .w = 5, .h = 1, .depth = 2, .ct = PNG_COLOR_TYPE_GRAY,
		       .rows = two, .rowbytes = 2 };
	lb_png_info info;
	lb_error err;
	membuf b = make_png(&s1);
	lb_image *img = lb_png_decode(b.p, b.len, 0, &info, &err);

	(void)state;
	if (img == NULL)
		fail_msg("%s", err.msg);
	assert_int_equal(img->c, 1);
	assert_int_equal(info.bit_depth, 1);
	for (int y = 0; y < 2; y++)
		for (int x = 0; x < 11; x++)
			assert_true(img->px[y * 11 + x] ==
				    (float)((x + y + 1) % 2));
	lb_image_free(img);
	free(b.p);

	b = make_png(&s2);
	img = lb_png_decode(b.p, b.len, 0, NULL, &err);
	assert_non_null(img);
	assert_true(img->px[0] == 0.0f);
	assert_true(img->px[1] == 1.0f / 3.0f);
	assert_true(img->px[2] == 2.0f / 3.0f);
	assert_true(img->px[3] == 1.0f);
	assert_true(img->px[4] == 1.0f / 3.0f);
	lb_image_free(img);
	free(b.p);
}

/* A gray tRNS colour becomes an alpha channel: 0 where the value matches. */
static void
test_gray_trns_becomes_alpha(void **state)
{
	unsigned char rows[4] = { 0, 7, 200, 0 };
	png_color_16 tc = { .gray = 0 };
	pngspec s = { .w = 4, .h = 1, .depth = 8, .ct = PNG_COLOR_TYPE_GRAY,
		      .rows = rows, .rowbytes = 4, .trans_color = &tc };
	lb_png_info info;
	lb_error err;
	membuf b = make_png(&s);
	lb_image *img = lb_png_decode(b.p, b.len, 0, &info, &err);

	(void)state;
	assert_non_null(img);
	assert_int_equal(img->c, 2);
	assert_int_equal(info.channels, 2);
	assert_true(img->px[1] == 0.0f && img->px[3] == 1.0f &&
		    img->px[5] == 1.0f && img->px[7] == 0.0f);
	assert_true(img->px[2] == 7 / 255.0f && img->px[4] == 200 / 255.0f);
	lb_image_free(img);
	free(b.p);
}

static void
test_interlaced(void **state)
{
	(void)state;
	for (int depth = 8; depth <= 16; depth += 8) {
		int w = 33, h = 17, c = depth == 8 ? 3 : 4;
		size_t rb = (size_t)w * c * (depth / 8);
		unsigned char *px = malloc(rb * h);
		pngspec s = { .w = w, .h = h, .depth = depth,
			      .ct = c == 3 ? PNG_COLOR_TYPE_RGB :
				    PNG_COLOR_TYPE_RGB_ALPHA,
			      .interlace = PNG_INTERLACE_ADAM7, .rowbytes = rb };
		lb_png_info info;
		lb_error err;
		membuf b;
		lb_image *img;

		assert_non_null(px);
		for (size_t i = 0; i < rb * h; i++)
			px[i] = (unsigned char)(i * 31 + (i >> 5));
		s.rows = px;
		b = make_png(&s);
		img = lb_png_decode(b.p, b.len, 0, &info, &err);
		if (img == NULL)
			fail_msg("%s", err.msg);
		assert_int_equal(info.interlaced, 1);
		assert_int_equal(img->c, c);
		for (size_t i = 0; i < (size_t)w * h * c; i++) {
			float want = depth == 8 ? px[i] / 255.0f :
				(float)(px[2 * i] << 8 | px[2 * i + 1]) / 65535.0f;

			if (img->px[i] != want)
				fail_msg("interlaced %d-bit sample %zu: %.9g != %.9g",
					 depth, i, img->px[i], want);
		}
		lb_image_free(img);
		free(b.p);
		free(px);
	}
}

/* A normal map decoded straight into its guide is lb_guide_from_image of
 * the decoded image, bit for bit (RGB and RGBA, 8 and 16 bit, interlaced,
 * flipped y), and a gray map is refused naming its channel count */
static void
test_decode_guide(void **state)
{
	(void)state;
	for (int v = 0; v < 8; v++) {
		int depth = v & 1 ? 16 : 8, c = v & 2 ? 4 : 3, w = 37, h = 23;
		size_t rb = (size_t)w * c * (depth / 8);
		unsigned char *px = malloc(rb * h);
		pngspec s = { .w = w, .h = h, .depth = depth,
			      .ct = c == 3 ? PNG_COLOR_TYPE_RGB :
				    PNG_COLOR_TYPE_RGB_ALPHA,
			      .interlace = v & 4 ? PNG_INTERLACE_ADAM7 :
				      PNG_INTERLACE_NONE,
			      .rowbytes = rb };
		lb_error err;
		membuf b;
		lb_image *img;
		lb_guide *want, *got;
		lb_guide_conv cv = { 0 };

		assert_non_null(px);
		for (size_t i = 0; i < rb * h; i++)
			px[i] = (unsigned char)(i * 37 + (i >> 4));
		/* some background: black RGB pixels, transparent RGBA ones */
		memset(px + rb * 3, 0, rb);
		s.rows = px;
		b = make_png(&s);
		img = lb_png_decode(b.p, b.len, 0, NULL, &err);
		assert_non_null(img);
		want = lb_guide_from_image(img, v & 1, &err);
		cv.flip_y = v & 1;
		got = lb_png_decode_guide(b.p, b.len, 0, &cv, NULL, &err);
		if (got == NULL)
			fail_msg("%s", err.msg);
		assert_true(want->nfg < (uint32_t)(w * h));
		assert_int_equal(got->nfg, want->nfg);
		assert_int_equal(got->has_alpha, c == 4);
		assert_memory_equal(got->fg, want->fg, sizeof(uint32_t) * want->nfg);
		assert_memory_equal(got->n, want->n, sizeof(float) * 3 * (size_t)w * h);
		assert_memory_equal(got->alpha, want->alpha, sizeof(float) * (size_t)w * h);
		lb_guide_free(want);
		lb_guide_free(got);
		lb_image_free(img);
		free(b.p);
		free(px);
	}
	{
		unsigned char px[4 * 4 * 2];
		pngspec s = { .w = 4, .h = 4, .depth = 8,
			      .ct = PNG_COLOR_TYPE_GRAY_ALPHA, .rowbytes = 8,
			      .rows = px };
		lb_error err;
		membuf b;

		memset(px, 200, sizeof px);
		b = make_png(&s);
		assert_null(lb_png_decode_guide(b.p, b.len, 0, NULL, NULL, &err));
		assert_int_equal(err.code, LB_EFORMAT);
		assert_non_null(strstr(err.msg, "RGB or RGBA samples, this image has 2 channels"));
		/* cut short: refused like lb_png_decode, nothing kept */
		assert_null(lb_png_decode_guide(b.p, b.len / 2, 0, NULL, NULL, &err));
		free(b.p);
	}
}

/* Normal maps are data: gAMA, sRGB and cHRM must not change a value. */
static void
test_colour_chunks_ignored(void **state)
{
	unsigned char px[6 * 2 * 3];
	pngspec s = { .w = 6, .h = 2, .depth = 8, .ct = PNG_COLOR_TYPE_RGB,
		      .rows = px, .rowbytes = 18, .colour_chunks = 1 };
	lb_error err;
	membuf b;
	lb_image *img;

	(void)state;
	for (size_t i = 0; i < sizeof px; i++)
		px[i] = (unsigned char)(i * 14 + 3);
	b = make_png(&s);
	assert_true(chunk_offset(&b, "gAMA") > 0);
	assert_true(chunk_offset(&b, "sRGB") > 0);
	img = lb_png_decode(b.p, b.len, 0, NULL, &err);
	assert_non_null(img);
	for (size_t i = 0; i < sizeof px; i++)
		assert_true(img->px[i] == px[i] / 255.0f);
	lb_image_free(img);
	free(b.p);
}

/* ---- the header alone ---- */

static void
test_probe_reads_only_the_header(void **state)
{
	membuf b = rgb_png(40, 30, NULL);
	lb_png_info info;
	lb_error err;

	(void)state;
	/* The first 33 bytes are all there is to read. */
	assert_int_equal(lb_png_probe(b.p, 33, 0, &info, &err), 0);
	assert_int_equal(info.w, 40);
	assert_int_equal(info.h, 30);
	assert_int_equal(info.channels, 3);
	assert_int_equal(info.bit_depth, 8);
	assert_int_equal(info.color_type, PNG_COLOR_TYPE_RGB);
	assert_int_equal(info.interlaced, 0);
	expect_refusal(b.p, 33, 0, LB_EFORMAT, "truncated PNG data", NULL);

	assert_int_equal(lb_png_probe(b.p, 32, 0, &info, &err), -1);
	assert_non_null(strstr(err.msg, "truncated PNG data"));

	/* A bad IHDR CRC is found by probing too (libpng checks it). */
	b.p[29] ^= 0x01;
	assert_int_equal(lb_png_probe(b.p, b.len, 0, &info, &err), -1);
	assert_int_equal(err.code, LB_EFORMAT);
	assert_non_null(strstr(err.msg, "CRC"));
	free(b.p);
}

/* ---- refusals ---- */

static void
test_refuse_empty_and_signature(void **state)
{
	membuf b = rgb_png(8, 8, NULL);

	(void)state;
	expect_refusal(NULL, 0, 0, LB_EFORMAT, "empty", NULL);
	expect_refusal("", 0, 0, LB_EFORMAT, "empty", NULL);
	expect_refusal("GIF89a\0\0\0\0\0\0", 12, 0, LB_EFORMAT,
		       "not a PNG file (bad signature)", NULL);
	expect_refusal("x", 1, 0, LB_EFORMAT, "bad signature", NULL);
	/* A PNG that went through a text-mode transfer (CRLF -> LF). */
	memmove(b.p + 4, b.p + 5, b.len - 5);
	expect_refusal(b.p, b.len - 1, 0, LB_EFORMAT, "bad signature", NULL);
	free(b.p);
}

static void
test_refuse_truncated(void **state)
{
	membuf b = rgb_png(64, 64, NULL);
	long idat = chunk_offset(&b, "IDAT");
	long iend = chunk_offset(&b, "IEND");
	size_t cuts[] = { 4, 8, 20, 32, (size_t)idat + 4, (size_t)idat + 20,
			  (size_t)idat + (size_t)(iend - idat) / 2,
			  (size_t)iend - 2, (size_t)iend, b.len - 1 };

	(void)state;
	assert_true(idat >= 33 && iend > idat + 100);
	for (size_t i = 0; i < sizeof cuts / sizeof cuts[0]; i++)
		expect_refusal(b.p, cuts[i], 0, LB_EFORMAT,
			       "truncated PNG data", NULL);
	free(b.p);
}

static void
test_refuse_corrupt(void **state)
{
	membuf b = rgb_png(64, 64, NULL);
	long idat = chunk_offset(&b, "IDAT");
	static const unsigned char junk[16] = {
		0x78, 0x9c, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff,
		0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff
	};
	static const unsigned char badhdr[8] = { 0x12, 0x34, 1, 2, 3, 4, 5, 6 };
	membuf z;

	(void)state;
	uint32_t n;

	/* A wrong IDAT CRC. */
	n = (uint32_t)b.p[idat] << 24 | (uint32_t)b.p[idat + 1] << 16 |
	    (uint32_t)b.p[idat + 2] << 8 | b.p[idat + 3];
	b.p[idat + 8 + n] ^= 0x10;
	expect_refusal(b.p, b.len, 0, LB_EFORMAT, "corrupt PNG data",
		       "IDAT: CRC error");
	b.p[idat + 8 + n] ^= 0x10;
	/* A flipped bit in the data: zlib or the CRC, whichever sees it first. */
	b.p[idat + 8 + 40] ^= 0x10;
	expect_refusal(b.p, b.len, 0, LB_EFORMAT, "corrupt PNG data", "IDAT");
	free(b.p);

	/* Correct CRCs around bad deflate data / a bad zlib header. */
	z = craft_png(4, 4, 8, PNG_COLOR_TYPE_RGB, 0, junk, sizeof junk);
	expect_refusal(z.p, z.len, 0, LB_EFORMAT, "corrupt PNG data", "IDAT");
	free(z.p);
	z = craft_png(4, 4, 8, PNG_COLOR_TYPE_RGB, 0, badhdr, sizeof badhdr);
	expect_refusal(z.p, z.len, 0, LB_EFORMAT, "corrupt PNG data", "IDAT");
	free(z.p);

	/* An IHDR that is not the first chunk / has the wrong length. */
	z = rgb_png(4, 4, NULL);
	memcpy(z.p + 12, "IHDX", 4);
	expect_refusal(z.p, z.len, 0, LB_EFORMAT, "first chunk is not", "IHDR");
	free(z.p);
}

static void
test_refuse_zero_dimensions(void **state)
{
	static const unsigned char idat[1] = { 0 };
	membuf w0 = craft_png(0, 16, 8, PNG_COLOR_TYPE_RGB, 0, idat, 1);
	membuf h0 = craft_png(16, 0, 8, PNG_COLOR_TYPE_RGB, 0, idat, 1);
	lb_error err;

	(void)state;
	expect_refusal(w0.p, w0.len, 0, LB_EFORMAT, "width is 0", "0x16");
	expect_refusal(h0.p, h0.len, 0, LB_EFORMAT, "height is 0", "16x0");
	assert_int_equal(lb_png_probe(w0.p, w0.len, 0, NULL, &err), -1);
	assert_non_null(strstr(err.msg, "width is 0"));
	free(w0.p);
	free(h0.p);
}

static double
now_s(void)
{
	struct timespec t;

	clock_gettime(CLOCK_MONOTONIC, &t);
	return (double)t.tv_sec + t.tv_nsec * 1e-9;
}

static void
test_refuse_over_pixel_limit(void **state)
{
	/* A header only: anything but a refusal from the header would report
	 * truncation, not the limit; and it must not take time. */
	membuf huge = craft_png(100000, 100000, 8, PNG_COLOR_TYPE_RGB_ALPHA, 0,
				NULL, 0);
	membuf big = craft_png(20000, 20000, 16, PNG_COLOR_TYPE_RGB, 0, NULL, 0);
	membuf wide = craft_png(70000, 1, 8, PNG_COLOR_TYPE_GRAY, 0, NULL, 0);
	membuf ok = rgb_png(64, 64, NULL);
	lb_png_info info;
	lb_error err;
	lb_image *img;
	double t0 = now_s();

	(void)state;
	assert_int_equal(huge.len, 33);
	expect_refusal(huge.p, huge.len, 0, LB_ELIMIT,
		       "PNG is 100000x100000 = 10000000000 pixels",
		       "over the limit of 16777216");
	assert_true(now_s() - t0 < 0.1);
	expect_refusal(big.p, big.len, 0, LB_ELIMIT,
		       "PNG is 20000x20000 = 400000000 pixels, over the limit of 16777216",
		       NULL);
	assert_int_equal(lb_png_probe(big.p, big.len, 0, &info, &err), -1);
	assert_int_equal(err.code, LB_ELIMIT);
	/* Under the pixel limit but wider than any litblit image. */
	expect_refusal(wide.p, wide.len, 0, LB_ELIMIT, "70000x1",
		       "largest side of 65535");

	/* A caller's own limit, exactly at and just under the image. */
	expect_refusal(ok.p, ok.len, 4095, LB_ELIMIT,
		       "64x64 = 4096 pixels, over the limit of 4095", NULL);
	img = lb_png_decode(ok.p, ok.len, 4096, NULL, &err);
	assert_non_null(img);
	lb_image_free(img);
	free(huge.p);
	free(big.p);
	free(wide.p);
	free(ok.p);
}

static void
test_refuse_unsupported(void **state)
{
	static const struct { int depth, ct, il; const char *want; } cases[] = {
		{ 3, PNG_COLOR_TYPE_GRAY, 0, "bit depth 3 with colour type 0 (gray)" },
		{ 4, PNG_COLOR_TYPE_RGB, 0, "bit depth 4 with colour type 2 (RGB)" },
		{ 16, PNG_COLOR_TYPE_PALETTE, 0, "colour type 3 (palette)" },
		{ 8, 5, 0, "colour type 5" },
		{ 8, PNG_COLOR_TYPE_RGB, 2, "interlace 2" },
	};
	static const unsigned char idat[1] = { 0 };

	(void)state;
	for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
		membuf b = craft_png(8, 8, cases[i].depth, cases[i].ct,
				     cases[i].il, idat, 1);

		expect_refusal(b.p, b.len, 0, LB_EFORMAT, "unsupported PNG",
			       cases[i].want);
		free(b.p);
	}
}

/* Ancillary chunks other than tRNS are skipped, not buffered: a 9 MiB
 * text chunk (over the chunk malloc limit) does not stop the decode. */
static void
test_large_ancillary_chunk_skipped(void **state)
{
	unsigned char *pixels;
	membuf b = rgb_png(8, 8, &pixels);
	size_t n = (size_t)9 << 20;
	unsigned char *big = calloc(1, n);
	png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING,
						  NULL, NULL, NULL);
	membuf c = { 0 };
	lb_image *img;
	lb_error err;

	(void)state;
	assert_non_null(big);
	assert_non_null(png);
	if (setjmp(png_jmpbuf(png)))
		fail_msg("libpng failed to write crafted chunks");
	/* The 8x8 PNG's signature and IHDR, a 9 MiB tEXt, then the rest. */
	mb_write_raw(&c, b.p, 33);
	png_set_write_fn(png, &c, mb_write, mb_flush);
	png_write_chunk(png, (png_const_bytep)"tEXt", big, n);
	png_destroy_write_struct(&png, NULL);
	mb_write_raw(&c, b.p + 33, b.len - 33);
	img = lb_png_decode(c.p, c.len, 0, NULL, &err);
	if (img == NULL)
		fail_msg("%s", err.msg);
	assert_int_equal(img->w, 8);
	assert_true(img->px[3] == pixels[3] / 255.0f);
	lb_image_free(img);
	free(pixels);
	free(big);
	free(b.p);
	free(c.p);
}

/* ---- many threads, each with its own errors ---- */

typedef struct thread_arg {
	const membuf *good, *bad;
	int failures;
} thread_arg;

static void *
decode_loop(void *p)
{
	thread_arg *a = p;

	for (int i = 0; i < 100; i++) {
		lb_error err;
		lb_image *img = lb_png_decode(a->good->p, a->good->len, 0, NULL,
					      &err);

		if (img == NULL || img->px[6] != (float)(6 * 7) / 255.0f)
			a->failures++;
		lb_image_free(img);
		lb_error_clear(&err);
		if (lb_png_decode(a->bad->p, a->bad->len, 0, NULL, &err) != NULL ||
		    strstr(err.msg, "truncated PNG data") == NULL)
			a->failures++;
	}
	return NULL;
}

static void
test_threads(void **state)
{
	membuf good = rgb_png(32, 32, NULL);
	membuf bad = { good.p, good.len - 40, 0 };
	pthread_t t[4];
	thread_arg a[4];

	(void)state;
	for (int i = 0; i < 4; i++) {
		a[i] = (thread_arg){ &good, &bad, 0 };
		assert_int_equal(pthread_create(&t[i], NULL, decode_loop, &a[i]), 0);
	}
	for (int i = 0; i < 4; i++) {
		assert_int_equal(pthread_join(t[i], NULL), 0);
		assert_int_equal(a[i].failures, 0);
	}
	free(good.p);
}

/* ---- files ---- */

static char tmpdir[64];

static int
setup_dir(void **state)
{
	(void)state;
	return tu_tmpdir_new(tmpdir, sizeof tmpdir, "png");
}

static int
teardown_dir(void **state)
{
	DIR *d = opendir(tmpdir);
	struct dirent *e;
	char p[256];

	(void)state;
	if (d == NULL)
		return -1;
	while ((e = readdir(d)) != NULL) {
		if (strcmp(e->d_name, ".") == 0 || strcmp(e->d_name, "..") == 0)
			continue;
		if (snprintf(p, sizeof p, "%s/%s", tmpdir, e->d_name) < (int)sizeof p &&
		    unlink(p) < 0)
			rmdir(p);
	}
	closedir(d);
	return rmdir(tmpdir);
}

static void
test_png_files(void **state)
{
	char path[128], names[256];
	lb_raster *r = lb_raster_new(20, 10, 4, 16, NULL);
	lb_png_info info;
	lb_error err;
	lb_image *img;

	(void)state;
	assert_non_null(r);
	fill_raster(r, 99);
	tu_path_in(path, sizeof path, tmpdir, "frame_0000.png");
	assert_int_equal(lb_png_write_file(path, r, LB_PNG_DEFAULT_LEVEL, &err), 0);
	img = lb_png_read_file(path, 0, &info, &err);
	if (img == NULL)
		fail_msg("%s", err.msg);
	check_decoded(r, img);
	assert_int_equal(info.bit_depth, 16);
	lb_image_free(img);
	tu_list_dir(tmpdir, names, sizeof names);
	assert_string_equal(names, "frame_0000.png");

	/* Errors name the file. */
	assert_int_equal(lb_file_write_atomic(path, "not a png", 9, &err), 0);
	assert_null(lb_png_read_file(path, 0, NULL, &err));
	assert_int_equal(err.code, LB_EFORMAT);
	assert_non_null(strstr(err.msg, path));
	assert_non_null(strstr(err.msg, "bad signature"));
	r->depth = 7;
	assert_int_equal(lb_png_write_file(path, r, 1, &err), -1);
	assert_non_null(strstr(err.msg, path));
	r->depth = 16;
	assert_int_equal(unlink(path), 0);
	lb_raster_free(r);
}

/* The header of a PNG file (lb_png_file_info, which the daemon's
 * recovery and exports use): the size from the first bytes, and errors
 * that name the file and say what is wrong with it. */
static void
test_png_file_info(void **state)
{
	char path[128], want[256];
	lb_raster *r = lb_raster_new(23, 11, 3, 8, NULL);
	unsigned char *png = NULL;
	size_t len = 0;
	lb_png_info info;
	lb_error err;
	FILE *f;

	(void)state;
	assert_non_null(r);
	fill_raster(r, 5);
	assert_int_equal(lb_png_encode(r, 1, &png, &len, &err), 0);
	lb_raster_free(r);
	tu_path_in(path, sizeof path, tmpdir, "f.png");
	assert_int_equal(lb_file_write_atomic(path, png, len, &err), 0);
	memset(&info, 0, sizeof info);
	assert_int_equal(lb_png_file_info(path, 0, &info, &err), 0);
	assert_int_equal(info.w, 23);
	assert_int_equal(info.h, 11);
	assert_int_equal(info.channels, 3);
	assert_int_equal(info.bit_depth, 8);

	/* over max_pixels: LB_ELIMIT, the file named */
	assert_int_equal(lb_png_file_info(path, 200, &info, &err), -1);
	snprintf(want, sizeof want,
		 "%s: PNG is 23x11 = 253 pixels, over the limit of 200", path);
	assert_int_equal(err.code, LB_ELIMIT);
	assert_string_equal(err.msg, want);

	/* cut inside IHDR */
	f = fopen(path, "wb");
	assert_non_null(f);
	assert_int_equal(fwrite(png, 1, 20, f), 20);
	assert_int_equal(fclose(f), 0);
	assert_int_equal(lb_png_file_info(path, 0, &info, &err), -1);
	snprintf(want, sizeof want,
		 "%s: truncated PNG data: 20 bytes, the header alone needs 33",
		 path);
	assert_int_equal(err.code, LB_EFORMAT);
	assert_string_equal(err.msg, want);
	free(png);

	/* not a PNG, empty, missing, a folder */
	assert_int_equal(lb_file_write_atomic(path, "GIF89a, not PNG", 15, &err), 0);
	assert_int_equal(lb_png_file_info(path, 0, &info, &err), -1);
	snprintf(want, sizeof want, "%s: not a PNG file (bad signature)", path);
	assert_int_equal(err.code, LB_EFORMAT);
	assert_string_equal(err.msg, want);
	assert_int_equal(lb_file_write_atomic(path, NULL, 0, &err), 0);
	assert_int_equal(lb_png_file_info(path, 0, &info, &err), -1);
	snprintf(want, sizeof want, "%s: no PNG data (empty buffer)", path);
	assert_string_equal(err.msg, want);
	assert_int_equal(unlink(path), 0);
	assert_int_equal(lb_png_file_info(path, 0, &info, &err), -1);
	snprintf(want, sizeof want, "cannot open %s: No such file or directory",
		 path);
	assert_int_equal(err.code, LB_EIO);
	assert_string_equal(err.msg, want);
	assert_int_equal(lb_png_file_info(tmpdir, 0, &info, &err), -1);
	snprintf(want, sizeof want, "cannot read %s: it is a folder", tmpdir);
	assert_int_equal(err.code, LB_EIO);
	assert_string_equal(err.msg, want);
}

int
main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_round_trip_all_formats),
		cmocka_unit_test(test_encode_honours_stride),
		cmocka_unit_test(test_encode_refusals),
		cmocka_unit_test(test_palette_with_trns),
		cmocka_unit_test(test_low_depth_gray),
		cmocka_unit_test(test_gray_trns_becomes_alpha),
		cmocka_unit_test(test_interlaced),
		cmocka_unit_test(test_decode_guide),
		cmocka_unit_test(test_colour_chunks_ignored),
		cmocka_unit_test(test_probe_reads_only_the_header),
		cmocka_unit_test(test_refuse_empty_and_signature),
		cmocka_unit_test(test_refuse_truncated),
		cmocka_unit_test(test_refuse_corrupt),
		cmocka_unit_test(test_refuse_zero_dimensions),
		cmocka_unit_test(test_refuse_over_pixel_limit),
		cmocka_unit_test(test_refuse_unsupported),
		cmocka_unit_test(test_large_ancillary_chunk_skipped),
		cmocka_unit_test(test_threads),
		cmocka_unit_test_setup_teardown(test_png_files,
						setup_dir, teardown_dir),
		cmocka_unit_test_setup_teardown(test_png_file_info,
						setup_dir, teardown_dir),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
