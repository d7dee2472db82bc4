/* The `styleblit` mode: self-transfer, determinism, the two threshold
 * extremes, the background, and voting, checked on the output pixels and
 * chunk ids. */
#include "testutil.h"

#include "core/guide.h"
#include "core/rng.h"
#include "core/spec.h"
#include "core/styleblit.h"
#include "core/styleblit_test.h"

/* A w x h exemplar whose pixel (i, j) is (i / (w-1), j / (h-1), 0.5), so the
 * exemplar pixel an output came from can be read back from its colour. */
static lb_image *
coord_image(int w, int h)
{
	lb_image *img = lb_image_new(w, h, 3, NULL);

	assert_non_null(img);
	for (int j = 0; j < h; j++)
		for (int i = 0; i < w; i++) {
			float *p = img->px + ((size_t)j * w + i) * 3;

			p[0] = (float)i / (float)(w - 1);
			p[1] = (float)j / (float)(h - 1);
			p[2] = 0.5f;
		}
	return img;
}

static void
decode(const float *rgb, int w, int h, int *i, int *j)
{
	*i = (int)lroundf(rgb[0] * (float)(w - 1));
	*j = (int)lroundf(rgb[1] * (float)(h - 1));
}

/* A target guide: the 16-bit sphere normal map of testutil, decoded. */
static lb_guide *
sphere_target(int w, int h, double r)
{
	lb_image *img = tu_sphere_normals(w, h, r);
	lb_guide *g = lb_guide_from_image(img, 0, NULL);

	assert_non_null(g);
	lb_image_free(img);
	return g;
}

typedef struct run {
	float *rgb;
	int32_t *chunk;
	int count;
} run;

static run
render(const lb_image *s, const lb_guide *src, const lb_guide *tgt,
       double threshold, int radius, uint64_t seed)
{
	lb_spec spec;
	lb_error err;
	size_t npx = (size_t)tgt->w * tgt->h;
	run r;

	lb_spec_init(&spec);
	spec.mode = LB_MODE_STYLEBLIT;
	spec.threshold = threshold;
	spec.blend_radius = radius;
	spec.seed = seed;
	r.rgb = malloc(npx * 3 * sizeof(float));
	r.chunk = malloc(npx * sizeof(int32_t));
	assert_non_null(r.rgb);
	assert_non_null(r.chunk);
	lb_error_clear(&err);
	r.count = lb_styleblit(s, src, tgt, tgt->n, &spec, r.rgb, r.chunk, &err);
	if (r.count < 0)
		fail_msg("lb_styleblit failed: %s", err.msg);
	return r;
}

static void
run_free(run *r)
{
	free(r->rgb);
	free(r->chunk);
}

/* (1) The exemplar's own sphere guide as target: every accepted u maps p
 * back onto its own pixel, so the disc is copied unchanged (for any seed,
 * square or not). */
static void
test_self_transfer(void **state)
{
	static const int sizes[][2] = { { 128, 128 }, { 120, 96 } };

	(void)state;
	for (int z = 0; z < 2; z++) {
		const int W = sizes[z][0], H = sizes[z][1];
		lb_guide *src = lb_guide_sphere(W, H, NULL);
		lb_guide *tgt = lb_guide_sphere(W, H, NULL);
		lb_image *s = tu_pattern_image(W, H, 3, 7);

		for (uint64_t seed = 1; seed <= 4; seed++) {
			run r = render(s, src, tgt, 24, 0, seed);
			uint32_t exact = 0;

			for (uint32_t k = 0; k < tgt->nfg; k++) {
				size_t i = tgt->fg[k];

				exact += memcmp(r.rgb + i * 3, s->px + i * 3,
						3 * sizeof(float)) == 0;
			}
			if (exact * 100u < tgt->nfg * 99u)
				fail_msg("%dx%d seed %d: only %u of %u disc pixels copied exactly",
					 W, H, (int)seed, exact, tgt->nfg);
			/* the coarse levels are accepted almost everywhere */
			assert_true(r.count > 0);
			assert_true((uint32_t)r.count < tgt->nfg / 20);
			run_free(&r);
		}
		lb_image_free(s);
		lb_guide_free(src);
		lb_guide_free(tgt);
	}
}

