/* The input checks (core/inspect.c) on generated images, and the
 * premultiplied decode of io/map.c: a straight and a premultiplied fringe
 * told apart and decoded alike, a photograph-like noise image and an
 * exemplar as the map, a normal map as the exemplar, a non-square exemplar,
 * a square one painted as a square. */
#include "testutil.h"

#include <string.h>

#include "core/inspect.h"
#include "io/map.h"
#include "io/png.h"

/* A sphere normal map (RGBA) whose edge is antialiased over 3 pixels:
 * colour (n + 1) / 2, times alpha when `premul`. */
static lb_image *
fringed_sphere(int size, int premul)
{
	lb_image *img = lb_image_new(size, size, 4, NULL);
	double r = size * 0.42, c = size / 2.0;

	assert_non_null(img);
	for (int y = 0; y < size; y++)
		for (int x = 0; x < size; x++) {
			double dx = (x + 0.5 - c) / r, dy = (c - y - 0.5) / r;
			double d = sqrt(dx * dx + dy * dy);
			double a = (r - d * r) / 3.0 + 0.5, nz;
			float *p = img->px + ((size_t)y * size + x) * 4;

			a = a < 0 ? 0 : a > 1 ? 1 : a;
			if (a <= 0)
				continue;
			if (d > 0.999) {
				dx *= 0.999 / d;
				dy *= 0.999 / d;
			}
			nz = sqrt(fmax(0.0, 1 - dx * dx - dy * dy));
			p[0] = (float)((dx + 1) / 2 * (premul ? a : 1));
			p[1] = (float)((dy + 1) / 2 * (premul ? a : 1));
			p[2] = (float)((nz + 1) / 2 * (premul ? a : 1));
			p[3] = (float)a;
		}
	return img;
}

/* A painted lit sphere: warm light from the top left on the inscribed
 * disc (w x h), transparent outside it, or opaque everywhere when `full`. */
static lb_image *
painted(int w, int h, int full)
{
	lb_image *img = lb_image_new(w, h, 4, NULL);

	assert_non_null(img);
	for (int y = 0; y < h; y++)
		for (int x = 0; x < w; x++) {
			double u = (x + 0.5) / w * 2 - 1, v = (y + 0.5) / h * 2 - 1;
			double lit = fmin(1, fmax(0, 0.75 - 0.4 * u - 0.4 * v));
			float *p = img->px + ((size_t)y * w + x) * 4;

			p[0] = (float)(0.9 * lit + 0.05);
			p[1] = (float)(0.5 * lit + 0.1);
			p[2] = (float)(0.3 * lit + 0.15);
			p[3] = full || u * u + v * v <= 1 ? 1.0f : 0.0f;
		}
	return img;
}

static lb_guide *
guide_of(const lb_image *img, int unpremultiply)
{
	lb_guide_conv cv;
	lb_guide *g;

	memset(&cv, 0, sizeof cv);
	cv.unpremultiply = unpremultiply;
	assert_int_equal(lb_guide_check_channels(img->c, NULL), 0);
	g = lb_guide_new(img->w, img->h, NULL);
	assert_non_null(g);
	g->has_alpha = img->c == 4;
	for (int y = 0; y < img->h; y++)
		lb_guide_put_row(g, y, img->px + (size_t)y * img->w * img->c,
				 img->c, &cv);
	lb_guide_index(g);
	return g;
}

/* Decode img as a 16-bit PNG map through io/map.c with guide.alpha `mode`. */
static lb_guide *
decode_png(const lb_image *img, int mode)
{
	lb_raster *r = lb_raster_from_image(img, 16, NULL);
	unsigned char *png = NULL;
	size_t len = 0;
	lb_spec spec;
	char *names[1] = { "map.png" };
	lb_guide *g;

	assert_non_null(r);
	assert_int_equal(lb_png_encode(r, 1, &png, &len, NULL), 0);
	lb_raster_free(r);
	lb_spec_init(&spec);
	spec.normals = names;
	spec.n_normals = 1;
	spec.map_alpha = mode;
	g = lb_map_decode_guide(png, len, 0, &spec, 0, NULL);
	free(png);
	assert_non_null(g);
	return g;
}

