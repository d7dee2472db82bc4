/* The per-frame render of a plan (plan.c) in all three modes: the frame's
 * guidance, its clustering and patch offsets, the transfer and the
 * layers. */
#include "plan.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "clock.h"
#include "edits.h"
#include "kmeans.h"
#include "layers.h"
#include "lighting.h"
#include "litsphere.h"
#include "plan_int.h"
#include "styleblit.h"
#include "transfer.h"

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
	if (lb_styleblit_run(p->sbsrc, p->exmap, g, n, &p->spec, rgb, chunks,
			     err) < 0)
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

/* One frame's work in progress: what the steps of lb_plan_render_until
 * hand each other, freed by frame_work_free. */
typedef struct frame_work {
	const lb_guide *g;	/* the frame's map */
	double R[9];		/* the frame's rotation of the normals */
	float Rf[9];
	const float *g0;	/* unrotated guidance, when there is one */
	float *n;		/* the rotated guidance, when it is needed */
	float *edited;		/* g0 when this frame edited a copy */
	lb_clustering *cl;	/* the frame's own clustering */
	const lb_clustering *use;	/* cl or the plan's */
	float *uc;		/* each cluster's patch offset (2 per cluster) */
	float *pl;		/* with exemplar normals, each cluster's place
				 * in the painting (2 per cluster), or NULL */
	float *tc;		/* surface texture coordinates, or NULL */
	reach *far;
} frame_work;

static void
frame_work_free(frame_work *w)
{
	free(w->n);
	free(w->edited);
	free(w->uc);
	free(w->pl);
	free(w->tc);
	free(w->far);
	lb_clustering_free(w->cl);
}

/* The frame's rotation and guidance: w->g0 and/or w->n. */
static int
frame_guidance(const lb_plan *p, int f, frame_work *w, const lb_cancel *stop,
	       lb_error *err)
{
	const lb_guide *g = w->g;
	double theta, phi;

	lb_frame_angles(&p->spec, f, &theta, &phi);
	lb_rotation(theta, phi, w->R);
	for (int i = 0; i < 9; i++)
		w->Rf[i] = (float)w->R[i];
	/* Without local edits the guidance is R times the edited map, and
	 * every later step commutes with R: cluster the unrotated guidance
	 * (`g0`, prepared once for a one-map job), rotate the cluster means,
	 * and rotate each normal on the fly in the transfer. Local edits are
	 * placed in the rotated frame, so then the guidance comes first. */
	if (p->g0 != NULL) {
		w->g0 = p->g0;
	} else if (p->spec.n_local == 0) {
		if (p->spec.posterize > 0 || p->spec.smooth > 0.0) {
			w->edited = guidance_copy(g, g->n, NULL, err);
			if (w->edited == NULL ||
			    lb_edits_apply_until(&p->spec, g, w->edited, 0, stop,
						 err) < 0)
				return -1;
			w->g0 = w->edited;
		} else {
			w->g0 = g->n;
		}
	}
	if (w->g0 == NULL || p->spec.mode == LB_MODE_STYLEBLIT) {
		/* the rotated guidance itself is needed */
		w->n = guidance_copy(g, w->g0 != NULL ? w->g0 : g->n, w->R, err);
		if (w->n == NULL)
			return -1;
		if (w->g0 == NULL &&
		    lb_edits_apply_until(&p->spec, g, w->n, 1, stop, err) < 0)
			return -1;
	}
	return 0;
}

/* With exemplar normals, each cluster's place in the painting: where
 * the sphere path takes L(n_c), this takes the mean of place(n) near
 * each member's own position (the painting laid over the frame), with
 * the reach (exmap.h), over up to PLACE_SAMPLES members, evenly spaced in
 * raster order among every step-th foreground pixel, the step such that
 * a cluster has about twice PLACE_SAMPLES of them; so that a painted
 * frame read back onto its own map finds every patch at its own place,
 * one painted on several parts with the same normals (two arms) keeps
 * each part's strokes, and a part that turns keeps its own. Golem
 * flicker (tests/bench/propagate.py; the sphere path's 19.08): 8 samples
 * 15.45, 16 14.76; without the reach 32 20.05, 48 18.79, 64 18.65. Each
 * sample is a place(n) near, the frame's cost: with 8 a 1024^2
 * multilayer frame costs 5-7 % more than the sphere path's
 * (tests/bench/exmap_bench, the median of paired frames), with 16
 * about twice that. A painted disc (a
 * lit sphere) takes L(n_c) instead (frame_offsets). w->pl: 2 floats per
 * cluster. */
