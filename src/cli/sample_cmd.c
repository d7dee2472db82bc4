/* `litblit sample` writes the built-in sample's files (exemplar, normal
 * map(s), job documents) for users who want files to start from; `litblit
 * demo` writes them and renders the sample job, so a fresh install shows
 * the method with no downloads. */
#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli/cli.h"
#include "cli/inputs.h"
#include "cli/parse.h"
#include "cli/render.h"
#include "cli/report.h"
#include "core/sample.h"
#include "core/spec.h"
#include "io/file.h"
#include "io/job.h"
#include "io/png.h"

#define SAMPLE_VIEW_DEG 30.0	/* a sequence turns from -30 to +30 degrees */

/* Encode and write; prints the error naming the file. 0 or LB_EXIT_FAIL. */
static int
write_png(const char *path, const lb_image *img, int depth)
{
	lb_error err;
	lb_raster *r;
	int rc;

	lb_error_clear(&err);
	r = lb_raster_from_image(img, depth, &err);
	if (r == NULL)
		lb_error_name_file(&err, path, LB_PATH_QUOTED);
	rc = r == NULL ? -1 :
	     lb_png_write_file(path, r, LB_PNG_DEFAULT_LEVEL, &err);
	lb_raster_free(r);
	if (rc < 0) {
		lb_cli_err("%s", err.msg);
		return LB_EXIT_FAIL;
	}
	return 0;
}

static int
check_img(lb_image *img, const lb_error *err)
{
	if (img != NULL)
		return 0;
	lb_cli_err("built-in sample: %s", err->msg);
	return err->code == LB_EINVAL || err->code == LB_ELIMIT ?
	       LB_EXIT_USAGE : LB_EXIT_FAIL;
}

static int
write_exemplar(const char *path, int size)
{
	lb_error err;
	lb_image *img;
	int st;

	lb_error_clear(&err);
	img = lb_sample_exemplar(size, LB_SAMPLE_SEED, &err);
	if ((st = check_img(img, &err)) != 0)
		return st;
	st = write_png(path, img, 8);
	lb_image_free(img);
	return st;
}

/* Normal maps are data: 16 bits keep their precision. */
static int
write_normals(const char *path, int size, double view_deg)
{
	lb_error err;
	lb_image *img;
	int st;

	lb_error_clear(&err);
	img = lb_sample_normals(size, size, view_deg, &err);
	if ((st = check_img(img, &err)) != 0)
		return st;
	st = write_png(path, img, 16);
	lb_image_free(img);
	return st;
}

/* Write a job document referencing `exemplar` and the `n` maps by the
 * relative names given (the job file sits beside them). */
static int
write_job(const char *path, const char *exemplar, char *const *normals, int n,
	  int frames, unsigned layers)
{
	lb_spec spec;
	lb_error err;
	json_t *doc = NULL;
	char *text = NULL;
	int st = LB_EXIT_FAIL;

	lb_spec_init(&spec);
	lb_error_clear(&err);
	spec.exemplar = strdup(exemplar);
	spec.normals = calloc((size_t)n, sizeof *spec.normals);
	if (spec.exemplar == NULL || spec.normals == NULL)
		goto nomem;
	for (; spec.n_normals < n; spec.n_normals++) {
		spec.normals[spec.n_normals] = strdup(normals[spec.n_normals]);
		if (spec.normals[spec.n_normals] == NULL)
			goto nomem;
	}
	if (frames > 0 && lb_param_set(&spec, lb_param_find("frames"), frames,
				       &err) < 0) {
		lb_cli_err("%s", err.msg);
		goto out;
	}
	if (layers != 0)
		spec.layers = layers;
	doc = lb_job_to_json(&spec);
	/* the table's short decimals print exactly at 15 digits */
	text = doc != NULL ?
	       json_dumps(doc, JSON_INDENT(2) | JSON_REAL_PRECISION(15)) : NULL;
	if (text == NULL)
		goto nomem;
	{
		size_t len = strlen(text);
		char *t = realloc(text, len + 2);

		if (t == NULL)
			goto nomem;
		text = t;
		text[len] = '\n';
		text[len + 1] = '\0';
	}
	if (lb_file_write_atomic(path, text, strlen(text), &err) < 0) {
		lb_cli_err("%s", err.msg);
		goto out;
	}
	st = 0;
	goto out;
nomem:
	lb_cli_err("cannot write '%s': out of memory", path);
out:
	free(text);
	json_decref(doc);
	lb_spec_free(&spec);
	return st;
}

