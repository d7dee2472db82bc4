/* The built-in sample's exemplar, computed from the arguments alone: a lit
 * sphere painted with brush strokes, so the demo needs no downloads. */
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

/* The exemplar: a sphere in the inscribed disc (the same geometry as
 * lb_guide_sphere), shaded by a key light from the upper left front through a
 * cool-to-warm ramp, with a cool bounce light on the lower right rim; then a
 * few thousand strokes laid along the shading's iso-lines, each coloured by
 * the shading under it; then paper grain. Stroke sizes are fractions of the
 * size, so the painting looks the same at every resolution.
 */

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
