/* The job document: JSON (jansson) to lb_spec and back. Every number that
 * lives in lb_spec is checked against lb_param_defs (range, integrality, the
 * message); this file checks the rest (strings, enums, lists, lighting,
 * local edits) and the shape of the document. */
#include "job.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* A field path ("edits.local[3].radius") fits the error's field slot. */
#define PATH_LEN LB_ERROR_FIELD_MAX

/* Integers beyond 2^53 do not survive the trip through double. */
#define EXACT_INT_MAX 9007199254740992LL

/* ---- paths and table look-ups ---- */

/* "prefix.key", or "key" at the top level; an over-long user key is cut and
 * marked with "..." (it only ever ends up in an unknown-field message). */
static void
path_join(char *buf, size_t size, const char *prefix, const char *key)
{
	int r;

	if (prefix[0] != '\0')
		r = snprintf(buf, size, "%s.%s", prefix, key);
	else
		r = snprintf(buf, size, "%s", key);
	if (r < 0)
		buf[0] = '\0';
	else if ((size_t)r >= size && size >= 4)
		memcpy(buf + size - 4, "...", 4);
}

/* "prefix[i]". Prefixes are the parser's own, so this always fits. */
static void
path_index(char *buf, size_t size, const char *prefix, size_t i)
{
	int r = snprintf(buf, size, "%s[%zu]", prefix, i);

	if (r < 0 || (size_t)r >= size)
		buf[0] = '\0';
}

/* The table entry whose key is exactly `key` (lb_param_find also matches
 * CLI flags, which are not document paths). */
static const lb_param_def *
def_by_key(const char *key)
{
	for (const lb_param_def *d = lb_param_defs; d->key != NULL; d++)
		if (strcmp(d->key, key) == 0)
			return d;
	return NULL;
}

/* The choice whose key is exactly `key` (not a CLI flag). */
static const lb_enum_def *
enum_by_key(const char *key)
{
	for (const lb_enum_def *d = lb_enum_defs; d->key != NULL; d++)
		if (strcmp(d->key, key) == 0)
			return d;
	return NULL;
}

static const lb_param_def *
need_def(const char *key, lb_error *err)
{
	const lb_param_def *d = def_by_key(key);

	if (d == NULL)
		lb_error_set(err, LB_EINTERNAL, key,
			     "%s: missing from the defaults table", key);
	return d;
}

/* A JSON number as a double; anything else, and integers too large to be
 * exact, become NaN so that lb_param_set reports the accepted range. */
static double
json_num(const json_t *v)
{
	if (json_is_integer(v)) {
		json_int_t i = json_integer_value(v);

		if (i > EXACT_INT_MAX || i < -EXACT_INT_MAX)
			return NAN;
		return (double)i;
	}
	if (json_is_real(v))
		return json_real_value(v);
	return NAN;
}

/* Check `v` against a (possibly narrowed) copy of a table entry, reporting
 * under `path`, and hand back the value without touching the job's spec. */
static int
table_value(const lb_param_def *tmpl, const char *path, const json_t *v,
	    double *out, lb_error *err)
{
	lb_param_def d = *tmpl;
	lb_spec scratch;

	d.key = path;
	lb_spec_init(&scratch);
	if (lb_param_set(&scratch, &d, json_num(v), err) != 0)
		return -1;
	*out = lb_param_get(&scratch, &d);
	return 0;
}

static int
missing(lb_error *err, const char *path)
{
	return lb_error_set(err, LB_EINVAL, path, "%s: required field is missing",
			    path);
}

/* ---- shape of an object ---- */

static int
in_list(const char *const *names, const char *key)
{
	for (; *names != NULL; names++)
		if (strcmp(*names, key) == 0)
			return 1;
	return 0;
}

/* Reject members of `obj` that are neither in `names` nor a table entry
 * directly under `prefix`. Reports the first one in document order. */