/* The largest angle (degrees) between the normals of two guides over the
 * pixels both cover. */
static double
max_angle(const lb_guide *a, const lb_guide *b)
{
	double worst = 0;

	assert_int_equal(a->nfg, b->nfg);
	for (uint32_t k = 0; k < a->nfg; k++) {
		const float *p = a->n + (size_t)a->fg[k] * 3;
		const float *q = b->n + (size_t)a->fg[k] * 3;
		double d = p[0] * q[0] + p[1] * q[1] + p[2] * q[2];
		double ang = acos(fmin(1.0, d)) * 180 / M_PI;

		if (ang > worst) {
			worst = ang;
			if (getenv("TU_DEBUG"))
				fprintf(stderr, "pixel %u alpha %g/%g angle %g\n",
					a->fg[k], a->alpha[a->fg[k]],
					b->alpha[a->fg[k]], ang);
		}
	}
	return worst;
}

static void
test_fringe_told_apart(void **state)
{
	(void)state;
	lb_image *st = fringed_sphere(96, 0), *pm = fringed_sphere(96, 1);
	lb_guide *gs = guide_of(st, 0), *gp = guide_of(pm, 0);

	assert_true(gs->stats.fringe >= LB_INSPECT_MIN_FRINGE);
	assert_int_equal(lb_inspect_alpha(&gs->stats), 0);
	assert_int_equal(lb_inspect_alpha(&gp->stats), 1);
	/* read as straight, the premultiplied fringe is far off */
	assert_true(max_angle(gs, gp) > 20);
	lb_guide_free(gp);
	/* divided by alpha it is the straight map's */
	gp = guide_of(pm, 1);
	assert_true(max_angle(gs, gp) < 0.1);	/* float rounding */
	/* neither is "not normals", so no warning */
	char buf[LB_INSPECT_WARNINGS_MAX];
	assert_int_equal(lb_inspect_map_warnings(gs, buf, sizeof buf), 0);
	assert_int_equal(lb_inspect_map_warnings(gp, buf, sizeof buf), 0);
	lb_guide_free(gs);
	lb_guide_free(gp);
	lb_image_free(st);
	lb_image_free(pm);
}

static void
test_decode_auto(void **state)
{
	(void)state;
	lb_image *st = fringed_sphere(96, 0), *pm = fringed_sphere(96, 1);
	lb_guide *gs = decode_png(st, LB_ALPHA_AUTO);
	lb_guide *ga = decode_png(pm, LB_ALPHA_AUTO);
	lb_guide *gf = decode_png(pm, LB_ALPHA_PREMULTIPLIED);
	lb_guide *gn = decode_png(pm, LB_ALPHA_STRAIGHT);
	lb_guide *gw = decode_png(st, LB_ALPHA_PREMULTIPLIED);

	assert_int_equal(gs->stats.unpremultiplied, 0);
	assert_int_equal(ga->stats.unpremultiplied, 1);
	assert_int_equal(gf->stats.unpremultiplied, 1);
	assert_int_equal(gn->stats.unpremultiplied, 0);
	/* auto and premultiplied decode it as the straight map (16 bits: within 1 degree but at the faintest alpha) */
	assert_true(max_angle(gs, ga) < 2);	/* 16-bit at alpha 0.002 */
	assert_true(max_angle(gs, gf) < 2);
	/* forced straight: as before, the fringe off */
	assert_true(max_angle(gs, gn) > 20);
	/* forcing premultiplied on a straight map bends its fringe */
	assert_true(max_angle(gs, gw) > 20);
	lb_guide_free(gs);
	lb_guide_free(ga);
	lb_guide_free(gf);
	lb_guide_free(gn);
	lb_guide_free(gw);
	lb_image_free(st);
	lb_image_free(pm);
}

static void
test_noise_as_map(void **state)
{
	(void)state;
	lb_image *img = tu_pattern_image(64, 64, 3, 5);
	lb_guide *g = guide_of(img, 0);
	char buf[LB_INSPECT_WARNINGS_MAX];

	assert_true(lb_inspect_off_unit(g) > 0.5);
	assert_int_equal(lb_inspect_map_warnings(g, buf, sizeof buf), 1);
	assert_non_null(strstr(buf, "of its covered pixels decode to vectors whose length is off 1 by more than 0.1"));
	assert_non_null(strstr(buf, "not a normal map"));
	lb_guide_free(g);
	lb_image_free(img);
}

