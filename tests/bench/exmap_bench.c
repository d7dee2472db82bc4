/* Benchmark of the exemplar normals (core/exmap.h; not a pass/fail
 * test): on one core, the medians of
 *  (a) building the lookup of a 1024^2 exemplar normal map (the grid and
 *      place(), lb_exmap_new; the virtual lit sphere, lb_exmap_sphere; the
 *      reflection outside the painted area, lb_exmap_extend), for the
 *      sample's character seen from the front as the exemplar's map; and
 *      apart, the virtual sphere with the base's blur (the separation,
 *      which the sphere path makes of the whole exemplar in (b));
 *  (b) lb_plan_add_exemplar with and without those normals (the
 *      separation's blur is in both);
 *  (c) a frame's render, multilayer (nearest, 8-bit: the fixed-point
 *      path), litsphere and styleblit, 1024^2 map, with and without,
 *      the two in turns, and the median of the pairs' cost ratios.
 * Generated data only (core/sample.h). Prints one line per figure.
 * Usage: exmap_bench [runs] (default 7). */
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "core/clock.h"
#include "core/exmap.h"
#include "core/guide.h"
#include "core/plan.h"
#include "core/sample.h"

#include "stats.h"

#define SIDE 1024

static void
die(const char *what, const lb_error *err)
{
	fprintf(stderr, "exmap_bench: %s: %s\n", what, err->msg);
	exit(1);
}

static lb_plan *
plan_for(const lb_spec *s, const lb_image *ex, const lb_guide *exn,
	 const lb_guide *map, double *add_s)
{
	lb_error err;
	lb_plan *p = lb_plan_alloc(s, &err);
	double t0;

	if (p == NULL)
		die("plan", &err);
	t0 = lb_clock_mono();
	if ((exn != NULL && lb_plan_set_exemplar_normals(p, exn, &err) < 0) ||
	    lb_plan_add_exemplar(p, ex, &err) < 0)
		die("exemplar", &err);
	*add_s = lb_clock_mono() - t0;
	if (lb_plan_add_map(p, map, &err) < 0)
		die("map", &err);
	return p;
}

int
main(int argc, char **argv)
{
	int runs = argc > 1 ? atoi(argv[1]) : 7;
	lb_error err;
	lb_image *ex = lb_sample_exemplar(SIDE, 1, &err), *nimg, *timg;
	lb_guide *exn, *map;
	double *t = calloc((size_t)(runs > 0 ? runs : 1), sizeof(double));
	static const lb_mode modes[] = { LB_MODE_MULTILAYER, LB_MODE_LITSPHERE,
					 LB_MODE_STYLEBLIT };

	if (runs < 1 || t == NULL || ex == NULL)
		return 1;
	/* the exemplar's map: the character from the front, at the
	 * exemplar's size (a paint-over); the frames: the character turned */
	if ((nimg = lb_sample_normals(SIDE, SIDE, 0.0, &err)) == NULL ||
	    (timg = lb_sample_normals(SIDE, SIDE, 20.0, &err)) == NULL ||
	    (exn = lb_guide_from_image(nimg, 0, &err)) == NULL ||
	    (map = lb_guide_from_image(timg, 0, &err)) == NULL)
		die("inputs", &err);

	/* (a) the lookup */
	{
		double tn[64], ts[64], tb[64], te[64], tw[64];
		int n = runs < 64 ? runs : 64;
		lb_image *base = lb_image_new(SIDE, SIDE, 3, &err);

		for (size_t i = 0; i < (size_t)SIDE * SIDE * 3; i++)
			base->px[i] = ex->px[(i / 3) * 4 + i % 3];
		for (int r = 0; r < n; r++) {
			double w0 = lb_clock_mono(), t0 = bench_thread_cpu(), t1, t2, t3;
			lb_exmap *m = lb_exmap_new(exn, ex, &err);
			lb_image *vs, *vb, *layers[1] = { base };

			if (m == NULL)
				die("exmap", &err);
			t1 = bench_thread_cpu();
			if ((vs = lb_exmap_sphere(m, base, 0.0, NULL, &err)) == NULL)
				die("sphere", &err);
			t2 = bench_thread_cpu();
			lb_exmap_extend(m, layers, 1);
			te[r] = (bench_thread_cpu() - t2) * 1e3;
			tw[r] = (lb_clock_mono() - w0) * 1e3;
			tn[r] = (t1 - t0) * 1e3;
			ts[r] = (t2 - t1) * 1e3;
			/* the same with the separation's blur (the base), which
			 * the sphere path makes too, of the whole exemplar */
			t3 = bench_thread_cpu();
			if ((vb = lb_exmap_sphere(m, base, 0.03, NULL, &err)) == NULL)
				die("sphere", &err);
			tb[r] = (bench_thread_cpu() - t3) * 1e3;
			lb_image_free(vs);
			lb_image_free(vb);
			lb_exmap_free(m);
		}
		for (int r = 0; r < n; r++)
			t[r] = tn[r] + ts[r] + te[r];
		printf("lookup %dx%d: %.1f ms CPU median (grid and place %.1f, virtual sphere %.1f, reflection %.1f), %.1f ms wall; the virtual sphere with the base's blur %.1f ms; %d runs\n",
		       SIDE, SIDE, bench_median(t, n, NULL, NULL),
		       bench_median(tn, n, NULL, NULL), bench_median(ts, n, NULL, NULL),
		       bench_median(te, n, NULL, NULL), bench_median(tw, n, NULL, NULL),
		       bench_median(tb, n, NULL, NULL), n);
		lb_image_free(base);
	}
	/* (c): the two plans' frames in turns, so that both see the same
	 * machine; the figure is the median of the pairs' ratios */
	for (size_t mi = 0; mi < sizeof modes / sizeof modes[0]; mi++) {
		double add[2], *fr = calloc((size_t)runs * 3, sizeof(double));
		lb_plan *p[2];

		if (fr == NULL)
			return 1;
		for (int with = 0; with < 2; with++) {
			lb_spec s;

			lb_spec_init(&s);
			s.n_normals = 1;
			s.frames = runs;
			s.mode = modes[mi];
			s.layers = LB_LAYER_BIT(LB_LAYER_FINAL);
			p[with] = plan_for(&s, ex, with ? exn : NULL, map, &add[with]);
		}
		for (int f = 0; f < runs; f++) {
			for (int with = 0; with < 2; with++) {
				lb_frame out;
				double t0 = bench_thread_cpu();

				if (lb_plan_render(p[with], f, NULL, &out, &err) < 0)
					die("render", &err);
				fr[with * runs + f] = (bench_thread_cpu() - t0) * 1e3;
				lb_frame_release(&out);
			}
			fr[2 * runs + f] = fr[runs + f] / fr[f];
		}
		printf("%s: add_exemplar %.1f ms sphere, %.1f ms exemplar normals; "
		       "frame %.2f ms CPU sphere, %.2f ms exemplar normals, %+.1f %% (median of %d pairs)\n",
		       lb_mode_name(modes[mi]), add[0] * 1e3, add[1] * 1e3,
		       bench_median(fr, runs, NULL, NULL),
		       bench_median(fr + runs, runs, NULL, NULL),
		       100.0 * (bench_median(fr + 2 * runs, runs, NULL, NULL) - 1.0), runs);
		lb_plan_free(p[0]);
		lb_plan_free(p[1]);
		free(fr);
	}
	lb_guide_free(exn);
	lb_guide_free(map);
	lb_image_free(nimg);
	lb_image_free(timg);
	lb_image_free(ex);
	free(t);
	return 0;
}