static int
check_fields(const json_t *obj, const char *prefix, const char *const *names,
	     lb_error *err)
{
	const char *key;
	json_t *v;

	json_object_foreach((json_t *)obj, key, v) {
		char path[PATH_LEN];
		const lb_param_def *d;

		if (in_list(names, key))
			continue;
		path_join(path, sizeof path, prefix, key);
		d = def_by_key(path);
		if (d != NULL && lb_param_leaf(d, prefix) != NULL)
			continue;	/* a number of the table, e.g. params.k */
		if (enum_by_key(path) != NULL)
			continue;	/* a choice of the table, e.g. guide.y */
		return lb_error_set(err, LB_EINVAL, path, "%s: unknown field",
				    path);
	}
	return 0;
}

/* Every table entry directly under `prefix` that `obj` gives, stored into
 * the spec by lb_param_set (wrong JSON types get its range message too). */
static int
parse_numbers(const json_t *obj, const char *prefix, lb_spec *spec,
	      lb_error *err)
{
	for (const lb_param_def *d = lb_param_defs; d->key != NULL; d++) {
		const char *leaf = lb_param_leaf(d, prefix);
		const json_t *v;

		if (leaf == NULL || (v = json_object_get(obj, leaf)) == NULL)
			continue;
		if (lb_param_set(spec, d, json_num(v), err) != 0)
			return -1;
	}
	return 0;
}

/* An optional member that must be an object; *out = NULL when absent. */
static int
get_object(const json_t *parent, const char *key, const char *path,
	   const json_t **out, lb_error *err)
{
	const json_t *v = json_object_get(parent, key);

	*out = NULL;
	if (v == NULL)
		return 0;
	if (!json_is_object(v))
		return lb_error_set(err, LB_EINVAL, path, "%s: must be an object",
				    path);
	*out = v;
	return 0;
}

/* ---- enums ---- */

typedef struct enum_kind {
	const char *(*name)(int);
	int (*parse)(const char *, int *);
	int count;
} enum_kind;

static const char *mode_name(int i) { return lb_mode_name((lb_mode)i); }
static const char *sampling_name(int i) { return lb_sampling_name((lb_sampling)i); }
static const char *interp_name(int i) { return lb_interp_name((lb_interp)i); }
static const char *layer_name(int i) { return lb_layer_name((lb_layer)i); }

static int
mode_parse(const char *s, int *out)
{
	lb_mode m;

	if (lb_mode_parse(s, &m) != 0)
		return -1;
	*out = (int)m;
	return 0;
}

static int
sampling_parse(const char *s, int *out)
{
	lb_sampling m;

	if (lb_sampling_parse(s, &m) != 0)
		return -1;
	*out = (int)m;
	return 0;
}

static int
interp_parse(const char *s, int *out)
{
	lb_interp m;

	if (lb_interp_parse(s, &m) != 0)
		return -1;
	*out = (int)m;
	return 0;
}

static int
layer_parse(const char *s, int *out)
{
	lb_layer m;

	if (lb_layer_parse(s, &m) != 0)
		return -1;
	*out = (int)m;
	return 0;
}

static const enum_kind mode_kind = { mode_name, mode_parse, LB_MODE_STYLEBLIT + 1 };
static const enum_kind sampling_kind = { sampling_name, sampling_parse,
					 LB_SAMPLING_BILINEAR + 1 };
static const enum_kind interp_kind = { interp_name, interp_parse, LB_INTERP_LINEAR + 1 };
static const enum_kind layer_kind = { layer_name, layer_parse, LB_NLAYERS };

/* "a, b, c" of every name of the enum. */
static void
enum_list(const enum_kind *k, char *buf, size_t size)
{
	size_t used = 0;

	buf[0] = '\0';
	for (int i = 0; i < k->count; i++) {
		int r = snprintf(buf + used, size - used, "%s%s",
				 i > 0 ? ", " : "", k->name(i));

		if (r < 0 || (size_t)r >= size - used)
			return;
		used += (size_t)r;
	}
}

static int
parse_enum(const json_t *v, const char *path, const enum_kind *k, int *out,
	   lb_error *err)
{
	char list[256];

	if (json_is_string(v) &&
	    strlen(json_string_value(v)) == json_string_length(v) &&
	    k->parse(json_string_value(v), out) == 0)
		return 0;
	enum_list(k, list, sizeof list);
	return lb_error_set(err, LB_EINVAL, path, "%s: must be one of %s", path,
			    list);
}

