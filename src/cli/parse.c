/* The values of the commands' flags (numbers, --threads, --progress,
 * --quality, --background, an animation's format) and getopt's complaints,
 * each printing its own message: shared by render, preview, demo, sample
 * and encode. */
#include "cli/parse.h"

#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli/cli.h"
#include "cli/report.h"

int
lb_cli_bad_option(const char *cmd, int opt, char **argv)
{
	const char *arg = optind > 0 ? argv[optind - 1] : "?";

	if (opt == ':')
		lb_cli_err("%s: option '%s' needs a value (see litblit %s --help)",
			   cmd, arg, cmd);
	else if (optopt != 0 && optopt < 256)
		lb_cli_err("%s: unknown option '-%c' (see litblit %s --help)",
			   cmd, optopt, cmd);
	else
		lb_cli_err("%s: unknown option '%s' (see litblit %s --help)",
			   cmd, arg, cmd);
	return LB_EXIT_USAGE;
}

int
lb_cli_parse_number(const char *s, double *out)
{
	char *end;

	if (s[0] == '\0')
		return -1;
	*out = strtod(s, &end);
	return *end == '\0' && isfinite(*out) ? 0 : -1;
}

int
lb_cli_parse_int(const char *flag, const char *s, int lo, int hi, int *out)
{
	double v;

	if (lb_cli_parse_number(s, &v) < 0 || v != floor(v) || v < lo || v > hi) {
		lb_cli_err("--%s: must be an integer in %d..%d, not '%s'", flag,
			   lo, hi, s);
		return LB_EXIT_USAGE;
	}
	*out = (int)v;
	return LB_CLI_CONTINUE;
}

int
lb_cli_parse_threads(const char *s, int *out)
{
	return lb_cli_parse_int("threads", s, 1, 1024, out);
}

int
lb_cli_parse_progress(const char *s, lb_progress_mode *out)
{
	if (lb_progress_parse(s, out) < 0) {
		lb_cli_err("--progress: unknown mode '%s' (auto, bar, plain, none, openjd)",
			   s);
		return LB_EXIT_USAGE;
	}
	return LB_CLI_CONTINUE;
}

int
lb_cli_parse_quality(const char *flag, const char *s, int *out)
{
	if (strcmp(s, "-1") == 0) {
		*out = -1;
		return LB_CLI_CONTINUE;
	}
	return lb_cli_parse_int(flag, s, 0, 100, out);
}

int
lb_cli_parse_background(const char *flag, const char *s, unsigned char rgb[3])
{
	if (lb_anim_parse_background(s, rgb) == 0)
		return LB_CLI_CONTINUE;
	lb_cli_err("--%s: expected a colour RRGGBB in hex (ffffff is white), not '%s'",
		   flag, s);
	return LB_EXIT_USAGE;
}

int
lb_cli_anim_format(const char *flag, const char *out, lb_anim_opts *o)
{
	lb_error err;

	lb_error_clear(&err);
	if (lb_anim_format_from_path(out, &o->format, &err) < 0) {
		lb_cli_err("--%s: %s", flag, err.msg);
		return LB_EXIT_USAGE;
	}
	return LB_CLI_CONTINUE;
}
