/* The `styleblit` mode: Sykora et al. 2019's hierarchical jittered-grid
 * chunk transfer with voting, on the CPU, following their public shader.
 *
 * Choices where the paper and the shader leave a gap (the header is the
 * contract; these are the details behind it):
 * - Seeds: at level h (64, 32, ..., 1) cell (cx, cy) holds one seed at
 *   ((cx + jx) h, (cy + jy) h); with k = lb_hash4(seed, h, cx, cy) (cx, cy
 *   as two's-complement 64-bit), jx = lb_unit(k), jy = lb_unit(lb_mix64(k)).
 *   The jitter therefore depends on nothing but the job's seed and the
 *   cell, not on the image size or the order of evaluation.
 * - The 3x3 neighbourhood includes cells just outside the image, so the
 *   nearest seed may lie outside it. Nearest is by squared Euclidean
 *   distance in float, scanning rows top to bottom, left to right; ties keep
 *   the first.
 * - A seed's guide is the target's guidance at the pixel containing it. A
 *   seed on a background pixel, or outside the image, has no guidance and
 *   is rejected at that level. (Reading the edge pixel instead, as a
 *   clamp-to-edge texture would, gives chunks whose mapping is off by the
 *   seed's distance from the edge yet passes the threshold: with the
 *   exemplar's own guide as target up to a fifth of the disc came out
 *   shifted for some seeds, where rejecting keeps it exact.) At level 1
 *   everything is accepted; when even the level-1 seed is rejected the
 *   pixel uses u = L(n(p)) and forms a chunk of its own.
 * - A background exemplar pixel (outside the sphere guide's disc) has the
 *   encoded guide (0, 0, 0) in the acceptance test.
 * - Sampling of s is nearest, as in the shader. Voting looks up s at
 *   floor(u(o)) + (p - o): p - o is a whole number of pixels, so this is
 *   floor(u(o) + (p - o)) in exact arithmetic, without float rounding at
 *   pixel borders; the index is then clamped into the exemplar.
 *
 * Cost: the pixels are streamed row by row. A row's foreground pixels try
 * the levels from the coarsest, one level at a time over the whole row
 * (try_level), each stopping at its first accepted one (9 distance tests
 * and one source-guide lookup per level tried); then chunk ids are handed
 * out in raster order as chunks are first met, and row y is voted on
 * ((2r + 1)^2 lookups per pixel) as soon as row y + r has its chunks.
 * The lookups read the exemplar as lb_styleblit_src prepares it once per
 * exemplar (styleblit_src.h: the sphere's guide computed, 8-bit colours in
 * 4 bytes), since at 1024^2 they, not the arithmetic, were the cost.
 * Scratch is O(width x (levels + r)), allocated once per call: seeds live
 * in a three-row ring per level and u in a ring of 2r + 1 rows, so nothing
 * of image size is allocated and the working set stays in cache. */
#include "styleblit.h"
#include "styleblit_src.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "litsphere.h"
#include "rng.h"

#ifdef __SSE2__
#include <emmintrin.h>
#endif

#define SB_NLEVELS 7	/* h = 64, 32, 16, 8, 4, 2, 1 */
#define SB_MAX_RADIUS 64

/* A seed cell: its seed position, L(n(q)) of the target's guidance at the
 * seed (ok = 0 when the seed is outside the image or on the background),
 * its chunk id once some pixel accepted it (-1 before), and the cell row it
 * was computed for, + 2 (0 = empty slot). The seed's guide depends on the
 * seed only, so it is read once per cell, not once per pixel. */
typedef struct sb_cell {
	float x, y;
	float lu, lv;
	int32_t ok;
	int32_t id;
	int32_t stamp;
} sb_cell;

/* One level's cells, kept for three cell rows only: a pixel in cell row cy
 * looks at rows cy - 1 .. cy + 1 and never again once the pixel rows move
 * past them, so a ring of three rows (slot (cy + 1) mod 3) is enough and the
 * seeds are hashed lazily, only for cells a pixel asks about. */
