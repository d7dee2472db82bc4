/* lb_settings: a job's spec without its inputs, set key by key through
 * the one table of defaults and limits (core/spec.h) or from a job
 * document (io/job.h) (include/litblit/settings.h). */
#include "lib/lib_int.h"

#include <errno.h>
#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <jansson.h>

#include "io/job.h"

lb_settings *
lb_settings_new(void)
{
	lb_settings *s = calloc(1, sizeof *s);

	if (s != NULL)
		lb_spec_init(&s->spec);
	return s;
}

void
lb_settings_free(lb_settings *s)
{
	if (s == NULL)
		return;
	lb_spec_free(&s->spec);
	free(s);
}

static void *
dup_array(const void *src, size_t n, size_t size, int *bad)
{
	void *d;

	if (n == 0 || src == NULL)
		return NULL;
	d = malloc(n * size);
	if (d == NULL) {
		*bad = 1;
		return NULL;
	}
	return memcpy(d, src, n * size);
}

int
lbl_spec_copy(lb_spec *dst, const lb_spec *src, lb_error *err)
{
	int bad = 0;

	*dst = *src;
	dst->exemplar = NULL;
	dst->normals = NULL;
	dst->n_normals = 0;
	dst->exemplar_normals = NULL;
	dst->position = NULL;
	dst->n_position = 0;
	dst->camera = dup_array(src->camera, (size_t)src->n_camera,
				sizeof *src->camera, &bad);
	dst->ex_camera = dup_array(src->ex_camera, (size_t)src->n_ex_camera,
				   sizeof *src->ex_camera, &bad);
	dst->keyframes = dup_array(src->keyframes, (size_t)src->n_keyframes,
				   sizeof *src->keyframes, &bad);
	dst->local = dup_array(src->local, (size_t)src->n_local,
			       sizeof *src->local, &bad);
	if (bad) {
		lb_spec_free(dst);
		return lb_error_nomem(err, "settings");
	}
	return 0;
}

lb_settings *
lb_settings_copy(const lb_settings *s)
{
	lb_settings *c;

	if (s == NULL || (c = calloc(1, sizeof *c)) == NULL)
		return NULL;
	if (lbl_spec_copy(&c->spec, &s->spec, NULL) < 0) {
		free(c);
		return NULL;
	}
	c->frames_set = s->frames_set;
	return c;
}

/* The first of the job document's keys that name files (the library's
 * inputs are objects), NULL if it has none. */
static const char *
input_key(json_t *doc)
{
	static const char *const keys[] = {
		"exemplar", "exemplar_normals", "normals", NULL
	};
	json_t *guide = json_object_get(doc, "guide");

	for (int i = 0; keys[i] != NULL; i++)
		if (json_object_get(doc, keys[i]) != NULL)
			return keys[i];
	if (json_is_object(guide) && json_object_get(guide, "position") != NULL)
		return "guide.position";
	return NULL;
}

lb_settings *
lb_settings_from_json(const char *text, size_t len, lb_report *rep)
{
	lb_settings *s;
	const char *key;
	lb_error err;
	json_t *doc;
	int rc;

	lb_error_clear(&err);
	if (text == NULL) {
		lbl_failf(rep, LB_EINVAL, NULL, "job document: NULL");
		return NULL;
	}
	s = calloc(1, sizeof *s);
	if (s == NULL) {
		lb_error_nomem(&err, "settings");
		lbl_fail(rep, &err);
		return NULL;
	}
	doc = len <= LB_JOB_MAX_BYTES ? json_loadb(text, len, 0, NULL) : NULL;
	if (doc == NULL || !json_is_object(doc)) {
		/* the parser's own message for what is not a document */
		json_decref(doc);
		if (lb_job_parse(text, len, &s->spec, 0, NULL, NULL, &err) == 0) {
			lb_spec_free(&s->spec);
			lb_error_set(&err, LB_EINTERNAL, NULL,
				     "job document: read by the parser, not by jansson");
		}
		lbl_fail(rep, &err);
		free(s);
		return NULL;
	}
	if ((key = input_key(doc)) != NULL) {
		lbl_failf(rep, LB_EINVAL, key,
			  "%s: the library takes its inputs as lb_exemplar and lb_normals objects, not in the settings: leave %s out of the document",
			  key, key);
		json_decref(doc);
		free(s);
		return NULL;
	}
	/* exemplar_guide belongs to a job with an exemplar normal map: name
	 * one while the document is read (lb_settings_to_json's too) */
	if (json_object_get(doc, "exemplar_guide") != NULL)
		json_object_set_new(doc, "exemplar_normals", json_string("-"));
	s->frames_set = json_object_get(doc, "frames") != NULL;
	rc = lb_job_from_json(doc, &s->spec, 0, NULL, NULL, &err);
	json_decref(doc);
	if (rc < 0) {
		lbl_fail(rep, &err);
		free(s);
		return NULL;
	}
	free(s->spec.exemplar_normals);
	s->spec.exemplar_normals = NULL;
	return s;
}

