/* An exemplar with its own normal map (core/exmap.h and the plan's use of
 * it): the grid and place(), the push-pull fill, coverage and its
 * warning, the size and empty-map errors, the coverage sphere, and the
 * renders: the sphere's own normals give the sphere path's frames in
 * every mode, and a painted figure rendered onto its own map gives the
 * painting back. */
#include "testutil.h"

#include "core/exmap.h"
#include "core/plan.h"
#include "core/preview.h"
#include "core/sample.h"

static void
still_spec(lb_spec *s, lb_mode mode)
{
	lb_spec_init(s);
	s->n_normals = 1;
	s->frames = 1;
	s->phi0 = s->phi1 = 0;
	s->alpha = 1.0;
	s->mode = mode;
}

/* The sphere guide with only the pixels right of column `x0` kept. */
static lb_guide *
right_of(int W, int H, int x0)
{
	lb_guide *g = lb_guide_sphere(W, H, NULL);

	assert_non_null(g);
	for (int y = 0; y < H; y++)
		for (int x = 0; x < x0; x++) {
			size_t i = (size_t)y * W + x;

			g->alpha[i] = 0.0f;
			g->n[i * 3] = g->n[i * 3 + 1] = g->n[i * 3 + 2] = 0.0f;
		}
	lb_guide_index(g);
	return g;
}

/* on a sphere exemplar of at most 512 pixels every cell is one pixel:
 * place(n) is the pixel L(n) falls in, the whole disc is shown */
static void
test_grid_sphere(void **state)
{
	(void)state;
	const int W = 64, H = 64;
	lb_guide *g = lb_guide_sphere(W, H, NULL);
	lb_error err;
	lb_exmap *m = lb_exmap_new(g, NULL, &err);

	assert_non_null(m);
	assert_int_equal(m->G, 64);
	assert_int_equal(m->npainted, g->nfg);
	for (uint32_t j = 0; j < g->nfg; j++) {
		uint32_t i = g->fg[j];
		const float *n = g->n + (size_t)i * 3;
		float u, v;

		float lu, lv;

		assert_int_equal(m->place[lb_exmap_cell(m, n)], i);
		lb_exmap_place(m, n, &u, &v);
		lb_litsphere_uv(n, W, H, &lu, &lv);
		assert_true(fabsf(u - lu) < 1e-4f && fabsf(v - lv) < 1e-4f);
		assert_true((int)u == (int)(i % W) && (int)v == (int)(i / W));
		assert_true(lb_exmap_shows(m, n));
	}
	assert_true(lb_exmap_coverage(m, g) == 1.0);
	assert_int_equal(lb_exmap_side(2000, 30), 512);
	assert_int_equal(lb_exmap_side(3, 5), 16);
	lb_exmap_free(m);
	lb_guide_free(g);
}

/* a normal the painting does not show goes to the painted pixel of the
 * nearest cell that holds one: a painted pixel, the same every time */
static void
test_place_fill(void **state)
{
	(void)state;
	const int W = 64, H = 64;
	lb_guide *g = right_of(W, H, 40);
	lb_exmap *m = lb_exmap_new(g, NULL, NULL), *m2 = lb_exmap_new(g, NULL, NULL);
	float left[3] = { -0.8f, 0.1f, 0.0f }, u, v;
	uint32_t q;

	assert_non_null(m);
	left[2] = sqrtf(1.0f - left[0] * left[0] - left[1] * left[1]);
	assert_false(lb_exmap_shows(m, left));
	lb_exmap_place(m, left, &u, &v);
	q = (uint32_t)v * W + (uint32_t)u;
	assert_true(g->alpha[q] > 0.0f);
	/* the nearest shown normals are those of the column x = 40 */
	assert_true((int)u == 40);
	assert_true(fabsf(v - (1.0f - 0.1f) * 0.5f * H) <= 2.0f);
	/* deterministic */
	assert_memory_equal(m->place, m2->place, sizeof(uint32_t) * m->G * m->G);
	lb_exmap_free(m);
	lb_exmap_free(m2);
	lb_guide_free(g);
}

/* of the pixels painted with one normal the deepest inside the painted
 * area wins: a flat square facing the viewer places every normal at its
 * centre */