typedef struct sb_level {
	int shift;	/* h = 1 << shift */
	uint64_t hseed;	/* lb_mix64(lb_mix64(seed) ^ h): lb_hash4's start */
	int ncx;	/* cells per row, cx = -1 .. ncx - 2 */
	sb_cell *ring;	/* 3 * ncx */
	/* for the current pixel row: slots of cell rows cy - 1, cy, cy + 1 */
	sb_cell *row[3];
	int32_t stamp[3];
	/* the 3x3 candidates of the cell column last asked about (pixels of a
	 * row in one cell share them) */
	int ci;
	float qx[12], qy[12], lu[9], lv[9];	/* qx, qy padded with +inf */
	int32_t ok[9];
	sb_cell *cand[9];
} sb_level;

/* Everything the per-row passes share. */
typedef struct sb_ctx {
	const lb_styleblit_src *s;
	const lb_guide *tgt;
	const lb_exmap *place;	/* or NULL: L(n) */
	const float *n;
	double threshold;
	int first;	/* first level worth trying */
	uint64_t seed;
	int radius;
	sb_level lv[SB_NLEVELS];
	int32_t next_id;
	int32_t *uv;	/* ring of 2r + 1 rows: floor(u), floor(v) per pixel */
	/* assign_row's row: the pixels still trying levels, and each
	 * pixel's latest u, v and seed cell */
	int *act;
	float *ru, *rv;
	sb_cell **rc;
	/* the foreground pixels' x of each row in the uv ring (2r + 1 rows of
	 * W), and their counts: the vote and the numbering skip the
	 * background, most of a character's frame */
	int *fgx;
	int *nfgx;
	int32_t *chunk_out;
	float *rgb_out;
} sb_ctx;

/* Where the exemplar paints normal n, seen at target pixel (qx, qy):
 * L(n), or with exemplar normals place(n) near (qx, qy) as the exemplar
 * lies over the target. */
static inline void
sb_place(const sb_ctx *ctx, const float *n, float qx, float qy, float *u,
	 float *v)
{
	if (ctx->place != NULL)
		lb_exmap_place_near(ctx->place, n,
				    qx * (float)ctx->s->w / (float)ctx->tgt->w,
				    qy * (float)ctx->s->h / (float)ctx->tgt->h, u, v);
	else
		lb_litsphere_uv(n, ctx->s->w, ctx->s->h, u, v);
}

/* floor(v), clamped into 0..size - 1; NaN goes to 0. */
static inline int
floor_clamp(float v, int size)
{
	if (!(v >= 0.0f))
		return 0;
	if (v >= (float)size)
		return size - 1;
	return (int)v;
}

/* floor(v) as an int, saturated far outside any image so that adding a
 * voting offset cannot overflow; NaN goes to 0. */
static inline int32_t
floor_sat(float v)
{
	if (!(v == v))
		return 0;
	if (v < -16777216.0f)
		return -16777216;
	if (v > 16777216.0f)
		return 16777216;
	return (int32_t)floorf(v);
}

static inline int
clampi(int v, int hi)
{
	return v < 0 ? 0 : v > hi ? hi : v;
}

/* The cell at column index ci (cx = ci - 1) of neighbour row k (cy - 1 + k)
 * of the current pixel row, its seed hashed and its guide read on first
 * use. */
static inline sb_cell *
cell_get(const sb_ctx *ctx, sb_level *lv, int k, int ci, int cy)
{
	sb_cell *c = lv->row[k] + ci;

	if (c->stamp != lv->stamp[k]) {
		const int W = ctx->tgt->w, H = ctx->tgt->h;
		const int h = 1 << lv->shift;
		const int64_t cx = (int64_t)ci - 1, ry = (int64_t)cy - 1 + k;
		/* lb_hash4(seed, h, cx, ry), its first two mixes made once
		 * per level (lv->hseed) */
		uint64_t hk = lb_mix64(lb_mix64(lv->hseed ^ (uint64_t)cx) ^
				       (uint64_t)ry);
		float qx = (float)(((double)cx + lb_unit(hk)) * h);
		float qy = (float)(((double)ry + lb_unit(lb_mix64(hk))) * h);

		c->x = qx;
		c->y = qy;
		c->ok = qx >= 0.0f && qx < (float)W && qy >= 0.0f && qy < (float)H;
		if (c->ok) {
			size_t qi = (size_t)floor_clamp(qy, H) * W +
				    (size_t)floor_clamp(qx, W);

			c->ok = ctx->tgt->alpha[qi] > 0.0f;
			sb_place(ctx, ctx->n + qi * 3, qx, qy, &c->lu, &c->lv);
		}
		c->id = -1;
		c->stamp = lv->stamp[k];
	}
	return c;
}

