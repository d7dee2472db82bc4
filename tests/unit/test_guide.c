/* Guides (src/core/guide.c): the normals a map's samples decode to under
 * each convention of the job's guide object (packed or signed, y down,
 * z away, a world-space camera's rotation, premultiplied alpha), what is
 * foreground, the exemplar's sphere, the checks of a map's look and of a
 * position pass, with the messages a user sees. */
#include "testutil.h"

#include "core/guide.h"

#define EPS 1e-6

/* Decode one pixel of c samples with cv into a fresh 1x1 guide. */
static lb_guide *
decode1(const float *v, int c, const lb_guide_conv *cv)
{
	lb_guide *g = lb_guide_new(1, 1, NULL);

	assert_non_null(g);
	g->has_alpha = c == 4;
	lb_guide_put_row(g, 0, v, c, cv);
	lb_guide_index(g);
	return g;
}

static void
assert_normal(const lb_guide *g, size_t i, double x, double y, double z)
{
	tu_assert_near(g->n[i * 3 + 0], x, EPS);
	tu_assert_near(g->n[i * 3 + 1], y, EPS);
	tu_assert_near(g->n[i * 3 + 2], z, EPS);
}

/* A PNG's packed samples: n = 2v - 1, y up, z toward the viewer. */
static void
test_packed(void **state)
{
	const float v[3] = { 0.8f, 0.5f, 0.9f };	/* n = (.6, 0, .8) */
	lb_guide *g;

	(void)state;
	g = decode1(v, 3, NULL);
	assert_int_equal(g->nfg, 1);
	assert_normal(g, 0, 0.6, 0.0, 0.8);
	tu_assert_near(g->alpha[0], 1.0, 0);
	assert_int_equal(g->stats.covered, 1);
	assert_int_equal(g->stats.off_unit, 0);
	lb_guide_free(g);
}

/* Signed samples (an EXR's), y down (DirectX-style), z away, each from
 * the job's guide object through lb_guide_conv_for. */
static void
test_conventions_from_spec(void **state)
{
	const float v[3] = { 0.6f, -0.48f, -0.64f };
	lb_guide_conv cv;
	lb_spec spec;
	lb_guide *g;

	(void)state;
	lb_spec_init(&spec);
	/* auto: float samples are signed, integer ones packed */
	assert_int_equal(lb_guide_conv_for(&spec, 0, 1, &cv, NULL), 0);
	assert_int_equal(cv.signed_values, 1);
	assert_int_equal(lb_guide_conv_for(&spec, 0, 0, &cv, NULL), 0);
	assert_int_equal(cv.signed_values, 0);
	spec.encoding = LB_ENCODING_SIGNED;
	assert_int_equal(lb_guide_conv_for(&spec, 0, 0, &cv, NULL), 0);
	g = decode1(v, 3, &cv);
	assert_normal(g, 0, 0.6, -0.48, -0.64);
	lb_guide_free(g);
	spec.flip_y = 1;	/* guide.y = down */
	assert_int_equal(lb_guide_conv_for(&spec, 0, 0, &cv, NULL), 0);
	g = decode1(v, 3, &cv);
	assert_normal(g, 0, 0.6, 0.48, -0.64);
	lb_guide_free(g);
	spec.flip_z = 1;	/* guide.z = away */
	assert_int_equal(lb_guide_conv_for(&spec, 0, 0, &cv, NULL), 0);
	g = decode1(v, 3, &cv);
	assert_normal(g, 0, 0.6, 0.48, 0.64);
	lb_guide_free(g);
	/* a sample off unit length is renormalised, and counted */
	{
		const float w[3] = { 0.0f, 0.0f, 0.5f };

		g = decode1(w, 3, &cv);
		assert_normal(g, 0, 0.0, 0.0, -1.0);
		assert_int_equal(g->stats.off_unit, 1);
		lb_guide_free(g);
	}
	lb_spec_free(&spec);
}

/* World space: n_view = R^T n with R the camera-to-world rotation, its
 * scale removed; a camera turned 90 degrees about y sees the world's +x
 * as facing it. A matrix without rotation is an error naming it. */
