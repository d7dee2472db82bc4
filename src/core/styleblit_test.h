/* The styleblit source's test-only knobs (styleblit_src.h): which fast
 * paths a source may take and which it took, for the tests that compare
 * them with the tables bit for bit. Included by the tests and
 * styleblit_src.c only; programs use lb_styleblit_src_new. */
#ifndef LB_STYLEBLIT_TEST_H
#define LB_STYLEBLIT_TEST_H

#include "styleblit.h"

#define LB_SB_SPHERE 1	/* the plain sphere guide computed, not looked up */
#define LB_SB_EIGHT 2	/* 8-bit colours through k / 255.0f */

/* lb_styleblit_src_new taking at most the paths in `allow` (0: tables
 * only). */
lb_styleblit_src *lb_styleblit_src_new_paths(const lb_image *s,
					     const lb_guide *src, int allow,
					     lb_error *err);

/* The paths sp takes (LB_SB_* bits). */
int lb_styleblit_src_paths(const lb_styleblit_src *sp);

#endif