/* Make the 3x3 cells around cell column ci (cx = ci - 1) of cell row cy
 * lv's candidates, in raster order (j = 3k + d). Stepping one column to
 * the right, as a row's pixels do, keeps the two columns it shares with
 * the last and fetches one. */
static inline void
candidates(const sb_ctx *ctx, sb_level *lv, int ci, int cy)
{
	int d0 = 0;

	if (ci == lv->ci + 1 && lv->ci >= 0) {
		for (int k = 0; k < 3; k++)
			for (int d = 0; d < 2; d++) {
				const int j = k * 3 + d;

				lv->cand[j] = lv->cand[j + 1];
				lv->qx[j] = lv->qx[j + 1];
				lv->qy[j] = lv->qy[j + 1];
				lv->lu[j] = lv->lu[j + 1];
				lv->lv[j] = lv->lv[j + 1];
				lv->ok[j] = lv->ok[j + 1];
			}
		d0 = 2;
	}
	for (int k = 0; k < 3; k++)
		for (int d = d0; d < 3; d++) {
			sb_cell *c = cell_get(ctx, lv, k, ci + d, cy);
			const int j = k * 3 + d;

			lv->cand[j] = c;
			lv->qx[j] = c->x;
			lv->qy[j] = c->y;
			lv->lu[j] = c->lu;
			lv->lv[j] = c->lv;
			lv->ok[j] = c->ok;
		}
	lv->ci = ci;
}

/* The index of the seed (qx[c], qy[c]), c < 9, nearest to (px, py) by
 * squared distance in float, the first of equals: the scan's
 * `dist < best` from c = 0. qx, qy hold 12 floats, the last three +inf
 * (their distance is +inf, never below a finite one). The SSE2 path
 * computes each distance with the same two multiplies and one add, so it
 * picks the same seed. */
static inline int
nearest9(const float *qx, const float *qy, float px, float py)
{
#ifdef __SSE2__
	const __m128 vx = _mm_set1_ps(px), vy = _mm_set1_ps(py);
	__m128 d[3], m;
	unsigned eq;

	for (int k = 0; k < 3; k++) {
		__m128 ex = _mm_sub_ps(_mm_loadu_ps(qx + 4 * k), vx);
		__m128 ey = _mm_sub_ps(_mm_loadu_ps(qy + 4 * k), vy);

		d[k] = _mm_add_ps(_mm_mul_ps(ex, ex), _mm_mul_ps(ey, ey));
	}
	m = _mm_min_ps(_mm_min_ps(d[0], d[1]), d[2]);
	m = _mm_min_ps(m, _mm_shuffle_ps(m, m, _MM_SHUFFLE(2, 3, 0, 1)));
	m = _mm_min_ps(m, _mm_shuffle_ps(m, m, _MM_SHUFFLE(1, 0, 3, 2)));
	eq = (unsigned)_mm_movemask_ps(_mm_cmpeq_ps(d[0], m)) |
	     (unsigned)_mm_movemask_ps(_mm_cmpeq_ps(d[1], m)) << 4 |
	     (unsigned)_mm_movemask_ps(_mm_cmpeq_ps(d[2], m)) << 8;
	return __builtin_ctz(eq);
#else
	int best = 0;
	float bd = INFINITY;

	for (int c = 0; c < 9; c++) {
		float ex = qx[c] - px, ey = qy[c] - py;
		float dist = ex * ex + ey * ey;

		if (dist < bd) {
			bd = dist;
			best = c;
		}
	}
	return best;
#endif
}

