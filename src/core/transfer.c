/* The multilayer and litsphere transfer. Two paths compute the same
 * formulas: a float one for every option, and a fixed-point one for the
 * default case (nearest sampling, 8-bit output) that works on blocks of
 * pixels: gather the block's normals and detail coordinates, rotate and map
 * them four at a time (SSE2 where there is SSE2, the same operations in
 * the same order otherwise), then add the packed base and detail texels. */
#include "transfer.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#ifdef __SSE2__
#include <emmintrin.h>
#endif

#include "layers.h"
#include "litsphere.h"

#define TBLOCK 64	/* pixels per block; a multiple of 4 */

/* The fixed-point value of a float layer sample, in the bucket whose 8-bit
 * output ((v + 64) >> 7) is lb_q8(v). */
static int16_t
fix_of(float v)
{
	int q = lb_q8(v) * 128;
	int f = (int)(lb_clamp01(v) * (float)LB_FIX_ONE + 0.5f);

	if (f < q - 64)
		f = q - 64;
	if (f > q + 63)
		f = q + 63;
	return (int16_t)f;
}

lb_texels *
lb_texels_new(const lb_separated *ex, int litsphere, lb_error *err)
{
	return lb_texels_new_layers(litsphere ? ex->s : ex->base,
				    litsphere ? NULL : ex->s,
				    litsphere ? NULL : ex->base, ex->disc, err);
}

lb_texels *
lb_texels_new_layers(const lb_image *b, const lb_image *s,
		     const lb_image *sb, const float disc[3], lb_error *err)
{
	size_t n = (size_t)b->w * b->h;
	lb_texels *t = calloc(1, sizeof *t);

	if (t == NULL)
		goto nomem;
	t->w = b->w;
	t->h = b->h;
	memcpy(t->disc, disc, sizeof t->disc);
	t->base = malloc(sizeof(int16_t) * 4 * n);
	if (t->base == NULL)
		goto nomem;
	if (s != NULL) {
		t->detail = malloc(sizeof(int16_t) * 4 * n);
		if (t->detail == NULL)
			goto nomem;
	}
	for (size_t i = 0; i < n; i++) {
		for (int c = 0; c < 3; c++) {
			int16_t bq = fix_of(b->px[i * 3 + c]);

			t->base[i * 4 + c] = bq;
			if (t->detail != NULL)
				t->detail[i * 4 + c] =
					(int16_t)(fix_of(s->px[i * 3 + c]) -
						  (sb == b ? bq : fix_of(sb->px[i * 3 + c])));
		}
		t->base[i * 4 + 3] = 0;
		if (t->detail != NULL)
			t->detail[i * 4 + 3] = 0;
	}
	return t;
nomem:
	lb_texels_free(t);
	lb_error_nomem(err, "exemplar texels");
	return NULL;
}

void
lb_texels_free(lb_texels *t)
{
	if (t == NULL)
		return;
	free(t->base);
	free(t->detail);
	free(t);
}

lb_fgpel *
lb_fgpack_new(const lb_guide *g, const float *n, const int32_t *labels,
	      lb_error *err)
{
	lb_fgpel *pk = malloc(sizeof(lb_fgpel) * (g->nfg > 0 ? g->nfg : 1));

	if (pk == NULL) {
		lb_error_nomem(err, "packed foreground");
		return NULL;
	}
	for (uint32_t j = 0; j < g->nfg; j++) {
		uint32_t i = g->fg[j];

		pk[j].x = n[(size_t)i * 3];
		pk[j].y = n[(size_t)i * 3 + 1];
		pk[j].z = n[(size_t)i * 3 + 2];
		pk[j].label = labels != NULL ? (uint16_t)labels[i] : 0;
		pk[j].a8 = lb_q8(g->alpha[i]);
		pk[j].pad = 0;
	}
	return pk;
}

/* ---- the float path ---- */