/* ---- strings ---- */

static int
parse_name(const json_t *v, lb_spec *spec, lb_error *err)
{
	const char *s;
	size_t n;

	if (!json_is_string(v))
		goto bad;
	s = json_string_value(v);
	n = json_string_length(v);
	if (n >= sizeof spec->name)
		goto bad;
	for (size_t i = 0; i < n; i++) {
		unsigned char c = (unsigned char)s[i];

		/* UTF-8 is fine (jansson validated it); control bytes are not */
		if (c < 0x20 || c == 0x7f)
			goto bad;
	}
	memcpy(spec->name, s, n);
	spec->name[n] = '\0';
	return 0;
bad:
	return lb_error_set(err, LB_EINVAL, "name",
			    "name: must be a string of at most %zu printable characters",
			    sizeof spec->name - 1);
}

/* A reference (path or asset id) through the resolver into *out. */
static int
parse_ref(const json_t *v, const char *path, lb_job_resolve_fn resolve,
	  void *ctx, char **out, lb_error *err)
{
	const char *s;

	if (!json_is_string(v) || json_string_length(v) == 0 ||
	    strlen(json_string_value(v)) != json_string_length(v))
		return lb_error_set(err, LB_EINVAL, path,
				    "%s: must be a non-empty string (a file path or asset id)",
				    path);
	s = json_string_value(v);
	if (resolve == NULL) {
		*out = strdup(s);
		if (*out == NULL)
			return lb_error_nomem(err, path);
		return 0;
	}
	*out = NULL;
	if (resolve(ctx, path, s, out, err) != 0)
		return -1;	/* the resolver wrote the message */
	if (*out == NULL)
		return lb_error_set(err, LB_EINTERNAL, path,
				    "%s: the resolver returned no reference", path);
	return 0;
}

/* One reference or a list of them (normals, guide.position) into *list
 * and *n, which the spec owns from the first on. */
static int
parse_refs(const json_t *v, const char *field, lb_job_resolve_fn resolve,
	   void *ctx, char ***list, int *n_out, lb_error *err)
{
	size_t n;

	if (json_is_string(v)) {
		*list = calloc(1, sizeof **list);
		if (*list == NULL)
			return lb_error_nomem(err, field);
		if (parse_ref(v, field, resolve, ctx, &(*list)[0], err) != 0)
			return -1;
		*n_out = 1;
		return 0;
	}
	n = json_is_array(v) ? json_array_size(v) : 0;
	if (n < 1 || n > LB_MAX_NORMALS)
		return lb_error_set(err, LB_EINVAL, field,
				    "%s: must be a string or an array of 1..%d strings",
				    field, LB_MAX_NORMALS);
	*list = calloc(n, sizeof **list);
	if (*list == NULL)
		return lb_error_nomem(err, field);
	for (size_t i = 0; i < n; i++) {
		char path[PATH_LEN];

		path_index(path, sizeof path, field, i);
		if (parse_ref(json_array_get(v, i), path, resolve, ctx,
			      &(*list)[i], err) != 0)
			return -1;
		*n_out = (int)i + 1;	/* owned from here on */
	}
	return 0;
}

/* ---- guide: the maps' conventions ---- */

/* One 4x4 matrix of finite numbers, as nested rows. */
static int
parse_matrix(const json_t *v, const char *path, double m[16], lb_error *err)
{
	if (!json_is_array(v) || json_array_size(v) != 4)
		goto bad;
	for (size_t r = 0; r < 4; r++) {
		const json_t *row = json_array_get(v, r);

		if (!json_is_array(row) || json_array_size(row) != 4)
			goto bad;
		for (size_t c = 0; c < 4; c++) {
			double x = json_num(json_array_get(row, c));

			if (!isfinite(x) || fabs(x) > 1e9)
				goto bad;
			m[r * 4 + c] = x;
		}
	}
	return 0;
bad:
	return lb_error_set(err, LB_EINVAL, path,
			    "%s: must be a 4x4 camera-to-world matrix as 4 rows of 4 numbers",
			    path);
}