static int
check_target(const lb_guide *tgt, const lb_spec *spec, lb_error *err)
{
	if (tgt->w <= 0 || tgt->h <= 0)
		return lb_error_set(err, LB_EINVAL, NULL,
				    "styleblit: target size %dx%d is empty",
				    tgt->w, tgt->h);
	if (spec->blend_radius < 0 || spec->blend_radius > SB_MAX_RADIUS)
		return lb_error_set_id(err, LB_EINVAL, LB_FIELD_ID(blend_radius),
				       "must be an integer in 0..%d", SB_MAX_RADIUS);
	if ((size_t)tgt->w * tgt->h >= (size_t)INT32_MAX)
		return lb_error_set(err, LB_ELIMIT, NULL,
				    "styleblit: target %dx%d has too many pixels for 32-bit chunk ids",
				    tgt->w, tgt->h);
	return 0;
}

/* The whole call's checks, in the order the errors were always given. */
static int
check_args(const lb_image *s, const lb_guide *src, const lb_guide *tgt,
	   const float *n, const lb_spec *spec, const float *rgb_out,
	   lb_error *err)
{
	if (s == NULL || src == NULL || tgt == NULL || n == NULL ||
	    spec == NULL || rgb_out == NULL)
		return lb_error_set(err, LB_EINVAL, NULL,
				    "styleblit: a required argument is NULL");
	if (lb_styleblit_check_source(s, src, err) < 0)
		return -1;
	return check_target(tgt, spec, err);
}

/* One level's try for the pixels of a row still without a chunk (act[0..
 * nact - 1], increasing x): each takes the nearest seed's u and cell into
 * ru, rv, rc and stays in act (compacted in place, order kept) unless the
 * level accepts it; returns how many stay. Level by level over the row
 * rather than pixel by pixel: the pixels' tries are independent, so their
 * latency chains (the sphere's sqrt, the test) overlap, and whether a
 * pixel stays is a count, not a branch that the chunk borders make
 * unpredictable. At the last level every pixel is accepted: by its seed,
 * or, when that seed is rejected, with u = L(n(p)) and rc = NULL (a chunk
 * of its own). */
static int
try_level(sb_ctx *ctx, sb_level *lv, int last, int y, int *act, int nact,
	  float *ru, float *rv, sb_cell **rc)
{
	const int W = ctx->tgt->w, WS = ctx->s->w, HS = ctx->s->h;
	const float *n = ctx->n + (size_t)y * W * 3;
	const float py = (float)y + 0.5f;
	const int cy = y >> lv->shift;
	int m = 0;

	for (int t = 0; t < nact; t++) {
		const int x = act[t];
		const float px = (float)x + 0.5f;
		const float *np = n + (size_t)x * 3;
		const int ci = x >> lv->shift;
		int best;

		if (ci != lv->ci)
			candidates(ctx, lv, ci, cy);
		best = nearest9(lv->qx, lv->qy, px, py);
		if (!lv->ok[best]) {
			if (last) {
				sb_place(ctx, np, px, py, &ru[x], &rv[x]);
				rc[x] = NULL;
			} else {
				act[m++] = x;
			}
			continue;
		}

		const float ux = lv->lu[best] + (px - lv->qx[best]);
		const float uy = lv->lv[best] + (py - lv->qy[best]);

		ru[x] = ux;
		rv[x] = uy;
		rc[x] = lv->cand[best];
		if (last)
			continue;

		/* |G_S - G_T| x 255 with G = (n + 1) / 2; a background
		 * exemplar pixel has G = 0, i.e. counts as n = (-1, -1, -1) */
		float ns[3];

		sb_src_normal(ctx->s, floor_clamp(ux, WS), floor_clamp(uy, HS),
			      ns);

		const float e = fabsf(ns[0] - np[0]) + fabsf(ns[1] - np[1]) +
				fabsf(ns[2] - np[2]);

		act[m] = x;
		m += !((double)(e * 127.5f) < ctx->threshold);
	}
	return m;
}

/* Find the chunk of every foreground pixel of row y, number the chunks in
 * raster order of first appearance, and store floor(u) into the uv
 * ring. */