char *
lb_settings_to_json(const lb_settings *s)
{
	lb_spec view = s->spec;
	json_t *doc;
	char *text;

	/* exemplar_guide is written for a job with an exemplar normal map
	 * only: name one so that the settings' are there, then drop it */
	view.exemplar_normals = (char *)"-";
	doc = lb_job_to_json(&view);
	if (doc == NULL)
		return NULL;
	json_object_del(doc, "exemplar_normals");
	if (!s->frames_set)
		json_object_del(doc, "frames");
	text = json_dumps(doc, JSON_INDENT(2) | JSON_PRESERVE_ORDER);
	json_decref(doc);
	return text;
}

static int
is_input_key(const char *key)
{
	static const char *const inputs[] = {
		"exemplar", "exemplar_normals", "normals", "guide.position",
		"position", NULL
	};

	for (int i = 0; inputs[i] != NULL; i++)
		if (strcmp(key, inputs[i]) == 0)
			return 1;
	return 0;
}

static lb_status
unknown_key(const char *key, lb_report *rep)
{
	if (key == NULL)
		return lbl_failf(rep, LB_EINVAL, NULL, "settings: no key (NULL)");
	if (is_input_key(key))
		return lbl_failf(rep, LB_EINVAL, key,
				 "%s: an input, not a setting: give it to lb_renderer_new as an lb_exemplar or lb_normals",
				 key);
	return lbl_failf(rep, LB_EINVAL, key,
			 "%s: no such setting (lb_settings_key lists them)", key);
}

/* Setting the light's start or end replaces the keyframes, as the
 * command's --theta and --phi do. */
static void
drop_keyframes(lb_spec *spec, const lb_param_def *d)
{
	if (strncmp(d->key, "lighting.", 9) != 0)
		return;
	free(spec->keyframes);
	spec->keyframes = NULL;
	spec->n_keyframes = 0;
}

lb_status
lb_settings_set_number(lb_settings *s, const char *key, double v,
		       lb_report *rep)
{
	const lb_param_def *d;
	lb_error err;

	lb_error_clear(&err);
	if (s == NULL)
		return lbl_failf(rep, LB_EINVAL, NULL, "settings: NULL");
	d = key != NULL ? lb_param_find(key) : NULL;
	if (d == NULL) {
		if (key != NULL && lb_enum_find(key) != NULL)
			return lbl_failf(rep, LB_EINVAL, key,
					 "%s: a choice, not a number: give its name to lb_settings_set",
					 key);
		return unknown_key(key, rep);
	}
	if (lb_param_set(&s->spec, d, v, &err) < 0)
		return lbl_fail(rep, &err);
	drop_keyframes(&s->spec, d);
	if (strcmp(d->key, "frames") == 0)
		s->frames_set = 1;
	return LB_STATUS_OK;
}

#define MAX_NAMES 32

static lb_status
set_choice(lb_settings *s, const lb_enum_def *d, const char *value,
	   lb_report *rep)
{
	char *copy, *names[MAX_NAMES], *p, *comma;
	lb_error err;
	size_t n = 0;
	int rc;

	lb_error_clear(&err);
	if (!d->set) {
		if (lb_enum_set(&s->spec, d, value, &err) < 0)
			return lbl_fail(rep, &err);
		return LB_STATUS_OK;
	}
	copy = strdup(value);
	if (copy == NULL) {
		lb_error_nomem(&err, "settings");
		return lbl_fail(rep, &err);
	}
	for (p = copy; n < MAX_NAMES; p = comma + 1) {
		comma = strchr(p, ',');
		if (comma != NULL)
			*comma = '\0';
		names[n++] = p;
		if (comma == NULL)
			break;
	}
	if (comma != NULL) {
		free(copy);
		return lbl_failf(rep, LB_EINVAL, d->key,
				 "%s: more than %d names", d->key, MAX_NAMES);
	}
	rc = lb_enum_set_names(&s->spec, d, (const char *const *)names, n, &err);
	free(copy);
	return rc < 0 ? lbl_fail(rep, &err) : LB_STATUS_OK;
}

