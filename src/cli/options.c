/* Flags of `litblit render`. Two passes: getopt_long collects every flag
 * first, so that the job file (a positional argument) is read before the
 * flags override its fields, whatever their order on the line. Numeric flags
 * come from the lb_param_defs table: their names, defaults, ranges, help and
 * error messages are the table's; the other flags' names come from help.c's
 * table, which the help prints. */
#include "config.h"

#include "cli/options.h"

#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "cli/cli.h"
#include "cli/encode.h"
#include "cli/help.h"
#include "cli/inputs.h"
#include "core/preview.h"
#include "io/file.h"
#include "io/job.h"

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
	const char *anim_flag;	/* --quality or --background, seen */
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

/* A table choice (--mode NAME), or a set as a comma list (--layers
 * final,base); the values and messages are the table's. */
static int
apply_choice(lb_spec *spec, const lb_enum_def *d, const char *arg)
{
	char buf[256], *s, *comma;
	const char *names[33];	/* a set's first bad name is among them */
	size_t n = 0;
	lb_error err;
	int rc;

	lb_error_clear(&err);
	if (!d->set) {
		rc = lb_enum_set(spec, d, arg, &err);
	} else if (strlen(arg) >= sizeof buf) {
		lb_cli_err("--%s: list too long", d->flag);
		return LB_EXIT_USAGE;
	} else {
		snprintf(buf, sizeof buf, "%s", arg);
		for (s = buf; n < sizeof names / sizeof names[0]; s = comma + 1) {
			comma = strchr(s, ',');
			if (comma != NULL)
				*comma = '\0';
			names[n++] = s;
			if (comma == NULL)
				break;
		}
		rc = lb_enum_set_names(spec, d, names, n, &err);
	}
	if (rc < 0) {
		lb_cli_err("--%s '%s': %s", d->flag, arg, err.msg);
		return LB_EXIT_USAGE;
	}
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

	if (r->id >= LB_OPT_ENUM)
		return apply_choice(spec, &lb_enum_defs[r->id - LB_OPT_ENUM],
				    r->arg);
	if (r->id >= LB_OPT_PARAM)
		return apply_param(spec, st, &lb_param_defs[r->id - LB_OPT_PARAM],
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
	case LB_OPT_RANGE:
		st->range = r->arg;
		return LB_CLI_CONTINUE;
	case LB_OPT_THETA:
		return apply_angles(spec, "theta", r->arg);
	case LB_OPT_PHI:
		return apply_angles(spec, "phi", r->arg);
	case LB_OPT_LOCAL:
		return apply_local(spec, st, r->arg);
	case LB_OPT_FLIPY:
		spec->flip_y = 1;
		return LB_CLI_CONTINUE;
	case LB_OPT_EXR_LAYER:
		if (strlen(r->arg) >= sizeof spec->layer) {
			lb_cli_err("--exr-layer: at most %zu bytes",
				   sizeof spec->layer - 1);
			return LB_EXIT_USAGE;
		}
		snprintf(spec->layer, sizeof spec->layer, "%s", r->arg);
		return LB_CLI_CONTINUE;
	case LB_OPT_CAMERA:
		return apply_camera(spec, r->arg);
	case LB_OPT_POSITION:
		return apply_refs(&spec->position, &spec->n_position,
				  &st->position_from_flags, "position", r->arg);
	case LB_OPT_THREADS:
		return lb_cli_parse_threads(r->arg, &a->run.threads);
	case LB_OPT_PROGRESS:
		return lb_cli_parse_progress(r->arg, &a->run.progress);
	case LB_OPT_OVERWRITE:
		a->run.overwrite = 1;
		return LB_CLI_CONTINUE;
	case LB_OPT_DUMP:
		a->dump_job = 1;
		return LB_CLI_CONTINUE;
	case LB_OPT_ANIMATION:
		a->animation = r->arg;
		return lb_cli_anim_format("animation", r->arg, &a->anim);
	case LB_OPT_QUALITY:
		st->anim_flag = "quality";
		return lb_cli_parse_quality("quality", r->arg, &a->anim.quality);
	case LB_OPT_BACKGROUND:
		st->anim_flag = "background";
		return lb_cli_parse_background("background", r->arg,
					       a->anim.background);
	case 'f': {	/* preview; checked against the job's frames after */
		const lb_param_def *d = lb_param_find("frames");

		return lb_cli_parse_int("frame", r->arg, 0,
					d != NULL ? (int)d->max - 1 : 9999,
					&a->frame);
	}
	case 's':
		return lb_cli_parse_int("size", r->arg, LB_PREVIEW_MIN_SIZE,
					LB_PREVIEW_MAX_SIZE, &a->size);
	case LB_OPT_NAME:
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

/* --animation goes with the whole job's final layer; --quality and
 * --background only with it. */
static int
check_animation(lb_cli_render_args *a, const apply_state *st)
{
	if (a->animation == NULL) {
		if (st->anim_flag != NULL) {
			lb_cli_err("--%s: only with --animation FILE", st->anim_flag);
			return LB_EXIT_USAGE;
		}
		return LB_CLI_CONTINUE;
	}
	if (st->range != NULL) {
		lb_cli_err("--animation: not with --range: a range is one worker's part of the frames; encode the whole output folder afterwards with litblit encode DIR -o %s",
			   a->animation);
		return LB_EXIT_USAGE;
	}
	if (!(a->spec.layers & LB_LAYER_BIT(LB_LAYER_FINAL))) {
		lb_cli_err("--animation: is made of the final layer, which --layers leaves out (add final, or encode another layer with litblit encode --layer)");
		return LB_EXIT_USAGE;
	}
	a->anim.fps = a->spec.fps;
	return LB_CLI_CONTINUE;
}

int
lb_cli_load_job(lb_spec *spec, const char *path)
{
	unsigned char *text = NULL;
	size_t len = 0;
	lb_error err;
	char *dir;
	int rc;

	lb_error_clear(&err);
	if (lb_file_read(path, LB_JOB_MAX_BYTES, &text, &len, &err) < 0) {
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

/* getopt_long's table: the fixed flags of `groups` and one per table
 * number; and the short options into shorts (":e:n:o:h"). */
static struct option *
long_options(const lb_cli_flag *const *groups, char *shorts, size_t cap)
{
	size_t n = 0, i = 0, ns = 0;
	struct option *o;

	shorts[ns++] = ':';
	for (size_t g = 0; groups[g] != NULL; g++)
		for (const lb_cli_flag *f = groups[g]; f->name; f++) {
			n++;
			if (f->val > 0 && f->val < 256 && ns + 3 < cap) {
				shorts[ns++] = (char)f->val;
				if (f->has_arg == required_argument)
					shorts[ns++] = ':';
			}
		}
	shorts[ns] = '\0';
	for (const lb_param_def *d = lb_param_defs; d->key; d++)
		n++;
	for (const lb_enum_def *d = lb_enum_defs; d->key; d++)
		n++;
	o = calloc(n + 1, sizeof *o);
	if (o == NULL)
		return NULL;
	for (size_t g = 0; groups[g] != NULL; g++)
		for (const lb_cli_flag *f = groups[g]; f->name; f++)
			o[i++] = (struct option){ f->name, f->has_arg, NULL, f->val };
	for (const lb_param_def *d = lb_param_defs; d->key; d++)
		if (d->flag != NULL)
			o[i++] = (struct option){ d->flag, required_argument, NULL,
						  LB_OPT_PARAM + (int)(d - lb_param_defs) };
	for (const lb_enum_def *d = lb_enum_defs; d->key; d++)
		o[i++] = (struct option){ d->flag, required_argument, NULL,
					  LB_OPT_ENUM + (int)(d - lb_enum_defs) };
	return o;
}

const lb_cli_cmd lb_cli_render_cmd = {
	"render", lb_cli_render_flags, lb_cli_render_help, LB_CLI_DEFAULT_OUT
};

const lb_cli_cmd lb_cli_preview_cmd = {
	"preview", lb_cli_preview_flags, lb_cli_preview_help, "preview.png"
};

int
lb_cli_render_parse(int argc, char **argv, lb_cli_render_args *a)
{
	return lb_cli_job_parse(&lb_cli_render_cmd, argc, argv, a);
}

int
lb_cli_job_parse(const lb_cli_cmd *cmd, int argc, char **argv,
		 lb_cli_render_args *a)
{
	struct option *opts;
	flag_rec *recs;
	apply_state st = { 0 };
	const char *job = NULL;
	char shorts[64];
	lb_error err;
	int nrec = 0, c, rc = LB_CLI_CONTINUE;

	memset(a, 0, sizeof *a);
	lb_spec_init(&a->spec);
	a->run.out_dir = cmd->default_out;
	a->run.threads = lb_cli_default_threads();
	a->run.progress = LB_PROGRESS_AUTO;
	a->size = LB_PREVIEW_DEFAULT_SIZE;
	lb_anim_opts_init(&a->anim);

	opts = long_options(cmd->groups, shorts, sizeof shorts);
	recs = calloc((size_t)argc + 1, sizeof *recs);
	if (opts == NULL || recs == NULL) {
		free(opts);
		free(recs);
		lb_cli_err("out of memory");
		return LB_EXIT_FAIL;
	}
	optind = 1;
	opterr = 0;
	while ((c = getopt_long(argc, argv, shorts, opts, NULL)) != -1) {
		if (c == '?' || c == ':') {
			rc = lb_cli_bad_option(cmd->name, c, argv);
			goto out;
		}
		if (c == 'h') {
			cmd->help();
			rc = LB_EXIT_OK;
			goto out;
		}
		if (c == LB_OPT_VERSION) {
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
		lb_cli_err("%s: unexpected argument '%s' (one job file at most)",
			   cmd->name, argv[optind]);
		rc = LB_EXIT_USAGE;
		goto out;
	}
	if (job != NULL && (rc = lb_cli_load_job(&a->spec, job)) != LB_CLI_CONTINUE)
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
	if (rc == LB_CLI_CONTINUE)
		rc = check_animation(a, &st);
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