/* guide.camera: one matrix, or a list of them (one per map). */
static int
parse_camera(const json_t *v, lb_spec *spec, lb_error *err)
{
	const json_t *first = json_array_get(v, 0);
	int list = json_is_array(first) && json_is_array(json_array_get(first, 0));
	size_t n = list ? json_array_size(v) : 1;

	if (n > LB_MAX_NORMALS)
		return lb_error_set(err, LB_EINVAL, "guide.camera",
				    "guide.camera: at most %d matrices",
				    LB_MAX_NORMALS);
	spec->camera = calloc(n, sizeof *spec->camera);
	if (spec->camera == NULL)
		return lb_error_nomem(err, "guide.camera");
	for (size_t i = 0; i < n; i++) {
		char path[PATH_LEN];

		if (list)
			path_index(path, sizeof path, "guide.camera", i);
		else
			snprintf(path, sizeof path, "guide.camera");
		if (parse_matrix(list ? json_array_get(v, i) : v, path,
				 spec->camera[i], err) != 0)
			return -1;
	}
	spec->n_camera = (int)n;
	return 0;
}

/* guide.layer: an EXR layer prefix, "" for auto. */
static int
parse_layer_name(const json_t *v, lb_spec *spec, lb_error *err)
{
	const char *s = json_string_value(v);
	size_t n = json_string_length(v);

	if (s == NULL || strlen(s) != n || n >= sizeof spec->layer)
		goto bad;
	for (size_t i = 0; i < n; i++)
		if ((unsigned char)s[i] < 0x20 || s[i] == 0x7f)
			goto bad;
	memcpy(spec->layer, s, n + 1);
	return 0;
bad:
	return lb_error_set(err, LB_EINVAL, "guide.layer",
			    "guide.layer: must be an EXR layer name of at most %zu printable characters",
			    sizeof spec->layer - 1);
}

static int
parse_guide(const json_t *doc, lb_spec *spec, lb_job_resolve_fn resolve,
	    void *ctx, lb_error *err)
{
	static const char *const fields[] = { "camera", "layer", "position", NULL };
	const json_t *o, *v;
	int flip_y = spec->flip_y;

	if (get_object(doc, "guide", "guide", &o, err) != 0)
		return -1;
	if (o == NULL)
		return 0;
	if (check_fields(o, "guide", fields, err) != 0 ||
	    parse_numbers(o, "guide", spec, err) != 0)
		return -1;
	for (const lb_enum_def *d = lb_enum_defs; d->key != NULL; d++) {
		const char *leaf = d->key + strlen("guide.");

		if (strncmp(d->key, "guide.", 6) != 0 ||
		    (v = json_object_get(o, leaf)) == NULL)
			continue;
		if (lb_enum_set(spec, d, json_is_string(v) ? json_string_value(v)
							   : NULL, err) != 0)
			return -1;
	}
	if (json_object_get(doc, "flip_y") != NULL &&
	    json_object_get(o, "y") != NULL && flip_y != spec->flip_y)
		return lb_error_set(err, LB_EINVAL, "guide.y",
				    "guide.y: \"%s\" disagrees with flip_y: %s (give one of them)",
				    spec->flip_y ? "down" : "up",
				    flip_y ? "true" : "false");
	if ((v = json_object_get(o, "layer")) != NULL &&
	    parse_layer_name(v, spec, err) != 0)
		return -1;
	if ((v = json_object_get(o, "camera")) != NULL &&
	    parse_camera(v, spec, err) != 0)
		return -1;
	if ((v = json_object_get(o, "position")) != NULL &&
	    parse_refs(v, "guide.position", resolve, ctx, &spec->position,
		       &spec->n_position, err) != 0)
		return -1;
	return 0;
}

/* ---- lighting ---- */