static void
assign_row(sb_ctx *ctx, int y)
{
	const lb_guide *tgt = ctx->tgt;
	const int W = tgt->w, WS = ctx->s->w, HS = ctx->s->h;
	const float *alpha = tgt->alpha + (size_t)y * W;
	const int slot = y % (2 * ctx->radius + 1);
	int32_t *uv = ctx->uv + (size_t)slot * W * 2;
	int *fgx = ctx->fgx + (size_t)slot * W;
	int nfg = 0;
	int32_t *chunk_out = ctx->chunk_out != NULL ?
			     ctx->chunk_out + (size_t)y * W : NULL;
	int *act = ctx->act;
	float *ru = ctx->ru, *rv = ctx->rv;
	sb_cell **rc = ctx->rc;
	int nact = 0;

	for (int l = 0; l < SB_NLEVELS; l++) {
		sb_level *lv = ctx->lv + l;
		const int cy = y >> lv->shift;

		for (int k = 0; k < 3; k++) {
			lv->row[k] = lv->ring + (size_t)((cy + k) % 3) * lv->ncx;
			lv->stamp[k] = cy + 1 + k;	/* row cy - 1 + k, + 2 */
		}
		lv->ci = -1;	/* no candidates cached */
	}
	for (int x = 0; x < W; x++)
		if (alpha[x] > 0.0f)
			fgx[nfg++] = x;
	ctx->nfgx[slot] = nfg;
	memcpy(act, fgx, sizeof *act * (size_t)nfg);
	nact = nfg;
	for (int l = ctx->first; l < SB_NLEVELS && nact > 0; l++)
		nact = try_level(ctx, ctx->lv + l, l == SB_NLEVELS - 1, y, act,
				 nact, ru, rv, rc);
	if (chunk_out != NULL)
		for (int x = 0; x < W; x++)
			chunk_out[x] = -1;
	for (int t = 0; t < nfg; t++) {
		const int x = fgx[t];
		sb_cell *chunk = rc[x];
		int32_t id;

		if (chunk == NULL) {
			id = ctx->next_id++;
		} else {
			if (chunk->id < 0)
				chunk->id = ctx->next_id++;
			id = chunk->id;
		}
		if (chunk_out != NULL)
			chunk_out[x] = id;
		uv[(size_t)x * 2 + 0] = floor_sat(ru[x]);
		uv[(size_t)x * 2 + 1] = floor_sat(rv[x]);
		sb_src_prefetch_colour(ctx->s, floor_clamp(ru[x], WS),
				       floor_clamp(rv[x], HS));
	}
}

#ifdef __SSE2__
/* vote_row_as's vote of 8-bit colours for the four pixels x .. x + 3 of
 * row y (all foreground, their windows inside the row), four lanes at a
 * time: lane i's sums take the taps in the scalar order, a background tap
 * adding +0.0f instead of nothing (a sum that starts at +0.0f is never
 * -0.0f, so adding +0.0f leaves it as it is) and not counted. The uv of a
 * background tap is read but only into a clamped index whose colour the
 * mask drops (the ring is zeroed at the start). */
