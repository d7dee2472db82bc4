/* What a job must pass to be taken: the daemon's limits (frames, k,
 * posterize), its cost budget, and its assets in the store (there, and a
 * normal map that holds normals). */
#include "server/sched/sched_int.h"

/* Asset `id` of field exists; its path into path[PATH_MAX]. */
static int
check_asset(lbd_sched *s, const char *field, const char *id, char *path,
	    lb_error *err)
{
	if (id == NULL)
		return lb_error_set(err, LB_EINVAL, field, "%s: is required",
				    field);
	if (lbd_asset_path(s->store, field, id, path, PATH_MAX, err) < 0)
		return -1;
	if (!lbd_store_asset_exists(s->store, id))
		return lb_error_set(err, LB_EINVAL, field, "%s: no asset %s",
				    field, id);
	return 0;
}

int
lbd_sched_check(const lbd_sched *s, const lb_spec *spec, lb_error *err)
{
	int max_frames = s->cfg.max_frames < FRAME_LIMIT ? s->cfg.max_frames :
			 FRAME_LIMIT;

	if (spec->frames > max_frames)
		return lb_error_set(err, LB_EINVAL, "frames",
				    "frames: must be at most %d on this server",
				    max_frames);
	/* max_k bounds the k-means a job runs: the clustering of the
	 * multilayer mode (the only one that reads params.k) and the
	 * posterize edit of any mode */
	if (spec->mode == LB_MODE_MULTILAYER && spec->k > s->cfg.max_k)
		return lb_error_set(err, LB_EINVAL, "params.k",
				    "params.k: must be at most %d on this server",
				    s->cfg.max_k);
	if (spec->posterize > s->cfg.max_k)
		return lb_error_set(err, LB_EINVAL, "edits.posterize",
				    "edits.posterize: must be at most %d on this server (max_k)",
				    s->cfg.max_k);
	if (spec->n_normals < 1 || spec->normals == NULL)
		return lb_error_set(err, LB_EINVAL, "normals",
				    "normals: is required");
	return 0;
}

double
lbd_job_cost(const lb_spec *spec, int w, int h)
{
	int layers = __builtin_popcount(spec->layers);
	double per = layers > 0 ? layers : 1;

	if (spec->mode == LB_MODE_MULTILAYER)
		per += spec->k / 100.0;
	return (double)w * h / 1e6 * spec->frames * per;
}

int
lbd_sched_check_cost(const lbd_sched *s, const lb_spec *spec, int w, int h,
		     lb_error *err)
{
	double cost = lbd_job_cost(spec, w, h);

	if (s->cfg.max_job_cost > 0 && cost > s->cfg.max_job_cost)
		return lb_error_set(err, LB_EINVAL, "frames",
				    "the job costs %.0f (megapixels x frames x (layers + k/100)), over this server's max_job_cost of %d: fewer frames, smaller maps, fewer layers or a smaller k",
				    cost, s->cfg.max_job_cost);
	return 0;
}

int
lbd_sched_check_limits(lbd_sched *s, const lb_spec *spec, lb_error *err)
{
	char field[32], path[PATH_MAX];

	if (lbd_sched_check(s, spec, err) < 0)
		return -1;
	if (check_asset(s, "exemplar", spec->exemplar, path, err) < 0)
		return -1;
	for (int i = 0; i < spec->n_normals; i++) {
		lb_png_info info;
		int png, w, h;

		lbd_normals_field(field, sizeof field, spec->n_normals, i);
		if (check_asset(s, field, spec->normals[i], path, err) < 0)
			return -1;
		png = lbd_png_file_info(path, s->cfg.max_pixels, &info) == 0;
		/* what would fail only at render: a gray PNG holds no
		 * normals (an EXR's channels are checked by its layer) */
		if (png && info.channels < 3)
			return lb_error_set(err, LB_EINVAL, field,
					    "%s: asset %s is a gray%s PNG, which holds no normals: a normal map is RGB or RGBA",
					    field, spec->normals[i],
					    info.channels == 2 ? "+alpha" : "");
		/* the cost, from the first map's size */
		if (i > 0)
			continue;
		if (png) {
			w = info.w;
			h = info.h;
		} else if (lbd_map_file_size(path, spec, s->cfg.max_pixels, &w, &h) < 0) {
			continue;	/* the render says what is wrong */
		}
		if (lbd_sched_check_cost(s, spec, w, h, err) < 0)
			return -1;
	}
	return 0;
}