static void
test_place_deepest(void **state)
{
	(void)state;
	const int W = 40, H = 40;
	lb_guide *g = lb_guide_new(W, H, NULL);
	lb_exmap *m;
	float n[3] = { 0, 0, 1 }, u, v;

	assert_non_null(g);
	for (int y = 5; y < 26; y++)
		for (int x = 11; x < 32; x++) {
			size_t i = (size_t)y * W + x;

			g->n[i * 3 + 2] = 1.0f;
			g->alpha[i] = 1.0f;
		}
	lb_guide_index(g);
	m = lb_exmap_new(g, NULL, NULL);
	assert_non_null(m);
	lb_exmap_place(m, n, &u, &v);
	assert_true((int)u == 21 && (int)v == 15);
	lb_exmap_free(m);
	lb_guide_free(g);
}

/* push-pull: a constant painting gives a constant sphere; a colour that
 * is a function of the normal comes back where it is painted and fills
 * the rest smoothly, between the painted values */
static void
test_push_pull(void **state)
{
	(void)state;
	const int W = 64, H = 64;
	lb_guide *g = right_of(W, H, 32);
	lb_exmap *m = lb_exmap_new(g, NULL, NULL);
	lb_image *img = lb_image_new(W, H, 3, NULL), *vs;
	double worst_painted = 0.0, worst_jump = 0.0;

	assert_non_null(m);
	for (size_t i = 0; i < (size_t)W * H * 3; i++)
		img->px[i] = 0.25f;
	vs = lb_exmap_sphere(m, img, 0.0, NULL, NULL);
	assert_non_null(vs);
	for (size_t i = 0; i < (size_t)W * H * 3; i++)
		assert_true(fabsf(vs->px[i] - 0.25f) < 1e-5f);
	lb_image_free(vs);
	for (size_t i = 0; i < (size_t)W * H; i++)
		for (int c = 0; c < 3; c++)
			img->px[i * 3 + c] = 0.5f + 0.5f * g->n[i * 3 + 1];
	vs = lb_exmap_sphere(m, img, 0.0, NULL, NULL);
	assert_non_null(vs);
	for (int y = 0; y < H; y++)
		for (int x = 0; x < W; x++) {
			size_t i = (size_t)y * W + x;
			float val = vs->px[i * 3];

			assert_true(val >= 0.0f && val <= 1.0f);
			if (g->alpha[i] > 0 && x > 33)
				worst_painted = fmax(worst_painted,
						     fabs(val - img->px[i * 3]));
			/* inside the disc (its rim runs through all the
			 * rim's values in a few pixels) */
			double nx = (x + 0.5) / W * 2 - 1, ny = 1 - (y + 0.5) / H * 2;

			if (x > 0 && nx * nx + ny * ny < 0.8)
				worst_jump = fmax(worst_jump,
						  fabs(val - vs->px[(i - 1) * 3]));
		}
	print_message("painted error %.4f, largest step %.4f\n", worst_painted, worst_jump);
	assert_true(worst_painted < 0.02);
	assert_true(worst_jump < 0.06);
	lb_image_free(vs);
	lb_image_free(img);
	lb_exmap_free(m);
	lb_guide_free(g);
}

/* coverage through the plan, and the warning: the right 3/8 of the
 * sphere shows about a third of a sphere target's normals */
static void
test_coverage_warning(void **state)
{
	(void)state;
	const int W = 64, H = 64;
	lb_guide *half = right_of(W, H, 40), *tgt = lb_guide_sphere(W, H, NULL);
	lb_image *ex = tu_pattern_image(W, H, 3, 5);
	lb_spec s;
	lb_plan *p, *q;
	lb_error err;
	char buf[256] = "untouched", want[256];
	double c;

	still_spec(&s, LB_MODE_MULTILAYER);
	p = lb_plan_alloc(&s, &err);
	assert_non_null(p);
	assert_int_equal(lb_plan_set_exemplar_normals(p, half, &err), 0);
	lb_guide_free(half);	/* the plan keeps a copy */
	assert_int_equal(lb_plan_add_exemplar(p, ex, &err), 0);
	c = lb_plan_coverage(p, tgt);
	print_message("coverage %.4f\n", c);
	assert_true(c > 0.25 && c < 0.45);
	assert_int_equal(lb_plan_coverage_warning(p, tgt, "frame 0", buf, sizeof buf), 1);
	snprintf(want, sizeof want, "the exemplar shows %d %% of the normals frame 0 "
		 "needs; the rest is filled from the nearest painted normals",
		 (int)floor(c * 100));
	assert_string_equal(buf, want);
	/* the sphere path shows every normal: no warning */
	q = lb_plan_alloc(&s, &err);
	assert_int_equal(lb_plan_add_exemplar(q, ex, &err), 0);
	assert_true(lb_plan_coverage(q, tgt) == 1.0);
	strcpy(buf, "untouched");
	assert_int_equal(lb_plan_coverage_warning(q, tgt, "frame 0", buf, sizeof buf), 0);
	assert_string_equal(buf, "untouched");
	lb_plan_free(p);
	lb_plan_free(q);
	lb_guide_free(tgt);
	lb_image_free(ex);
}