/* (2) Same seed, same bytes; another seed, another chunk layout. */
static void
test_determinism(void **state)
{
	lb_guide *src = lb_guide_sphere(64, 64, NULL);
	lb_guide *tgt = sphere_target(96, 80, 0.9);
	lb_image *s = tu_pattern_image(64, 64, 3, 3);
	size_t npx = (size_t)tgt->w * tgt->h;
	run a, b, c;
	int differ = 0;

	(void)state;
	a = render(s, src, tgt, 24, 1, 42);
	b = render(s, src, tgt, 24, 1, 42);
	c = render(s, src, tgt, 24, 1, 43);
	assert_int_equal(a.count, b.count);
	assert_memory_equal(a.rgb, b.rgb, npx * 3 * sizeof(float));
	assert_memory_equal(a.chunk, b.chunk, npx * sizeof(int32_t));
	for (size_t i = 0; i < npx; i++)
		differ |= a.chunk[i] != c.chunk[i];
	assert_true(differ);
	run_free(&a);
	run_free(&b);
	run_free(&c);
	lb_image_free(s);
	lb_guide_free(src);
	lb_guide_free(tgt);
}

/* The seed of cell (cx, cy) at level h as the implementation documents it:
 * k = lb_hash4(seed, h, cx, cy), jitter (lb_unit(k), lb_unit(lb_mix64(k))). */
static void
level_seed(uint64_t seed, int h, int cx, int cy, float *x, float *y)
{
	uint64_t k = lb_hash4(seed, (uint64_t)h, (uint64_t)(int64_t)cx,
			      (uint64_t)(int64_t)cy);

	*x = (float)(((double)cx + lb_unit(k)) * h);
	*y = (float)(((double)cy + lb_unit(lb_mix64(k))) * h);
}

/* The cell of the nearest of the 3x3 seeds around pixel (x, y) at level h;
 * its position in (sx, sy). */
static void
nearest_seed(uint64_t seed, int h, int x, int y, int *bcx, int *bcy,
	     float *bx, float *by)
{
	float px = x + 0.5f, py = y + 0.5f, bd = INFINITY;
	int cx = x / h, cy = y / h;

	for (int dy = -1; dy <= 1; dy++)
		for (int dx = -1; dx <= 1; dx++) {
			float sx, sy, d;

			level_seed(seed, h, cx + dx, cy + dy, &sx, &sy);
			d = (sx - px) * (sx - px) + (sy - py) * (sy - py);
			if (d < bd) {
				bd = d;
				*bcx = cx + dx;
				*bcy = cy + dy;
				*bx = sx;
				*by = sy;
			}
		}
}

/* (3a) Threshold 0 accepts nothing above level 1. A level-1 chunk is one
 * seed (one per pixel-sized cell) and the pixels that have it as nearest
 * seed, so the chunk count is the number of distinct nearest foreground
 * seeds plus one chunk per pixel whose nearest seed is on the background or
 * outside the image: at most one per foreground pixel (here about 98% of
 * them), and each chunk fits in a 3x3 box. */
