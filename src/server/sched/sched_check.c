/* What a job must pass to be taken: the daemon's limits (frames, k,
 * posterize), its cost budget, and its assets in the store (there, a
 * normal map that holds normals, a sequence's maps of one size, the
 * exemplar's normal map a normal map of the exemplar's size). */
#include "server/sched/sched_check.h"

#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "io/file.h"
#include "io/map.h"
#include "io/png.h"

#include "server/sched/sched_assets.h"

#include <math.h>

#include "core/image.h"
#include "core/separate.h"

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
 * rule), else lb_map_file_info's (a MiB, then the whole file): every map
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
	return lb_map_file_info(path, spec, max_pixels, w, h, NULL);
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
	/* max_k (the key conf.c links to params.k) bounds the k-means a job
	 * runs: the clustering of the multilayer mode (the only one that
	 * reads params.k) and the posterize edit of any mode */
	int max_k = lbd_config_param_max(&s->cfg, "params.k");

	if (spec->mode == LB_MODE_MULTILAYER && spec->k > max_k)
		return lb_error_set(err, LB_EINVAL, "params.k",
				    "params.k: must be at most %d on this server",
				    max_k);
	if (spec->posterize > max_k)
		return lb_error_set(err, LB_EINVAL, "edits.posterize",
				    "edits.posterize: must be at most %d on this server (max_k)",
				    max_k);
	if (spec->n_normals < 1 || spec->normals == NULL)
		return lb_error_set(err, LB_EINVAL, "normals",
				    "normals: is required");
	return 0;
}

/* The cost's factors, in units (about 30 ms of one core) per megapixel-
 * frame unless said, from tests/bench/cost.py on the reference machine
 * (litblitd(8) tables the measurements, in seconds). A layer and
 * multilayer's k / 100 are the budget's first terms, kept: they are
 * within the measurements (a 1024^2 multilayer frame, k = 200, one layer:
 * 3 units, measured 2.8). Where a measurement varies with the data, the
 * factor is its worst case. */
#define COST_LAYER		1.0	/* each layer written */
#define COST_STYLEBLIT		6.0	/* styleblit's chunk search */
#define COST_K			0.01	/* multilayer, per cluster */
#define COST_K_WP0		0.05	/* and per cluster at wp near 0 (not
					 * 0), where the tile search cannot
					 * prune: x 1 / (1 + (wp /
					 * COST_WP_HALF)^2) */
#define COST_WP_HALF		0.25
#define COST_WP_PRUNES		2.0	/* wp from which it prunes all */
#define COST_WP0		10.0	/* wp = 0 from k = 256, which searches
					 * a grid over normal space instead
					 * (kmeans_index.c): per megapixel
					 * clustered, */
#define COST_K_WP0_GRID		0.005	/* and per cluster; the lesser of
					 * this and k x COST_K_WP0 (small k
					 * tests every centre) */
#define COST_POSTERIZE		2.0	/* per posterize level */
#define COST_BLUR		0.03	/* per (megapixel x radius pixel) of a
					 * 3-channel Gaussian blur */
#define COST_SMOOTH_CHANNELS	4.0	/* smooth blurs (a n, a) */
#define COST_DEPTH16		3.0	/* per layer, 16-bit samples */
#define COST_EXN		5.0	/* per megapixel of the exemplar's normal
					 * map: its decode and the lookup of
					 * where each normal is painted, once a
					 * job (0.07 to 0.15 s CPU on 1024^2 by
					 * mode, decode included: the worst) */

/* Per layer, the zlib level's work past level 1's (8-bit samples; x 2
 * at 16 bits). */
static const double cost_level[10] = { 0, 0, 2, 2, 5, 7, 7, 7, 11, 30 };

/* A Gaussian blur's radius in pixels, as lb_gaussian_kernel makes it. */
static double
blur_radius(double sigma_px)
{
	double r = ceil(3.0 * sigma_px);

	return r < LB_IMAGE_MAX_SIDE ? r : LB_IMAGE_MAX_SIDE;
}