#define PLACE_SAMPLES 8
#define PLACE_AHEAD 8

static int
exemplar_places(const lb_plan *p, frame_work *w, const lb_clustering *use,
		lb_error *err)
{
	const lb_guide *g = w->g;
	const double *R = w->R;
	/* per cluster: members to skip before the next sample, the stride
	 * between samples, the samples taken */
	uint32_t *left = malloc(sizeof(uint32_t) * 3 * (size_t)use->k);
	uint32_t *stride = left + use->k, *taken = stride + use->k;
	float sx = (float)p->ex_w / (float)g->w, sy = (float)p->ex_h / (float)g->h;
	const uint32_t gw = (uint32_t)g->w;
	uint32_t row = 0, rowstart = 0;
	uint32_t step = g->nfg / ((uint32_t)use->k * 2u * PLACE_SAMPLES);
	/* the samples: normal, point (then place) and cluster, looked up as
	 * one batch */
	size_t cap, ns = 0;
	float *sn, *sh, *suv;
	int *sc;
	int rc = -1;

	step = step > 0 ? step : 1;
	cap = g->nfg / step + 1;
	w->pl = calloc((size_t)use->k * 2, sizeof(float));
	sn = malloc(sizeof(float) * 7 * cap);
	sc = malloc(sizeof(int) * cap);
	if (left == NULL || w->pl == NULL || sn == NULL || sc == NULL) {
		lb_error_nomem(err, "cluster places");
		goto out;
	}
	sh = sn + 3 * cap;
	suv = sh + 2 * cap;
	for (int c = 0; c < use->k; c++) {
		stride[c] = (use->count[c] / step + PLACE_SAMPLES - 1) / PLACE_SAMPLES;
		stride[c] = stride[c] ? stride[c] : 1;
		left[c] = 1;	/* the first member is a sample */
		taken[c] = 0;
	}
	for (uint32_t j = 0; j < g->nfg; j += step) {
		uint32_t i = g->fg[j];
		int c = use->labels[i];
		float *r = sn + ns * 3;

		if (j + PLACE_AHEAD * step < g->nfg) {	/* far apart: ask early */
			uint32_t ia = g->fg[j + PLACE_AHEAD * step];

			__builtin_prefetch(use->labels + ia);
			__builtin_prefetch((w->g0 != NULL ? w->g0 : w->n) + (size_t)ia * 3);
		}
		if (--left[c] != 0)
			continue;
		left[c] = stride[c];
		while (i >= rowstart + gw) {	/* fg is in raster order */
			rowstart += gw;
			row++;
		}
		if (w->g0 != NULL) {
			const float *m = w->g0 + (size_t)i * 3;

			for (int k = 0; k < 3; k++)
				r[k] = (float)(R[k * 3] * m[0] + R[k * 3 + 1] * m[1] +
					       R[k * 3 + 2] * m[2]);
		} else {
			memcpy(r, w->n + (size_t)i * 3, sizeof(float) * 3);
		}
		sh[ns * 2] = ((float)(i - rowstart) + 0.5f) * sx;
		sh[ns * 2 + 1] = ((float)row + 0.5f) * sy;
		sc[ns++] = c;
	}
	lb_exmap_place_near_n(p->exmap, ns, sn, sh, suv);
	for (size_t k = 0; k < ns; k++) {
		w->pl[sc[k] * 2] += suv[k * 2];
		w->pl[sc[k] * 2 + 1] += suv[k * 2 + 1];
		taken[sc[k]]++;
	}
	for (int c = 0; c < use->k; c++) {
		const float *m = use->nc + c * 3;
		float r[3];

		if (taken[c] > 0) {
			w->pl[c * 2] /= (float)taken[c];
			w->pl[c * 2 + 1] /= (float)taken[c];
			continue;
		}
		/* a cluster too small to be sampled: its mean normal near
		 * its centre */
		for (int k = 0; k < 3; k++)
			r[k] = w->g0 == NULL ? m[k] :
			       (float)(R[k * 3] * m[0] + R[k * 3 + 1] * m[1] +
				       R[k * 3 + 2] * m[2]);
		lb_exmap_place_near(p->exmap, r, use->qc[c * 2] * sx,
				    use->qc[c * 2 + 1] * sy, w->pl + c * 2,
				    w->pl + c * 2 + 1);
	}
	rc = 0;
out:
	free(left);
	free(sn);
	free(sc);
	return rc;
}

