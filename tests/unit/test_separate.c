/* Exemplar preparation: rim fill, Gaussian base, signed detail. */
#include <math.h>

#include "testutil.h"

#include "core/blur.h"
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
		lb_separated *ex = lb_separated_new(img, sigmas[s], &err);

		assert_non_null(ex);
		for (size_t i = 0; i < 37 * 29 * 3; i++) {
			tu_assert_near(ex->base->px[i] + ex->detail->px[i],
					   img->px[i], 1e-6);
			assert_true(lb_q8(ex->base->px[i] + ex->detail->px[i]) ==
				    lb_q8(img->px[i]));
		}
		lb_separated_free(ex);
	}
	lb_image_free(img);
}

/* sigma = 0 leaves the base equal to the exemplar, the detail zero */
static void
test_sigma_zero(void **state)
{
	(void)state;
	lb_image *img = tu_pattern_image(16, 16, 3, 9);
	lb_separated *ex = lb_separated_new(img, 0.0, NULL);

	assert_non_null(ex);
	for (size_t i = 0; i < 16 * 16 * 3; i++) {
		assert_true(ex->base->px[i] == img->px[i]);
		assert_true(ex->detail->px[i] == 0.0f);
	}
	lb_separated_free(ex);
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
	lb_separated *ex;

	/* two opaque pixels: red at (1,2), blue at (7,2); paper elsewhere */
	for (int i = 0; i < 45; i++) {
		img->px[i * 4 + 0] = 0.9f;
		img->px[i * 4 + 1] = 0.9f;
		img->px[i * 4 + 2] = 0.8f;
	}
	float *red = img->px + (2 * 9 + 1) * 4, *blue = img->px + (2 * 9 + 7) * 4;
	red[0] = 1; red[1] = 0; red[2] = 0; red[3] = 1;
	blue[0] = 0; blue[1] = 0; blue[2] = 1; blue[3] = 0.5f;
	ex = lb_separated_new(img, 0.0, NULL);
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
	lb_separated_free(ex);
	lb_image_free(img);
}

static void
test_gray_and_transparent(void **state)
{
	(void)state;
	lb_image *gray = tu_pattern_image(8, 8, 1, 3);
	lb_image *clear = lb_image_new(8, 8, 2, NULL);
	lb_error err;
	lb_separated *ex = lb_separated_new(gray, 0.0, &err);

	assert_non_null(ex);
	for (int i = 0; i < 64; i++)
		assert_true(ex->s->px[i * 3] == gray->px[i] &&
			    ex->s->px[i * 3 + 2] == gray->px[i]);
	lb_separated_free(ex);
	assert_null(lb_separated_new(clear, 0.03, &err));
	assert_int_equal(err.code, LB_EINVAL);
	assert_non_null(strstr(err.msg, "fully transparent"));
	lb_image_free(gray);
	lb_image_free(clear);
}

/* The blur polls its stop: a set flag or a passed deadline stops it
 * (LB_ECANCELED, nothing returned); an unset one changes no bit of the
 * result against the blur without a stop. */
