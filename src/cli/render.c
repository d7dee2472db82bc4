/* `litblit render`: the plan is prepared once (core/prepare.c: the exemplar
 * and the map on two threads), then pool workers render frames
 * independently (a frame depends only on the job and its index, so the
 * bytes do not depend on the thread count or the range), each writing its
 * layers atomically. The output folder belongs to one job: its manifest
 * (io/manifest.h, DIR/litblit.json) records the job's fingerprint, and a
 * folder of another job's frames is refused unless --overwrite. Frames of
 * the same job whose files are already present and valid are skipped
 * unless --overwrite: the render-farm contract, where a re-queued task
 * must not redo finished frames. */
#include "cli/render.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "cli/cli.h"
#include "cli/inputs.h"
#include "cli/options.h"
#include "cli/pool.h"
#include "cli/report.h"
#include "core/plan.h"
#include "io/file.h"
#include "io/job.h"
#include "io/manifest.h"
#include "io/png.h"
#include "core/prepare.h"

int
lb_cli_frame_digits(int frames)
{
	int d = 1;

	for (int v = frames > 0 ? frames - 1 : 0; v >= 10; v /= 10)
		d++;
	return d < 4 ? 4 : d;
}

char *
lb_cli_layer_path(const char *dir, lb_layer l, int f, int digits)
{
	const char *stem = l == LB_LAYER_FINAL ? "frame" : lb_layer_name(l);
	size_t dl = strlen(dir), n = dl + strlen(stem) + (size_t)digits + 24;
	const char *sep = dl > 0 && dir[dl - 1] == '/' ? "" : "/";
	char *s = malloc(n);
	int r;

	if (s == NULL)
		return NULL;
	r = snprintf(s, n, "%s%s%s_%0*d.png", dir, sep, stem, digits, f);
	if (r < 0 || (size_t)r >= n) {
		free(s);
		return NULL;
	}
	return s;
}

/* Exit status for an error from the core: bad input data or job values are
 * the user's to fix (2), the rest is a failure (1). */
static int
status_of(const lb_error *err)
{
	switch (err->code) {
	case LB_EINVAL:
	case LB_EFORMAT:
	case LB_ELIMIT:
		return LB_EXIT_USAGE;
	default:
		return LB_EXIT_FAIL;
	}
}

/* Exit status for an input that cannot be read or decoded: the job names a
 * file that is missing or is no valid PNG (2), unless memory ran out (1). */
static int
input_status(const lb_error *err)
{
	return err->code == LB_ENOMEM || err->code == LB_EINTERNAL ?
	       LB_EXIT_FAIL : LB_EXIT_USAGE;
}

typedef struct render_ctx {
	const lb_spec *spec;
	const lb_cli_run *run;
	const lb_plan *plan;
	int sequence;
	int map_w, map_h;	/* target size of a one-map job */
	int digits;
	lb_progress prog;
} render_ctx;

/* 1 when every file exists and decodes as a w x h PNG (checked through
 * IEND as a decode would, without a frame-sized image). */
static int
frame_present(char *const *paths, int w, int h)
{
	for (int l = 0; l < LB_NLAYERS; l++) {
		lb_png_info info;
		unsigned char *buf;
		size_t len;
		int ok;

		if (paths[l] == NULL)
			continue;
		if (!lb_cli_file_exists(paths[l]) ||
		    lb_file_read(paths[l], (size_t)1 << 30, &buf, &len, NULL) < 0)
			return 0;
		ok = lb_png_verify(buf, len, 0, &info, NULL) == 0 &&
		     info.w == w && info.h == h;
		free(buf);
		if (!ok)
			return 0;
	}
	return 1;
}

/* Write every requested layer; 0 or LB_EXIT_FAIL with err. */
static int
write_layers(const render_ctx *c, const lb_frame *fr, char *const *paths,
	     lb_error *err)
{
	for (int l = 0; l < LB_NLAYERS; l++) {
		if (paths[l] == NULL)
			continue;
		if (fr->layer[l] == NULL) {
			lb_error_set(err, LB_EINTERNAL, NULL,
				     "the renderer produced no '%s' layer",
				     lb_layer_name((lb_layer)l));
			return LB_EXIT_FAIL;
		}
		if (lb_png_write_file(paths[l], fr->layer[l],
				      c->spec->compression, err) < 0)
			return LB_EXIT_FAIL;
	}
	return 0;
}

/* Say on stderr what lb_guide_conventions finds wrong with map `map`
 * (decoded into g), naming the key to change; the frame still renders. */
static void
warn_conventions(const lb_spec *spec, int map, const lb_guide *g)
{
	char text[2 * LB_GUIDE_WARNING_MAX], *line, *next;

	lb_cli_warn_inputs(spec, NULL, map, g);	/* what it holds */
	if (lb_guide_warning(lb_guide_conventions(g), spec, text, sizeof text) == 0)
		return;
	for (line = text; line != NULL; line = next) {
		next = strchr(line, '\n');
		if (next != NULL)
			*next++ = '\0';
		lb_cli_err("warning: %s: %s", spec->normals[map], line);
	}
}

