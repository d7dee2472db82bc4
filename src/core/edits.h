/* Guidance edits of the paper's section III.A: local pseudo-light, posterize
 * and smooth, applied in that order, each followed by renormalisation. */
#ifndef LB_EDITS_H
#define LB_EDITS_H

#include "cancel.h"
#include "guide.h"
#include "spec.h"

/* Local ops: for every op, a pixel at distance r (in target pixels) from
 * (x W, y H) with r < R = radius W gets n += strength (1 - (r/R)^2)^2 dir;
 * then n is renormalised. Centres are pixel centres (x + .5, y + .5). */
void lb_edit_local(const lb_guide *g, float *n, const lb_local_op *ops,
		   int nops);

/* Replace every foreground normal by its cluster's normalised mean, K
 * clusters by lb_kmeans_normals. 0, or -1 with `err`. */
int lb_edit_posterize(const lb_guide *g, float *n, int K, uint64_t seed,
		      lb_error *err);

/* Gaussian of sigma = smooth * W pixels over the foreground only
 * (normalised convolution weighted by coverage), then renormalised;
 * background stays (0,0,0). 0, or -1 with `err`. */
int lb_edit_smooth(const lb_guide *g, float *n, double smooth, lb_error *err);

/* Every edit of the job in the paper's order; local ops only when
 * `with_local`. 0, or -1 with `err`. */
int lb_edits_apply(const lb_spec *spec, const lb_guide *g, float *n,
		   int with_local, lb_error *err);

/* lb_edits_apply that `stop` ends between the edits and between the
 * posterize k-means' iterations (-1 with an LB_ECANCELED err); NULL:
 * never. */
int lb_edits_apply_until(const lb_spec *spec, const lb_guide *g, float *n,
			 int with_local, const lb_cancel *stop, lb_error *err);

#endif