/* "theta" / "phi": [start, end] or one number for a constant angle. */
static int
parse_angles(const json_t *v, const char *which, lb_spec *spec, lb_error *err)
{
	char path[PATH_LEN], k0[PATH_LEN], k1[PATH_LEN];
	const lb_param_def *d0, *d1;

	path_join(path, sizeof path, "lighting", which);
	path_index(k0, sizeof k0, path, 0);
	path_index(k1, sizeof k1, path, 1);
	if ((d0 = need_def(k0, err)) == NULL || (d1 = need_def(k1, err)) == NULL)
		return -1;
	if (json_is_number(v)) {
		lb_param_def c0 = *d0, c1 = *d1;

		c0.key = c1.key = path;
		if (lb_param_set(spec, &c0, json_num(v), err) != 0 ||
		    lb_param_set(spec, &c1, json_num(v), err) != 0)
			return -1;
		return 0;
	}
	if (json_is_array(v) && json_array_size(v) == 2) {
		if (lb_param_set(spec, d0, json_num(json_array_get(v, 0)), err) != 0 ||
		    lb_param_set(spec, d1, json_num(json_array_get(v, 1)), err) != 0)
			return -1;
		return 0;
	}
	return lb_error_set(err, LB_EINVAL, path,
			    "%s: must be [start, end] or a single number, degrees in %g..%g",
			    path, d0->min, d0->max);
}

/* One of a keyframe's members, required, checked against `tmpl`. */
static int
keyframe_member(const json_t *kf, const char *prefix, const char *key,
		const lb_param_def *tmpl, double *out, lb_error *err)
{
	char path[PATH_LEN];
	const json_t *v = json_object_get(kf, key);

	path_join(path, sizeof path, prefix, key);
	if (v == NULL)
		return missing(err, path);
	return table_value(tmpl, path, v, out, err);
}

/* Frame numbers count the shot's frames: they are checked against its
 * last (shot.frames - 1, or frames - 1 for a job that is the whole shot)
 * when the document fixes it, else only against the table's limit: the
 * CLI may still set --frames, and lb_spec_check has the last word either
 * way. */
static int
parse_keyframes(const json_t *v, lb_spec *spec, int frames_known,
		lb_error *err)
{
	static const char *const fields[] = { "frame", "theta", "phi", NULL };
	const lb_param_def *fd, *td, *pd;
	lb_param_def frame_def;
	size_t n = json_is_array(v) ? json_array_size(v) : 0;

	if (n < 1 || n > LB_MAX_KEYFRAMES)
		return lb_error_set(err, LB_EINVAL, "lighting.keyframes",
				    "lighting.keyframes: must be an array of 1..%d objects {frame, theta, phi}",
				    LB_MAX_KEYFRAMES);
	if ((fd = need_def("frames", err)) == NULL ||
	    (td = need_def("lighting.theta[0]", err)) == NULL ||
	    (pd = need_def("lighting.phi[0]", err)) == NULL)
		return -1;
	frame_def = *fd;
	frame_def.type = LB_PT_INT;
	frame_def.min = 0;
	frame_def.max = (spec->shot_frames > 0 ? spec->shot_frames :
			 frames_known ? spec->frames : fd->max) - 1;

	spec->keyframes = calloc(n, sizeof *spec->keyframes);
	if (spec->keyframes == NULL)
		return lb_error_nomem(err, "lighting.keyframes");
	for (size_t i = 0; i < n; i++) {
		const json_t *e = json_array_get(v, i);
		lb_keyframe *kf = &spec->keyframes[i];
		char path[PATH_LEN];
		double frame;

		path_index(path, sizeof path, "lighting.keyframes", i);
		if (!json_is_object(e))
			return lb_error_set(err, LB_EINVAL, path,
					    "%s: must be an object {frame, theta, phi}",
					    path);
		if (check_fields(e, path, fields, err) != 0 ||
		    keyframe_member(e, path, "frame", &frame_def, &frame, err) != 0 ||
		    keyframe_member(e, path, "theta", td, &kf->theta, err) != 0 ||
		    keyframe_member(e, path, "phi", pd, &kf->phi, err) != 0)
			return -1;
		kf->frame = (int)frame;
		spec->n_keyframes = (int)i + 1;
	}
	return 0;
}

