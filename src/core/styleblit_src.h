/* The exemplar as the styleblit passes read it (lb_styleblit_src,
 * styleblit.h), made once per exemplar by styleblit_src.c. Internal to
 * styleblit.c and styleblit_src.c.
 *
 * Why it exists: at 1024^2 the chunk search and the vote are bound by
 * their lookups into the exemplar (one source-guide normal per level
 * tried, one colour per voting tap, at places the chunks scatter over the
 * exemplar), and the float arrays of a 486^2 exemplar (normals, alpha,
 * colours: 6.6 MB) do not stay in a core's cache. So the common cases take
 * no table or a small one, and each keeps the floats the arrays hold, bit
 * for bit, so the frames do not change:
 * - the plain sphere guide (lb_guide_sphere, which the plan gives an
 *   exemplar without normals of its own) is computed from the pixel: its
 *   normal is (nx(x), ny(y), sqrt(1 - nx^2 - ny^2)) in double, rounded to
 *   float, and the per column and per row terms fit in the L1 cache;
 * - an 8-bit exemplar's colours, each some k / 255.0f as the PNG decoder
 *   makes them, are kept as the three k of a pixel in 4 bytes (a quarter
 *   of the floats) and read back through the 256 floats k / 255.0f.
 * Both are checked on every pixel when the source is made; an exemplar
 * that is neither takes a packed table of 16 bytes a pixel (one cache line
 * a lookup, not two or three). */
#ifndef LB_STYLEBLIT_SRC_H
#define LB_STYLEBLIT_SRC_H

#include <math.h>
#include <stddef.h>
#include <stdint.h>

#include "styleblit.h"

/* One pixel's three floats, padded to a 16-byte cell. */
typedef struct sb_px4 {
	float v[4];
} __attribute__((aligned(16))) sb_px4;

struct lb_styleblit_src {
	int w, h;
	/* the source guide: sphere = 1 with its terms, else the table g of
	 * normals, (-1, -1, -1) off the guide's foreground (what the
	 * acceptance test compares a background exemplar pixel as) */
	int sphere;
	float *fx, *fy;		/* (float)nx per column, (float)ny per row */
	double *dx2, *dy2;	/* nx^2, ny^2 in double */
	sb_px4 *g;
	/* the colours: c8 (r | g << 8 | b << 16, each k of k / 255.0f) with
	 * lut8, or the table c */
	uint32_t *c8;
	float lut8[256];
	sb_px4 *c;
};

/* lb_styleblit's checks of the exemplar and its source guide (both not
 * NULL): 0, or -1 with `err`. */
int lb_styleblit_check_source(const lb_image *s, const lb_guide *src,
			      lb_error *err);

/* The source guide's normal at exemplar pixel (x, y), as the acceptance
 * test compares it. */
static inline void
sb_src_normal(const lb_styleblit_src *s, int x, int y, float *n)
{
	if (s->sphere) {
		const double d2 = s->dx2[x] + s->dy2[y];

		if (d2 >= 1.0) {
			n[0] = n[1] = n[2] = -1.0f;
		} else {
			n[0] = s->fx[x];
			n[1] = s->fy[y];
			n[2] = (float)sqrt(1.0 - d2);
		}
	} else {
		const float *g = s->g[(size_t)y * s->w + x].v;

		n[0] = g[0];
		n[1] = g[1];
		n[2] = g[2];
	}
}

/* Ask for the colour at (x, y) to be in the cache: the vote reads it (or
 * its neighbours) r rows later, and a 486^2 exemplar's colours are too
 * many for a core's L2 next to the frame's streams, so without the hint
 * the vote waits on the L3 at nearly every tap. A hint only: nothing
 * read changes. */
static inline void
sb_src_prefetch_colour(const lb_styleblit_src *s, int x, int y)
{
	const size_t i = (size_t)y * s->w + x;

	if (s->c8 != NULL)
		__builtin_prefetch(s->c8 + i);
	else
		__builtin_prefetch(s->c + i);
}

#endif