static void
test_errors(void **state)
{
	(void)state;
	lb_image *ex = tu_pattern_image(64, 48, 3, 5);
	lb_guide *small = lb_guide_sphere(32, 32, NULL), *empty = lb_guide_new(64, 48, NULL);
	lb_spec s;
	lb_plan *p;
	lb_error err;

	still_spec(&s, LB_MODE_MULTILAYER);
	p = lb_plan_alloc(&s, &err);
	assert_int_equal(lb_plan_set_exemplar_normals(p, small, &err), 0);
	assert_int_equal(lb_plan_add_exemplar(p, ex, &err), -1);
	assert_int_equal(err.code, LB_EINVAL);
	assert_int_equal(err.field_id, LB_FIELD_ID(exemplar_normals));
	assert_string_equal(err.msg, "is 32x32, the exemplar is 64x48");
	lb_plan_free(p);
	p = lb_plan_alloc(&s, &err);
	assert_int_equal(lb_plan_set_exemplar_normals(p, empty, &err), 0);
	assert_int_equal(lb_plan_add_exemplar(p, ex, &err), -1);
	assert_int_equal(err.field_id, LB_FIELD_ID(exemplar_normals));
	assert_string_equal(err.msg, "shows no normal (all transparent or black)");
	lb_plan_free(p);
	assert_null(lb_coverage_sphere(empty, 32, &err));
	assert_int_equal(err.field_id, LB_FIELD_ID(exemplar_normals));
	lb_guide_free(small);
	lb_guide_free(empty);
	lb_image_free(ex);
}

static void
test_coverage_sphere(void **state)
{
	(void)state;
	lb_guide *half = right_of(64, 64, 32);
	lb_error err;
	lb_raster *r = lb_coverage_sphere(half, 32, &err);
	const unsigned char *px;

	assert_non_null(r);
	assert_true(r->w == 32 && r->h == 32 && r->channels == 4 && r->depth == 8);
	px = r->data + 16 * r->stride + 26 * 4;		/* right: shown */
	assert_true(px[0] == 255 && px[1] == 255 && px[2] == 255 && px[3] == 255);
	px = r->data + 16 * r->stride + 5 * 4;		/* left: not shown */
	assert_true(px[0] == 128 && px[3] == 64);
	px = r->data;					/* outside the disc */
	assert_true(px[0] == 0 && px[3] == 0);
	lb_raster_free(r);
	lb_guide_free(half);
}

/* mean |a - b| over the final layer's samples of two frames, in 8-bit
 * levels (RGB of the pixels both cover) */
static double
mean_diff(const lb_raster *a, const lb_raster *b)
{
	double sum = 0.0;
	size_t n = 0;

	assert_true(a->w == b->w && a->h == b->h && a->depth == 8 && b->depth == 8);
	for (int y = 0; y < a->h; y++)
		for (int x = 0; x < a->w; x++) {
			const unsigned char *p = a->data + y * a->stride + x * 4;
			const unsigned char *q = b->data + y * b->stride + x * 4;

			assert_int_equal(p[3], q[3]);
			if (p[3] == 0)
				continue;
			for (int c = 0; c < 3; c++)
				sum += abs((int)p[c] - (int)q[c]);
			n += 3;
		}
	return n ? sum / (double)n : 0.0;
}

static lb_raster *
render(const lb_spec *s, const lb_image *ex, const lb_guide *exn,
       const lb_guide *map, int f)
{
	lb_error err;
	lb_plan *p = lb_plan_alloc(s, &err);
	lb_frame fr;
	lb_raster *r;

	assert_non_null(p);
	if (exn != NULL)
		assert_int_equal(lb_plan_set_exemplar_normals(p, exn, &err), 0);
	if (lb_plan_add_exemplar(p, ex, &err) < 0 || lb_plan_add_map(p, map, &err) < 0)
		fail_msg("plan: %s", err.msg);
	if (lb_plan_render(p, f, NULL, &fr, &err) < 0)
		fail_msg("render: %s", err.msg);
	r = fr.layer[LB_LAYER_FINAL];
	fr.layer[LB_LAYER_FINAL] = NULL;
	lb_frame_release(&fr);
	lb_plan_free(p);
	return r;
}

