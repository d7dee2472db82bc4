/* The built-in sample, computed from the arguments alone: a lit sphere painted
 * with brush strokes (the exemplar) and the normal map of a procedural golem
 * (the target), so the demo needs no downloads. */
#include "sample.h"

#include <math.h>
#include <stdlib.h>

#include "rng.h"

#define PI 3.14159265358979323846

static double
clamp01(double v)
{
	return v < 0.0 ? 0.0 : v > 1.0 ? 1.0 : v;
}

static double
smooth01(double t)
{
	t = clamp01(t);
	return t * t * (3.0 - 2.0 * t);
}

/* ------------------------------------------------------------------------
 * The exemplar: a sphere in the inscribed disc (the same geometry as
 * lb_guide_sphere), shaded by a key light from the upper left front through a
 * cool-to-warm ramp, with a cool bounce light on the lower right rim; then a
 * few thousand strokes laid along the shading's iso-lines, each coloured by
 * the shading under it; then paper grain. Stroke sizes are fractions of the
 * size, so the painting looks the same at every resolution.
 * ------------------------------------------------------------------------ */

#define EX_MIN_SIZE 16
#define EX_STROKES 3200
#define EX_BRISTLES_MAX 16

/* Tone -> colour keys: dark cool shadow, cool mid, warm light, near white. */
static const double ramp_keys[][4] = {
	{ 0.00, 0.06, 0.07, 0.19 },
	{ 0.25, 0.13, 0.20, 0.43 },
	{ 0.47, 0.30, 0.42, 0.64 },
	{ 0.64, 0.66, 0.60, 0.58 },
	{ 0.80, 0.94, 0.72, 0.44 },
	{ 0.93, 1.00, 0.89, 0.68 },
	{ 1.00, 1.00, 0.98, 0.91 },
};

static const double paper_rgb[3] = { 0.95, 0.93, 0.88 };

typedef struct light_rig {
	double l[3];	/* key light, unit */
	double hv[3];	/* half vector of key light and view (0,0,1), unit */
	double b[2];	/* image-plane direction of the bounce light, unit */
} light_rig;

static void
norm3(double v[3])
{
	double n = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);

	v[0] /= n;
	v[1] /= n;
	v[2] /= n;
}

static void
rig_init(light_rig *rig)
{
	rig->l[0] = -0.50;
	rig->l[1] = 0.62;
	rig->l[2] = 0.60;
	norm3(rig->l);
	rig->hv[0] = rig->l[0];
	rig->hv[1] = rig->l[1];
	rig->hv[2] = rig->l[2] + 1.0;
	norm3(rig->hv);
	rig->b[0] = sqrt(0.5);
	rig->b[1] = -sqrt(0.5);
}

static void
ramp(double t, double rgb[3])
{
	size_t n = sizeof ramp_keys / sizeof ramp_keys[0];
	size_t i;

	t = clamp01(t);
	for (i = 1; i < n - 1 && t > ramp_keys[i][0]; i++)
		;
	double a = smooth01((t - ramp_keys[i - 1][0]) /
			    (ramp_keys[i][0] - ramp_keys[i - 1][0]));
	for (int c = 0; c < 3; c++)
		rgb[c] = ramp_keys[i - 1][c + 1] * (1.0 - a) +
			 ramp_keys[i][c + 1] * a;
}

/* Painted colour at sphere point (u, v) (unit disc, y up), tone shifted by
 * `toff`. Points on or past the rim are taken just inside it. */
static void
shade(const light_rig *rig, double u, double v, double toff, double rgb[3])
{
	double r2 = u * u + v * v;

	if (r2 > 0.998) {
		double k = sqrt(0.998 / r2);

		u *= k;
		v *= k;
		r2 = 0.998;
	}
	double nz = sqrt(1.0 - r2);
	double nl = u * rig->l[0] + v * rig->l[1] + nz * rig->l[2];
	double nh = u * rig->hv[0] + v * rig->hv[1] + nz * rig->hv[2];
	double t = 0.95 * pow(0.5 + 0.5 * nl, 1.9);

	if (nh > 0.0)
		t += 0.50 * pow(nh, 50.0);
	ramp(t + toff, rgb);
	/* cool reflected light on the shadowed rim, lower right */
	double rim = pow(1.0 - nz, 3.0) *
		     smooth01(0.5 + 0.9 * (u * rig->b[0] + v * rig->b[1]));

	rgb[0] += 0.22 * rim;
	rgb[1] += 0.36 * rim;
	rgb[2] += 0.50 * rim;
}

