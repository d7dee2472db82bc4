/* The per-job plan and per-frame render: self-reconstruction, layers,
 * reuse of the clustering under rotation, determinism across threads and
 * frame order, the three modes. */
#include "testutil.h"

#include <pthread.h>

#include "core/clock.h"
#include "core/kmeans.h"
#include "core/lighting.h"
#include "core/plan.h"
#include "core/sample.h"

/* The exemplar's own sphere guide as a 16-bit RGB normal map, exactly as
 * the issue states it; black outside the disc. */
static lb_guide *
sphere_target(int W, int H)
{
	lb_image *img = lb_image_new(W, H, 3, NULL);
	lb_guide *g;

	for (int y = 0; y < H; y++)
		for (int x = 0; x < W; x++) {
			double nx = (x + 0.5) / W * 2 - 1, ny = 1 - (y + 0.5) / H * 2;
			double d2 = nx * nx + ny * ny;
			float *p = img->px + ((size_t)y * W + x) * 3;

			if (d2 >= 1)
				continue;
			p[0] = (float)(round((nx + 1) / 2 * 65535) / 65535);
			p[1] = (float)(round((ny + 1) / 2 * 65535) / 65535);
			p[2] = (float)(round((sqrt(1 - d2) + 1) / 2 * 65535) / 65535);
		}
	g = lb_guide_from_image(img, 0, NULL);
	assert_non_null(g);
	lb_image_free(img);
	return g;
}

static void
still_spec(lb_spec *s)
{
	lb_spec_init(s);
	s->n_normals = 1;
	s->frames = 1;
	s->phi0 = s->phi1 = 0;
	s->alpha = 1.0;
}

/* with its own sphere guide as target, no rotation, no edits and alpha 1,
 * multilayer (and litsphere) reproduce the exemplar's disc exactly */
static void
test_self_reconstruction(void **state)
{
	(void)state;
	const int W = 72, H = 72;
	lb_image *ex = tu_pattern_image(W, H, 3, 11);
	lb_guide *g = sphere_target(W, H);
	int ks[] = { 1, 7, 200, 4096 };
	lb_sampling samplings[] = { LB_SAMPLING_NEAREST, LB_SAMPLING_BILINEAR };

	for (size_t si = 0; si < 2; si++)
		for (size_t ki = 0; ki < sizeof ks / sizeof ks[0]; ki++) {
			lb_spec s;
			lb_plan *p;
			lb_frame fr;
			lb_error err;
			size_t bad = 0;

			still_spec(&s);
			s.k = ks[ki];
			s.sampling = samplings[si];
			p = lb_plan_new(&s, ex, g, &err);
			assert_non_null(p);
			assert_int_equal(lb_plan_render(p, 0, NULL, &fr, &err), 0);
			for (size_t i = 0; i < (size_t)W * H; i++) {
				const unsigned char *o = fr.layer[LB_LAYER_FINAL]->data + i * 4;

				if (g->alpha[i] == 0) {
					assert_true(o[0] == 0 && o[3] == 0);
					continue;
				}
				assert_int_equal(o[3], 255);
				for (int c = 0; c < 3; c++)
					bad += o[c] != lb_q8(ex->px[i * 3 + c]);
			}
			if (bad)
				fail_msg("k=%d sampling=%d: %zu samples differ", s.k,
					 (int)s.sampling, bad);
			lb_frame_release(&fr);
			lb_plan_free(p);
		}
	{
		lb_spec s;
		lb_frame fr;

		still_spec(&s);
		s.mode = LB_MODE_LITSPHERE;
		lb_plan *p = lb_plan_new(&s, ex, g, NULL);
		assert_int_equal(lb_plan_render(p, 0, NULL, &fr, NULL), 0);
		for (uint32_t j = 0; j < g->nfg; j++) {
			size_t i = g->fg[j];

			assert_int_equal(fr.layer[LB_LAYER_FINAL]->data[i * 4 + 1],
					 lb_q8(ex->px[i * 3 + 1]));
		}
		lb_frame_release(&fr);
		lb_plan_free(p);
	}
	lb_guide_free(g);
	lb_image_free(ex);
}

/* Share of the pixels covered in both frames whose detail layer is the
 * same bytes. */
static double
same_detail(const lb_frame *a, const lb_frame *b)
{
	const lb_raster *da = a->layer[LB_LAYER_DETAIL], *db = b->layer[LB_LAYER_DETAIL];
	double same = 0.0, both = 0.0;

	for (size_t i = 0; i < (size_t)da->w * da->h; i++) {
		const unsigned char *p = da->data + i * 4, *q = db->data + i * 4;

		if (p[3] == 0 || q[3] == 0)
			continue;
		both += 1.0;
		same += p[0] == q[0] && p[1] == q[1] && p[2] == q[2];
	}
	return same / both;
}

