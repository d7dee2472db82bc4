/* The job's guide object: how the maps encode their normals (the
 * table's guide.* choices and guide.fov), the EXR layer, the camera and
 * the position passes. */
#include "job_int.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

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
			double x = lb_job_num(json_array_get(row, c));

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
		char path[LB_JOB_PATH_LEN];

		if (list)
			lb_job_path_index(path, sizeof path, "guide.camera", i);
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

int
lb_job_guide(const json_t *doc, lb_spec *spec, lb_job_resolve_fn resolve,
	     void *ctx, lb_error *err)
{
	static const char *const fields[] = { "camera", "layer", "position", NULL };
	const json_t *o, *v;
	int flip_y = spec->flip_y;

	if (lb_job_object(doc, "guide", "guide", &o, err) != 0)
		return -1;
	if (o == NULL)
		return 0;
	if (lb_job_check_fields(o, "guide", fields, err) != 0 ||
	    lb_job_numbers(o, "guide", spec, err) != 0 ||
	    lb_job_choices(o, "guide", spec, err) != 0)
		return -1;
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
	    lb_job_refs(v, "guide.position", resolve, ctx, &spec->position,
			&spec->n_position, err) != 0)
		return -1;
	return 0;
}
