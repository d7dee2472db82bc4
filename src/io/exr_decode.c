/* The pixels of an OpenEXR part, unit by unit (a block of scanlines or a
 * row of tiles) on one thread or several, each chunk checked from the
 * offset table before the library allocates for it, its wanted channels
 * unpacked straight into display rows (see lb_exr_rows). */
#include "io/exr_int.h"

#include <pthread.h>
#include <stdlib.h>
#include <string.h>

#include <libdeflate.h>
#ifdef __SSE2__
#include <emmintrin.h>
#endif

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

/* One decode's units among its threads. */
struct units {
	struct lb_exr_rows *r;
	exr_storage_t st;
	exr_compression_t comp;
	int32_t lines;		/* scanlines a unit (a row of tiles: th) */
	uint32_t tw, th;
	int n;			/* units */
	int dispw, rows;	/* display width; display rows a strip holds */
	pthread_mutex_t lock;
	int next;		/* the next unit to take */
	int failed;		/* the lowest unit that failed; n: none */
};

/* A thread's share: its pipeline, its strip, its messages and error. */
struct worker {
	struct units *u;
	int id;
	exr_decode_pipeline_t dec;
	int first;
	exr_result_t (*decompress)(exr_decode_pipeline_t *);	/* the library's */
	float *strip;		/* u->rows display rows of dispw x c floats */
	int x0;			/* the chunk's first column in the data window */
	int cy0;		/* and its first line (the data window's y) */
	int ys;			/* the display-window y of the strip's first row */
	int split;		/* the chunk's buffer is in ZIP's split order */
	struct libdeflate_decompressor *inflater;	/* ZIP, ZIPS; not shared */
	char msg[sizeof ((struct lb_exr_src *)0)->msg];
	lb_error err;
	int unit;		/* the unit that failed */
};

static inline float
half_to_float(uint16_t h)
{
	union {
		uint32_t u;
		float f;
	} v;

	/* exponent and mantissa in place, rebiased by a power of two (exact,
	 * subnormal halves too); infinities and NaNs get the top exponent */
	v.u = (uint32_t)(h & 0x7fffu) << 13;
	v.f *= 0x1p112f;
	if ((h & 0x7c00u) == 0x7c00u)
		v.u |= 0x7f800000u;
	v.u |= (uint32_t)(h & 0x8000u) << 16;
	return v.f;
}

float
lb_exr_half_to_float(uint16_t h)
{
	return half_to_float(h);
}

#ifdef __SSE2__
/* half_to_float of 4 halves (the low 16 bits of each 32-bit lane). */
static inline __m128i
half4(__m128i x)
{
	const __m128i top = _mm_set1_epi32(0x0f800000);
	__m128i em = _mm_slli_epi32(_mm_and_si128(x, _mm_set1_epi32(0x7fff)), 13);
	__m128 f = _mm_mul_ps(_mm_castsi128_ps(em), _mm_set1_ps(0x1p112f));
	__m128i inf = _mm_cmpeq_epi32(_mm_and_si128(em, top), top);
	__m128i r = _mm_or_si128(_mm_castps_si128(f),
				 _mm_and_si128(inf, _mm_set1_epi32(0x7f800000)));

	return _mm_or_si128(r, _mm_slli_epi32(_mm_and_si128(x, _mm_set1_epi32(0x8000)),
					      16));
}

/* 8 halves (16-bit lanes) as floats into o[0, 8). */
static inline void
half8(__m128i h, float *o)
{
	const __m128i zero = _mm_setzero_si128();

	_mm_storeu_si128((__m128i *)o, half4(_mm_unpacklo_epi16(h, zero)));
	_mm_storeu_si128((__m128i *)(o + 4), half4(_mm_unpackhi_epi16(h, zero)));
}
#endif

/* One channel's run of cnt samples into out, c floats apart: halves
 * (half) or floats, little-endian, at p (split: their even bytes at lo,
 * their odd ones at hi, ZIP's order). */
