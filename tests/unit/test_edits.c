/* Guidance edits: local pseudo-light, posterize, smooth. */
#include "testutil.h"

#include "core/edits.h"
#include "core/lighting.h"

static float *
copy_n(const lb_guide *g)
{
	float *n = malloc(sizeof(float) * 3 * (size_t)g->w * g->h);

	memcpy(n, g->n, sizeof(float) * 3 * (size_t)g->w * g->h);
	return n;
}

/* inside the radius normals lean towards dir by (1 - (r/R)^2)^2, outside
 * they stay */
static void
test_local(void **state)
{
	(void)state;
	lb_guide *g = tu_bumpy_guide(100, 100);
	float *n = copy_n(g);
	lb_local_op op = { .x = 0.3, .y = 0.4, .radius = 0.1, .strength = 2.0,
			   .dir = { 1, 0, 0 } };
	size_t c = 40 * 100 + 30, far = 40 * 100 + 60, mid = 40 * 100 + 35;

	lb_edit_local(g, n, &op, 1);
	/* centre pixel (30.5, 40.5) is 0.5 px from (30, 40): w ~ 0.995 */
	double r2 = (0.5 * 0.5 + 0.5 * 0.5) / 100.0, w = 2.0 * (1 - r2) * (1 - r2);
	double x = g->n[c * 3] + w, y = g->n[c * 3 + 1], z = g->n[c * 3 + 2];
	double len = sqrt(x * x + y * y + z * z);
	tu_assert_near(n[c * 3], x / len, 1e-5);
	tu_assert_near(n[c * 3 + 2], z / len, 1e-5);
	assert_true(n[mid * 3] > g->n[mid * 3]);
	assert_memory_equal(n + far * 3, g->n + far * 3, sizeof(float) * 3);
	free(n);
	lb_guide_free(g);
}

/* posterize K: at most K distinct unit normals on the foreground */
static void
test_posterize(void **state)
{
	(void)state;
	lb_guide *g = tu_bumpy_guide(80, 80);
	float *n = copy_n(g), seen[8 * 3];
	int nseen = 0;

	assert_int_equal(lb_edit_posterize(g, n, 5, 1, NULL), 0);
	for (uint32_t j = 0; j < g->nfg; j++) {
		const float *v = n + (size_t)g->fg[j] * 3;
		int found = 0;

		tu_assert_near(v[0] * v[0] + v[1] * v[1] + v[2] * v[2], 1.0, 1e-5);
		for (int s = 0; s < nseen && !found; s++)
			found = memcmp(seen + s * 3, v, sizeof(float) * 3) == 0;
		if (!found) {
			assert_true(nseen < 5);
			memcpy(seen + nseen * 3, v, sizeof(float) * 3);
			nseen++;
		}
	}
	assert_int_equal(nseen, 5);
	free(n);
	lb_guide_free(g);
}

/* smooth: pixel noise goes, background stays empty, rim normals stay unit */
static void
test_smooth(void **state)
{
	(void)state;
	lb_image *img = tu_sphere_normals(120, 120, 0.9);

	for (size_t i = 0; i < 120 * 120; i++)
		if (img->px[i * 4 + 3] > 0)
			img->px[i * 4] += ((i % 120 + i / 120) % 2) ? 0.05f : -0.05f;
	lb_guide *g = lb_guide_from_image(img, 0, NULL);
	float *n = copy_n(g);

	lb_image_free(img);
	double before = 0, after = 0;

	assert_int_equal(lb_edit_smooth(g, n, 0.03, NULL), 0);
	for (int y = 10; y < 110; y++)
		for (int x = 10; x < 109; x++) {
			size_t i = (size_t)y * 120 + x;

			if (g->alpha[i] == 0 || g->alpha[i + 1] == 0)
				continue;
			before += fabs(g->n[i * 3] - g->n[(i + 1) * 3]);
			after += fabs(n[i * 3] - n[(i + 1) * 3]);
		}
	assert_true(after < before * 0.5);
	for (size_t i = 0; i < 120 * 120; i++) {
		const float *v = n + i * 3;

		if (g->alpha[i] == 0) {
			assert_true(v[0] == 0 && v[1] == 0 && v[2] == 0);
		} else {
			tu_assert_near(v[0] * v[0] + v[1] * v[1] + v[2] * v[2], 1.0, 1e-5);
		}
	}
	/* leftmost foreground pixel of the middle row still faces left */
	for (int x = 0; x < 120; x++) {
		size_t i = 60 * 120 + x;

		if (g->alpha[i] > 0) {
			assert_true(n[i * 3] < -0.7f);
			break;
		}
	}
	free(n);
	lb_guide_free(g);
}

/* A stop (the job canceled, the daemon stopping) ends the edits between
 * the posterize k-means' iterations and before the smoothing: -1 with
 * LB_ECANCELED, and without a stop the same call succeeds. */
static void
test_edits_stop(void **state)
{
	(void)state;
	lb_guide *g = tu_bumpy_guide(60, 60);
	float *n = copy_n(g);
	atomic_int flag = 1;
	lb_cancel stop = { &flag, 0.0 };
	lb_error err;
	lb_spec s;

	lb_spec_init(&s);
	s.posterize = 64;
	lb_error_clear(&err);
	assert_int_equal(lb_edits_apply_until(&s, g, n, 1, &stop, &err), -1);
	assert_int_equal(err.code, LB_ECANCELED);
	s.posterize = 0;
	s.smooth = 0.02;
	lb_error_clear(&err);
	assert_int_equal(lb_edits_apply_until(&s, g, n, 1, &stop, &err), -1);
	assert_int_equal(err.code, LB_ECANCELED);
	atomic_store(&flag, 0);
	s.posterize = 64;
	assert_int_equal(lb_edits_apply_until(&s, g, n, 1, &stop, NULL), 0);
	free(n);
	lb_guide_free(g);
}

/* posterize and smooth commute with rotation (what lets a rotation job
 * cluster once): edit(R n) == R edit(n) */
static void
test_edits_commute_with_rotation(void **state)
{
	(void)state;
	lb_guide *g = tu_bumpy_guide(90, 90);
	float *a = copy_n(g), *b = copy_n(g);
	double R[9];
	lb_spec s;
	size_t differ = 0;

	lb_spec_init(&s);
	s.posterize = 6;
	s.smooth = 0.02;
	lb_rotation(20, 35, R);
	lb_rotate_normals(R, a, a, g->fg, g->nfg);
	assert_int_equal(lb_edits_apply(&s, g, a, 1, NULL), 0);
	assert_int_equal(lb_edits_apply(&s, g, b, 1, NULL), 0);
	lb_rotate_normals(R, b, b, g->fg, g->nfg);
	for (uint32_t j = 0; j < g->nfg; j++)
		for (int c = 0; c < 3; c++)
			differ += fabs(a[g->fg[j] * 3 + c] - b[g->fg[j] * 3 + c]) > 1e-4;
	assert_int_equal(differ, 0);
	free(a);
	free(b);
	lb_guide_free(g);
}

int
main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_local),
		cmocka_unit_test(test_posterize),
		cmocka_unit_test(test_smooth),
		cmocka_unit_test(test_edits_commute_with_rotation),
		cmocka_unit_test(test_edits_stop),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
