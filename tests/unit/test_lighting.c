/* Rotation matrix (eq. 1), keyframe interpolation and per-frame angles. */
#include "testutil.h"

#include "core/lighting.h"

static void
apply(const double R[9], const double v[3], double out[3])
{
	for (int r = 0; r < 3; r++)
		out[r] = R[r * 3] * v[0] + R[r * 3 + 1] * v[1] + R[r * 3 + 2] * v[2];
}

static void
test_rotation_values(void **state)
{
	(void)state;
	double R[9], o[3];
	const double z[3] = { 0, 0, 1 }, y[3] = { 0, 1, 0 };

	lb_rotation(0, 0, R);
	for (int i = 0; i < 9; i++)
		tu_assert_near(R[i], i % 4 == 0 ? 1.0 : 0.0, 1e-15);
	/* phi = 90: Ry turns +z into +x */
	lb_rotation(0, 90, R);
	apply(R, z, o);
	tu_assert_near(o[0], 1, 1e-12);
	tu_assert_near(o[2], 0, 1e-12);
	/* theta = 90: Rx turns +z into -y, +y into +z */
	lb_rotation(90, 0, R);
	apply(R, z, o);
	tu_assert_near(o[1], -1, 1e-12);
	apply(R, y, o);
	tu_assert_near(o[2], 1, 1e-12);
	/* order: Ry(phi) Rx(theta), checked on the matrix entries */
	lb_rotation(30, 40, R);
	double t = 30 * M_PI / 180, p = 40 * M_PI / 180;
	tu_assert_near(R[1], sin(p) * sin(t), 1e-12);
	tu_assert_near(R[5], -sin(t), 1e-12);
	tu_assert_near(R[6], -sin(p), 1e-12);
	tu_assert_near(R[8], cos(p) * cos(t), 1e-12);
}

static void
test_rotate_normals(void **state)
{
	(void)state;
	float n[6] = { 0, 0, 1, 0, 0, 2 };	/* second unnormalised */
	uint32_t fg[2] = { 0, 1 };
	double R[9];

	lb_rotation(0, 90, R);
	lb_rotate_normals(R, n, n, fg, 2);
	tu_assert_near(n[0], 1, 1e-6);
	tu_assert_near(n[3], 1, 1e-6);
	tu_assert_near(n[5], 0, 1e-6);
}

static void
test_interpolate(void **state)
{
	(void)state;
	double t[3] = { 0, 10, 30 }, v[3] = { 0, 10, -20 };

	/* hits the keys, holds outside */
	tu_assert_near(lb_interpolate(t, v, 3, 0, LB_INTERP_SPLINE), 0, 1e-12);
	tu_assert_near(lb_interpolate(t, v, 3, 10, LB_INTERP_SPLINE), 10, 1e-12);
	tu_assert_near(lb_interpolate(t, v, 3, 30, LB_INTERP_SPLINE), -20, 1e-12);
	tu_assert_near(lb_interpolate(t, v, 3, -5, LB_INTERP_SPLINE), 0, 1e-12);
	tu_assert_near(lb_interpolate(t, v, 3, 99, LB_INTERP_SPLINE), -20, 1e-12);
	tu_assert_near(lb_interpolate(t, v, 3, 5, LB_INTERP_LINEAR), 5, 1e-12);
	tu_assert_near(lb_interpolate(t, v, 3, 20, LB_INTERP_LINEAR), -5, 1e-12);
	/* C1: left and right slopes agree at the inner key, zero at the ends */
	double h = 1e-5;
	double l = (lb_interpolate(t, v, 3, 10, LB_INTERP_SPLINE) -
		    lb_interpolate(t, v, 3, 10 - h, LB_INTERP_SPLINE)) / h;
	double r = (lb_interpolate(t, v, 3, 10 + h, LB_INTERP_SPLINE) -
		    lb_interpolate(t, v, 3, 10, LB_INTERP_SPLINE)) / h;
	tu_assert_near(l, r, 1e-3);
	tu_assert_near(l, (-20.0 - 0.0) / 30.0, 1e-3);	/* Catmull-Rom */
	double e = (lb_interpolate(t, v, 3, h, LB_INTERP_SPLINE) - 0) / h;
	tu_assert_near(e, 0, 1e-3);
	/* spline differs from linear between keys */
	assert_true(fabs(lb_interpolate(t, v, 3, 5, LB_INTERP_SPLINE) - 5) > 0.1);
}

static void
test_frame_angles(void **state)
{
	(void)state;
	lb_spec s;
	double th, ph;
	lb_keyframe kf[2] = { { 0, 10, 0 }, { 8, 30, 80 } };

	lb_spec_init(&s);
	s.frames = 5;
	lb_frame_angles(&s, 0, &th, &ph);
	tu_assert_near(th, 0, 1e-12);
	tu_assert_near(ph, -30, 1e-12);
	lb_frame_angles(&s, 2, &th, &ph);
	tu_assert_near(ph, 0, 1e-12);
	lb_frame_angles(&s, 4, &th, &ph);
	tu_assert_near(ph, 30, 1e-12);
	s.frames = 1;
	lb_frame_angles(&s, 0, &th, &ph);
	tu_assert_near(ph, -30, 1e-12);
	s.frames = 9;
	s.keyframes = kf;
	s.n_keyframes = 2;
	s.interpolation = LB_INTERP_LINEAR;
	lb_frame_angles(&s, 4, &th, &ph);
	tu_assert_near(th, 20, 1e-12);
	tu_assert_near(ph, 40, 1e-12);
	s.interpolation = LB_INTERP_SPLINE;
	lb_frame_angles(&s, 2, &th, &ph);
	/* zero end slopes: eases in, so below the straight line at frame 2 */
	assert_true(th < 15.0 && th > 10.0);
}

/* A chunk of a shot (shot.first, shot.frames) is lit as the same frames
 * of the whole shot: the sweep and the keyframes count shot frames. */
static void
test_frame_angles_chunk(void **state)
{
	(void)state;
	lb_spec whole, chunk;
	double th, ph, th1, ph1;
	lb_keyframe kf[3] = { { 0, -20, 40 }, { 2, 10, 0 }, { 4, 25, -35 } };

	lb_spec_init(&whole);
	lb_spec_init(&chunk);
	whole.frames = 5;
	whole.theta1 = 12;
	chunk.frames = 2;
	chunk.theta1 = 12;
	chunk.shot_first = 1;
	chunk.shot_frames = 5;
	for (int pass = 0; pass < 2; pass++) {
		for (int f = 0; f < chunk.frames; f++) {
			lb_frame_angles(&whole, f + 1, &th, &ph);
			lb_frame_angles(&chunk, f, &th1, &ph1);
			assert_true(th == th1 && ph == ph1);
		}
		whole.keyframes = chunk.keyframes = kf;
		whole.n_keyframes = chunk.n_keyframes = 3;
	}
	/* the sweep's ends are the shot's: frame 1 of 5 is at a quarter */
	chunk.n_keyframes = 0;
	lb_frame_angles(&chunk, 0, &th, &ph);
	tu_assert_near(ph, -15, 1e-12);
	tu_assert_near(th, 3, 1e-12);
}

int
main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_rotation_values),
		cmocka_unit_test(test_rotate_normals),
		cmocka_unit_test(test_interpolate),
		cmocka_unit_test(test_frame_angles),
		cmocka_unit_test(test_frame_angles_chunk),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
