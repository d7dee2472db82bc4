/* The job parser's own (job.h's lb_job_parse): what its sections share.
 * job.c walks the document; job_fields.c holds the paths, the table
 * look-ups and the shape of an object; job_refs.c the references to files
 * or assets; job_guide.c, job_lighting.c and job_edits.c one section each.
 * Only those files include this. Every function returns 0, or -1 with
 * `err` naming the field. */
#ifndef LB_JOB_INT_H
#define LB_JOB_INT_H

#include <stddef.h>

#include "job.h"

/* A field path ("edits.local[3].radius") fits the error's field slot. */
#define LB_JOB_PATH_LEN LB_ERROR_FIELD_MAX

/* "prefix.key", or "key" at the top level; an over-long user key is cut
 * and marked with "...". */
void lb_job_path_join(char *buf, size_t size, const char *prefix,
		      const char *key);

/* "prefix[i]". */
void lb_job_path_index(char *buf, size_t size, const char *prefix, size_t i);

/* The lb_param_defs entry of document path `key`, or NULL with an
 * LB_EINTERNAL error (a key the parser relies on left the table). */
const lb_param_def *lb_job_need_def(const char *key, lb_error *err);

/* A JSON number as a double; anything else, and integers too large to be
 * exact, become NaN so that lb_param_set reports the accepted range. */
double lb_job_num(const json_t *v);

/* -1 with "PATH: required field is missing". */
int lb_job_missing(lb_error *err, const char *path);

/* Reject members of `obj` that are neither in `names` (NULL-terminated)
 * nor a table entry (number or choice) directly under `prefix`; the
 * first one in document order. */
int lb_job_check_fields(const json_t *obj, const char *prefix,
			const char *const *names, lb_error *err);

/* Every lb_param_defs entry directly under `prefix` that `obj` gives,
 * stored into the spec by lb_param_set. */
int lb_job_numbers(const json_t *obj, const char *prefix, lb_spec *spec,
		   lb_error *err);

/* Every lb_enum_defs entry directly under `prefix` that `obj` gives: a
 * choice's string, a set's array of strings, stored by lb_enum_set and
 * lb_enum_set_names (whose messages they are). */
int lb_job_choices(const json_t *obj, const char *prefix, lb_spec *spec,
		   lb_error *err);

/* An optional member `key` that must be an object (reported as `path`);
 * *out = NULL when absent. */
int lb_job_object(const json_t *parent, const char *key, const char *path,
		  const json_t **out, lb_error *err);

/* A reference (path or asset id) through the resolver into *out. */
int lb_job_ref(const json_t *v, const char *path, lb_job_resolve_fn resolve,
	       void *ctx, char **out, lb_error *err);

/* One reference or a list of them (normals, guide.position) into *list
 * and *n, which the spec owns from the first on. */
int lb_job_refs(const json_t *v, const char *field, lb_job_resolve_fn resolve,
		void *ctx, char ***list, int *n_out, lb_error *err);

/* The sections: doc's "guide", "lighting" and "edits" objects, if any.
 * frames_known: the document fixes the job's frames (for the keyframes'
 * range). */
int lb_job_guide(const json_t *doc, lb_spec *spec, lb_job_resolve_fn resolve,
		 void *ctx, lb_error *err);
/* exemplar_guide: its choices, layer and one camera matrix; refused
 * when the document has no exemplar_normals. */
int lb_job_exemplar_guide(const json_t *doc, lb_spec *spec, lb_error *err);
int lb_job_lighting(const json_t *doc, lb_spec *spec, int frames_known,
		    lb_error *err);
int lb_job_edits(const json_t *doc, lb_spec *spec, lb_error *err);

#endif
