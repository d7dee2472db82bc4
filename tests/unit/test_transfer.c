/* The per-pixel transfer (src/core/transfer.c): from a known exemplar and
 * guidance, the output pixels of the litsphere and multilayer modes (the
 * base at L(n), the detail at the cluster's offset plus alpha times the
 * pixel), the guidance rotated by R, the layers' alpha, and the fixed-point
 * path against the float one. */
#include "testutil.h"

#include "core/guide.h"
#include "core/layers.h"
#include "core/separate.h"
#include "core/transfer.h"

#define W 8
#define H 8

/* The blue of the exemplar at pixel (i, j): one value a pixel. */
static float
blue(int i, int j)
{
	return (i + W * j + 0.5f) / (W * H);
}

/* An exemplar whose pixel (i, j) of s is ((i + .5) / W, (j + .5) / H,
 * blue(i, j)), its base (.5, .5, blue(i, j)), so that detail = s - base =
 * ((i + .5) / W - .5, (j + .5) / H - .5, 0): a final pixel's red and
 * green tell the detail texel it read, its blue the base texel. No disc:
 * nothing is reflected. */
static lb_separated *
coord_exemplar(void)
{
	lb_separated *ex = calloc(1, sizeof *ex);

	assert_non_null(ex);
	ex->s = lb_image_new(W, H, 3, NULL);
	ex->base = lb_image_new(W, H, 3, NULL);
	ex->detail = lb_image_new(W, H, 3, NULL);
	assert_non_null(ex->s);
	assert_non_null(ex->base);
	assert_non_null(ex->detail);
	for (int j = 0; j < H; j++)
		for (int i = 0; i < W; i++) {
			size_t p = ((size_t)j * W + i) * 3;

			ex->s->px[p + 0] = (i + 0.5f) / W;
			ex->s->px[p + 1] = (j + 0.5f) / H;
			ex->s->px[p + 2] = blue(i, j);
			ex->base->px[p + 0] = 0.5f;
			ex->base->px[p + 1] = 0.5f;
			ex->base->px[p + 2] = blue(i, j);
			for (int c = 0; c < 3; c++)
				ex->detail->px[p + c] = ex->s->px[p + c] -
							ex->base->px[p + c];
		}
	return ex;
}

/* lb_q8 of blue(i, j) */
static int
B(int i, int j)
{
	return lb_q8(blue(i, j));
}

/* A 3x1 target: normals (0, 0, 1), (.6, 0, .8), (0, -.6, .8); the last
 * half covered. */
static lb_guide *
target(void)
{
	lb_guide *g = lb_guide_new(3, 1, NULL);
	static const float n[9] = { 0, 0, 1, 0.6f, 0, 0.8f, 0, -0.6f, 0.8f };

	assert_non_null(g);
	memcpy(g->n, n, sizeof n);
	g->alpha[0] = g->alpha[1] = 1.0f;
	g->alpha[2] = 0.5f;
	lb_guide_index(g);
	return g;
}

typedef struct out {
	lb_raster *layer[LB_NLAYERS];
} out;

static void
out_new(out *o, int w, unsigned which)
{
	memset(o, 0, sizeof *o);
	for (int l = 0; l < LB_NLAYERS; l++)
		if (which & LB_LAYER_BIT(l)) {
			o->layer[l] = lb_raster_new(w, 1, 4, 8, NULL);
			assert_non_null(o->layer[l]);
		}
}

static void
out_free(out *o)
{
	for (int l = 0; l < LB_NLAYERS; l++)
		lb_raster_free(o->layer[l]);
}

static void
assert_px(const lb_raster *r, int x, int R_, int G, int B, int A)
{
	const unsigned char *p = r->data + (size_t)x * 4;

	if (p[0] != R_ || p[1] != G || p[2] != B || p[3] != A)
		fail_msg("pixel %d is (%d, %d, %d, %d), expected (%d, %d, %d, %d)",
			 x, p[0], p[1], p[2], p[3], R_, G, B, A);
}

/* assert_px within 1 of each sample (a value computed in float that may
 * round either way) */
static void
assert_px_near(const lb_raster *r, int x, int R_, int G, int B, int A)
{
	const unsigned char *p = r->data + (size_t)x * 4;

	if (abs(p[0] - R_) > 1 || abs(p[1] - G) > 1 || abs(p[2] - B) > 1 ||
	    p[3] != A)
		fail_msg("pixel %d is (%d, %d, %d, %d), expected (%d, %d, %d, %d) +- 1",
			 x, p[0], p[1], p[2], p[3], R_, G, B, A);
}