void
lbd_job_cost(const lb_spec *spec, double mpix_frames, int map_w, int ex_w,
	     int ex_h, lbd_cost *out)
{
	int layers = __builtin_popcount(spec->layers);
	double nl = layers > 0 ? layers : 1, per, level, prep;
	struct {
		const char *name;
		double v;
	} t[6];

	memset(out, 0, sizeof *out);
	/* a one-map job without local edits edits and clusters its map
	 * once, every frame reusing it (lb_plan_new); else every frame */
	prep = spec->n_normals == 1 && spec->n_local == 0 && spec->frames > 0 ?
	       mpix_frames / spec->frames : mpix_frames;
	per = nl * COST_LAYER;
	if (spec->mode == LB_MODE_STYLEBLIT)
		per += COST_STYLEBLIT;
	if (spec->mode == LB_MODE_MULTILAYER)
		per += spec->k * COST_K;
	out->maps = mpix_frames * per;
	if (spec->mode == LB_MODE_MULTILAYER && spec->wp == 0.0) {
		double grid = COST_WP0 + spec->k * COST_K_WP0_GRID;
		double all = spec->k * COST_K_WP0;

		out->clustering = prep * (grid < all ? grid : all);
	} else if (spec->mode == LB_MODE_MULTILAYER) {
		double q = spec->wp / COST_WP_HALF;
		double fade = spec->wp < COST_WP_PRUNES ? 1.0 / (1.0 + q * q) :
			      0.0;

		out->clustering = prep * spec->k * COST_K_WP0 * fade;
	}
	if (spec->posterize > 0)
		out->edits += prep * spec->posterize * COST_POSTERIZE;
	if (spec->smooth > 0.0)
		out->edits += prep * COST_BLUR *
			      COST_SMOOTH_CHANNELS / 3.0 *
			      (1.0 + blur_radius(spec->smooth * map_w));
	level = cost_level[spec->compression < 0 ? 0 : spec->compression > 9 ?
			   9 : spec->compression];
	if (spec->bit_depth > 8)
		out->output = mpix_frames * nl * (COST_DEPTH16 + 2.0 * level);
	else
		out->output = mpix_frames * nl * level;
	if (ex_w > 0 && ex_h > 0 && spec->sigma > 0.0)
		out->exemplar = (double)ex_w * ex_h / 1e6 * COST_BLUR *
				(1.0 + lb_separated_blur_radius(ex_w, spec->sigma));
	t[0].name = "maps";
	t[0].v = out->maps;
	t[1].name = "clustering";
	t[1].v = out->clustering;
	t[2].name = "edits";
	t[2].v = out->edits;
	t[3].name = "output";
	t[3].v = out->output;
	/* the exemplar's normal map has the exemplar's size (checked) */
	if (ex_w > 0 && ex_h > 0 && spec->exemplar_normals != NULL)
		out->exemplar_normals = (double)ex_w * ex_h / 1e6 * COST_EXN;
	t[4].name = "exemplar";
	t[4].v = out->exemplar;
	t[5].name = "exemplar_normals";
	t[5].v = out->exemplar_normals;
	out->biggest = t[0].name;
	for (int i = 0, best = 0; i < 6; i++) {
		out->total += t[i].v;
		if (t[i].v > t[best].v) {
			best = i;
			out->biggest = t[i].name;
		}
	}
}

/* What to change when the term `biggest` is over the budget. */
static const char *
cost_hint(const char *biggest)
{
	static const struct {
		const char *term, *hint;
	} hints[] = {
		{ "maps", "fewer frames, smaller maps, fewer layers or a smaller params.k" },
		{ "clustering", "a smaller params.k, or params.wp of 0 or of 2 or more" },
		{ "edits", "fewer edits.posterize levels or a smaller edits.smooth" },
		{ "output", "output.bit_depth 8 or a lower output.compression" },
		{ "exemplar", "a smaller exemplar or a smaller params.sigma" },
		{ "exemplar_normals", "a smaller exemplar (and its normal map)" },
	};

	for (size_t i = 0; i < sizeof hints / sizeof hints[0]; i++)
		if (strcmp(hints[i].term, biggest) == 0)
			return hints[i].hint;
	return "a smaller job";
}

