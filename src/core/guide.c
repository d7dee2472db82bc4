/* Decoding normal-map images into unit normals and building sphere guides. */
#include "guide.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <stdio.h>
#include <string.h>

lb_guide *
lb_guide_new(int w, int h, lb_error *err)
{
	lb_guide *g;
	size_t npx, bytes;

	if (w <= 0 || h <= 0 || w > LB_IMAGE_MAX_SIDE || h > LB_IMAGE_MAX_SIDE) {
		lb_error_set(err, LB_ELIMIT, NULL,
			     "normal map size %dx%d is outside 1..%d per side",
			     w, h, LB_IMAGE_MAX_SIDE);
		return NULL;
	}
	npx = (size_t)w * h;
	if (lb_size_mul(npx, 3, sizeof(float), LB_IMAGE_MAX_BYTES, &bytes, err) < 0)
		return NULL;
	g = calloc(1, sizeof *g);
	if (g == NULL)
		goto nomem;
	g->w = w;
	g->h = h;
	g->n = calloc(npx * 3, sizeof(float));
	g->alpha = calloc(npx, sizeof(float));
	g->fg = malloc(npx * sizeof(uint32_t));
	if (g->n == NULL || g->alpha == NULL || g->fg == NULL)
		goto nomem;
	return g;
nomem:
	lb_guide_free(g);
	lb_error_nomem(err, "normal map");
	return NULL;
}

void
lb_guide_free(lb_guide *g)
{
	if (g == NULL)
		return;
	free(g->n);
	free(g->alpha);
	free(g->fg);
	free(g->pos);
	free(g);
}

void
lb_guide_index(lb_guide *g)
{
	size_t npx = (size_t)g->w * g->h;
	uint32_t m = 0;

	for (size_t i = 0; i < npx; i++)
		if (g->alpha[i] > 0.0f)
			g->fg[m++] = (uint32_t)i;
	g->nfg = m;
}

int
lb_guide_conv_for(const lb_spec *spec, int map, int float_samples,
		  lb_guide_conv *cv, lb_error *err)
{
	memset(cv, 0, sizeof *cv);
	/* guide.alpha auto is decided by io/map.c from a straight decode */
	cv->unpremultiply = spec->map_alpha == LB_ALPHA_PREMULTIPLIED;
	cv->signed_values = spec->encoding == LB_ENCODING_SIGNED ||
			    (spec->encoding == LB_ENCODING_AUTO && float_samples);
	cv->fg_by_length = float_samples;
	cv->flip_y = spec->flip_y;
	cv->flip_z = spec->flip_z;
	if (spec->space == LB_SPACE_WORLD && spec->n_camera > 0) {
		int k = map < spec->n_camera ? map : 0;
		const double *c = spec->camera[k];
		char which[24] = "";

		for (int col = 0; col < 3; col++) {
			double x = c[col], y = c[4 + col], z = c[8 + col];
			double len = sqrt(x * x + y * y + z * z);

			if (!(len > 1e-9) || !isfinite(len)) {
				if (spec->n_camera > 1)
					snprintf(which, sizeof which, "[%d]", k);
				return lb_error_set(err, LB_EINVAL, "guide.camera",
						    "guide.camera%s: the matrix has no rotation (column %d is zero)",
						    which, col);
			}
			/* row `col` of R^T is column `col` of R */
			cv->m[col * 3 + 0] = x / len;
			cv->m[col * 3 + 1] = y / len;
			cv->m[col * 3 + 2] = z / len;
		}
		cv->rotate = 1;
	}
	if (spec->projection == LB_PROJECTION_PERSPECTIVE) {
		cv->perspective = 1;
		cv->tan_half_fov = tan(spec->fov * M_PI / 360.0);
	}
	return 0;
}

/* n in the view basis of pixel (x, y) of a w x h perspective image: the
 * direction to the eye v, x' = norm(v.z, 0, -v.x), y' = v cross x' (the
 * matcap basis of three.js's MeshMatcapMaterial); the identity at the
 * centre. */