/* Unit direction (image plane, y up) of the shading's iso-line through
 * (u, v); tangential to the disc where the shading is flat. */
static void
iso_dir(const light_rig *rig, double u, double v, double d[2])
{
	double r2 = u * u + v * v;
	double nz = sqrt(r2 < 0.9975 ? 1.0 - r2 : 0.0025);
	double gx = rig->l[0] - u * rig->l[2] / nz;
	double gy = rig->l[1] - v * rig->l[2] / nz;
	double gl = sqrt(gx * gx + gy * gy);
	double r = sqrt(r2);
	double tx = r > 1e-9 ? -v / r : 1.0, ty = r > 1e-9 ? u / r : 0.0;
	double ix = 0.0, iy = 0.0, w = 0.0;

	if (gl > 1e-9) {
		ix = -gy / gl;
		iy = gx / gl;
		w = smooth01((gl - 0.05) / 0.30);
		if (ix * tx + iy * ty < 0.0) {
			tx = -tx;
			ty = -ty;
		}
	}
	d[0] = w * ix + (1.0 - w) * tx;
	d[1] = w * iy + (1.0 - w) * ty;
	double dl = sqrt(d[0] * d[0] + d[1] * d[1]);

	if (dl < 1e-9) {
		d[0] = 1.0;
		d[1] = 0.0;
	} else {
		d[0] /= dl;
		d[1] /= dl;
	}
}

/* Smooth value noise in [0, 1) with lattice spacing `cell` pixels. */
static double
value_noise(uint64_t seed, uint64_t layer, double x, double y, double cell)
{
	double fx = x / cell, fy = y / cell;
	double x0 = floor(fx), y0 = floor(fy);
	double tx = smooth01(fx - x0), ty = smooth01(fy - y0);
	int64_t ix = (int64_t)x0, iy = (int64_t)y0;
	double v00 = lb_unit(lb_hash4(seed, layer, (uint64_t)ix, (uint64_t)iy));
	double v10 = lb_unit(lb_hash4(seed, layer, (uint64_t)(ix + 1), (uint64_t)iy));
	double v01 = lb_unit(lb_hash4(seed, layer, (uint64_t)ix, (uint64_t)(iy + 1)));
	double v11 = lb_unit(lb_hash4(seed, layer, (uint64_t)(ix + 1), (uint64_t)(iy + 1)));

	return (v00 * (1 - tx) + v10 * tx) * (1 - ty) +
	       (v01 * (1 - tx) + v11 * tx) * ty;
}

/* One stroke, in pixel coordinates (y down): a parabola-bent band around
 * centre c along unit tangent t, tapering to both ends, with bristle streaks
 * and paint that runs dry towards the end. */
typedef struct stroke {
	double cx, cy, tx, ty;
	double hl, hw, k;	/* half length, half width (px), curvature (1/px) */
	double rgb[3];
	double opacity;
	int nb;
	double shade[EX_BRISTLES_MAX + 2];	/* per-bristle brightness */
	double dry[EX_BRISTLES_MAX + 2];	/* where each bristle runs out */
} stroke;

/* Stroke attribute `k` of stroke `i`, uniform in [0, 1). */
static double
stroke_rand(uint64_t seed, int i, int k)
{
	return lb_unit(lb_hash4(seed, 0x5354524f4b45ull, (uint64_t)i,
				(uint64_t)k));
}