static void
test_threshold_zero(void **state)
{
	const uint64_t seed = 5;
	lb_guide *src = lb_guide_sphere(64, 64, NULL);
	lb_guide *tgt = sphere_target(220, 180, 0.85);
	lb_image *s = tu_pattern_image(64, 64, 3, 4);
	const int W = tgt->w, H = tgt->h;
	run r;
	/* expected chunk id per seed cell, -1 before it is met */
	int *cell_id = malloc((size_t)(W + 2) * (H + 2) * sizeof(int));
	int expect = 0;
	int *bx0, *bx1, *by0, *by1;

	(void)state;
	assert_non_null(cell_id);
	for (size_t c = 0; c < (size_t)(W + 2) * (H + 2); c++)
		cell_id[c] = -1;
	r = render(s, src, tgt, 0, 0, seed);

	/* recount from the documented seeds, numbering in raster order */
	for (int y = 0; y < H; y++)
		for (int x = 0; x < W; x++) {
			int bcx = 0, bcy = 0, id;
			float sx = 0, sy = 0;

			if (!(tgt->alpha[(size_t)y * W + x] > 0.0f))
				continue;
			nearest_seed(seed, 1, x, y, &bcx, &bcy, &sx, &sy);
			/* a level-1 seed lies in its own cell's pixel */
			if (bcx < 0 || bcy < 0 || bcx >= W || bcy >= H ||
			    !(tgt->alpha[(size_t)bcy * W + bcx] > 0.0f)) {
				id = expect++;	/* no guidance there: own chunk */
			} else {
				int *c = cell_id + (size_t)(bcy + 1) * (W + 2) + (bcx + 1);

				if (*c < 0)
					*c = expect++;	/* a chunk per seed */
				id = *c;
			}
			assert_int_equal(r.chunk[(size_t)y * W + x], id);
		}
	assert_int_equal(r.count, expect);
	assert_true((uint32_t)r.count <= tgt->nfg);
	assert_true((uint32_t)r.count > tgt->nfg / 2);

	bx0 = malloc(r.count * sizeof(int));
	bx1 = malloc(r.count * sizeof(int));
	by0 = malloc(r.count * sizeof(int));
	by1 = malloc(r.count * sizeof(int));
	assert_non_null(bx0);
	assert_non_null(bx1);
	assert_non_null(by0);
	assert_non_null(by1);
	for (int c = 0; c < r.count; c++) {
		bx0[c] = by0[c] = INT32_MAX;
		bx1[c] = by1[c] = -1;
	}
	for (int y = 0; y < H; y++)
		for (int x = 0; x < W; x++) {
			int c = r.chunk[(size_t)y * W + x];

			if (c < 0)
				continue;
			assert_true(c < r.count);
			bx0[c] = x < bx0[c] ? x : bx0[c];
			bx1[c] = x > bx1[c] ? x : bx1[c];
			by0[c] = y < by0[c] ? y : by0[c];
			by1[c] = y > by1[c] ? y : by1[c];
		}
	for (int c = 0; c < r.count; c++) {
		assert_true(bx1[c] - bx0[c] <= 2);
		assert_true(by1[c] - by0[c] <= 2);
	}
	free(bx0);
	free(bx1);
	free(by0);
	free(by1);
	free(cell_id);
	run_free(&r);
	lb_image_free(s);
	lb_guide_free(src);
	lb_guide_free(tgt);
}

/* On a flat, all-foreground target with threshold 765 every pixel whose
 * level-64 nearest seed lies inside the image takes that seed's chunk: the
 * chunks there are exactly the cells of the documented jittered grid. */
static void
coarse_nearest(uint64_t seed)
{
	const int W = 256, H = 192;
	lb_guide *src = lb_guide_sphere(32, 32, NULL);
	lb_guide *tgt = lb_guide_new(W, H, NULL);
	lb_image *s = tu_pattern_image(32, 32, 3, 2);
	int key_id[6 * 5], id_key[6 * 5 * 64];	/* cells -1..4 x -1..3 */
	int checked = 0;
	run r;

	assert_non_null(tgt);
	for (size_t i = 0; i < (size_t)W * H; i++) {
		tgt->n[i * 3 + 2] = 1.0f;
		tgt->alpha[i] = 1.0f;
	}
	lb_guide_index(tgt);
	r = render(s, src, tgt, 765, 0, seed);
	assert_true(r.count <= (int)(sizeof id_key / sizeof id_key[0]));
	for (int k = 0; k < 6 * 5; k++)
		key_id[k] = -1;
	for (int k = 0; k < r.count; k++)
		id_key[k] = -1;
	for (int y = 0; y < H; y++)
		for (int x = 0; x < W; x++) {
			int bcx = 0, bcy = 0, key, id = r.chunk[(size_t)y * W + x];
			float sx = 0, sy = 0;

			nearest_seed(seed, 64, x, y, &bcx, &bcy, &sx, &sy);
			if (sx < 0 || sy < 0 || sx >= W || sy >= H)
				continue;	/* goes on to finer levels */
			key = (bcy + 1) * 6 + (bcx + 1);
			assert_in_range(id, 0, r.count - 1);
			if (key_id[key] < 0)
				key_id[key] = id;
			if (id_key[id] < 0)
				id_key[id] = key;
			assert_int_equal(key_id[key], id);
			assert_int_equal(id_key[id], key);
			checked++;
		}
	assert_true(checked > W * H / 2);
	run_free(&r);
	lb_image_free(s);
	lb_guide_free(src);
	lb_guide_free(tgt);
}