/* the sample's lit sphere with its own (analytic) sphere normals as
 * exemplar_normals renders the sphere path's frames, within 1/255 on
 * average, in all three modes, lit from the front and turned */
static void
test_equivalence(void **state)
{
	(void)state;
	const int S = 128, M = 96;
	lb_image *ex = lb_sample_exemplar(S, 1, NULL);
	lb_image *nimg = lb_sample_normals(M, M, 0.0, NULL);
	lb_guide *exn = lb_guide_sphere(S, S, NULL), *map;
	lb_mode modes[] = { LB_MODE_MULTILAYER, LB_MODE_LITSPHERE, LB_MODE_STYLEBLIT };
	lb_sampling samplings[] = { LB_SAMPLING_NEAREST, LB_SAMPLING_BILINEAR };

	assert_non_null(ex);
	assert_non_null(nimg);
	map = lb_guide_from_image(nimg, 0, NULL);
	assert_non_null(map);
	for (size_t mi = 0; mi < 3; mi++)
		for (size_t si = 0; si < 2; si++)
			for (int f = 0; f < 3; f += 2) {
				lb_spec s;
				lb_raster *a, *b;
				double d;

				still_spec(&s, modes[mi]);
				s.sampling = samplings[si];
				s.frames = 3;
				s.phi0 = -30;
				s.phi1 = 30;
				s.layers = LB_LAYER_BIT(LB_LAYER_FINAL);
				a = render(&s, ex, NULL, map, f);
				b = render(&s, ex, exn, map, f);
				d = mean_diff(a, b);
				print_message("%s %s frame %d: mean |diff| %.3f levels\n",
					      lb_mode_name(modes[mi]), si ? "bilinear" : "nearest",
					      f, d);
				assert_true(d <= 1.0);
				lb_raster_free(a);
				lb_raster_free(b);
			}
	lb_guide_free(exn);
	lb_guide_free(map);
	lb_image_free(nimg);
	lb_image_free(ex);
}

/* A painted figure: shading as a function of the normal, strokes of
 * detail on top, on the figure's own map. */
static lb_image *
painted(const lb_guide *g)
{
	lb_image *img = lb_image_new(g->w, g->h, 4, NULL);

	assert_non_null(img);
	for (uint32_t j = 0; j < g->nfg; j++) {
		size_t i = g->fg[j];
		int x = (int)(i % (size_t)g->w), y = (int)(i / (size_t)g->w);
		const float *n = g->n + i * 3;
		float l = 0.3f + 0.6f * fmaxf(0.0f, 0.5f * n[0] + 0.6f * n[1] + 0.62f * n[2]);
		float d = 0.08f * sinf(0.9f * (float)x + 0.4f * (float)y) *
			  cosf(0.35f * (float)y - 0.2f * (float)x);

		img->px[i * 4] = l + d;
		img->px[i * 4 + 1] = 0.8f * l - d;
		img->px[i * 4 + 2] = 0.5f * l + 0.5f * d;
		img->px[i * 4 + 3] = g->alpha[i];
	}
	return img;
}

/* a painted figure with its own map, rendered onto that map at alpha 1,
 * gives the painting back: PSNR >= 30 dB on the covered pixels (each
 * part's patches read that part's painting, not another's with the same
 * normals) */
static void
test_self_reconstruction(void **state)
{
	(void)state;
	const int W = 96, H = 96;
	/* the sample's character: arms, legs and body show the same normals
	 * in several places */
	lb_image *nimg = lb_sample_normals(W, H, 0.0, NULL);
	lb_guide *g = lb_guide_from_image(nimg, 0, NULL);
	lb_image *img = painted(g);
	lb_sampling samplings[] = { LB_SAMPLING_NEAREST, LB_SAMPLING_BILINEAR };

	lb_image_free(nimg);

	for (size_t si = 0; si < 2; si++) {
		lb_spec s;
		lb_raster *r;
		double se = 0.0, psnr;
		size_t n = 0;

		still_spec(&s, LB_MODE_MULTILAYER);
		s.sampling = samplings[si];
		s.layers = LB_LAYER_BIT(LB_LAYER_FINAL);
		r = render(&s, img, g, g, 0);
		for (uint32_t j = 0; j < g->nfg; j++) {
			size_t i = g->fg[j];

			if (g->alpha[i] < 1.0f)
				continue;
			for (int c = 0; c < 3; c++) {
				double want = lb_q8(img->px[i * 4 + c]);
				double got = r->data[(i / W) * r->stride + (i % W) * 4 + c];

				se += (want - got) * (want - got);
				n++;
			}
		}
		psnr = 10.0 * log10(255.0 * 255.0 / (se / (double)n + 1e-12));
		print_message("self-reconstruction (%s): PSNR %.1f dB\n",
			      si ? "bilinear" : "nearest", psnr);
		assert_true(psnr >= 30.0);
		lb_raster_free(r);
	}
	lb_image_free(img);
	lb_guide_free(g);
}