static void
test_blur_until(void **state)
{
	(void)state;
	lb_image *img = tu_pattern_image(64, 48, 3, 3);
	lb_image *a = lb_image_dup(img, NULL), *b = lb_image_dup(img, NULL);
	atomic_int flag = 0;
	lb_cancel never = { &flag, 0.0 }, past = { NULL, 1e-9 };
	lb_error err;
	lb_separated *ex, *ref;

	assert_int_equal(lb_gaussian_blur(a, 5.0, NULL), 0);
	assert_int_equal(lb_gaussian_blur_until(b, 5.0, &never, &err), 0);
	assert_memory_equal(a->px, b->px, sizeof(float) * 64 * 48 * 3);
	ref = lb_separated_new(img, 0.5, NULL);
	ex = lb_separated_new_until(img, 0.5, &never, &err);
	assert_non_null(ref);
	assert_non_null(ex);
	assert_memory_equal(ref->base->px, ex->base->px, sizeof(float) * 64 * 48 * 3);
	assert_memory_equal(ref->detail->px, ex->detail->px,
			    sizeof(float) * 64 * 48 * 3);
	lb_separated_free(ex);
	lb_separated_free(ref);

	assert_int_equal(lb_gaussian_blur_until(b, 5.0, &past, &err), -1);
	assert_int_equal(err.code, LB_ECANCELED);
	assert_string_equal(err.msg, "past its deadline");
	assert_null(lb_separated_new_until(img, 1.0, &past, &err));
	assert_int_equal(err.code, LB_ECANCELED);
	atomic_store(&flag, 1);
	assert_null(lb_separated_new_until(img, 1.0, &never, &err));
	assert_int_equal(err.code, LB_ECANCELED);
	assert_string_equal(err.msg, "canceled");
	/* sigma 0 blurs nothing, so there is nothing to stop */
	ex = lb_separated_new_until(img, 0.0, &never, &err);
	assert_non_null(ex);
	lb_separated_free(ex);
	/* but an exemplar with alpha has its rim filled, which stops too */
	{
		lb_image *rgba = tu_pattern_image(40, 30, 4, 8);

		assert_null(lb_separated_new_until(rgba, 0.0, &past, &err));
		assert_int_equal(err.code, LB_ECANCELED);
		ex = lb_separated_new_until(rgba, 0.0, NULL, &err);
		assert_non_null(ex);
		lb_separated_free(ex);
		lb_image_free(rgba);
	}
	lb_image_free(a);
	lb_image_free(b);
	lb_image_free(img);
}

/* A 3-channel image with structure at every scale: a step, a bright
 * square, and the pattern's noise. */
static lb_image *
structured_image(int w, int h)
{
	lb_image *img = tu_pattern_image(w, h, 3, 11);

	for (int y = 0; y < h; y++)
		for (int x = 0; x < w; x++) {
			float *p = img->px + ((size_t)y * w + x) * 3;

			p[0] = 0.2f * p[0] + (x >= w / 2 ? 0.8f : 0.0f);
			p[1] = 0.2f * p[1] + (x > w / 8 && x < w / 3 && y > h / 5 &&
					      y < h / 2 ? 0.8f : 0.1f);
			p[2] = 0.2f * p[2] + 0.8f * (float)y / h;
		}
	return img;
}

/* Above sigma 0.1 (and 32 pixels) the base is blurred on a smaller copy:
 * within a small fraction of an 8-bit step of the exact Gaussian, at
 * sigma 1 and at 0.3, over the whole image, edges included; at 0.1 and
 * below it is the exact blur, bit for bit. */
static void
test_coarse_blur(void **state)
{
	(void)state;
	const int w = 320, h = 240;
	lb_image *img = structured_image(w, h);
	double sigmas[] = { 1.0, 0.3, 0.12 };

	for (size_t i = 0; i < sizeof sigmas / sizeof sigmas[0]; i++) {
		lb_image *exact = lb_image_dup(img, NULL);
		lb_separated *ex = lb_separated_new(img, sigmas[i], NULL);
		double worst = 0.0;

		assert_non_null(ex);
		assert_int_equal(lb_gaussian_blur(exact, sigmas[i] * w, NULL), 0);
		for (size_t k = 0; k < (size_t)w * h * 3; k++) {
			double d = fabs((double)ex->base->px[k] - exact->px[k]);

			worst = d > worst ? d : worst;
		}
		print_message("sigma %g: coarse base within %.6f of the exact one\n",
			      sigmas[i], worst);
		assert_true(worst < 0.25 / 255.0);
		lb_separated_free(ex);
		lb_image_free(exact);
	}
	{
		lb_image *exact = lb_image_dup(img, NULL);
		lb_separated *ex = lb_separated_new(img, 0.1, NULL);

		assert_non_null(ex);
		assert_int_equal(lb_gaussian_blur(exact, 0.1 * w, NULL), 0);
		assert_memory_equal(ex->base->px, exact->px,
				    sizeof(float) * (size_t)w * h * 3);
		lb_separated_free(ex);
		lb_image_free(exact);
	}
	lb_image_free(img);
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
		cmocka_unit_test(test_blur_until),
		cmocka_unit_test(test_coarse_blur),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
