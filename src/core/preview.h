/* A live preview: one frame of a job at a reduced size, re-rendered as
 * its parameters change. The job's inputs are made smaller (the frame's
 * normal map to `size` on its longer side, the exemplar by the same
 * factor, so the strokes keep their size relative to the figure) and a
 * plan is prepared from them once; each render then derives a plan for
 * the spec of the moment (lb_plan_derive), so that a change of the
 * lighting, alpha, anchor_grid or local edits costs a transfer, not a
 * preparation. A change of what is prepared (the inputs, the size, mode,
 * sigma, k, wp, sampling, bit depth, posterize, smooth) needs a new one.
 * Thread-safe: many renders may run on one preview at once. */
#ifndef LB_PREVIEW_H
#define LB_PREVIEW_H

#include <stddef.h>

#include "error.h"
#include "guide.h"
#include "image.h"
#include "plan.h"
#include "spec.h"

#define LB_PREVIEW_DEFAULT_SIZE 256
#define LB_PREVIEW_MAX_SIZE 512
#define LB_PREVIEW_MIN_SIZE 16

typedef struct lb_preview lb_preview;

/* Prepare frame previews of spec from its exemplar and the frame's normal
 * map (`map`; the caller's, not kept), at most `size` pixels on the
 * longer side (LB_PREVIEW_MIN_SIZE..LB_PREVIEW_MAX_SIZE). map0 is the job's
 * first map when the job is a sequence with position passes (its surface
 * clusters are fitted to frame 0), else NULL. NULL with err. */
lb_preview *lb_preview_new(const lb_spec *spec, const lb_image *exemplar,
			   const lb_guide *map, const lb_guide *map0, int size,
			   lb_error *err);

/* lb_preview_new that `stop` (cancel.h; NULL: never) ends early, in the
 * exemplar's blur and the map's clustering: NULL with LB_ECANCELED. */
lb_preview *lb_preview_new_until(const lb_spec *spec, const lb_image *exemplar,
				 const lb_guide *map, const lb_guide *map0,
				 int size, const lb_cancel *stop, lb_error *err);

/* lb_preview_new_until for a job with exemplar normals: exn (the
 * caller's, not kept; the exemplar's size, else LB_EINVAL on
 * exemplar_normals) is made smaller with the exemplar; NULL: the
 * sphere, lb_preview_new_until. */
lb_preview *lb_preview_new_exn(const lb_spec *spec, const lb_image *exemplar,
			       const lb_guide *exn, const lb_guide *map,
			       const lb_guide *map0, int size,
			       const lb_cancel *stop, lb_error *err);

/* What lb_preview_bytes will say for a preview of a map_w x map_h map
 * and an ex_w x ex_h exemplar at `size`, with exemplar normals when exn
 * is not 0 (their lookup, exmap.h, counted as if every pixel were
 * painted), known before preparing it (so a cache can refuse what it
 * cannot keep). */
size_t lb_preview_bytes_for(int ex_w, int ex_h, int map_w, int map_h,
			    int size, int exn);

/* Render frame f of spec (which must prepare as the preview's spec did:
 * else LB_EINVAL naming the field) into *out, the final layer at the
 * preview's size (free with lb_raster_free). 0, or -1 with err. */
int lb_preview_render(const lb_preview *pv, const lb_spec *spec, int f,
		      lb_raster **out, lb_error *err);

/* The preview's size, and about how much memory it holds (for a cache
 * bounded in bytes). */
/* lb_preview_render polling `stop` between its stages. */
int lb_preview_render_until(const lb_preview *pv, const lb_spec *spec, int f,
			    const lb_cancel *stop, lb_raster **out,
			    lb_error *err);

void lb_preview_size(const lb_preview *pv, int *w, int *h);

/* The plan the preview prepared (the preview's: valid while it is; read
 * only), e.g. for lb_plan_coverage_warning of the frame's map. */
const lb_plan *lb_preview_plan(const lb_preview *pv);
size_t lb_preview_bytes(const lb_preview *pv);

void lb_preview_free(lb_preview *pv);

#endif