static void
view_basis(const lb_guide_conv *cv, int x, int y, int w, int h, double n[3])
{
	double sx = ((x + 0.5) / w * 2.0 - 1.0) * cv->tan_half_fov;
	double sy = (1.0 - (y + 0.5) / h * 2.0) * cv->tan_half_fov * h / w;
	double vl = sqrt(sx * sx + sy * sy + 1.0);
	double v[3] = { -sx / vl, -sy / vl, 1.0 / vl };
	double xl = sqrt(v[2] * v[2] + v[0] * v[0]);
	double bx[3] = { v[2] / xl, 0.0, -v[0] / xl };
	double by[3] = { v[1] * bx[2] - v[2] * bx[1], v[2] * bx[0] - v[0] * bx[2],
			 v[0] * bx[1] - v[1] * bx[0] };
	double r[3];

	r[0] = bx[0] * n[0] + bx[1] * n[1] + bx[2] * n[2];
	r[1] = by[0] * n[0] + by[1] * n[1] + by[2] * n[2];
	r[2] = v[0] * n[0] + v[1] * n[1] + v[2] * n[2];
	n[0] = r[0];
	n[1] = r[1];
	n[2] = r[2];
}

/* Count what lb_guide_stats holds for one foreground pixel: samples v,
 * coverage a (in (0, 1]), `alpha` when the map has an alpha channel. */
static void
note_samples(lb_guide_stats *st, const float *v, float a, int alpha,
	     int signed_values)
{
	double len = 0, tol = LB_GUIDE_UNIT_TOL;

	if (!alpha || a >= 0.99f) {
		for (int k = 0; k < 3; k++) {
			double n = signed_values ? v[k] : 2.0 * v[k] - 1.0;

			len += n * n;
		}
		st->covered++;
		if (fabs(sqrt(len) - 1.0) > tol)
			st->off_unit++;
		return;
	}
	if (a < 0.35f || a > 0.85f)
		return;
	st->fringe++;
	for (int p = 0; p < 2; p++) {
		double d = p == 0 ? 1.0 : a;

		len = 0;
		for (int k = 0; k < 3; k++) {
			double n = signed_values ? v[k] / d : 2.0 * v[k] / d - 1.0;

			len += n * n;
		}
		if (fabs(sqrt(len) - 1.0) <= tol)
			st->fit[p]++;
	}
}

void
lb_guide_put_row(lb_guide *g, int y, const float *row, int c,
		 const lb_guide_conv *cv)
{
	static const lb_guide_conv zero;
	size_t i0 = (size_t)y * g->w;

	if (cv == NULL)
		cv = &zero;
	for (int x = 0; x < g->w; x++) {
		const float *v = row + (size_t)x * c;
		size_t i = i0 + x;
		float a = c == 4 ? v[3] : 1.0f;
		double n[3], len;

		if (c == 3 && !cv->fg_by_length &&
		    v[0] == 0.0f && v[1] == 0.0f && v[2] == 0.0f)
			continue;
		if (!(a > 0.0f))
			continue;
		if (a > 1.0f)
			a = 1.0f;
		for (int k = 0; k < 3; k++) {
			double s = v[k];

			if (cv->unpremultiply && a < 1.0f)
				s /= a;
			n[k] = cv->signed_values ? s : 2.0 * s - 1.0;
		}
		if (cv->flip_y)
			n[1] = -n[1];
		if (cv->flip_z)
			n[2] = -n[2];
		len = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
		if (!(len > 1e-12) || !isfinite(len))
			continue;
		if (c == 3 && cv->fg_by_length && !(len > 0.5))
			continue;
		note_samples(&g->stats, v, a, c == 4, cv->signed_values);
		if (cv->rotate) {
			const double *m = cv->m;
			double r[3];

			for (int k = 0; k < 3; k++)
				r[k] = m[k * 3] * n[0] + m[k * 3 + 1] * n[1] +
				       m[k * 3 + 2] * n[2];
			n[0] = r[0];
			n[1] = r[1];
			n[2] = r[2];
		}
		if (cv->perspective)
			view_basis(cv, x, y, g->w, g->h, n);
		g->n[i * 3 + 0] = (float)(n[0] / len);
		g->n[i * 3 + 1] = (float)(n[1] / len);
		g->n[i * 3 + 2] = (float)(n[2] / len);
		g->alpha[i] = a;
	}
}