static void
stroke_make(const light_rig *rig, uint64_t seed, int i, int size, stroke *s)
{
	double half = size / 2.0;
	double frac = (double)i / EX_STROKES;
	double rr = sqrt(stroke_rand(seed, i, 0)) * 1.01;
	double ang = 2.0 * PI * stroke_rand(seed, i, 1);
	double u = rr * cos(ang), v = rr * sin(ang);
	/* broad strokes first, finer ones on top */
	double sz = clamp01(1.0 - 0.75 * frac + 0.5 * (stroke_rand(seed, i, 2) - 0.5));
	double d0[2], d1[2], d2[2];
	double jit = (stroke_rand(seed, i, 3) - 0.5) * 0.5;

	s->hl = 0.5 * size * (0.03 + 0.05 * sz);
	s->hw = 0.5 * size * (0.009 + 0.011 * (0.6 * sz + 0.4 * stroke_rand(seed, i, 4)));
	s->cx = (u + 1.0) * half;
	s->cy = (1.0 - v) * half;
	iso_dir(rig, u, v, d0);
	{
		double c = cos(jit), sn = sin(jit);
		double x = d0[0] * c - d0[1] * sn, y = d0[0] * sn + d0[1] * c;

		d0[0] = x;
		d0[1] = y;
	}
	s->tx = d0[0];
	s->ty = -d0[1];
	/* bend with the field: the tangent's turn between the two halves */
	double q = s->hl / 2.0 / half;

	iso_dir(rig, u - d0[0] * q, v - d0[1] * q, d1);
	iso_dir(rig, u + d0[0] * q, v + d0[1] * q, d2);
	if (d1[0] * d2[0] + d1[1] * d2[1] < 0.0) {
		d2[0] = -d2[0];
		d2[1] = -d2[1];
	}
	/* in pixel coordinates y flips, so the turn flips sign */
	double turn = -atan2(d1[0] * d2[1] - d1[1] * d2[0],
			     d1[0] * d2[0] + d1[1] * d2[1]);

	s->k = turn / s->hl + (stroke_rand(seed, i, 5) - 0.5) * 0.8 / s->hl;
	if (s->k > 1.2 / s->hl)
		s->k = 1.2 / s->hl;
	if (s->k < -1.2 / s->hl)
		s->k = -1.2 / s->hl;
	shade(rig, u, v, (stroke_rand(seed, i, 6) - 0.5) * 0.18, s->rgb);
	for (int c = 0; c < 3; c++)
		s->rgb[c] += (stroke_rand(seed, i, 7 + c) - 0.5) * 0.06;
	s->opacity = 0.55 + 0.40 * stroke_rand(seed, i, 10);
	s->nb = 5 + (int)(stroke_rand(seed, i, 11) * (EX_BRISTLES_MAX - 5));
	for (int b = 0; b < s->nb + 2; b++) {
		s->shade[b] = 1.0 + 0.22 * (stroke_rand(seed, i, 100 + b) - 0.5);
		s->dry[b] = 0.55 + 0.5 * stroke_rand(seed, i, 200 + b);
	}
}

static void
stroke_paint(const stroke *s, lb_image *img)
{
	int size = img->w;
	double reach = s->hl + s->hw + fabs(s->k) * s->hl * s->hl * 0.5 + 2.0;
	int x0 = (int)floor(s->cx - reach), x1 = (int)ceil(s->cx + reach);
	int y0 = (int)floor(s->cy - reach), y1 = (int)ceil(s->cy + reach);
	double soft = 1.3;	/* edge softness, px */

	if (x0 < 0)
		x0 = 0;
	if (y0 < 0)
		y0 = 0;
	if (x1 > size - 1)
		x1 = size - 1;
	if (y1 > size - 1)
		y1 = size - 1;
	for (int y = y0; y <= y1; y++) {
		for (int x = x0; x <= x1; x++) {
			float *p = img->px + ((size_t)y * size + x) * 4;

			if (p[3] <= 0.0f)
				continue;
			double qx = x + 0.5 - s->cx, qy = y + 0.5 - s->cy;
			double a = qx * s->tx + qy * s->ty;
			double sa = a / s->hl;

			if (sa <= -1.0 || sa >= 1.0)
				continue;
			double b = -qx * s->ty + qy * s->tx - 0.5 * s->k * a * a;
			double along = 0.5 * (sa + 1.0);
			double hw = s->hw * sqrt(1.0 - sa * sa) *
				    (1.0 - 0.35 * along);
			double inside = hw - fabs(b);

			if (inside <= -soft)
				continue;
			double cover = smooth01(inside / soft + 0.5);
			/* bristles: blend between neighbours across the stroke */
			double fb = (clamp01(b / (hw + 1e-9) * 0.5 + 0.5) * s->nb) + 0.5;
			int bi = (int)fb;
			double bt = smooth01(fb - bi);
			double lum = s->shade[bi] * (1 - bt) + s->shade[bi + 1] * bt;
			double dry = s->dry[bi] * (1 - bt) + s->dry[bi + 1] * bt;
			double paint = smooth01((dry - along) / 0.18);
			/* a slightly darker ridge of paint along the edges */
			double ridge = 1.0 - 0.10 * (1.0 - smooth01(inside / 2.5));
			double o = s->opacity * cover * paint;

			for (int c = 0; c < 3; c++) {
				double col = s->rgb[c] * lum * ridge;

				p[c] = (float)(p[c] * (1.0 - o) + col * o);
			}
		}
	}
}

