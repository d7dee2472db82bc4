/* The job's edits object: the table's numbers (posterize, smooth) and
 * the local edits, the paper's pseudo point lights. */
#include "job_int.h"

#include <math.h>
#include <stdlib.h>

/* A required number of a local op in [lo, hi], or (lo, hi] if open_lo. */
static int
local_number(const json_t *op, const char *prefix, const char *key, double lo,
	     double hi, int open_lo, double *out, lb_error *err)
{
	char path[LB_JOB_PATH_LEN];
	const json_t *v = json_object_get(op, key);
	double x;

	lb_job_path_join(path, sizeof path, prefix, key);
	if (v == NULL)
		return lb_job_missing(err, path);
	x = lb_job_num(v);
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
	char path[LB_JOB_PATH_LEN];

	lb_job_path_join(path, sizeof path, prefix, "dir");
	if (json_is_array(v) && json_array_size(v) == 3) {
		int ok = 1;

		for (size_t i = 0; i < 3; i++) {
			dir[i] = lb_job_num(json_array_get(v, i));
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
		char path[LB_JOB_PATH_LEN];

		lb_job_path_index(path, sizeof path, "edits.local", i);
		if (!json_is_object(e))
			return lb_error_set(err, LB_EINVAL, path,
					    "%s: must be an object {x, y, radius, strength, dir}",
					    path);
		if (lb_job_check_fields(e, path, fields, err) != 0)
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

int
lb_job_edits(const json_t *doc, lb_spec *spec, lb_error *err)
{
	static const char *const fields[] = { "local", NULL };
	const json_t *o, *v;

	if (lb_job_object(doc, "edits", "edits", &o, err) != 0)
		return -1;
	if (o == NULL)
		return 0;
	if (lb_job_check_fields(o, "edits", fields, err) != 0 ||
	    lb_job_numbers(o, "edits", spec, err) != 0 ||
	    lb_job_choices(o, "edits", spec, err) != 0)
		return -1;
	if ((v = json_object_get(o, "local")) != NULL)
		return parse_local(v, spec, err);
	return 0;
}
