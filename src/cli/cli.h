/* litblit, the command-line tool and render-farm worker: the commands, the
 * exit codes they share (errors are printed through cli/report.h). Unlike
 * src/core and src/io, this layer may print and exit. */
#ifndef LB_CLI_H
#define LB_CLI_H

/* Exit statuses, documented in doc/litblit.1 (EXIT STATUS). */
#define LB_EXIT_OK 0
#define LB_EXIT_FAIL 1		/* render failure: cannot write, no memory */
#define LB_EXIT_USAGE 2		/* usage or job error: bad flag, bad input */

/* A parser's result: LB_CLI_CONTINUE when the command goes on, otherwise
 * the exit status it ends with (LB_EXIT_*, its message printed). It is none
 * of the exit statuses (0..255), and not -1, which means failure throughout
 * the project. */
enum { LB_CLI_CONTINUE = 1000 };

#define LB_CLI_DEFAULT_OUT "./litblit-out"

/* The commands: argv[0] is the command name; the result is the exit status. */
int lb_cli_render_main(int argc, char **argv);
int lb_cli_demo_main(int argc, char **argv);
int lb_cli_sample_main(int argc, char **argv);
int lb_cli_preview_main(int argc, char **argv);
int lb_cli_encode_main(int argc, char **argv);

#endif
