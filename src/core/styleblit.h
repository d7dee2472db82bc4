/* The `styleblit` mode: Sykora et al. 2019's hierarchical jittered-grid
 * patch transfer, as in their public shader, with the exemplar's sphere
 * guide as its source guide. */
#ifndef LB_STYLEBLIT_H
#define LB_STYLEBLIT_H

#include <stdint.h>

#include "error.h"
#include "exmap.h"
#include "guide.h"
#include "image.h"
#include "spec.h"

/* For every foreground pixel p of `tgt` (guidance normals `n`, 3 per pixel):
 * for seed levels h = 64, 32, ..., 1 take the nearest of the 3x3 jittered
 * seeds q of the level's grid (jitter hashed from spec->seed, the level and
 * the cell), u = L(n(q)) + (p - q), and accept the first level where the
 * summed absolute difference x 255 between the encoded source guide at u
 * and the target guide at p is below spec->threshold (level 1 always
 * accepts). Then rgb(p) = mean over the foreground pixels o within
 * spec->blend_radius (square window) of s at u(o) + (p - o). `s` is the
 * prepared 3-channel exemplar, `src` its sphere guide (same size).
 * rgb_out: 3 floats per pixel (background left 0); chunk_out (may be NULL):
 * per pixel the id of the accepted chunk, numbered from 0 in raster order of
 * first appearance, -1 on the background. Returns the number of chunks, or
 * -1 with `err`. */
int lb_styleblit(const lb_image *s, const lb_guide *src, const lb_guide *tgt,
		 const float *n, const lb_spec *spec, float *rgb_out,
		 int32_t *chunk_out, lb_error *err);

/* lb_styleblit for an exemplar with a normal map of its own: `src` is
 * that map, and the seeds' u = place(n(q)) + (p - q) (exmap.h) instead of
 * L(n(q)); `place` NULL is lb_styleblit. */
int lb_styleblit_place(const lb_image *s, const lb_guide *src,
		       const lb_exmap *place, const lb_guide *tgt,
		       const float *n, const lb_spec *spec, float *rgb_out,
		       int32_t *chunk_out, lb_error *err);

/* The exemplar `s` and its source guide `src` as lb_styleblit_run reads
 * them, made once per exemplar (a job's plan keeps one for all frames):
 * copies of both, packed. NULL with `err` (lb_styleblit's errors on s and
 * src); free with lb_styleblit_src_free (NULL is a no-op). */
typedef struct lb_styleblit_src lb_styleblit_src;

lb_styleblit_src *lb_styleblit_src_new(const lb_image *s, const lb_guide *src,
				       lb_error *err);
void lb_styleblit_src_free(lb_styleblit_src *sp);

/* lb_styleblit_place on a prepared exemplar: the same output, bit for
 * bit, without packing it again. */
int lb_styleblit_run(const lb_styleblit_src *sp, const lb_exmap *place,
		     const lb_guide *tgt, const float *n, const lb_spec *spec,
		     float *rgb_out, int32_t *chunk_out, lb_error *err);

#endif