lb_image *
lb_sample_exemplar(int size, uint64_t seed, lb_error *err)
{
	lb_image *img;
	light_rig rig;
	double half = size / 2.0;

	if (size < EX_MIN_SIZE) {
		lb_error_set(err, LB_EINVAL, NULL,
			     "sample exemplar size %d is below the minimum of %d",
			     size, EX_MIN_SIZE);
		return NULL;
	}
	img = lb_image_new(size, size, 4, err);
	if (img == NULL)
		return NULL;
	rig_init(&rig);
	/* base shading with a low-frequency mottle, the underpainting */
	for (int y = 0; y < size; y++) {
		for (int x = 0; x < size; x++) {
			float *p = img->px + ((size_t)y * size + x) * 4;
			double u = (x + 0.5) / half - 1.0;
			double v = 1.0 - (y + 0.5) / half;
			double d = sqrt(u * u + v * v);
			double alpha = clamp01((1.0 - d) * half + 0.5);
			double rgb[3];

			p[3] = (float)alpha;
			if (alpha <= 0.0) {
				for (int c = 0; c < 3; c++)
					p[c] = (float)paper_rgb[c];
				continue;
			}
			double mottle = 0.07 * (value_noise(seed, 1, x, y, size / 10.0) - 0.5) +
					0.04 * (value_noise(seed, 2, x, y, size / 28.0) - 0.5);

			shade(&rig, u, v, mottle, rgb);
			for (int c = 0; c < 3; c++)
				p[c] = (float)rgb[c];
		}
	}
	for (int i = 0; i < EX_STROKES; i++) {
		stroke s;

		stroke_make(&rig, seed, i, size, &s);
		stroke_paint(&s, img);
	}
	/* paper grain over everything, paint and paper alike */
	for (int y = 0; y < size; y++) {
		for (int x = 0; x < size; x++) {
			float *p = img->px + ((size_t)y * size + x) * 4;
			double g = 0.6 * value_noise(seed, 3, x, y, 2.5) +
				   0.4 * lb_unit(lb_hash4(seed, 4, (uint64_t)x, (uint64_t)y));
			double m = 1.0 + 0.08 * (g - 0.5);

			for (int c = 0; c < 3; c++)
				p[c] = (float)clamp01(p[c] * m);
		}
	}
	return img;
}

/* ------------------------------------------------------------------------
 * The normal map: a golem (belly, chest, head with snout, brow, horns and eye
 * sockets, two arms with fists, two legs with feet) as a smooth union of
 * exact sphere, capsule and round-cone distances, so the field is 1-Lipschitz
 * and sphere tracing may take full steps. Orthographic camera looking down
 * -z; the character is turned by view_deg about y (its front swings towards
 * +x, the viewer's right, as view_deg grows). Rays are marched per 8x8 tile
 * first (a cone step that is safe for every ray of the tile), then per pixel;
 * only pixels at silhouettes and occlusion edges are supersampled.
 * ------------------------------------------------------------------------ */

#define NM_MIN_SIDE 8
#define NM_TILE 8
#define NM_SS 3			/* supersamples per side on edge pixels */
#define NM_MAXIT 160
#define NM_HALF_VIEW 0.99	/* world half-extent of the shorter side */
#define NM_VIEW_CY (-0.04)	/* world y at the image centre */
#define NM_BOUND_CY (-0.05)	/* bounding sphere, centred on the y axis */
#define NM_BOUND_R 1.12