static void
convert_run(float *out, int c, size_t cnt, int half, const uint8_t *p,
	    const uint8_t *lo, const uint8_t *hi)
{
	size_t x = 0;

#ifdef __SSE2__
	float t[8];

	for (; x + 8 <= cnt; x += 8) {
		if (half) {
			__m128i h = p != NULL ?
				_mm_loadu_si128((const __m128i *)(p + 2 * x)) :
				_mm_unpacklo_epi8(_mm_loadl_epi64((const __m128i *)(lo + x)),
						  _mm_loadl_epi64((const __m128i *)(hi + x)));

			half8(h, t);
		} else if (p != NULL) {
			memcpy(t, p + 4 * x, sizeof t);
		} else {
			__m128i a = _mm_loadu_si128((const __m128i *)(lo + 2 * x));
			__m128i b = _mm_loadu_si128((const __m128i *)(hi + 2 * x));

			_mm_storeu_si128((__m128i *)t, _mm_unpacklo_epi8(a, b));
			_mm_storeu_si128((__m128i *)(t + 4), _mm_unpackhi_epi8(a, b));
		}
		for (int j = 0; j < 8; j++)
			out[(x + j) * c] = t[j];
	}
#endif
	for (; x < cnt; x++) {
		uint32_t v;

		if (half) {
			out[x * c] = half_to_float(p != NULL ?
				(uint16_t)(p[2 * x] | p[2 * x + 1] << 8) :
				(uint16_t)(lo[x] | hi[x] << 8));
			continue;
		}
		if (p != NULL)
			v = (uint32_t)p[4 * x] | (uint32_t)p[4 * x + 1] << 8 |
			    (uint32_t)p[4 * x + 2] << 16 | (uint32_t)p[4 * x + 3] << 24;
		else
			v = (uint32_t)lo[2 * x] | (uint32_t)hi[2 * x] << 8 |
			    (uint32_t)lo[2 * x + 1] << 16 | (uint32_t)hi[2 * x + 1] << 24;
		memcpy(&out[x * c], &v, sizeof v);
	}
}

#ifdef __SSE2__
/* The running sums of a block's 16 bytes (each less 128). */
static inline __m128i
prefix16(__m128i d)
{
	d = _mm_add_epi8(d, _mm_set1_epi8(-128));
	d = _mm_add_epi8(d, _mm_slli_si128(d, 1));
	d = _mm_add_epi8(d, _mm_slli_si128(d, 2));
	d = _mm_add_epi8(d, _mm_slli_si128(d, 4));
	return _mm_add_epi8(d, _mm_slli_si128(d, 8));
}

/* Its last byte in every lane. */
static inline __m128i
last16(__m128i d)
{
	d = _mm_unpackhi_epi8(d, d);
	d = _mm_shufflehi_epi16(d, 0xff);
	return _mm_shuffle_epi32(d, 0xff);
}
#endif

void
lb_exr_zip_reconstruct(uint8_t *buf, size_t n)
{
	size_t i = 1;

	if (n == 0)
		return;
#ifdef __SSE2__
	if (n >= 16) {
		__m128i prev = _mm_setzero_si128();

		/* each byte is the previous one plus it, less 128; the first
		 * is as it is: flipped here so that the loop flips it back.
		 * Two blocks a step, the second's sums carried from the first
		 * before the running total is added: one add a step depends on
		 * the step before. */
		buf[0] = (uint8_t)(buf[0] + 128);
		for (i = 0; i + 32 <= n; i += 32) {
			__m128i a = prefix16(_mm_loadu_si128((const __m128i *)(buf + i)));
			__m128i b = prefix16(_mm_loadu_si128((const __m128i *)(buf + i + 16)));

			b = _mm_add_epi8(b, last16(a));
			_mm_storeu_si128((__m128i *)(buf + i), _mm_add_epi8(a, prev));
			_mm_storeu_si128((__m128i *)(buf + i + 16), _mm_add_epi8(b, prev));
			prev = _mm_add_epi8(prev, last16(b));
		}
		if (i + 16 <= n) {
			__m128i a = _mm_add_epi8(prefix16(_mm_loadu_si128((const __m128i *)(buf + i))),
						 prev);

			_mm_storeu_si128((__m128i *)(buf + i), a);
			i += 16;
		}
	}
#endif
	for (; i < n; i++)
		buf[i] = (uint8_t)(buf[i - 1] + buf[i] - 128);
}

