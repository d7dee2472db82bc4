/* `litblit render --help` and `litblit preview --help`: the rendering of
 * the fixed flags' table (options.c) with the table numbers and choices
 * (their defaults and ranges are the tables'), wrapped to 79 columns. */
#include "cli/help.h"

#include <stdio.h>
#include <string.h>

#include "cli/options.h"
#include "core/preview.h"
#include "core/spec.h"

#define HELP_INDENT 24
#define HELP_WIDTH 79

/* "  -e, --exemplar FILE   text", the text wrapped at HELP_WIDTH under
 * itself. */
static void
help_line(const char *name, int shortopt, const char *arg, const char *text)
{
	char left[64];
	int col, len;

	if (shortopt > 0 && shortopt < 256)
		len = snprintf(left, sizeof left, "  -%c, --%s%s%s", shortopt,
			       name, arg ? " " : "", arg ? arg : "");
	else
		len = snprintf(left, sizeof left, "      --%s%s%s", name,
			       arg ? " " : "", arg ? arg : "");
	if (len < 0)
		return;
	if (len < HELP_INDENT - 1) {
		printf("%-*s", HELP_INDENT, left);
	} else {
		printf("%s\n%*s", left, HELP_INDENT, "");
	}
	col = HELP_INDENT;
	while (*text != '\0') {
		const char *sp = strchr(text, ' ');
		int w = sp ? (int)(sp - text) : (int)strlen(text);

		if (col > HELP_INDENT && col + 1 + w > HELP_WIDTH) {
			printf("\n%*s", HELP_INDENT, "");
			col = HELP_INDENT;
		} else if (col > HELP_INDENT) {
			putchar(' ');
			col++;
		}
		printf("%.*s", w, text);
		col += w;
		text += w;
		while (*text == ' ')
			text++;
	}
	putchar('\n');
}

/* The help of the flags whose default comes from a default spec or the
 * table rather than a fixed string. */
static void
computed_help(const lb_cli_flag *f, const lb_spec *def, char *buf, size_t n)
{
	switch (f->val) {
	case LB_OPT_THETA:
		snprintf(buf, n, "rotation of the normals about x in degrees, first to last frame, or one angle for all (default: %g:%g)",
			 def->theta0, def->theta1);
		break;
	case LB_OPT_PHI:
		snprintf(buf, n, "rotation of the normals about y in degrees, first to last frame, or one angle for all (default: %g:%g)",
			 def->phi0, def->phi1);
		break;
	case LB_OPT_THREADS:
		snprintf(buf, n, "frames rendered in parallel (default: all cores, %d here)",
			 lb_cli_default_threads());
		break;
	case 's':	/* preview --size */
		snprintf(buf, n, "pixels on the longer side, %d..%d (default: %d)",
			 LB_PREVIEW_MIN_SIZE, LB_PREVIEW_MAX_SIZE,
			 LB_PREVIEW_DEFAULT_SIZE);
		break;
	default:
		snprintf(buf, n, "%s", "");
		break;
	}
}

static void
print_num(char *buf, size_t n, lb_ptype t, double v)
{
	if (t == LB_PT_DOUBLE)
		snprintf(buf, n, "%g", v);
	else
		snprintf(buf, n, "%.0f", v);
}

/* The title of a group in the help. */
static const char *
group_title(const lb_cli_flag *g)
{
	return g == lb_cli_inputs_flags ? "Inputs" : g == lb_cli_output_flags ? "Output" :
	       g == lb_cli_method_flags ? "Method" : g == lb_cli_run_flags ? "Running" :
	       "Preview";
}

/* The help group of a table choice: the guide's with the inputs, the
 * output's and the layers with the output, the rest with the method. */
static const lb_cli_flag *
choice_group(const lb_enum_def *d)
{
	if (strncmp(d->key, "guide.", 6) == 0 ||
	    strncmp(d->key, "exemplar_guide.", 15) == 0)
		return lb_cli_inputs_flags;
	if (strncmp(d->key, "output.", 7) == 0 || strcmp(d->key, "layers") == 0)
		return lb_cli_output_flags;
	return lb_cli_method_flags;
}

/* The table's choices of help group `g`. */
static void
print_choices(const lb_cli_flag *g)
{
	char text[512], list[256];

	for (const lb_enum_def *d = lb_enum_defs; d->key != NULL; d++) {
		if (choice_group(d) != g)
			continue;
		lb_enum_list(d, list, sizeof list);
		snprintf(text, sizeof text, "%s [%s: %s%s; default: %s]", d->help,
			 d->key, d->set ? "comma-separated from " : "", list,
			 d->names[0]);
		help_line(d->flag, 0, d->set ? "LIST" : "NAME", text);
	}
}

/* The help of the flag groups `groups`, each with the table's flags that
 * belong to it, then the exit statuses. */
static void
print_groups(const lb_cli_flag *const *groups)
{
	lb_spec def;
	char text[512];

	lb_spec_init(&def);
	for (size_t g = 0; groups[g] != NULL; g++) {
		printf("\n%s:\n", group_title(groups[g]));
		for (const lb_cli_flag *f = groups[g]; f->name != NULL; f++) {
			if (f->help != NULL)
				snprintf(text, sizeof text, "%s", f->help);
			else
				computed_help(f, &def, text, sizeof text);
			help_line(f->name, f->val, f->arg, text);
		}
		print_choices(groups[g]);
		if (groups[g] != lb_cli_method_flags)
			continue;
		/* the table's numbers belong with the method */
		for (const lb_param_def *d = lb_param_defs; d->key != NULL; d++) {
			char dv[32], lo[32], hi[32];

			if (d->flag == NULL)
				continue;
			print_num(dv, sizeof dv, d->type, d->def);
			print_num(lo, sizeof lo, d->type, d->min);
			print_num(hi, sizeof hi, d->type, d->max);
			/* the table's range, except where only its ends
			 * are accepted and the help says so (bit depth: 8
			 * or 16) */
			if (d->ends_only)
				snprintf(text, sizeof text, "%s [%s, default: %s]",
					 d->help, d->key, dv);
			else
				snprintf(text, sizeof text,
					 "%s [%s, default: %s, %s..%s]", d->help,
					 d->key, dv, lo, hi);
			help_line(d->flag, 0, d->type == LB_PT_DOUBLE ? "X" : "N",
				  text);
		}
	}
	printf("\nExit status: 0 done, 1 render failure, 2 usage or job error. "
	       "See litblit(1).\n");
	lb_spec_free(&def);
}

void
lb_cli_render_help(void)
{
	printf("Usage: litblit render [JOB.json] [options]\n"
	       "Render a job's frames into DIR/frame_NNNN.png (final layer) and\n"
	       "DIR/<layer>_NNNN.png. The job comes from JOB.json, from flags, or\n"
	       "both: flags override the file's fields, and relative paths inside the\n"
	       "file are relative to its folder. DIR/litblit.json records the job the\n"
	       "frames belong to; a folder of another job's frames is refused unless\n"
	       "--overwrite.\n");
	print_groups(lb_cli_render_flags);
}

void
lb_cli_preview_help(void)
{
	printf("Usage: litblit preview [JOB.json] [options]\n"
	       "Render one frame of a job at S pixels on its longer side: the normal\n"
	       "map made smaller and the exemplar by the same factor, so the strokes\n"
	       "keep their size relative to the figure; the final layer only. The job\n"
	       "comes from JOB.json, from flags (the same as litblit render's), or both.\n");
	print_groups(lb_cli_preview_flags);
}
