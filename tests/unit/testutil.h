/* Shared by the cmocka unit tests: includes in the order cmocka needs and a
 * few generators of test data (each test makes its own). */
#ifndef LB_TESTUTIL_H
#define LB_TESTUTIL_H

#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <math.h>

#include <cmocka.h>

#include <dirent.h>
#include <limits.h>
#include <sys/stat.h>
#include <unistd.h>

#include "../rm_rf.h"
#include "core/error.h"
#include "core/image.h"
#include "core/spec.h"

/* |a - b| <= eps in double precision (cmocka's assert_float_equal works in
 * float and does not parenthesise its arguments). */
#define tu_assert_near(a, b, eps)					\
	do {								\
		double tu_a_ = (double)(a), tu_b_ = (double)(b);	\
		if (!(fabs(tu_a_ - tu_b_) <= (double)(eps)))		\
			fail_msg("%s = %.12g, expected %.12g +- %g", #a,	\
				 tu_a_, tu_b_, (double)(eps));		\
	} while (0)

/* Temporary folders of the tests that write files. tu_tmpdir_new makes
 * /tmp/lb-test-NAME.XXXXXX into buf (0, or -1); tu_rm_rf removes it. */
static inline int
tu_tmpdir_new(char *buf, size_t cap, const char *name)
{
	int n = snprintf(buf, cap, "/tmp/lb-test-%s.XXXXXX", name);

	return n < 0 || (size_t)n >= cap || mkdtemp(buf) == NULL ? -1 : 0;
}

/* "DIR/NAME" into out; fails the test when it does not fit. */
static inline void
tu_path_in(char *out, size_t n, const char *dir, const char *name)
{
	assert_true(snprintf(out, n, "%s/%s", dir, name) < (int)n);
}

/* Write len bytes of data to path; fails the test when it cannot. */
static inline void
tu_put_file(const char *path, const void *data, size_t len)
{
	FILE *f = fopen(path, "wb");

	assert_non_null(f);
	assert_int_equal(fwrite(data, 1, len, f), len);
	assert_int_equal(fclose(f), 0);
}

/* The names in dir, dot files too ("." and ".." left out), sorted,
 * comma-separated into out. */
static inline void
tu_list_dir(const char *dir, char *out, size_t n)
{
	struct dirent **ents;
	int k = scandir(dir, &ents, NULL, alphasort);
	size_t used = 0;

	assert_true(k >= 0);
	out[0] = '\0';
	for (int i = 0; i < k; i++) {
		if (strcmp(ents[i]->d_name, ".") && strcmp(ents[i]->d_name, "..")) {
			int w = snprintf(out + used, n - used, "%s%s",
					 used ? "," : "", ents[i]->d_name);

			assert_true(w > 0 && (size_t)w < n - used);
			used += (size_t)w;
		}
		free(ents[i]);
	}
	free(ents);
}

/* The method's headline numbers as the issue states them, independent of
 * the defaults table (which the tests compare against separately). */
static inline void
tu_assert_issue_defaults(const lb_spec *s)
{
	assert_true(s->sigma == 0.03);
	assert_int_equal(s->k, 200);
	assert_true(s->wp == 4.0);
	assert_true(s->alpha == 1.5);
	assert_true(s->threshold == 24);
	assert_int_equal(s->blend_radius, 1);
	assert_true(s->theta0 == 0 && s->theta1 == 0);
	assert_true(s->phi0 == -30 && s->phi1 == 30);
}


/* A w x h x c image filled with a deterministic pattern in [0, 1]. */
static inline lb_image *
tu_pattern_image(int w, int h, int c, unsigned seed)
{
	lb_image *img = lb_image_new(w, h, c, NULL);
	uint32_t s = seed * 2654435761u + 1u;

	assert_non_null(img);
	for (size_t i = 0; i < (size_t)w * h * c; i++) {
		s = s * 1664525u + 1013904223u;
		img->px[i] = (float)((s >> 8) & 0xff) / 255.0f;
	}
	return img;
}