/* Multilayer: the frame's clustering (the plan's, or its own) and each
 * cluster's patch offset w->uc, snapped to the lattice and kept on the
 * painted disc. */
static int
frame_offsets(const lb_plan *p, frame_work *w, const lb_cancel *stop,
	      lb_error *err)
{
	const lb_guide *g = w->g;
	const lb_clustering *use;
	const double *R = w->R;
	float grid, a = (float)p->spec.alpha;
	float cx = 0.5f * (float)p->ex_w, cy = 0.5f * (float)p->ex_h;
	float ppu = p->grid.ppu > 0.0f ? p->grid.ppu : 1.0f;
	float *uc;

	if (p->cl0 == NULL) {
		w->cl = lb_plan_cluster(p, g, w->g0 != NULL ? w->g0 : w->n, stop, err);
		if (w->cl == NULL || lb_cancel_check(stop, err) < 0)
			return -1;
	}
	use = w->use = w->cl != NULL ? w->cl : p->cl0;
	grid = (float)(p->spec.anchor_grid * p->ex_w);
	uc = w->uc = malloc(sizeof(float) * 2 * (size_t)use->k);
	w->far = malloc(sizeof(*w->far) * (size_t)use->k);
	if (uc == NULL || w->far == NULL)
		return lb_error_nomem(err, "cluster centres");
	/* a painted disc (a lit sphere, lb_exmap_disc) shows each normal
	 * once: the paper's L(n_c), through place(n), as the sphere path */
	if (p->exmap != NULL && use->pc == NULL && p->ex->disc[2] <= 0.0f &&
	    exemplar_places(p, w, use, err) < 0)
		return -1;
	for (int c = 0; c < use->k; c++) {
		const float *m = use->nc + c * 3;
		float r[3], u, v;

		for (int i = 0; i < 3; i++)
			r[i] = w->g0 == NULL ? m[i] :
			       (float)(R[i * 3] * m[0] + R[i * 3 + 1] * m[1] +
				       R[i * 3 + 2] * m[2]);
		/* the painting's place of n_c: L(n_c) on the sphere, the
		 * painted pixel of the nearest normal with exemplar normals */
		if (w->pl != NULL) {
			u = w->pl[c * 2];
			v = w->pl[c * 2 + 1];
		} else if (p->exmap != NULL)
			lb_exmap_place(p->exmap, r, &u, &v);
		else
			lb_litsphere_uv(r, p->ex_w, p->ex_h, &u, &v);
		w->far[c].move = r[2] < 0.0f;
		if (use->pc != NULL) {
			/* clusters on the surface read the detail at
			 * surface texture coordinates (tc): round the
			 * lit-sphere anchor alone, about the
			 * exemplar's centre */
			const float *q = use->pc + c * 3, *tb = use->tb + c * 6;

			uc[c * 2] = snap(u - cx, grid) + cx -
				    a * ppu * (tb[0] * q[0] + tb[1] * q[1] + tb[2] * q[2]);
			uc[c * 2 + 1] = snap(v - cy, grid) + cy -
					a * ppu * (tb[3] * q[0] + tb[4] * q[1] + tb[5] * q[2]);
		} else {
			uc[c * 2] = snap(u - a * use->qc[c * 2], grid);
			uc[c * 2 + 1] = snap(v - a * use->qc[c * 2 + 1], grid);
		}
	}
	if (use->pc != NULL &&
	    (w->tc = surface_coords(g, use, ppu, err)) == NULL)
		return -1;
	keep_on_disc(p, g, use, w->tc, grid, uc, w->far);
	return 0;
}

