/* Previews: area shrinking of images and normal maps, plans derived for
 * another spec, and preview renders that equal a fresh preparation. */
#include "testutil.h"

#include <math.h>

#include "core/exmap.h"
#include "core/plan.h"
#include "core/preview.h"
#include "core/sample.h"
#include "core/shrink.h"

/* a transparent pixel's colour does not bleed into its neighbours' mean */
static void
test_image_shrink_weights_alpha(void **state)
{
	(void)state;
	lb_image *img = lb_image_new(4, 4, 4, NULL), *out;

	for (int i = 0; i < 16; i++) {
		float *p = img->px + i * 4;
		int opaque = (i % 4) < 2;

		p[0] = opaque ? 0.0f : 1.0f;	/* red where transparent */
		p[2] = opaque ? 1.0f : 0.0f;
		p[3] = opaque ? 1.0f : 0.0f;
	}
	out = lb_image_shrink(img, 2, 2, NULL);
	assert_non_null(out);
	/* left column: all opaque blue; right: all transparent */
	assert_float_equal(out->px[0], 0.0f, 1e-6);
	assert_float_equal(out->px[2], 1.0f, 1e-6);
	assert_float_equal(out->px[3], 1.0f, 1e-6);
	assert_float_equal(out->px[7], 0.0f, 1e-6);
	lb_image_free(out);
	/* 4 -> 3: fractional spans; a constant stays constant */
	for (int i = 0; i < 16; i++)
		img->px[i * 4] = 0.25f, img->px[i * 4 + 3] = 1.0f;
	out = lb_image_shrink(img, 3, 3, NULL);
	for (int i = 0; i < 9; i++)
		assert_float_equal(out->px[i * 4], 0.25f, 1e-5);
	lb_image_free(out);
	assert_null(lb_image_shrink(img, 5, 2, NULL));
	lb_image_free(img);
}

/* a shrunk sphere map is still a sphere map: unit normals that point
 * where a sphere's do, coverage in [0, 1], the disc's area */
static void
test_guide_shrink_sphere(void **state)
{
	(void)state;
	lb_guide *g = lb_guide_sphere(256, 256, NULL), *s;
	double worst = 0;

	assert_non_null(g);
	s = lb_guide_shrink(g, 64, 64, NULL);
	assert_non_null(s);
	assert_int_equal(s->w, 64);
	assert_true(fabs((double)s->nfg - M_PI * 32 * 32) < 2 * M_PI * 32);
	for (uint32_t k = 0; k < s->nfg; k++) {
		uint32_t i = s->fg[k];
		const float *n = s->n + i * 3;
		double x = (i % 64 + 0.5) / 64 * 2 - 1, y = 1 - (i / 64 + 0.5) / 64 * 2;
		double len = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);

		assert_true(fabs(len - 1) < 1e-5);
		assert_true(s->alpha[i] > 0 && s->alpha[i] <= 1);
		if (x * x + y * y < 0.8 && fabs(n[0] - x) + fabs(n[1] - y) > worst)
			worst = fabs(n[0] - x) + fabs(n[1] - y);
	}
	assert_true(worst < 0.05);
	lb_guide_free(s);
	lb_guide_free(g);
}

static lb_guide *
golem(int size)
{
	lb_image *img = lb_sample_normals(size, size, 0.0, NULL);
	lb_guide *g = lb_guide_from_image(img, 0, NULL);

	lb_image_free(img);
	return g;
}

/* a plan derived for other lighting, alpha and local edits renders what
 * a plan made for them renders */
static void
test_derive_equals_new(void **state)
{
	(void)state;
	lb_image *ex = lb_sample_exemplar(128, 1, NULL);
	lb_guide *g = golem(128);
	lb_spec a, b;
	lb_local_op op = { 0.4, 0.5, 0.2, 1.5, { 1, 0, 0 } };
	lb_plan *pa, *pb, *pd;
	lb_frame fb, fd;
	lb_error err;

	lb_spec_init(&a);
	a.n_normals = 1;
	a.frames = 4;
	b = a;
	b.alpha = 2.5;
	b.phi0 = -30;
	b.phi1 = 50;
	b.theta0 = 20;
	pa = lb_plan_new(&a, ex, g, NULL);
	pb = lb_plan_new(&b, ex, g, NULL);
	pd = lb_plan_derive(pa, &b, &err);
	assert_non_null(pa);
	assert_non_null(pb);
	assert_non_null(pd);
	for (int f = 0; f < 4; f += 3) {
		assert_int_equal(lb_plan_render(pb, f, NULL, &fb, NULL), 0);
		assert_int_equal(lb_plan_render(pd, f, NULL, &fd, NULL), 0);
		assert_memory_equal(fb.layer[LB_LAYER_FINAL]->data,
				    fd.layer[LB_LAYER_FINAL]->data,
				    fb.layer[LB_LAYER_FINAL]->stride * 128);
		lb_frame_release(&fb);
		lb_frame_release(&fd);
	}
	lb_plan_free(pd);
	lb_plan_free(pb);
	/* local edits: each frame clusters its own guidance */
	b.n_local = 1;
	b.local = &op;
	pb = lb_plan_new(&b, ex, g, NULL);
	pd = lb_plan_derive(pa, &b, &err);
	assert_non_null(pd);
	assert_int_equal(lb_plan_render(pb, 2, NULL, &fb, NULL), 0);
	assert_int_equal(lb_plan_render(pd, 2, NULL, &fd, NULL), 0);
	assert_memory_equal(fb.layer[LB_LAYER_FINAL]->data,
			    fd.layer[LB_LAYER_FINAL]->data,
			    fb.layer[LB_LAYER_FINAL]->stride * 128);
	lb_frame_release(&fb);
	lb_frame_release(&fd);
	lb_plan_free(pd);
	lb_plan_free(pb);
	/* what is prepared cannot change */
	b = a;
	b.k = a.k + 1;
	assert_null(lb_plan_derive(pa, &b, &err));
	assert_int_equal(err.code, LB_EINVAL);
	assert_string_equal(err.field, "params.k");
	b = a;
	b.sigma = a.sigma * 2;
	assert_null(lb_plan_derive(pa, &b, &err));
	assert_string_equal(err.field, "params.sigma");
	lb_plan_free(pa);
	lb_guide_free(g);
	lb_image_free(ex);
}