typedef struct v3 {
	double x, y, z;
} v3;

static v3
v3_make(double x, double y, double z)
{
	v3 r = { x, y, z };

	return r;
}

static double
v3_dot(v3 a, v3 b)
{
	return a.x * b.x + a.y * b.y + a.z * b.z;
}

static v3
v3_sub(v3 a, v3 b)
{
	return v3_make(a.x - b.x, a.y - b.y, a.z - b.z);
}

static double
sd_sphere(v3 p, double cx, double cy, double cz, double r)
{
	v3 d = v3_sub(p, v3_make(cx, cy, cz));

	return sqrt(v3_dot(d, d)) - r;
}

static double
sd_capsule(v3 p, v3 a, v3 b, double r)
{
	v3 pa = v3_sub(p, a), ba = v3_sub(b, a);
	double h = clamp01(v3_dot(pa, ba) / v3_dot(ba, ba));
	v3 d = v3_make(pa.x - ba.x * h, pa.y - ba.y * h, pa.z - ba.z * h);

	return sqrt(v3_dot(d, d)) - r;
}

/* Exact distance to the convex hull of two spheres (a, r1) and (b, r2)
 * (after Inigo Quilez's sdRoundCone). */
static double
sd_round_cone(v3 p, v3 a, v3 b, double r1, double r2)
{
	v3 ba = v3_sub(b, a), pa = v3_sub(p, a);
	double l2 = v3_dot(ba, ba);
	double rr = r1 - r2;
	double a2 = l2 - rr * rr;
	double il2 = 1.0 / l2;
	double y = v3_dot(pa, ba);
	double z = y - l2;
	v3 xv = v3_make(pa.x * l2 - ba.x * y, pa.y * l2 - ba.y * y,
			pa.z * l2 - ba.z * y);
	double x2 = v3_dot(xv, xv);
	double y2 = y * y * l2;
	double z2 = z * z * l2;
	double k = (rr > 0 ? 1.0 : rr < 0 ? -1.0 : 0.0) * rr * rr * x2;

	if ((z > 0 ? 1.0 : z < 0 ? -1.0 : 0.0) * a2 * z2 > k)
		return sqrt(x2 + z2) * il2 - r2;
	if ((y > 0 ? 1.0 : y < 0 ? -1.0 : 0.0) * a2 * y2 < k)
		return sqrt(x2 + y2) * il2 - r1;
	return (sqrt(x2 * a2 * il2) + y * rr) * il2 - r1;
}

/* Polynomial smooth minimum; keeps a 1-Lipschitz field 1-Lipschitz. */
static double
smin(double a, double b, double k)
{
	double h = k - fabs(a - b);

	if (h <= 0.0)
		return a < b ? a : b;
	h /= k;
	return (a < b ? a : b) - h * h * k * 0.25;
}

static double
smax(double a, double b, double k)
{
	return -smin(-a, -b, k);
}

/* Distance from p to a sphere bounding a part, minus the part's blend radius
 * k: when this is >= d the part cannot change smin(d, part, k), exactly. */
static int
part_far(v3 p, double cx, double cy, double cz, double r, double k, double d)
{
	return sd_sphere(p, cx, cy, cz, r) - k >= d;
}

/* The golem in object space (y up, front +z); mirror-symmetric in x. The
 * parts' bounding spheres were checked numerically against the parts. */
