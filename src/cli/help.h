/* The flags of `litblit render` and their help: one table of the fixed
 * flags (name, argument, help text, in help order) that the parser
 * (options.c) builds getopt's options from and that the help prints, with
 * the lb_param_defs numbers and lb_enum_defs choices, as `render --help`. */
#ifndef LB_CLI_HELP_H
#define LB_CLI_HELP_H

/* getopt_long's `val` of the long-only flags; the others are their short
 * option's character. */
enum {
	LB_OPT_RANGE = 256,
	LB_OPT_THETA, LB_OPT_PHI, LB_OPT_LOCAL, LB_OPT_FLIPY,
	LB_OPT_THREADS, LB_OPT_PROGRESS, LB_OPT_OVERWRITE, LB_OPT_DUMP,
	LB_OPT_NAME, LB_OPT_VERSION, LB_OPT_EXR_LAYER, LB_OPT_CAMERA,
	LB_OPT_POSITION, LB_OPT_ANIMATION, LB_OPT_QUALITY, LB_OPT_BACKGROUND,
	LB_OPT_FRAME, LB_OPT_SIZE,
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

/* The fixed flags by help group (Inputs, Output, Method, Running); each
 * group ends with an entry whose name is NULL, the list with NULL. */
extern const lb_cli_flag *const lb_cli_render_flags[];

/* `litblit preview`'s: the Inputs and Method groups (the job's flags, as
 * render takes them) and its own (--frame, --size, -o FILE). */
extern const lb_cli_flag *const lb_cli_preview_flags[];

/* Print `litblit render --help` on stdout. */
void lb_cli_render_help(void);

/* Print `litblit preview --help` on stdout. */
void lb_cli_preview_help(void);

#endif
