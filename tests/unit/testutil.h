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

#include "core/error.h"
#include "core/image.h"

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
