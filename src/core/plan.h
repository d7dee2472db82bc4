/* A job's render plan: what is prepared once per job and shared read-only by
 * all its frames, and the per-frame render. */
#ifndef LB_PLAN_H
#define LB_PLAN_H

#include "cancel.h"
#include "error.h"
#include "guide.h"
#include "image.h"
#include "spec.h"

typedef struct lb_plan lb_plan;

/* Seconds spent in each stage of one frame, for benchmarks and metrics. */
typedef struct lb_frame_times {
	double guidance;	/* rotate + edits */
	double cluster;
	double transfer;	/* base + detail / litsphere / styleblit */
	double layers;		/* building the output rasters */
} lb_frame_times;

/* One rendered frame: a raster for every layer the job asked for, NULL for
 * the others. Owned by the frame; release with lb_frame_release. */
typedef struct lb_frame {
	int index;
	lb_raster *layer[LB_NLAYERS];
	lb_frame_times times;
} lb_frame;

/* Prepare a job: copy the spec's numbers, prepare the exemplar (rim fill,
 * separation, sphere guide), and for a one-map job (`map` non-NULL) the
 * edited guidance and, when there are no local edits, the clustering that
 * every frame reuses by rotating its centres. For a sequence pass map = NULL
 * and give each frame its map to lb_plan_render. The plan borrows `map`: the
 * caller keeps it alive and unchanged until lb_plan_free. NULL with `err` on
 * failure. Thread-safe to use from many threads once made. */
lb_plan *lb_plan_new(const lb_spec *spec, const lb_image *exemplar,
		     const lb_guide *map, lb_error *err);

/* lb_plan_new in parts, for a caller with threads to spare: allocate the
 * plan (a copy of the spec), then add the exemplar and, for a one-map job,
 * the map. The two adds write disjoint parts of the plan and read only the
 * spec, so they may run at the same time on two threads; each is what
 * lb_plan_new does with its input, with the same errors. The plan renders
 * once both have succeeded (a sequence needs the exemplar only). 0, or -1
 * with `err`; after a failure only lb_plan_free is left to call. */
lb_plan *lb_plan_alloc(const lb_spec *spec, lb_error *err);
int lb_plan_add_exemplar(lb_plan *plan, const lb_image *exemplar, lb_error *err);
int lb_plan_add_map(lb_plan *plan, const lb_guide *map, lb_error *err);
/* lb_plan_add_exemplar that `stop` ends early (the blur polls it once a
 * row): -1 with LB_ECANCELED, the plan then only fit for lb_plan_free. */
int lb_plan_add_exemplar_until(lb_plan *plan, const lb_image *exemplar,
			       const lb_cancel *stop, lb_error *err);
/* lb_plan_add_map that `stop` ends early (between its stages and the
 * clustering's iterations): -1 with LB_ECANCELED, the plan then only fit
 * for lb_plan_free. */
int lb_plan_add_map_until(lb_plan *plan, const lb_guide *map,
			  const lb_cancel *stop, lb_error *err);

/* Give the plan the exemplar's own normal map (the job's
 * exemplar_normals): call it after lb_plan_alloc and before
 * lb_plan_add_exemplar(_until), which then finds each normal's place in
 * the painting through that map (exmap.h) rather than the lit sphere's
 * L(n), in every mode. The plan copies what it needs: the caller may free
 * exn once lb_plan_add_exemplar has returned. The size check against the
 * exemplar is lb_plan_add_exemplar's: an LB_EINVAL on exemplar_normals,
 * "is WxH, the exemplar is WxH", or "shows no normal (all transparent or
 * black)". 0, or -1 with `err` (no memory). */
int lb_plan_set_exemplar_normals(lb_plan *p, const lb_guide *exn,
				 lb_error *err);

/* The fraction (0..1) of map's foreground pixels (its own, unrotated
 * normals) whose normal the painting shows: 1.0 for the sphere. */
double lb_plan_coverage(const lb_plan *p, const lb_guide *map);

/* When the painting shows less than 95 % of the normals map needs, write
 * "the exemplar shows P % of the normals WHAT needs; the rest is filled
 * from the nearest painted normals" (P rounded down; `what` e.g. "frame
 * 0") into buf (cap bytes, truncated to fit) and return 1; else 0, buf
 * untouched. */
int lb_plan_coverage_warning(const lb_plan *p, const lb_guide *map,
			     const char *what, char *buf, size_t cap);

/* A size x size (1..LB_IMAGE_MAX_SIDE) RGBA 8-bit lit sphere of the
 * normals the exemplar normal map exn shows: those opaque white, the
 * others gray at a quarter coverage, outside the disc transparent (for
 * the form). NULL with `err`, as lb_plan_add_exemplar's for a map that
 * shows no normal. */
lb_raster *lb_coverage_sphere(const lb_guide *exn, int size,
			      lb_error *err);

/* Give a job whose maps have position passes (lb_guide.pos) the cubes
 * that every frame's surface clustering starts from: frame 0's
 * (lb_surface_grid_fit of map0), so that a frame depends on the job and
 * its own map only. A one-map job takes its map's box in lb_plan_add_map;
 * a sequence with positions needs this call before its frames render.
 * Not thread-safe: call it before the frames. 0, or -1 with `err` (out of
 * memory). */
int lb_plan_set_surface(lb_plan *plan, const lb_guide *map0, lb_error *err);

void lb_plan_free(lb_plan *plan);

/* A plan that renders `spec` from base's prepared data (the separated
 * exemplar, a one-map job's map and its clustering), shared read-only
 * and not copied: for a spec that differs from base's only in what each
 * frame reads (lighting, alpha, anchor_grid, layers, local edits), its
 * frames are those of lb_plan_new(spec, ...) on the same inputs. A spec
 * that differs in what is prepared (a field of the `prepared` column of
 * lb_param_defs or lb_enum_defs: mode, sigma, k, wp, seed, threshold,
 * blend_radius, sampling, bit depth, posterize, smooth; or one map
 * against several) is refused: NULL with an LB_EINVAL err naming the
 * first such field, the choices' before the numbers'. The
 * base must outlive the derived plan; lb_plan_free frees only what the
 * derived plan owns. This is what a live preview re-renders with while
 * a slider moves. */
lb_plan *lb_plan_derive(const lb_plan *base, const lb_spec *spec,
			lb_error *err);

/* 1 if every frame needs its own map passed to lb_plan_render. */
int lb_plan_is_sequence(const lb_plan *plan);

/* Render frame f (0-based) into `out` (overwritten; release what an earlier
 * render left in it first). `map` is the frame's normal map for a sequence
 * and must be NULL otherwise. Without local edits a sequence frame, too, is
 * clustered on its unrotated (edited) map and the cluster means rotated,
 * which equals clustering the rotated guidance. The result depends only on
 * the plan, f and map. 0, or -1 with `err` (out then holds nothing). Safe
 * to call concurrently on one plan. */
int lb_plan_render(const lb_plan *plan, int f, const lb_guide *map,
		   lb_frame *out, lb_error *err);

/* lb_plan_render that polls `stop` (cancel.h) between its stages and
 * between k-means iterations, and fails with LB_ECANCELED once it says
 * stop (a canceled job, a frame over its time limit). NULL: never. */
int lb_plan_render_until(const lb_plan *plan, int f, const lb_guide *map,
			 const lb_cancel *stop, lb_frame *out, lb_error *err);

/* Free the frame's rasters; the struct itself is the caller's. */
void lb_frame_release(lb_frame *fr);

#endif
