/* Flags of `litblit render`. Two passes: getopt_long collects every flag
 * first, so that the job file (a positional argument) is read before the
 * flags override its fields, whatever their order on the line. Numeric flags
 * come from the lb_param_defs table: their names, defaults, ranges, help and
 * error messages are the table's. */
#include "config.h"

#include "cli/options.h"

#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "cli/cli.h"
#include "cli/inputs.h"
#include "io/file.h"
#include "io/job.h"

enum {
	OPT_RANGE = 256, OPT_MODE, OPT_SAMPLING, OPT_INTERP, OPT_THETA, OPT_PHI,
	OPT_LOCAL, OPT_FLIPY, OPT_LAYERS, OPT_THREADS, OPT_PROGRESS,
	OPT_OVERWRITE, OPT_DUMP, OPT_NAME, OPT_VERSION, OPT_EXR_LAYER,
	OPT_CAMERA, OPT_POSITION,
	OPT_PARAM = 1000,	/* + index into lb_param_defs */
	OPT_ENUM = 2000		/* + index into lb_enum_defs */
};

/* The flags that are not table numbers, with their help. A NULL `def` means
 * the help line computes its default (from a default spec) or has none. */
typedef struct flag_doc {
	const char *name;
	int has_arg;
	int val;
	const char *arg;
	const char *help;
} flag_doc;

static const flag_doc inputs_flags[] = {
	{ "exemplar", required_argument, 'e', "FILE",
	  "the painted lit sphere (PNG)" },
	{ "normal", required_argument, 'n', "FILE",
	  "normal map (PNG, or OpenEXR such as Blender's multilayer render); repeat for a sequence, or give a printf pattern such as golem.%03d.png or render_%04d.exr (from 0, else 1, else the lowest number present, to the first missing number)" },
	{ "flip-y", no_argument, OPT_FLIPY, NULL,
	  "the normal maps' y points down (DirectX style): --normal-y down" },
	{ "exr-layer", required_argument, OPT_EXR_LAYER, "NAME",
	  "the EXR layer of the normals, e.g. ViewLayer.Normal or N (default: the first of *.Normal, Normal, N, then R,G,B) [guide.layer]" },
	{ "camera", required_argument, OPT_CAMERA, "FILE.json",
	  "the camera-to-world 4x4 matrix (nested rows, as Blender's matrix_world), or a list of them, one per map, for --space world [guide.camera]" },
	{ "position", required_argument, OPT_POSITION, "FILE",
	  "position pass (EXR or 16-bit PNG), one per map: repeat, or a printf pattern [guide.position]" },
	{ NULL, 0, 0, NULL, NULL }
};

static const flag_doc output_flags[] = {
	{ "out", required_argument, 'o', "DIR",
	  "output folder, created with its parents (default: " LB_CLI_DEFAULT_OUT ")" },
	{ "layers", required_argument, OPT_LAYERS, "LIST", NULL },
	{ "range", required_argument, OPT_RANGE, "A-B",
	  "render only frames A..B (0-based, inclusive), or frame A alone" },
	{ "overwrite", no_argument, OPT_OVERWRITE, NULL,
	  "re-render frames already present (default: skip frames whose files exist and are valid PNGs of the right size)" },
	{ "name", required_argument, OPT_NAME, "NAME", "the job's name" },
	{ NULL, 0, 0, NULL, NULL }
};

static const flag_doc method_flags[] = {
	{ "mode", required_argument, OPT_MODE, "MODE", NULL },
	{ "sampling", required_argument, OPT_SAMPLING, "NAME", NULL },
	{ "theta", required_argument, OPT_THETA, "A:B", NULL },
	{ "phi", required_argument, OPT_PHI, "A:B", NULL },
	{ "interpolation", required_argument, OPT_INTERP, "NAME", NULL },
	{ "local", required_argument, OPT_LOCAL, "X,Y,R,S",
	  "local edit (pseudo point light) at X,Y (fractions of width, height), radius R (fraction of width), strength S; ,DX,DY,DZ sets its direction (default 0,0,1); repeatable" },
	{ NULL, 0, 0, NULL, NULL }
};

