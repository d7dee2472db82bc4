/* Command-line flags of `litblit render`: the job file, flags that override
 * its fields (numbers through the lb_param_defs table, so messages and
 * defaults are the table's), and how to run. Parsers print their own
 * messages. */
#ifndef LB_CLI_OPTIONS_H
#define LB_CLI_OPTIONS_H

#include "cli/help.h"
#include "cli/render.h"
#include "core/spec.h"
#include "io/anim.h"

typedef struct lb_cli_render_args {
	lb_spec spec;		/* the effective job, checked */
	lb_cli_run run;		/* where and how to render */
	int dump_job;		/* print the job document and exit */
	const char *animation;	/* --animation FILE, or NULL */
	lb_anim_opts anim;	/* its format (from FILE), fps (the job's),
				 * --quality, --background */
	int frame, size;	/* preview's --frame and --size */
} lb_cli_render_args;

/* A command that takes a job from a file and flags: render, preview. */
typedef struct lb_cli_cmd {
	const char *name;			/* "render" */
	const lb_cli_flag *const *groups;	/* the fixed flags it takes */
	void (*help)(void);			/* -h, --help */
	const char *default_out;		/* run.out_dir without -o */
} lb_cli_cmd;

extern const lb_cli_cmd lb_cli_render_cmd, lb_cli_preview_cmd;

/* Parse the arguments of `cmd` (argv[0] is its name): read the job file
 * when given, apply the flags in order, check the result. Returns
 * LB_CLI_CONTINUE to go on, or an exit status after printing help, the
 * version or an error. `a` owns a spec afterwards in every case; free it
 * with lb_cli_render_args_free. */
int lb_cli_job_parse(const lb_cli_cmd *cmd, int argc, char **argv,
		     lb_cli_render_args *a);

/* lb_cli_job_parse for `litblit render`. */
int lb_cli_render_parse(int argc, char **argv, lb_cli_render_args *a);

void lb_cli_render_args_free(lb_cli_render_args *a);

/* Read and parse the job file `path` into spec, its references relative
 * to the file's folder: LB_CLI_CONTINUE, or the exit status with the
 * error printed (spec then lb_spec_init'ed). */
int lb_cli_load_job(lb_spec *spec, const char *path);

/* Worker threads when --threads is not given: the online cores. */
int lb_cli_default_threads(void);

/* --threads N (1..1024) and --progress MODE, shared with `demo`. Return
 * LB_CLI_CONTINUE, or LB_EXIT_USAGE after printing the problem. */
int lb_cli_parse_threads(const char *s, int *out);
int lb_cli_parse_progress(const char *s, lb_progress_mode *out);

/* A whole decimal integer in lo..hi for flag `flag`: LB_CLI_CONTINUE, or
 * LB_EXIT_USAGE after printing the problem when it is not one. */
int lb_cli_parse_int(const char *flag, const char *s, int lo, int hi, int *out);

/* Report getopt's complaint about argv (opt is getopt's return, '?' or ':')
 * for command `cmd`; returns LB_EXIT_USAGE. */
int lb_cli_bad_option(const char *cmd, int opt, char **argv);

#endif