static void
test_coarse_nearest(void **state)
{
	(void)state;
	for (uint64_t seed = 77; seed < 81; seed++)
		coarse_nearest(seed);
}

/* (3b) Threshold 765 accepts the coarsest level wherever its seed is on the
 * foreground: few chunks, and inside a chunk neighbouring pixels copy
 * neighbouring exemplar pixels (r = 0). */
static void
test_threshold_max(void **state)
{
	const int WS = 256, HS = 256;
	lb_guide *src = lb_guide_sphere(WS, HS, NULL);
	lb_guide *tgt = sphere_target(160, 128, 0.9);
	lb_image *s = coord_image(WS, HS);
	const int W = tgt->w, H = tgt->h;
	run r, r0;
	int pairs = 0, good = 0;

	(void)state;
	r = render(s, src, tgt, 765, 0, 9);
	r0 = render(s, src, tgt, 0, 0, 9);
	assert_true(r.count > 0);
	assert_true((uint32_t)r.count < tgt->nfg / 100);
	assert_true(r.count * 20 < r0.count);
	for (int y = 0; y + 1 < H; y++)
		for (int x = 0; x + 1 < W; x++) {
			size_t i = (size_t)y * W + x;
			int i0, j0, i1, j1;

			if (r.chunk[i] < 0)
				continue;
			decode(r.rgb + i * 3, WS, HS, &i0, &j0);
			if (i0 < 1 || j0 < 1 || i0 > WS - 3 || j0 > HS - 3)
				continue;	/* clamped at the exemplar edge */
			if (r.chunk[i + 1] == r.chunk[i]) {
				decode(r.rgb + (i + 1) * 3, WS, HS, &i1, &j1);
				pairs++;
				good += i1 == i0 + 1 && j1 == j0;
				/* float rounding may move floor(u) by one, never more */
				assert_true(abs(i1 - i0 - 1) <= 1 && abs(j1 - j0) <= 1);
			}
			if (r.chunk[i + W] == r.chunk[i]) {
				decode(r.rgb + (i + W) * 3, WS, HS, &i1, &j1);
				pairs++;
				good += i1 == i0 && j1 == j0 + 1;
				assert_true(abs(i1 - i0) <= 1 && abs(j1 - j0 - 1) <= 1);
			}
		}
	assert_true(pairs > (int)tgt->nfg);
	if (good * 100 < pairs * 99)
		fail_msg("only %d of %d neighbour pairs copy neighbours", good, pairs);
	run_free(&r);
	run_free(&r0);
	lb_image_free(s);
	lb_guide_free(src);
	lb_guide_free(tgt);
}

/* (4) Background pixels are written 0 with chunk -1; chunk ids are 0..count-1
 * in raster order of first appearance. */