/* Two consecutive frames of a view transition (the view turns by half a
 * degree, the silhouette gains a sliver): with the patches' offsets on
 * their lattice (params.anchor_grid) >= 75 % of the pixels read the very
 * same detail texel in both (81 % when written: the rest changed cluster
 * or their patch crossed a step); with the paper's offsets (grid 0),
 * which slide with the turned normals, < 30 % do (10 %). Frames stay functions
 * of their own map: rendering frame 1 alone gives the same bytes. */
static void
test_view_turn_keeps_detail(void **state)
{
	(void)state;
	lb_image *ex = tu_pattern_image(96, 96, 3, 5);
	lb_guide *m0 = tu_turned_figure(256, 224, 0.0, 0, 0);
	lb_guide *m1 = tu_turned_figure(256, 224, 0.5, 0, 1);
	double share[2];

	for (int v = 0; v < 2; v++) {
		lb_spec s;
		lb_plan *p;
		lb_frame f0, f1, again;

		lb_spec_init(&s);
		s.n_normals = 2;
		s.frames = 2;
		s.phi0 = s.phi1 = 0;
		s.k = 24;
		s.layers = LB_LAYER_BIT(LB_LAYER_FINAL) | LB_LAYER_BIT(LB_LAYER_DETAIL);
		if (v == 1)
			s.anchor_grid = 0.0;
		p = lb_plan_new(&s, ex, NULL, NULL);
		assert_non_null(p);
		assert_int_equal(lb_plan_render(p, 1, m1, &again, NULL), 0);
		assert_int_equal(lb_plan_render(p, 0, m0, &f0, NULL), 0);
		assert_int_equal(lb_plan_render(p, 1, m1, &f1, NULL), 0);
		assert_memory_equal(again.layer[LB_LAYER_FINAL]->data,
				    f1.layer[LB_LAYER_FINAL]->data, (size_t)256 * 224 * 4);
		share[v] = same_detail(&f0, &f1);
		lb_frame_release(&f0);
		lb_frame_release(&f1);
		lb_frame_release(&again);
		lb_plan_free(p);
	}
	print_message("same detail texel: %.1f %% (anchor grid), %.1f %% (the paper's offsets)\n",
		      100 * share[0], 100 * share[1]);
	assert_true(share[0] >= 0.75);
	assert_true(share[1] < 0.3);
	lb_guide_free(m0);
	lb_guide_free(m1);
	lb_image_free(ex);
}

/* Rate of exactly equal RGB 4-neighbour pairs of `img` (RGBA8) among the
 * pairs whose pixels both face away (back = 1) or toward the viewer
 * (back = 0) by the rotated guidance `gd` (RGBA8, n * .5 + .5). */
static double
equal_rate(const lb_raster *img, const lb_raster *gd, int back)
{
	size_t eq = 0, n = 0;

	for (int y = 0; y < img->h; y++)
		for (int x = 0; x < img->w; x++)
			for (int d = 0; d < 2; d++) {
				int x2 = x + (d == 0), y2 = y + (d == 1);
				const unsigned char *a, *b, *ga, *gb;

				if (x2 >= img->w || y2 >= img->h)
					continue;
				a = img->data + (size_t)y * img->stride + (size_t)x * 4;
				b = img->data + (size_t)y2 * img->stride + (size_t)x2 * 4;
				ga = gd->data + (size_t)y * gd->stride + (size_t)x * 4;
				gb = gd->data + (size_t)y2 * gd->stride + (size_t)x2 * 4;
				if (ga[3] < 253 || gb[3] < 253 ||
				    (ga[2] < 127) != back || (gb[2] < 127) != back ||
				    (!back && (ga[2] <= 128 || gb[2] <= 128)))
					continue;
				n++;
				eq += memcmp(a, b, 3) == 0;
			}
	return n ? (double)eq / (double)n : 0.0;
}

/* With the light turned far (phi = 60), a third of a bumpy sphere faces
 * away from the viewer. Its detail must come from the painting, not from
 * the rim fill around it, whose nearest-pixel colours streak: among the
 * back-facing pixels, exactly equal neighbours are at most twice as
 * frequent as among the front-facing ones, and under 1 % of the pairs
 * (1.1x and 0.26 % when written; 2.5x and 2.6 % with the back-facing
 * normals mirrored and the lookups left in the rim fill, as before). */
