/* The built-in sample: the painted exemplar is deterministic, a soft-edged
 * disc with brush-stroke detail lit from the upper left; the normal map is a
 * unit-normal character that fills the frame, turns with view_deg and has
 * outward normals at its silhouette. */
#include "testutil.h"

#include "core/sample.h"

/* Mean absolute difference between the RGB of `img` and its 5x5 box blur,
 * over pixels whose whole 5x5 window is fully opaque (alpha 1). A smooth
 * shaded sphere scores ~0.0002 at 256x256; the painted exemplar ~0.024. */
#define DETAIL_MIN 0.01

static double
detail(const lb_image *img)
{
	int w = img->w, h = img->h;
	double sum = 0.0;
	long n = 0;

	for (int y = 2; y < h - 2; y++)
		for (int x = 2; x < w - 2; x++) {
			double box[3] = { 0, 0, 0 };
			int opaque = 1;

			for (int dy = -2; dy <= 2; dy++)
				for (int dx = -2; dx <= 2; dx++) {
					const float *q = img->px +
						((size_t)(y + dy) * w + x + dx) * 4;

					if (q[3] < 1.0f)
						opaque = 0;
					for (int c = 0; c < 3; c++)
						box[c] += q[c] / 25.0;
				}
			if (!opaque)
				continue;
			const float *p = img->px + ((size_t)y * w + x) * 4;

			for (int c = 0; c < 3; c++)
				sum += fabs(p[c] - box[c]);
			n++;
		}
	assert_true(n > 0);
	return sum / (3.0 * n);
}

/* Radius of pixel (x, y)'s centre in the inscribed unit disc of a size^2
 * image. */
static double
disc_r(int size, int x, int y)
{
	double u = (x + 0.5) / size * 2.0 - 1.0, v = 1.0 - (y + 0.5) / size * 2.0;

	return sqrt(u * u + v * v);
}

static void
test_exemplar_deterministic(void **state)
{
	lb_error err;
	lb_image *a = lb_sample_exemplar(96, 7, &err);
	lb_image *b = lb_sample_exemplar(96, 7, &err);
	lb_image *c = lb_sample_exemplar(96, 8, &err);
	size_t n = (size_t)96 * 96 * 4, differ = 0, opaque = 0;
	double mad = 0.0;

	(void)state;
	assert_non_null(a);
	assert_non_null(b);
	assert_non_null(c);
	assert_int_equal(a->w, 96);
	assert_int_equal(a->h, 96);
	assert_int_equal(a->c, 4);
	assert_memory_equal(a->px, b->px, n * sizeof(float));
	for (size_t i = 0; i < n; i += 4)
		if (a->px[i] != c->px[i] || a->px[i + 1] != c->px[i + 1] ||
		    a->px[i + 2] != c->px[i + 2])
			differ++;
	/* another seed repaints the strokes, so most of the disc changes, and
	 * by more than the paper grain alone would (~0.01 vs ~0.04) */
	assert_true(differ > n / 4 / 2);
	for (size_t i = 0; i < n; i += 4) {
		if (a->px[i + 3] < 1.0f)
			continue;
		for (int k = 0; k < 3; k++)
			mad += fabs(a->px[i + k] - c->px[i + k]);
		opaque++;
	}
	assert_true(opaque > 0);
	assert_true(mad / (3.0 * opaque) > 0.02);
	/* alpha is geometry only, the same for every seed */
	for (size_t i = 3; i < n; i += 4)
		assert_true(a->px[i] == c->px[i]);
	lb_image_free(a);
	lb_image_free(b);
	lb_image_free(c);
}

static void
test_exemplar_disc_alpha(void **state)
{
	const int size = 128;
	lb_error err;
	lb_image *img = lb_sample_exemplar(size, 3, &err);
	int rim = 0;

	(void)state;
	assert_non_null(img);
	for (int y = 0; y < size; y++)
		for (int x = 0; x < size; x++) {
			const float *p = img->px + ((size_t)y * size + x) * 4;
			double r = disc_r(size, x, y);

			for (int c = 0; c < 4; c++)
				assert_true(p[c] >= 0.0f && p[c] <= 1.0f);
			if (r > 1.0 + 2.0 / size)
				assert_true(p[3] == 0.0f);
			if (r < 1.0 - 2.0 / size)
				assert_true(p[3] == 1.0f);
			if (p[3] > 0.0f && p[3] < 1.0f)
				rim++;
		}
	/* the antialiased edge: roughly one partly covered pixel per pixel of
	 * circumference (2 pi 64 ~ 400) */
	assert_true(rim > 200);
	/* the corners are paper: transparent, but a light paper colour */
	assert_true(img->px[3] == 0.0f);
	assert_true(img->px[0] > 0.8f && img->px[1] > 0.8f && img->px[2] > 0.7f);
	lb_image_free(img);
}