/* 0 if cost c is within the budget, else -1 with err. */
static int
check_cost(const lbd_sched *s, const lbd_cost *c, double mpix_frames,
	   lb_error *err)
{
	char exn[48] = "";

	if (s->cfg.max_job_cost <= 0 || !(c->total > s->cfg.max_job_cost))
		return 0;
	/* the term of the exemplar's normal map only for a job that has
	 * one: the others' message is what it was */
	if (c->exemplar_normals > 0.0)
		snprintf(exn, sizeof exn, ", exemplar_normals %.0f",
			 c->exemplar_normals);
	return lb_error_set(err, LB_EINVAL, "frames",
			    "the job costs %.0f (%.0f megapixel-frames; maps %.0f, clustering %.0f, edits %.0f, output %.0f, exemplar %.0f%s), over this server's max_job_cost of %d: most of it is the %s term: %s",
			    c->total, mpix_frames, c->maps, c->clustering,
			    c->edits, c->output, c->exemplar, exn,
			    s->cfg.max_job_cost, c->biggest,
			    cost_hint(c->biggest));
}

int
lbd_sched_check_cost(const lbd_sched *s, const lb_spec *spec, int w, int h,
		     int ex_w, int ex_h, lb_error *err)
{
	double mpix = (double)w * h / 1e6 * spec->frames;
	lbd_cost c;

	lbd_job_cost(spec, mpix, w, ex_w, ex_h, &c);
	return check_cost(s, &c, mpix, err);
}

int
lbd_sched_check_exn(const lb_spec *spec, int png_channels, int w, int h,
		    int ex_w, int ex_h, lb_error *err)
{
	const char *id = spec->exemplar_normals;

	if (png_channels > 0 && png_channels < 3)
		return lb_error_set(err, LB_EINVAL, "exemplar_normals",
				    "exemplar_normals: asset %s is a gray%s PNG, which holds no normals: a normal map is RGB or RGBA",
				    id, png_channels == 2 ? "+alpha" : "");
	if (ex_w > 0 && ex_h > 0 && (w != ex_w || h != ex_h))
		return lb_error_set(err, LB_EINVAL, "exemplar_normals",
				    "exemplar_normals: asset %s is %dx%d, the exemplar (asset %s) is %dx%d: the exemplar's normal map must have the exemplar's size, pixel for pixel",
				    id, w, h, spec->exemplar, ex_w, ex_h);
	return 0;
}

/* The exemplar's normal map at path probed as its decode would read it
 * (an EXR: the layer exemplar_guide.layer names, or the reader's choice):
 * its size, and its channels when it is a PNG (0 for an EXR). Its first
 * 64 KiB, then the whole file (at most max_upload_bytes) only when they
 * hold no whole EXR header. 0, or -1 with err naming exemplar_normals. */
static int
exn_probe(lbd_sched *s, const lb_spec *spec, const char *path, int *w,
	  int *h, int *channels, lb_error *err)
{
	const char *layer = spec->ex_layer[0] != '\0' ? spec->ex_layer : NULL;
	unsigned char *buf = malloc(EXR_HEAD_SMALL);
	lb_png_info info = { 0 };
	lb_error perr;
	size_t len = 0;
	int rc = -1;

	if (buf == NULL)
		return lb_error_nomem(err, "exemplar_normals");
	lb_error_clear(&perr);
	*channels = 0;
	if (lb_file_read_head(path, buf, EXR_HEAD_SMALL, &len, &perr) < 0) {
		free(buf);
		return lb_error_set(err, LB_EIO, "exemplar_normals",
				    "exemplar_normals: asset %s cannot be read",
				    spec->exemplar_normals);
	}
	if (lb_map_sniff(buf, len) == LB_MAP_PNG) {
		rc = lb_png_probe(buf, len, s->cfg.max_pixels, &info, &perr);
		*w = info.w;
		*h = info.h;
		*channels = info.channels;
	} else {
		rc = lb_map_probe(buf, len, s->cfg.max_pixels, layer, w, h,
				  &perr);
		if (rc != 0 && len == EXR_HEAD_SMALL &&
		    lb_map_sniff(buf, len) == LB_MAP_EXR) {
			/* a header longer than the head read */
			free(buf);
			buf = NULL;
			lb_error_clear(&perr);
			if (lb_file_read(path, s->cfg.max_upload_bytes, &buf,
					 &len, &perr) < 0)
				return lb_error_set(err, perr.code,
						    "exemplar_normals",
						    "exemplar_normals: asset %s cannot be read",
						    spec->exemplar_normals);
			rc = lb_map_probe(buf, len, s->cfg.max_pixels, layer, w,
					  h, &perr);
		}
	}
	free(buf);
	lbd_exn_layer_error(&perr);	/* exemplar_guide.layer, not guide's */
	if (rc != 0)
		return lb_error_set(err, LB_EINVAL, "exemplar_normals",
				    "exemplar_normals: asset %s is no normal map litblit reads: %s",
				    spec->exemplar_normals, perr.msg);
	return 0;
}

