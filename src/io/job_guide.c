/* The job's guide object: how the maps encode their normals (the
 * table's guide.* choices and guide.fov), the EXR layer, the camera and
 * the position passes; and exemplar_guide, the same for the exemplar's
 * own normal map (exemplar_normals). */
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

/* guide.layer, exemplar_guide.layer (`path`): an EXR layer prefix, ""
 * for auto, into out[LB_EXR_LAYER_MAX]. */
static int
parse_layer_name(const json_t *v, const char *path, char *out, lb_error *err)
{
	const char *s = json_string_value(v);
	size_t n = json_string_length(v);

	if (s == NULL || strlen(s) != n || n >= LB_EXR_LAYER_MAX)
		goto bad;
	for (size_t i = 0; i < n; i++)
		if ((unsigned char)s[i] < 0x20 || s[i] == 0x7f)
			goto bad;
	memcpy(out, s, n + 1);
	return 0;
bad:
	return lb_error_set(err, LB_EINVAL, path,
			    "%s: must be an EXR layer name of at most %d printable characters",
			    path, LB_EXR_LAYER_MAX - 1);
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
	    parse_layer_name(v, "guide.layer", spec->layer, err) != 0)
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

int
lb_job_exemplar_guide(const json_t *doc, lb_spec *spec, lb_error *err)
{
	static const char *const fields[] = { "camera", "layer", NULL };
	const json_t *o, *v;

	if (lb_job_object(doc, "exemplar_guide", "exemplar_guide", &o, err) != 0)
		return -1;
	if (o == NULL)
		return 0;
	if (json_object_get(doc, "exemplar_normals") == NULL)
		return lb_error_set(err, LB_EINVAL, "exemplar_guide",
				    "exemplar_guide: only with exemplar_normals (the exemplar's own normal map, which it describes)");
	if (lb_job_check_fields(o, "exemplar_guide", fields, err) != 0 ||
	    lb_job_numbers(o, "exemplar_guide", spec, err) != 0 ||
	    lb_job_choices(o, "exemplar_guide", spec, err) != 0)
		return -1;
	if ((v = json_object_get(o, "layer")) != NULL &&
	    parse_layer_name(v, "exemplar_guide.layer", spec->ex_layer,
			     err) != 0)
		return -1;
	if ((v = json_object_get(o, "camera")) != NULL) {
		/* the exemplar is one picture: one matrix */
		spec->ex_camera = calloc(1, sizeof *spec->ex_camera);
		if (spec->ex_camera == NULL)
			return lb_error_nomem(err, "exemplar_guide.camera");
		if (parse_matrix(v, "exemplar_guide.camera", spec->ex_camera[0],
				 err) != 0)
			return -1;
		spec->n_ex_camera = 1;
	}
	return 0;
}