int
lb_guide_check_channels(int c, lb_error *err)
{
	if (c == 3 || c == 4)
		return 0;
	return lb_error_set(err, LB_EFORMAT, NULL,
			    "a normal map needs RGB or RGBA samples, this image has %d channel%s",
			    c, c == 1 ? "" : "s");
}

lb_guide *
lb_guide_from_image(const lb_image *img, int flip_y, lb_error *err)
{
	lb_guide_conv cv = { 0 };
	lb_guide *g;

	if (lb_guide_check_channels(img->c, err) < 0)
		return NULL;
	g = lb_guide_new(img->w, img->h, err);
	if (g == NULL)
		return NULL;
	g->has_alpha = img->c == 4;
	cv.flip_y = flip_y;
	for (int y = 0; y < img->h; y++)
		lb_guide_put_row(g, y, img->px + (size_t)y * img->w * img->c, img->c,
				 &cv);
	lb_guide_index(g);
	return g;
}

#define COVERED 0.99f

unsigned
lb_guide_conventions(const lb_guide *g)
{
	static const int dx[4] = { 1, -1, 0, 0 }, dy[4] = { 0, 0, 1, -1 };
	size_t agree_x = 0, against_x = 0, agree_y = 0, against_y = 0, away = 0;
	unsigned flags = 0;

	for (uint32_t k = 0; k < g->nfg; k++) {
		uint32_t i = g->fg[k];
		int x = (int)(i % (uint32_t)g->w), y = (int)(i / (uint32_t)g->w);
		const float *n = g->n + (size_t)i * 3;
		int ox = 0, oy = 0;

		if (n[2] < 0)
			away++;
		/* the silhouette of the covered pixels: an antialiased fringe
		 * (premultiplied ones above all) has no trustworthy normal */
		if (g->alpha[i] < COVERED)
			continue;
		for (int d = 0; d < 4; d++) {
			int u = x + dx[d], v = y + dy[d];

			if (u < 0 || v < 0 || u >= g->w || v >= g->h)
				continue;	/* the frame's edge is no silhouette */
			if (!(g->alpha[(size_t)v * g->w + u] >= COVERED)) {
				ox += dx[d];
				oy -= dy[d];	/* image rows go down, y goes up */
			}
		}
		if (ox != 0 && fabsf(n[0]) > 0.2f)
			(n[0] > 0) == (ox > 0) ? agree_x++ : against_x++;
		if (oy != 0 && fabsf(n[1]) > 0.2f)
			(n[1] > 0) == (oy > 0) ? agree_y++ : against_y++;
	}
	/* y alone inverted, with x as it should be: a DirectX-style map */
	if (agree_y + against_y >= 16 && against_y > 2 * agree_y &&
	    agree_x > against_x)
		flags |= LB_GUIDE_Y_INWARD;
	if (g->nfg >= 16 && away * 2 > g->nfg)
		flags |= LB_GUIDE_Z_AWAY;
	return flags;
}

int
lb_guide_warning(unsigned flags, const lb_spec *spec, char *buf, size_t size)
{
	int n = 0, r = 0;
	size_t used = 0;

	buf[0] = '\0';
	if (flags & LB_GUIDE_Y_INWARD) {
		r = snprintf(buf, size,
			     "the normals' y points into the figure at its silhouette: the map looks DirectX-style; set guide.y to %s",
			     spec->flip_y ? "up" : "down");
		n++;
		used = r > 0 && (size_t)r < size ? (size_t)r : size - 1;
	}
	if (flags & LB_GUIDE_Z_AWAY) {
		r = snprintf(buf + used, size - used, "%s%s", n ? "\n" : "",
			     spec->space == LB_SPACE_VIEW
			     ? "most normals face away from the viewer (n.z < 0): the map looks like world space without a camera (set guide.space to world and give guide.camera) or like z pointing away (set guide.z to away)"
			     : "most normals face away from the viewer (n.z < 0) even in the camera's space: check guide.camera, or set guide.z");
		if (spec->flip_z && spec->space == LB_SPACE_VIEW)
			r = snprintf(buf + used, size - used, "%s%s", n ? "\n" : "",
				     "most normals face away from the viewer (n.z < 0) with guide.z away: set guide.z to toward");
		n++;
	}
	(void)r;
	return n;
}