/* a preview re-rendered for another spec equals a preview prepared for
 * it; its size is the longer side asked for */
static void
test_preview_render(void **state)
{
	(void)state;
	lb_image *ex = lb_sample_exemplar(256, 1, NULL);
	lb_guide *g = golem(400);
	lb_spec a, b;
	lb_preview *pa, *pb;
	lb_raster *ra, *rb;
	lb_error err;
	int w, h;

	lb_spec_init(&a);
	a.n_normals = 1;
	a.frames = 8;
	b = a;
	b.alpha = 0.7;
	b.phi0 = 40;
	pa = lb_preview_new(&a, ex, g, NULL, 100, &err);
	pb = lb_preview_new(&b, ex, g, NULL, 100, &err);
	assert_non_null(pa);
	assert_non_null(pb);
	lb_preview_size(pa, &w, &h);
	assert_int_equal(w, 100);
	assert_int_equal(h, 100);
	assert_true(lb_preview_bytes(pa) > 100 * 100 * 12);
	assert_int_equal(lb_preview_render(pa, &b, 5, &ra, &err), 0);
	assert_int_equal(lb_preview_render(pb, &b, 5, &rb, &err), 0);
	assert_int_equal(ra->w, 100);
	assert_memory_equal(ra->data, rb->data, ra->stride * 100);
	lb_raster_free(rb);
	/* the light moved: another picture */
	assert_int_equal(lb_preview_render(pa, &a, 5, &rb, &err), 0);
	assert_memory_not_equal(ra->data, rb->data, ra->stride * 100);
	lb_raster_free(ra);
	lb_raster_free(rb);
	/* a frame outside the job, a size outside the range */
	assert_int_equal(lb_preview_render(pa, &a, 8, &ra, &err), -1);
	assert_string_equal(err.field, "frames");
	assert_null(lb_preview_new(&a, ex, g, NULL, 1000, &err));
	assert_string_equal(err.field, "size");
	lb_preview_free(pa);
	lb_preview_free(pb);
	lb_guide_free(g);
	lb_image_free(ex);
}

/* a preview with exemplar normals counts the lookup of where each normal
 * is painted (exmap.h) it keeps: more bytes than the same preview
 * without, by about its grid (G x G cells of 13 bytes) and its painted
 * pixels (4 bytes each), and lb_preview_bytes_for says so beforehand */
static void
test_preview_bytes_exn(void **state)
{
	(void)state;
	lb_image *ex = lb_sample_exemplar(256, 1, NULL);
	lb_guide *g = golem(400);
	lb_guide *exn = lb_guide_sphere(256, 256, NULL);
	lb_preview *plain, *with;
	lb_spec a;
	lb_error err;
	size_t b0, b1, grid, px;
	int G;

	lb_spec_init(&a);
	a.n_normals = 1;
	a.frames = 1;
	assert_non_null(exn);
	plain = lb_preview_new_exn(&a, ex, NULL, g, NULL, 100, NULL, &err);
	with = lb_preview_new_exn(&a, ex, exn, g, NULL, 100, NULL, &err);
	assert_non_null(plain);
	assert_non_null(with);
	b0 = lb_preview_bytes(plain);
	b1 = lb_preview_bytes(with);
	/* the 400 px map to 100: the 256 px exemplar to 64 px */
	G = lb_exmap_side(64, 64);
	grid = (size_t)G * G * 13;
	/* the coarse cells (G / 8 a side): their lists' and runs' starts */
	grid += ((size_t)(G / 8) * (G / 8) + 1) * 4 * 2;
	/* cell_xy, coarse_xy and at most a run (of one tile) a pixel */
	px = (size_t)64 * 64 * (8 + 8);
	assert_true(b1 > b0);
	assert_true(b1 - b0 >= grid + px);
	assert_true(b1 - b0 <= grid + px + 1024);
	assert_int_equal(lb_preview_bytes_for(256, 256, 400, 400, 100, 0), b0);
	assert_int_equal(lb_preview_bytes_for(256, 256, 400, 400, 100, 1), b1);
	lb_preview_free(plain);
	lb_preview_free(with);
	lb_guide_free(exn);
	lb_guide_free(g);
	lb_image_free(ex);
}

int
main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_image_shrink_weights_alpha),
		cmocka_unit_test(test_guide_shrink_sphere),
		cmocka_unit_test(test_derive_equals_new),
		cmocka_unit_test(test_preview_render),
		cmocka_unit_test(test_preview_bytes_exn),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
