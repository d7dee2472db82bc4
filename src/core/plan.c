/* The per-job plan: what is prepared once per job (the exemplar, a
 * one-map job's guidance and clustering), and plans derived from it. The
 * per-frame render is plan_render.c's. */
#include "plan.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "edits.h"
#include "litsphere.h"
#include "plan_int.h"
#include "transfer.h"

/* Copy of the spec that owns its own arrays and no strings. */
static int
spec_copy(lb_spec *dst, const lb_spec *src, lb_error *err)
{
	*dst = *src;
	dst->name[0] = '\0';
	dst->exemplar = NULL;
	dst->normals = NULL;
	dst->exemplar_normals = NULL;
	dst->ex_camera = NULL;
	dst->keyframes = NULL;
	dst->local = NULL;
	if (src->n_keyframes > 0) {
		dst->keyframes = malloc(sizeof(lb_keyframe) * (size_t)src->n_keyframes);
		if (dst->keyframes == NULL)
			return lb_error_nomem(err, "plan");
		memcpy(dst->keyframes, src->keyframes,
		       sizeof(lb_keyframe) * (size_t)src->n_keyframes);
	}
	if (src->n_local > 0) {
		dst->local = malloc(sizeof(lb_local_op) * (size_t)src->n_local);
		if (dst->local == NULL)
			return lb_error_nomem(err, "plan");
		memcpy(dst->local, src->local, sizeof(lb_local_op) * (size_t)src->n_local);
	}
	return 0;
}

int
lb_plan_fixed_point(const lb_spec *s)
{
	return (s->mode == LB_MODE_MULTILAYER || s->mode == LB_MODE_LITSPHERE) &&
	       s->sampling == LB_SAMPLING_NEAREST && s->bit_depth == 8;
}

int
lb_plan_reuses_clustering(const lb_spec *s)
{
	return s->n_normals <= 1 && s->n_local == 0;
}

lb_plan *
lb_plan_alloc(const lb_spec *spec, lb_error *err)
{
	lb_plan *p = calloc(1, sizeof *p);

	if (p == NULL) {
		lb_error_nomem(err, "plan");
		return NULL;
	}
	if (spec_copy(&p->spec, spec, err) < 0) {
		lb_plan_free(p);
		return NULL;
	}
	p->spec.n_normals = spec->n_normals;
	return p;
}

int
lb_plan_add_exemplar(lb_plan *p, const lb_image *exemplar, lb_error *err)
{
	return lb_plan_add_exemplar_until(p, exemplar, NULL, err);
}

int
lb_plan_set_exemplar_normals(lb_plan *p, const lb_guide *exn, lb_error *err)
{
	size_t npx = (size_t)exn->w * exn->h;
	lb_guide *g;

	lb_guide_free(p->exn);
	p->exn = NULL;
	if ((g = lb_guide_new(exn->w, exn->h, err)) == NULL)
		return -1;
	memcpy(g->n, exn->n, sizeof(float) * 3 * npx);
	memcpy(g->alpha, exn->alpha, sizeof(float) * npx);
	g->has_alpha = exn->has_alpha;
	g->stats = exn->stats;
	lb_guide_index(g);
	p->exn = g;
	return 0;
}

/* lb_plan_add_exemplar_until with exemplar normals (exmap.h): the base
 * separated on the painted area, the painting reflected outside it (the
 * in-disc rule of any shape), the base lookup a virtual lit sphere of
 * the exemplar's size (L(n) on it needs no change in the transfer), the
 * detail anchors place(n) (plan_render.c); styleblit's source guide is
 * the normal map itself. */
