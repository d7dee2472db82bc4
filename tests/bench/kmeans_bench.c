/* Benchmark of the detail clustering (core/kmeans.h; not a pass/fail
 * test): lb_cluster of one 1024^2 normal map's guide, as the renderer
 * builds it (the decoded map, its normals as the guidance), at k = 200
 * and 4096, each at the default wp and at wp = 0. The four runs take
 * turns, so that all see the same machine; per case the medians (and
 * ranges) of the CPU time of the runs, the iterations, and the median
 * (range) of the ratio wp = 0 / default over the rounds.
 * Uses DIR/golem/golem.001.png when present, DIR from --data=DIR, else
 * $LITBLIT_BENCH_DATA, else shared/data/styleblit-matlab one, two or three
 * folders up (from a checkout, a worktree or its build folder); else the
 * generated golem (lb_sample_normals, core/sample.h).
 * Usage: kmeans_bench [--data=DIR] [runs] (default 5). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "core/guide.h"
#include "core/image.h"
#include "core/kmeans.h"
#include "core/sample.h"
#include "core/spec.h"
#include "io/png.h"

#include "stats.h"

#define SIDE 1024
#define MAX_RUNS 64

static void
die(const char *what, const lb_error *err)
{
	fprintf(stderr, "kmeans_bench: %s: %s\n", what, err ? err->msg : "failed");
	exit(1);
}

/* The map's guide: the real golem when `dir` holds it, else NULL. */
static lb_guide *
load_map(const char *dir)
{
	char path[4096];
	FILE *f;
	long len;
	unsigned char *buf;
	lb_guide *g;
	lb_error err;

	snprintf(path, sizeof path, "%s/golem/golem.001.png", dir);
	if ((f = fopen(path, "rb")) == NULL)
		return NULL;
	if (fseek(f, 0, SEEK_END) < 0 || (len = ftell(f)) <= 0 ||
	    fseek(f, 0, SEEK_SET) < 0 || (buf = malloc((size_t)len)) == NULL) {
		fclose(f);
		return NULL;
	}
	if (fread(buf, 1, (size_t)len, f) != (size_t)len) {
		fclose(f);
		free(buf);
		return NULL;
	}
	fclose(f);
	g = lb_png_decode_guide(buf, (size_t)len, 0, NULL, NULL, &err);
	free(buf);
	if (g == NULL)
		die(path, &err);
	return g;
}

int
main(int argc, char **argv)
{
	const char *dir = getenv("LITBLIT_BENCH_DATA");
	int runs = 5, real = 1;
	lb_guide *g = NULL;
	lb_spec spec;
	lb_error err;
	static const int ks[2] = { 200, 4096 };
	double wps[2];
	/* [k][wp][run]: CPU ms; iterations of the last run */
	double ms[2][2][MAX_RUNS], ratio[2][MAX_RUNS];
	int iters[2][2];

	for (int i = 1; i < argc; i++) {
		if (strncmp(argv[i], "--data=", 7) == 0)
			dir = argv[i] + 7;
		else if ((runs = atoi(argv[i])) < 1 || runs > MAX_RUNS) {
			fprintf(stderr, "usage: kmeans_bench [--data=DIR] [runs, 1..%d]\n",
				MAX_RUNS);
			return 2;
		}
	}
	if (dir != NULL)
		g = load_map(dir);
	else
		for (int up = 1; up <= 3 && g == NULL; up++) {
			static const char *dirs[3] = {
				"../shared/data/styleblit-matlab",
				"../../shared/data/styleblit-matlab",
				"../../../shared/data/styleblit-matlab",
			};

			dir = dirs[up - 1];
			g = load_map(dir);
		}
	lb_spec_init(&spec);
	wps[0] = spec.wp;
	wps[1] = 0.0;
	if (g == NULL) {
		lb_image *img = lb_sample_normals(SIDE, SIDE, 0.0, &err);

		real = 0;
		if (img == NULL || (g = lb_guide_from_image(img, 0, &err)) == NULL)
			die("generated map", &err);
		lb_image_free(img);
	}
	printf("data: %s, %dx%d, %u foreground pixels; %d rounds, CPU time\n",
	       real ? dir : "generated golem (lb_sample_normals)", g->w, g->h,
	       g->nfg, runs);
	for (int r = 0; r < runs; r++)
		for (int ki = 0; ki < 2; ki++)
			for (int wi = 0; wi < 2; wi++) {
				double t0 = bench_thread_cpu();
				lb_clustering *c = lb_cluster(g, g->n, ks[ki], wps[wi],
							      NULL, NULL, &err);

				if (c == NULL)
					die("lb_cluster", &err);
				ms[ki][wi][r] = (bench_thread_cpu() - t0) * 1e3;
				iters[ki][wi] = c->iterations;
				lb_clustering_free(c);
				if (wi == 1)
					ratio[ki][r] = ms[ki][1][r] / ms[ki][0][r];
			}
	for (int ki = 0; ki < 2; ki++) {
		double lo[3], hi[3], m[3];

		for (int wi = 0; wi < 2; wi++)
			m[wi] = bench_median(ms[ki][wi], runs, &lo[wi], &hi[wi]);
		m[2] = bench_median(ratio[ki], runs, &lo[2], &hi[2]);
		for (int wi = 0; wi < 2; wi++)
			printf("k=%-4d wp=%-4g %2d iterations %9.1f ms (%.1f..%.1f)\n",
			       ks[ki], wps[wi], iters[ki][wi], m[wi], lo[wi], hi[wi]);
		printf("k=%-4d wp0/default %.2f (%.2f..%.2f)\n", ks[ki], m[2], lo[2],
		       hi[2]);
	}
	lb_guide_free(g);
	return 0;
}