void
lb_cli_warn_coverage(const lb_spec *spec, const lb_plan *plan, int f,
		     const lb_guide *map)
{
	char what[32], text[LB_ERROR_MSG_MAX];

	if (spec->exemplar_normals == NULL)
		return;
	snprintf(what, sizeof what, "frame %d", f);
	if (lb_plan_coverage_warning(plan, map, what, text, sizeof text))
		lb_cli_err("warning: exemplar_normals: %s", text);
}

/* The pool's work: one frame, from the skip check to the Saved line. */
static int
render_frame(void *vctx, int f, lb_error *err)
{
	render_ctx *c = vctx;
	const lb_spec *spec = c->spec;
	char *paths[LB_NLAYERS] = { NULL };
	const char *shown = NULL;
	lb_guide *map = NULL;
	lb_frame fr;
	int st = 0, w = c->map_w, h = c->map_h;

	for (int l = 0; l < LB_NLAYERS; l++) {
		if (!(spec->layers & LB_LAYER_BIT(l)))
			continue;
		paths[l] = lb_cli_layer_path(c->run->out_dir, (lb_layer)l, f,
					     c->digits);
		if (paths[l] == NULL) {
			lb_error_nomem(err, "path");
			st = LB_EXIT_FAIL;
			goto out;
		}
		if (shown == NULL)
			shown = paths[l];	/* final comes first */
	}
	if (!c->run->overwrite) {
		if (c->sequence &&
		    lb_cli_map_size(spec->normals[f], spec->layer, &w, &h, err) < 0) {
			st = input_status(err);
			goto out;
		}
		if (frame_present(paths, w, h)) {
			lb_progress_skipped(&c->prog, shown);
			goto out;
		}
	}
	if (c->sequence) {
		/* the pool's threads that have no frame (a range shorter
		 * than --threads: a farm task of one frame) decode the map's
		 * chunks with this one, no more of them than there are
		 * cores; the guide is the same at any count */
		int nt = 1 + lb_pool_spare(), cores = lb_cli_default_threads();

		map = lb_cli_load_map_threads(spec, f, nt < cores ? nt : cores, err);
		if (map == NULL) {
			st = input_status(err);
			goto out;
		}
		if (f == 0)
			warn_conventions(spec, 0, map);
		/* a sequence's first frame stands for its maps */
		if (f == c->run->first)
			lb_cli_warn_coverage(spec, c->plan, f, map);
	}
	memset(&fr, 0, sizeof fr);
	if (lb_plan_render(c->plan, f, map, &fr, err) < 0) {
		st = status_of(err);
		goto out;
	}
	st = write_layers(c, &fr, paths, err);
	lb_frame_release(&fr);
	if (st == 0)
		lb_progress_saved(&c->prog, shown);
out:
	lb_guide_free(map);
	for (int l = 0; l < LB_NLAYERS; l++)
		free(paths[l]);
	return st;
}

/* For a sequence, every map of the range must be there before we start. */
static int
check_sequence(const lb_spec *spec, const lb_cli_run *run)
{
	for (int f = run->first; f <= run->last; f++)
		if (!lb_cli_file_exists(spec->normals[f])) {
			lb_cli_err("normals[%d]: no file '%s'", f,
				   spec->normals[f]);
			return LB_EXIT_USAGE;
		}
	return 0;
}

/* A usage error when -o, or a folder above it, is a file: the message
 * names it. LB_CLI_CONTINUE otherwise (mkdir -p reports the rest). */
static int
check_out_dir(const char *dir)
{
	size_t n = strlen(dir);
	char *p = strdup(dir);
	int st = LB_CLI_CONTINUE;

	if (p == NULL) {
		lb_cli_err("out of memory");
		return LB_EXIT_FAIL;
	}
	/* dir itself, then each parent: DIR/a/b, DIR/a, DIR */
	for (;;) {
		struct stat sb;

		while (n > 1 && p[n - 1] == '/')
			p[--n] = '\0';
		if (stat(p, &sb) == 0) {
			if (!S_ISDIR(sb.st_mode)) {
				if (strcmp(p, dir) == 0)
					lb_cli_err("output folder '%s': is a file, not a folder (give -o a folder)",
						   dir);
				else
					lb_cli_err("output folder '%s': '%s' is a file, not a folder",
						   dir, p);
				st = LB_EXIT_USAGE;
			}
			break;
		}
		while (n > 0 && p[n - 1] != '/')
			n--;
		if (n == 0)
			break;
		p[n] = '\0';
	}
	free(p);
	return st;
}

/* The output folder is this job's, or the render must not start: its
 * manifest is created, kept or (--overwrite) replaced. */
static int
claim_out_dir(const lb_spec *spec, const lb_cli_run *run)
{
	lb_error err;
	json_t *m;
	int rc;

	lb_error_clear(&err);
	m = lb_manifest_new(spec, &err);
	if (m == NULL) {
		lb_cli_err("%s", err.msg);
		return input_status(&err);
	}
	rc = lb_manifest_claim(run->out_dir, m, run->overwrite, &err);
	json_decref(m);
	if (rc == 0)
		return 0;
	if (err.code == LB_EINVAL) {
		lb_cli_err("%s; give --overwrite to re-render it with this job, or another -o",
			   err.msg);
		return LB_EXIT_USAGE;
	}
	lb_cli_err("%s", err.msg);
	return LB_EXIT_FAIL;
}

