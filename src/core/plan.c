/* The per-job plan and the per-frame render of all three modes. */
#include "plan.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "clock.h"
#include "edits.h"
#include "kmeans.h"
#include "layers.h"
#include "lighting.h"
#include "litsphere.h"
#include "separate.h"
#include "styleblit.h"
#include "transfer.h"

struct lb_plan {
	lb_spec spec;		/* numbers and arrays; no strings */
	lb_exemplar *ex;
	int ex_w, ex_h;		/* the exemplar's size */
	lb_texels *tex;		/* packed layers for the fixed-point transfer */
	lb_guide *sphere;	/* the exemplar's own guide (styleblit) */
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

/* Copy of the spec that owns its own arrays and no strings. */
static int
spec_copy(lb_spec *dst, const lb_spec *src, lb_error *err)
{
	*dst = *src;
	dst->name[0] = '\0';
	dst->exemplar = NULL;
	dst->normals = NULL;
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

/* The frames take the fixed-point transfer (and the plan packs texels). */
static int
fixed_point(const lb_spec *s)
{
	return (s->mode == LB_MODE_MULTILAYER || s->mode == LB_MODE_LITSPHERE) &&
	       s->sampling == LB_SAMPLING_NEAREST && s->bit_depth == 8;
}

static int
reuses_clustering(const lb_spec *s)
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
lb_plan_add_exemplar_until(lb_plan *p, const lb_image *exemplar,
			   const lb_cancel *stop, lb_error *err)
{
	const lb_spec *spec = &p->spec;

	/* only multilayer uses the base/detail split: skip the blur otherwise */
	p->ex = lb_exemplar_new_until(exemplar,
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
	}
	if (fixed_point(spec)) {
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

/* The first field that a plan prepares from (so that a derived plan
 * cannot change it), or NULL when spec only differs in what each frame
 * reads: lighting, alpha, anchor_grid, layers, local edits. */
static const char *
prepared_field(const lb_spec *a, const lb_spec *b)
{
	if (a->mode != b->mode)
		return "mode";
	if (a->sigma != b->sigma)
		return "params.sigma";
	if (a->k != b->k)
		return "params.k";
	if (a->wp != b->wp)
		return "params.wp";
	if (a->seed != b->seed)
		return "params.seed";
	if (a->threshold != b->threshold)
		return "params.threshold";
	if (a->blend_radius != b->blend_radius)
		return "params.blend_radius";
	if (a->sampling != b->sampling)
		return "params.sampling";
	if (a->bit_depth != b->bit_depth)
		return "output.bit_depth";
	if (a->posterize != b->posterize)
		return "edits.posterize";
	if (a->smooth != b->smooth)
		return "edits.smooth";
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
	p->map = base->map;
	p->grid = base->grid;
	p->has_grid = base->has_grid;
	/* the clustering made once is the one every frame would make,
	 * unless local edits come in: then each frame clusters its own
	 * (edited, rotated) guidance, as a plan of this spec would */
	if (reuses_clustering(spec) && reuses_clustering(&base->spec)) {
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

/* The clustering of guidance n on map g: on the surface when the map has
 * a position pass, on the screen otherwise. */
static lb_clustering *
cluster(const lb_plan *p, const lb_guide *g, const float *n,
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
	if (!reuses_clustering(spec))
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
		p->cl0 = cluster(p, map, p->g0, stop, err);
		if (p->cl0 == NULL || lb_cancel_check(stop, err) < 0)
			return -1;
	}
	if (fixed_point(spec) && (p->cl0 == NULL || p->cl0->k <= 65536)) {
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
	lb_exemplar_free(p->ex);
	lb_guide_free(p->sphere);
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

void
lb_frame_release(lb_frame *fr)
{
	if (fr == NULL)
		return;
	for (int l = 0; l < LB_NLAYERS; l++) {
		lb_raster_free(fr->layer[l]);
		fr->layer[l] = NULL;
	}
}

static int
wants(const lb_plan *p, lb_layer l)
{
	return (p->spec.layers & LB_LAYER_BIT(l)) != 0;
}

/* Allocate the RGBA rasters the job asked for among `which`. */
static int
alloc_layers(const lb_plan *p, const lb_guide *g, lb_frame *out, lb_error *err)
{
	static const lb_layer rgba[] = {
		LB_LAYER_FINAL, LB_LAYER_BASE, LB_LAYER_DETAIL, LB_LAYER_GUIDANCE
	};

	for (size_t i = 0; i < sizeof rgba / sizeof rgba[0]; i++) {
		if (!wants(p, rgba[i]))
			continue;
		out->layer[rgba[i]] = lb_raster_new(g->w, g->h, 4, p->spec.bit_depth, err);
		if (out->layer[rgba[i]] == NULL)
			return -1;
	}
	return 0;
}

static int
label_layers(const lb_plan *p, const lb_guide *g, const int32_t *labels,
	     lb_frame *out, lb_error *err)
{
	if (wants(p, LB_LAYER_CLUSTERS)) {
		out->layer[LB_LAYER_CLUSTERS] = lb_layer_clusters(g, labels, err);
		if (out->layer[LB_LAYER_CLUSTERS] == NULL)
			return -1;
	}
	if (wants(p, LB_LAYER_LABELS)) {
		out->layer[LB_LAYER_LABELS] = lb_layer_labels(g, labels, err);
		if (out->layer[LB_LAYER_LABELS] == NULL)
			return -1;
	}
	return 0;
}

static int
render_styleblit(const lb_plan *p, const lb_guide *g, const float *n,
		 lb_frame *out, lb_error *err)
{
	size_t npx = (size_t)g->w * g->h;
	float *rgb = calloc(npx * 3, sizeof(float));
	int32_t *chunks = NULL;
	int need_chunks = wants(p, LB_LAYER_CLUSTERS) || wants(p, LB_LAYER_LABELS);
	int ret = -1;
	double t0 = lb_clock_mono();

	if (need_chunks)
		chunks = malloc(sizeof(int32_t) * npx);
	if (rgb == NULL || (need_chunks && chunks == NULL)) {
		lb_error_nomem(err, "styleblit");
		goto out;
	}
	if (lb_styleblit(p->ex->s, p->sphere, g, n, &p->spec, rgb, chunks, err) < 0)
		goto out;
	out->times.transfer = lb_clock_mono() - t0;
	t0 = lb_clock_mono();
	if (wants(p, LB_LAYER_FINAL)) {
		out->layer[LB_LAYER_FINAL] = lb_layer_rgb(g, rgb, 0.0f, p->spec.bit_depth, err);
		if (out->layer[LB_LAYER_FINAL] == NULL)
			goto out;
	}
	if (wants(p, LB_LAYER_GUIDANCE)) {
		out->layer[LB_LAYER_GUIDANCE] = lb_layer_guidance(g, n, p->spec.bit_depth, err);
		if (out->layer[LB_LAYER_GUIDANCE] == NULL)
			goto out;
	}
	if (need_chunks && label_layers(p, g, chunks, out, err) < 0)
		goto out;
	out->times.layers = lb_clock_mono() - t0;
	ret = 0;
out:
	free(rgb);
	free(chunks);
	return ret;
}

/* A frame-sized copy of the foreground normals of `src`, rotated by R when
 * R is non-NULL; background (0,0,0). NULL with err. */
static float *
guidance_copy(const lb_guide *g, const float *src, const double *R,
	      lb_error *err)
{
	static const double I[9] = { 1, 0, 0, 0, 1, 0, 0, 0, 1 };
	float *n = calloc((size_t)g->w * g->h * 3, sizeof(float));

	if (n == NULL) {
		lb_error_nomem(err, "guidance");
		return NULL;
	}
	lb_rotate_normals(R != NULL ? R : I, src, n, g->fg, g->nfg);
	return n;
}

/* Rounding of a patch's source offset (params.anchor_grid). Cluster c
 * reads the detail at u_c + alpha p, u_c = L(n_c) - alpha q_c. That offset
 * slides as the light or the view turns n_c and as the cluster's members
 * change, a few exemplar pixels per frame, and with it every texel the
 * patch reads: each frame a fresh draw of the detail. Rounded to the
 * nearest multiple of `grid`, it holds still until it crosses half a step,
 * and the patch moves as a whole when it does. (Between crossings the
 * detail holds still on the screen: a figure that travels across it slides
 * under its detail for a few frames.) The exemplar on its own sphere at
 * alpha 1 has L(n_c) = q_c: its offsets stay 0, and self-reconstruction
 * stays exact. grid 0: the paper's offsets. */
static float
snap(float u, float grid)
{
	return grid > 0.0f ? roundf(u / grid) * grid : u;
}

/* Texture coordinates of a surface clustering's pixels: the surface
 * position along the two tangent axes of the pixel's cluster, in frame 0's
 * pixels (ppu per position unit), so that a patch reads the same texel
 * at the same point of the surface in every frame, however the view
 * turns: detail painted on the object. NULL with `err`. */
static float *
surface_coords(const lb_guide *g, const lb_clustering *cl, float ppu,
	       lb_error *err)
{
	float *tc = calloc((size_t)g->w * g->h * 2, sizeof(float));

	if (tc == NULL) {
		lb_error_nomem(err, "texture coordinates");
		return NULL;
	}
	for (uint32_t j = 0; j < g->nfg; j++) {
		size_t i = g->fg[j];
		const float *tb = cl->tb + cl->labels[i] * 6, *q = g->pos + i * 3;

		tc[i * 2] = ppu * (tb[0] * q[0] + tb[1] * q[1] + tb[2] * q[2]);
		tc[i * 2 + 1] = ppu * (tb[3] * q[0] + tb[4] * q[1] + tb[5] * q[2]);
	}
	return tc;
}

/* v rounded away from 0 to a multiple of grid (grid 0: v). */
static float
away(float v, float grid)
{
	return grid > 0.0f ? (v < 0.0f ? floorf(v / grid) : ceilf(v / grid)) * grid : v;
}

/* Move each back-facing cluster's patch onto the painted disc: its
 * anchor lies on the rim, so half the patch would hang outside. After the
 * offsets are snapped, one pass finds each such patch's farthest lookup
 * uc + alpha (x, y) (x, y the pixel's centre, or its texture coordinates
 * `tc`); a patch that reaches more than a pixel past the disc moves
 * toward the centre, along that lookup's ray, until it lies on the edge,
 * the move rounded outward to the lattice (`grid`) so that the patch
 * holds still from frame to frame as the offsets do. A front-facing
 * patch that overhangs the rim, and whatever still leaves the disc, is
 * reflected by the transfer: moving front-facing patches too would clear
 * the mirror seams of a strongly turned light, but it moved the patches
 * of every silhouette each frame (golem flicker 12.6 against 11.7, the
 * orbit's 14.5 against 13.5). far[c].move is set by the caller for
 * the patches to consider; the rest of far is scratch. */
/* What keep_on_disc keeps of each patch: whether to move it, and its
 * farthest lookup from the disc's centre. */
typedef struct reach {
	int move;
	float d2, du, dw;
} reach;

static void
keep_on_disc(const lb_plan *p, const lb_guide *g, const lb_clustering *cl,
	     const float *tc, float grid, float *uc, reach *far)
{
	const float *disc = p->ex->disc;
	float a = (float)p->spec.alpha;
	int any = 0;

	for (int c = 0; c < cl->k; c++) {
		far[c].d2 = -1.0f;
		any |= far[c].move;
	}
	if (!any || !(disc[2] > 0.0f))
		return;
	for (uint32_t j = 0; j < g->nfg; j++) {
		size_t i = g->fg[j];
		reach *f = far + cl->labels[i];
		float x, y, du, dw, d2;

		if (!f->move)
			continue;
		x = tc ? tc[i * 2] : (float)(i % (size_t)g->w) + 0.5f;
		y = tc ? tc[i * 2 + 1] : (float)(i / (size_t)g->w) + 0.5f;
		du = uc[cl->labels[i] * 2] + a * x - disc[0];
		dw = uc[cl->labels[i] * 2 + 1] + a * y - disc[1];
		d2 = du * du + dw * dw;
		if (d2 > f->d2) {
			f->d2 = d2;
			f->du = du;
			f->dw = dw;
		}
	}
	for (int c = 0; c < cl->k; c++) {
		float d = far[c].d2 > 0.0f ? sqrtf(far[c].d2) : 0.0f;
		float over = d - disc[2];

		if (far[c].move && over > 1.0f) {
			uc[c * 2] += away(-far[c].du * over / d, grid);
			uc[c * 2 + 1] += away(-far[c].dw * over / d, grid);
		}
	}
}

int
lb_plan_render(const lb_plan *p, int f, const lb_guide *map, lb_frame *out,
	       lb_error *err)
{
	return lb_plan_render_until(p, f, map, NULL, out, err);
}

int
lb_plan_render_until(const lb_plan *p, int f, const lb_guide *map,
		     const lb_cancel *stop, lb_frame *out, lb_error *err)
{
	const lb_guide *g = p->map != NULL ? p->map : map;
	lb_clustering *cl = NULL;
	const lb_clustering *use = NULL;
	const float *g0 = NULL;	/* unrotated guidance, when there is one */
	float *n = NULL, *edited = NULL, *uc = NULL;
	double theta, phi, R[9], t0;
	float Rf[9], grid = 0.0f, a = (float)p->spec.alpha;
	float cx = 0.5f * (float)p->ex_w, cy = 0.5f * (float)p->ex_h;
	float ppu = p->grid.ppu > 0.0f ? p->grid.ppu : 1.0f, *tc = NULL;
	reach *far = NULL;
	int ret = -1;

	memset(out, 0, sizeof *out);
	out->index = f;
	if (p->ex == NULL || (p->spec.n_normals <= 1 && p->map == NULL))
		return lb_error_set(err, LB_EINTERNAL, NULL,
				    "the plan lacks its exemplar or its normal map");
	if (f < 0 || f >= p->spec.frames)
		return lb_error_set(err, LB_EINVAL, "frames",
				    "frame %d is outside 0..%d", f, p->spec.frames - 1);
	if (g == NULL || (p->map != NULL && map != NULL))
		return lb_error_set(err, LB_EINTERNAL, NULL,
				    p->map ? "a one-map job takes no per-frame map" :
				    "a sequence frame needs its normal map");
	if (g->nfg == 0)
		return lb_error_set_id(err, LB_EINVAL, LB_FIELD_ID(normals),
				       "the normal map of frame %d has no foreground pixel", f);

	t0 = lb_clock_mono();
	lb_frame_angles(&p->spec, f, &theta, &phi);
	lb_rotation(theta, phi, R);
	for (int i = 0; i < 9; i++)
		Rf[i] = (float)R[i];
	/* Without local edits the guidance is R times the edited map, and
	 * every later step commutes with R: cluster the unrotated guidance
	 * (`g0`, prepared once for a one-map job), rotate the cluster means,
	 * and rotate each normal on the fly in the transfer. Local edits are
	 * placed in the rotated frame, so then the guidance comes first. */
	if (p->g0 != NULL) {
		g0 = p->g0;
	} else if (p->spec.n_local == 0) {
		if (p->spec.posterize > 0 || p->spec.smooth > 0.0) {
			edited = guidance_copy(g, g->n, NULL, err);
			if (edited == NULL ||
			    lb_edits_apply(&p->spec, g, edited, 0, err) < 0)
				goto out;
			g0 = edited;
		} else {
			g0 = g->n;
		}
	}
	if (g0 == NULL || p->spec.mode == LB_MODE_STYLEBLIT) {
		/* the rotated guidance itself is needed */
		n = guidance_copy(g, g0 != NULL ? g0 : g->n, R, err);
		if (n == NULL)
			goto out;
		if (g0 == NULL && lb_edits_apply(&p->spec, g, n, 1, err) < 0)
			goto out;
	}
	out->times.guidance = lb_clock_mono() - t0;
	if (lb_cancel_check(stop, err) < 0)
		goto out;

	if (p->spec.mode == LB_MODE_STYLEBLIT) {
		ret = render_styleblit(p, g, n, out, err);
		goto out;
	}
	if (p->spec.mode == LB_MODE_MULTILAYER) {
		t0 = lb_clock_mono();
		if (p->cl0 == NULL) {
			cl = cluster(p, g, g0 != NULL ? g0 : n, stop, err);
			if (cl == NULL || lb_cancel_check(stop, err) < 0)
				goto out;
		}
		use = cl != NULL ? cl : p->cl0;
		grid = (float)(p->spec.anchor_grid * p->ex_w);
		uc = malloc(sizeof(float) * 2 * (size_t)use->k);
		far = malloc(sizeof(*far) * (size_t)use->k);
		if (uc == NULL || far == NULL) {
			lb_error_nomem(err, "cluster centres");
			goto out;
		}
		for (int c = 0; c < use->k; c++) {
			const float *m = use->nc + c * 3;
			float r[3], u, w;

			for (int i = 0; i < 3; i++)
				r[i] = g0 == NULL ? m[i] :
				       (float)(R[i * 3] * m[0] + R[i * 3 + 1] * m[1] +
					       R[i * 3 + 2] * m[2]);
			lb_litsphere_uv(r, p->ex_w, p->ex_h, &u, &w);
			far[c].move = r[2] < 0.0f;
			if (use->pc != NULL) {
				/* clusters on the surface read the detail at
				 * surface texture coordinates (tc): round the
				 * lit-sphere anchor alone, about the
				 * exemplar's centre */
				const float *q = use->pc + c * 3, *tb = use->tb + c * 6;

				uc[c * 2] = snap(u - cx, grid) + cx -
					    a * ppu * (tb[0] * q[0] + tb[1] * q[1] + tb[2] * q[2]);
				uc[c * 2 + 1] = snap(w - cy, grid) + cy -
						a * ppu * (tb[3] * q[0] + tb[4] * q[1] + tb[5] * q[2]);
			} else {
				uc[c * 2] = snap(u - a * use->qc[c * 2], grid);
				uc[c * 2 + 1] = snap(w - a * use->qc[c * 2 + 1], grid);
			}
		}
		if (use->pc != NULL &&
		    (tc = surface_coords(g, use, ppu, err)) == NULL)
			goto out;
		keep_on_disc(p, g, use, tc, grid, uc, far);
		out->times.cluster = lb_clock_mono() - t0;
	}
	t0 = lb_clock_mono();
	if (alloc_layers(p, g, out, err) < 0)
		goto out;
	{
		lb_transfer t = {
			.ex = p->ex, .tex = p->tex, .sampling = p->spec.sampling,
			.alpha = (float)p->spec.alpha,
			.litsphere = p->spec.mode == LB_MODE_LITSPHERE,
			.g = g, .n = g0 != NULL ? g0 : n, .R = g0 != NULL ? Rf : NULL,
			.labels = use != NULL ? use->labels : NULL, .uc = uc, .tc = tc,
			/* the pack holds g0 and cl0: rotation frames only */
			.pack = g0 == p->g0 && use == p->cl0 && tc == NULL ? p->pack : NULL
		};

		lb_transfer_run(&t, out->layer);
	}
	out->times.transfer = lb_clock_mono() - t0;
	if (lb_cancel_check(stop, err) < 0)
		goto out;
	t0 = lb_clock_mono();
	if (use != NULL && label_layers(p, g, use->labels, out, err) < 0)
		goto out;
	out->times.layers = lb_clock_mono() - t0;
	ret = 0;
out:
	if (ret < 0)
		lb_frame_release(out);
	free(n);
	free(edited);
	free(uc);
	free(tc);
	free(far);
	lb_clustering_free(cl);
	return ret;
}
