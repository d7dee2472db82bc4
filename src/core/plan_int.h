/* The inside of a plan, shared by its preparation (plan.c) and the
 * per-frame render (plan_render.c); nothing outside those two includes
 * it. */
#ifndef LB_PLAN_INT_H
#define LB_PLAN_INT_H

#include "exmap.h"
#include "kmeans.h"
#include "plan.h"
#include "separate.h"
#include "styleblit.h"
#include "transfer.h"

struct lb_plan {
	lb_spec spec;		/* numbers and arrays; no strings */
	lb_separated *ex;
	int ex_w, ex_h;		/* the exemplar's size */
	lb_texels *tex;		/* packed layers for the fixed-point transfer */
	lb_guide *sphere;	/* the exemplar's own guide (styleblit): the
				 * sphere's, or the exemplar normals */
	lb_styleblit_src *sbsrc;	/* styleblit: ex->s and sphere packed
				 * once for every frame */
	lb_guide *exn;		/* lb_plan_set_exemplar_normals' copy, until
				 * lb_plan_add_exemplar */
	lb_exmap *exmap;	/* where each normal is painted, or NULL:
				 * the lit sphere's L(n) */
	const lb_guide *map;	/* one-map jobs: borrowed */
	const float *g0;	/* one-map jobs without local edits: the edited,
				 * unrotated guidance every frame rotates (the
				 * map's own normals when there are no edits) */
	float *g0_own;		/* g0 when edits made a copy */
	lb_clustering *cl0;	/* and its clustering, reused by rotation */
	lb_fgpel *pack;		/* g0 and cl0 packed for the fixed-point path */
	lb_surface_grid grid;	/* frame 0's cubes (lb_plan_set_surface) */
	int has_grid;
	const lb_plan *base;	/* lb_plan_derive: the plan whose prepared
				 * data this one borrows (and does not free) */
};

/* The frames take the fixed-point transfer (and the plan packs texels). */
int lb_plan_fixed_point(const lb_spec *s);

/* A one-map job without local edits clusters once, in the plan, and each
 * frame rotates that clustering. */
int lb_plan_reuses_clustering(const lb_spec *s);

/* The clustering of guidance n on map g: on the surface when the map has
 * a position pass, on the screen otherwise. NULL with `err`. */
lb_clustering *lb_plan_cluster(const lb_plan *p, const lb_guide *g,
			       const float *n, const lb_cancel *stop,
			       lb_error *err);

#endif