static void
test_background(void **state)
{
	lb_guide *src = lb_guide_sphere(48, 48, NULL);
	lb_guide *tgt = sphere_target(64, 48, 0.7);
	lb_image *s = tu_pattern_image(48, 48, 3, 11);
	size_t npx = (size_t)tgt->w * tgt->h;
	float *rgb = malloc(npx * 3 * sizeof(float));
	int32_t *chunk = malloc(npx * sizeof(int32_t));
	lb_spec spec;
	lb_error err;
	int count, next = 0;

	(void)state;
	assert_non_null(rgb);
	assert_non_null(chunk);
	for (size_t i = 0; i < npx * 3; i++)
		rgb[i] = 7.0f;
	for (size_t i = 0; i < npx; i++)
		chunk[i] = 12345;
	lb_spec_init(&spec);
	count = lb_styleblit(s, src, tgt, tgt->n, &spec, rgb, chunk, &err);
	assert_true(count > 0);
	for (size_t i = 0; i < npx; i++) {
		if (tgt->alpha[i] > 0.0f) {
			assert_true(chunk[i] >= 0 && chunk[i] < count);
			assert_true(chunk[i] <= next);
			if (chunk[i] == next)
				next++;
			for (int c = 0; c < 3; c++)
				assert_true(rgb[i * 3 + c] >= 0.0f &&
					    rgb[i * 3 + c] <= 1.0f);
		} else {
			assert_int_equal(chunk[i], -1);
			assert_true(rgb[i * 3 + 0] == 0.0f);
			assert_true(rgb[i * 3 + 1] == 0.0f);
			assert_true(rgb[i * 3 + 2] == 0.0f);
		}
	}
	assert_int_equal(next, count);
	/* chunk_out may be NULL: same count, same pixels */
	{
		float *rgb2 = malloc(npx * 3 * sizeof(float));

		assert_non_null(rgb2);
		assert_int_equal(lb_styleblit(s, src, tgt, tgt->n, &spec, rgb2,
					      NULL, &err), count);
		assert_memory_equal(rgb, rgb2, npx * 3 * sizeof(float));
		free(rgb2);
	}
	free(rgb);
	free(chunk);
	lb_image_free(s);
	lb_guide_free(src);
	lb_guide_free(tgt);
}

/* (5a) A constant exemplar: every vote is equal, so the output is that
 * constant on every foreground pixel, silhouette windows included. */
static void
test_blend_constant(void **state)
{
	lb_guide *src = lb_guide_sphere(40, 40, NULL);
	lb_guide *tgt = sphere_target(50, 44, 0.95);
	lb_image *s = lb_image_new(40, 40, 3, NULL);
	size_t npx = (size_t)tgt->w * tgt->h;

	(void)state;
	assert_non_null(s);
	for (size_t i = 0; i < 40 * 40; i++) {
		s->px[i * 3 + 0] = 0.25f;
		s->px[i * 3 + 1] = 0.5f;
		s->px[i * 3 + 2] = 0.75f;
	}
	for (int radius = 1; radius <= 3; radius += 2) {
		run r = render(s, src, tgt, 24, radius, 3);

		for (size_t i = 0; i < npx; i++) {
			float e0 = 0, e1 = 0, e2 = 0;

			if (tgt->alpha[i] > 0.0f) {
				e0 = 0.25f;
				e1 = 0.5f;
				e2 = 0.75f;
			}
			assert_true(r.rgb[i * 3 + 0] == e0);
			assert_true(r.rgb[i * 3 + 1] == e1);
			assert_true(r.rgb[i * 3 + 2] == e2);
		}
		run_free(&r);
	}
	lb_image_free(s);
	lb_guide_free(src);
	lb_guide_free(tgt);
}

/* (5b) Radius 1 by hand: floor(u(o)) read back from a coordinate exemplar
 * rendered with r = 0, then the mean of the 9 votes s[floor(u(o)) + p - o]
 * of a pattern exemplar, compared with the r = 1 render. */
static void
test_blend_by_hand(void **state)
{
	const int WS = 128, HS = 128;
	lb_guide *src = lb_guide_sphere(WS, HS, NULL);
	lb_guide *tgt = sphere_target(96, 96, 0.9);
	lb_image *cs = coord_image(WS, HS);
	lb_image *ps = tu_pattern_image(WS, HS, 3, 21);
	const int W = tgt->w, H = tgt->h;
	run a, b;
	int checked = 0, blended = 0;

	(void)state;
	a = render(cs, src, tgt, 24, 0, 17);
	b = render(ps, src, tgt, 24, 1, 17);
	assert_int_equal(a.count, b.count);
	assert_memory_equal(a.chunk, b.chunk, (size_t)W * H * sizeof(int32_t));
	for (int y = 1; y + 1 < H; y++)
		for (int x = 1; x + 1 < W; x++) {
			float sum[3] = { 0, 0, 0 }, own[3];
			int ok = 1;

			for (int dy = -1; dy <= 1 && ok; dy++)
				for (int dx = -1; dx <= 1 && ok; dx++) {
					size_t o = (size_t)(y + dy) * W + (x + dx);
					int ui, vj;
					const float *sp;

					if (a.chunk[o] < 0) {
						ok = 0;
						break;
					}
					decode(a.rgb + o * 3, WS, HS, &ui, &vj);
					if (ui < 2 || vj < 2 || ui > WS - 3 || vj > HS - 3) {
						ok = 0;
						break;
					}
					sp = ps->px + ((size_t)(vj - dy) * WS + (ui - dx)) * 3;
					for (int c = 0; c < 3; c++)
						sum[c] += sp[c];
					if (dx == 0 && dy == 0)
						memcpy(own, sp, sizeof own);
				}
			if (!ok)
				continue;
			for (int c = 0; c < 3; c++)
				assert_float_equal(b.rgb[((size_t)y * W + x) * 3 + c],
						   sum[c] / 9.0f, 1e-6);
			blended += memcmp(b.rgb + ((size_t)y * W + x) * 3, own,
					  sizeof own) != 0;
			checked++;
		}
	assert_true(checked > W * H / 3);
	/* the votes are not all one pixel: somewhere the mean differs from
	 * the pixel's own sample (a seam between chunks) */
	assert_true(blended > 0);
	run_free(&a);
	run_free(&b);
	lb_image_free(cs);
	lb_image_free(ps);
	lb_guide_free(src);
	lb_guide_free(tgt);
}

