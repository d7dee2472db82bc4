/* Command-line flags of `litblit render` and `litblit preview`: the table
 * of the fixed flags (name, argument, help text, in help order), which the
 * parser builds getopt's options from and the help (help.h) prints; and
 * the parsing: the job file, flags that override its fields (numbers
 * through the lb_param_defs table, so messages and defaults are the
 * table's), and how to run. Parsers print their own messages. */
#ifndef LB_CLI_OPTIONS_H
#define LB_CLI_OPTIONS_H

#include "cli/render.h"
#include "core/spec.h"
#include "io/anim.h"

/* getopt_long's `val` of the long-only flags; the others are their short
 * option's character. */
enum {
	LB_OPT_RANGE = 256,
	LB_OPT_THETA, LB_OPT_PHI, LB_OPT_LOCAL, LB_OPT_FLIPY,
	LB_OPT_THREADS, LB_OPT_PROGRESS, LB_OPT_OVERWRITE, LB_OPT_DUMP,
	LB_OPT_NAME, LB_OPT_VERSION, LB_OPT_EXR_LAYER, LB_OPT_CAMERA,
	LB_OPT_POSITION, LB_OPT_ANIMATION, LB_OPT_QUALITY, LB_OPT_BACKGROUND,
	LB_OPT_FRAME, LB_OPT_SIZE,
	LB_OPT_EX_NORMALS, LB_OPT_EX_EXR_LAYER, LB_OPT_EX_CAMERA,
	LB_OPT_PARAM = 1000,	/* + index into lb_param_defs */
	LB_OPT_ENUM = 2000	/* + index into lb_enum_defs */
};

/* A flag that is not a table number or choice. A NULL `help` means the
 * help line computes its text (its default comes from a default spec). */
typedef struct lb_cli_flag {
	const char *name;	/* long name, without "--" */
	int has_arg;		/* getopt's no_argument / required_argument */
	int val;		/* short option character or LB_OPT_* */
	const char *arg;	/* the argument's name in the help, or NULL */
	const char *help;
} lb_cli_flag;

/* The groups of fixed flags, each in help order and ended by an entry
 * whose name is NULL: the help titles them Inputs, Output, Method, Running
 * and Preview (preview's own: --frame, --size, -o FILE). */
extern const lb_cli_flag lb_cli_inputs_flags[], lb_cli_output_flags[],
	lb_cli_method_flags[], lb_cli_run_flags[], lb_cli_preview_own_flags[];

/* `litblit render`'s groups (Inputs, Output, Method, Running), the list
 * ended by NULL. */
extern const lb_cli_flag *const lb_cli_render_flags[];

/* `litblit preview`'s: the Inputs and Method groups (the job's flags, as
 * render takes them) and its own (--frame, --size, -o FILE). */
extern const lb_cli_flag *const lb_cli_preview_flags[];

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

/* Parse the arguments of `cmd` (argv[0] is its name): read the job file
 * when given, apply the flags in order, check the result. Returns
 * LB_CLI_CONTINUE to go on, or an exit status after printing help, the
 * version or an error. `a` owns a spec afterwards in every case; free it
 * with lb_cli_render_args_free. */
int lb_cli_job_parse(const lb_cli_cmd *cmd, int argc, char **argv,
		     lb_cli_render_args *a);

void lb_cli_render_args_free(lb_cli_render_args *a);

/* Worker threads when --threads is not given: the online cores. */
int lb_cli_default_threads(void);

#endif