static inline void
vote4_eight(const sb_ctx *ctx, int y, int x, int y0, int y1,
	    const int32_t *const *uvrow, float *out)
{
	const lb_styleblit_src *s = ctx->s;
	const int W = ctx->tgt->w, WS = s->w, r = ctx->radius;
	const uint32_t *c8 = s->c8;
	const float *lut8 = s->lut8;
	const __m128i zi = _mm_setzero_si128();
	const __m128i hx = _mm_set1_epi32(WS - 1), hy = _mm_set1_epi32(s->h - 1);
	__m128 a0 = _mm_setzero_ps(), a1 = a0, a2 = a0;
	__m128i cnt = zi;
	float f0[4], f1[4], f2[4];

	for (int oy = y0; oy <= y1; oy++) {
		const float *arow = ctx->tgt->alpha + (size_t)oy * W;
		const int32_t *uv = uvrow[oy - y0];
		const __m128i dy = _mm_set1_epi32(y - oy);

		for (int ox = x - r; ox <= x + r; ox++) {
			const __m128 m = _mm_cmpgt_ps(_mm_loadu_ps(arow + ox),
						      _mm_setzero_ps());
			__m128i A = _mm_loadu_si128((const __m128i *)(uv + (size_t)ox * 2));
			__m128i B = _mm_loadu_si128((const __m128i *)(uv + (size_t)ox * 2 + 4));
			__m128i sx, sy, gt;
			int32_t ix[4], iy[4];
			uint32_t k[4];

			A = _mm_shuffle_epi32(A, _MM_SHUFFLE(3, 1, 2, 0));
			B = _mm_shuffle_epi32(B, _MM_SHUFFLE(3, 1, 2, 0));
			sx = _mm_add_epi32(_mm_unpacklo_epi64(A, B),
					   _mm_set1_epi32(x - ox));
			sy = _mm_add_epi32(_mm_unpackhi_epi64(A, B), dy);
			/* clampi(v, hi) per lane */
			sx = _mm_andnot_si128(_mm_cmplt_epi32(sx, zi), sx);
			gt = _mm_cmpgt_epi32(sx, hx);
			sx = _mm_or_si128(_mm_and_si128(gt, hx), _mm_andnot_si128(gt, sx));
			sy = _mm_andnot_si128(_mm_cmplt_epi32(sy, zi), sy);
			gt = _mm_cmpgt_epi32(sy, hy);
			sy = _mm_or_si128(_mm_and_si128(gt, hy), _mm_andnot_si128(gt, sy));
			_mm_storeu_si128((__m128i *)ix, sx);
			_mm_storeu_si128((__m128i *)iy, sy);
			for (int i = 0; i < 4; i++)
				k[i] = c8[(size_t)iy[i] * WS + ix[i]];
			a0 = _mm_add_ps(a0, _mm_and_ps(m, _mm_setr_ps(
				lut8[k[0] & 255], lut8[k[1] & 255],
				lut8[k[2] & 255], lut8[k[3] & 255])));
			a1 = _mm_add_ps(a1, _mm_and_ps(m, _mm_setr_ps(
				lut8[k[0] >> 8 & 255], lut8[k[1] >> 8 & 255],
				lut8[k[2] >> 8 & 255], lut8[k[3] >> 8 & 255])));
			a2 = _mm_add_ps(a2, _mm_and_ps(m, _mm_setr_ps(
				lut8[k[0] >> 16], lut8[k[1] >> 16],
				lut8[k[2] >> 16], lut8[k[3] >> 16])));
			cnt = _mm_sub_epi32(cnt, _mm_castps_si128(m));
		}
	}
	{
		const __m128 fc = _mm_cvtepi32_ps(cnt);

		_mm_storeu_ps(f0, _mm_div_ps(a0, fc));
		_mm_storeu_ps(f1, _mm_div_ps(a1, fc));
		_mm_storeu_ps(f2, _mm_div_ps(a2, fc));
	}
	for (int i = 0; i < 4; i++) {
		out[i * 3 + 0] = f0[i];
		out[i * 3 + 1] = f1[i];
		out[i * 3 + 2] = f2[i];
	}
}
#endif

/* Row y of rgb(p) = mean over foreground o in the window of s at
 * floor(u(o)) + p - o; rows y - r .. y + r must be in the uv ring. The
 * colours are read from the 8-bit codes (`eight`, a constant in each
 * caller so the tap loop has no test of it) or the float table: the same
 * floats, added in the same order. */
