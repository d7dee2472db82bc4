/* The job document: JSON (jansson) to lb_spec (job_dump.c the other way).
 * Every number and choice that lives in lb_spec is checked against the
 * tables of spec.h (lb_param_defs, lb_enum_defs: range, integrality,
 * values, the message); this file walks the document and its sections,
 * job_guide.c, job_lighting.c and job_edits.c check their sections' rest
 * (lists, matrices, keyframes, local edits), job_refs.c the references
 * and job_fields.c what they share (job_int.h). */
#include "job_int.h"

#include <string.h>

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

/* A section that holds only the tables' entries (shot: a farm's chunk of
 * a shot; params; output): its numbers, then its choices. */
static int
parse_section(const json_t *doc, const char *name, lb_spec *spec,
	      lb_error *err)
{
	static const char *const fields[] = { NULL };
	const json_t *o;

	if (lb_job_object(doc, name, name, &o, err) != 0)
		return -1;
	if (o == NULL)
		return 0;
	if (lb_job_check_fields(o, name, fields, err) != 0 ||
	    lb_job_numbers(o, name, spec, err) != 0 ||
	    lb_job_choices(o, name, spec, err) != 0)
		return -1;
	return 0;
}

/* ---- the document ---- */

static int
parse_doc(const json_t *doc, lb_spec *spec, int require_inputs,
	  lb_job_resolve_fn resolve, void *ctx, lb_error *err)
{
	/* and the tables' entries at the top level (frames, mode, layers) */
	static const char *const fields[] = {
		"name", "exemplar", "exemplar_normals", "exemplar_guide",
		"normals", "flip_y", "guide",
		"shot", "lighting", "params", "edits", "output", NULL
	};
	const json_t *v;
	int frames_given;

	if (lb_job_check_fields(doc, "", fields, err) != 0 ||
	    lb_job_numbers(doc, "", spec, err) != 0)
		return -1;
	frames_given = json_object_get(doc, "frames") != NULL;
	if ((v = json_object_get(doc, "name")) != NULL &&
	    parse_name(v, spec, err) != 0)
		return -1;
	if ((v = json_object_get(doc, "exemplar")) != NULL &&
	    lb_job_ref(v, "exemplar", resolve, ctx, &spec->exemplar, err) != 0)
		return -1;
	if ((v = json_object_get(doc, "exemplar_normals")) != NULL &&
	    lb_job_ref(v, "exemplar_normals", resolve, ctx,
		       &spec->exemplar_normals, err) != 0)
		return -1;
	if ((v = json_object_get(doc, "normals")) != NULL &&
	    lb_job_refs(v, "normals", resolve, ctx, &spec->normals,
			&spec->n_normals, err) != 0)
		return -1;
	if (!frames_given && spec->n_normals > 1) {
		const lb_param_def *fd = lb_job_need_def("frames", err);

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
	if (lb_job_guide(doc, spec, resolve, ctx, err) != 0 ||
	    lb_job_exemplar_guide(doc, spec, err) != 0 ||
	    lb_job_choices(doc, "", spec, err) != 0 ||
	    parse_section(doc, "shot", spec, err) != 0 ||
	    lb_job_lighting(doc, spec, frames_given || spec->n_normals > 1,
			    err) != 0 ||
	    parse_section(doc, "params", spec, err) != 0 ||
	    lb_job_edits(doc, spec, err) != 0 ||
	    parse_section(doc, "output", spec, err) != 0)
		return -1;

	if (require_inputs) {
		if (spec->exemplar == NULL)
			return lb_job_missing(err, "exemplar");
		if (spec->n_normals == 0)
			return lb_job_missing(err, "normals");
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
