/* The help of `litblit render` and `litblit preview`: the table of their
 * fixed flags (options.h) printed with the lb_param_defs numbers and
 * lb_enum_defs choices. The commands hand these to the parser as their
 * lb_cli_cmd's help. */
#ifndef LB_CLI_HELP_H
#define LB_CLI_HELP_H

/* Print `litblit render --help` on stdout. */
void lb_cli_render_help(void);

/* Print `litblit preview --help` on stdout. */
void lb_cli_preview_help(void);

#endif
