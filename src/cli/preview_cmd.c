/* `litblit preview [JOB.json] [flags]`: one frame of a job at a reduced
 * size, the way litblitd's POST /api/v1/preview makes it (core/preview.h),
 * for a quick look before a full render. The job comes from a file and
 * render's job flags (options.c, the Inputs and Method groups). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli/cli.h"
#include "cli/help.h"
#include "cli/inputs.h"
#include "cli/options.h"
#include "cli/render.h"
#include "cli/report.h"
#include "core/clock.h"
#include "core/preview.h"
#include "io/png.h"

static const lb_cli_cmd preview_cmd = {
	"preview", lb_cli_preview_flags, lb_cli_preview_help, "preview.png"
};

/* The exit status for err, printed. */
static int
fail(const lb_error *err)
{
	lb_cli_err_report(err);
	return err->code == LB_EINVAL || err->code == LB_ELIMIT ||
	       err->code == LB_EFORMAT ? LB_EXIT_USAGE : LB_EXIT_FAIL;
}

int
lb_cli_preview_main(int argc, char **argv)
{
	lb_cli_render_args a;
	const char *out;
	int frame, size, st, w, h;
	lb_image *ex = NULL;
	lb_guide *map = NULL, *map0 = NULL, *exn = NULL;
	lb_preview *pv = NULL;
	lb_raster *r = NULL;
	lb_spec spec;
	lb_error err;
	double t0, t1, t2;

	/* the job as render reads it: a file, flags, or both */
	st = lb_cli_job_parse(&preview_cmd, argc, argv, &a);
	spec = a.spec;
	if (st != LB_CLI_CONTINUE) {
		lb_spec_free(&spec);
		return st;
	}
	out = a.run.out_dir;
	frame = a.frame;
	size = a.size;
	lb_error_clear(&err);
	if (frame >= spec.frames) {
		lb_cli_err("--frame: %d is outside the job's frames 0..%d", frame,
			   spec.frames - 1);
		lb_spec_free(&spec);
		return LB_EXIT_USAGE;
	}
	t0 = lb_clock_mono();
	st = LB_EXIT_FAIL;
	if ((ex = lb_cli_load_exemplar(spec.exemplar, &err)) == NULL ||
	    (spec.exemplar_normals != NULL &&
	     (exn = lb_cli_load_exemplar_normals(&spec, &err)) == NULL) ||
	    (map = lb_cli_load_map(&spec, spec.n_normals > 1 ? frame : 0,
				   &err)) == NULL ||
	    (spec.n_normals > 1 && spec.n_position > 0 && frame > 0 &&
	     (map0 = lb_cli_load_map(&spec, 0, &err)) == NULL)) {
		st = fail(&err);
		goto out;
	}
	t1 = lb_clock_mono();
	lb_cli_warn_exemplar_normals(&spec, exn);
	if ((pv = lb_preview_new_exn(&spec, ex, exn, map,
				     map0 != NULL ? map0 : spec.n_position > 0 &&
				     spec.n_normals > 1 ? map : NULL,
				     size, NULL, &err)) == NULL ||
	    lb_preview_render(pv, &spec, frame, &r, &err) < 0) {
		lb_cli_exemplar_normals_error(&spec, &err);
		st = fail(&err);
		goto out;
	}
	t2 = lb_clock_mono();
	/* as render says it for the same job and frame: a one-map job's
	 * map is frame 0's */
	lb_cli_warn_coverage(&spec, lb_preview_plan(pv),
			     spec.n_normals > 1 ? frame : 0, map);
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
	lb_guide_free(exn);
	lb_image_free(ex);
	lb_spec_free(&spec);
	return st;
}
