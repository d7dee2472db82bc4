/* `litblit render --help`: the table of the fixed flags with their help
 * text, and the rendering of it with the table numbers and choices (their
 * defaults and ranges are the tables'), wrapped to 79 columns. */
#include "cli/help.h"

#include <getopt.h>
#include <stdio.h>
#include <string.h>

#include "cli/cli.h"
#include "cli/options.h"
#include "core/preview.h"
#include "core/spec.h"

static const lb_cli_flag inputs_flags[] = {
	{ "exemplar", required_argument, 'e', "FILE",
	  "the painted lit sphere (PNG)" },
	{ "normal", required_argument, 'n', "FILE",
	  "normal map (PNG, or OpenEXR such as Blender's multilayer render); repeat for a sequence, or give a printf pattern such as golem.%03d.png or render_%04d.exr (from 0, else 1, else the lowest number present, to the first missing number)" },
	{ "flip-y", no_argument, LB_OPT_FLIPY, NULL,
	  "the normal maps' y points down (DirectX style): --normal-y down" },
	{ "exr-layer", required_argument, LB_OPT_EXR_LAYER, "NAME",
	  "the EXR layer of the normals, e.g. ViewLayer.Normal or N (default: the first of *.Normal, Normal, N, then R,G,B) [guide.layer]" },
	{ "camera", required_argument, LB_OPT_CAMERA, "FILE.json",
	  "the camera-to-world 4x4 matrix (nested rows, as Blender's matrix_world), or a list of them, one per map, for --space world [guide.camera]" },
	{ "position", required_argument, LB_OPT_POSITION, "FILE",
	  "position pass (EXR or 16-bit PNG), one per map: repeat, or a printf pattern [guide.position]" },
	{ NULL, 0, 0, NULL, NULL }
};

static const lb_cli_flag output_flags[] = {
	{ "out", required_argument, 'o', "DIR",
	  "output folder, created with its parents (default: " LB_CLI_DEFAULT_OUT ")" },
	{ "range", required_argument, LB_OPT_RANGE, "A-B",
	  "render only frames A..B (0-based, inclusive), or frame A alone" },
	{ "overwrite", no_argument, LB_OPT_OVERWRITE, NULL,
	  "re-render frames already present, and render into a folder of another job's frames (default: skip this job's frames whose files exist and are valid PNGs of the right size, and refuse a folder whose DIR/litblit.json names another job, or that holds frames without one)" },
	{ "name", required_argument, LB_OPT_NAME, "NAME", "the job's name" },
	{ "animation", required_argument, LB_OPT_ANIMATION, "FILE",
	  "after the frames, write the final layer's frames as one animation at the job's fps; the extension picks the format: .webp (lossless, with alpha), .mp4 (H.264 on --background), .webm (VP9 with alpha) or .gif (one palette for all frames); not with --range (a farm encodes its output folder with litblit encode)" },
	{ "quality", required_argument, LB_OPT_QUALITY, "Q",
	  "--animation's quality, 0..100, higher is better: lossy WebP at Q, the MP4/WebM CRF (default: lossless WebP, MP4 CRF 18, WebM CRF 24; GIF ignores it)" },
	{ "background", required_argument, LB_OPT_BACKGROUND, "RRGGBB",
	  "the colour an MP4 --animation, which has no alpha, is put on (default: ffffff)" },
	{ NULL, 0, 0, NULL, NULL }
};

static const lb_cli_flag method_flags[] = {
	{ "theta", required_argument, LB_OPT_THETA, "A:B", NULL },
	{ "phi", required_argument, LB_OPT_PHI, "A:B", NULL },
	{ "local", required_argument, LB_OPT_LOCAL, "X,Y,R,S",
	  "local edit (pseudo point light) at X,Y (fractions of width, height), radius R (fraction of width), strength S; ,DX,DY,DZ sets its direction (default 0,0,1); repeatable" },
	{ NULL, 0, 0, NULL, NULL }
};

static const lb_cli_flag run_flags[] = {
	{ "threads", required_argument, LB_OPT_THREADS, "N", NULL },
	{ "progress", required_argument, LB_OPT_PROGRESS, "MODE",
	  "auto, bar, plain, none or openjd (default: auto: a bar on a terminal, otherwise plain: a \"Saved: 'PATH'\" line per frame on stdout; openjd adds Open Job Description \"openjd_progress: N\" and \"openjd_status: TEXT\" lines)" },
	{ "dump-job", no_argument, LB_OPT_DUMP, NULL,
	  "print the effective job document (JSON, every default written out) and exit" },
	{ "help", no_argument, 'h', NULL, "show this help and exit" },
	{ "version", no_argument, LB_OPT_VERSION, NULL, "show the version and exit" },
	{ NULL, 0, 0, NULL, NULL }
};

/* preview's own: one frame, small, into a file */
static const lb_cli_flag preview_own_flags[] = {
	{ "frame", required_argument, 'f', "N",
	  "the frame, 0-based (default: 0)" },
	{ "size", required_argument, 's', "S", NULL },
	{ "out", required_argument, 'o', "FILE",
	  "the PNG to write (default: preview.png)" },
	{ "help", no_argument, 'h', NULL, "show this help and exit" },
	{ "version", no_argument, LB_OPT_VERSION, NULL, "show the version and exit" },
	{ NULL, 0, 0, NULL, NULL }
};

const lb_cli_flag *const lb_cli_render_flags[] = {
	inputs_flags, output_flags, method_flags, run_flags, NULL
};

const lb_cli_flag *const lb_cli_preview_flags[] = {
	inputs_flags, method_flags, preview_own_flags, NULL
};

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
	return g == inputs_flags ? "Inputs" : g == output_flags ? "Output" :
	       g == method_flags ? "Method" : g == run_flags ? "Running" :
	       "Preview";
}

/* The help group of a table choice: the guide's with the inputs, the
 * output's and the layers with the output, the rest with the method. */
static const lb_cli_flag *
choice_group(const lb_enum_def *d)
{
	if (strncmp(d->key, "guide.", 6) == 0)
		return inputs_flags;
	if (strncmp(d->key, "output.", 7) == 0 || strcmp(d->key, "layers") == 0)
		return output_flags;
	return method_flags;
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
		if (groups[g] != method_flags)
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
