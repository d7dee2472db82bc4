/* The values of the commands' flags and getopt's complaints, shared by
 * every command. Each parser prints its own message (cli/report.h) and
 * returns LB_CLI_CONTINUE, or the exit status to end with. */
#ifndef LB_CLI_PARSE_H
#define LB_CLI_PARSE_H

#include "cli/report.h"
#include "io/anim.h"

/* strtod over the whole string, finite: 0, or -1 (nothing printed). */
int lb_cli_parse_number(const char *s, double *out);

/* A whole decimal integer in lo..hi for flag `flag`: LB_CLI_CONTINUE, or
 * LB_EXIT_USAGE after printing the problem when it is not one. */
int lb_cli_parse_int(const char *flag, const char *s, int lo, int hi, int *out);

/* --threads N (1..1024) and --progress MODE, shared with `demo`. Return
 * LB_CLI_CONTINUE, or LB_EXIT_USAGE after printing the problem. */
int lb_cli_parse_threads(const char *s, int *out);
int lb_cli_parse_progress(const char *s, lb_progress_mode *out);

/* --quality Q (-1 or 0..100) and --background RRGGBB (hex, '#' allowed)
 * for `flag`: LB_CLI_CONTINUE, or LB_EXIT_USAGE after printing the
 * problem. */
int lb_cli_parse_quality(const char *flag, const char *s, int *out);
int lb_cli_parse_background(const char *flag, const char *s,
			    unsigned char rgb[3]);

/* The format `out`'s extension names, into o->format: LB_CLI_CONTINUE, or
 * LB_EXIT_USAGE after printing the problem (naming the accepted ones). */
int lb_cli_anim_format(const char *flag, const char *out, lb_anim_opts *o);

/* Report getopt's complaint about argv (opt is getopt's return, '?' or ':')
 * for command `cmd`; returns LB_EXIT_USAGE. */
int lb_cli_bad_option(const char *cmd, int opt, char **argv);

#endif