/* lb_q8 of the exemplar coordinate (i + .5) / n */
static int
q(int i, int n)
{
	return lb_q8((i + 0.5f) / (float)n);
}

/* litsphere: T = S at L(n) = (W (nx + 1) / 2, H (1 - ny) / 2), nearest:
 * (0,0,1) reads pixel (4, 4), (.6,0,.8) pixel (6, 4), (0,-.6,.8) (4, 6). */
static void
test_litsphere(void **state)
{
	lb_separated *ex = coord_exemplar();
	lb_guide *g = target();
	lb_transfer t = { 0 };
	out o;

	(void)state;
	out_new(&o, 3, LB_LAYER_BIT(LB_LAYER_FINAL));
	t.ex = ex;
	t.sampling = LB_SAMPLING_NEAREST;
	t.litsphere = 1;
	t.g = g;
	t.n = g->n;
	lb_transfer_run(&t, o.layer);
	assert_px(o.layer[LB_LAYER_FINAL], 0, q(4, W), q(4, H), B(4, 4), 255);
	assert_px(o.layer[LB_LAYER_FINAL], 1, q(6, W), q(4, H), B(6, 4), 255);
	assert_px(o.layer[LB_LAYER_FINAL], 2, q(4, W), q(6, H), B(4, 6), 128);
	out_free(&o);
	lb_guide_free(g);
	lb_separated_free(ex);
}

/* multilayer: final = base at L(n) + detail at uc[c] + alpha (x + .5,
 * y + .5); with cluster 0 at uc = (1, 2) and alpha 2, pixel x of row 0
 * reads the detail at (2 x + 2, 3). The base layer is the base alone, the
 * detail layer the detail + 0.5. */
static void
test_multilayer(void **state)
{
	lb_separated *ex = coord_exemplar();
	lb_guide *g = target();
	static const int32_t labels[3] = { 0, 0, 0 };
	static const float uc[2] = { 1.0f, 2.0f };
	lb_transfer t = { 0 };
	out o;

	(void)state;
	out_new(&o, 3, LB_LAYER_BIT(LB_LAYER_FINAL) | LB_LAYER_BIT(LB_LAYER_BASE) |
		       LB_LAYER_BIT(LB_LAYER_DETAIL));
	t.ex = ex;
	t.sampling = LB_SAMPLING_NEAREST;
	t.alpha = 2.0f;
	t.g = g;
	t.n = g->n;
	t.labels = labels;
	t.uc = uc;
	lb_transfer_run(&t, o.layer);
	/* pixel 1: the base at L(n) = (6.4, 4), the detail at column 4,
	 * row 3 */
	assert_px(o.layer[LB_LAYER_FINAL], 1, q(4, W), q(3, H), B(6, 4), 255);
	assert_px(o.layer[LB_LAYER_BASE], 1, 128, 128, B(6, 4), 255);
	assert_px(o.layer[LB_LAYER_DETAIL], 1, q(4, W), q(3, H), 128, 255);
	/* pixel 0: detail column 2, base (4, 4); pixel 2: detail column 6,
	 * base (4, 6.4), half covered */
	assert_px(o.layer[LB_LAYER_FINAL], 0, q(2, W), q(3, H), B(4, 4), 255);
	assert_px(o.layer[LB_LAYER_FINAL], 2, q(6, W), q(3, H), B(4, 6), 128);
	out_free(&o);
	lb_guide_free(g);
	lb_separated_free(ex);
}

/* R rotates the guidance: normalise(R n); the guidance layer is
 * (n + 1) / 2, and L(n) reads the rotated normal. R turns x into z and
 * z into -x (90 degrees about y), scaled by 3 (undone). */