/* Multilayer and litsphere: the layers' rasters and the transfer. */
static int
frame_transfer(const lb_plan *p, const frame_work *w, lb_frame *out,
	       lb_error *err)
{
	const float *g0 = w->g0;

	if (alloc_layers(p, w->g, out, err) < 0)
		return -1;
	{
		lb_transfer t = {
			.ex = p->ex, .tex = p->tex, .sampling = p->spec.sampling,
			.alpha = (float)p->spec.alpha,
			.litsphere = p->spec.mode == LB_MODE_LITSPHERE,
			.g = w->g, .n = g0 != NULL ? g0 : w->n,
			.R = g0 != NULL ? w->Rf : NULL,
			.labels = w->use != NULL ? w->use->labels : NULL,
			.uc = w->uc, .tc = w->tc,
			/* the pack holds g0 and cl0: rotation frames only */
			.pack = g0 == p->g0 && w->use == p->cl0 && w->tc == NULL ?
				p->pack : NULL
		};

		lb_transfer_run(&t, out->layer);
	}
	return 0;
}

int
lb_plan_render_until(const lb_plan *p, int f, const lb_guide *map,
		     const lb_cancel *stop, lb_frame *out, lb_error *err)
{
	frame_work w = { .g = p->map != NULL ? p->map : map };
	double t0;
	int ret = -1;

	memset(out, 0, sizeof *out);
	out->index = f;
	if (p->ex == NULL || (p->spec.n_normals <= 1 && p->map == NULL))
		return lb_error_set(err, LB_EINTERNAL, NULL,
				    "the plan lacks its exemplar or its normal map");
	if (f < 0 || f >= p->spec.frames)
		return lb_error_set(err, LB_EINVAL, "frames",
				    "frame %d is outside 0..%d", f, p->spec.frames - 1);
	if (w.g == NULL || (p->map != NULL && map != NULL))
		return lb_error_set(err, LB_EINTERNAL, NULL,
				    p->map ? "a one-map job takes no per-frame map" :
				    "a sequence frame needs its normal map");
	if (w.g->nfg == 0)
		return lb_error_set_id(err, LB_EINVAL, LB_FIELD_ID(normals),
				       "the normal map of frame %d has no foreground pixel", f);

	t0 = lb_clock_mono();
	if (frame_guidance(p, f, &w, stop, err) < 0)
		goto out;
	out->times.guidance = lb_clock_mono() - t0;
	if (lb_cancel_check(stop, err) < 0)
		goto out;

	if (p->spec.mode == LB_MODE_STYLEBLIT) {
		ret = render_styleblit(p, w.g, w.n, out, err);
		goto out;
	}
	if (p->spec.mode == LB_MODE_MULTILAYER) {
		t0 = lb_clock_mono();
		if (frame_offsets(p, &w, stop, err) < 0)
			goto out;
		out->times.cluster = lb_clock_mono() - t0;
	}
	t0 = lb_clock_mono();
	if (frame_transfer(p, &w, out, err) < 0)
		goto out;
	out->times.transfer = lb_clock_mono() - t0;
	if (lb_cancel_check(stop, err) < 0)
		goto out;
	t0 = lb_clock_mono();
	if (w.use != NULL && label_layers(p, w.g, w.use->labels, out, err) < 0)
		goto out;
	out->times.layers = lb_clock_mono() - t0;
	ret = 0;
out:
	if (ret < 0)
		lb_frame_release(out);
	frame_work_free(&w);
	return ret;
}