/* in, a zlib stream, inflated into out[0, size): 0 when it is one stream
 * of exactly `size` bytes, -1 otherwise. libdeflate's whole-buffer
 * decompressor does what zlib's uncompress (the library's step) did, two
 * to three times as fast: the zlib header checked (method, window size,
 * check bits, no preset dictionary), the result's size exact (fewer
 * bytes: LIBDEFLATE_SHORT_OUTPUT, more: LIBDEFLATE_INSUFFICIENT_SPACE),
 * the Adler-32 trailer compared, bytes after the trailer ignored. It is a
 * little more lenient than zlib with codes no encoder writes (a precode
 * of one codeword, the unused codeword of a one-symbol code, a block that
 * declares more than zlib's 286 length and 30 distance codes), which still
 * have to give the exact size and checksum. */
static int
zlib_uncompress(struct libdeflate_decompressor *d, uint8_t *out, size_t size,
		const uint8_t *in, size_t len)
{
	return libdeflate_zlib_decompress(d, in, len, out, size, NULL) ==
	       LIBDEFLATE_SUCCESS ? 0 : -1;
}

/* ZIP and ZIPS (for chunks it shrank): inflated with the outcome of the
 * library's step (a zlib stream of exactly the chunk's size), the predictor
 * undone, the bytes left in ZIP's split order (the even bytes first, then
 * the odd ones) for unpack_rows. */
static exr_result_t
inflate_zip(exr_decode_pipeline_t *dec)
{
	struct worker *w = dec->decoding_user_data;

	if (zlib_uncompress(w->inflater, dec->unpacked_buffer,
			    dec->chunk.unpacked_size,
			    dec->packed_buffer, dec->chunk.packed_size) != 0)
		return EXR_ERR_CORRUPT_CHUNK;
	lb_exr_zip_reconstruct(dec->unpacked_buffer, dec->chunk.unpacked_size);
	w->split = 1;
	return EXR_ERR_SUCCESS;
}

/* The library's unpack step, ours: the wanted channels of the chunk's
 * decoded lines (each line its channels one after the other, in the
 * file's order, little-endian; a subsampled channel only on its lines),
 * converted to float into the strip's rows, the part of the display
 * window the chunk covers. */
static exr_result_t
unpack_rows(exr_decode_pipeline_t *dec)
{
	struct worker *w = dec->decoding_user_data;
	const struct lb_exr_rows *r = w->u->r;
	const uint8_t *buf = dec->unpacked_buffer;
	uint64_t size = dec->chunk.unpacked_size;
	const uint8_t *t1 = buf, *t2 = buf + (size + 1) / 2;
	int cx0 = r->dw.min.x + w->x0, cx1 = cx0 + dec->chunk.width - 1;
	int xa = cx0 > r->disp.min.x ? cx0 : r->disp.min.x;
	int xb = cx1 < r->disp.max.x ? cx1 : r->disp.max.x;
	size_t cnt = xb >= xa ? (size_t)(xb - xa) + 1 : 0, s0 = (size_t)(xa - cx0);
	uint64_t o = 0;
	int c = r->c;

	for (int l = 0; l < dec->chunk.height; l++) {
		int y = w->cy0 + l, ly = dec->chunk.start_y + l;
		int shown = y >= r->disp.min.y && y <= r->disp.max.y && cnt > 0;
		float *row = shown ? w->strip + (size_t)(y - w->ys) * w->u->dispw * c +
				     (size_t)(xa - r->disp.min.x) * c : NULL;

		for (int i = 0; i < dec->channel_count; i++) {
			const exr_coding_channel_info_t *ch = &dec->channels[i];
			uint64_t n = (uint64_t)ch->width * ch->bytes_per_element;
			int k;

			if (ch->height == 0 ||
			    (ch->y_samples > 1 && ly % ch->y_samples != 0))
				continue;
			if (n > size - o)
				return EXR_ERR_CORRUPT_CHUNK;
			for (k = 0; shown && k < c && r->want[k] != i; k++)
				;
			if (shown && k < c) {
				/* o is even: every channel's line is */
				if (w->split)
					convert_run(row + k, c, cnt, ch->bytes_per_element == 2,
						    NULL, t1 + o / 2 + s0 * (ch->bytes_per_element / 2),
						    t2 + o / 2 + s0 * (ch->bytes_per_element / 2));
				else
					convert_run(row + k, c, cnt, ch->bytes_per_element == 2,
						    buf + o + s0 * ch->bytes_per_element, NULL, NULL);
			}
			o += n;
		}
	}
	return EXR_ERR_SUCCESS;
}

