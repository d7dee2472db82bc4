/* Live previews (preview.h). */
#include "preview.h"

#include <stdlib.h>
#include <string.h>

#include "exmap.h"
#include "shrink.h"

/* An exemplar is not made smaller than this on its longer side: below,
 * its strokes are a few pixels and the preview shows noise. */
#define MIN_EXEMPLAR_SIDE 64

struct lb_preview {
	lb_plan *plan;
	lb_guide *map;		/* borrowed by the plan */
	int w, h;
	size_t bytes;
};

/* The spec a preview prepares and renders: one map (the frame's), the
 * final layer only. */
static int
preview_spec(const lb_spec *spec, lb_spec *out, lb_error *err)
{
	*out = *spec;
	out->n_normals = 1;
	out->layers = LB_LAYER_BIT(LB_LAYER_FINAL);
	out->bit_depth = 8;
	if (spec->frames < 1)
		return lb_error_set_id(err, LB_EINVAL, LB_FIELD_ID(frames),
				       "must be at least 1");
	return 0;
}

/* The exemplar's size in a preview of a map_w-wide map at pw: by the
 * map's factor, not below MIN_EXEMPLAR_SIDE. */
static void
preview_exemplar_size(int ex_w, int ex_h, int map_w, int pw, int *ew, int *eh)
{
	double f = (double)pw / map_w;
	int side = (int)((ex_w > ex_h ? ex_w : ex_h) * f + 0.5);

	if (side < MIN_EXEMPLAR_SIDE)
		side = MIN_EXEMPLAR_SIDE;
	lb_shrink_fit(ex_w, ex_h, side, ew, eh);
}

/* The map and its derived guidance, clustering and pack; the exemplar's
 * layers and texels. */
static size_t
preview_bytes(int pw, int ph, int ew, int eh)
{
	return sizeof(lb_preview) + (size_t)pw * ph *
	       (3 * sizeof(float) * 2 + 2 * sizeof(float) + 4 + 16) +
	       (size_t)ew * eh * 4 * sizeof(float) * 4;
}

size_t
lb_preview_bytes_for(int ex_w, int ex_h, int map_w, int map_h, int size,
		     int exn)
{
	int pw, ph, ew, eh;

	lb_shrink_fit(map_w, map_h, size, &pw, &ph);
	preview_exemplar_size(ex_w, ex_h, map_w, pw, &ew, &eh);
	return preview_bytes(pw, ph, ew, eh) + (exn ? lb_exmap_bytes(ew, eh) : 0);
}

lb_preview *
lb_preview_new(const lb_spec *spec, const lb_image *exemplar,
	       const lb_guide *map, const lb_guide *map0, int size,
	       lb_error *err)
{
	return lb_preview_new_until(spec, exemplar, map, map0, size, NULL, err);
}

lb_preview *
lb_preview_new_until(const lb_spec *spec, const lb_image *exemplar,
		     const lb_guide *map, const lb_guide *map0, int size,
		     const lb_cancel *stop, lb_error *err)
{
	return lb_preview_new_exn(spec, exemplar, NULL, map, map0, size, stop,
				  err);
}