static void
test_turned_light_has_no_streaks(void **state)
{
	(void)state;
	lb_image *ex = lb_sample_exemplar(160, 1, NULL);
	lb_guide *g = tu_bumpy_guide(200, 200);
	lb_spec s;
	lb_plan *p;
	lb_frame fr;
	double rb, rf;

	assert_non_null(ex);
	lb_spec_init(&s);
	s.n_normals = 1;
	s.frames = 1;
	s.phi0 = s.phi1 = 60;
	s.k = 60;
	s.layers = LB_LAYER_BIT(LB_LAYER_FINAL) | LB_LAYER_BIT(LB_LAYER_GUIDANCE);
	p = lb_plan_new(&s, ex, g, NULL);
	assert_non_null(p);
	assert_int_equal(lb_plan_render(p, 0, NULL, &fr, NULL), 0);
	rb = equal_rate(fr.layer[LB_LAYER_FINAL], fr.layer[LB_LAYER_GUIDANCE], 1);
	rf = equal_rate(fr.layer[LB_LAYER_FINAL], fr.layer[LB_LAYER_GUIDANCE], 0);
	print_message("equal neighbours: %.3f %% back-facing, %.3f %% front-facing (%.2fx)\n",
		      100 * rb, 100 * rf, rf > 0 ? rb / rf : 0.0);
	assert_true(rf > 0.0);
	assert_true(rb <= 2.0 * rf);
	assert_true(rb < 0.01);
	lb_frame_release(&fr);
	lb_plan_free(p);
	lb_guide_free(g);
	lb_image_free(ex);
}

static lb_image *
lit_exemplar(int W)
{
	/* bright on the right, dark on the left, with fine stripes */
	lb_image *ex = lb_image_new(W, W, 3, NULL);

	for (int y = 0; y < W; y++)
		for (int x = 0; x < W; x++)
			for (int c = 0; c < 3; c++)
				ex->px[((size_t)y * W + x) * 3 + c] =
					(float)(0.15 + 0.6 * x / W + 0.1 * ((x / 2 + y / 3) % 2));
	return ex;
}

/* layers: final = base + detail - 0.5 (detail stored +0.5), background
 * transparent everywhere, the alpha of the map passed through, labels and
 * clusters consistent */
static void
test_layers(void **state)
{
	(void)state;
	lb_image *ex = lit_exemplar(64), *nm = tu_sphere_normals(80, 60, 0.9);
	lb_guide *g;
	lb_spec s;
	lb_frame fr;
	lb_plan *p;
	size_t edge = 30 * 80 + 40;

	/* a half-covered pixel */
	nm->px[edge * 4 + 3] = 0.5f;
	g = lb_guide_from_image(nm, 0, NULL);
	lb_spec_init(&s);
	s.n_normals = 1;
	s.frames = 3;
	s.k = 20;
	s.layers = 0x3f;
	p = lb_plan_new(&s, ex, g, NULL);
	assert_non_null(p);
	assert_int_equal(lb_plan_render(p, 1, NULL, &fr, NULL), 0);
	for (int l = 0; l < LB_NLAYERS; l++)
		assert_non_null(fr.layer[l]);
	assert_int_equal(fr.layer[LB_LAYER_LABELS]->depth, 16);
	assert_int_equal(fr.layer[LB_LAYER_LABELS]->channels, 1);
	for (size_t i = 0; i < 80 * 60; i++) {
		const unsigned char *f = fr.layer[LB_LAYER_FINAL]->data + i * 4;
		const unsigned char *b = fr.layer[LB_LAYER_BASE]->data + i * 4;
		const unsigned char *d = fr.layer[LB_LAYER_DETAIL]->data + i * 4;
		uint16_t lab = ((uint16_t *)fr.layer[LB_LAYER_LABELS]->data)[i];

		if (g->alpha[i] == 0) {
			for (int l = 0; l < LB_NLAYERS; l++)
				if (l != LB_LAYER_LABELS)
					assert_int_equal(fr.layer[l]->data[i * 4 + 3], 0);
			assert_int_equal(f[0], 0);
			assert_int_equal(lab, 0);
			continue;
		}
		assert_true(lab >= 1 && lab <= 20);
		assert_int_equal(f[3], lb_q8(g->alpha[i]));
		for (int c = 0; c < 3; c++)
			assert_true(abs((int)f[c] - ((int)b[c] + (int)d[c] - 128)) <= 2);
	}
	assert_int_equal(fr.layer[LB_LAYER_FINAL]->data[edge * 4 + 3], 128);
	lb_frame_release(&fr);
	lb_plan_free(p);
	lb_guide_free(g);
	lb_image_free(nm);
	lb_image_free(ex);
}

/* rotating the light moves it: with phi from -30 to 30 the right side of
 * the target gets brighter from the first frame to the last */