static double
golem(v3 p)
{
	v3 m = v3_make(fabs(p.x), p.y, p.z);
	double d, head, arm, leg;

	/* far from everything: the bound is itself a valid lower distance */
	d = sd_sphere(p, 0.0, NM_BOUND_CY, 0.0, NM_BOUND_R - 0.06);
	if (d > 0.15)
		return d;
	d = sd_sphere(p, 0.0, -0.18, 0.04, 0.50);
	d = smin(d, sd_sphere(p, 0.0, 0.14, 0.0, 0.44), 0.20);
	/* a belly plate bulging forward */
	d = smin(d, sd_sphere(p, 0.0, -0.12, 0.25, 0.30), 0.10);

	if (!part_far(p, 0.0, 0.68, 0.05, 0.43, 0.10, d)) {
		head = sd_sphere(p, 0.0, 0.60, 0.06, 0.26);
		head = smin(head, sd_sphere(p, 0.0, 0.52, 0.29, 0.10), 0.08);
		head = smin(head, sd_capsule(m, v3_make(0.0, 0.70, 0.23),
					     v3_make(0.15, 0.69, 0.19), 0.05),
			    0.05);
		head = smin(head, sd_round_cone(m, v3_make(0.18, 0.76, 0.0),
						v3_make(0.30, 0.88, -0.04),
						0.08, 0.03), 0.05);
		d = smin(d, head, 0.10);
	}
	if (!part_far(m, 0.60, -0.07, 0.08, 0.61, 0.10, d)) {
		arm = sd_round_cone(m, v3_make(0.44, 0.28, 0.0),
				    v3_make(0.64, -0.02, 0.08), 0.19, 0.14);
		arm = smin(arm, sd_round_cone(m, v3_make(0.64, -0.02, 0.08),
					      v3_make(0.72, -0.32, 0.15),
					      0.14, 0.16), 0.06);
		arm = smin(arm, sd_sphere(m, 0.73, -0.42, 0.16, 0.18), 0.06);
		d = smin(d, arm, 0.10);
	}
	if (!part_far(m, 0.26, -0.70, 0.06, 0.46, 0.06, d)) {
		leg = sd_round_cone(m, v3_make(0.24, -0.50, 0.0),
				    v3_make(0.27, -0.76, 0.02), 0.22, 0.17);
		leg = smin(leg, sd_capsule(m, v3_make(0.27, -0.84, 0.0),
					   v3_make(0.30, -0.86, 0.18), 0.13),
			   0.08);
		d = smin(d, leg, 0.06);
	}
	/* eye sockets, with an eyeball in each */
	d = smax(d, -sd_sphere(m, 0.095, 0.62, 0.315, 0.065), 0.03);
	d = smin(d, sd_sphere(m, 0.095, 0.62, 0.265, 0.04), 0.01);
	return d;
}

typedef struct view {
	double c, s;	/* cos, sin of the yaw */
} view;

/* The field in view space: the object turned by the yaw. */
static double
field(const view *vw, double x, double y, double z)
{
	return golem(v3_make(vw->c * x - vw->s * z, y, vw->s * x + vw->c * z));
}

/* Unit view-space normal at (x, y, z): tetrahedral gradient. Its bias is
 * O(h * curvature) (the tetrahedron is not centrally symmetric), so h is tiny;
 * in double precision rounding stays near 1e-9. */
static void
field_normal(const view *vw, double x, double y, double z, double n[3])
{
	const double h = 1e-6;
	double a = field(vw, x + h, y - h, z - h);
	double b = field(vw, x - h, y - h, z + h);
	double c = field(vw, x - h, y + h, z - h);
	double d = field(vw, x + h, y + h, z + h);
	double nx = a - b - c + d, ny = -a - b + c + d, nz = -a + b - c + d;
	double l = sqrt(nx * nx + ny * ny + nz * nz);

	if (!(l > 0.0)) {
		n[0] = 0.0;
		n[1] = 0.0;
		n[2] = 1.0;
		return;
	}
	n[0] = nx / l;
	n[1] = ny / l;
	n[2] = nz / l;
}

/* z range where the ray at (x, y) is inside the bounding sphere grown by
 * `grow`; 0 when it misses. */
static int
bound_span(double x, double y, double grow, double *zin, double *zout)
{
	double r = NM_BOUND_R + grow;
	double dy = y - NM_BOUND_CY;
	double q = r * r - x * x - dy * dy;

	if (q <= 0.0)
		return 0;
	*zin = sqrt(q);
	*zout = -*zin;
	return 1;
}

/* March the ray at (x, y) down from z (clamped to its bounding span). Hit:
 * returns 1 and the hit z. `eps` is the hit distance. */