static int
add_exemplar_normals(lb_plan *p, const lb_image *exemplar,
		     const lb_cancel *stop, lb_error *err)
{
	const lb_spec *spec = &p->spec;
	lb_guide *exn = p->exn;
	lb_image *vs;

	if (exn->w != exemplar->w || exn->h != exemplar->h)
		return lb_error_set_id(err, LB_EINVAL, LB_FIELD_ID(exemplar_normals),
				       "is %dx%d, the exemplar is %dx%d",
				       exn->w, exn->h, exemplar->w, exemplar->h);
	if ((p->exmap = lb_exmap_new(exn, exemplar, err)) == NULL)
		return -1;
	/* the rim fill alone: the base is blurred among normals, in the
	 * grid (lb_exmap_sphere) */
	p->ex = lb_separated_new_masked_until(exemplar, p->exmap->nearest, 0.0,
					      stop, err);
	if (p->ex == NULL)
		return -1;
	p->ex_w = exemplar->w;
	p->ex_h = exemplar->h;
	if (spec->mode == LB_MODE_STYLEBLIT) {
		p->sphere = exn;
		p->exn = NULL;
		lb_exmap_trim(p->exmap);
		p->sbsrc = lb_styleblit_src_new(p->ex->s, p->sphere, err);
		return p->sbsrc != NULL ? 0 : -1;
	}
	if (spec->mode == LB_MODE_LITSPHERE) {
		if ((vs = lb_exmap_sphere(p->exmap, p->ex->s, 0.0, stop, err)) == NULL)
			return -1;
		lb_image_free(p->ex->s);
		p->ex->s = vs;
	} else {
		lb_image *layers[2] = { p->ex->s, p->ex->base };
		size_t n = (size_t)exemplar->w * exemplar->h * 3;

		if ((vs = lb_exmap_sphere(p->exmap, p->ex->s, spec->sigma, stop,
					  err)) == NULL)
			return -1;
		/* the detail is the painting less the base of its own normal,
		 * read as the transfer reads it: where the detail is read
		 * back at its own place, the painting comes back whatever
		 * its base does across the figure (on a sphere exemplar the
		 * base is the blur there, as today) */
		for (size_t i = 0; i < n / 3; i++)
			if (p->exmap->mask[i]) {
				float u, v;

				lb_litsphere_uv(exn->n + i * 3, exemplar->w, exemplar->h, &u, &v);
				lb_sample3(vs, u, v, spec->sampling, p->ex->base->px + i * 3);
			}
		/* a painted disc keeps today's in-disc rule, any other
		 * shape is reflected into its painted area here */
		if (!lb_exmap_disc(p->exmap, p->ex->disc))
			lb_exmap_extend(p->exmap, layers, 2);
		for (size_t i = 0; i < n; i++)
			p->ex->detail->px[i] = p->ex->s->px[i] - p->ex->base->px[i];
		if (lb_plan_fixed_point(spec)) {
			p->tex = lb_texels_new_layers(vs, p->ex->s, p->ex->base,
						      p->ex->disc, err);
			lb_image_free(vs);
			if (p->tex == NULL)
				return -1;
		} else {
			lb_image_free(p->ex->base);
			p->ex->base = vs;
		}
	}
	if (lb_plan_fixed_point(spec)) {
		if (p->tex == NULL &&
		    (p->tex = lb_texels_new(p->ex, 1, err)) == NULL)
			return -1;
		lb_image_free(p->ex->s);
		lb_image_free(p->ex->base);
		lb_image_free(p->ex->detail);
		p->ex->s = p->ex->base = p->ex->detail = NULL;
	}
	lb_guide_free(p->exn);
	p->exn = NULL;
	lb_exmap_trim(p->exmap);
	return 0;
}

int
lb_plan_add_exemplar_until(lb_plan *p, const lb_image *exemplar,
			   const lb_cancel *stop, lb_error *err)
{
	const lb_spec *spec = &p->spec;

	if (p->exn != NULL)
		return add_exemplar_normals(p, exemplar, stop, err);
	/* only multilayer uses the base/detail split: skip the blur otherwise */
	p->ex = lb_separated_new_until(exemplar,
				       spec->mode == LB_MODE_MULTILAYER ? spec->sigma : 0.0,
				       stop, err);
	if (p->ex == NULL)
		return -1;
	p->ex_w = exemplar->w;
	p->ex_h = exemplar->h;
	if (spec->mode == LB_MODE_STYLEBLIT) {
		p->sphere = lb_guide_sphere(exemplar->w, exemplar->h, err);
		if (p->sphere == NULL)
			return -1;
		p->sbsrc = lb_styleblit_src_new(p->ex->s, p->sphere, err);
		if (p->sbsrc == NULL)
			return -1;
	}
	if (lb_plan_fixed_point(spec)) {
		p->tex = lb_texels_new(p->ex, spec->mode == LB_MODE_LITSPHERE, err);
		if (p->tex == NULL)
			return -1;
		/* every frame takes the fixed-point path: the float layers
		 * are not read again */
		lb_image_free(p->ex->s);
		lb_image_free(p->ex->base);
		lb_image_free(p->ex->detail);
		p->ex->s = p->ex->base = p->ex->detail = NULL;
	}
	return 0;
}

