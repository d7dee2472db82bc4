/* Benchmark of the styleblit transfer alone (core/styleblit.h; not a
 * pass/fail test): this thread's CPU time of lb_styleblit per frame, so a
 * shared machine's load does not enter the figure as it does bench's
 * wall-clock "transfer" column. Frames are the golem maps of
 * DIR/golem/golem.NNN.png (the first `frames`), the exemplar
 * DIR/styles/01.png (as 3 float channels), the source guide the plain
 * sphere's, the spec lb_spec_init's. Prints the median and the range of
 * the per-frame medians over `runs` runs, and a checksum of the last
 * frame's colours (same inputs, same sum).
 * Usage: styleblit_bench DIR [frames (8)] [runs (5)] [threshold] [radius] */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "core/guide.h"
#include "core/image.h"
#include "core/spec.h"
#include "core/styleblit.h"
#include "io/png.h"

static int
cmp_double(const void *a, const void *b)
{
	double x = *(const double *)a, y = *(const double *)b;

	return (x > y) - (x < y);
}

static double
median(double *v, int n)
{
	qsort(v, (size_t)n, sizeof(double), cmp_double);
	return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

static double
cpu_now(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
	return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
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
	unsigned char *buf;
	size_t len;
	float *rgb;
	double *t, *med, sum = 0.0;

	if (frames < 1 || runs < 1)
		return 2;
	lb_spec_init(&spec);
	spec.mode = LB_MODE_STYLEBLIT;
	if (argc > 4)
		spec.threshold = atof(argv[4]);
	if (argc > 5)
		spec.blend_radius = atoi(argv[5]);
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
	t = malloc(sizeof(double) * (size_t)frames);
	med = malloc(sizeof(double) * (size_t)runs);
	for (int r = 0; r < runs; r++) {
		for (int f = 0; f < frames; f++) {
			double t0 = cpu_now();

			if (lb_styleblit(s, sphere, maps[f], maps[f]->n, &spec,
					 rgb, NULL, &err) < 0)
				die("lb_styleblit", &err);
			t[f] = cpu_now() - t0;
		}
		med[r] = median(t, frames);
	}
	for (size_t i = 0; i < (size_t)3 * maps[0]->w * maps[0]->h; i++)
		sum += rgb[i];
	{
		double lo = med[0], hi = med[0];

		for (int r = 1; r < runs; r++) {
			lo = med[r] < lo ? med[r] : lo;
			hi = med[r] > hi ? med[r] : hi;
		}
		printf("styleblit %dx%d, %d frames x %d runs: median %.2f ms CPU "
		       "(runs %.2f..%.2f), checksum %.6f\n",
		       maps[0]->w, maps[0]->h, frames, runs,
		       1e3 * median(med, runs), 1e3 * lo, 1e3 * hi, sum);
	}
	return 0;
}