lb_preview *
lb_preview_new_exn(const lb_spec *spec, const lb_image *exemplar,
		   const lb_guide *exn, const lb_guide *map,
		   const lb_guide *map0, int size, const lb_cancel *stop,
		   lb_error *err)
{
	lb_preview *pv;
	lb_image *ex = NULL;
	lb_guide *m0 = NULL, *exs = NULL;
	lb_spec ps;
	int ew, eh;

	if (size < LB_PREVIEW_MIN_SIZE || size > LB_PREVIEW_MAX_SIZE) {
		lb_error_set(err, LB_EINVAL, "size", "size: must be %d..%d",
			     LB_PREVIEW_MIN_SIZE, LB_PREVIEW_MAX_SIZE);
		return NULL;
	}
	if (preview_spec(spec, &ps, err) < 0)
		return NULL;
	if ((pv = calloc(1, sizeof *pv)) == NULL) {
		lb_error_nomem(err, "preview");
		return NULL;
	}
	lb_shrink_fit(map->w, map->h, size, &pv->w, &pv->h);
	if ((pv->map = lb_guide_shrink(map, pv->w, pv->h, err)) == NULL)
		goto fail;
	if (pv->map->nfg == 0) {
		lb_error_set_id(err, LB_EINVAL, LB_FIELD_ID(normals),
				"the normal map has no foreground pixel at %dx%d",
				pv->w, pv->h);
		goto fail;
	}
	preview_exemplar_size(exemplar->w, exemplar->h, map->w, pv->w, &ew, &eh);
	if ((ex = lb_image_shrink(exemplar, ew, eh, err)) == NULL)
		goto fail;
	if ((pv->plan = lb_plan_alloc(&ps, err)) == NULL)
		goto fail;
	if (exn != NULL) {
		/* the exemplar's normals at the exemplar's preview size */
		if (exn->w != exemplar->w || exn->h != exemplar->h) {
			lb_error_set_id(err, LB_EINVAL, LB_FIELD_ID(exemplar_normals),
					"is %dx%d, the exemplar is %dx%d", exn->w,
					exn->h, exemplar->w, exemplar->h);
			goto fail;
		}
		if ((exs = lb_guide_shrink(exn, ew, eh, err)) == NULL ||
		    lb_plan_set_exemplar_normals(pv->plan, exs, err) < 0)
			goto fail;
	}
	if (lb_plan_add_exemplar_until(pv->plan, ex, stop, err) < 0)
		goto fail;
	lb_guide_free(exs);
	exs = NULL;
	if (map0 != NULL && map->pos != NULL) {
		int w0, h0;

		lb_shrink_fit(map0->w, map0->h, size, &w0, &h0);
		if ((m0 = lb_guide_shrink(map0, w0, h0, err)) == NULL ||
		    lb_plan_set_surface(pv->plan, m0, err) < 0)
			goto fail;
		lb_guide_free(m0);
		m0 = NULL;
	}
	if (lb_plan_add_map_until(pv->plan, pv->map, stop, err) < 0)
		goto fail;
	pv->bytes = preview_bytes(pv->w, pv->h, ew, eh) +
		    (exn != NULL ? lb_exmap_bytes(ew, eh) : 0);
	lb_image_free(ex);
	return pv;
fail:
	lb_image_free(ex);
	lb_guide_free(exs);
	lb_guide_free(m0);
	lb_preview_free(pv);
	return NULL;
}

int
lb_preview_render(const lb_preview *pv, const lb_spec *spec, int f,
		  lb_raster **out, lb_error *err)
{
	return lb_preview_render_until(pv, spec, f, NULL, out, err);
}

int
lb_preview_render_until(const lb_preview *pv, const lb_spec *spec, int f,
			const lb_cancel *stop, lb_raster **out, lb_error *err)
{
	lb_plan *p;
	lb_frame fr;
	lb_spec ps;
	int rc;

	*out = NULL;
	if (preview_spec(spec, &ps, err) < 0 ||
	    (p = lb_plan_derive(pv->plan, &ps, err)) == NULL)
		return -1;
	rc = lb_plan_render_until(p, f, NULL, stop, &fr, err);
	lb_plan_free(p);
	if (rc < 0)
		return -1;
	*out = fr.layer[LB_LAYER_FINAL];
	fr.layer[LB_LAYER_FINAL] = NULL;
	lb_frame_release(&fr);
	return 0;
}

void
lb_preview_size(const lb_preview *pv, int *w, int *h)
{
	*w = pv->w;
	*h = pv->h;
}

const lb_plan *
lb_preview_plan(const lb_preview *pv)
{
	return pv->plan;
}

size_t
lb_preview_bytes(const lb_preview *pv)
{
	return pv->bytes;
}

void
lb_preview_free(lb_preview *pv)
{
	if (pv == NULL)
		return;
	lb_plan_free(pv->plan);
	lb_guide_free(pv->map);
	free(pv);
}