/* The first field that a plan prepares from (the tables' `prepared`
 * column, so that a derived plan cannot change it), or NULL when spec
 * only differs in what each frame reads: lighting, alpha, anchor_grid,
 * layers, local edits. */
static const char *
prepared_field(const lb_spec *a, const lb_spec *b)
{
	for (const lb_enum_def *d = lb_enum_defs; d->key != NULL; d++)
		if (d->prepared && lb_enum_value(a, d) != lb_enum_value(b, d))
			return d->key;
	for (const lb_param_def *d = lb_param_defs; d->key != NULL; d++)
		if (d->prepared && lb_param_get(a, d) != lb_param_get(b, d))
			return d->key;
	if ((a->n_normals > 1) != (b->n_normals > 1))
		return "normals";
	return NULL;
}

lb_plan *
lb_plan_derive(const lb_plan *base, const lb_spec *spec, lb_error *err)
{
	const char *field = prepared_field(&base->spec, spec);
	lb_plan *p;

	if (base->base != NULL)
		base = base->base;
	if (field != NULL) {
		lb_error_set(err, LB_EINVAL, field,
			     "%s: differs from the prepared plan's", field);
		return NULL;
	}
	if ((p = lb_plan_alloc(spec, err)) == NULL)
		return NULL;
	p->base = base;
	p->ex = base->ex;
	p->ex_w = base->ex_w;
	p->ex_h = base->ex_h;
	p->tex = base->tex;
	p->sphere = base->sphere;
	p->sbsrc = base->sbsrc;
	p->exmap = base->exmap;
	p->map = base->map;
	p->grid = base->grid;
	p->has_grid = base->has_grid;
	/* the clustering made once is the one every frame would make,
	 * unless local edits come in: then each frame clusters its own
	 * (edited, rotated) guidance, as a plan of this spec would */
	if (lb_plan_reuses_clustering(spec) && lb_plan_reuses_clustering(&base->spec)) {
		p->g0 = base->g0;
		p->cl0 = base->cl0;
		p->pack = base->pack;
	}
	return p;
}

int
lb_plan_set_surface(lb_plan *p, const lb_guide *map0, lb_error *err)
{
	lb_surface_grid_release(&p->grid);
	p->has_grid = 0;
	if (lb_surface_grid_fit(map0, p->spec.k, &p->grid, err) < 0)
		return -1;
	p->has_grid = 1;
	return 0;
}

lb_clustering *
lb_plan_cluster(const lb_plan *p, const lb_guide *g, const float *n,
	const lb_cancel *stop, lb_error *err)
{
	if (g->pos == NULL)
		return lb_cluster(g, n, p->spec.k, p->spec.wp, stop, NULL, err);
	if (!p->has_grid) {
		lb_error_set(err, LB_EINTERNAL, NULL,
			     "a job with position passes needs frame 0's box (lb_plan_set_surface)");
		return NULL;
	}
	return lb_cluster_surface(g, n, &p->grid, p->spec.k, p->spec.wp, NULL, err);
}

int
lb_plan_add_map(lb_plan *p, const lb_guide *map, lb_error *err)
{
	return lb_plan_add_map_until(p, map, NULL, err);
}