/* Decode chunk `ci` of the part, its first column x0 of the data window,
 * into w's strip (in a check, nowhere: nothing is unpacked). */
static int
decode_chunk(struct worker *w, const exr_chunk_info_t *ci, int x0,
	     lb_error *err)
{
	struct lb_exr_rows *r = w->u->r;
	exr_decode_pipeline_t *dec = &w->dec;
	exr_result_t rv;

	if (lb_cancel_check(r->stop, err) != 0 ||
	    check_chunk(r->s, r->part, ci, err) != 0)
		return -1;
	rv = w->first ? exr_decoding_initialize(r->ctx, r->part, ci, dec)
		      : exr_decoding_update(r->ctx, r->part, ci, dec);
	if (rv != EXR_ERR_SUCCESS)
		return lb_exr_fail(err, r->s, rv, "decode");
	for (int i = 0; i < dec->channel_count; i++) {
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
		if (k == r->c)
			continue;
		/* for the library's choice of routines only (unpack_rows
		 * replaces the one it picks): floats interleaved c to a
		 * pixel, which is never a direct read into the pointers */
		ch->user_bytes_per_element = sizeof(float);
		ch->user_data_type = EXR_PIXEL_FLOAT;
		ch->decode_to_ptr = (uint8_t *)(w->strip + k);
		ch->user_pixel_stride = (int32_t)(r->c * sizeof(float));
		ch->user_line_stride = (int32_t)(w->u->dispw * r->c * sizeof(float));
	}
	if (w->first) {
		rv = exr_decoding_choose_default_routines(r->ctx, r->part, dec);
		if (rv != EXR_ERR_SUCCESS)
			return lb_exr_fail(err, r->s, rv, "decode");
		w->decompress = dec->decompress_fn;
		w->first = 0;
	}
	/* A chunk that compression did not shrink is stored as it is (the
	 * C++ library's rule, reading and writing): B44 of float channels,
	 * which it leaves alone, for one. OpenEXRCore 3.1.5 runs B44's
	 * decoder over such a chunk all the same and scrambles it. */
	dec->decompress_fn = ci->packed_size == ci->unpacked_size ? NULL : w->decompress;
	dec->decoding_user_data = w;
	w->split = 0;
	w->x0 = x0;
	if (r->check_only) {
		dec->unpack_and_convert_fn = unpack_nothing;
	} else {
		if (dec->decompress_fn != NULL && (w->u->comp == EXR_COMPRESSION_ZIP ||
						   w->u->comp == EXR_COMPRESSION_ZIPS))
			dec->decompress_fn = inflate_zip;
		dec->unpack_and_convert_fn = unpack_rows;
	}
	rv = exr_decoding_run(r->ctx, r->part, dec);
	if (rv == EXR_ERR_FEATURE_NOT_IMPLEMENTED)
		return unsupported(r, rv, err);
	if (rv != EXR_ERR_SUCCESS)
		return lb_exr_fail(err, r->s, rv, "decode");
	return 0;
}

