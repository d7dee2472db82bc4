/* The job's lighting object: the light's sweep (theta, phi) or its
 * keyframes, and their interpolation. */
#include "job_int.h"

#include <stdlib.h>

/* Check `v` against a (possibly narrowed) copy of a table entry, reporting
 * under `path`, and hand back the value without touching the job's spec. */
static int
table_value(const lb_param_def *tmpl, const char *path, const json_t *v,
	    double *out, lb_error *err)
{
	lb_param_def d = *tmpl;
	lb_spec scratch;

	d.key = path;
	lb_spec_init(&scratch);
	if (lb_param_set(&scratch, &d, lb_job_num(v), err) != 0)
		return -1;
	*out = lb_param_get(&scratch, &d);
	return 0;
}

/* "theta" / "phi": [start, end] or one number for a constant angle. */
static int
parse_angles(const json_t *v, const char *which, lb_spec *spec, lb_error *err)
{
	char path[LB_JOB_PATH_LEN], k0[LB_JOB_PATH_LEN], k1[LB_JOB_PATH_LEN];
	const lb_param_def *d0, *d1;

	lb_job_path_join(path, sizeof path, "lighting", which);
	lb_job_path_index(k0, sizeof k0, path, 0);
	lb_job_path_index(k1, sizeof k1, path, 1);
	if ((d0 = lb_job_need_def(k0, err)) == NULL ||
	    (d1 = lb_job_need_def(k1, err)) == NULL)
		return -1;
	if (json_is_number(v)) {
		lb_param_def c0 = *d0, c1 = *d1;

		c0.key = c1.key = path;
		if (lb_param_set(spec, &c0, lb_job_num(v), err) != 0 ||
		    lb_param_set(spec, &c1, lb_job_num(v), err) != 0)
			return -1;
		return 0;
	}
	if (json_is_array(v) && json_array_size(v) == 2) {
		if (lb_param_set(spec, d0, lb_job_num(json_array_get(v, 0)), err) != 0 ||
		    lb_param_set(spec, d1, lb_job_num(json_array_get(v, 1)), err) != 0)
			return -1;
		return 0;
	}
	return lb_error_set(err, LB_EINVAL, path,
			    "%s: must be [start, end] or a single number, degrees in %g..%g",
			    path, d0->min, d0->max);
}

/* One of a keyframe's members, required, checked against `tmpl`. */
static int
keyframe_member(const json_t *kf, const char *prefix, const char *key,
		const lb_param_def *tmpl, double *out, lb_error *err)
{
	char path[LB_JOB_PATH_LEN];
	const json_t *v = json_object_get(kf, key);

	lb_job_path_join(path, sizeof path, prefix, key);
	if (v == NULL)
		return lb_job_missing(err, path);
	return table_value(tmpl, path, v, out, err);
}

/* Frame numbers count the shot's frames: they are checked against its
 * last (shot.frames - 1, or frames - 1 for a job that is the whole shot)
 * when the document fixes it, else only against the table's limit: the
 * CLI may still set --frames, and lb_spec_check has the last word either
 * way. */
static int
parse_keyframes(const json_t *v, lb_spec *spec, int frames_known,
		lb_error *err)
{
	static const char *const fields[] = { "frame", "theta", "phi", NULL };
	const lb_param_def *fd, *td, *pd;
	lb_param_def frame_def;
	size_t n = json_is_array(v) ? json_array_size(v) : 0;

	if (n < 1 || n > LB_MAX_KEYFRAMES)
		return lb_error_set(err, LB_EINVAL, "lighting.keyframes",
				    "lighting.keyframes: must be an array of 1..%d objects {frame, theta, phi}",
				    LB_MAX_KEYFRAMES);
	if ((fd = lb_job_need_def("frames", err)) == NULL ||
	    (td = lb_job_need_def("lighting.theta[0]", err)) == NULL ||
	    (pd = lb_job_need_def("lighting.phi[0]", err)) == NULL)
		return -1;
	frame_def = *fd;
	frame_def.type = LB_PT_INT;
	frame_def.min = 0;
	frame_def.max = (spec->shot_frames > 0 ? spec->shot_frames :
			 frames_known ? spec->frames : fd->max) - 1;

	spec->keyframes = calloc(n, sizeof *spec->keyframes);
	if (spec->keyframes == NULL)
		return lb_error_nomem(err, "lighting.keyframes");
	for (size_t i = 0; i < n; i++) {
		const json_t *e = json_array_get(v, i);
		lb_keyframe *kf = &spec->keyframes[i];
		char path[LB_JOB_PATH_LEN];
		double frame;

		lb_job_path_index(path, sizeof path, "lighting.keyframes", i);
		if (!json_is_object(e))
			return lb_error_set(err, LB_EINVAL, path,
					    "%s: must be an object {frame, theta, phi}",
					    path);
		if (lb_job_check_fields(e, path, fields, err) != 0 ||
		    keyframe_member(e, path, "frame", &frame_def, &frame, err) != 0 ||
		    keyframe_member(e, path, "theta", td, &kf->theta, err) != 0 ||
		    keyframe_member(e, path, "phi", pd, &kf->phi, err) != 0)
			return -1;
		kf->frame = (int)frame;
		spec->n_keyframes = (int)i + 1;
	}
	return 0;
}

int
lb_job_lighting(const json_t *doc, lb_spec *spec, int frames_known,
		lb_error *err)
{
	static const char *const fields[] = { "theta", "phi", "keyframes", NULL };
	const json_t *o, *theta, *phi, *kf;

	if (lb_job_object(doc, "lighting", "lighting", &o, err) != 0)
		return -1;
	if (o == NULL)
		return 0;
	if (lb_job_check_fields(o, "lighting", fields, err) != 0 ||
	    lb_job_numbers(o, "lighting", spec, err) != 0)
		return -1;
	theta = json_object_get(o, "theta");
	phi = json_object_get(o, "phi");
	kf = json_object_get(o, "keyframes");
	if (kf != NULL && (theta != NULL || phi != NULL))
		return lb_error_set(err, LB_EINVAL, "lighting",
				    "lighting: give either theta/phi or keyframes");
	if ((theta != NULL && parse_angles(theta, "theta", spec, err) != 0) ||
	    (phi != NULL && parse_angles(phi, "phi", spec, err) != 0) ||
	    (kf != NULL && parse_keyframes(kf, spec, frames_known, err) != 0))
		return -1;
	/* the table's choices (lighting.interpolation) */
	return lb_job_choices(o, "lighting", spec, err);
}