/* A seed on a background pixel is never used, even when the threshold
 * accepts anything: a 2x2 foreground blob with normal n0 in a large empty
 * frame can only take seeds inside the blob (or fall back to L(n(p))), so
 * its pixels copy the exemplar near L(n0) = (0.8 W_S, 0.5 H_S). */
static void
test_background_seeds(void **state)
{
	const int WS = 64, HS = 64;
	lb_guide *src = lb_guide_sphere(WS, HS, NULL);
	lb_guide *tgt = lb_guide_new(128, 128, NULL);
	lb_image *s = coord_image(WS, HS);

	(void)state;
	assert_non_null(tgt);
	for (int y = 70; y < 72; y++)
		for (int x = 50; x < 52; x++) {
			size_t i = (size_t)y * 128 + x;

			tgt->n[i * 3 + 0] = 0.6f;
			tgt->n[i * 3 + 1] = 0.0f;
			tgt->n[i * 3 + 2] = 0.8f;
			tgt->alpha[i] = 1.0f;
		}
	lb_guide_index(tgt);
	for (uint64_t seed = 1; seed <= 8; seed++) {
		run r = render(s, src, tgt, 765, 0, seed);

		assert_true(r.count >= 1 && r.count <= 4);
		for (uint32_t k = 0; k < tgt->nfg; k++) {
			int ui, vj;

			decode(r.rgb + (size_t)tgt->fg[k] * 3, WS, HS, &ui, &vj);
			assert_in_range(ui, 51 - 3, 51 + 3);
			assert_in_range(vj, 32 - 3, 32 + 3);
		}
		run_free(&r);
	}
	lb_image_free(s);
	lb_guide_free(src);
	lb_guide_free(tgt);
}

/* Acceptance reads G_S at floor(u) with the exemplar's background as
 * G = (0, 0, 0): on a flat target (n = (0, 0, 1), G_T = (.5, .5, 1)) a
 * background source pixel differs by 510 > 200, so with threshold 200 every
 * pixel copies a disc pixel whose guide is within the threshold. */
static void
test_source_background(void **state)
{
	const int WS = 32, HS = 32, W = 128, H = 128;
	lb_guide *src = lb_guide_sphere(WS, HS, NULL);
	lb_guide *tgt = lb_guide_new(W, H, NULL);
	lb_image *s = coord_image(WS, HS);
	run r;

	(void)state;
	assert_non_null(tgt);
	for (size_t i = 0; i < (size_t)W * H; i++) {
		tgt->n[i * 3 + 2] = 1.0f;
		tgt->alpha[i] = 1.0f;
	}
	lb_guide_index(tgt);
	r = render(s, src, tgt, 200, 0, 4);
	for (size_t i = 0; i < (size_t)W * H; i++) {
		int ui, vj;
		size_t si;
		const float *ns;
		float e;

		decode(r.rgb + i * 3, WS, HS, &ui, &vj);
		si = (size_t)vj * WS + ui;
		assert_true(src->alpha[si] > 0.0f);
		ns = src->n + si * 3;
		e = (fabsf(ns[0]) + fabsf(ns[1]) + fabsf(ns[2] - 1.0f)) * 127.5f;
		assert_true(e < 200.0f);
	}
	/* coarse chunks are accepted somewhere: not everything is level 1 */
	assert_true((uint32_t)r.count < tgt->nfg / 4);
	run_free(&r);
	lb_image_free(s);
	lb_guide_free(src);
	lb_guide_free(tgt);
}