static void
test_exemplar_has_stroke_detail(void **state)
{
	const int size = 256;
	lb_error err;
	lb_image *img = lb_sample_exemplar(size, 11, &err);
	lb_image *flat = lb_image_new(size, size, 4, &err);
	double d_img, d_flat;

	(void)state;
	assert_non_null(img);
	assert_non_null(flat);
	/* the control: the same disc shaded smoothly (Lambert through a
	 * cool-to-warm mix), which the metric must reject */
	for (int y = 0; y < size; y++)
		for (int x = 0; x < size; x++) {
			float *p = flat->px + ((size_t)y * size + x) * 4;
			double u = (x + 0.5) / size * 2 - 1, v = 1 - (y + 0.5) / size * 2;
			double r2 = u * u + v * v;
			double nz = sqrt(r2 < 1.0 ? 1.0 - r2 : 0.0);
			double l = fmax(0.0, -0.5 * u + 0.62 * v + 0.6 * nz);

			p[0] = (float)(0.1 + 0.85 * l);
			p[1] = (float)(0.1 + 0.8 * l * l);
			p[2] = (float)(0.5 - 0.3 * l);
			p[3] = img->px[((size_t)y * size + x) * 4 + 3];
		}
	d_img = detail(img);
	d_flat = detail(flat);
	assert_true(d_flat < DETAIL_MIN / 10);
	assert_true(d_img > DETAIL_MIN);
	lb_image_free(img);
	lb_image_free(flat);
}

static void
test_exemplar_lit_from_upper_left(void **state)
{
	const int size = 128;
	lb_error err;
	lb_image *img = lb_sample_exemplar(size, 5, &err);
	double ul[3] = { 0, 0, 0 }, lr[3] = { 0, 0, 0 };
	int nul = 0, nlr = 0;

	(void)state;
	assert_non_null(img);
	for (int y = 0; y < size; y++)
		for (int x = 0; x < size; x++) {
			const float *p = img->px + ((size_t)y * size + x) * 4;
			double u = (x + 0.5) / size * 2 - 1, v = 1 - (y + 0.5) / size * 2;
			double *acc;

			if (p[3] < 1.0f || disc_r(size, x, y) < 0.3)
				continue;
			if (u < -0.2 && v > 0.2) {
				acc = ul;
				nul++;
			} else if (u > 0.2 && v < -0.2) {
				acc = lr;
				nlr++;
			} else {
				continue;
			}
			for (int c = 0; c < 3; c++)
				acc[c] += p[c];
		}
	assert_true(nul > 100 && nlr > 100);
	for (int c = 0; c < 3; c++) {
		ul[c] /= nul;
		lr[c] /= nlr;
	}
	/* brighter towards the light, warm light (red over blue) and cool
	 * shadow (blue over red) */
	assert_true(ul[0] + ul[1] + ul[2] > lr[0] + lr[1] + lr[2] + 0.6);
	assert_true(ul[0] > ul[2] + 0.1);
	assert_true(lr[2] > lr[0] + 0.1);
	lb_image_free(img);
}

static void
test_exemplar_refuses_tiny(void **state)
{
	lb_error err;

	(void)state;
	lb_error_clear(&err);
	assert_null(lb_sample_exemplar(4, 1, &err));
	assert_int_equal(err.code, LB_EINVAL);
	assert_non_null(strstr(err.msg, "size 4"));
	lb_error_clear(&err);
	assert_null(lb_sample_exemplar(70000, 1, &err));
	assert_int_not_equal(err.code, LB_OK);
}

/* Decoded normal of pixel i (valid where alpha > 0). */
static void
decode(const lb_image *img, size_t i, double n[3])
{
	for (int c = 0; c < 3; c++)
		n[c] = img->px[i * 4 + c] * 2.0 - 1.0;
}

static double
fg_fraction(const lb_image *img)
{
	size_t n = (size_t)img->w * img->h, fg = 0;

	for (size_t i = 0; i < n; i++)
		if (img->px[i * 4 + 3] > 0.0f)
			fg++;
	return (double)fg / n;
}

static void
test_normals_unit_and_clean_background(void **state)
{
	const int w = 160, h = 128;
	lb_error err;
	lb_image *img = lb_sample_normals(w, h, 0.0, &err);
	size_t fg = 0, partial = 0;

	(void)state;
	assert_non_null(img);
	assert_int_equal(img->w, w);
	assert_int_equal(img->h, h);
	assert_int_equal(img->c, 4);
	for (size_t i = 0; i < (size_t)w * h; i++) {
		const float *p = img->px + i * 4;
		double n[3], len;

		if (p[3] == 0.0f) {
			assert_true(p[0] == 0.0f && p[1] == 0.0f && p[2] == 0.0f);
			continue;
		}
		assert_true(p[3] > 0.0f && p[3] <= 1.0f);
		decode(img, i, n);
		len = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
		assert_true(fabs(len - 1.0) < 1e-3);
		/* seen from the front: no visible normal points away */
		assert_true(n[2] > -0.05);
		fg++;
		if (p[3] < 1.0f)
			partial++;
	}
	assert_true(fg > 0);
	/* antialiased silhouette */
	assert_true(partial > 100);
	lb_image_free(img);
}