static int
parse_lighting(const json_t *doc, lb_spec *spec, int frames_known,
	       lb_error *err)
{
	static const char *const fields[] = {
		"theta", "phi", "keyframes", "interpolation", NULL
	};
	const json_t *o, *theta, *phi, *kf, *v;
	int interp = 0;

	if (get_object(doc, "lighting", "lighting", &o, err) != 0)
		return -1;
	if (o == NULL)
		return 0;
	if (check_fields(o, "lighting", fields, err) != 0 ||
	    parse_numbers(o, "lighting", spec, err) != 0)
		return -1;
	theta = json_object_get(o, "theta");
	phi = json_object_get(o, "phi");
	kf = json_object_get(o, "keyframes");
	if (kf != NULL && (theta != NULL || phi != NULL))
		return lb_error_set(err, LB_EINVAL, "lighting",
				    "lighting: give either theta/phi or keyframes");
	if ((theta != NULL && parse_angles(theta, "theta", spec, err) != 0) ||
	    (phi != NULL && parse_angles(phi, "phi", spec, err) != 0) ||
	    (kf != NULL && parse_keyframes(kf, spec, frames_known, err) != 0))
		return -1;
	if ((v = json_object_get(o, "interpolation")) != NULL) {
		if (parse_enum(v, "lighting.interpolation", &interp_kind,
			       &interp, err) != 0)
			return -1;
		spec->interpolation = (lb_interp)interp;
	}
	return 0;
}

/* ---- params, edits, layers, output ---- */

static int
parse_params(const json_t *doc, lb_spec *spec, lb_error *err)
{
	static const char *const fields[] = { "sampling", NULL };
	const json_t *o, *v;
	int s = 0;

	if (get_object(doc, "params", "params", &o, err) != 0)
		return -1;
	if (o == NULL)
		return 0;
	if (check_fields(o, "params", fields, err) != 0 ||
	    parse_numbers(o, "params", spec, err) != 0)
		return -1;
	if ((v = json_object_get(o, "sampling")) != NULL) {
		if (parse_enum(v, "params.sampling", &sampling_kind, &s, err) != 0)
			return -1;
		spec->sampling = (lb_sampling)s;
	}
	return 0;
}

/* A required number of a local op in [lo, hi], or (lo, hi] if open_lo. */
static int
local_number(const json_t *op, const char *prefix, const char *key, double lo,
	     double hi, int open_lo, double *out, lb_error *err)
{
	char path[PATH_LEN];
	const json_t *v = json_object_get(op, key);
	double x;

	path_join(path, sizeof path, prefix, key);
	if (v == NULL)
		return missing(err, path);
	x = json_num(v);
	if (!isfinite(x) || x > hi || x < lo || (open_lo && x == lo)) {
		if (open_lo)
			return lb_error_set(err, LB_EINVAL, path,
					    "%s: must be a number in (%g, %g]",
					    path, lo, hi);
		return lb_error_set(err, LB_EINVAL, path,
				    "%s: must be a number in %g..%g", path, lo, hi);
	}
	*out = x;
	return 0;
}

static int
parse_dir(const json_t *v, const char *prefix, double dir[3], lb_error *err)
{
	char path[PATH_LEN];

	path_join(path, sizeof path, prefix, "dir");
	if (json_is_array(v) && json_array_size(v) == 3) {
		int ok = 1;

		for (size_t i = 0; i < 3; i++) {
			dir[i] = json_num(json_array_get(v, i));
			ok = ok && isfinite(dir[i]);
		}
		if (ok && (dir[0] != 0 || dir[1] != 0 || dir[2] != 0))
			return 0;
	}
	return lb_error_set(err, LB_EINVAL, path,
			    "%s: must be [dx, dy, dz], three numbers, not all zero",
			    path);
}