static void
test_rotation(void **state)
{
	/* row-major camera-to-world: rotation about y by +90 deg, scaled
	 * by 2, translated */
	static const double cam[16] = {
		0, 0, 2, 5,
		0, 2, 0, 6,
		-2, 0, 0, 7,
		0, 0, 0, 1,
	};
	const float east[3] = { 1, 0, 0 }, up[3] = { 0, 1, 0 };
	const float north[3] = { 0, 0, 1 };
	lb_guide_conv cv;
	lb_spec spec;
	lb_error err;
	lb_guide *g;

	(void)state;
	lb_spec_init(&spec);
	spec.space = LB_SPACE_WORLD;
	spec.camera = calloc(2, sizeof *spec.camera);
	assert_non_null(spec.camera);
	memcpy(spec.camera[0], cam, sizeof cam);
	spec.n_camera = 1;
	assert_int_equal(lb_guide_conv_for(&spec, 0, 1, &cv, &err), 0);
	assert_int_equal(cv.rotate, 1);
	g = decode1(east, 3, &cv);
	assert_normal(g, 0, 0, 0, 1);
	lb_guide_free(g);
	g = decode1(up, 3, &cv);
	assert_normal(g, 0, 0, 1, 0);
	lb_guide_free(g);
	g = decode1(north, 3, &cv);
	assert_normal(g, 0, -1, 0, 0);
	lb_guide_free(g);

	spec.camera[0][1] = spec.camera[0][5] = spec.camera[0][9] = 0;
	assert_int_equal(lb_guide_conv_for(&spec, 0, 1, &cv, &err), -1);
	assert_string_equal(err.field, "guide.camera");
	assert_string_equal(err.msg,
			    "guide.camera: the matrix has no rotation (column 1 is zero)");
	/* one camera per map: the message names which */
	memcpy(spec.camera[1], cam, sizeof cam);
	spec.n_camera = 2;
	assert_int_equal(lb_guide_conv_for(&spec, 1, 1, &cv, &err), 0);
	assert_int_equal(lb_guide_conv_for(&spec, 0, 1, &cv, &err), -1);
	assert_string_equal(err.msg,
			    "guide.camera[0]: the matrix has no rotation (column 1 is zero)");
	lb_spec_free(&spec);
}

/* Foreground: alpha > 0 with alpha, else any pixel not exactly black (a
 * PNG) or of length > 0.5 (an EXR); fg lists it in raster order. */
static void
test_foreground(void **state)
{
	const float rgba[4 * 4] = {
		0.5f, 0.5f, 1.0f, 0.0f,		/* alpha 0: background */
		0.5f, 0.5f, 1.0f, 1.0f,
		0.5f, 0.5f, 1.0f, 0.5f,		/* half covered */
		0.5f, 0.5f, 1.0f, 2.0f,		/* alpha clamped to 1 */
	};
	const float rgb[3 * 3] = { 0, 0, 0, 0.5f, 0.5f, 1.0f, 0.1f, 0.1f, 0.1f };
	lb_guide_conv exr = { 0 };
	lb_guide *g = lb_guide_new(4, 1, NULL);

	(void)state;
	assert_non_null(g);
	g->has_alpha = 1;
	lb_guide_put_row(g, 0, rgba, 4, NULL);
	lb_guide_index(g);
	assert_int_equal(g->nfg, 3);
	assert_int_equal(g->fg[0], 1);
	assert_int_equal(g->fg[1], 2);
	assert_int_equal(g->fg[2], 3);
	tu_assert_near(g->alpha[2], 0.5, 0);
	tu_assert_near(g->alpha[3], 1.0, 0);
	assert_normal(g, 0, 0, 0, 0);
	assert_normal(g, 2, 0, 0, 1);
	lb_guide_free(g);

	/* RGB, packed: black is background; (.1,.1,.1) decodes to a
	 * vector of length 1.39 pointing away: foreground */
	g = lb_guide_new(3, 1, NULL);
	assert_non_null(g);
	lb_guide_put_row(g, 0, rgb, 3, NULL);
	lb_guide_index(g);
	assert_int_equal(g->nfg, 2);
	assert_int_equal(g->fg[0], 1);
	lb_guide_free(g);

	/* signed RGB (EXR): black and vectors no longer than 0.5 are
	 * background */
	exr.signed_values = 1;
	exr.fg_by_length = 1;
	g = lb_guide_new(3, 1, NULL);
	assert_non_null(g);
	lb_guide_put_row(g, 0, rgb, 3, &exr);
	lb_guide_index(g);
	assert_int_equal(g->nfg, 1);
	assert_int_equal(g->fg[0], 1);
	lb_guide_free(g);
}