/* Hand the strip's rows of data-window lines [y0, y0 + n) that the
 * display window shows on to `put`. */
static void
emit_lines(struct worker *w, int y0, int n)
{
	const struct lb_exr_rows *r = w->u->r;
	int ya = y0 > r->disp.min.y ? y0 : r->disp.min.y;
	int yb = y0 + n - 1 < r->disp.max.y ? y0 + n - 1 : r->disp.max.y;

	for (int y = ya; y <= yb; y++)
		r->put(r->put_ctx, w->id, y - r->disp.min.y,
		       w->strip + (size_t)(y - w->ys) * w->u->dispw * r->c);
}

/* Display rows outside the data window: background (the strip's rows are
 * zeros before any unit). */
static void
emit_empty(struct lb_exr_rows *r, const float *zeros)
{
	for (int y = r->disp.min.y; y <= r->disp.max.y; y++)
		if (y < r->dw.min.y || y > r->dw.max.y)
			r->put(r->put_ctx, 0, y - r->disp.min.y, zeros);
}

/* The part's windows (every part's, not only the one the header check
 * read) and units into u: tiles of tw x th, or `lines` scanlines a chunk
 * (for tiles, the lines a row of tiles covers). */
static int
rows_layout(struct units *u, lb_error *err)
{
	struct lb_exr_rows *r = u->r;
	exr_result_t rv;
	int dww, dwh, disph;

	exr_get_data_window(r->ctx, r->part, &r->dw);
	exr_get_display_window(r->ctx, r->part, &r->disp);
	exr_get_storage(r->ctx, r->part, &u->st);
	if (exr_get_compression(r->ctx, r->part, &u->comp) != EXR_ERR_SUCCESS)
		u->comp = EXR_COMPRESSION_LAST_TYPE;
	dww = r->dw.max.x - r->dw.min.x + 1;
	dwh = r->dw.max.y - r->dw.min.y + 1;
	if ((int64_t)r->disp.max.x - r->disp.min.x + 1 > LB_IMAGE_MAX_SIDE ||
	    (int64_t)r->disp.max.y - r->disp.min.y + 1 > LB_IMAGE_MAX_SIDE ||
	    r->disp.max.x < r->disp.min.x || r->disp.max.y < r->disp.min.y ||
	    dww < 1 || dwh < 1 || dww > LB_IMAGE_MAX_SIDE || dwh > LB_IMAGE_MAX_SIDE)
		return lb_error_set(err, LB_ELIMIT, NULL,
				    "part %d: a window is empty or over %d pixels a side",
				    r->part, LB_IMAGE_MAX_SIDE);
	if (u->st == EXR_STORAGE_TILED) {
		exr_tile_level_mode_t lm;
		exr_tile_round_mode_t rm;

		rv = exr_get_tile_descriptor(r->ctx, r->part, &u->tw, &u->th, &lm, &rm);
		if (rv != EXR_ERR_SUCCESS)
			return lb_exr_fail(err, r->s, rv, "header");
		if (u->tw == 0 || u->th == 0 || u->tw > LB_IMAGE_MAX_SIDE ||
		    u->th > LB_IMAGE_MAX_SIDE)
			return lb_error_set(err, LB_EFORMAT, NULL,
					    "tile size %ux%u", u->tw, u->th);
		u->lines = (int32_t)(u->th < (uint32_t)dwh ? u->th : (uint32_t)dwh);
		u->n = (int)((dwh + u->th - 1) / u->th);
	} else {
		rv = exr_get_scanlines_per_chunk(r->ctx, r->part, &u->lines);
		if (rv != EXR_ERR_SUCCESS || u->lines < 1 || u->lines > 256)
			return lb_exr_fail(err, r->s, rv, "header");
		u->n = (dwh + u->lines - 1) / u->lines;
	}
	u->dispw = r->disp.max.x - r->disp.min.x + 1;
	disph = r->disp.max.y - r->disp.min.y + 1;
	/* a unit's lines that the display window shows: dispw x rows is at
	 * most the display window's pixels */
	u->rows = u->lines < disph ? u->lines : disph;
	return 0;
}

