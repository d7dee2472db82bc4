/* The job document, the other way: an lb_spec back to a complete JSON
 * document with every default written out (the daemon's "spec" field,
 * `litblit render --dump-job`). */
#include "job.h"

#include <string.h>

/* Set obj[key] = val (stolen); any failure, including a NULL val or obj
 * from an earlier failed allocation, marks *bad. */
static void
put(json_t *obj, const char *key, json_t *val, int *bad)
{
	if (obj == NULL || val == NULL) {
		json_decref(val);
		*bad = 1;
		return;
	}
	if (json_object_set_new(obj, key, val) != 0)
		*bad = 1;
}

static void
append(json_t *arr, json_t *val, int *bad)
{
	if (arr == NULL || val == NULL) {
		json_decref(val);
		*bad = 1;
		return;
	}
	if (json_array_append_new(arr, val) != 0)
		*bad = 1;
}

/* A new child object or array of `parent`, owned by it; NULL marks *bad. */
static json_t *
child(json_t *parent, const char *key, json_t *c, int *bad)
{
	put(parent, key, c, bad);
	return *bad ? NULL : c;
}

static json_t *
pair(double a, double b)
{
	json_t *arr = json_array();
	int bad = 0;

	append(arr, json_real(a), &bad);
	append(arr, json_real(b), &bad);
	if (bad) {
		json_decref(arr);
		return NULL;
	}
	return arr;
}

/* Every table entry directly under `prefix`, as the document writes it. */
static void
put_numbers(json_t *obj, const char *prefix, const lb_spec *spec, int *bad)
{
	for (const lb_param_def *d = lb_param_defs; d->key != NULL; d++) {
		const char *leaf = lb_param_leaf(d, prefix);
		double v;

		if (leaf == NULL)
			continue;
		v = lb_param_get(spec, d);
		if (d->type == LB_PT_DOUBLE)
			put(obj, leaf, json_real(v), bad);
		else
			put(obj, leaf, json_integer((json_int_t)v), bad);
	}
}

/* Which of the choices put_choices writes: the top level writes its sets
 * (layers) after the sections, as the document always has. */
enum { CHOICES_ALL, CHOICES_ONE, CHOICES_SETS };

/* The choices directly under `prefix` (a set as an array), as the
 * document writes them. */
static void
put_choices(json_t *obj, const char *prefix, int which, const lb_spec *spec,
	    int *bad)
{
	for (const lb_enum_def *d = lb_enum_defs; d->key != NULL; d++) {
		const char *leaf = lb_enum_leaf(d, prefix);
		unsigned v;
		json_t *arr;

		if (leaf == NULL || (which == CHOICES_ONE && d->set) ||
		    (which == CHOICES_SETS && !d->set))
			continue;
		if (!d->set) {
			if (d->sparse && lb_enum_value(spec, d) == 0)
				continue;	/* the default: as older documents */
			put(obj, leaf, json_string(lb_enum_get(spec, d)), bad);
			continue;
		}
		v = lb_enum_value(spec, d);
		arr = child(obj, leaf, json_array(), bad);
		for (int i = 0; d->names[i] != NULL && !*bad; i++)
			if (v & (1u << i))
				append(arr, json_string(d->names[i]), bad);
	}
}

static void
put_lighting(json_t *doc, const lb_spec *spec, int *bad)
{
	json_t *o = child(doc, "lighting", json_object(), bad);

	if (spec->n_keyframes > 0) {
		json_t *arr = child(o, "keyframes", json_array(), bad);

		for (int i = 0; i < spec->n_keyframes && !*bad; i++) {
			json_t *kf = json_object();

			put(kf, "frame", json_integer(spec->keyframes[i].frame), bad);
			put(kf, "theta", json_real(spec->keyframes[i].theta), bad);
			put(kf, "phi", json_real(spec->keyframes[i].phi), bad);
			append(arr, kf, bad);
		}
	} else {
		put(o, "theta", pair(spec->theta0, spec->theta1), bad);
		put(o, "phi", pair(spec->phi0, spec->phi1), bad);
	}
	put_choices(o, "lighting", CHOICES_ALL, spec, bad);
}

