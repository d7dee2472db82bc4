/* The job document (JSON, parsed with jansson) to and from lb_spec. One
 * format for the CLI (file paths) and the daemon (asset ids). */
#ifndef LB_JOB_H
#define LB_JOB_H

#include <stddef.h>

#include <jansson.h>

#include "core/error.h"
#include "core/spec.h"

#define LB_JOB_MAX_BYTES (1u << 20)

/* Resolves a reference given in `exemplar` or `normals[i]` (the JSON string
 * `ref`, for job field `field`, e.g. "normals[3]") to the string stored in the
 * spec: the CLI makes paths relative to the job file, the daemon checks that
 * an asset id exists. On success *out is malloc'd (the spec takes it); on
 * failure return -1 and fill err. NULL resolver = keep the string as is. */
typedef int (*lb_job_resolve_fn)(void *ctx, const char *field, const char *ref,
				 char **out, lb_error *err);

/* Parse and validate a job document into `spec` (which it lb_spec_init's
 * first): every field type- and range-checked against lb_param_defs,
 * unknown fields rejected, defaults applied, then lb_spec_check. Errors
 * name the field and the accepted range ("params.k: must be an integer in
 * 1..4096"; "params.foo: unknown field"). `require_inputs` = 0 lets
 * exemplar/normals be absent (the CLI fills them from flags afterwards and
 * then calls lb_spec_check). 0, or -1 with err (spec then owns nothing). */
int lb_job_parse(const char *text, size_t len, lb_spec *spec,
		 int require_inputs, lb_job_resolve_fn resolve, void *ctx,
		 lb_error *err);

/* Same on an already parsed document. */
int lb_job_from_json(const json_t *doc, lb_spec *spec, int require_inputs,
		     lb_job_resolve_fn resolve, void *ctx, lb_error *err);

/* The spec as a complete job document, every default written out (the
 * daemon's "spec" field, `litblit render --dump-job`). New reference. */
json_t *lb_job_to_json(const lb_spec *spec);

#endif