static inline __attribute__((always_inline)) void
vote_row_as(sb_ctx *ctx, int y, int eight)
{
	const lb_guide *tgt = ctx->tgt;
	const lb_styleblit_src *s = ctx->s;
	const uint32_t *c8 = s->c8;
	const float *lut8 = s->lut8;
	const sb_px4 *c = s->c;
	const int W = tgt->w, H = tgt->h, WS = s->w, HS = s->h;
	const int r = ctx->radius;
	const int y0 = y - r < 0 ? 0 : y - r;
	const int y1 = y + r > H - 1 ? H - 1 : y + r;
	const float *alpha = tgt->alpha;

	const int slot = y % (2 * r + 1);
	const int *fgx = ctx->fgx + (size_t)slot * W;
	const int nfg = ctx->nfgx[slot];

	const int32_t *uvrow[2 * SB_MAX_RADIUS + 1];

	/* the window's rows in the ring, found once a row (not with a
	 * division at every pixel) */
	for (int oy = y0; oy <= y1; oy++)
		uvrow[oy - y0] = ctx->uv + (size_t)(oy % (2 * r + 1)) * W * 2;
	/* the background's 0, then the foreground's votes over it */
	memset(ctx->rgb_out + (size_t)y * W * 3, 0, sizeof(float) * 3 * (size_t)W);
	for (int t = 0; t < nfg; t++) {
		const int x = fgx[t];
		const size_t i = (size_t)y * W + x;
		float *out = ctx->rgb_out + i * 3;
		const int x0 = x - r < 0 ? 0 : x - r;
		const int x1 = x + r > W - 1 ? W - 1 : x + r;
		float a0 = 0.0f, a1 = 0.0f, a2 = 0.0f;
		int cnt = 0;

#ifdef __SSE2__
		/* four foreground pixels in a row (fgx increases), their
		 * windows inside the row: the four lanes' vote */
		if (eight && t + 3 < nfg && fgx[t + 3] == x + 3 && x - r >= 0 &&
		    x + 3 + r <= W - 1) {
			vote4_eight(ctx, y, x, y0, y1, uvrow, out);
			t += 3;
			continue;
		}
#endif

		for (int oy = y0; oy <= y1; oy++) {
			const float *arow = alpha + (size_t)oy * W;
			const int32_t *uv = uvrow[oy - y0];

			for (int ox = x0; ox <= x1; ox++) {
				size_t si;
				int sx, sy;

				if (!(arow[ox] > 0.0f))
					continue;
				sx = clampi(uv[(size_t)ox * 2 + 0] + (x - ox), WS - 1);
				sy = clampi(uv[(size_t)ox * 2 + 1] + (y - oy), HS - 1);
				si = (size_t)sy * WS + sx;
				if (eight) {
					const uint32_t k = c8[si];

					a0 += lut8[k & 255];
					a1 += lut8[k >> 8 & 255];
					a2 += lut8[k >> 16];
				} else {
					a0 += c[si].v[0];
					a1 += c[si].v[1];
					a2 += c[si].v[2];
				}
				cnt++;
			}
		}
		/* cnt >= 1: p itself is foreground */
		out[0] = a0 / (float)cnt;
		out[1] = a1 / (float)cnt;
		out[2] = a2 / (float)cnt;
	}
}

static void
vote_row(sb_ctx *ctx, int y)
{
	if (ctx->s->c8 != NULL)
		vote_row_as(ctx, y, 1);
	else
		vote_row_as(ctx, y, 0);
}

static void
free_scratch(sb_ctx *ctx, sb_cell *cells)
{
	free(cells);
	free(ctx->uv);
	free(ctx->act);
	free(ctx->ru);
	free(ctx->rv);
	free(ctx->rc);
	free(ctx->fgx);
	free(ctx->nfgx);
}

int
lb_styleblit(const lb_image *s, const lb_guide *src, const lb_guide *tgt,
	     const float *n, const lb_spec *spec, float *rgb_out,
	     int32_t *chunk_out, lb_error *err)
{
	return lb_styleblit_place(s, src, NULL, tgt, n, spec, rgb_out,
				  chunk_out, err);
}

int
lb_styleblit_place(const lb_image *s, const lb_guide *src,
		   const lb_exmap *place, const lb_guide *tgt, const float *n,
		   const lb_spec *spec, float *rgb_out, int32_t *chunk_out,
		   lb_error *err)
{
	lb_styleblit_src *sp;
	int ret;

	if (check_args(s, src, tgt, n, spec, rgb_out, err) < 0 ||
	    (sp = lb_styleblit_src_new(s, src, err)) == NULL)
		return -1;
	ret = lb_styleblit_run(sp, place, tgt, n, spec, rgb_out, chunk_out,
			       err);
	lb_styleblit_src_free(sp);
	return ret;
}