static void
test_exemplar_as_map(void **state)
{
	(void)state;
	lb_image *ex = painted(96, 96, 0);
	lb_guide *g = guide_of(ex, 0);
	char buf[LB_INSPECT_WARNINGS_MAX];

	assert_true(lb_inspect_off_unit(g) > LB_INSPECT_OFF_UNIT_SHARE);
	assert_int_equal(lb_inspect_map_warnings(g, buf, sizeof buf), 1);
	/* the painted sphere is a good exemplar */
	assert_int_equal(lb_inspect_exemplar_warnings(ex, buf, sizeof buf), 0);
	lb_guide_free(g);
	lb_image_free(ex);
}

static void
test_normals_as_exemplar(void **state)
{
	(void)state;
	lb_image *nm = tu_sphere_normals(96, 96, 0.9);
	lb_inspect_exemplar_info in;
	char buf[LB_INSPECT_WARNINGS_MAX];

	lb_inspect_exemplar(nm, &in);
	assert_true(in.unit_share > 0.99);
	assert_true(lb_inspect_exemplar_warnings(nm, buf, sizeof buf) >= 1);
	assert_non_null(strstr(buf, "it looks like a normal map: 100 % of its painted pixels are unit normals"));
	lb_image_free(nm);
}

static void
test_not_square(void **state)
{
	(void)state;
	lb_image *ex = painted(128, 96, 0);
	char buf[LB_INSPECT_WARNINGS_MAX];

	assert_int_equal(lb_inspect_exemplar_warnings(ex, buf, sizeof buf), 1);
	assert_string_equal(buf, "it is 128x96: a lit sphere is square (its sphere is read as the inscribed ellipse, squeezed)");
	lb_image_free(ex);
}

static void
test_square_not_disc(void **state)
{
	(void)state;
	lb_image *ex = painted(96, 96, 1);
	lb_inspect_exemplar_info in;
	char buf[LB_INSPECT_WARNINGS_MAX];

	lb_inspect_exemplar(ex, &in);
	assert_true(in.disc_painted > 0.99 && in.out_painted > 0.99);
	assert_int_equal(lb_inspect_exemplar_warnings(ex, buf, sizeof buf), 1);
	assert_non_null(strstr(buf, "its painted area (alpha above 0.5) is not the inscribed disc: 100 % of the disc and 100 % of the pixels outside it are painted"));
	lb_image_free(ex);
	/* without alpha: a disc on a flat background is one, the same
	 * painting to the corners is not */
	ex = lb_image_new(96, 96, 3, NULL);
	assert_non_null(ex);
	for (int y = 0; y < 96; y++)
		for (int x = 0; x < 96; x++) {
			double u = (x + 0.5) / 48 - 1, v = (y + 0.5) / 48 - 1;
			float *p = ex->px + ((size_t)y * 96 + x) * 3;

			p[0] = p[1] = p[2] = u * u + v * v <= 1 ? 0.6f : 0.1f;
		}
	assert_int_equal(lb_inspect_exemplar_warnings(ex, buf, sizeof buf), 0);
	for (int i = 0; i < 96 * 96 * 3; i++)
		ex->px[i] = 0.8f - 0.5f * (float)(i % (96 * 3)) / (96 * 3);
	assert_int_equal(lb_inspect_exemplar_warnings(ex, buf, sizeof buf), 1);
	assert_non_null(strstr(buf, "(pixels unlike the corners) is not the inscribed disc"));
	lb_image_free(ex);
}

int
main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_fringe_told_apart),
		cmocka_unit_test(test_decode_auto),
		cmocka_unit_test(test_noise_as_map),
		cmocka_unit_test(test_exemplar_as_map),
		cmocka_unit_test(test_normals_as_exemplar),
		cmocka_unit_test(test_not_square),
		cmocka_unit_test(test_square_not_disc),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