static void
transfer_float(const lb_transfer *t, lb_raster *const layer[LB_NLAYERS])
{
	const lb_separated *ex = t->ex;
	const lb_guide *g = t->g;
	const int W = ex->s->w, H = ex->s->h;
	const lb_sampling how = t->sampling;
	const float alpha = t->alpha, *R = t->R;
	lb_raster *fin = layer[LB_LAYER_FINAL], *base = layer[LB_LAYER_BASE];
	lb_raster *det = layer[LB_LAYER_DETAIL], *gd = layer[LB_LAYER_GUIDANCE];
	const uint32_t gw = (uint32_t)g->w;
	uint32_t row = 0, rowstart = 0;

	for (uint32_t j = 0; j < g->nfg; j++) {
		uint32_t i = g->fg[j];

		/* fg is in raster order: track the row instead of dividing */
		while (i >= rowstart + gw) {
			rowstart += gw;
			row++;
		}
		const float *v = t->n + (size_t)i * 3;
		float a = g->alpha[i], u, w, b[3], d[3], s[3], rv[3];

		if (R != NULL) {
			rv[0] = R[0] * v[0] + R[1] * v[1] + R[2] * v[2];
			rv[1] = R[3] * v[0] + R[4] * v[1] + R[5] * v[2];
			rv[2] = R[6] * v[0] + R[7] * v[1] + R[8] * v[2];

			float len = sqrtf(rv[0] * rv[0] + rv[1] * rv[1] + rv[2] * rv[2]);
			float inv = len > 0.0f ? 1.0f / len : 0.0f;

			rv[0] *= inv;
			rv[1] *= inv;
			rv[2] *= inv;
			v = rv;
		}
		if (gd != NULL) {
			float e[3] = { v[0] * 0.5f, v[1] * 0.5f, v[2] * 0.5f };

			lb_layer_put(gd, i, e, 0.5f, a);
		}
		lb_litsphere_uv(v, W, H, &u, &w);
		if (t->litsphere) {
			lb_sample3(ex->s, u, w, how, s);
			if (fin != NULL)
				lb_layer_put(fin, i, s, 0.0f, a);
			continue;
		}
		lb_sample3(ex->base, u, w, how, b);

		int c = t->labels[i];
		float px = t->tc ? t->tc[(size_t)i * 2] : (float)(i - rowstart) + 0.5f;
		float py = t->tc ? t->tc[(size_t)i * 2 + 1] : (float)row + 0.5f;

		u = t->uc[c * 2] + alpha * px;
		w = t->uc[c * 2 + 1] + alpha * py;
		lb_disc_reflect(ex->disc, &u, &w);
		lb_sample3(ex->detail, u, w, how, d);
		s[0] = b[0] + d[0];
		s[1] = b[1] + d[1];
		s[2] = b[2] + d[2];
		if (fin != NULL)
			lb_layer_put(fin, i, s, 0.0f, a);
		if (base != NULL)
			lb_layer_put(base, i, b, 0.0f, a);
		if (det != NULL)
			lb_layer_put(det, i, d, 0.5f, a);
	}
}

/* ---- the fixed-point path ---- */

/* A block of foreground pixels in flight. */
typedef struct tblock {
	float x[TBLOCK], y[TBLOCK], z[TBLOCK];	/* normal in, guidance out */
	int32_t bu[TBLOCK], bv[TBLOCK];		/* base texel column, row */
	uint32_t di[TBLOCK];			/* detail texel index */
	uint32_t pix[TBLOCK];			/* raster index */
	uint8_t a8[TBLOCK];			/* output alpha */
} tblock;

/* Rotate (when R), normalise and map lanes [0, m4) of the block to base
 * texel coordinates: lb_litsphere_uv and lb_pixel_index, lane by lane. */
