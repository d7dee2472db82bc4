/* Exemplar preparation: rim fill, Gaussian base, signed detail. */
#include "testutil.h"

#include "core/separate.h"

/* base + detail gives back the (filled) exemplar, for any sigma */
static void
test_base_plus_detail(void **state)
{
	(void)state;
	lb_image *img = tu_pattern_image(37, 29, 3, 5);
	double sigmas[] = { 0.0, 0.01, 0.03, 0.2 };

	for (size_t s = 0; s < sizeof sigmas / sizeof sigmas[0]; s++) {
		lb_error err;
		lb_exemplar *ex = lb_exemplar_new(img, sigmas[s], &err);

		assert_non_null(ex);
		for (size_t i = 0; i < 37 * 29 * 3; i++) {
			tu_assert_near(ex->base->px[i] + ex->detail->px[i],
					   img->px[i], 1e-6);
			assert_true(lb_q8(ex->base->px[i] + ex->detail->px[i]) ==
				    lb_q8(img->px[i]));
		}
		lb_exemplar_free(ex);
	}
	lb_image_free(img);
}

/* sigma = 0 leaves the base equal to the exemplar, the detail zero */
static void
test_sigma_zero(void **state)
{
	(void)state;
	lb_image *img = tu_pattern_image(16, 16, 3, 9);
	lb_exemplar *ex = lb_exemplar_new(img, 0.0, NULL);

	assert_non_null(ex);
	for (size_t i = 0; i < 16 * 16 * 3; i++) {
		assert_true(ex->base->px[i] == img->px[i]);
		assert_true(ex->detail->px[i] == 0.0f);
	}
	lb_exemplar_free(ex);
	lb_image_free(img);
}

/* the blur is a real Gaussian: an impulse spreads to the kernel's shape,
 * keeps its sum, and reaches exactly ceil(3 sigma) pixels */
static void
test_gaussian_impulse(void **state)
{
	(void)state;
	lb_image *img = lb_image_new(41, 41, 1, NULL);
	int r;
	float *k = lb_gaussian_kernel(2.0, &r, NULL);
	double sum = 0;

	assert_int_equal(r, 6);
	img->px[20 * 41 + 20] = 1.0f;
	assert_int_equal(lb_gaussian_blur(img, 2.0, NULL), 0);
	for (int i = 0; i < 41 * 41; i++)
		sum += img->px[i];
	tu_assert_near(sum, 1.0, 1e-5);
	tu_assert_near(img->px[20 * 41 + 20], k[r] * k[r], 1e-7);
	tu_assert_near(img->px[20 * 41 + 26], k[r] * k[0], 1e-9);
	assert_true(img->px[20 * 41 + 27] == 0.0f);
	assert_true(img->px[20 * 41 + 20] > img->px[20 * 41 + 21]);
	free(k);
	lb_image_free(img);
}

/* transparent pixels take the colour of the nearest opaque one */
static void
test_rim_fill(void **state)
{
	(void)state;
	lb_image *img = lb_image_new(9, 5, 4, NULL);
	lb_exemplar *ex;

	/* two opaque pixels: red at (1,2), blue at (7,2); paper elsewhere */
	for (int i = 0; i < 45; i++) {
		img->px[i * 4 + 0] = 0.9f;
		img->px[i * 4 + 1] = 0.9f;
		img->px[i * 4 + 2] = 0.8f;
	}
	float *red = img->px + (2 * 9 + 1) * 4, *blue = img->px + (2 * 9 + 7) * 4;
	red[0] = 1; red[1] = 0; red[2] = 0; red[3] = 1;
	blue[0] = 0; blue[1] = 0; blue[2] = 1; blue[3] = 0.5f;
	ex = lb_exemplar_new(img, 0.0, NULL);
	assert_non_null(ex);
	for (int y = 0; y < 5; y++)
		for (int x = 0; x < 9; x++) {
			const float *p = ex->s->px + (y * 9 + x) * 3;
			double dr = (x - 1) * (x - 1) + (y - 2) * (y - 2);
			double db = (x - 7) * (x - 7) + (y - 2) * (y - 2);

			if (dr < db) {
				assert_true(p[0] == 1.0f && p[2] == 0.0f);
			} else if (db < dr) {
				assert_true(p[0] == 0.0f && p[2] == 1.0f);
			}
			/* never the paper colour */
			assert_true(p[1] == 0.0f);
		}
	lb_exemplar_free(ex);
	lb_image_free(img);
}

static void
test_gray_and_transparent(void **state)
{
	(void)state;
	lb_image *gray = tu_pattern_image(8, 8, 1, 3);
	lb_image *clear = lb_image_new(8, 8, 2, NULL);
	lb_error err;
	lb_exemplar *ex = lb_exemplar_new(gray, 0.0, &err);

	assert_non_null(ex);
	for (int i = 0; i < 64; i++)
		assert_true(ex->s->px[i * 3] == gray->px[i] &&
			    ex->s->px[i * 3 + 2] == gray->px[i]);
	lb_exemplar_free(ex);
	assert_null(lb_exemplar_new(clear, 0.03, &err));
	assert_int_equal(err.code, LB_EINVAL);
	assert_non_null(strstr(err.msg, "fully transparent"));
	lb_image_free(gray);
	lb_image_free(clear);
}

int
main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_base_plus_detail),
		cmocka_unit_test(test_sigma_zero),
		cmocka_unit_test(test_gaussian_impulse),
		cmocka_unit_test(test_rim_fill),
		cmocka_unit_test(test_gray_and_transparent),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