static void
test_light_moves(void **state)
{
	(void)state;
	lb_image *ex = lit_exemplar(64), *nm = tu_sphere_normals(64, 64, 0.9);
	lb_guide *g = lb_guide_from_image(nm, 0, NULL);
	lb_spec s;
	lb_frame a, b;
	lb_plan *p;
	long sa = 0, sb = 0;

	lb_spec_init(&s);
	s.n_normals = 1;
	s.frames = 2;
	p = lb_plan_new(&s, ex, g, NULL);
	assert_int_equal(lb_plan_render(p, 0, NULL, &a, NULL), 0);
	assert_int_equal(lb_plan_render(p, 1, NULL, &b, NULL), 0);
	for (uint32_t j = 0; j < g->nfg; j++) {
		sa += a.layer[LB_LAYER_FINAL]->data[g->fg[j] * 4];
		sb += b.layer[LB_LAYER_FINAL]->data[g->fg[j] * 4];
	}
	/* Ry(+30) turns normals to +x, where the exemplar is bright */
	assert_true(sb > sa + (long)g->nfg * 20);
	lb_frame_release(&a);
	lb_frame_release(&b);
	lb_plan_free(p);
	lb_guide_free(g);
	lb_image_free(nm);
	lb_image_free(ex);
}

/* a rotation job reuses frame-independent clustering: its labels equal a
 * clustering of the frame's own rotated guidance */
static void
test_reuse_equals_per_frame_clustering(void **state)
{
	(void)state;
	lb_image *ex = lit_exemplar(48);
	lb_guide *g = tu_bumpy_guide(128, 112);
	lb_spec s;
	lb_frame fr;
	lb_plan *p;
	double th, ph, R[9];
	size_t npx = 128 * 112, same = 0;
	float *n = calloc(npx * 3, sizeof(float));

	lb_spec_init(&s);
	s.n_normals = 1;
	s.frames = 5;
	s.k = 40;
	s.layers = LB_LAYER_BIT(LB_LAYER_LABELS);
	p = lb_plan_new(&s, ex, g, NULL);
	assert_int_equal(lb_plan_render(p, 4, NULL, &fr, NULL), 0);
	lb_frame_angles(&s, 4, &th, &ph);
	lb_rotation(th, ph, R);
	lb_rotate_normals(R, g->n, n, g->fg, g->nfg);
	lb_clustering *c = lb_cluster(g, n, 40, s.wp, NULL, NULL, NULL);
	for (size_t i = 0; i < npx; i++)
		same += ((uint16_t *)fr.layer[LB_LAYER_LABELS]->data)[i] ==
			(uint16_t)(c->labels[i] + 1);
	assert_true(same >= npx - npx / 1000);
	lb_clustering_free(c);
	free(n);
	lb_frame_release(&fr);
	lb_plan_free(p);
	lb_guide_free(g);
	lb_image_free(ex);
}

struct job {
	lb_plan *p;
	int from, step, frames;
	lb_frame *out;
};

static void *
worker(void *arg)
{
	struct job *j = arg;

	for (int f = j->from; f < j->frames; f += j->step)
		if (lb_plan_render(j->p, f, NULL, &j->out[f], NULL) < 0)
			return arg;
	return NULL;
}

/* frames do not depend on thread count, order or range */
static void
test_threads_and_order(void **state)
{
	(void)state;
	lb_image *ex = lit_exemplar(64);
	lb_guide *g = tu_bumpy_guide(96, 96);
	lb_spec s;
	enum { F = 6 };
	lb_frame seq[F], par[F];
	struct job j1, j2;
	pthread_t t1, t2;
	lb_plan *p;
	lb_mode modes[] = { LB_MODE_MULTILAYER, LB_MODE_STYLEBLIT };

	for (int m = 0; m < 2; m++) {
		lb_spec_init(&s);
		s.n_normals = 1;
		s.frames = F;
		s.mode = modes[m];
		s.smooth = 0.01;
		s.n_local = 1;
		lb_local_op op = { 0.5, 0.5, 0.2, 1.0, { 0, 0, 1 } };
		s.local = &op;
		s.layers = LB_LAYER_BIT(LB_LAYER_FINAL) | LB_LAYER_BIT(LB_LAYER_CLUSTERS);
		p = lb_plan_new(&s, ex, g, NULL);
		assert_non_null(p);
		for (int f = F - 1; f >= 0; f--)
			assert_int_equal(lb_plan_render(p, f, NULL, &seq[f], NULL), 0);
		j1 = (struct job){ p, 0, 2, F, par };
		j2 = (struct job){ p, 1, 2, F, par };
		pthread_create(&t1, NULL, worker, &j1);
		pthread_create(&t2, NULL, worker, &j2);
		pthread_join(t1, NULL);
		pthread_join(t2, NULL);
		for (int f = 0; f < F; f++) {
			for (int l = 0; l < LB_NLAYERS; l++) {
				if (seq[f].layer[l] == NULL) {
					assert_null(par[f].layer[l]);
					continue;
				}
				assert_memory_equal(seq[f].layer[l]->data, par[f].layer[l]->data,
						    seq[f].layer[l]->stride * 96);
			}
			lb_frame_release(&seq[f]);
			lb_frame_release(&par[f]);
		}
		lb_plan_free(p);
	}
	lb_guide_free(g);
	lb_image_free(ex);
}