static int
make_dir(const char *dir)
{
	lb_error err;

	lb_error_clear(&err);
	if (lb_file_mkdir_p(dir, 0777, "output folder", &err) < 0) {
		lb_cli_err("%s", err.msg);
		return LB_EXIT_FAIL;
	}
	return 0;
}

/* DIR/name, printed as written. */
static char *
in_dir(const char *dir, const char *name)
{
	char *p = lb_cli_path_join(dir, name);

	if (p == NULL)
		lb_cli_err("out of memory");
	return p;
}

/* The sequence's maps normals_000.png ... and sequence.json. */
static int
write_sequence(const char *dir, int size, int frames)
{
	char **names = calloc((size_t)frames, sizeof *names);
	int digits = 3, st = 0;
	char *path = NULL;

	for (int v = frames - 1; v >= 1000; v /= 10)
		digits++;
	if (names == NULL) {
		lb_cli_err("out of memory");
		return LB_EXIT_FAIL;
	}
	for (int i = 0; i < frames && st == 0; i++) {
		char name[64];
		double t = frames > 1 ? (double)i / (frames - 1) : 0.5;

		int r = snprintf(name, sizeof name, "normals_%0*d.png", digits, i);

		names[i] = r > 0 && (size_t)r < sizeof name ? strdup(name) : NULL;
		path = names[i] ? in_dir(dir, name) : NULL;
		if (path == NULL) {
			st = LB_EXIT_FAIL;
			break;
		}
		st = write_normals(path, size,
				   -SAMPLE_VIEW_DEG + 2 * SAMPLE_VIEW_DEG * t);
		if (st == 0)
			printf("wrote %s\n", path);
		free(path);
		path = NULL;
	}
	if (st == 0 && (path = in_dir(dir, "sequence.json")) == NULL)
		st = LB_EXIT_FAIL;
	if (st == 0)
		st = write_job(path, "exemplar.png", names, frames, frames, 0);
	if (st == 0)
		printf("wrote %s\n", path);
	free(path);
	for (int i = 0; i < frames; i++)
		free(names[i]);
	free(names);
	return st;
}

/* exemplar.png, normals.png, job.json in `dir`. */
static int
write_sample(const char *dir, int size, int frames, unsigned layers,
	     int verbose)
{
	char *normals_name = "normals.png";
	char *ex = in_dir(dir, "exemplar.png"), *nm = in_dir(dir, normals_name);
	char *job = in_dir(dir, "job.json");
	int st = ex && nm && job ? make_dir(dir) : LB_EXIT_FAIL;

	if (st == 0 && (st = write_exemplar(ex, size)) == 0 && verbose)
		printf("wrote %s\n", ex);
	if (st == 0 && (st = write_normals(nm, size, 0.0)) == 0 && verbose)
		printf("wrote %s\n", nm);
	if (st == 0 &&
	    (st = write_job(job, "exemplar.png", &normals_name, 1, frames,
			    layers)) == 0 && verbose)
		printf("wrote %s\n", job);
	free(ex);
	free(nm);
	free(job);
	return st;
}

static void
sample_help(void)
{
	printf("Usage: litblit sample -o DIR [--size N] [--frames N]\n"
	       "Write the built-in sample: DIR/exemplar.png (a painted lit sphere,\n"
	       "RGBA 8-bit), DIR/normals.png (a procedural shape's normal map, RGBA\n"
	       "16-bit) and DIR/job.json (a rotation job using them).\n"
	       "\n"
	       "  -o, --out DIR     folder to write into, created with its parents (required)\n"
	       "      --size N      exemplar and normal-map size in pixels (default: %d)\n"
	       "      --frames N    also write a view-transition sequence of N maps,\n"
	       "                    normals_000.png ... (view from %g to %g degrees),\n"
	       "                    and DIR/sequence.json rendering it (default: 1 = none)\n"
	       "  -h, --help        show this help and exit\n",
	       LB_SAMPLE_SIZE, -SAMPLE_VIEW_DEG, SAMPLE_VIEW_DEG);
}