/* The exemplar's size from its PNG header: 0 x 0 when it cannot be read
 * (its decode says why). */
static void
exemplar_size(lbd_sched *s, const char *path, int *w, int *h)
{
	lb_png_info info;

	*w = *h = 0;
	if (lb_png_file_info(path, s->cfg.max_pixels, &info, NULL) == 0) {
		*w = info.w;
		*h = info.h;
	}
}

int
lbd_sched_check_exn_header(lbd_sched *s, const lb_spec *spec, lb_error *err)
{
	char path[PATH_MAX];
	int ew, eh, xw = 0, xh = 0, xc = 0;

	if (spec->exemplar_normals == NULL)
		return 0;
	if (check_asset(s, "exemplar", spec->exemplar, path, err) < 0)
		return -1;
	exemplar_size(s, path, &ew, &eh);
	if (check_asset(s, "exemplar_normals", spec->exemplar_normals, path,
			err) < 0 ||
	    exn_probe(s, spec, path, &xw, &xh, &xc, err) < 0)
		return -1;
	return lbd_sched_check_exn(spec, xc, xw, xh, ew, eh, err);
}

int
lbd_sched_check_limits(lbd_sched *s, const lb_spec *spec, lb_error *err)
{
	char field[32], path[PATH_MAX];
	int w0 = 0, h0 = 0, i0 = 0, have0 = 0, ew, eh, unknown = 0;
	int mismatch = 0;
	double mpix = 0.0;
	lbd_cost cost;
	lb_error size_err;

	if (lbd_sched_check(s, spec, err) < 0)
		return -1;
	if (check_asset(s, "exemplar", spec->exemplar, path, err) < 0)
		return -1;
	exemplar_size(s, path, &ew, &eh);
	if (lbd_sched_check_exn_header(s, spec, err) < 0)
		return -1;
	for (int i = 0; i < spec->n_normals; i++) {
		lb_png_info info;
		int png, w, h;

		lbd_normals_field(field, sizeof field, spec->n_normals, i);
		if (check_asset(s, field, spec->normals[i], path, err) < 0)
			return -1;
		png = lb_png_file_info(path, s->cfg.max_pixels, &info,
				       NULL) == 0;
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
			unknown++;	/* the render says what is wrong */
			continue;
		}
		/* a sequence's maps share map 0's size (from their headers:
		 * a PNG's first bytes, an EXR's first MiB), or its frames
		 * would differ and its animation could not be made; said
		 * after the cost, which counts each map as it is */
		if (have0 && (w != w0 || h != h0) && !mismatch) {
			lb_error_set(&size_err, LB_EINVAL, field,
				     "%s: asset %s is %dx%d, but normals[%d] (asset %s) is %dx%d: the maps of a sequence must share one size",
				     field, spec->normals[i], w, h, i0,
				     spec->normals[i0], w0, h0);
			mismatch = 1;
		}
		if (!have0) {	/* normals[0], unless its size is unknown */
			w0 = w;
			h0 = h;
			i0 = i;
			have0 = 1;
		}
		/* the cost counts every frame's own map: a rotation job's
		 * one map renders every frame */
		mpix += (double)w * h / 1e6 *
			(spec->n_normals > 1 ? 1 : spec->frames);
	}
	/* a map whose size cannot be read counts as the others */
	mpix += (double)w0 * h0 / 1e6 * unknown *
		(spec->n_normals > 1 ? 1 : spec->frames);
	lbd_job_cost(spec, mpix, w0, ew, eh, &cost);
	if (check_cost(s, &cost, mpix, err) < 0)
		return -1;
	if (mismatch) {
		*err = size_err;
		return -1;
	}
	return 0;
}