/* a sequence gets its map per frame and clusters each frame itself */
static void
test_sequence(void **state)
{
	(void)state;
	lb_image *ex = lit_exemplar(64);
	lb_guide *g = tu_bumpy_guide(64, 64);
	lb_spec s;
	lb_frame fr;
	lb_error err;
	lb_plan *p;

	lb_spec_init(&s);
	s.n_normals = 2;
	s.frames = 2;
	assert_null(lb_plan_new(&s, ex, g, &err));
	p = lb_plan_new(&s, ex, NULL, &err);
	assert_non_null(p);
	assert_true(lb_plan_is_sequence(p));
	assert_int_equal(lb_plan_render(p, 0, NULL, &fr, &err), -1);
	assert_int_equal(lb_plan_render(p, 1, g, &fr, &err), 0);
	assert_non_null(fr.layer[LB_LAYER_FINAL]);
	lb_frame_release(&fr);
	assert_int_equal(lb_plan_render(p, 2, g, &fr, &err), -1);
	assert_non_null(strstr(err.msg, "outside 0..1"));
	lb_plan_free(p);
	lb_guide_free(g);
	lb_image_free(ex);
}

/* a stop request (a set flag, a deadline passed) ends a render with
 * LB_ECANCELED and nothing in the frame; an unset one changes nothing */
static void
test_render_until(void **state)
{
	(void)state;
	lb_image *ex = lit_exemplar(64);
	lb_guide *g = tu_bumpy_guide(96, 96);
	atomic_int flag = 0;
	lb_cancel go = { &flag, 0.0 }, later = { NULL, 0.0 };
	lb_spec s;
	lb_frame a, b;
	lb_error err;
	lb_plan *p;

	lb_spec_init(&s);
	s.n_normals = 2;
	s.frames = 2;
	s.layers = LB_LAYER_BIT(LB_LAYER_FINAL) | LB_LAYER_BIT(LB_LAYER_LABELS);
	p = lb_plan_new(&s, ex, NULL, &err);
	assert_non_null(p);
	/* not stopped: the same frame as lb_plan_render */
	later.deadline = lb_clock_mono() + 3600.0;
	assert_int_equal(lb_plan_render(p, 1, g, &a, &err), 0);
	assert_int_equal(lb_plan_render_until(p, 1, g, &later, &b, &err), 0);
	assert_memory_equal(a.layer[LB_LAYER_FINAL]->data,
			    b.layer[LB_LAYER_FINAL]->data,
			    a.layer[LB_LAYER_FINAL]->stride *
			    (size_t)a.layer[LB_LAYER_FINAL]->h);
	lb_frame_release(&a);
	lb_frame_release(&b);
	/* the flag set: canceled, nothing left in the frame */
	atomic_store(&flag, 1);
	assert_int_equal(lb_plan_render_until(p, 1, g, &go, &b, &err), -1);
	assert_int_equal(err.code, LB_ECANCELED);
	assert_string_equal(err.msg, "canceled");
	assert_null(b.layer[LB_LAYER_FINAL]);
	assert_int_equal(lb_cancel_timed_out(&go), 0);
	/* a deadline already passed */
	later.deadline = lb_clock_mono() - 1.0;
	assert_int_equal(lb_plan_render_until(p, 0, g, &later, &b, &err), -1);
	assert_int_equal(err.code, LB_ECANCELED);
	assert_string_equal(err.msg, "past its deadline");
	assert_int_equal(lb_cancel_timed_out(&later), 1);
	lb_plan_free(p);
	lb_guide_free(g);
	lb_image_free(ex);
}

/* a one-map job's clustering stops for its flag or its deadline; not
 * stopped, it gives the plan lb_plan_add_map gives */