/* Premultiplied samples are divided by alpha first. */
static void
test_unpremultiply(void **state)
{
	const float v[4] = { 0.3f, 0.0f, 0.4f, 0.5f };	/* .5 x (.6, 0, .8) */
	lb_guide_conv cv = { 0 };
	lb_guide *g;

	(void)state;
	cv.signed_values = 1;
	cv.unpremultiply = 1;
	g = decode1(v, 4, &cv);
	assert_normal(g, 0, 0.6, 0.0, 0.8);
	tu_assert_near(g->alpha[0], 0.5, 0);
	lb_guide_free(g);
}

/* lb_guide_from_image: a 2x1 RGB image, y flipped; channel counts. */
static void
test_from_image(void **state)
{
	lb_image *img = lb_image_new(2, 1, 3, NULL);
	lb_error err;
	lb_guide *g;

	(void)state;
	assert_non_null(img);
	img->px[0] = 0.5f, img->px[1] = 1.0f, img->px[2] = 0.5f;	/* y up */
	img->px[3] = 0.0f, img->px[4] = 0.0f, img->px[5] = 0.0f;	/* bg */
	g = lb_guide_from_image(img, 1, &err);
	assert_non_null(g);
	assert_int_equal(g->nfg, 1);
	assert_int_equal(g->has_alpha, 0);
	assert_normal(g, 0, 0, -1, 0);
	lb_guide_free(g);
	lb_image_free(img);

	img = lb_image_new(2, 1, 2, NULL);
	assert_non_null(img);
	assert_null(lb_guide_from_image(img, 0, &err));
	assert_string_equal(err.msg,
			    "a normal map needs RGB or RGBA samples, this image has 2 channels");
	lb_image_free(img);
	assert_int_equal(lb_guide_check_channels(1, &err), -1);
	assert_string_equal(err.msg,
			    "a normal map needs RGB or RGBA samples, this image has 1 channel");
	assert_null(lb_guide_new(0, 5, &err));
	assert_string_equal(err.msg,
			    "normal map size 0x5 is outside 1..65535 per side");
}

/* The exemplar's sphere: n = ((x+.5)/w*2-1, 1-(y+.5)/h*2, sqrt(...)) inside
 * the inscribed disc, background outside. */
static void
test_sphere(void **state)
{
	lb_guide *g = lb_guide_sphere(8, 8, NULL);
	double nx = 2.5 / 8 * 2 - 1, ny = 1 - 1.5 / 8 * 2;

	(void)state;
	assert_non_null(g);
	assert_normal(g, 1 * 8 + 2, nx, ny, sqrt(1 - nx * nx - ny * ny));
	tu_assert_near(g->alpha[0], 0, 0);	/* a corner */
	assert_normal(g, 0, 0, 0, 0);
	/* the centre four face the viewer, the first row's middle is lit
	 * from the top */
	assert_true(g->n[(3 * 8 + 3) * 3 + 2] > 0.9f);
	assert_true(g->n[(0 * 8 + 4) * 3 + 1] > 0.8f);
	assert_int_equal(g->nfg, 52);
	lb_guide_free(g);
}