static const flag_doc run_flags[] = {
	{ "threads", required_argument, OPT_THREADS, "N", NULL },
	{ "progress", required_argument, OPT_PROGRESS, "MODE",
	  "auto, bar, plain, none or openjd (default: auto: a bar on a terminal, otherwise plain: a \"Saved: 'PATH'\" line per frame on stdout; openjd adds Open Job Description \"openjd_progress: N\" and \"openjd_status: TEXT\" lines)" },
	{ "dump-job", no_argument, OPT_DUMP, NULL,
	  "print the effective job document (JSON, every default written out) and exit" },
	{ "help", no_argument, 'h', NULL, "show this help and exit" },
	{ "version", no_argument, OPT_VERSION, NULL, "show the version and exit" },
	{ NULL, 0, 0, NULL, NULL }
};

static const flag_doc *const flag_groups[] = {
	inputs_flags, output_flags, method_flags, run_flags
};
#define NGROUPS (sizeof flag_groups / sizeof flag_groups[0])

int
lb_cli_default_threads(void)
{
	long n = sysconf(_SC_NPROCESSORS_ONLN);

	return n < 1 ? 1 : n > 1024 ? 1024 : (int)n;
}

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

/* strtod over the whole string. */
static int
parse_double(const char *s, double *out)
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

	if (parse_double(s, &v) < 0 || v != floor(v) || v < lo || v > hi) {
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

/* ---- help ---------------------------------------------------------- */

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
computed_help(const flag_doc *f, const lb_spec *def, char *buf, size_t n)
{
	char list[128] = "";
	size_t used = 0;

	switch (f->val) {
	case OPT_LAYERS:
		for (int l = 0; l < LB_NLAYERS; l++) {
			if (!(def->layers & LB_LAYER_BIT(l)))
				continue;
			int r = snprintf(list + used, sizeof list - used, "%s%s",
					 used ? "," : "", lb_layer_name((lb_layer)l));
			if (r < 0 || (size_t)r >= sizeof list - used)
				break;
			used += (size_t)r;
		}
		snprintf(buf, n, "layers to write, comma-separated from final, base, detail, clusters, labels, guidance (default: %s)",
			 list);
		break;
	case OPT_MODE:
		snprintf(buf, n, "multilayer (the paper), litsphere or styleblit (default: %s)",
			 lb_mode_name(def->mode));
		break;
	case OPT_SAMPLING:
		snprintf(buf, n, "exemplar lookups: nearest or bilinear (default: %s)",
			 lb_sampling_name(def->sampling));
		break;
	case OPT_INTERP:
		snprintf(buf, n, "keyframe interpolation: spline or linear (default: %s)",
			 lb_interp_name(def->interpolation));
		break;
	case OPT_THETA:
		snprintf(buf, n, "rotation of the normals about x in degrees, first to last frame, or one angle for all (default: %g:%g)",
			 def->theta0, def->theta1);
		break;
	case OPT_PHI:
		snprintf(buf, n, "rotation of the normals about y in degrees, first to last frame, or one angle for all (default: %g:%g)",
			 def->phi0, def->phi1);
		break;
	case OPT_THREADS:
		snprintf(buf, n, "frames rendered in parallel (default: all cores, %d here)",
			 lb_cli_default_threads());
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

static void
render_help(void)
{
	static const char *const titles[NGROUPS] = {
		"Inputs", "Output", "Method", "Running"
	};
	lb_spec def;
	char text[512];

	lb_spec_init(&def);
	printf("Usage: litblit render [JOB.json] [options]\n"
	       "Render a job's frames into DIR/frame_NNNN.png (final layer) and\n"
	       "DIR/<layer>_NNNN.png. The job comes from JOB.json, from flags, or\n"
	       "both: flags override the file's fields, and relative paths inside the\n"
	       "file are relative to its folder.\n");
	for (size_t g = 0; g < NGROUPS; g++) {
		printf("\n%s:\n", titles[g]);
		for (const flag_doc *f = flag_groups[g]; f->name != NULL; f++) {
			if (f->help != NULL)
				snprintf(text, sizeof text, "%s", f->help);
			else
				computed_help(f, &def, text, sizeof text);
			help_line(f->name, f->val, f->arg, text);
		}
		if (flag_groups[g] == inputs_flags) {
			/* the guide's choices belong with the inputs */
			for (const lb_enum_def *d = lb_enum_defs; d->key != NULL; d++) {
				char list[128];

				lb_enum_list(d, list, sizeof list);
				snprintf(text, sizeof text, "%s [%s: %s; default: %s]",
					 d->help, d->key, list, d->names[0]);
				help_line(d->flag, 0, "NAME", text);
			}
		}
		if (flag_groups[g] != method_flags)
			continue;
		/* the table's numbers belong with the method */
		for (const lb_param_def *d = lb_param_defs; d->key != NULL; d++) {
			char dv[32], lo[32], hi[32];

			if (d->flag == NULL)
				continue;
			print_num(dv, sizeof dv, d->type, d->def);
			print_num(lo, sizeof lo, d->type, d->min);
			print_num(hi, sizeof hi, d->type, d->max);
			/* the table's range, except where the setter is
			 * stricter and the help says so (bit depth: 8 or 16) */
			if (strcmp(d->key, "output.bit_depth") == 0)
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

/* ---- applying flags ------------------------------------------------ */

typedef struct flag_rec {
	int id;
	const char *arg;
} flag_rec;

typedef struct apply_state {
	int normals_from_flags;
	int position_from_flags;
	int local_from_flags;
	int frames_set;
	const char *range;
} apply_state;

/* Append `path` (taken) to a list of references. */
static int
add_ref(char ***list, int *n, const char *what, char *path)
{
	char **nl;

	if (*n >= LB_MAX_NORMALS) {
		free(path);
		lb_cli_err("%s: at most %d files", what, LB_MAX_NORMALS);
		return LB_EXIT_USAGE;
	}
	nl = realloc(*list, ((size_t)*n + 1) * sizeof *nl);
	if (nl == NULL) {
		free(path);
		lb_cli_err("out of memory");
		return LB_EXIT_FAIL;
	}
	*list = nl;
	(*list)[(*n)++] = path;
	return LB_CLI_CONTINUE;
}

/* -n / --position: the first flag replaces what the job file listed, later
 * ones add to it; a printf pattern adds the files it names. */
static int
apply_refs(char ***list, int *n_out, int *from_flags, const char *what,
	   const char *arg)
{
	lb_error err;
	char **names;
	int n, rc = LB_CLI_CONTINUE;

	if (!*from_flags) {
		for (int i = 0; i < *n_out; i++)
			free((*list)[i]);
		free(*list);
		*list = NULL;
		*n_out = 0;
		*from_flags = 1;
	}
	if (!lb_cli_is_pattern(arg) || lb_cli_file_exists(arg)) {
		char *p = strdup(arg);

		if (p == NULL) {
			lb_cli_err("out of memory");
			return LB_EXIT_FAIL;
		}
		return add_ref(list, n_out, what, p);
	}
	lb_error_clear(&err);
	if (lb_cli_expand_pattern(arg, &names, &n, &err) < 0) {
		lb_cli_err("%s", err.msg);
		return err.code == LB_ENOMEM ? LB_EXIT_FAIL : LB_EXIT_USAGE;
	}
	for (int i = 0; i < n; i++) {
		if (rc == LB_CLI_CONTINUE)
			rc = add_ref(list, n_out, what, names[i]);
		else
			free(names[i]);
	}
	free(names);
	return rc;
}

/* --camera FILE.json: exactly what guide.camera holds, checked by the job
 * parser. */
static int
apply_camera(lb_spec *spec, const char *path)
{
	unsigned char *text = NULL;
	size_t len = 0;
	json_t *cam, *doc;
	lb_spec tmp;
	lb_error err;
	json_error_t jerr;
	int rc;

	lb_error_clear(&err);
	if (lb_file_read(path, LB_JOB_MAX_BYTES, &text, &len, &err) < 0) {
		lb_cli_name_file(&err, path);
		lb_cli_err("--camera: %s", err.msg);
		return LB_EXIT_USAGE;
	}
	cam = json_loadb((const char *)text, len, 0, &jerr);
	free(text);
	if (cam == NULL) {
		lb_cli_err("--camera: %s: not valid JSON: line %d: %s", path,
			   jerr.line, jerr.text);
		return LB_EXIT_USAGE;
	}
	doc = json_pack("{s:{s:o}}", "guide", "camera", cam);
	rc = doc != NULL ? lb_job_from_json(doc, &tmp, 0, NULL, NULL, &err) : -1;
	json_decref(doc);
	if (rc < 0) {
		lb_cli_err("--camera: %s: %s", path,
			   doc != NULL ? err.msg : "out of memory");
		return LB_EXIT_USAGE;
	}
	free(spec->camera);
	spec->camera = tmp.camera;
	spec->n_camera = tmp.n_camera;
	tmp.camera = NULL;
	tmp.n_camera = 0;
	lb_spec_free(&tmp);
	return LB_CLI_CONTINUE;
}

static int
apply_normal(lb_spec *spec, apply_state *st, const char *arg)
{
	return apply_refs(&spec->normals, &spec->n_normals,
			  &st->normals_from_flags, "normals", arg);
}

/* "A:B" or "A" into two table entries (lighting.theta[0] / [1]). */
static int
apply_angles(lb_spec *spec, const char *axis, const char *arg)
{
	char k0[32], k1[32], *colon, buf[128];
	double a, b;
	lb_error err;
	const lb_param_def *d0, *d1;

	snprintf(k0, sizeof k0, "lighting.%s[0]", axis);
	snprintf(k1, sizeof k1, "lighting.%s[1]", axis);
	d0 = lb_param_find(k0);
	d1 = lb_param_find(k1);
	if (d0 == NULL || d1 == NULL || strlen(arg) >= sizeof buf) {
		lb_cli_err("--%s: cannot set '%s'", axis, arg);
		return LB_EXIT_USAGE;
	}
	snprintf(buf, sizeof buf, "%s", arg);
	colon = strchr(buf, ':');
	if (colon != NULL)
		*colon = '\0';
	if (parse_double(buf, &a) < 0 ||
	    (colon != NULL && parse_double(colon + 1, &b) < 0)) {
		lb_cli_err("--%s: expected degrees A:B (first to last frame) or one angle A, not '%s'",
			   axis, arg);
		return LB_EXIT_USAGE;
	}
	if (colon == NULL)
		b = a;
	lb_error_clear(&err);
	if (lb_param_set(spec, d0, a, &err) < 0 ||
	    lb_param_set(spec, d1, b, &err) < 0) {
		lb_cli_err("%s", err.msg);
		return LB_EXIT_USAGE;
	}
	/* explicit angles replace the job's keyframes */
	free(spec->keyframes);
	spec->keyframes = NULL;
	spec->n_keyframes = 0;
	return LB_CLI_CONTINUE;
}

/* --local X,Y,R,S[,DX,DY,DZ]: the numbers go through the job parser as one
 * edits.local entry, so the ranges and messages are the job document's. */
static int
apply_local(lb_spec *spec, apply_state *st, const char *arg)
{
	static const char *const keys[] = { "x", "y", "radius", "strength" };
	double v[7];
	char buf[256], *s, *comma = NULL;
	int n = 0, rc = LB_CLI_CONTINUE;
	json_t *doc = NULL, *op = NULL, *dir = NULL;
	lb_spec tmp;
	lb_error err;
	lb_local_op *ops;

	if (strlen(arg) >= sizeof buf)
		goto bad;
	snprintf(buf, sizeof buf, "%s", arg);
	for (s = buf; n < 7; s = comma + 1) {
		comma = strchr(s, ',');
		if (comma != NULL)
			*comma = '\0';
		if (parse_double(s, &v[n]) < 0)
			goto bad;
		n++;
		if (comma == NULL)
			break;
	}
	if ((n != 4 && n != 7) || (comma != NULL && n == 7))
		goto bad;

	op = json_object();
	for (int i = 0; op != NULL && i < 4; i++)
		if (json_object_set_new(op, keys[i], json_real(v[i])) != 0)
			goto nomem;
	if (op != NULL && n == 7) {
		dir = json_pack("[fff]", v[4], v[5], v[6]);
		if (dir == NULL || json_object_set_new(op, "dir", dir) != 0)
			goto nomem;
	}
	doc = op ? json_pack("{s:{s:[O]}}", "edits", "local", op) : NULL;
	if (doc == NULL)
		goto nomem;
	lb_error_clear(&err);
	if (lb_job_from_json(doc, &tmp, 0, NULL, NULL, &err) < 0) {
		lb_cli_err("--local '%s': %s", arg, err.msg);
		rc = LB_EXIT_USAGE;
		goto out;
	}
	if (!st->local_from_flags) {
		free(spec->local);
		spec->local = NULL;
		spec->n_local = 0;
		st->local_from_flags = 1;
	}
	if (spec->n_local >= LB_MAX_LOCAL_OPS) {
		lb_cli_err("edits.local: at most %d local edits", LB_MAX_LOCAL_OPS);
		rc = LB_EXIT_USAGE;
	} else if ((ops = realloc(spec->local, ((size_t)spec->n_local + 1) *
					       sizeof *ops)) == NULL) {
		lb_cli_err("out of memory");
		rc = LB_EXIT_FAIL;
	} else {
		spec->local = ops;
		ops[spec->n_local++] = tmp.local[0];
	}
	lb_spec_free(&tmp);
	goto out;
bad:
	lb_cli_err("--local: expected X,Y,R,S or X,Y,R,S,DX,DY,DZ (numbers), not '%s'",
		   arg);
	return LB_EXIT_USAGE;
nomem:
	lb_cli_err("out of memory");
	rc = LB_EXIT_FAIL;
out:
	json_decref(op);
	json_decref(doc);
	return rc;
}

static int
apply_layers(lb_spec *spec, const char *arg)
{
	char buf[256], *s, *comma;
	unsigned set = 0;

	if (strlen(arg) >= sizeof buf) {
		lb_cli_err("--layers: list too long");
		return LB_EXIT_USAGE;
	}
	snprintf(buf, sizeof buf, "%s", arg);
	for (s = buf;; s = comma + 1) {
		lb_layer l;

		comma = strchr(s, ',');
		if (comma != NULL)
			*comma = '\0';
		if (lb_layer_parse(s, &l) < 0) {
			lb_cli_err("--layers: unknown layer '%s' (final, base, detail, clusters, labels, guidance)",
				   s);
			return LB_EXIT_USAGE;
		}
		set |= LB_LAYER_BIT(l);
		if (comma == NULL)
			break;
	}
	spec->layers = set;
	return LB_CLI_CONTINUE;
}

static int
apply_param(lb_spec *spec, apply_state *st, const lb_param_def *d,
	    const char *arg)
{
	lb_error err;
	double v;

	if (parse_double(arg, &v) < 0) {
		lb_cli_err("--%s: '%s' is not a number (%s)", d->flag, arg,
			   d->key);
		return LB_EXIT_USAGE;
	}
	lb_error_clear(&err);
	if (lb_param_set(spec, d, v, &err) < 0) {
		lb_cli_err("%s", err.msg);
		return LB_EXIT_USAGE;
	}
	if (strcmp(d->key, "frames") == 0)
		st->frames_set = 1;
	return LB_CLI_CONTINUE;
}

static int
apply_flag(lb_cli_render_args *a, apply_state *st, const flag_rec *r)
{
	lb_spec *spec = &a->spec;

	if (r->id >= OPT_ENUM) {
		lb_error err;

		lb_error_clear(&err);
		if (lb_enum_set(spec, &lb_enum_defs[r->id - OPT_ENUM], r->arg,
				&err) < 0) {
			lb_cli_err("--%s: %s", lb_enum_defs[r->id - OPT_ENUM].flag,
				   err.msg);
			return LB_EXIT_USAGE;
		}
		return LB_CLI_CONTINUE;
	}
	if (r->id >= OPT_PARAM)
		return apply_param(spec, st, &lb_param_defs[r->id - OPT_PARAM],
				   r->arg);
	switch (r->id) {
	case 'e':
		free(spec->exemplar);
		spec->exemplar = strdup(r->arg);
		if (spec->exemplar == NULL) {
			lb_cli_err("out of memory");
			return LB_EXIT_FAIL;
		}
		return LB_CLI_CONTINUE;
	case 'n':
		return apply_normal(spec, st, r->arg);
	case 'o':
		a->run.out_dir = r->arg;
		return LB_CLI_CONTINUE;
	case OPT_RANGE:
		st->range = r->arg;
		return LB_CLI_CONTINUE;
	case OPT_MODE:
		if (lb_mode_parse(r->arg, &spec->mode) < 0) {
			lb_cli_err("--mode: unknown mode '%s' (multilayer, litsphere, styleblit)",
				   r->arg);
			return LB_EXIT_USAGE;
		}
		return LB_CLI_CONTINUE;
	case OPT_SAMPLING:
		if (lb_sampling_parse(r->arg, &spec->sampling) < 0) {
			lb_cli_err("--sampling: unknown sampling '%s' (nearest, bilinear)",
				   r->arg);
			return LB_EXIT_USAGE;
		}
		return LB_CLI_CONTINUE;
	case OPT_INTERP:
		if (lb_interp_parse(r->arg, &spec->interpolation) < 0) {
			lb_cli_err("--interpolation: unknown interpolation '%s' (spline, linear)",
				   r->arg);
			return LB_EXIT_USAGE;
		}
		return LB_CLI_CONTINUE;
	case OPT_THETA:
		return apply_angles(spec, "theta", r->arg);
	case OPT_PHI:
		return apply_angles(spec, "phi", r->arg);
	case OPT_LOCAL:
		return apply_local(spec, st, r->arg);
	case OPT_FLIPY:
		spec->flip_y = 1;
		return LB_CLI_CONTINUE;
	case OPT_EXR_LAYER:
		if (strlen(r->arg) >= sizeof spec->layer) {
			lb_cli_err("--exr-layer: at most %zu bytes",
				   sizeof spec->layer - 1);
			return LB_EXIT_USAGE;
		}
		snprintf(spec->layer, sizeof spec->layer, "%s", r->arg);
		return LB_CLI_CONTINUE;
	case OPT_CAMERA:
		return apply_camera(spec, r->arg);
	case OPT_POSITION:
		return apply_refs(&spec->position, &spec->n_position,
				  &st->position_from_flags, "position", r->arg);
	case OPT_LAYERS:
		return apply_layers(spec, r->arg);
	case OPT_THREADS:
		return lb_cli_parse_threads(r->arg, &a->run.threads);
	case OPT_PROGRESS:
		return lb_cli_parse_progress(r->arg, &a->run.progress);
	case OPT_OVERWRITE:
		a->run.overwrite = 1;
		return LB_CLI_CONTINUE;
	case OPT_DUMP:
		a->dump_job = 1;
		return LB_CLI_CONTINUE;
	case OPT_NAME:
		if (strlen(r->arg) >= LB_NAME_MAX) {
			lb_cli_err("name: at most %d bytes", LB_NAME_MAX - 1);
			return LB_EXIT_USAGE;
		}
		snprintf(spec->name, sizeof spec->name, "%s", r->arg);
		return LB_CLI_CONTINUE;
	}
	lb_cli_err("internal error: flag %d not handled", r->id);
	return LB_EXIT_FAIL;
}

/* "A-B" or "A", checked against the job's frames. */
static int
apply_range(lb_cli_render_args *a, const char *s)
{
	int frames = a->spec.frames;
	long first, last;
	char *end;

	a->run.first = 0;
	a->run.last = frames - 1;
	if (s == NULL)
		return LB_CLI_CONTINUE;
	if (s[0] < '0' || s[0] > '9')
		goto bad;
	first = strtol(s, &end, 10);
	last = first;
	if (*end == '-') {
		if (end[1] < '0' || end[1] > '9')
			goto bad;
		last = strtol(end + 1, &end, 10);
	}
	if (*end != '\0')
		goto bad;
	if (first > last) {
		lb_cli_err("--range: '%s' ends before it starts", s);
		return LB_EXIT_USAGE;
	}
	if (last >= frames) {
		lb_cli_err("--range: '%s' is outside the job's frames 0..%d", s,
			   frames - 1);
		return LB_EXIT_USAGE;
	}
	a->run.first = (int)first;
	a->run.last = (int)last;
	return LB_CLI_CONTINUE;
bad:
	lb_cli_err("--range: expected A-B or A (0-based frame numbers), not '%s'",
		   s);
	return LB_EXIT_USAGE;
}

/* Read and parse the job file, paths relative to its folder. */
static int
load_job(lb_spec *spec, const char *path)
{
	unsigned char *text = NULL;
	size_t len = 0;
	lb_error err;
	char *dir;
	int rc;

	lb_error_clear(&err);
	if (lb_file_read(path, LB_JOB_MAX_BYTES, &text, &len, &err) < 0) {
		lb_cli_name_file(&err, path);
		lb_cli_err("%s", err.msg);
		return LB_EXIT_USAGE;
	}
	dir = lb_cli_dirname(path);
	if (dir == NULL) {
		free(text);
		lb_cli_err("out of memory");
		return LB_EXIT_FAIL;
	}
	rc = lb_job_parse((const char *)text, len, spec, 0, lb_cli_resolve_path,
			  dir, &err);
	free(dir);
	free(text);
	if (rc < 0) {
		lb_spec_init(spec);
		lb_cli_err("%s: %s", path, err.msg);
		return LB_EXIT_USAGE;
	}
	return LB_CLI_CONTINUE;
}

/* getopt_long's table: the fixed flags and one per table number. */
static struct option *
long_options(void)
{
	size_t n = 0, i = 0;
	struct option *o;

	for (size_t g = 0; g < NGROUPS; g++)
		for (const flag_doc *f = flag_groups[g]; f->name; f++)
			n++;
	for (const lb_param_def *d = lb_param_defs; d->key; d++)
		n++;
	for (const lb_enum_def *d = lb_enum_defs; d->key; d++)
		n++;
	o = calloc(n + 1, sizeof *o);
	if (o == NULL)
		return NULL;
	for (size_t g = 0; g < NGROUPS; g++)
		for (const flag_doc *f = flag_groups[g]; f->name; f++)
			o[i++] = (struct option){ f->name, f->has_arg, NULL, f->val };
	for (const lb_param_def *d = lb_param_defs; d->key; d++)
		if (d->flag != NULL)
			o[i++] = (struct option){ d->flag, required_argument, NULL,
						  OPT_PARAM + (int)(d - lb_param_defs) };
	for (const lb_enum_def *d = lb_enum_defs; d->key; d++)
		o[i++] = (struct option){ d->flag, required_argument, NULL,
					  OPT_ENUM + (int)(d - lb_enum_defs) };
	return o;
}

int
lb_cli_render_parse(int argc, char **argv, lb_cli_render_args *a)
{
	struct option *opts;
	flag_rec *recs;
	apply_state st = { 0 };
	const char *job = NULL;
	lb_error err;
	int nrec = 0, c, rc = LB_CLI_CONTINUE;

	memset(a, 0, sizeof *a);
	lb_spec_init(&a->spec);
	a->run.out_dir = LB_CLI_DEFAULT_OUT;
	a->run.threads = lb_cli_default_threads();
	a->run.progress = LB_PROGRESS_AUTO;

	opts = long_options();
	recs = calloc((size_t)argc + 1, sizeof *recs);
	if (opts == NULL || recs == NULL) {
		free(opts);
		free(recs);
		lb_cli_err("out of memory");
		return LB_EXIT_FAIL;
	}
	optind = 1;
	opterr = 0;
	while ((c = getopt_long(argc, argv, ":e:n:o:h", opts, NULL)) != -1) {
		if (c == '?' || c == ':') {
			rc = lb_cli_bad_option("render", c, argv);
			goto out;
		}
		if (c == 'h') {
			render_help();
			rc = LB_EXIT_OK;
			goto out;
		}
		if (c == OPT_VERSION) {
			printf("litblit %s\n", PACKAGE_VERSION);
			rc = LB_EXIT_OK;
			goto out;
		}
		recs[nrec].id = c;
		recs[nrec++].arg = optarg;
	}
	if (optind < argc)
		job = argv[optind++];
	if (optind < argc) {
		lb_cli_err("render: unexpected argument '%s' (one job file at most)",
			   argv[optind]);
		rc = LB_EXIT_USAGE;
		goto out;
	}
	if (job != NULL && (rc = load_job(&a->spec, job)) != LB_CLI_CONTINUE)
		goto out;
	for (int i = 0; i < nrec && rc == LB_CLI_CONTINUE; i++)
		rc = apply_flag(a, &st, &recs[i]);
	if (rc != LB_CLI_CONTINUE)
		goto out;
	/* a sequence from flags sets the frame count unless --frames did */
	if (st.normals_from_flags && a->spec.n_normals > 1 && !st.frames_set)
		a->spec.frames = a->spec.n_normals;
	if (a->spec.exemplar == NULL) {
		lb_cli_err("exemplar: required (give -e FILE, or a job file with \"exemplar\")");
		rc = LB_EXIT_USAGE;
		goto out;
	}
	if (a->spec.n_normals == 0) {
		lb_cli_err("normals: required (give -n FILE, or a job file with \"normals\")");
		rc = LB_EXIT_USAGE;
		goto out;
	}
	lb_error_clear(&err);
	if (lb_spec_check(&a->spec, &err) < 0) {
		lb_cli_err("%s", err.msg);
		rc = LB_EXIT_USAGE;
		goto out;
	}
	rc = apply_range(a, st.range);
out:
	free(opts);
	free(recs);
	return rc;
}

void
lb_cli_render_args_free(lb_cli_render_args *a)
{
	lb_spec_free(&a->spec);
}