/* Images smaller than any cell and windows larger than the image: a 1x1
 * exemplar is copied to every foreground pixel. */
static void
test_tiny(void **state)
{
	lb_guide *src = lb_guide_sphere(1, 1, NULL);
	lb_image *s = lb_image_new(1, 1, 3, NULL);

	(void)state;
	assert_non_null(s);
	s->px[0] = 0.125f;
	s->px[1] = 0.25f;
	s->px[2] = 0.5f;
	for (int w = 1; w <= 3; w++) {
		lb_guide *tgt = sphere_target(w, 2, 1.5);

		for (int radius = 0; radius <= 8; radius += 8) {
			run r = render(s, src, tgt, 24, radius, 1);

			assert_true(r.count >= 1 && (uint32_t)r.count <= tgt->nfg);
			for (uint32_t k = 0; k < tgt->nfg; k++) {
				const float *p = r.rgb + (size_t)tgt->fg[k] * 3;

				assert_true(p[0] == 0.125f && p[1] == 0.25f &&
					    p[2] == 0.5f);
			}
			run_free(&r);
		}
		lb_guide_free(tgt);
	}
	lb_image_free(s);
	lb_guide_free(src);
}

/* Bad arguments fail with a message and leave nothing allocated. */
static void
test_errors(void **state)
{
	lb_guide *src = lb_guide_sphere(16, 16, NULL);
	lb_guide *tgt = sphere_target(16, 16, 0.9);
	lb_image *s4 = tu_pattern_image(16, 16, 4, 1);
	lb_image *s8 = tu_pattern_image(8, 16, 3, 1);
	lb_image *s = tu_pattern_image(16, 16, 3, 1);
	float rgb[16 * 16 * 3];
	lb_spec spec;
	lb_error err;

	(void)state;
	lb_spec_init(&spec);
	assert_int_equal(lb_styleblit(s4, src, tgt, tgt->n, &spec, rgb, NULL, &err), -1);
	assert_int_equal(err.code, LB_EINVAL);
	assert_non_null(strstr(err.msg, "3 channels"));
	assert_int_equal(lb_styleblit(s8, src, tgt, tgt->n, &spec, rgb, NULL, &err), -1);
	assert_non_null(strstr(err.msg, "differ in size"));
	spec.blend_radius = -1;
	assert_int_equal(lb_styleblit(s, src, tgt, tgt->n, &spec, rgb, NULL, &err), -1);
	/* the core names the field by id, not by its path (io/field.h) */
	assert_int_equal(err.field_id, LB_FIELD_ID(blend_radius));
	assert_string_equal(err.field, "");
	assert_non_null(strstr(err.msg, "must be an integer in 0.."));
	assert_null(strstr(err.msg, "params."));
	lb_image_free(s);
	lb_image_free(s4);
	lb_image_free(s8);
	lb_guide_free(src);
	lb_guide_free(tgt);
}

/* The prepared exemplar's fast paths (the plain sphere guide
 * computed from the pixel, 8-bit colours through k / 255.0f) give the
 * frames of its tables, bit for bit: colours and chunk ids at every
 * threshold from 0 to the maximum, voting radii 0..3 and two seeds, on a
 * target larger than the exemplar and not square. A guide off the sphere
 * by one bit, or a colour off 8 bits, falls back to the tables. */