/* Unit `k`: a block of scanlines, or a row of tiles, decoded into w's
 * strip and emitted once it is all in. */
static int
decode_unit(struct worker *w, int k, lb_error *err)
{
	struct units *u = w->u;
	struct lb_exr_rows *r = u->r;
	int dww = r->dw.max.x - r->dw.min.x + 1;
	exr_chunk_info_t ci;
	exr_result_t rv;

	if (u->st == EXR_STORAGE_TILED) {
		int ntx = (int)((dww + u->tw - 1) / u->tw), n = 0;
		int y0 = r->dw.min.y + k * (int)u->th;

		w->ys = y0 > r->disp.min.y ? y0 : r->disp.min.y;
		if (w->strip != NULL)	/* the tiles fill it; zeros between */
			memset(w->strip, 0, (size_t)u->rows * u->dispw * r->c *
					    sizeof(float));
		for (int tx = 0; tx < ntx; tx++) {
			rv = exr_read_tile_chunk_info(r->ctx, r->part, tx, k, 0, 0, &ci);
			if (rv != EXR_ERR_SUCCESS)
				return lb_exr_fail(err, r->s, rv, "tile");
			if (ci.height > u->lines ||
			    (int64_t)tx * u->tw + ci.width > dww)
				return lb_error_set(err, LB_EFORMAT, NULL,
						    "tile %d,%d is larger than its place", tx, k);
			w->cy0 = y0;
			if (decode_chunk(w, &ci, (int)(tx * u->tw), err) != 0)
				return -1;
			n = ci.height;
		}
		if (!r->check_only)
			emit_lines(w, y0, n);
		return 0;
	}
	{
		int y = r->dw.min.y + k * u->lines;

		rv = exr_read_scanline_chunk_info(r->ctx, r->part, y, &ci);
		if (rv != EXR_ERR_SUCCESS)
			return lb_exr_fail(err, r->s, rv, "scanlines");
		if (ci.start_y != y || ci.height < 1 || ci.height > u->lines ||
		    ci.width != dww)
			return lb_error_set(err, LB_EFORMAT, NULL,
					    "scanline chunk at y %d is %dx%d at %d",
					    y, ci.width, ci.height, ci.start_y);
		w->ys = y > r->disp.min.y ? y : r->disp.min.y;
		w->cy0 = y;
		if (decode_chunk(w, &ci, 0, err) != 0)
			return -1;
		if (!r->check_only)
			emit_lines(w, y, ci.height);
	}
	return 0;
}

/* The next unit for a thread, -1 when there is none (or one before it
 * failed: a single thread would have stopped there). */
static int
take(struct units *u, int threaded)
{
	int k = -1;

	if (threaded)
		pthread_mutex_lock(&u->lock);
	if (u->next < u->n && u->next < u->failed)
		k = u->next++;
	if (threaded)
		pthread_mutex_unlock(&u->lock);
	return k;
}

/* A thread's loop: units until there are none, the first that fails
 * kept (the lowest of all threads' wins). */
static void
work(struct worker *w, int threaded)
{
	struct units *u = w->u;
	int k;

	w->unit = -1;
	while ((k = take(u, threaded)) >= 0) {
		if (decode_unit(w, k, &w->err) == 0)
			continue;
		w->unit = k;
		if (threaded)
			pthread_mutex_lock(&u->lock);
		if (k < u->failed)
			u->failed = k;
		if (threaded)
			pthread_mutex_unlock(&u->lock);
		break;
	}
}

static void *
work_main(void *arg)
{
	struct worker *w = arg;

	lb_exr_msg_sink(w->msg);
	work(w, 1);
	lb_exr_msg_sink(NULL);
	return NULL;
}