/* frames of a plan with exemplar normals depend on nothing but the plan
 * and the frame: the same bytes twice, and from a derived plan */
static void
test_deterministic(void **state)
{
	(void)state;
	const int W = 64, H = 64;
	lb_guide *g = tu_turned_figure(W, H, 0.0, 0, 0);
	lb_guide *tgt = tu_turned_figure(W, H, 12.0, 3, 1);
	lb_image *img = painted(g);
	lb_mode modes[] = { LB_MODE_MULTILAYER, LB_MODE_LITSPHERE, LB_MODE_STYLEBLIT };

	for (size_t mi = 0; mi < 3; mi++) {
		lb_spec s;
		lb_raster *a, *b;

		still_spec(&s, modes[mi]);
		s.layers = LB_LAYER_BIT(LB_LAYER_FINAL);
		a = render(&s, img, g, tgt, 0);
		b = render(&s, img, g, tgt, 0);
		assert_memory_equal(a->data, b->data, a->stride * a->h);
		lb_raster_free(a);
		lb_raster_free(b);
	}
	lb_image_free(img);
	lb_guide_free(g);
	lb_guide_free(tgt);
}

/* the live preview takes the exemplar normals, made smaller with the
 * exemplar: the sphere's own give the sphere's preview (within a level),
 * a map of another size is refused naming exemplar_normals */
static void
test_preview(void **state)
{
	(void)state;
	const int S = 128, M = 96;
	lb_image *ex = lb_sample_exemplar(S, 1, NULL);
	lb_image *nimg = lb_sample_normals(M, M, 0.0, NULL);
	lb_guide *exn = lb_guide_sphere(S, S, NULL), *small = lb_guide_sphere(64, 64, NULL);
	lb_guide *map = lb_guide_from_image(nimg, 0, NULL);
	lb_spec s;
	lb_error err;
	lb_preview *a, *b;
	lb_raster *ra, *rb;
	double d;

	still_spec(&s, LB_MODE_MULTILAYER);
	a = lb_preview_new(&s, ex, map, NULL, 64, &err);
	b = lb_preview_new_exn(&s, ex, exn, map, NULL, 64, NULL, &err);
	assert_non_null(a);
	assert_non_null(b);
	assert_int_equal(lb_preview_render(a, &s, 0, &ra, &err), 0);
	assert_int_equal(lb_preview_render(b, &s, 0, &rb, &err), 0);
	d = mean_diff(ra, rb);
	print_message("preview: mean |diff| %.3f levels\n", d);
	assert_true(d <= 1.0);
	lb_raster_free(rb);
	lb_preview_free(b);
	/* and the map it is given: a painting of a sliver of the sphere
	 * gives another preview */
	lb_guide_free(exn);
	exn = right_of(S, S, S * 3 / 4);
	b = lb_preview_new_exn(&s, ex, exn, map, NULL, 64, NULL, &err);
	assert_non_null(b);
	assert_int_equal(lb_preview_render(b, &s, 0, &rb, &err), 0);
	d = mean_diff(ra, rb);
	print_message("preview of a sliver: mean |diff| %.3f levels\n", d);
	assert_true(d > 5.0);
	assert_null(lb_preview_new_exn(&s, ex, small, map, NULL, 64, NULL, &err));
	assert_int_equal(err.field_id, LB_FIELD_ID(exemplar_normals));
	assert_string_equal(err.msg, "is 64x64, the exemplar is 128x128");
	lb_raster_free(ra);
	lb_raster_free(rb);
	lb_preview_free(a);
	lb_preview_free(b);
	lb_guide_free(exn);
	lb_guide_free(small);
	lb_guide_free(map);
	lb_image_free(nimg);
	lb_image_free(ex);
}

/* The reach (exmap.h): a sphere at the left of the exemplar shows every
 * normal, a flat square at its right one normal, n0. For a normal n a
 * little off n0 (its own fine cell, n0's coarse cell) near the square,
 * place(n) near is on the square, not on the sphere 150 pixels away
 * that shows n exactly; on a lit sphere the reach changes nothing: place
 * near stays within a cell of place(n). */
