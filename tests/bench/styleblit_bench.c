/* Benchmark of the styleblit transfer alone (core/styleblit.h; not a
 * pass/fail test): this thread's CPU time of lb_styleblit per frame, so a
 * shared machine's load does not enter the figure as it does bench's
 * wall-clock "transfer" column. Frames are the golem maps of
 * DIR/golem/golem.NNN.png (the first `frames`), the exemplar
 * DIR/styles/01.png (as 3 float channels), the source guide the plain
 * sphere's, prepared once (lb_styleblit_src_new) as a job's plan does, the
 * spec lb_spec_init's. Prints the median and the range of
 * the per-frame medians over `runs` runs, and the FNV-1a hash of every
 * frame's colours and chunk ids (the bytes: two builds that print the
 * same hash made the same frames).
 * Usage: styleblit_bench DIR [frames (8)] [runs (5)] [threshold] [radius]
 *        [seed] */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "core/guide.h"
#include "core/image.h"
#include "core/spec.h"
#include "core/styleblit.h"
#include "io/png.h"

#include "stats.h"

static uint64_t
fnv(uint64_t h, const void *p, size_t n)
{
	const unsigned char *b = p;

	for (size_t i = 0; i < n; i++)
		h = (h ^ b[i]) * 1099511628211u;
	return h;
}

static void
die(const char *what, const lb_error *err)
{
	fprintf(stderr, "styleblit_bench: %s: %s\n", what, err->msg);
	exit(1);
}

static unsigned char *
slurp(const char *path, size_t *len)
{
	FILE *f = fopen(path, "rb");
	unsigned char *buf;
	long n;

	if (f == NULL || fseek(f, 0, SEEK_END) != 0 || (n = ftell(f)) < 0) {
		fprintf(stderr, "styleblit_bench: cannot read %s\n", path);
		exit(1);
	}
	rewind(f);
	buf = malloc((size_t)n);
	if (buf == NULL || fread(buf, 1, (size_t)n, f) != (size_t)n) {
		fprintf(stderr, "styleblit_bench: cannot read %s\n", path);
		exit(1);
	}
	fclose(f);
	*len = (size_t)n;
	return buf;
}

int
main(int argc, char **argv)
{
	const char *dir = argc > 1 ? argv[1] : "/work/shared/data/styleblit-matlab";
	int frames = argc > 2 ? atoi(argv[2]) : 8;
	int runs = argc > 3 ? atoi(argv[3]) : 5;
	char path[4096];
	lb_error err = { 0 };
	lb_spec spec;
	lb_guide **maps;
	lb_image *ex, *s;
	lb_guide *sphere;
	lb_styleblit_src *sp;
	unsigned char *buf;
	size_t len;
	float *rgb;
	int32_t *chunk;
	double *t, *med;
	uint64_t hash = 14695981039346656037u;

	if (frames < 1 || runs < 1)
		return 2;
	lb_spec_init(&spec);
	spec.mode = LB_MODE_STYLEBLIT;
	if (argc > 4)
		spec.threshold = atof(argv[4]);
	if (argc > 5)
		spec.blend_radius = atoi(argv[5]);
	if (argc > 6)
		spec.seed = strtoull(argv[6], NULL, 10);
	snprintf(path, sizeof path, "%s/styles/01.png", dir);
	buf = slurp(path, &len);
	if ((ex = lb_png_decode(buf, len, 1u << 26, NULL, &err)) == NULL)
		die(path, &err);
	free(buf);
	if ((s = lb_image_new(ex->w, ex->h, 3, &err)) == NULL)
		die("exemplar", &err);
	for (size_t i = 0; i < (size_t)ex->w * ex->h; i++)
		for (int c = 0; c < 3; c++)
			s->px[i * 3 + c] = ex->px[i * ex->c + (ex->c >= 3 ? c : 0)];
	if ((sphere = lb_guide_sphere(s->w, s->h, &err)) == NULL)
		die("sphere", &err);
	if ((sp = lb_styleblit_src_new(s, sphere, &err)) == NULL)
		die("lb_styleblit_src_new", &err);
	maps = calloc((size_t)frames, sizeof *maps);
	for (int f = 0; f < frames; f++) {
		snprintf(path, sizeof path, "%s/golem/golem.%03d.png", dir, f + 1);
		buf = slurp(path, &len);
		maps[f] = lb_png_decode_guide(buf, len, 1u << 26, NULL, NULL, &err);
		if (maps[f] == NULL)
			die(path, &err);
		free(buf);
	}
	rgb = malloc(sizeof(float) * 3 * (size_t)maps[0]->w * maps[0]->h);
	chunk = malloc(sizeof(int32_t) * (size_t)maps[0]->w * maps[0]->h);
	t = malloc(sizeof(double) * (size_t)frames);
	med = malloc(sizeof(double) * (size_t)runs);
	for (int r = 0; r < runs; r++) {
		for (int f = 0; f < frames; f++) {
			double t0 = bench_thread_cpu();

			if (lb_styleblit_run(sp, NULL, maps[f], maps[f]->n,
					     &spec, rgb, NULL, &err) < 0)
				die("lb_styleblit_run", &err);
			t[f] = bench_thread_cpu() - t0;
		}
		med[r] = bench_median(t, frames, NULL, NULL);
	}
	/* untimed: the frames once more, with their chunk ids, for the hash */
	for (int f = 0; f < frames; f++) {
		size_t npx = (size_t)maps[f]->w * maps[f]->h;

		if (lb_styleblit(s, sphere, maps[f], maps[f]->n, &spec, rgb,
				 chunk, &err) < 0)
			die("lb_styleblit", &err);
		hash = fnv(hash, rgb, sizeof(float) * 3 * npx);
		hash = fnv(hash, chunk, sizeof(int32_t) * npx);
	}
	{
		double lo, hi, m = bench_median(med, runs, &lo, &hi);

		printf("styleblit %dx%d, %d frames x %d runs: median %.2f ms CPU "
		       "(runs %.2f..%.2f), frames' hash %016llx\n",
		       maps[0]->w, maps[0]->h, frames, runs, 1e3 * m, 1e3 * lo,
		       1e3 * hi, (unsigned long long)hash);
	}
	return 0;
}