static int
parse_local(const json_t *v, lb_spec *spec, lb_error *err)
{
	static const char *const fields[] = {
		"x", "y", "radius", "strength", "dir", NULL
	};
	size_t n;

	if (!json_is_array(v) || json_array_size(v) > LB_MAX_LOCAL_OPS)
		return lb_error_set(err, LB_EINVAL, "edits.local",
				    "edits.local: must be an array of at most %d objects {x, y, radius, strength, dir}",
				    LB_MAX_LOCAL_OPS);
	n = json_array_size(v);
	if (n == 0)
		return 0;
	spec->local = calloc(n, sizeof *spec->local);
	if (spec->local == NULL)
		return lb_error_nomem(err, "edits.local");
	for (size_t i = 0; i < n; i++) {
		const json_t *e = json_array_get(v, i), *dir;
		lb_local_op *op = &spec->local[i];
		char path[PATH_LEN];

		path_index(path, sizeof path, "edits.local", i);
		if (!json_is_object(e))
			return lb_error_set(err, LB_EINVAL, path,
					    "%s: must be an object {x, y, radius, strength, dir}",
					    path);
		if (check_fields(e, path, fields, err) != 0)
			return -1;
		for (const lb_local_def *d = lb_local_defs; d->key != NULL; d++)
			if (local_number(e, path, d->key, d->min, d->max,
					 d->open_min,
					 (double *)(void *)((char *)op + d->offset),
					 err) != 0)
				return -1;
		op->dir[0] = 0;
		op->dir[1] = 0;
		op->dir[2] = 1;	/* the paper's pseudo point light: towards the viewer */
		if ((dir = json_object_get(e, "dir")) != NULL &&
		    parse_dir(dir, path, op->dir, err) != 0)
			return -1;
		spec->n_local = (int)i + 1;
	}
	return 0;
}

static int
parse_edits(const json_t *doc, lb_spec *spec, lb_error *err)
{
	static const char *const fields[] = { "local", NULL };
	const json_t *o, *v;

	if (get_object(doc, "edits", "edits", &o, err) != 0)
		return -1;
	if (o == NULL)
		return 0;
	if (check_fields(o, "edits", fields, err) != 0 ||
	    parse_numbers(o, "edits", spec, err) != 0)
		return -1;
	if ((v = json_object_get(o, "local")) != NULL)
		return parse_local(v, spec, err);
	return 0;
}

static int
parse_layers(const json_t *v, lb_spec *spec, lb_error *err)
{
	unsigned set = 0;
	char list[256];

	if (!json_is_array(v) || json_array_size(v) == 0) {
		enum_list(&layer_kind, list, sizeof list);
		return lb_error_set(err, LB_EINVAL, "layers",
				    "layers: must be a non-empty array of layer names (%s)",
				    list);
	}
	for (size_t i = 0; i < json_array_size(v); i++) {
		char path[PATH_LEN];
		int l = 0;

		path_index(path, sizeof path, "layers", i);
		if (parse_enum(json_array_get(v, i), path, &layer_kind, &l,
			       err) != 0)
			return -1;
		if (set & LB_LAYER_BIT(l))
			return lb_error_set(err, LB_EINVAL, path,
					    "%s: '%s' is listed twice", path,
					    lb_layer_name((lb_layer)l));
		set |= LB_LAYER_BIT(l);
	}
	spec->layers = set;
	return 0;
}

static int
parse_output(const json_t *doc, lb_spec *spec, lb_error *err)
{
	static const char *const fields[] = { NULL };
	const json_t *o;

	if (get_object(doc, "output", "output", &o, err) != 0)
		return -1;
	if (o == NULL)
		return 0;
	if (check_fields(o, "output", fields, err) != 0 ||
	    parse_numbers(o, "output", spec, err) != 0)
		return -1;
	return 0;
}

/* shot: which frames of a shot the job is (a farm's chunk) */
static int
parse_shot(const json_t *doc, lb_spec *spec, lb_error *err)
{
	static const char *const fields[] = { NULL };
	const json_t *o;

	if (get_object(doc, "shot", "shot", &o, err) != 0)
		return -1;
	if (o == NULL)
		return 0;
	if (check_fields(o, "shot", fields, err) != 0 ||
	    parse_numbers(o, "shot", spec, err) != 0)
		return -1;
	return 0;
}

/* ---- the document ---- */