static void
block_map(tblock *b, int m4, const float *R, int W, int H)
{
	const float fw = (float)W, fh = (float)H;
	const float wmax = (float)(W - 1), hmax = (float)(H - 1);
	int l = 0;

#ifdef __SSE2__
	const __m128 one = _mm_set1_ps(1.0f), half = _mm_set1_ps(0.5f);
	const __m128 zero = _mm_setzero_ps();
	const __m128 FW = _mm_set1_ps(fw), FH = _mm_set1_ps(fh);
	const __m128 WM = _mm_set1_ps(wmax), HM = _mm_set1_ps(hmax);

	for (; l < m4; l += 4) {
		__m128 x = _mm_loadu_ps(b->x + l), y = _mm_loadu_ps(b->y + l);
		__m128 z = _mm_loadu_ps(b->z + l);

		if (R != NULL) {
			__m128 rx = _mm_add_ps(_mm_add_ps(_mm_mul_ps(_mm_set1_ps(R[0]), x),
							  _mm_mul_ps(_mm_set1_ps(R[1]), y)),
					       _mm_mul_ps(_mm_set1_ps(R[2]), z));
			__m128 ry = _mm_add_ps(_mm_add_ps(_mm_mul_ps(_mm_set1_ps(R[3]), x),
							  _mm_mul_ps(_mm_set1_ps(R[4]), y)),
					       _mm_mul_ps(_mm_set1_ps(R[5]), z));
			__m128 rz = _mm_add_ps(_mm_add_ps(_mm_mul_ps(_mm_set1_ps(R[6]), x),
							  _mm_mul_ps(_mm_set1_ps(R[7]), y)),
					       _mm_mul_ps(_mm_set1_ps(R[8]), z));
			__m128 len = _mm_sqrt_ps(_mm_add_ps(_mm_add_ps(_mm_mul_ps(rx, rx),
								       _mm_mul_ps(ry, ry)),
							    _mm_mul_ps(rz, rz)));
			__m128 inv = _mm_and_ps(_mm_cmpgt_ps(len, zero),
						_mm_div_ps(one, len));

			x = _mm_mul_ps(rx, inv);
			y = _mm_mul_ps(ry, inv);
			z = _mm_mul_ps(rz, inv);
			_mm_storeu_ps(b->x + l, x);
			_mm_storeu_ps(b->y + l, y);
			_mm_storeu_ps(b->z + l, z);
		}
		/* lb_front_scale: a back-facing normal to the rim */
		__m128 r2 = _mm_add_ps(_mm_mul_ps(x, x), _mm_mul_ps(y, y));
		__m128 back = _mm_and_ps(_mm_cmplt_ps(z, zero), _mm_cmpgt_ps(r2, zero));
		__m128 sc = _mm_or_ps(_mm_and_ps(back, _mm_div_ps(one, _mm_sqrt_ps(r2))),
				      _mm_andnot_ps(back, one));
		__m128 sx = _mm_mul_ps(sc, x), sy = _mm_mul_ps(sc, y);
		__m128 u = _mm_mul_ps(_mm_mul_ps(FW, _mm_add_ps(sx, one)), half);
		__m128 v = _mm_mul_ps(_mm_mul_ps(FH, _mm_sub_ps(one, sy)), half);

		/* clamp(floor(u), 0, W - 1), NaN to 0 */
		u = _mm_min_ps(_mm_and_ps(_mm_cmpge_ps(u, zero), u), WM);
		v = _mm_min_ps(_mm_and_ps(_mm_cmpge_ps(v, zero), v), HM);
		_mm_storeu_si128((__m128i *)(b->bu + l), _mm_cvttps_epi32(u));
		_mm_storeu_si128((__m128i *)(b->bv + l), _mm_cvttps_epi32(v));
	}
#endif
	for (; l < m4; l++) {
		float v3[3] = { b->x[l], b->y[l], b->z[l] }, u, v;

		if (R != NULL) {
			float rx = R[0] * v3[0] + R[1] * v3[1] + R[2] * v3[2];
			float ry = R[3] * v3[0] + R[4] * v3[1] + R[5] * v3[2];
			float rz = R[6] * v3[0] + R[7] * v3[1] + R[8] * v3[2];
			float len = sqrtf(rx * rx + ry * ry + rz * rz);
			float inv = len > 0.0f ? 1.0f / len : 0.0f;

			v3[0] = b->x[l] = rx * inv;
			v3[1] = b->y[l] = ry * inv;
			v3[2] = b->z[l] = rz * inv;
		}
		lb_litsphere_uv(v3, W, H, &u, &v);
		u = u >= 0.0f ? u : 0.0f;
		v = v >= 0.0f ? v : 0.0f;
		b->bu[l] = (int32_t)(u < wmax ? u : wmax);
		b->bv[l] = (int32_t)(v < hmax ? v : hmax);
	}
}

/* One output pixel: clamp(b + d) (d NULL: b alone; `bias` added first, for
 * the detail layer) to 8 bits, with alpha. */
static inline void
put_fix(unsigned char *out, const int16_t *b, const int16_t *d, int bias,
	uint8_t a)
{
#ifdef __SSE2__
	__m128i s = _mm_loadl_epi64((const __m128i *)b);

	if (d != NULL)
		s = _mm_adds_epi16(s, _mm_loadl_epi64((const __m128i *)d));
	s = _mm_adds_epi16(s, _mm_set1_epi16((int16_t)bias));
	s = _mm_min_epi16(_mm_max_epi16(s, _mm_setzero_si128()),
			  _mm_set1_epi16(LB_FIX_ONE));
	s = _mm_srli_epi16(_mm_add_epi16(s, _mm_set1_epi16(64)), 7);
	s = _mm_packus_epi16(s, s);

	uint32_t px = (uint32_t)_mm_cvtsi128_si32(s);

	out[0] = (unsigned char)px;
	out[1] = (unsigned char)(px >> 8);
	out[2] = (unsigned char)(px >> 16);
	out[3] = a;
#else
	for (int c = 0; c < 3; c++) {
		int v = b[c] + (d != NULL ? d[c] : 0) + bias;

		v = v < 0 ? 0 : v > LB_FIX_ONE ? LB_FIX_ONE : v;
		out[c] = (unsigned char)((v + 64) >> 7);
	}
	out[3] = a;
#endif
}