static void
test_normals_fill_the_frame(void **state)
{
	lb_error err;

	(void)state;
	for (double v = 0.0; v < 360.0; v += 30.0) {
		lb_image *img = lb_sample_normals(128, 128, v, &err);
		double f;

		assert_non_null(img);
		f = fg_fraction(img);
		/* front and near-front views within the target band; side
		 * views are slimmer but still substantial */
		if (v == 0.0 || v == 30.0 || v == 330.0)
			assert_true(f >= 0.35 && f <= 0.75);
		else
			assert_true(f >= 0.25 && f <= 0.75);
		lb_image_free(img);
	}
}

static void
test_normals_turn_with_view(void **state)
{
	const int s = 96;
	lb_error err;
	lb_image *a = lb_sample_normals(s, s, 0.0, &err);
	lb_image *b = lb_sample_normals(s, s, 30.0, &err);
	lb_image *c = lb_sample_normals(s, s, 0.0, &err);
	lb_image *d = lb_sample_normals(s, s, 360.0, &err);
	size_t differ = 0, n = (size_t)s * s;

	(void)state;
	assert_non_null(a);
	assert_non_null(b);
	assert_non_null(c);
	assert_non_null(d);
	assert_memory_equal(a->px, c->px, n * 4 * sizeof(float));
	assert_memory_equal(a->px, d->px, n * 4 * sizeof(float));
	for (size_t i = 0; i < n * 4; i++)
		if (fabs(a->px[i] - b->px[i]) > 0.02)
			differ++;
	assert_true(differ > n / 10);
	lb_image_free(a);
	lb_image_free(b);
	lb_image_free(c);
	lb_image_free(d);
}

static void
test_normals_point_out_at_silhouette(void **state)
{
	const int w = 128, h = 128;
	lb_error err;
	lb_image *img = lb_sample_normals(w, h, 20.0, &err);
	int rows = 0, left_ok = 0, right_ok = 0;

	(void)state;
	assert_non_null(img);
	for (int y = 0; y < h; y++) {
		int xl = -1, xr = -1;
		double n[3];

		for (int x = 0; x < w; x++)
			if (img->px[((size_t)y * w + x) * 4 + 3] >= 0.5f) {
				if (xl < 0)
					xl = x;
				xr = x;
			}
		if (xl < 0 || xr - xl < 4)
			continue;
		rows++;
		decode(img, (size_t)y * w + xl, n);
		if (n[0] < -0.3)
			left_ok++;
		decode(img, (size_t)y * w + xr, n);
		if (n[0] > 0.3)
			right_ok++;
	}
	assert_true(rows > h / 2);
	assert_true(left_ok >= rows * 95 / 100);
	assert_true(right_ok >= rows * 95 / 100);
	lb_image_free(img);
}

static void
test_normals_front_view_is_mirror_symmetric(void **state)
{
	const int w = 128, h = 112;
	lb_error err;
	lb_image *img = lb_sample_normals(w, h, 0.0, &err);

	(void)state;
	assert_non_null(img);
	for (int y = 0; y < h; y++)
		for (int x = 0; x < w / 2; x++) {
			const float *p = img->px + ((size_t)y * w + x) * 4;
			const float *q = img->px + ((size_t)y * w + (w - 1 - x)) * 4;

			assert_true(fabs(p[3] - q[3]) < 1e-6);
			if (p[3] == 0.0f)
				continue;
			/* nx flips, ny and nz stay */
			assert_true(fabs((p[0] - 0.5) + (q[0] - 0.5)) < 1e-3);
			assert_true(fabs(p[1] - q[1]) < 1e-3);
			assert_true(fabs(p[2] - q[2]) < 1e-3);
		}
	lb_image_free(img);
}

static void
test_normals_refuse_bad_arguments(void **state)
{
	lb_error err;

	(void)state;
	lb_error_clear(&err);
	assert_null(lb_sample_normals(4, 64, 0.0, &err));
	assert_int_equal(err.code, LB_EINVAL);
	assert_non_null(strstr(err.msg, "4x64"));
	lb_error_clear(&err);
	assert_null(lb_sample_normals(64, 64, NAN, &err));
	assert_int_equal(err.code, LB_EINVAL);
	assert_non_null(strstr(err.msg, "view angle"));
	lb_error_clear(&err);
	assert_null(lb_sample_normals(70000, 64, 0.0, &err));
	assert_int_not_equal(err.code, LB_OK);
}

int
main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_exemplar_deterministic),
		cmocka_unit_test(test_exemplar_disc_alpha),
		cmocka_unit_test(test_exemplar_has_stroke_detail),
		cmocka_unit_test(test_exemplar_lit_from_upper_left),
		cmocka_unit_test(test_exemplar_refuses_tiny),
		cmocka_unit_test(test_normals_unit_and_clean_background),
		cmocka_unit_test(test_normals_fill_the_frame),
		cmocka_unit_test(test_normals_turn_with_view),
		cmocka_unit_test(test_normals_point_out_at_silhouette),
		cmocka_unit_test(test_normals_front_view_is_mirror_symmetric),
		cmocka_unit_test(test_normals_refuse_bad_arguments),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