/* lb_prepare_plan's inputs for the CLI: the job's files, by path (ctx is
 * the spec). */
static lb_image *
read_exemplar(void *ctx, lb_error *err)
{
	const lb_spec *spec = ctx;

	return lb_cli_load_exemplar(spec->exemplar, err);
}

static lb_guide *
read_map0(void *ctx, lb_error *err)
{
	return lb_cli_load_map(ctx, 0, err);
}

static lb_guide *
read_exemplar_normals(void *ctx, lb_error *err)
{
	return lb_cli_load_exemplar_normals(ctx, err);
}

int
lb_cli_render(const lb_spec *spec, const lb_cli_run *run)
{
	render_ctx c;
	lb_plan *plan = NULL;
	lb_prepare_inputs in = {
		.ctx = (void *)spec, .exemplar = read_exemplar, .map = read_map0,
		.exemplar_normals = spec->exemplar_normals != NULL ?
				    read_exemplar_normals : NULL
	};
	lb_prepared prep;
	lb_error err;
	int st = LB_EXIT_OK, failed = -1;

	memset(&c, 0, sizeof c);
	memset(&prep, 0, sizeof prep);
	lb_error_clear(&err);
	c.spec = spec;
	c.run = run;
	c.sequence = spec->n_normals > 1;
	c.digits = lb_cli_frame_digits(spec->frames);

	plan = lb_plan_alloc(spec, &err);
	if (plan == NULL)
		goto fail;
	/* Both inputs are decoded and prepared, the map's half on a second
	 * thread when there is one; the errors are then reported in a fixed
	 * order: exemplar, map, output folder, then the preparation's. */
	(void)lb_prepare_plan(plan, run->threads, &in, &prep);
	lb_cli_warn_inputs(spec, prep.ex, 0, NULL);
	lb_cli_warn_exemplar_normals(spec, prep.exn);
	if (prep.map != NULL)
		warn_conventions(spec, 0, prep.map);
	if (prep.ex == NULL) {
		err = prep.ex_err;
		goto bad_input;
	}
	/* the exemplar's normal map that does not decode, or does not fit
	 * the exemplar, is the job's input to fix, before any folder */
	if (spec->exemplar_normals != NULL && prep.ex_rc < 0 &&
	    (prep.exn == NULL ||
	     prep.ex_err.field_id == LB_FIELD_ID(exemplar_normals))) {
		err = prep.ex_err;
		lb_cli_exemplar_normals_error(spec, &err);
		goto bad_input;
	}
	if (c.sequence) {
		if ((st = check_sequence(spec, run)) != 0)
			goto out;
		if (lb_cli_check_sizes(spec, run->first, run->last, &err) < 0)
			goto bad_input;
		/* surface clustering measures every frame in frame 0's box */
		if (spec->n_position > 0) {
			lb_guide *map0 = lb_cli_load_map(spec, 0, &err);

			if (map0 == NULL)
				goto bad_input;
			if (lb_plan_set_surface(plan, map0, &err) < 0) {
				lb_guide_free(map0);
				goto fail;
			}
			lb_guide_free(map0);
		}
	} else {
		if (prep.map == NULL) {
			err = prep.map_err;
			goto bad_input;
		}
		c.map_w = prep.map->w;
		c.map_h = prep.map->h;
	}
	/* the folder before the frames: an unwritable -o fails at once */
	if ((st = check_out_dir(run->out_dir)) != LB_CLI_CONTINUE)
		goto out;
	st = LB_EXIT_OK;
	if (lb_file_mkdir_p(run->out_dir, 0777, "output folder", &err) < 0) {
		lb_cli_err("%s", err.msg);
		st = LB_EXIT_FAIL;
		goto out;
	}
	if (prep.ex_rc < 0) {
		err = prep.ex_err;
		goto fail;
	}
	if (prep.map_rc < 0) {
		err = prep.map_err;
		goto fail;
	}
	if ((st = claim_out_dir(spec, run)) != 0)
		goto out;
	c.plan = plan;
	if (!c.sequence)
		lb_cli_warn_coverage(spec, plan, 0, prep.map);

	lb_progress_start(&c.prog, run->progress, run->last - run->first + 1);
	st = lb_pool_run(run->threads, run->first, run->last, render_frame, &c,
			 &err, &failed);
	lb_progress_end(&c.prog, st == 0, run->out_dir);
	if (st != 0) {
		char text[LB_ERROR_MSG_MAX + 64];

		lb_cli_err("frame %d: %s", failed,
			   lb_cli_err_text(&err, text, sizeof text));
	}
	goto out;
bad_input:
	lb_cli_err_report(&err);
	st = input_status(&err);
	goto out;
fail:
	lb_cli_err_report(&err);
	st = status_of(&err);
out:
	lb_plan_free(plan);
	lb_guide_free(prep.map);
	lb_guide_free(prep.exn);
	lb_image_free(prep.ex);
	return st;
}