static void
transfer_fix(const lb_transfer *t, lb_raster *const layer[LB_NLAYERS])
{
	const lb_texels *tx = t->tex;
	const lb_guide *g = t->g;
	const int W = tx->w, H = tx->h;
	const float wmax = (float)(W - 1), hmax = (float)(H - 1);
	const float alpha = t->alpha;
	unsigned char *fin = layer[LB_LAYER_FINAL] ? layer[LB_LAYER_FINAL]->data : NULL;
	unsigned char *base = layer[LB_LAYER_BASE] ? layer[LB_LAYER_BASE]->data : NULL;
	unsigned char *det = layer[LB_LAYER_DETAIL] ? layer[LB_LAYER_DETAIL]->data : NULL;
	unsigned char *gd = layer[LB_LAYER_GUIDANCE] ? layer[LB_LAYER_GUIDANCE]->data : NULL;
	const int detail = !t->litsphere;
	const uint32_t gw = (uint32_t)g->w;
	uint32_t row = 0, rowstart = 0;
	tblock b;

	if (!detail)
		base = det = NULL;	/* litsphere has neither */
	for (uint32_t j0 = 0; j0 < g->nfg; j0 += TBLOCK) {
		int m = g->nfg - j0 < TBLOCK ? (int)(g->nfg - j0) : TBLOCK;
		int m4 = (m + 3) & ~3;

		for (int l = 0; l < m; l++) {
			uint32_t i = g->fg[j0 + l];
			int32_t c;

			while (i >= rowstart + gw) {
				rowstart += gw;
				row++;
			}
			b.pix[l] = i;
			if (t->pack != NULL) {
				const lb_fgpel *pe = t->pack + j0 + l;

				b.x[l] = pe->x;
				b.y[l] = pe->y;
				b.z[l] = pe->z;
				b.a8[l] = pe->a8;
				c = pe->label;
			} else {
				const float *v = t->n + (size_t)i * 3;

				b.x[l] = v[0];
				b.y[l] = v[1];
				b.z[l] = v[2];
				b.a8[l] = lb_q8(g->alpha[i]);
				c = detail ? t->labels[i] : 0;
			}
			if (detail) {
				const float *uc = t->uc + (size_t)c * 2;
				float sx = t->tc ? t->tc[(size_t)i * 2] : (float)(i - rowstart) + 0.5f;
				float sy = t->tc ? t->tc[(size_t)i * 2 + 1] : (float)row + 0.5f;
				float u = uc[0] + alpha * sx;
				float w = uc[1] + alpha * sy;

				lb_disc_reflect(tx->disc, &u, &w);
				/* lb_pixel_index, NaN to 0 */
				u = u >= 0.0f ? u : 0.0f;
				w = w >= 0.0f ? w : 0.0f;
				b.di[l] = (uint32_t)(w < hmax ? w : hmax) * (uint32_t)W +
					  (uint32_t)(u < wmax ? u : wmax);
			}
		}
		for (int l = m; l < m4; l++)
			b.x[l] = b.y[l] = b.z[l] = 0.0f;
		block_map(&b, m4, t->R, W, H);
		/* the block's texels are far apart in a large table: ask for
		 * all of them before the first is needed */
		for (int l = 0; l < m; l++) {
			__builtin_prefetch(tx->base + ((size_t)b.bv[l] * W + (size_t)b.bu[l]) * 4);
			if (detail)
				__builtin_prefetch(tx->detail + (size_t)b.di[l] * 4);
		}
		for (int l = 0; l < m; l++) {
			const int16_t *tb = tx->base +
				((size_t)b.bv[l] * W + (size_t)b.bu[l]) * 4;

			if (fin != NULL)
				put_fix(fin + (size_t)b.pix[l] * 4, tb,
					detail ? tx->detail + (size_t)b.di[l] * 4 : NULL,
					0, b.a8[l]);
			if (base != NULL)
				put_fix(base + (size_t)b.pix[l] * 4, tb, NULL, 0, b.a8[l]);
			if (det != NULL)
				put_fix(det + (size_t)b.pix[l] * 4,
					tx->detail + (size_t)b.di[l] * 4, NULL,
					LB_FIX_ONE / 2, b.a8[l]);
			if (gd != NULL) {
				unsigned char *o = gd + (size_t)b.pix[l] * 4;

				o[0] = lb_q8(b.x[l] * 0.5f + 0.5f);
				o[1] = lb_q8(b.y[l] * 0.5f + 0.5f);
				o[2] = lb_q8(b.z[l] * 0.5f + 0.5f);
				o[3] = b.a8[l];
			}
		}
	}
}

void
lb_transfer_run(const lb_transfer *t, lb_raster *const layer[LB_NLAYERS])
{
	if (t->tex != NULL)
		transfer_fix(t, layer);
	else
		transfer_float(t, layer);
}
