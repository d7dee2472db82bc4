/* Lighting control by rotating the guidance (the paper's eq. 1): per-frame
 * angles from keyframes or a start-end sweep, and the rotation matrix. */
#ifndef LB_LIGHTING_H
#define LB_LIGHTING_H

#include "spec.h"

/* R = Ry(phi) Rx(theta), angles in degrees, row-major 3x3. */
void lb_rotation(double theta_deg, double phi_deg, double R[9]);

/* Angles (degrees) of frame f of the job, which is frame shot_first + f of
 * its shot: keyframes (in shot frames) interpolated with the job's
 * interpolation (held constant before the first and after the last), or
 * theta/phi evenly spaced from start to end over the shot's frames (the
 * job's own when it is the whole shot). */
void lb_frame_angles(const lb_spec *spec, int f, double *theta, double *phi);

/* Interpolate one channel of keyframes: t[i] strictly increasing, v[i]
 * values. Spline = cubic Hermite with Catmull-Rom tangents (finite
 * differences over the neighbours, non-uniform spacing) and zero tangents at
 * both ends, so it is C1 and so is the constant hold outside. */
double lb_interpolate(const double *t, const double *v, int n, double x,
		      lb_interp how);

/* ñ = normalise(R n) for every foreground pixel of a 3-float-per-pixel
 * buffer; `fg` lists the pixels, background stays as it is. in == out is
 * allowed. */
void lb_rotate_normals(const double R[9], const float *in, float *out,
		       const uint32_t *fg, uint32_t nfg);

#endif