int
lb_plan_add_map_until(lb_plan *p, const lb_guide *map, const lb_cancel *stop,
		      lb_error *err)
{
	const lb_spec *spec = &p->spec;

	if (spec->n_normals > 1)
		return lb_error_set(err, LB_EINTERNAL, NULL,
				    "a sequence job takes its maps per frame");
	if (map->nfg == 0)
		return lb_error_set_id(err, LB_EINVAL, LB_FIELD_ID(normals),
				       "the normal map has no foreground pixel (all transparent or black)");
	p->map = map;
	if (!lb_plan_reuses_clustering(spec))
		return 0;
	p->g0 = map->n;
	if (spec->posterize > 0 || spec->smooth > 0.0) {
		size_t n = (size_t)map->w * map->h * 3;

		p->g0_own = malloc(sizeof(float) * n);
		if (p->g0_own == NULL)
			return lb_error_nomem(err, "guidance");
		memcpy(p->g0_own, map->n, sizeof(float) * n);
		if (lb_edits_apply(spec, map, p->g0_own, 0, err) < 0)
			return -1;
		p->g0 = p->g0_own;
	}
	if (map->pos != NULL && !p->has_grid &&
	    lb_plan_set_surface(p, map, err) < 0)
		return -1;
	if (spec->mode == LB_MODE_MULTILAYER) {
		if (lb_cancel_check(stop, err) < 0)
			return -1;
		p->cl0 = lb_plan_cluster(p, map, p->g0, stop, err);
		if (p->cl0 == NULL || lb_cancel_check(stop, err) < 0)
			return -1;
	}
	if (lb_plan_fixed_point(spec) && (p->cl0 == NULL || p->cl0->k <= 65536)) {
		p->pack = lb_fgpack_new(map, p->g0, p->cl0 ? p->cl0->labels : NULL, err);
		if (p->pack == NULL)
			return -1;
	}
	return 0;
}

lb_plan *
lb_plan_new(const lb_spec *spec, const lb_image *exemplar, const lb_guide *map,
	    lb_error *err)
{
	int sequence = spec->n_normals > 1;
	lb_plan *p;

	if (sequence != (map == NULL)) {
		lb_error_set(err, LB_EINTERNAL, NULL, sequence ?
			     "a sequence job takes its maps per frame" :
			     "a one-map job needs its normal map");
		return NULL;
	}
	p = lb_plan_alloc(spec, err);
	if (p == NULL)
		return NULL;
	if (lb_plan_add_exemplar(p, exemplar, err) < 0 ||
	    (map != NULL && lb_plan_add_map(p, map, err) < 0)) {
		lb_plan_free(p);
		return NULL;
	}
	return p;
}

void
lb_plan_free(lb_plan *p)
{
	if (p == NULL)
		return;
	free(p->spec.keyframes);
	free(p->spec.local);
	if (p->base != NULL) {	/* the rest is the base's */
		free(p);
		return;
	}
	lb_surface_grid_release(&p->grid);
	lb_separated_free(p->ex);
	lb_guide_free(p->sphere);
	lb_styleblit_src_free(p->sbsrc);
	lb_guide_free(p->exn);
	lb_exmap_free(p->exmap);
	lb_texels_free(p->tex);
	free(p->g0_own);
	lb_clustering_free(p->cl0);
	free(p->pack);
	free(p);
}

int
lb_plan_is_sequence(const lb_plan *p)
{
	return p->spec.n_normals > 1;
}

double
lb_plan_coverage(const lb_plan *p, const lb_guide *map)
{
	return p->exmap != NULL ? lb_exmap_coverage(p->exmap, map) : 1.0;
}

int
lb_plan_coverage_warning(const lb_plan *p, const lb_guide *map,
			 const char *what, char *buf, size_t cap)
{
	double c = lb_plan_coverage(p, map);
	int pc;

	if (!(c < 0.95))
		return 0;
	pc = (int)floor(c * 100.0);
	if (cap > 0 &&
	    snprintf(buf, cap, "the exemplar shows %d %% of the normals %s needs; "
		     "the rest is filled from the nearest painted normals",
		     pc, what) < 0)
		buf[0] = '\0';
	return 1;
}