static int
worker_init(struct worker *w, struct units *u, int id, lb_error *err)
{
	memset(w, 0, sizeof *w);
	w->u = u;
	w->id = id;
	w->first = 1;
	w->dec = (exr_decode_pipeline_t)EXR_DECODE_PIPELINE_INITIALIZER;
	memcpy(w->msg, u->r->s->msg, sizeof w->msg);
	/* a check keeps no pixels: no strip, whatever the tiles' size */
	if (u->r->check_only)
		return 0;
	w->strip = calloc((size_t)u->rows * u->dispw * u->r->c, sizeof(float));
	if (w->strip == NULL)
		return lb_error_nomem(err, "EXR rows");
	if (u->comp == EXR_COMPRESSION_ZIP || u->comp == EXR_COMPRESSION_ZIPS) {
		w->inflater = libdeflate_alloc_decompressor();
		if (w->inflater == NULL) {
			free(w->strip);
			w->strip = NULL;
			return lb_error_nomem(err, "EXR inflater");
		}
	}
	return 0;
}

static void
worker_done(struct worker *w)
{
	if (!w->first)
		exr_decoding_destroy(w->u->r->ctx, &w->dec);
	free(w->strip);
	w->strip = NULL;
	libdeflate_free_decompressor(w->inflater);
	w->inflater = NULL;
}

/* The units on `nt` threads (the caller's one of them); 0, or -1 with
 * the error of the lowest unit that failed. */
static int
run_units(struct units *u, int nt, lb_error *err)
{
	struct worker w[LB_EXR_MAX_THREADS];
	pthread_t th[LB_EXR_MAX_THREADS];
	int started = 1, rc = -1, k;

	u->next = 0;
	u->failed = u->n;
	w[0].strip = NULL;
	for (k = 0; k < nt; k++)
		if (worker_init(&w[k], u, k, err) != 0)
			break;
	if (k < nt) {
		while (k-- > 0)
			worker_done(&w[k]);
		return -1;
	}
	if (!u->r->check_only && w[0].strip != NULL)
		emit_empty(u->r, w[0].strip);
	if (nt == 1) {
		work(&w[0], 0);
	} else {
		for (; started < nt; started++)
			if (pthread_create(&th[started], NULL, work_main, &w[started]) != 0)
				break;
		lb_exr_msg_sink(w[0].msg);
		work(&w[0], 1);
		lb_exr_msg_sink(NULL);
		for (k = 1; k < started; k++)
			pthread_join(th[k], NULL);
	}
	rc = 0;
	for (k = 0; k < started; k++)
		if (w[k].unit >= 0 && w[k].unit == u->failed) {
			*err = w[k].err;
			rc = -1;
		}
	for (k = 0; k < nt; k++)
		worker_done(&w[k]);
	return rc;
}

int
lb_exr_decode_rows(struct lb_exr_rows *r, lb_error *err)
{
	struct units u;
	int nt = r->threads < 1 || r->check_only ? 1 : r->threads, rc;

	memset(&u, 0, sizeof u);
	u.r = r;
	if (rows_layout(&u, err) != 0)
		return -1;
	if (nt > LB_EXR_MAX_THREADS)
		nt = LB_EXR_MAX_THREADS;
	if (nt > u.n)
		nt = u.n;
	if (nt > 1) {
		/* the offset table read once, before the threads share it */
		exr_chunk_info_t ci;
		exr_result_t rv = u.st == EXR_STORAGE_TILED ?
			exr_read_tile_chunk_info(r->ctx, r->part, 0, 0, 0, 0, &ci) :
			exr_read_scanline_chunk_info(r->ctx, r->part, r->dw.min.y, &ci);

		if (rv != EXR_ERR_SUCCESS || pthread_mutex_init(&u.lock, NULL) != 0)
			nt = 1;
	}
	rc = run_units(&u, nt, err);
	if (nt > 1) {
		pthread_mutex_destroy(&u.lock);
		/* a failure's error as one thread gives it, whichever thread
		 * met it first */
		if (rc != 0) {
			if (r->restart != NULL)
				r->restart(r->put_ctx);
			rc = run_units(&u, 1, err);
		}
	}
	return rc;
}
