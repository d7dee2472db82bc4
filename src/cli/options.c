/* Flags of `litblit render` and `litblit preview`: the table of the fixed
 * flags (name, argument, help text, in help order), which getopt's options
 * are built from and help.c prints, and their parsing. Two passes:
 * getopt_long collects every flag first, so that the job file (a
 * positional argument) is read before the flags override its fields,
 * whatever their order on the line. Numeric flags come from the
 * lb_param_defs table and the guide's choices from lb_enum_defs: their
 * names, defaults, ranges, help and error messages are the tables'. */
#include "config.h"

#include "cli/options.h"

#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "cli/cli.h"
#include "cli/job_flags.h"
#include "cli/parse.h"
#include "cli/report.h"
#include "core/preview.h"
#include "io/job.h"

int
lb_cli_default_threads(void)
{
	long n = sysconf(_SC_NPROCESSORS_ONLN);

	return n < 1 ? 1 : n > 1024 ? 1024 : (int)n;
}

const lb_cli_flag lb_cli_inputs_flags[] = {
	{ "exemplar", required_argument, 'e', "FILE",
	  "the painting (PNG): a lit sphere, or any shape with --exemplar-normals" },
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
	{ "exemplar-normals", required_argument, LB_OPT_EX_NORMALS, "FILE",
	  "the exemplar's own normal map (PNG or OpenEXR, the exemplar's size), for an exemplar painted on another shape than the sphere, such as a render of the character; its conventions are the --exemplar-* flags' [exemplar_normals]" },
	{ "exemplar-exr-layer", required_argument, LB_OPT_EX_EXR_LAYER, "NAME",
	  "the EXR layer of the exemplar's normals (default: as --exr-layer's) [exemplar_guide.layer]" },
	{ "exemplar-camera", required_argument, LB_OPT_EX_CAMERA, "FILE.json",
	  "the camera-to-world 4x4 matrix of the exemplar's normal map, for --exemplar-space world [exemplar_guide.camera]" },
	{ NULL, 0, 0, NULL, NULL }
};

const lb_cli_flag lb_cli_output_flags[] = {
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

const lb_cli_flag lb_cli_method_flags[] = {
	{ "theta", required_argument, LB_OPT_THETA, "A:B", NULL },
	{ "phi", required_argument, LB_OPT_PHI, "A:B", NULL },
	{ "local", required_argument, LB_OPT_LOCAL, "X,Y,R,S",
	  "local edit (pseudo point light) at X,Y (fractions of width, height), radius R (fraction of width), strength S; ,DX,DY,DZ sets its direction (default 0,0,1); repeatable" },
	{ NULL, 0, 0, NULL, NULL }
};

const lb_cli_flag lb_cli_run_flags[] = {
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
const lb_cli_flag lb_cli_preview_own_flags[] = {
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
	lb_cli_inputs_flags, lb_cli_output_flags, lb_cli_method_flags,
	lb_cli_run_flags, NULL
};

const lb_cli_flag *const lb_cli_preview_flags[] = {
	lb_cli_inputs_flags, lb_cli_method_flags, lb_cli_preview_own_flags, NULL
};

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

static int
apply_normal(lb_spec *spec, apply_state *st, const char *arg)
{
	return lb_cli_apply_refs(&spec->normals, &spec->n_normals,
			  &st->normals_from_flags, "normals", arg);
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

	if (lb_cli_parse_number(arg, &v) < 0) {
		lb_cli_err("--%s: '%s' is not a number (%s)", d->flag, arg,
			   d->key);
		return LB_EXIT_USAGE;
	}
	lb_error_clear(&err);
	if (lb_param_set(spec, d, v, &err) < 0) {
		lb_cli_err_report(&err);
		return LB_EXIT_USAGE;
	}
	if (strcmp(d->key, "frames") == 0)
		st->frames_set = 1;
	return LB_CLI_CONTINUE;
}

/* A path flag (-e, --exemplar-normals): the spec owns a copy. */
static int
set_path(char **dst, const char *arg)
{
	char *copy = strdup(arg);

	if (copy == NULL) {
		lb_cli_err("out of memory");
		return LB_EXIT_FAIL;
	}
	free(*dst);
	*dst = copy;
	return LB_CLI_CONTINUE;
}

/* An EXR layer flag into its fixed buffer of cap bytes. */
static int
set_layer(char *dst, size_t cap, const char *flag, const char *arg)
{
	if (strlen(arg) >= cap) {
		lb_cli_err("--%s: at most %zu bytes", flag, cap - 1);
		return LB_EXIT_USAGE;
	}
	snprintf(dst, cap, "%s", arg);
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
		return set_path(&spec->exemplar, r->arg);
	case 'n':
		return apply_normal(spec, st, r->arg);
	case 'o':
		a->run.out_dir = r->arg;
		return LB_CLI_CONTINUE;
	case LB_OPT_RANGE:
		st->range = r->arg;
		return LB_CLI_CONTINUE;
	case LB_OPT_THETA:
		return lb_cli_apply_angles(spec, "theta", r->arg);
	case LB_OPT_PHI:
		return lb_cli_apply_angles(spec, "phi", r->arg);
	case LB_OPT_LOCAL:
		return lb_cli_apply_local(spec, &st->local_from_flags, r->arg);
	case LB_OPT_FLIPY:
		spec->flip_y = 1;
		return LB_CLI_CONTINUE;
	case LB_OPT_EXR_LAYER:
		return set_layer(spec->layer, sizeof spec->layer, "exr-layer",
				 r->arg);
	case LB_OPT_CAMERA:
		return lb_cli_apply_camera(spec, r->arg);
	case LB_OPT_EX_NORMALS:
		return set_path(&spec->exemplar_normals, r->arg);
	case LB_OPT_EX_EXR_LAYER:
		return set_layer(spec->ex_layer, sizeof spec->ex_layer,
				 "exemplar-exr-layer", r->arg);
	case LB_OPT_EX_CAMERA:
		return lb_cli_apply_exemplar_camera(spec, r->arg);
	case LB_OPT_POSITION:
		return lb_cli_apply_refs(&spec->position, &spec->n_position,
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

/* The job after its flags: the inputs it needs, the spec's own checks,
 * the range and --animation. */
static int
check_job(lb_cli_render_args *a, const apply_state *st)
{
	lb_error err;
	int rc;

	/* a sequence from flags sets the frame count unless --frames did */
	if (st->normals_from_flags && a->spec.n_normals > 1 && !st->frames_set)
		a->spec.frames = a->spec.n_normals;
	if (a->spec.exemplar == NULL) {
		lb_cli_err("exemplar: required (give -e FILE, or a job file with \"exemplar\")");
		return LB_EXIT_USAGE;
	}
	if (a->spec.n_normals == 0) {
		lb_cli_err("normals: required (give -n FILE, or a job file with \"normals\")");
		return LB_EXIT_USAGE;
	}
	lb_error_clear(&err);
	if (lb_spec_check(&a->spec, &err) < 0) {
		lb_cli_err_report(&err);
		return LB_EXIT_USAGE;
	}
	rc = apply_range(a, st->range);
	if (rc == LB_CLI_CONTINUE)
		rc = check_animation(a, st);
	return rc;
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

int
lb_cli_job_parse(const lb_cli_cmd *cmd, int argc, char **argv,
		 lb_cli_render_args *a)
{
	struct option *opts;
	flag_rec *recs;
	apply_state st = { 0 };
	const char *job = NULL;
	char shorts[64];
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
			lb_cli_version();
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
	if (rc == LB_CLI_CONTINUE)
		rc = check_job(a, &st);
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