static void
test_add_map_until(void **state)
{
	(void)state;
	lb_image *ex = lit_exemplar(64);
	lb_guide *g = tu_bumpy_guide(96, 96);
	atomic_int flag = 1;
	lb_cancel canceled = { &flag, 0.0 }, late = { NULL, 0.0 };
	lb_spec s;
	lb_frame a, b;
	lb_error err;
	lb_plan *p, *q;

	lb_spec_init(&s);
	s.layers = LB_LAYER_BIT(LB_LAYER_FINAL);
	p = lb_plan_alloc(&s, &err);
	assert_non_null(p);
	assert_int_equal(lb_plan_add_exemplar(p, ex, &err), 0);
	assert_int_equal(lb_plan_add_map_until(p, g, &canceled, &err), -1);
	assert_int_equal(err.code, LB_ECANCELED);
	assert_string_equal(err.msg, "canceled");
	lb_plan_free(p);

	late.deadline = lb_clock_mono() - 1.0;
	p = lb_plan_alloc(&s, &err);
	assert_non_null(p);
	assert_int_equal(lb_plan_add_map_until(p, g, &late, &err), -1);
	assert_int_equal(err.code, LB_ECANCELED);
	assert_int_equal(lb_cancel_timed_out(&late), 1);
	lb_plan_free(p);

	late.deadline = lb_clock_mono() + 3600.0;
	p = lb_plan_alloc(&s, &err);
	q = lb_plan_new(&s, ex, g, &err);
	assert_non_null(p);
	assert_non_null(q);
	assert_int_equal(lb_plan_add_exemplar(p, ex, &err), 0);
	assert_int_equal(lb_plan_add_map_until(p, g, &late, &err), 0);
	assert_int_equal(lb_plan_render(p, 0, NULL, &a, &err), 0);
	assert_int_equal(lb_plan_render(q, 0, NULL, &b, &err), 0);
	assert_memory_equal(a.layer[LB_LAYER_FINAL]->data,
			    b.layer[LB_LAYER_FINAL]->data,
			    a.layer[LB_LAYER_FINAL]->stride *
			    (size_t)a.layer[LB_LAYER_FINAL]->h);
	lb_frame_release(&a);
	lb_frame_release(&b);
	lb_plan_free(p);
	lb_plan_free(q);
	lb_guide_free(g);
	lb_image_free(ex);
}

/* a local edit pointing at +x brightens the region it covers */
static void
test_local_edit_brightens(void **state)
{
	(void)state;
	lb_image *ex = lit_exemplar(64);
	lb_guide *g = tu_bumpy_guide(64, 64);
	lb_spec s;
	lb_frame a, b;
	lb_plan *p;
	lb_local_op op = { 0.3, 0.5, 0.15, 3.0, { 1, 0, 0 } };
	size_t i = 32 * 64 + 19;

	still_spec(&s);
	s.layers = LB_LAYER_BIT(LB_LAYER_BASE);
	p = lb_plan_new(&s, ex, g, NULL);
	assert_int_equal(lb_plan_render(p, 0, NULL, &a, NULL), 0);
	lb_plan_free(p);
	s.local = &op;
	s.n_local = 1;
	p = lb_plan_new(&s, ex, g, NULL);
	assert_int_equal(lb_plan_render(p, 0, NULL, &b, NULL), 0);
	assert_true(b.layer[LB_LAYER_BASE]->data[i * 4] >
		    a.layer[LB_LAYER_BASE]->data[i * 4] + 40);
	/* far away nothing changes */
	assert_int_equal(b.layer[LB_LAYER_BASE]->data[(32 * 64 + 50) * 4],
			 a.layer[LB_LAYER_BASE]->data[(32 * 64 + 50) * 4]);
	lb_frame_release(&a);
	lb_frame_release(&b);
	lb_plan_free(p);
	lb_guide_free(g);
	lb_image_free(ex);
}

/* The fixed-point transfer (nearest sampling, 8-bit output) and the float
 * one (16-bit output) compute the same formulas: every 8-bit sample of
 * every layer is within one level of the 16-bit one, and the self-
 * reconstruction stays exact for an exemplar of 16-bit values */