static void
put_edits(json_t *doc, const lb_spec *spec, int *bad)
{
	json_t *o = child(doc, "edits", json_object(), bad);
	json_t *arr = child(o, "local", json_array(), bad);

	for (int i = 0; i < spec->n_local && !*bad; i++) {
		const lb_local_op *op = &spec->local[i];
		json_t *e = json_object(), *dir = json_array();

		put(e, "x", json_real(op->x), bad);
		put(e, "y", json_real(op->y), bad);
		put(e, "radius", json_real(op->radius), bad);
		put(e, "strength", json_real(op->strength), bad);
		for (int c = 0; c < 3; c++)
			append(dir, json_real(op->dir[c]), bad);
		put(e, "dir", dir, bad);
		append(arr, e, bad);
	}
	put_numbers(o, "edits", spec, bad);
	put_choices(o, "edits", CHOICES_ALL, spec, bad);
}

/* One reference as a string, several as a list. */
static void
put_refs(json_t *obj, const char *key, char *const *list, int n, int *bad)
{
	json_t *arr;

	if (n == 1) {
		put(obj, key, json_string(list[0]), bad);
		return;
	}
	arr = child(obj, key, json_array(), bad);
	for (int i = 0; i < n && !*bad; i++)
		append(arr, json_string(list[i]), bad);
}

static json_t *
matrix(const double m[16])
{
	json_t *rows = json_array();
	int bad = 0;

	for (int r = 0; r < 4 && !bad; r++) {
		json_t *row = json_array();

		for (int c = 0; c < 4; c++)
			append(row, json_real(m[r * 4 + c]), &bad);
		append(rows, row, &bad);
	}
	if (bad) {
		json_decref(rows);
		return NULL;
	}
	return rows;
}

static void
put_guide(json_t *doc, const lb_spec *spec, int *bad)
{
	json_t *o = child(doc, "guide", json_object(), bad);

	put_choices(o, "guide", CHOICES_ALL, spec, bad);
	put_numbers(o, "guide", spec, bad);
	put(o, "layer", json_string(spec->layer), bad);
	if (spec->n_camera == 1) {
		put(o, "camera", matrix(spec->camera[0]), bad);
	} else if (spec->n_camera > 1) {
		json_t *arr = child(o, "camera", json_array(), bad);

		for (int i = 0; i < spec->n_camera && !*bad; i++)
			append(arr, matrix(spec->camera[i]), bad);
	}
	if (spec->n_position > 0)
		put_refs(o, "position", spec->position, spec->n_position, bad);
}

/* exemplar_guide, written only for a job with exemplar_normals, so that
 * the documents of every other job stay as they were. */
static void
put_exemplar_guide(json_t *doc, const lb_spec *spec, int *bad)
{
	json_t *o = child(doc, "exemplar_guide", json_object(), bad);

	put_choices(o, "exemplar_guide", CHOICES_ALL, spec, bad);
	put_numbers(o, "exemplar_guide", spec, bad);
	put(o, "layer", json_string(spec->ex_layer), bad);
	if (spec->n_ex_camera > 0)
		put(o, "camera", matrix(spec->ex_camera[0]), bad);
}

json_t *
lb_job_to_json(const lb_spec *spec)
{
	json_t *doc = json_object(), *o;
	int bad = doc == NULL;

	put(doc, "name", json_string(spec->name), &bad);
	if (spec->exemplar != NULL)
		put(doc, "exemplar", json_string(spec->exemplar), &bad);
	if (spec->exemplar_normals != NULL)
		put(doc, "exemplar_normals", json_string(spec->exemplar_normals),
		    &bad);
	if (spec->n_normals > 0)
		put_refs(doc, "normals", spec->normals, spec->n_normals, &bad);
	put_guide(doc, spec, &bad);
	if (spec->exemplar_normals != NULL)
		put_exemplar_guide(doc, spec, &bad);
	put_choices(doc, "", CHOICES_ONE, spec, &bad);	/* mode */
	put_numbers(doc, "", spec, &bad);
	o = child(doc, "shot", json_object(), &bad);
	put_numbers(o, "shot", spec, &bad);
	put_choices(o, "shot", CHOICES_ALL, spec, &bad);
	put_lighting(doc, spec, &bad);

	o = child(doc, "params", json_object(), &bad);
	put_numbers(o, "params", spec, &bad);
	put_choices(o, "params", CHOICES_ALL, spec, &bad);

	put_edits(doc, spec, &bad);

	put_choices(doc, "", CHOICES_SETS, spec, &bad);	/* layers */

	o = child(doc, "output", json_object(), &bad);
	put_numbers(o, "output", spec, &bad);
	put_choices(o, "output", CHOICES_ALL, spec, &bad);

	if (bad) {
		json_decref(doc);
		return NULL;
	}
	return doc;
}