static int
parse_doc(const json_t *doc, lb_spec *spec, int require_inputs,
	  lb_job_resolve_fn resolve, void *ctx, lb_error *err)
{
	static const char *const fields[] = {
		"name", "exemplar", "normals", "flip_y", "guide", "mode",
		"shot", "lighting", "params", "edits", "layers", "output", NULL
	};
	const json_t *v;
	int frames_given, m = 0;

	if (check_fields(doc, "", fields, err) != 0 ||
	    parse_numbers(doc, "", spec, err) != 0)
		return -1;
	frames_given = json_object_get(doc, "frames") != NULL;
	if ((v = json_object_get(doc, "name")) != NULL &&
	    parse_name(v, spec, err) != 0)
		return -1;
	if ((v = json_object_get(doc, "exemplar")) != NULL &&
	    parse_ref(v, "exemplar", resolve, ctx, &spec->exemplar, err) != 0)
		return -1;
	if ((v = json_object_get(doc, "normals")) != NULL &&
	    parse_refs(v, "normals", resolve, ctx, &spec->normals,
		       &spec->n_normals, err) != 0)
		return -1;
	if (!frames_given && spec->n_normals > 1) {
		const lb_param_def *fd = need_def("frames", err);

		/* a sequence renders one frame per map */
		if (fd == NULL || lb_param_set(spec, fd, spec->n_normals, err) != 0)
			return -1;
	}
	if ((v = json_object_get(doc, "flip_y")) != NULL) {
		if (!json_is_boolean(v))
			return lb_error_set(err, LB_EINVAL, "flip_y",
					    "flip_y: must be true or false");
		spec->flip_y = json_is_true(v);
	}
	if (parse_guide(doc, spec, resolve, ctx, err) != 0)
		return -1;
	if ((v = json_object_get(doc, "mode")) != NULL) {
		if (parse_enum(v, "mode", &mode_kind, &m, err) != 0)
			return -1;
		spec->mode = (lb_mode)m;
	}
	if (parse_shot(doc, spec, err) != 0 ||
	    parse_lighting(doc, spec, frames_given || spec->n_normals > 1,
			   err) != 0 ||
	    parse_params(doc, spec, err) != 0 ||
	    parse_edits(doc, spec, err) != 0 ||
	    ((v = json_object_get(doc, "layers")) != NULL &&
	     parse_layers(v, spec, err) != 0) ||
	    parse_output(doc, spec, err) != 0)
		return -1;

	if (require_inputs) {
		if (spec->exemplar == NULL)
			return missing(err, "exemplar");
		if (spec->n_normals == 0)
			return missing(err, "normals");
	} else if (spec->n_normals == 0) {
		return 0;	/* the caller checks once it has the inputs */
	}
	return lb_spec_check(spec, err);
}

int
lb_job_from_json(const json_t *doc, lb_spec *spec, int require_inputs,
		 lb_job_resolve_fn resolve, void *ctx, lb_error *err)
{
	lb_spec_init(spec);
	if (!json_is_object(doc))
		return lb_error_set(err, LB_EINVAL, NULL,
				    "job document must be a JSON object");
	if (parse_doc(doc, spec, require_inputs, resolve, ctx, err) != 0) {
		lb_spec_free(spec);
		return -1;
	}
	return 0;
}

int
lb_job_parse(const char *text, size_t len, lb_spec *spec, int require_inputs,
	     lb_job_resolve_fn resolve, void *ctx, lb_error *err)
{
	json_error_t jerr;
	json_t *doc;
	size_t i = 0;
	int r;

	lb_spec_init(spec);
	if (len > LB_JOB_MAX_BYTES)
		return lb_error_set(err, LB_ELIMIT, NULL,
				    "job document is larger than %u bytes",
				    LB_JOB_MAX_BYTES);
	while (text != NULL && i < len &&
	       (text[i] == ' ' || text[i] == '\t' || text[i] == '\n' ||
		text[i] == '\r'))
		i++;
	if (text == NULL || i == len)
		return lb_error_set(err, LB_EINVAL, NULL, "job document is empty");
	doc = json_loadb(text, len, JSON_REJECT_DUPLICATES | JSON_DECODE_ANY,
			 &jerr);
	if (doc == NULL)
		return lb_error_set(err, LB_EINVAL, NULL,
				    "job document is not valid JSON: line %d, column %d: %s",
				    jerr.line, jerr.column, jerr.text);
	r = lb_job_from_json(doc, spec, require_inputs, resolve, ctx, err);
	json_decref(doc);
	return r;
}