static void
test_fixed_point_matches_float(void **state)
{
	(void)state;
	const int W = 61;
	lb_image *ex = lb_image_new(W, W, 3, NULL);
	lb_guide *g = tu_bumpy_guide(90, 70), *sph = sphere_target(W, W);
	lb_mode modes[] = { LB_MODE_MULTILAYER, LB_MODE_LITSPHERE };
	uint32_t r = 12345;

	for (size_t i = 0; i < (size_t)W * W * 3; i++) {
		r = r * 1664525u + 1013904223u;
		ex->px[i] = (float)(r >> 16) / 65535.0f;
	}
	for (size_t mi = 0; mi < 2; mi++) {
		lb_spec s;
		lb_frame a, b;
		lb_plan *p8, *p16;
		size_t off = 0, n = 0;

		lb_spec_init(&s);
		s.mode = modes[mi];
		s.n_normals = 1;
		s.frames = 3;
		s.k = 30;
		s.layers = LB_LAYER_BIT(LB_LAYER_FINAL) | LB_LAYER_BIT(LB_LAYER_GUIDANCE);
		if (s.mode == LB_MODE_MULTILAYER)
			s.layers |= LB_LAYER_BIT(LB_LAYER_BASE) | LB_LAYER_BIT(LB_LAYER_DETAIL);
		p8 = lb_plan_new(&s, ex, g, NULL);
		s.bit_depth = 16;
		p16 = lb_plan_new(&s, ex, g, NULL);
		assert_non_null(p8);
		assert_non_null(p16);
		assert_int_equal(lb_plan_render(p8, 2, NULL, &a, NULL), 0);
		assert_int_equal(lb_plan_render(p16, 2, NULL, &b, NULL), 0);
		for (int l = 0; l < LB_NLAYERS; l++) {
			if (a.layer[l] == NULL)
				continue;
			assert_int_equal(a.layer[l]->depth, 8);
			assert_int_equal(b.layer[l]->depth, 16);
			for (size_t i = 0; i < (size_t)90 * 70 * 4; i++) {
				int v8 = a.layer[l]->data[i];
				int v16 = ((const uint16_t *)b.layer[l]->data)[i];
				int want = (v16 * 255 + 32767) / 65535;

				if (abs(v8 - want) > 1)
					fail_msg("mode %d layer %d sample %zu: %d, float path %d",
						 (int)s.mode, l, i, v8, want);
				off += v8 != want;
				n++;
			}
		}
		/* rounding differences only, not a different formula */
		assert_true(off * 50 < n);
		lb_frame_release(&a);
		lb_frame_release(&b);
		lb_plan_free(p8);
		lb_plan_free(p16);

		lb_spec_init(&s);
		still_spec(&s);
		s.mode = modes[mi];
		p8 = lb_plan_new(&s, ex, sph, NULL);
		assert_int_equal(lb_plan_render(p8, 0, NULL, &a, NULL), 0);
		for (uint32_t j = 0; j < sph->nfg; j++) {
			size_t i = sph->fg[j];

			for (int c = 0; c < 3; c++)
				assert_int_equal(a.layer[LB_LAYER_FINAL]->data[i * 4 + c],
						 lb_q8(ex->px[i * 3 + c]));
		}
		lb_frame_release(&a);
		lb_plan_free(p8);
	}
	lb_guide_free(sph);
	lb_guide_free(g);
	lb_image_free(ex);
}

struct add_map_arg {
	lb_plan *p;
	const lb_guide *g;
	int rc;
};

static void *
add_map_thread(void *arg)
{
	struct add_map_arg *a = arg;

	a->rc = lb_plan_add_map(a->p, a->g, NULL);
	return NULL;
}

/* a plan made in parts, its map half on a second thread while the
 * exemplar half runs, renders the bytes of lb_plan_new's; a plan missing a
 * part refuses to render; the parts' errors are lb_plan_new's */
static void
test_plan_in_parts(void **state)
{
	(void)state;
	lb_image *ex = lit_exemplar(64);
	lb_guide *g = tu_bumpy_guide(96, 96), *empty = lb_guide_new(8, 8, NULL);
	lb_spec s;
	lb_frame a, b;
	lb_plan *p1, *p2;
	pthread_t t;
	struct add_map_arg arg;
	lb_error err;

	lb_spec_init(&s);
	s.n_normals = 1;
	s.frames = 4;
	s.layers = 0x3f;
	p1 = lb_plan_new(&s, ex, g, NULL);
	assert_non_null(p1);
	p2 = lb_plan_alloc(&s, NULL);
	assert_non_null(p2);
	assert_int_equal(lb_plan_render(p2, 0, NULL, &b, &err), -1);
	assert_non_null(strstr(err.msg, "lacks its exemplar or its normal map"));
	arg = (struct add_map_arg){ p2, g, -1 };
	assert_int_equal(pthread_create(&t, NULL, add_map_thread, &arg), 0);
	assert_int_equal(lb_plan_add_exemplar(p2, ex, NULL), 0);
	pthread_join(t, NULL);
	assert_int_equal(arg.rc, 0);
	for (int f = 0; f < 4; f += 3) {
		assert_int_equal(lb_plan_render(p1, f, NULL, &a, NULL), 0);
		assert_int_equal(lb_plan_render(p2, f, NULL, &b, NULL), 0);
		for (int l = 0; l < LB_NLAYERS; l++) {
			assert_non_null(a.layer[l]);
			assert_memory_equal(a.layer[l]->data, b.layer[l]->data,
					    a.layer[l]->stride * 96);
		}
		lb_frame_release(&a);
		lb_frame_release(&b);
	}
	lb_plan_free(p2);
	/* an all-background map: the same error either way */
	assert_null(lb_plan_new(&s, ex, empty, &err));
	assert_non_null(strstr(err.msg, "no foreground pixel"));
	p2 = lb_plan_alloc(&s, NULL);
	assert_int_equal(lb_plan_add_map(p2, empty, &err), -1);
	assert_non_null(strstr(err.msg, "no foreground pixel"));
	lb_plan_free(p2);
	lb_plan_free(p1);
	lb_guide_free(empty);
	lb_guide_free(g);
	lb_image_free(ex);
}