int
lb_cli_sample_main(int argc, char **argv)
{
	static const struct option opts[] = {
		{ "out", required_argument, NULL, 'o' },
		{ "size", required_argument, NULL, 's' },
		{ "frames", required_argument, NULL, 'f' },
		{ "help", no_argument, NULL, 'h' },
		{ NULL, 0, NULL, 0 }
	};
	const char *dir = NULL;
	int size = LB_SAMPLE_SIZE, frames = 1, c, st;

	optind = 1;
	opterr = 0;
	while ((c = getopt_long(argc, argv, ":o:h", opts, NULL)) != -1) {
		switch (c) {
		case 'o':
			dir = optarg;
			break;
		case 's':
			if (lb_cli_parse_int("size", optarg, 8, 4096, &size) !=
			    LB_CLI_CONTINUE)
				return LB_EXIT_USAGE;
			break;
		case 'f':
			if (lb_cli_parse_int("frames", optarg, 1, 10000, &frames) !=
			    LB_CLI_CONTINUE)
				return LB_EXIT_USAGE;
			break;
		case 'h':
			sample_help();
			return LB_EXIT_OK;
		default:
			return lb_cli_bad_option("sample", c, argv);
		}
	}
	if (optind < argc) {
		lb_cli_err("sample: unexpected argument '%s'", argv[optind]);
		return LB_EXIT_USAGE;
	}
	if (dir == NULL) {
		lb_cli_err("sample: -o DIR is required (the folder to write into)");
		return LB_EXIT_USAGE;
	}
	st = write_sample(dir, size, 0, 0, 1);
	if (st == 0 && frames > 1)
		st = write_sequence(dir, size, frames);
	return st;
}

static void
demo_help(void)
{
	printf("Usage: litblit demo [-o DIR] [--threads N] [--progress MODE]\n"
	       "Write the built-in sample into DIR/sample/ (exemplar.png, normals.png,\n"
	       "job.json: %d frames, default lighting, layers final, base, detail and\n"
	       "clusters) and render it into DIR (frames are always re-rendered).\n"
	       "\n"
	       "  -o, --out DIR        output folder (default: %s)\n"
	       "      --threads N      frames rendered in parallel (default: all cores)\n"
	       "      --progress MODE  auto, bar, plain or none (default: auto)\n"
	       "  -h, --help           show this help and exit\n",
	       LB_SAMPLE_FRAMES, LB_CLI_DEFAULT_OUT);
}

int
lb_cli_demo_main(int argc, char **argv)
{
	static const struct option opts[] = {
		{ "out", required_argument, NULL, 'o' },
		{ "threads", required_argument, NULL, 't' },
		{ "progress", required_argument, NULL, 'p' },
		{ "help", no_argument, NULL, 'h' },
		{ NULL, 0, NULL, 0 }
	};
	const char *dir = LB_CLI_DEFAULT_OUT, *threads = NULL, *progress = NULL;
	char *sdir = NULL, *job = NULL;
	char *rargv[12];
	int rargc = 0, c, st, digits, ignored;
	lb_progress_mode pm;

	optind = 1;
	opterr = 0;
	while ((c = getopt_long(argc, argv, ":o:h", opts, NULL)) != -1) {
		switch (c) {
		case 'o':
			dir = optarg;
			break;
		case 't':
			if (lb_cli_parse_threads(optarg, &ignored) != LB_CLI_CONTINUE)
				return LB_EXIT_USAGE;
			threads = optarg;
			break;
		case 'p':
			if (lb_cli_parse_progress(optarg, &pm) != LB_CLI_CONTINUE)
				return LB_EXIT_USAGE;
			progress = optarg;
			break;
		case 'h':
			demo_help();
			return LB_EXIT_OK;
		default:
			return lb_cli_bad_option("demo", c, argv);
		}
	}
	if (optind < argc) {
		lb_cli_err("demo: unexpected argument '%s'", argv[optind]);
		return LB_EXIT_USAGE;
	}
	sdir = in_dir(dir, "sample");
	job = sdir ? in_dir(sdir, "job.json") : NULL;
	if (job == NULL) {
		st = LB_EXIT_FAIL;
		goto out;
	}
	st = write_sample(sdir, LB_SAMPLE_SIZE, LB_SAMPLE_FRAMES,
			  LB_SAMPLE_LAYERS, 0);
	if (st != 0)
		goto out;

	/* the sample job goes through `render` like any job file */
	rargv[rargc++] = "render";
	rargv[rargc++] = job;
	rargv[rargc++] = "-o";
	rargv[rargc++] = (char *)dir;
	rargv[rargc++] = "--overwrite";
	if (threads != NULL) {
		rargv[rargc++] = "--threads";
		rargv[rargc++] = (char *)threads;
	}
	if (progress != NULL) {
		rargv[rargc++] = "--progress";
		rargv[rargc++] = (char *)progress;
	}
	rargv[rargc] = NULL;
	st = lb_cli_render_main(rargc, rargv);
	if (st == 0) {
		digits = lb_cli_frame_digits(LB_SAMPLE_FRAMES);
		printf("litblit: %d frames in %s (frame_%0*d.png ... frame_%0*d.png)\n",
		       LB_SAMPLE_FRAMES, dir, digits, 0, digits, LB_SAMPLE_FRAMES - 1);
	}
out:
	free(sdir);
	free(job);
	return st;
}
