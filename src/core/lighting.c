/* Per-frame light angles and the guidance rotation of the paper's eq. 1. */
#include "lighting.h"

#include <math.h>
#include <stdlib.h>

void
lb_rotation(double theta_deg, double phi_deg, double R[9])
{
	double t = theta_deg * (M_PI / 180.0), p = phi_deg * (M_PI / 180.0);
	double ct = cos(t), st = sin(t), cp = cos(p), sp = sin(p);

	/* Ry(phi) * Rx(theta), Rx = [1 0 0; 0 ct -st; 0 st ct],
	 * Ry = [cp 0 sp; 0 1 0; -sp 0 cp] */
	R[0] = cp;	R[1] = sp * st;		R[2] = sp * ct;
	R[3] = 0.0;	R[4] = ct;		R[5] = -st;
	R[6] = -sp;	R[7] = cp * st;		R[8] = cp * ct;
}

double
lb_interpolate(const double *t, const double *v, int n, double x,
	       lb_interp how)
{
	int i;
	double h, s, m0, m1, s2, s3;

	if (n <= 0)
		return 0.0;
	if (n == 1 || x <= t[0])
		return v[0];
	if (x >= t[n - 1])
		return v[n - 1];
	for (i = 0; i + 1 < n && !(x < t[i + 1]); i++)
		;
	h = t[i + 1] - t[i];
	s = (x - t[i]) / h;
	if (how == LB_INTERP_LINEAR)
		return v[i] + s * (v[i + 1] - v[i]);

	/* Catmull-Rom tangents over the neighbours; zero at the ends so the
	 * hold outside the keyframes joins with a continuous derivative. */
	m0 = i > 0 ? (v[i + 1] - v[i - 1]) / (t[i + 1] - t[i - 1]) : 0.0;
	m1 = i + 2 < n ? (v[i + 2] - v[i]) / (t[i + 2] - t[i]) : 0.0;
	s2 = s * s;
	s3 = s2 * s;
	return (2 * s3 - 3 * s2 + 1) * v[i] + (s3 - 2 * s2 + s) * h * m0 +
	       (-2 * s3 + 3 * s2) * v[i + 1] + (s3 - s2) * h * m1;
}

void
lb_frame_angles(const lb_spec *spec, int f, double *theta, double *phi)
{
	int n = spec->n_keyframes, shot = lb_spec_shot_frames(spec);

	f += spec->shot_first;	/* a chunk's frames are the shot's */
	if (n > 0) {
		double t[LB_MAX_KEYFRAMES], vt[LB_MAX_KEYFRAMES],
		       vp[LB_MAX_KEYFRAMES];

		if (n > LB_MAX_KEYFRAMES)
			n = LB_MAX_KEYFRAMES;
		for (int i = 0; i < n; i++) {
			t[i] = spec->keyframes[i].frame;
			vt[i] = spec->keyframes[i].theta;
			vp[i] = spec->keyframes[i].phi;
		}
		*theta = lb_interpolate(t, vt, n, f, spec->interpolation);
		*phi = lb_interpolate(t, vp, n, f, spec->interpolation);
		return;
	}
	if (shot <= 1) {
		*theta = spec->theta0;
		*phi = spec->phi0;
		return;
	}
	double s = (double)f / (shot - 1);

	*theta = spec->theta0 + s * (spec->theta1 - spec->theta0);
	*phi = spec->phi0 + s * (spec->phi1 - spec->phi0);
}

void
lb_rotate_normals(const double R[9], const float *in, float *out,
		  const uint32_t *fg, uint32_t nfg)
{
	const float r0 = (float)R[0], r1 = (float)R[1], r2 = (float)R[2];
	const float r3 = (float)R[3], r4 = (float)R[4], r5 = (float)R[5];
	const float r6 = (float)R[6], r7 = (float)R[7], r8 = (float)R[8];

	for (uint32_t j = 0; j < nfg; j++) {
		size_t i = (size_t)fg[j] * 3;
		float x = in[i], y = in[i + 1], z = in[i + 2];
		float a = r0 * x + r1 * y + r2 * z;
		float b = r3 * x + r4 * y + r5 * z;
		float c = r6 * x + r7 * y + r8 * z;
		float len = sqrtf(a * a + b * b + c * c);
		float inv = len > 0.0f ? 1.0f / len : 0.0f;

		out[i] = a * inv;
		out[i + 1] = b * inv;
		out[i + 2] = c * inv;
	}
}