static int
march(const view *vw, double x, double y, double z, double eps, double *zhit)
{
	double zin, zout, f = 1.0;

	if (!bound_span(x, y, 0.0, &zin, &zout))
		return 0;
	if (z > zin)
		z = zin;
	for (int it = 0; it < NM_MAXIT; it++) {
		f = field(vw, x, y, z);
		if (f < eps) {
			*zhit = z;
			return 1;
		}
		z -= f;
		if (z < zout)
			return 0;
	}
	if (f < 4.0 * eps) {
		*zhit = z;
		return 1;
	}
	return 0;
}

/* Highest z from which every ray through the tile's pixels may start, or
 * -HUGE_VAL when no ray of the tile can hit. (cx, cy) is the tile centre and
 * rt a radius covering the tile. */
static double
tile_start(const view *vw, double cx, double cy, double rt, double eps)
{
	double z, zout;

	if (!bound_span(cx, cy, rt, &z, &zout))
		return -HUGE_VAL;
	for (int it = 0; it < NM_MAXIT; it++) {
		double f = field(vw, cx, cy, z);

		if (f < rt + eps)
			return z;
		z -= f - rt;
		if (z < zout)
			return -HUGE_VAL;
	}
	return z;
}

typedef struct nm_job {
	view vw;
	int w, h, tw;
	double px;	/* world size of a pixel */
	double eps;
	const double *tz;	/* per-tile start z */
} nm_job;

static void
pixel_world(const nm_job *j, double fx, double fy, double *x, double *y)
{
	*x = (fx - j->w / 2.0) * j->px;
	*y = NM_VIEW_CY + (j->h / 2.0 - fy) * j->px;
}

/* Supersample pixel (px, py): coverage and the renormalised mean normal. */
static double
pixel_ss(const nm_job *j, int px, int py, double n[3])
{
	double z0 = j->tz[(py / NM_TILE) * j->tw + px / NM_TILE];
	double sx = 0.0, sy = 0.0, sz = 0.0;
	int hits = 0;

	n[0] = n[1] = n[2] = 0.0;
	if (z0 == -HUGE_VAL)
		return 0.0;
	for (int b = 0; b < NM_SS; b++)
		for (int a = 0; a < NM_SS; a++) {
			double x, y, z, m[3];

			pixel_world(j, px + (a + 0.5) / NM_SS,
				    py + (b + 0.5) / NM_SS, &x, &y);
			if (!march(&j->vw, x, y, z0, j->eps, &z))
				continue;
			field_normal(&j->vw, x, y, z, m);
			sx += m[0];
			sy += m[1];
			sz += m[2];
			hits++;
		}
	double l = sqrt(sx * sx + sy * sy + sz * sz);

	if (hits == 0 || !(l > 0.0))
		return 0.0;
	n[0] = sx / l;
	n[1] = sy / l;
	n[2] = sz / l;
	return (double)hits / (NM_SS * NM_SS);
}

