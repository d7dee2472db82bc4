/* The built-in sample's target, computed from the arguments alone: the
 * normal map of a procedural golem (an SDF, sphere traced), so the demo needs
 * no downloads. */
#include "sample.h"

#include <math.h>
#include <stdlib.h>

#define PI 3.14159265358979323846

static double
clamp01(double v)
{
	return v < 0.0 ? 0.0 : v > 1.0 ? 1.0 : v;
}

/* The normal map: a golem (belly, chest, head with snout, brow, horns and eye
 * sockets, two arms with fists, two legs with feet) as a smooth union of
 * exact sphere, capsule and round-cone distances, so the field is 1-Lipschitz
 * and sphere tracing may take full steps. Orthographic camera looking down
 * -z; the character is turned by view_deg about y (its front swings towards
 * +x, the viewer's right, as view_deg grows). Rays are marched per 8x8 tile
 * first (a cone step that is safe for every ray of the tile), then per pixel;
 * only pixels at silhouettes and occlusion edges are supersampled.
 */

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