int
lb_styleblit_run(const lb_styleblit_src *s, const lb_exmap *place,
		 const lb_guide *tgt, const float *n, const lb_spec *spec,
		 float *rgb_out, int32_t *chunk_out, lb_error *err)
{
	sb_ctx ctx;
	size_t ncells = 0, uvbytes, cellbytes;
	sb_cell *cells;

	if (s == NULL || tgt == NULL || n == NULL || spec == NULL ||
	    rgb_out == NULL)
		return lb_error_set(err, LB_EINVAL, NULL,
				    "styleblit: a required argument is NULL");
	if (check_target(tgt, spec, err) < 0)
		return -1;
	memset(&ctx, 0, sizeof ctx);
	ctx.s = s;
	ctx.place = place;
	ctx.tgt = tgt;
	ctx.n = n;
	ctx.threshold = spec->threshold;
	/* errors are >= 0: with a threshold <= 0 (or NaN) only level 1, which
	 * always accepts, can win, so the coarser levels need not be tried */
	ctx.first = spec->threshold > 0.0 ? 0 : SB_NLEVELS - 1;
	ctx.seed = spec->seed;
	ctx.radius = spec->blend_radius;
	ctx.chunk_out = chunk_out;
	ctx.rgb_out = rgb_out;
	for (int l = 0; l < SB_NLEVELS; l++) {
		ctx.lv[l].shift = SB_NLEVELS - 1 - l;
		ctx.lv[l].ncx = ((tgt->w - 1) >> ctx.lv[l].shift) + 3;
		ctx.lv[l].hseed = lb_mix64(lb_mix64(ctx.seed) ^
					   ((uint64_t)1 << ctx.lv[l].shift));
		for (int c = 9; c < 12; c++)
			ctx.lv[l].qx[c] = ctx.lv[l].qy[c] = INFINITY;
		ncells += (size_t)ctx.lv[l].ncx * 3;
	}
	if (lb_size_mul(ncells, 1, sizeof *cells, LB_IMAGE_MAX_BYTES,
			&cellbytes, err) < 0 ||
	    lb_size_mul((size_t)tgt->w * 2, (size_t)(2 * ctx.radius + 1),
			sizeof *ctx.uv, LB_IMAGE_MAX_BYTES, &uvbytes, err) < 0)
		return -1;
	cells = calloc(ncells, sizeof *cells);	/* stamp 0: empty */
	ctx.uv = calloc(1, uvbytes);	/* vote4_eight reads background entries */
	ctx.act = malloc(sizeof *ctx.act * (size_t)tgt->w);
	ctx.ru = malloc(sizeof *ctx.ru * (size_t)tgt->w);
	ctx.rv = malloc(sizeof *ctx.rv * (size_t)tgt->w);
	ctx.rc = malloc(sizeof *ctx.rc * (size_t)tgt->w);
	ctx.fgx = malloc(sizeof *ctx.fgx * (size_t)tgt->w *
			 (size_t)(2 * ctx.radius + 1));
	ctx.nfgx = calloc((size_t)(2 * ctx.radius + 1), sizeof *ctx.nfgx);
	if (cells == NULL || ctx.uv == NULL || ctx.act == NULL ||
	    ctx.ru == NULL || ctx.rv == NULL || ctx.rc == NULL ||
	    ctx.fgx == NULL || ctx.nfgx == NULL) {
		free_scratch(&ctx, cells);
		return lb_error_nomem(err, "styleblit scratch");
	}
	for (size_t l = 0, off = 0; l < SB_NLEVELS; l++) {
		ctx.lv[l].ring = cells + off;
		off += (size_t)ctx.lv[l].ncx * 3;
	}

	/* row y - r is voted on as soon as row y has its chunks: the uv ring
	 * of 2r + 1 rows then holds rows y - 2r .. y, exactly its window */
	for (int y = 0; y < tgt->h + ctx.radius; y++) {
		if (y < tgt->h)
			assign_row(&ctx, y);
		if (y >= ctx.radius)
			vote_row(&ctx, y - ctx.radius);
	}
	free_scratch(&ctx, cells);
	return (int)ctx.next_id;
}