/* What a map's look says of its conventions, and the warning's text. */
static void
test_conventions_check(void **state)
{
	lb_image *img = tu_sphere_normals(48, 48, 0.8);
	lb_guide *ok, *ydown, *zaway;
	lb_guide_conv cv = { 0 };
	char buf[1024];
	lb_spec spec;

	(void)state;
	ok = lb_guide_from_image(img, 0, NULL);
	ydown = lb_guide_from_image(img, 1, NULL);
	assert_non_null(ok);
	assert_non_null(ydown);
	cv.flip_z = 1;
	zaway = lb_guide_new(48, 48, NULL);
	assert_non_null(zaway);
	zaway->has_alpha = 1;
	for (int y = 0; y < 48; y++)
		lb_guide_put_row(zaway, y, img->px + (size_t)y * 48 * 4, 4, &cv);
	lb_guide_index(zaway);
	assert_int_equal(lb_guide_conventions(ok), 0);
	assert_int_equal(lb_guide_conventions(ydown), LB_GUIDE_Y_INWARD);
	assert_int_equal(lb_guide_conventions(zaway), LB_GUIDE_Z_AWAY);
	lb_spec_init(&spec);
	assert_int_equal(lb_guide_warning(LB_GUIDE_Y_INWARD | LB_GUIDE_Z_AWAY,
					  &spec, buf, sizeof buf), 2);
	assert_string_equal(buf,
			    "the normals' y points into the figure at its silhouette: the map looks DirectX-style; set guide.y to down\n"
			    "most normals face away from the viewer (n.z < 0): the map looks like world space without a camera (set guide.space to world and give guide.camera) or like z pointing away (set guide.z to away)");
	lb_spec_free(&spec);
	lb_guide_free(ok);
	lb_guide_free(ydown);
	lb_guide_free(zaway);
	lb_image_free(img);
}

/* A position pass: its size and foreground are checked; silhouette
 * positions are divided by their coverage, uncovered ones take the
 * previous foreground pixel's. */
static void
test_position(void **state)
{
	const float n[4 * 3] = {
		0.5f, 0.5f, 1.0f, 1.0f,
		0.5f, 0.5f, 1.0f, 1.0f,
		0.5f, 0.5f, 1.0f, 1.0f,
	};
	lb_image *pos = lb_image_new(3, 1, 4, NULL), *small;
	lb_guide *g = lb_guide_new(3, 1, NULL);
	lb_error err;
	float box[6];

	(void)state;
	assert_non_null(pos);
	assert_non_null(g);
	g->has_alpha = 1;
	lb_guide_put_row(g, 0, n, 4, NULL);
	lb_guide_index(g);
	assert_int_equal(g->nfg, 3);
	/* (1,2,3) covered; (1,1,1) at half coverage; the third uncovered */
	memcpy(pos->px, (float[12]){ 1, 2, 3, 1, 1, 1, 1, 0.5f, 9, 9, 9, 0 },
	       12 * sizeof(float));
	/* one pixel of three differs: more than 1 % */
	assert_int_equal(lb_guide_set_position(g, pos, &err), -1);
	assert_string_equal(err.msg,
			    "guide.position: its foreground differs from the normal map's in 1 pixels (of 3 covered)");
	pos->px[11] = 1.0f;
	pos->px[8] = pos->px[9] = pos->px[10] = NAN;	/* not finite: kept */
	assert_int_equal(lb_guide_set_position(g, pos, &err), 0);
	tu_assert_near(g->pos[3], 2, EPS);
	tu_assert_near(g->pos[4], 2, EPS);
	tu_assert_near(g->pos[5], 2, EPS);
	tu_assert_near(g->pos[6], 2, EPS);	/* the one before */
	lb_guide_position_box(g, box);
	tu_assert_near(box[0], 1, EPS);
	tu_assert_near(box[5], 3, EPS);
	small = lb_image_new(2, 1, 4, NULL);
	assert_non_null(small);
	assert_int_equal(lb_guide_check_position(g, small, &err), -1);
	assert_string_equal(err.msg,
			    "guide.position: the pass is 2x1, the normal map 3x1");
	lb_image_free(small);
	lb_image_free(pos);
	lb_guide_free(g);
}

int
main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_packed),
		cmocka_unit_test(test_conventions_from_spec),
		cmocka_unit_test(test_rotation),
		cmocka_unit_test(test_foreground),
		cmocka_unit_test(test_unpremultiply),
		cmocka_unit_test(test_from_image),
		cmocka_unit_test(test_sphere),
		cmocka_unit_test(test_conventions_check),
		cmocka_unit_test(test_position),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