int
lb_guide_check_position(const lb_guide *g, const lb_image *pos, lb_error *err)
{
	size_t npx = (size_t)g->w * g->h, differ = 0;

	if (pos->w != g->w || pos->h != g->h)
		return lb_error_set(err, LB_EINVAL, "guide.position",
				    "guide.position: the pass is %dx%d, the normal map %dx%d",
				    pos->w, pos->h, g->w, g->h);
	if (pos->c < 3)
		return lb_error_set(err, LB_EINVAL, "guide.position",
				    "guide.position: a position pass needs 3 channels, this one has %d",
				    pos->c);
	for (size_t i = 0; i < npx; i++) {
		const float *p = pos->px + i * pos->c;
		int covered = pos->c >= 4 ? p[3] > 0
					  : p[0] != 0 || p[1] != 0 || p[2] != 0;

		if (covered != (g->alpha[i] > 0))
			differ++;
	}
	if (differ * 100 > (g->nfg > 0 ? g->nfg : 1))
		return lb_error_set(err, LB_EINVAL, "guide.position",
				    "guide.position: its foreground differs from the normal map's in %zu pixels (of %u covered)",
				    differ, g->nfg);
	return 0;
}

int
lb_guide_set_position(lb_guide *g, const lb_image *pos, lb_error *err)
{
	float *out, last[3] = { 0, 0, 0 };

	if (lb_guide_check_position(g, pos, err) < 0)
		return -1;
	out = calloc((size_t)g->w * g->h * 3, sizeof(float));
	if (out == NULL)
		return lb_error_nomem(err, "position pass");
	for (uint32_t j = 0; j < g->nfg; j++) {
		size_t i = g->fg[j];
		const float *p = pos->px + i * pos->c;
		float a = pos->c >= 4 ? p[3] : 1.0f;
		int covered = pos->c >= 4 ? a > 0 : p[0] != 0 || p[1] != 0 || p[2] != 0;

		if (covered && isfinite(p[0]) && isfinite(p[1]) && isfinite(p[2])) {
			float s = a > 0.0f && a < 1.0f ? 1.0f / a : 1.0f;

			last[0] = p[0] * s;
			last[1] = p[1] * s;
			last[2] = p[2] * s;
		}
		memcpy(out + i * 3, last, sizeof last);
	}
	free(g->pos);
	g->pos = out;
	return 0;
}

void
lb_guide_position_box(const lb_guide *g, float box[6])
{
	for (int d = 0; d < 3; d++) {
		box[d] = FLT_MAX;
		box[d + 3] = -FLT_MAX;
	}
	for (uint32_t j = 0; j < g->nfg; j++) {
		const float *p = g->pos + (size_t)g->fg[j] * 3;

		for (int d = 0; d < 3; d++) {
			box[d] = p[d] < box[d] ? p[d] : box[d];
			box[d + 3] = p[d] > box[d + 3] ? p[d] : box[d + 3];
		}
	}
	if (g->nfg == 0)
		memset(box, 0, sizeof(float) * 6);
}

lb_guide *
lb_guide_sphere(int w, int h, lb_error *err)
{
	lb_guide *g = lb_guide_new(w, h, err);

	if (g == NULL)
		return NULL;
	for (int y = 0; y < h; y++)
		for (int x = 0; x < w; x++) {
			double nx = (x + 0.5) / w * 2.0 - 1.0;
			double ny = 1.0 - (y + 0.5) / h * 2.0;
			double d2 = nx * nx + ny * ny;
			size_t i = (size_t)y * w + x;

			if (d2 >= 1.0)
				continue;
			g->n[i * 3 + 0] = (float)nx;
			g->n[i * 3 + 1] = (float)ny;
			g->n[i * 3 + 2] = (float)sqrt(1.0 - d2);
			g->alpha[i] = 1.0f;
		}
	lb_guide_index(g);
	return g;
}
