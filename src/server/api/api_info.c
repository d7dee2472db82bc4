/* GET /api/v1/info: the service description (version, limits, the
 * method's defaults and choices). */
#include <config.h>

#include <limits.h>
#include <math.h>
#include <stdlib.h>

#include "core/spec.h"
#include "server/api/api.h"

/* A JSON number for a table value: an integer when it is one. */
static json_t *
num(const lb_param_def *d, double v)
{
	if (d->type != LB_PT_DOUBLE && v == floor(v) && fabs(v) < 9.1e15)
		return json_integer((json_int_t)v);
	return json_real(v);
}

static const char *
ptype_name(lb_ptype t)
{
	return t == LB_PT_INT ? "int" : t == LB_PT_SEED ? "seed" : "double";
}

/* info.defaults: every number of the table, its range narrowed by the
 * config keys linked to it (max_frames, max_k). */
static json_t *
defaults_doc(const lbd_config *c)
{
	json_t *defs = json_object();

	for (const lb_param_def *d = lb_param_defs; defs != NULL && d->key != NULL; d++) {
		double max = d->max;
		int lim = lbd_config_param_max(c, d->key);
		json_t *e;

		if (lim < INT_MAX && lim < max)
			max = lim;
		e = json_pack("{s:o,s:o,s:o,s:s,s:s}", "default", num(d, d->def),
			      "min", num(d, d->min), "max", num(d, max), "type",
			      ptype_name(d->type), "help", d->help);
		if (e != NULL && d->flag != NULL)
			json_object_set_new(e, "flag", json_string(d->flag));
		json_object_set_new(defs, d->key, e);
	}
	return defs;
}

/* info.choices: every choice of the table; a set's default is its first
 * value alone. */
static json_t *
choices_doc(void)
{
	json_t *choices = json_object();

	for (const lb_enum_def *e = lb_enum_defs; choices != NULL && e->key != NULL; e++) {
		json_t *vals = json_array();

		for (int i = 0; vals != NULL && e->names[i] != NULL; i++)
			json_array_append_new(vals, json_string(e->names[i]));
		json_object_set_new(choices, e->key,
				    json_pack("{s:o,s:o,s:b,s:s,s:s}", "values", vals,
					      "default", e->set ?
					      json_pack("[s]", e->names[0]) :
					      json_string(e->names[0]),
					      "set", e->set, "flag", e->flag,
					      "help", e->help));
	}
	return choices;
}

/* info.local: the fields of a local edit. */
static json_t *
local_doc(void)
{
	json_t *local = json_object();

	for (const lb_local_def *l = lb_local_defs; local != NULL && l->key != NULL; l++) {
		json_t *e = json_pack("{s:f,s:f,s:b,s:s}", "min", l->min,
				      "max", l->max, "open_min", l->open_min,
				      "help", l->help);

		if (e != NULL && isfinite(l->def))
			json_object_set_new(e, "default", json_real(l->def));
		json_object_set_new(local, l->key, e);
	}
	return local;
}

/* info.mode_layers: the layers each mode can make. */
static json_t *
mode_layers_doc(void)
{
	json_t *ml = json_object();

	for (int m = 0; ml != NULL && lb_enum_find("mode")->names[m] != NULL; m++) {
		json_t *a = json_array();

		for (int l = 0; a != NULL && l < LB_NLAYERS; l++)
			if (lb_mode_layers((lb_mode)m) & LB_LAYER_BIT(l))
				json_array_append_new(a, json_string(lb_layer_name((lb_layer)l)));
		json_object_set_new(ml, lb_mode_name((lb_mode)m), a);
	}
	return ml;
}

enum MHD_Result
lbd_api_info(lbd_request *r)
{
	const lbd_config *c = &lbd_srv(r)->cfg;
	json_t *doc;

	doc = json_pack("{s:s,s:{s:I,s:I,s:i,s:i,s:i,s:i,s:i,s:i},s:o,s:o,s:o,s:o,s:[ss],s:b,s:s}",
			"version", PACKAGE_VERSION,
			"limits",
			"max_upload_bytes", (json_int_t)c->max_upload_bytes,
			"max_pixels", (json_int_t)c->max_pixels,
			"max_frames", c->max_frames,
			"max_k", c->max_k,
			"max_queued_jobs", c->max_queued_jobs,
			"max_connections", c->max_connections,
			"request_timeout", c->request_timeout_s,
			"job_ttl", c->job_ttl_s,
			"defaults", defaults_doc(c),
			"choices", choices_doc(),
			"local", local_doc(),
			"mode_layers", mode_layers_doc(),
			"input_types", "image/png", "image/x-exr",
			"auth", lbd_auth_on(lbd_srv(r)),
			"backend", c->backend == LBD_BACKEND_SLURM ? "slurm" : "local");
	if (doc != NULL) {	/* GET /api/v1/jobs/{id}/animation.{format} */
		json_t *af = json_array();

		for (int k = 0; af != NULL && k < LB_ANIM_NFORMATS; k++)
			json_array_append_new(af, json_string(
				lb_anim_format_name((lb_anim_format)k)));
		json_object_set_new(doc, "animation_formats", af);
	}
	return lbd_reply_json(r, MHD_HTTP_OK, doc);
}