/* lb_plan_derive refuses a spec that differs in a field of the tables'
 * `prepared` column (naming it) or in one map against several, and takes
 * one that differs in what each frame reads: the derived frames then are
 * the frames of a plan made for that spec. */
static void
test_derive_prepared(void **state)
{
	static const struct {
		const char *key;
		double v;
	} numbers[] = {
		{ "params.sigma", 0.05 }, { "params.k", 7 }, { "params.wp", 2 },
		{ "params.seed", 5 }, { "params.threshold", 30 },
		{ "params.blend_radius", 2 }, { "edits.posterize", 4 },
		{ "edits.smooth", 0.01 }, { "output.bit_depth", 16 },
	};
	const int W = 48, H = 48;
	lb_image *ex = tu_pattern_image(W, H, 3, 5);
	lb_guide *g = sphere_target(W, H);
	lb_spec a, b;
	lb_plan *pa, *pb, *pd;
	lb_frame fb, fd;
	lb_error err;

	(void)state;
	still_spec(&a);
	a.k = 12;
	a.frames = 3;
	pa = lb_plan_new(&a, ex, g, &err);
	assert_non_null(pa);
	for (size_t i = 0; i < sizeof numbers / sizeof numbers[0]; i++) {
		const lb_param_def *d = lb_param_find(numbers[i].key);

		assert_non_null(d);
		b = a;
		assert_int_equal(lb_param_set(&b, d, numbers[i].v, &err), 0);
		assert_null(lb_plan_derive(pa, &b, &err));
		assert_int_equal(err.code, LB_EINVAL);
		assert_string_equal(err.field, numbers[i].key);
	}
	b = a;
	b.mode = LB_MODE_STYLEBLIT;
	assert_null(lb_plan_derive(pa, &b, &err));
	assert_string_equal(err.field, "mode");
	assert_string_equal(err.msg, "mode: differs from the prepared plan's");
	b = a;
	b.sampling = LB_SAMPLING_BILINEAR;
	assert_null(lb_plan_derive(pa, &b, &err));
	assert_string_equal(err.field, "params.sampling");
	b = a;
	b.n_normals = 2;
	assert_null(lb_plan_derive(pa, &b, &err));
	assert_string_equal(err.field, "normals");

	/* what each frame reads: layers, interpolation, alpha, lighting,
	 * compression */
	b = a;
	b.layers = LB_LAYER_BIT(LB_LAYER_FINAL) | LB_LAYER_BIT(LB_LAYER_LABELS);
	b.interpolation = LB_INTERP_LINEAR;
	b.alpha = 2.0;
	b.phi1 = 40;
	b.compression = 9;
	pd = lb_plan_derive(pa, &b, &err);
	assert_non_null(pd);
	pb = lb_plan_new(&b, ex, g, &err);
	assert_non_null(pb);
	assert_int_equal(lb_plan_render(pb, 2, NULL, &fb, &err), 0);
	assert_int_equal(lb_plan_render(pd, 2, NULL, &fd, &err), 0);
	assert_non_null(fd.layer[LB_LAYER_LABELS]);
	assert_null(fd.layer[LB_LAYER_BASE]);
	for (int l = 0; l < LB_NLAYERS; l++) {
		if (fb.layer[l] == NULL) {
			assert_null(fd.layer[l]);
			continue;
		}
		assert_non_null(fd.layer[l]);
		assert_memory_equal(fb.layer[l]->data, fd.layer[l]->data,
				    fb.layer[l]->stride * (size_t)H);
	}
	lb_frame_release(&fb);
	lb_frame_release(&fd);
	lb_plan_free(pd);
	lb_plan_free(pb);
	lb_plan_free(pa);
	lb_guide_free(g);
	lb_image_free(ex);
}

int
main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_self_reconstruction),
		cmocka_unit_test(test_layers),
		cmocka_unit_test(test_light_moves),
		cmocka_unit_test(test_reuse_equals_per_frame_clustering),
		cmocka_unit_test(test_threads_and_order),
		cmocka_unit_test(test_sequence),
		cmocka_unit_test(test_render_until),
		cmocka_unit_test(test_add_map_until),
		cmocka_unit_test(test_local_edit_brightens),
		cmocka_unit_test(test_fixed_point_matches_float),
		cmocka_unit_test(test_plan_in_parts),
		cmocka_unit_test(test_derive_prepared),
		cmocka_unit_test(test_view_turn_keeps_detail),
		cmocka_unit_test(test_turned_light_has_no_streaks),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