/* A w x h RGBA normal-map image (n * .5 + .5) of a sphere of radius
 * r * min(w, h) / 2 at the centre, stored at 16-bit precision; background
 * (0,0,0,0). */
static inline lb_image *
tu_sphere_normals(int w, int h, double r)
{
	lb_image *img = lb_image_new(w, h, 4, NULL);
	double R = r * (w < h ? w : h) / 2.0;

	assert_non_null(img);
	for (int y = 0; y < h; y++)
		for (int x = 0; x < w; x++) {
			double dx = (x + 0.5 - w / 2.0) / R;
			double dy = (h / 2.0 - (y + 0.5)) / R;
			double d2 = dx * dx + dy * dy;
			float *p = img->px + ((size_t)y * w + x) * 4;

			if (d2 >= 1.0)
				continue;
			p[0] = (float)(round((dx * 0.5 + 0.5) * 65535) / 65535);
			p[1] = (float)(round((dy * 0.5 + 0.5) * 65535) / 65535);
			p[2] = (float)(round((sqrt(1 - d2) * 0.5 + 0.5) * 65535) / 65535);
			p[3] = 1.0f;
		}
	return img;
}

#endif

#include "core/guide.h"

/* A guide of a bumpy sphere: the sphere of tu_sphere_normals with ripples
 * added so normals vary at several scales, as on a real character. */
static inline lb_guide *
tu_bumpy_guide(int w, int h)
{
	lb_image *img = tu_sphere_normals(w, h, 0.9);
	lb_guide *g;

	for (int y = 0; y < h; y++)
		for (int x = 0; x < w; x++) {
			float *p = img->px + ((size_t)y * w + x) * 4;

			if (p[3] == 0.0f)
				continue;
			p[0] += 0.08f * (float)sin(x * 0.21 + 0.3 * y);
			p[1] += 0.08f * (float)cos(y * 0.17 - 0.1 * x);
		}
	g = lb_guide_from_image(img, 0, NULL);
	assert_non_null(g);
	lb_image_free(img);
	return g;
}

/* A figure (an ellipsoid with ripples) as seen after turning the view by
 * `yaw` degrees about y and moving it `dx` pixels right; `sliver` adds a
 * row of coverage along its top edge, as a turning figure reveals. */
static inline lb_guide *
tu_turned_figure(int w, int h, double yaw, int dx, int sliver)
{
	lb_image *img = lb_image_new(w, h, 4, NULL);
	double cy = cos(yaw * M_PI / 180), sy = sin(yaw * M_PI / 180);
	lb_guide *g;

	assert_non_null(img);
	for (int y = 0; y < h; y++)
		for (int x = 0; x < w; x++) {
			double u = (x - dx + 0.5 - w / 2.0) / (0.42 * w);
			double v = (h / 2.0 - (y + 0.5)) / (0.4 * h);
			double d2 = u * u + v * v, n[3], l;
			float *p = img->px + ((size_t)y * w + x) * 4;
			int in = d2 < 1.0 ||
				 (sliver && v > 0 && (u * u + (v - 0.012) * (v - 0.012)) < 1.0);

			if (!in)
				continue;
			d2 = d2 < 0.999 ? d2 : 0.999;
			n[0] = u + 0.1 * sin(9 * u + 4 * v);
			n[1] = v + 0.1 * cos(7 * v - 3 * u);
			n[2] = sqrt(1 - d2);
			l = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
			n[0] /= l, n[1] /= l, n[2] /= l;
			/* the view turns: the normals turn the other way */
			double rx = cy * n[0] - sy * n[2], rz = sy * n[0] + cy * n[2];

			p[0] = (float)(rx * 0.5 + 0.5);
			p[1] = (float)(n[1] * 0.5 + 0.5);
			p[2] = (float)(rz * 0.5 + 0.5);
			p[3] = 1.0f;
		}
	g = lb_guide_from_image(img, 0, NULL);
	assert_non_null(g);
	lb_image_free(img);
	return g;
}
