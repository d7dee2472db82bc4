/* The lit-sphere map L(n) and the two sampling rules. */
#include "testutil.h"

#include "core/litsphere.h"

static void
test_uv_values(void **state)
{
	(void)state;
	float u, v;
	const float front[3] = { 0, 0, 1 }, right[3] = { 1, 0, 0 };
	const float up[3] = { 0, 1, 0 }, down[3] = { 0, -1, 0 };

	lb_litsphere_uv(front, 200, 100, &u, &v);
	tu_assert_near(u, 100, 1e-6);
	tu_assert_near(v, 50, 1e-6);
	lb_litsphere_uv(right, 200, 100, &u, &v);
	tu_assert_near(u, 200, 1e-6);
	lb_litsphere_uv(up, 200, 100, &u, &v);
	tu_assert_near(v, 0, 1e-6);
	lb_litsphere_uv(down, 200, 100, &u, &v);
	tu_assert_near(v, 100, 1e-6);
}

static void
test_nearest(void **state)
{
	(void)state;
	lb_image *img = tu_pattern_image(4, 3, 3, 1);
	float rgb[3];

	/* floor, then clamp */
	lb_sample3(img, 2.99f, 1.0f, LB_SAMPLING_NEAREST, rgb);
	assert_true(rgb[0] == img->px[(1 * 4 + 2) * 3]);
	lb_sample3(img, -3.0f, 99.0f, LB_SAMPLING_NEAREST, rgb);
	assert_true(rgb[1] == img->px[(2 * 4 + 0) * 3 + 1]);
	lb_sample3(img, 4.0f, 0.0f, LB_SAMPLING_NEAREST, rgb);
	assert_true(rgb[2] == img->px[(0 * 4 + 3) * 3 + 2]);
	lb_sample3(img, NAN, NAN, LB_SAMPLING_NEAREST, rgb);
	assert_true(rgb[0] == img->px[0]);
	lb_image_free(img);
}

static void
test_bilinear(void **state)
{
	(void)state;
	lb_image *img = tu_pattern_image(4, 3, 3, 2);
	float rgb[3];
	const float *a = img->px + (1 * 4 + 1) * 3, *b = img->px + (1 * 4 + 2) * 3;

	/* at a pixel centre it is that pixel */
	lb_sample3(img, 1.5f, 1.5f, LB_SAMPLING_BILINEAR, rgb);
	tu_assert_near(rgb[0], a[0], 1e-6);
	/* half way between two centres: the mean */
	lb_sample3(img, 2.0f, 1.5f, LB_SAMPLING_BILINEAR, rgb);
	tu_assert_near(rgb[0], 0.5f * (a[0] + b[0]), 1e-6);
	/* clamp-to-edge outside */
	lb_sample3(img, -10.0f, 0.2f, LB_SAMPLING_BILINEAR, rgb);
	tu_assert_near(rgb[2], img->px[2], 1e-6);
	lb_image_free(img);
}

/* a normal facing away maps to the rim, the nearest normal the painting
 * shows (n projected onto n_z = 0), not to its mirror image inside the
 * disc; a detail lookup outside the painted disc is reflected back in */
static void
test_back_facing_and_disc(void **state)
{
	(void)state;
	const float back[3] = { 0.3f, -0.4f, -0.866f }, rim[3] = { 0.6f, -0.8f, 0.0f };
	const float mirror[3] = { 0.3f, -0.4f, 0.866f }, pole[3] = { 0.0f, 0.0f, -1.0f };
	const float disc[3] = { 50.0f, 40.0f, 20.0f }, none[3] = { 0, 0, 0 };
	float u, v, ur, vr, um, vm, x, y;

	lb_litsphere_uv(back, 100, 80, &u, &v);
	lb_litsphere_uv(rim, 100, 80, &ur, &vr);
	lb_litsphere_uv(mirror, 100, 80, &um, &vm);
	tu_assert_near(u, ur, 1e-4);
	tu_assert_near(v, vr, 1e-4);
	tu_assert_near(u, 80.0, 1e-4);	/* 100 (0.6 + 1) / 2 */
	tu_assert_near(v, 72.0, 1e-4);	/* 80 (1 + 0.8) / 2 */
	assert_true(fabsf(um - u) > 10.0f);
	lb_litsphere_uv(pole, 100, 80, &u, &v);	/* no direction: the centre */
	tu_assert_near(u, 50.0, 1e-6);
	tu_assert_near(v, 40.0, 1e-6);
	x = 50.0f + 30.0f, y = 40.0f;	/* 1.5 r out: to 0.5 r */
	lb_disc_reflect(disc, &x, &y);
	tu_assert_near(x, 60.0, 1e-4);
	tu_assert_near(y, 40.0, 1e-4);
	x = 50.0f, y = 40.0f - 50.0f;	/* past 2 r: the centre */
	lb_disc_reflect(disc, &x, &y);
	tu_assert_near(x, 50.0, 1e-4);
	tu_assert_near(y, 40.0, 1e-4);
	x = 61.0f, y = 52.0f;		/* inside: unchanged */
	lb_disc_reflect(disc, &x, &y);
	tu_assert_near(x, 61.0, 0);
	tu_assert_near(y, 52.0, 0);
	x = 500.0f, y = -3.0f;		/* no disc: unchanged */
	lb_disc_reflect(none, &x, &y);
	tu_assert_near(x, 500.0, 0);
}

int
main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_back_facing_and_disc),
		cmocka_unit_test(test_uv_values),
		cmocka_unit_test(test_nearest),
		cmocka_unit_test(test_bilinear),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
