/* `litblit preview JOB.json`: one frame of a job at a reduced size, the
 * way litblitd's POST /api/v1/preview makes it (core/preview.h), for a
 * quick look before a full render. */
#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli/cli.h"
#include "cli/inputs.h"
#include "cli/options.h"
#include "core/clock.h"
#include "core/preview.h"
#include "io/png.h"

static void
usage(FILE *f)
{
	fprintf(f,
		"Usage: litblit preview JOB.json [--frame N] [--size S] [-o FILE.png]\n"
		"Render frame N (0-based, default 0) of the job at S pixels on its\n"
		"longer side (%d..%d, default %d): the normal map made smaller and the\n"
		"exemplar by the same factor, so the strokes keep their size relative\n"
		"to the figure; the final layer only. Default output: preview.png.\n",
		LB_PREVIEW_MIN_SIZE, LB_PREVIEW_MAX_SIZE, LB_PREVIEW_DEFAULT_SIZE);
}

/* The exit status for err, printed. */
static int
fail(const lb_error *err)
{
	lb_cli_err("%s", err->msg);
	return err->code == LB_EINVAL || err->code == LB_ELIMIT ||
	       err->code == LB_EFORMAT ? LB_EXIT_USAGE : LB_EXIT_FAIL;
}

int
lb_cli_preview_main(int argc, char **argv)
{
	static const struct option opts[] = {
		{ "frame", required_argument, NULL, 'f' },
		{ "size", required_argument, NULL, 's' },
		{ "output", required_argument, NULL, 'o' },
		{ "help", no_argument, NULL, 'h' },
		{ NULL, 0, NULL, 0 }
	};
	const char *out = "preview.png";
	int frame = 0, size = LB_PREVIEW_DEFAULT_SIZE, opt, st, w, h;
	lb_image *ex = NULL;
	lb_guide *map = NULL, *map0 = NULL;
	lb_preview *pv = NULL;
	lb_raster *r = NULL;
	lb_spec spec;
	lb_error err;
	double t0, t1, t2;

	lb_spec_init(&spec);
	lb_error_clear(&err);
	optind = 1;
	while ((opt = getopt_long(argc, argv, "f:s:o:h", opts, NULL)) != -1) {
		switch (opt) {
		case 'f':
			if ((st = lb_cli_parse_int("frame", optarg, 0, 9999,
						   &frame)) != LB_CLI_CONTINUE)
				return st;
			break;
		case 's':
			if ((st = lb_cli_parse_int("size", optarg,
						   LB_PREVIEW_MIN_SIZE,
						   LB_PREVIEW_MAX_SIZE,
						   &size)) != LB_CLI_CONTINUE)
				return st;
			break;
		case 'o':
			out = optarg;
			break;
		case 'h':
			usage(stdout);
			return LB_EXIT_OK;
		default:
			return lb_cli_bad_option("preview", opt, argv);
		}
	}
	if (optind != argc - 1) {
		lb_cli_err("preview: give one job file (see litblit preview --help)");
		return LB_EXIT_USAGE;
	}
	if ((st = lb_cli_load_job(&spec, argv[optind])) != LB_CLI_CONTINUE)
		return st;
	if (frame >= spec.frames) {
		lb_cli_err("--frame: %d is outside the job's frames 0..%d", frame,
			   spec.frames - 1);
		lb_spec_free(&spec);
		return LB_EXIT_USAGE;
	}
	t0 = lb_clock_mono();
	st = LB_EXIT_FAIL;
	if ((ex = lb_cli_load_exemplar(spec.exemplar, &err)) == NULL ||
	    (map = lb_cli_load_map(&spec, spec.n_normals > 1 ? frame : 0,
				   &err)) == NULL ||
	    (spec.n_normals > 1 && spec.n_position > 0 && frame > 0 &&
	     (map0 = lb_cli_load_map(&spec, 0, &err)) == NULL)) {
		st = fail(&err);
		goto out;
	}
	t1 = lb_clock_mono();
	if ((pv = lb_preview_new(&spec, ex, map,
				 map0 != NULL ? map0 : spec.n_position > 0 &&
				 spec.n_normals > 1 ? map : NULL,
				 size, &err)) == NULL ||
	    lb_preview_render(pv, &spec, frame, &r, &err) < 0) {
		st = fail(&err);
		goto out;
	}
	t2 = lb_clock_mono();
	if (lb_png_write_file(out, r, 1, &err) < 0) {
		st = fail(&err);
		goto out;
	}
	lb_preview_size(pv, &w, &h);
	printf("litblit: frame %d at %dx%d in %.1f ms (inputs read in %.1f ms) -> %s\n",
	       frame, w, h, (t2 - t1) * 1e3, (t1 - t0) * 1e3, out);
	st = LB_EXIT_OK;
out:
	lb_raster_free(r);
	lb_preview_free(pv);
	lb_guide_free(map);
	lb_guide_free(map0);
	lb_image_free(ex);
	lb_spec_free(&spec);
	return st;
}
