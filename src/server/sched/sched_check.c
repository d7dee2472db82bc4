/* What a job must pass to be taken: the daemon's limits (frames, k,
 * posterize), its cost budget, and its assets in the store (there, a
 * normal map that holds normals, a sequence's maps of one size). */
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

/* An EXR map's size from the first 64 KiB of its file (its header, as a
 * rule), else lbd_map_file_size's (a MiB, then the whole file): every map
 * of a sequence is looked at on submission, so the common case reads
 * little. 0, or -1. */
#define EXR_HEAD_SMALL ((size_t)64 << 10)

static int
exr_size(const char *path, const lb_spec *spec, uint64_t max_pixels, int *w,
	 int *h)
{
	unsigned char *buf = malloc(EXR_HEAD_SMALL);
	int fd = buf != NULL ? open(path, O_RDONLY | O_CLOEXEC) : -1;
	size_t got = 0;
	int rc = -1;

	while (fd >= 0 && got < EXR_HEAD_SMALL) {
		ssize_t r = read(fd, buf + got, EXR_HEAD_SMALL - got);

		if (r < 0 && errno == EINTR)
			continue;
		if (r <= 0)
			break;
		got += (size_t)r;
	}
	if (fd >= 0) {
		close(fd);
		rc = lb_map_probe(buf, got, max_pixels, spec->layer, w, h, NULL);
	}
	free(buf);
	if (rc == 0 || (fd >= 0 && got < EXR_HEAD_SMALL))
		return rc;	/* the whole file was there */
	return lbd_map_file_size(path, spec, max_pixels, w, h);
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
	int w0 = 0, h0 = 0, have0 = 0;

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
		if (png) {
			w = info.w;
			h = info.h;
		} else if (exr_size(path, spec, s->cfg.max_pixels, &w, &h) < 0) {
			continue;	/* the render says what is wrong */
		}
		/* a sequence's maps share map 0's size (from their headers:
		 * a PNG's first bytes, an EXR's first MiB), or its frames
		 * would differ and its animation could not be made */
		if (i > 0 && have0 && (w != w0 || h != h0))
			return lb_error_set(err, LB_EINVAL, field,
					    "%s: asset %s is %dx%d, but normals[0] (asset %s) is %dx%d: the maps of a sequence must share one size",
					    field, spec->normals[i], w, h,
					    spec->normals[0], w0, h0);
		if (i > 0)
			continue;
		w0 = w;
		h0 = h;
		have0 = 1;
		/* the cost, from the first map's size */
		if (lbd_sched_check_cost(s, spec, w, h, err) < 0)
			return -1;
	}
	return 0;
}