lb_status
lb_settings_set(lb_settings *s, const char *key, const char *value,
		lb_report *rep)
{
	const lb_enum_def *e;
	const lb_param_def *d;
	char *end;
	double v;

	if (s == NULL)
		return lbl_failf(rep, LB_EINVAL, NULL, "settings: NULL");
	if (key == NULL)
		return unknown_key(key, rep);
	if (value == NULL)
		return lbl_failf(rep, LB_EINVAL, key, "%s: no value (NULL)", key);
	if ((e = lb_enum_find(key)) != NULL)
		return set_choice(s, e, value, rep);
	if ((d = lb_param_find(key)) == NULL)
		return unknown_key(key, rep);
	errno = 0;
	v = strtod(value, &end);
	if (end == value || *end != '\0' || errno == ERANGE || !isfinite(v))
		return lbl_failf(rep, LB_EINVAL, d->key,
				 "%s: '%s' is not a number", d->key, value);
	return lb_settings_set_number(s, d->key, v, rep);
}

/* Append src to buf (cap bytes) at *at; 0, or -1 when it did not fit. */
static int
append(char *buf, size_t cap, size_t *at, const char *src)
{
	size_t n = strlen(src);

	if (*at + n + 1 > cap) {
		if (cap > *at) {
			memcpy(buf + *at, src, cap - *at - 1);
			buf[cap - 1] = '\0';
		}
		*at = cap;
		return -1;
	}
	memcpy(buf + *at, src, n + 1);
	*at += n;
	return 0;
}

/* v in the fewest digits that read back as v ("0.03", not
 * "0.029999999999999999"). */
static void
shortest(char *buf, size_t cap, double v)
{
	for (int digits = 15; digits <= 17; digits++) {
		snprintf(buf, cap, "%.*g", digits, v);
		if (strtod(buf, NULL) == v)
			return;
	}
}

lb_status
lb_settings_get(const lb_settings *s, const char *key, char *buf, size_t cap,
		lb_report *rep)
{
	const lb_enum_def *e;
	const lb_param_def *d;
	char num[64];
	size_t at = 0;
	int full = 0;

	if (s == NULL || buf == NULL)
		return lbl_failf(rep, LB_EINVAL, NULL, "settings: NULL");
	if (cap > 0)
		buf[0] = '\0';
	if (key != NULL && (e = lb_enum_find(key)) != NULL) {
		if (!e->set) {
			full = append(buf, cap, &at, lb_enum_get(&s->spec, e));
		} else {
			unsigned bits = lb_enum_value(&s->spec, e);

			for (int i = 0; e->names[i] != NULL && !full; i++) {
				if (!(bits & (1u << i)))
					continue;
				if (at > 0)
					full = append(buf, cap, &at, ",");
				if (!full)
					full = append(buf, cap, &at, e->names[i]);
			}
		}
	} else if (key != NULL && (d = lb_param_find(key)) != NULL) {
		if (d->type == LB_PT_SEED)
			snprintf(num, sizeof num, "%" PRIu64,
				 *(const uint64_t *)((const char *)&s->spec +
						     d->offset));
		else
			shortest(num, sizeof num, lb_param_get(&s->spec, d));
		full = append(buf, cap, &at, num);
	} else {
		return unknown_key(key, rep);
	}
	if (full)
		return lbl_failf(rep, LB_ELIMIT, key,
				 "%s: the value does not fit in %zu bytes", key, cap);
	return LB_STATUS_OK;
}

const char *
lb_settings_key(size_t i)
{
	size_t n = 0;

	for (const lb_param_def *d = lb_param_defs; d->key != NULL; d++, n++)
		if (n == i)
			return d->key;
	for (const lb_enum_def *e = lb_enum_defs; e->key != NULL; e++, n++)
		if (n == i)
			return e->key;
	return NULL;
}

const char *
lb_settings_help(const char *key)
{
	const lb_enum_def *e;
	const lb_param_def *d;

	if (key == NULL)
		return NULL;
	if ((e = lb_enum_find(key)) != NULL)
		return e->help;
	if ((d = lb_param_find(key)) != NULL)
		return d->help;
	return NULL;
}
