/* The job's references to files or assets (exemplar, normals,
 * guide.position): a string, or a list of them, through the caller's
 * resolver. */
#include "job_int.h"

#include <stdlib.h>
#include <string.h>

int
lb_job_ref(const json_t *v, const char *path, lb_job_resolve_fn resolve,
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

int
lb_job_refs(const json_t *v, const char *field, lb_job_resolve_fn resolve,
	    void *ctx, char ***list, int *n_out, lb_error *err)
{
	size_t n;

	if (json_is_string(v)) {
		*list = calloc(1, sizeof **list);
		if (*list == NULL)
			return lb_error_nomem(err, field);
		if (lb_job_ref(v, field, resolve, ctx, &(*list)[0], err) != 0)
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
		char path[LB_JOB_PATH_LEN];

		lb_job_path_index(path, sizeof path, field, i);
		if (lb_job_ref(json_array_get(v, i), path, resolve, ctx,
			       &(*list)[i], err) != 0)
			return -1;
		*n_out = (int)i + 1;	/* owned from here on */
	}
	return 0;
}
