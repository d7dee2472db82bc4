/* `litblit render [JOB.json] [flags]` (and `demo`, through it): the job
 * from the file and flags (options.c), then --dump-job, or the frames
 * (render.c) and --animation's file (encode.c). */
#include "config.h"

#include <stdio.h>
#include <stdlib.h>

#include "cli/cli.h"
#include "cli/encode.h"
#include "cli/help.h"
#include "cli/options.h"
#include "cli/render.h"
#include "cli/report.h"
#include "io/job.h"

static int
dump_job(const lb_spec *spec)
{
	json_t *doc = lb_job_to_json(spec);
	char *text = doc != NULL ? json_dumps(doc, JSON_INDENT(2)) : NULL;

	json_decref(doc);
	if (text == NULL) {
		lb_cli_err("cannot write the job document: out of memory");
		return LB_EXIT_FAIL;
	}
	puts(text);
	free(text);
	return fflush(stdout) == 0 ? LB_EXIT_OK : LB_EXIT_FAIL;
}

/* --animation: the final layer's frames of the whole job, read back from
 * the output folder (rendered now or skipped as present). */
static int
write_animation(const lb_cli_render_args *a)
{
	int n = a->spec.frames, digits = lb_cli_frame_digits(n), st;
	char **paths = calloc((size_t)n, sizeof *paths);

	for (int f = 0; paths != NULL && f < n; f++)
		if ((paths[f] = lb_cli_layer_path(a->run.out_dir, LB_LAYER_FINAL,
						  f, digits)) == NULL) {
			for (int i = 0; i < f; i++)
				free(paths[i]);
			free(paths);
			paths = NULL;
		}
	if (paths == NULL) {
		lb_cli_err("out of memory");
		return LB_EXIT_FAIL;
	}
	st = lb_cli_write_animation(paths, n, a->animation, &a->anim);
	for (int f = 0; f < n; f++)
		free(paths[f]);
	free(paths);
	return st;
}

static const lb_cli_cmd render_cmd = {
	"render", lb_cli_render_flags, lb_cli_render_help, LB_CLI_DEFAULT_OUT
};

int
lb_cli_render_main(int argc, char **argv)
{
	lb_cli_render_args a;
	int st = lb_cli_job_parse(&render_cmd, argc, argv, &a);

	if (st == LB_CLI_CONTINUE)
		st = a.dump_job ? dump_job(&a.spec) : lb_cli_render(&a.spec, &a.run);
	if (st == LB_EXIT_OK && !a.dump_job && a.animation != NULL)
		st = write_animation(&a);
	lb_cli_render_args_free(&a);
	return st;
}