static void
test_reach(void **state)
{
	(void)state;
	const int W = 320, H = 128, G = lb_exmap_side(W, H);
	lb_guide *g = lb_guide_new(W, H, NULL), *sph = lb_guide_sphere(128, 128, NULL);
	lb_exmap *m, *ms;
	float n0[3], n[3], u, v, gx, gy;
	uint32_t seed = 7;

	assert_non_null(g);
	assert_non_null(sph);
	/* n0: the normal at the centre of a coarse cell right of centre */
	gx = (float)G * 0.5f + (float)LB_EXMAP_COARSE * 4.5f;
	gy = (float)G * 0.5f - (float)LB_EXMAP_COARSE * 2.5f;
	n0[0] = gx / (float)G * 2.0f - 1.0f;
	n0[1] = 1.0f - gy / (float)G * 2.0f;
	n0[2] = sqrtf(1.0f - n0[0] * n0[0] - n0[1] * n0[1]);
	for (int y = 0; y < H; y++)
		for (int x = 0; x < W; x++) {
			size_t i = (size_t)y * W + x;
			float *o = g->n + i * 3;

			if (x < 128) {	/* the sphere */
				memcpy(o, sph->n + ((size_t)y * 128 + x) * 3, sizeof(float) * 3);
				g->alpha[i] = sph->alpha[(size_t)y * 128 + x];
			} else if (x >= 240 && x < 300 && y >= 34 && y < 94) {
				memcpy(o, n0, sizeof n0);
				g->alpha[i] = 1.0f;
			}
		}
	lb_guide_index(g);
	assert_non_null(m = lb_exmap_new(g, NULL, NULL));
	/* n: 2 fine cells off n0, in its coarse cell */
	n[0] = (gx + 2.0f) / (float)G * 2.0f - 1.0f;
	n[1] = n0[1];
	n[2] = sqrtf(1.0f - n[0] * n[0] - n[1] * n[1]);
	assert_true(lb_exmap_cell(m, n) != lb_exmap_cell(m, n0));
	lb_exmap_place_near(m, n, 270.0f, 64.0f, &u, &v);
	assert_true(u >= 240.0f && u < 301.0f && v >= 34.0f && v < 95.0f);
	/* ... and as a batch */
	{
		float h[2] = { 270.0f, 64.0f }, uv[2];

		lb_exmap_place_near_n(m, 1, n, h, uv);
		assert_true(uv[0] == u && uv[1] == v);
	}
	/* on a lit sphere nothing changes */
	assert_non_null(ms = lb_exmap_new(sph, NULL, NULL));
	for (int k = 0; k < 2000; k++) {
		float a, b, pu, pv, hx, hy;

		seed = seed * 1664525u + 1013904223u;
		a = (float)(seed >> 8) / 16777216.0f * 2.0f - 1.0f;
		seed = seed * 1664525u + 1013904223u;
		b = (float)(seed >> 8) / 16777216.0f * 2.0f - 1.0f;
		if (a * a + b * b > 0.95f)
			continue;
		n[0] = a;
		n[1] = b;
		n[2] = sqrtf(1.0f - a * a - b * b);
		seed = seed * 1664525u + 1013904223u;
		hx = (float)(seed >> 8) / 16777216.0f * 128.0f;
		seed = seed * 1664525u + 1013904223u;
		hy = (float)(seed >> 8) / 16777216.0f * 128.0f;
		lb_exmap_place(ms, n, &pu, &pv);
		lb_exmap_place_near(ms, n, hx, hy, &u, &v);
		assert_true(fabsf(u - pu) <= 1.5f && fabsf(v - pv) <= 1.5f);
	}
	lb_exmap_free(m);
	lb_exmap_free(ms);
	lb_guide_free(g);
	lb_guide_free(sph);
}

int
main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_grid_sphere),
		cmocka_unit_test(test_place_fill),
		cmocka_unit_test(test_reach),
		cmocka_unit_test(test_place_deepest),
		cmocka_unit_test(test_push_pull),
		cmocka_unit_test(test_coverage_warning),
		cmocka_unit_test(test_errors),
		cmocka_unit_test(test_coverage_sphere),
		cmocka_unit_test(test_equivalence),
		cmocka_unit_test(test_self_reconstruction),
		cmocka_unit_test(test_deterministic),
		cmocka_unit_test(test_preview),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
