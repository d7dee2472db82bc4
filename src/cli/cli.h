/* litblit, the command-line tool and render-farm worker: the commands, the
 * exit codes they share and the one way the tool reports an error. Unlike
 * src/core and src/io, this layer may print and exit. */
#ifndef LB_CLI_H
#define LB_CLI_H

/* Exit statuses, documented in doc/litblit.1 (EXIT STATUS). */
#define LB_EXIT_OK 0
#define LB_EXIT_FAIL 1		/* render failure: cannot write, no memory */
#define LB_EXIT_USAGE 2		/* usage or job error: bad flag, bad input */

/* Returned by parsers when the command should go on (not an exit status). */
#define LB_CLI_CONTINUE (-1)

#define LB_CLI_DEFAULT_OUT "./litblit-out"

/* Print "litblit: <message>" and a newline on stderr. */
void lb_cli_err(const char *fmt, ...) __attribute__((format(printf, 1, 2)));

/* The commands: argv[0] is the command name; the result is the exit status. */
int lb_cli_render_main(int argc, char **argv);
int lb_cli_demo_main(int argc, char **argv);
int lb_cli_sample_main(int argc, char **argv);

#endif