static void
test_rotation(void **state)
{
	lb_separated *ex = coord_exemplar();
	lb_guide *g = target();
	static const float R[9] = { 0, 0, -3, 0, 3, 0, 3, 0, 0 };
	lb_transfer t = { 0 };
	out o;

	(void)state;
	out_new(&o, 3, LB_LAYER_BIT(LB_LAYER_FINAL) |
		       LB_LAYER_BIT(LB_LAYER_GUIDANCE));
	t.ex = ex;
	t.sampling = LB_SAMPLING_NEAREST;
	t.litsphere = 1;
	t.g = g;
	t.n = g->n;
	t.R = R;
	lb_transfer_run(&t, o.layer);
	/* (0,0,1) -> (-1,0,0): guidance (0, .5, .5); L = (0, 4) */
	assert_px(o.layer[LB_LAYER_GUIDANCE], 0, 0, 128, 128, 255);
	assert_px(o.layer[LB_LAYER_FINAL], 0, q(0, W), q(4, H), B(0, 4), 255);
	/* (.6,0,.8) -> (-.8, 0, .6): L = (8 x .2 / 2, 4) = (0.8, 4) */
	assert_px_near(o.layer[LB_LAYER_GUIDANCE], 1, 26, 128, 204, 255);
	assert_px(o.layer[LB_LAYER_FINAL], 1, q(0, W), q(4, H), B(0, 4), 255);
	out_free(&o);
	lb_guide_free(g);
	lb_separated_free(ex);
}

/* The fixed-point path (packed texels, nearest, 8 bits) writes what the
 * float one does, with and without a packed foreground, on a sphere of
 * every normal and two clusters; self-reconstruction: base + detail of
 * the packed texels is the exemplar's 8-bit value. */
static void
test_fixed_point_matches_float(void **state)
{
	lb_separated *ex = coord_exemplar();
	lb_image *img = tu_sphere_normals(37, 23, 0.9);
	lb_guide *g = lb_guide_from_image(img, 0, NULL);
	static const float uc[4] = { 0.5f, 1.0f, -3.0f, 2.5f };
	static const float R[9] = { 0.8f, 0, 0.6f, 0, 1, 0, -0.6f, 0, 0.8f };
	unsigned all = LB_LAYER_BIT(LB_LAYER_FINAL) | LB_LAYER_BIT(LB_LAYER_BASE) |
		       LB_LAYER_BIT(LB_LAYER_DETAIL) |
		       LB_LAYER_BIT(LB_LAYER_GUIDANCE);
	int32_t *labels;
	lb_texels *tex;
	lb_fgpel *pack;
	lb_error err;

	(void)state;
	assert_non_null(g);
	labels = calloc((size_t)g->w * g->h, sizeof *labels);
	assert_non_null(labels);
	for (uint32_t j = 0; j < g->nfg; j++)
		labels[g->fg[j]] = (int32_t)(j % 2);
	tex = lb_texels_new(ex, 0, &err);
	assert_non_null(tex);
	for (size_t i = 0; i < (size_t)W * H; i++)
		for (int c = 0; c < 3; c++) {
			int v = tex->base[i * 4 + c] + tex->detail[i * 4 + c];

			assert_int_equal((v + 64) >> 7, lb_q8(ex->s->px[i * 3 + c]));
		}
	pack = lb_fgpack_new(g, g->n, labels, &err);
	assert_non_null(pack);
	for (int variant = 0; variant < 4; variant++) {
		lb_transfer t = { 0 };
		out f, x;

		out_new(&f, g->w * g->h, all);
		out_new(&x, g->w * g->h, all);
		t.ex = ex;
		t.sampling = LB_SAMPLING_NEAREST;
		t.alpha = 1.5f;
		t.g = g;
		t.n = g->n;
		t.R = variant & 1 ? R : NULL;
		t.labels = labels;
		t.uc = uc;
		/* rasters as one row of the guide's pixels */
		lb_transfer_run(&t, f.layer);
		t.tex = tex;
		t.pack = variant & 2 ? pack : NULL;
		lb_transfer_run(&t, x.layer);
		for (int l = 0; l < LB_NLAYERS; l++) {
			if (f.layer[l] == NULL)
				continue;
			for (size_t i = 0; i < (size_t)g->w * g->h * 4; i++)
				if (abs(f.layer[l]->data[i] - x.layer[l]->data[i]) >
				    (l == LB_LAYER_GUIDANCE ? 0 : 1))
					fail_msg("variant %d, layer %d, sample %zu: float %d, fixed %d",
						 variant, l, i, f.layer[l]->data[i],
						 x.layer[l]->data[i]);
		}
		out_free(&f);
		out_free(&x);
	}
	free(pack);
	lb_texels_free(tex);
	free(labels);
	lb_guide_free(g);
	lb_image_free(img);
	lb_separated_free(ex);
}

int
main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_litsphere),
		cmocka_unit_test(test_multilayer),
		cmocka_unit_test(test_rotation),
		cmocka_unit_test(test_fixed_point_matches_float),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
