/* The job document's walk, the parts every section shares: field paths,
 * look-ups in the tables of spec.h, the members an object may have, and
 * the table's numbers and choices under a prefix (job_int.h). */
#include "job_int.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

/* Integers beyond 2^53 do not survive the trip through double. */
#define EXACT_INT_MAX 9007199254740992LL

/* ---- paths and table look-ups ---- */

/* "prefix.key", or "key" at the top level; an over-long user key is cut and
 * marked with "..." (it only ever ends up in an unknown-field message). */
void
lb_job_path_join(char *buf, size_t size, const char *prefix, const char *key)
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
void
lb_job_path_index(char *buf, size_t size, const char *prefix, size_t i)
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

const lb_param_def *
lb_job_need_def(const char *key, lb_error *err)
{
	const lb_param_def *d = def_by_key(key);

	if (d == NULL)
		lb_error_set(err, LB_EINTERNAL, key,
			     "%s: missing from the defaults table", key);
	return d;
}

/* A JSON number as a double; anything else, and integers too large to be
 * exact, become NaN so that lb_param_set reports the accepted range. */
double
lb_job_num(const json_t *v)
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

int
lb_job_missing(lb_error *err, const char *path)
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
int
lb_job_check_fields(const json_t *obj, const char *prefix,
		    const char *const *names, lb_error *err)
{
	const char *key;
	json_t *v;

	json_object_foreach((json_t *)obj, key, v) {
		char path[LB_JOB_PATH_LEN];
		const lb_param_def *d;
		const lb_enum_def *e;

		if (in_list(names, key))
			continue;
		lb_job_path_join(path, sizeof path, prefix, key);
		d = def_by_key(path);
		if (d != NULL && lb_param_leaf(d, prefix) != NULL)
			continue;	/* a number of the table, e.g. params.k */
		e = enum_by_key(path);
		if (e != NULL && lb_enum_leaf(e, prefix) != NULL)
			continue;	/* a choice of the table, e.g. guide.y
					 * (and not a key "guide.y" at the top) */
		return lb_error_set(err, LB_EINVAL, path, "%s: unknown field",
				    path);
	}
	return 0;
}

/* Every table entry directly under `prefix` that `obj` gives, stored into
 * the spec by lb_param_set (wrong JSON types get its range message too). */
int
lb_job_numbers(const json_t *obj, const char *prefix, lb_spec *spec,
	       lb_error *err)
{
	for (const lb_param_def *d = lb_param_defs; d->key != NULL; d++) {
		const char *leaf = lb_param_leaf(d, prefix);
		const json_t *v;

		if (leaf == NULL || (v = json_object_get(obj, leaf)) == NULL)
			continue;
		if (lb_param_set(spec, d, lb_job_num(v), err) != 0)
			return -1;
	}
	return 0;
}

/* An optional member that must be an object; *out = NULL when absent. */
int
lb_job_object(const json_t *parent, const char *key, const char *path,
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

/* A JSON string as a choice's name; NULL for anything else, and for a
 * string with a NUL inside (no value is called that). */
static const char *
choice_name(const json_t *v)
{
	if (!json_is_string(v) ||
	    strlen(json_string_value(v)) != json_string_length(v))
		return NULL;
	return json_string_value(v);
}

/* The strings of a set's array into names[] (a non-string, or one with a
 * NUL inside, as NULL); *n the number kept. A set has at most 32 values,
 * none twice, so the first 33 entries hold its first bad one: the rest is
 * not looked at. */
#define SET_NAMES_MAX 33

static void
set_names(const json_t *v, const char *names[SET_NAMES_MAX], size_t *n)
{
	*n = json_is_array(v) ? json_array_size(v) : 0;
	if (*n > SET_NAMES_MAX)
		*n = SET_NAMES_MAX;
	for (size_t i = 0; i < *n; i++)
		names[i] = choice_name(json_array_get(v, i));
}

int
lb_job_choices(const json_t *obj, const char *prefix, lb_spec *spec,
	       lb_error *err)
{
	for (const lb_enum_def *d = lb_enum_defs; d->key != NULL; d++) {
		const char *leaf = lb_enum_leaf(d, prefix);
		const char *names[SET_NAMES_MAX];
		const json_t *v;
		size_t n;

		if (leaf == NULL || (v = json_object_get(obj, leaf)) == NULL)
			continue;
		if (!d->set) {
			if (lb_enum_set(spec, d, choice_name(v), err) != 0)
				return -1;
			continue;
		}
		set_names(v, names, &n);
		if (lb_enum_set_names(spec, d, names, n, err) != 0)
			return -1;
	}
	return 0;
}