static void
test_fast_paths(void **state)
{
	const int W = 61, H = 53, TW = 90, TH = 77;
	const double thresholds[] = { 0, 5, 24, 60, 200, 765 };
	lb_image *s8 = lb_image_new(W, H, 3, NULL), *sf = coord_image(W, H);
	lb_guide *src = lb_guide_sphere(W, H, NULL), *tgt = sphere_target(TW, TH, 0.45);
	size_t npx = (size_t)TW * TH;
	float *rgb[2];
	int32_t *chunk[2];
	lb_styleblit_src *sp[2];
	lb_error err;
	lb_spec spec;

	(void)state;
	assert_non_null(s8);
	assert_non_null(src);
	for (size_t i = 0; i < (size_t)W * H * 3; i++)
		s8->px[i] = (float)(lb_mix64(i + 1) % 256) / 255.0f;
	lb_error_clear(&err);
	sp[0] = lb_styleblit_src_new(s8, src, &err);
	sp[1] = lb_styleblit_src_new_paths(s8, src, 0, &err);
	assert_non_null(sp[0]);
	assert_non_null(sp[1]);
	assert_int_equal(lb_styleblit_src_paths(sp[0]), LB_SB_SPHERE | LB_SB_EIGHT);
	assert_int_equal(lb_styleblit_src_paths(sp[1]), 0);
	for (int k = 0; k < 2; k++) {
		rgb[k] = malloc(npx * 3 * sizeof(float));
		chunk[k] = malloc(npx * sizeof(int32_t));
		assert_non_null(rgb[k]);
		assert_non_null(chunk[k]);
	}
	lb_spec_init(&spec);
	spec.mode = LB_MODE_STYLEBLIT;
	for (size_t t = 0; t < sizeof thresholds / sizeof *thresholds; t++)
		for (int r = 0; r <= 3; r++)
			for (uint64_t seed = 1; seed <= 99; seed += 98) {
				int count[2];

				spec.threshold = thresholds[t];
				spec.blend_radius = r;
				spec.seed = seed;
				for (int k = 0; k < 2; k++) {
					memset(rgb[k], 0x55, npx * 3 * sizeof(float));
					count[k] = lb_styleblit_run(sp[k], NULL, tgt, tgt->n,
								    &spec, rgb[k], chunk[k], &err);
					assert_true(count[k] > 0);
				}
				assert_int_equal(count[0], count[1]);
				assert_memory_equal(rgb[0], rgb[1], npx * 3 * sizeof(float));
				assert_memory_equal(chunk[0], chunk[1], npx * sizeof(int32_t));
			}
	for (int k = 0; k < 2; k++)
		lb_styleblit_src_free(sp[k]);

	/* not 8-bit: i / 60 is no k / 255.0f for most i */
	sp[0] = lb_styleblit_src_new(sf, src, &err);
	assert_non_null(sp[0]);
	assert_int_equal(lb_styleblit_src_paths(sp[0]), LB_SB_SPHERE);
	lb_styleblit_src_free(sp[0]);
	/* one normal off by one ulp: not the plain sphere */
	{
		size_t i = (size_t)(H / 2) * W + W / 3;
		uint32_t bits;

		memcpy(&bits, &src->n[i * 3 + 2], sizeof bits);
		bits ^= 1;
		memcpy(&src->n[i * 3 + 2], &bits, sizeof bits);
	}
	sp[0] = lb_styleblit_src_new(s8, src, &err);
	assert_non_null(sp[0]);
	assert_int_equal(lb_styleblit_src_paths(sp[0]), LB_SB_EIGHT);
	lb_styleblit_src_free(sp[0]);
	for (int k = 0; k < 2; k++) {
		free(rgb[k]);
		free(chunk[k]);
	}
	lb_image_free(s8);
	lb_image_free(sf);
	lb_guide_free(src);
	lb_guide_free(tgt);
}

int
main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_self_transfer),
		cmocka_unit_test(test_determinism),
		cmocka_unit_test(test_threshold_zero),
		cmocka_unit_test(test_coarse_nearest),
		cmocka_unit_test(test_threshold_max),
		cmocka_unit_test(test_background),
		cmocka_unit_test(test_blend_constant),
		cmocka_unit_test(test_blend_by_hand),
		cmocka_unit_test(test_background_seeds),
		cmocka_unit_test(test_source_background),
		cmocka_unit_test(test_tiny),
		cmocka_unit_test(test_errors),
		cmocka_unit_test(test_fast_paths),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