lb_image *
lb_sample_normals(int w, int h, double view_deg, lb_error *err)
{
	lb_image *img = NULL;
	double *tz = NULL, *zc = NULL;
	unsigned char *edge = NULL;
	nm_job j;
	size_t npx, bytes;
	int th;

	if (!isfinite(view_deg)) {
		lb_error_set(err, LB_EINVAL, NULL,
			     "sample view angle is not a finite number");
		return NULL;
	}
	if (w < NM_MIN_SIDE || h < NM_MIN_SIDE) {
		lb_error_set(err, LB_EINVAL, NULL,
			     "sample normal map size %dx%d is below the minimum of %dx%d",
			     w, h, NM_MIN_SIDE, NM_MIN_SIDE);
		return NULL;
	}
	img = lb_image_new(w, h, 4, err);
	if (img == NULL)
		return NULL;
	npx = (size_t)w * (size_t)h;
	j.tw = (w + NM_TILE - 1) / NM_TILE;
	th = (h + NM_TILE - 1) / NM_TILE;
	if (lb_size_mul(npx, 1, sizeof *zc, LB_IMAGE_MAX_BYTES, &bytes, err) < 0)
		goto fail;
	zc = malloc(bytes);
	edge = malloc(npx);
	tz = malloc((size_t)j.tw * (size_t)th * sizeof *tz);
	if (zc == NULL || edge == NULL || tz == NULL) {
		lb_error_nomem(err, "sample normal map");
		goto fail;
	}
	{
		double a = fmod(view_deg, 360.0) * PI / 180.0;

		j.vw.c = cos(a);
		j.vw.s = sin(a);
	}
	j.w = w;
	j.h = h;
	j.px = 2.0 * NM_HALF_VIEW / (w < h ? w : h);
	j.eps = 0.2 * j.px;
	j.tz = tz;

	/* pass 1: one ray through each pixel centre, alpha 1 on a hit */
	for (int ty = 0; ty < th; ty++)
		for (int tx = 0; tx < j.tw; tx++) {
			int x0 = tx * NM_TILE, y0 = ty * NM_TILE;
			int x1 = x0 + NM_TILE < w ? x0 + NM_TILE : w;
			int y1 = y0 + NM_TILE < h ? y0 + NM_TILE : h;
			double cx, cy, rt, z0;

			pixel_world(&j, (x0 + x1) / 2.0, (y0 + y1) / 2.0, &cx, &cy);
			rt = 0.5 * sqrt((double)(x1 - x0) * (x1 - x0) +
					(double)(y1 - y0) * (y1 - y0)) * j.px * 1.01;
			z0 = tile_start(&j.vw, cx, cy, rt, j.eps);
			tz[ty * j.tw + tx] = z0;
			for (int y = y0; y < y1; y++)
				for (int x = x0; x < x1; x++) {
					float *p = img->px + ((size_t)y * w + x) * 4;
					double wx, wy, z, n[3];

					zc[(size_t)y * w + x] = -HUGE_VAL;
					if (z0 == -HUGE_VAL)
						continue;
					pixel_world(&j, x + 0.5, y + 0.5, &wx, &wy);
					if (!march(&j.vw, wx, wy, z0, j.eps, &z))
						continue;
					field_normal(&j.vw, wx, wy, z, n);
					zc[(size_t)y * w + x] = z;
					p[0] = (float)n[0];
					p[1] = (float)n[1];
					p[2] = (float)n[2];
					p[3] = 1.0f;
				}
		}

	/* pass 2: mark silhouette pixels (hit differs from a neighbour) and
	 * occlusion edges (a depth jump: a part in front of another) */
	for (int y = 0; y < h; y++)
		for (int x = 0; x < w; x++) {
			size_t i = (size_t)y * w + x;
			const float *p = img->px + i * 4;
			int hit = p[3] > 0.0f, mark = 0;

			for (int dy = -1; dy <= 1 && !mark; dy++)
				for (int dx = -1; dx <= 1 && !mark; dx++) {
					int nx = x + dx, ny = y + dy;
					size_t k;
					const float *q;

					if (nx < 0 || ny < 0 || nx >= w || ny >= h) {
						mark = hit;
						continue;
					}
					k = (size_t)ny * w + nx;
					q = img->px + k * 4;
					if ((q[3] > 0.0f) != hit)
						mark = 1;
					else if (hit && fabs(zc[k] - zc[i]) > 6.0 * j.px)
						mark = 1;
				}
			edge[i] = (unsigned char)mark;
		}

	/* pass 3: supersample the marked pixels */
	for (int y = 0; y < h; y++)
		for (int x = 0; x < w; x++) {
			float *p = img->px + ((size_t)y * w + x) * 4;
			double n[3], cov;

			if (!edge[(size_t)y * w + x])
				continue;
			cov = pixel_ss(&j, x, y, n);
			p[0] = (float)n[0];
			p[1] = (float)n[1];
			p[2] = (float)n[2];
			p[3] = (float)cov;
		}

	/* encode: n * .5 + .5 on the foreground, exact zeros elsewhere */
	for (size_t i = 0; i < npx; i++) {
		float *p = img->px + i * 4;

		if (p[3] > 0.0f) {
			for (int c = 0; c < 3; c++)
				p[c] = p[c] * 0.5f + 0.5f;
		} else {
			p[0] = p[1] = p[2] = p[3] = 0.0f;
		}
	}
	free(zc);
	free(edge);
	free(tz);
	return img;
fail:
	free(zc);
	free(edge);
	free(tz);
	lb_image_free(img);
	return NULL;
}
