/* The defaults table and the cross-field rules of a job. The numbers here are
 * the method's (the seed paper's and the issue's); nothing else in the
 * project repeats them. */
#include "spec.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define OFF(f) offsetof(lb_spec, f)

const lb_param_def lb_param_defs[] = {
	{ "frames", "frames", LB_PT_INT, 32, 1, 100000, OFF(frames),
	  "number of frames (default: the number of normal maps of a sequence)", 0 },
	{ "fps", "fps", LB_PT_DOUBLE, 24, 0.1, 240, OFF(fps),
	  "playback rate of the animation", 0 },
	{ "shot.first", "shot-first", LB_PT_INT, 0, 0, 99999, OFF(shot_first),
	  "a chunk of a shot: the shot frame (0-based) of the job's first frame; the light sweep and the keyframes count shot frames", 0 },
	{ "shot.frames", "shot-frames", LB_PT_INT, 0, 0, 100000, OFF(shot_frames),
	  "a chunk of a shot: the number of frames of the whole shot (0 = the job is the whole shot)", 0 },
	{ "lighting.theta[0]", NULL, LB_PT_DOUBLE, LB_DEFAULT_THETA0, -360, 360,
	  OFF(theta0), "start rotation about x, degrees (tilts the light up/down)", 0 },
	{ "lighting.theta[1]", NULL, LB_PT_DOUBLE, LB_DEFAULT_THETA1, -360, 360,
	  OFF(theta1), "end rotation about x, degrees", 0 },
	{ "lighting.phi[0]", NULL, LB_PT_DOUBLE, LB_DEFAULT_PHI0, -360, 360,
	  OFF(phi0), "start rotation about y, degrees (swings the light sideways)", 0 },
	{ "lighting.phi[1]", NULL, LB_PT_DOUBLE, LB_DEFAULT_PHI1, -360, 360,
	  OFF(phi1), "end rotation about y, degrees", 0 },
	{ "params.sigma", "sigma", LB_PT_DOUBLE, 0.03, 0, 1, OFF(sigma),
	  "base/detail separation blur, fraction of exemplar width (0 = no detail layer)", 0 },
	{ "params.k", "k", LB_PT_INT, 200, 1, 4096, OFF(k),
	  "number of k-means clusters of the detail transfer", 0 },
	{ "params.wp", "wp", LB_PT_DOUBLE, 4.0, 0, 1000, OFF(wp),
	  "weight of pixel position against normal in the clustering", 0 },
	{ "params.alpha", "alpha", LB_PT_DOUBLE, 1.5, 0, 64, OFF(alpha),
	  "patch scale: exemplar pixels per target pixel in the detail transfer", 0 },
	{ "params.anchor_grid", "anchor-grid", LB_PT_DOUBLE, 0.125, 0, 1, OFF(anchor_grid),
	  "spacing of the lattice each detail patch's source offset snaps to, fraction of exemplar width: the detail holds still while the light or the view turns (0 = the paper's offsets, which slide with them)", 0 },
	{ "params.seed", "seed", LB_PT_SEED, 1, 0, 9007199254740992.0, OFF(seed),
	  "seed of every random choice (styleblit jitter, posterize start)", 0 },
	{ "params.threshold", "threshold", LB_PT_DOUBLE, 24, 0, 765, OFF(threshold),
	  "styleblit: accept a chunk while the summed guide difference x 255 is below this", 0 },
	{ "params.blend_radius", "blend-radius", LB_PT_INT, 1, 0, 8, OFF(blend_radius),
	  "styleblit: radius of the voting that blends chunk seams", 0 },
	{ "edits.posterize", "posterize", LB_PT_INT, 0, 0, 256, OFF(posterize),
	  "flatten the guidance into K normal clusters (0 = off)", 0 },
	{ "edits.smooth", "smooth", LB_PT_DOUBLE, 0, 0, 1, OFF(smooth),
	  "Gaussian smoothing of the guidance, fraction of target width (0 = off)", 0 },
	{ "output.bit_depth", "bit-depth", LB_PT_INT, 8, 8, 16, OFF(bit_depth),
	  "bits per sample of final, base, detail and guidance PNGs (8 or 16)", 1 },
	{ "output.compression", "compression", LB_PT_INT, 1, 0, 9, OFF(compression),
	  "zlib level of the PNG encoder (1 = fast, 9 = small)", 0 },
	{ "guide.fov", "fov", LB_PT_DOUBLE, 0, 0, 179, OFF(fov),
	  "horizontal field of view in degrees, for guide.projection perspective (0 = not given)", 0 },
	{ NULL, NULL, LB_PT_INT, 0, 0, 0, 0, NULL, 0 }
};

static const char *const space_names[] = { "view", "world", NULL };
static const char *const y_names[] = { "up", "down", NULL };
static const char *const z_names[] = { "toward", "away", NULL };
static const char *const encoding_names[] = { "auto", "packed", "signed", NULL };
static const char *const alpha_names[] = { "auto", "straight", "premultiplied", NULL };
static const char *const projection_names[] = { "orthographic", "perspective", NULL };

/* x, y: fractions of the target size (the centre may sit outside the
 * frame); radius: fraction of the target width. */
const lb_local_def lb_local_defs[] = {
	{ "x", -1.0, 2.0, 0, NAN, offsetof(lb_local_op, x),
	  "centre, fraction of the width" },
	{ "y", -1.0, 2.0, 0, NAN, offsetof(lb_local_op, y),
	  "centre, fraction of the height (0 = top)" },
	{ "radius", 0.0, 4.0, 1, 0.1, offsetof(lb_local_op, radius),
	  "fraction of the width, above 0" },
	{ "strength", -16.0, 16.0, 0, 1.5, offsetof(lb_local_op, strength),
	  "negative darkens" },
	{ NULL, 0, 0, 0, 0, 0, NULL }
};

const lb_enum_def lb_enum_defs[] = {
	{ "guide.space", "space", space_names, OFF(space),
	  "space of the normals: view (the camera's), or world (needs guide.camera)" },
	{ "guide.y", "normal-y", y_names, OFF(flip_y),
	  "direction of +y in the map: up (OpenGL) or down (DirectX)" },
	{ "guide.z", "normal-z", z_names, OFF(flip_z),
	  "direction of +z in the map: toward the viewer or away" },
	{ "guide.encoding", "encoding", encoding_names, OFF(encoding),
	  "samples as packed n*0.5+0.5 or signed n; auto: float EXR signed, PNG packed" },
	{ "guide.alpha", "map-alpha", alpha_names, OFF(map_alpha),
	  "the maps' colour against their alpha: straight, or premultiplied (times alpha, divided again); auto: told from the antialiased fringe" },
	{ "guide.projection", "projection", projection_names, OFF(projection),
	  "orthographic (the paper's L(n) from n.xy) or perspective (each pixel's view basis, needs guide.fov)" },
	{ NULL, NULL, NULL, 0, NULL }
};

const lb_enum_def *
lb_enum_find(const char *name)
{
	for (const lb_enum_def *d = lb_enum_defs; d->key != NULL; d++)
		if (strcmp(d->key, name) == 0 || strcmp(d->flag, name) == 0)
			return d;
	return NULL;
}

void
lb_enum_list(const lb_enum_def *d, char *buf, size_t size)
{
	size_t used = 0;

	buf[0] = '\0';
	for (int i = 0; d->names[i] != NULL; i++) {
		int r = snprintf(buf + used, size - used, "%s%s",
				 i > 0 ? ", " : "", d->names[i]);

		if (r < 0 || (size_t)r >= size - used)
			return;
		used += (size_t)r;
	}
}

int
lb_enum_set(lb_spec *spec, const lb_enum_def *d, const char *name,
	    lb_error *err)
{
	char list[128];

	for (int i = 0; name != NULL && d->names[i] != NULL; i++)
		if (strcmp(d->names[i], name) == 0) {
			*(int *)((char *)spec + d->offset) = i;
			return 0;
		}
	lb_enum_list(d, list, sizeof list);
	return lb_error_set(err, LB_EINVAL, d->key, "%s: must be one of %s",
			    d->key, list);
}

const char *
lb_enum_get(const lb_spec *spec, const lb_enum_def *d)
{
	int v = *(const int *)((const char *)spec + d->offset);
	int n = 0;

	while (d->names[n] != NULL)
		n++;
	return v >= 0 && v < n ? d->names[v] : "?";
}

const lb_param_def *
lb_param_find(const char *name)
{
	for (const lb_param_def *d = lb_param_defs; d->key != NULL; d++)
		if (strcmp(d->key, name) == 0 ||
		    (d->flag != NULL && strcmp(d->flag, name) == 0))
			return d;
	return NULL;
}

const char *
lb_param_leaf(const lb_param_def *d, const char *prefix)
{
	size_t n = strlen(prefix);
	const char *leaf;

	if (n == 0)
		leaf = d->key;
	else if (strncmp(d->key, prefix, n) == 0 && d->key[n] == '.')
		leaf = d->key + n + 1;
	else
		return NULL;
	return strpbrk(leaf, ".[") == NULL ? leaf : NULL;
}

int
lb_param_set(lb_spec *spec, const lb_param_def *d, double v, lb_error *err)
{
	char *base = (char *)spec + d->offset;

	if (!isfinite(v) || v < d->min || v > d->max ||
	    (d->type != LB_PT_DOUBLE && v != floor(v))) {
		if (d->type == LB_PT_DOUBLE)
			return lb_error_set(err, LB_EINVAL, d->key,
					    "%s: must be a number in %g..%g",
					    d->key, d->min, d->max);
		return lb_error_set(err, LB_EINVAL, d->key,
				    "%s: must be an integer in %.0f..%.0f",
				    d->key, d->min, d->max);
	}
	if (d->ends_only && v != d->min && v != d->max)
		return lb_error_set(err, LB_EINVAL, d->key,
				    "%s: must be %.0f or %.0f", d->key, d->min, d->max);
	switch (d->type) {
	case LB_PT_INT:
		*(int *)base = (int)v;
		break;
	case LB_PT_DOUBLE:
		*(double *)base = v;
		break;
	case LB_PT_SEED:
		*(uint64_t *)base = (uint64_t)v;
		break;
	}
	return 0;
}

double
lb_param_get(const lb_spec *spec, const lb_param_def *d)
{
	const char *base = (const char *)spec + d->offset;

	switch (d->type) {
	case LB_PT_INT:
		return *(const int *)base;
	case LB_PT_DOUBLE:
		return *(const double *)base;
	case LB_PT_SEED:
		return (double)*(const uint64_t *)base;
	}
	return 0;
}

void
lb_spec_init(lb_spec *spec)
{
	memset(spec, 0, sizeof *spec);
	for (const lb_param_def *d = lb_param_defs; d->key != NULL; d++)
		(void)lb_param_set(spec, d, d->def, NULL);
	spec->mode = LB_MODE_MULTILAYER;
	spec->sampling = LB_SAMPLING_NEAREST;
	spec->interpolation = LB_INTERP_SPLINE;
	spec->layers = LB_DEFAULT_LAYERS;
}

void
lb_spec_free(lb_spec *spec)
{
	if (spec == NULL)
		return;
	free(spec->exemplar);
	for (int i = 0; i < spec->n_normals; i++)
		free(spec->normals[i]);
	free(spec->normals);
	free(spec->keyframes);
	free(spec->local);
	free(spec->camera);
	for (int i = 0; i < spec->n_position; i++)
		free(spec->position[i]);
	free(spec->position);
	lb_spec_init(spec);
}

unsigned
lb_mode_layers(lb_mode m)
{
	unsigned common = LB_LAYER_BIT(LB_LAYER_FINAL) |
			  LB_LAYER_BIT(LB_LAYER_GUIDANCE);

	switch (m) {
	case LB_MODE_MULTILAYER:
		return common | LB_LAYER_BIT(LB_LAYER_BASE) |
		       LB_LAYER_BIT(LB_LAYER_DETAIL) |
		       LB_LAYER_BIT(LB_LAYER_CLUSTERS) |
		       LB_LAYER_BIT(LB_LAYER_LABELS);
	case LB_MODE_STYLEBLIT:
		/* the chunks of the jittered grid play the clusters' part */
		return common | LB_LAYER_BIT(LB_LAYER_CLUSTERS) |
		       LB_LAYER_BIT(LB_LAYER_LABELS);
	case LB_MODE_LITSPHERE:
		return common;
	}
	return common;
}

int
lb_spec_check(const lb_spec *spec, lb_error *err)
{
	unsigned extra;

	if (spec->n_normals < 1)
		return lb_error_set(err, LB_EINVAL, "normals",
				    "normals: at least one normal map is required");
	if (spec->n_normals > 1 && spec->frames != spec->n_normals)
		return lb_error_set(err, LB_EINVAL, "frames",
				    "frames: a sequence of %d normal maps renders %d frames, not %d",
				    spec->n_normals, spec->n_normals, spec->frames);
	if (spec->shot_frames == 0 && spec->shot_first > 0)
		return lb_error_set(err, LB_EINVAL, "shot.frames",
				    "shot.frames: a chunk (shot.first %d) needs the number of frames of the whole shot",
				    spec->shot_first);
	if (spec->shot_frames > 0 &&
	    spec->shot_first + spec->frames > spec->shot_frames)
		return lb_error_set(err, LB_EINVAL, "shot.first",
				    "shot.first: the job's %d frames from shot frame %d end after the shot's %d frames (0..%d)",
				    spec->frames, spec->shot_first,
				    spec->shot_frames, spec->shot_frames - 1);
	if (spec->shot_first > 0 && spec->n_normals > 1 &&
	    spec->n_position > 0)
		return lb_error_set(err, LB_EINVAL, "shot.first",
				    "shot.first: a sequence with guide.position measures its surface in the box of the shot's frame 0, which a chunk does not have: render the whole shot's job with litblit render --range instead");
	for (int i = 0; i < spec->n_keyframes; i++) {
		const lb_keyframe *kf = &spec->keyframes[i];
		int n = lb_spec_shot_frames(spec);

		if (kf->frame < 0 || kf->frame >= n)
			return lb_error_set(err, LB_EINVAL, "lighting.keyframes",
					    "lighting.keyframes[%d].frame: must be an integer in 0..%d%s",
					    i, n - 1, spec->shot_frames > 0 ?
					    " (a frame of the shot)" : "");
		if (i > 0 && kf->frame <= spec->keyframes[i - 1].frame)
			return lb_error_set(err, LB_EINVAL, "lighting.keyframes",
					    "lighting.keyframes[%d].frame: keyframes must be in increasing frame order",
					    i);
	}
	if (spec->space == LB_SPACE_WORLD && spec->n_camera == 0)
		return lb_error_set(err, LB_EINVAL, "guide.camera",
				    "guide.camera: world-space normals need the camera's 4x4 camera-to-world matrix");
	if (spec->n_camera > 1 && spec->n_camera != spec->n_normals)
		return lb_error_set(err, LB_EINVAL, "guide.camera",
				    "guide.camera: %d matrices for %d normal maps (give one, or one per map)",
				    spec->n_camera, spec->n_normals);
	if (spec->space == LB_SPACE_VIEW && spec->n_camera > 0)
		return lb_error_set(err, LB_EINVAL, "guide.camera",
				    "guide.camera: given with guide.space view, where it is not used (set guide.space to world, or leave the camera out)");
	if (spec->projection == LB_PROJECTION_PERSPECTIVE && !(spec->fov > 0))
		return lb_error_set(err, LB_EINVAL, "guide.fov",
				    "guide.fov: perspective needs the horizontal field of view: degrees above 0, at most 179");
	if (spec->projection == LB_PROJECTION_ORTHOGRAPHIC && spec->fov > 0)
		return lb_error_set(err, LB_EINVAL, "guide.fov",
				    "guide.fov: given with guide.projection orthographic, where it is not used (set guide.projection to perspective, or leave the field of view out)");
	if (spec->n_position > 0 && spec->n_position != spec->n_normals)
		return lb_error_set(err, LB_EINVAL, "guide.position",
				    "guide.position: %d position passes for %d normal maps (one per map)",
				    spec->n_position, spec->n_normals);
	if (spec->posterize == 1)
		return lb_error_set(err, LB_EINVAL, "edits.posterize",
				    "edits.posterize: must be 0 (off) or an integer in 2..256");
	if (spec->layers == 0)
		return lb_error_set(err, LB_EINVAL, "layers",
				    "layers: at least one layer is required");
	extra = spec->layers & ~lb_mode_layers(spec->mode);
	if (extra != 0) {
		for (int l = 0; l < LB_NLAYERS; l++)
			if (extra & LB_LAYER_BIT(l))
				return lb_error_set(err, LB_EINVAL, "layers",
						    "layers: '%s' is not produced in %s mode",
						    lb_layer_name((lb_layer)l),
						    lb_mode_name(spec->mode));
	}
	return 0;
}

int
lb_spec_shot_frames(const lb_spec *spec)
{
	return spec->shot_frames > 0 ? spec->shot_frames : spec->frames;
}

static const char *const mode_names[] = { "multilayer", "litsphere", "styleblit" };
static const char *const sampling_names[] = { "nearest", "bilinear" };
static const char *const interp_names[] = { "spline", "linear" };
static const char *const layer_names[] = {
	"final", "base", "detail", "clusters", "labels", "guidance"
};

static int
name_index(const char *const *names, int n, const char *s)
{
	for (int i = 0; i < n; i++)
		if (strcmp(names[i], s) == 0)
			return i;
	return -1;
}

#define ENUM_FUNCS(type, tname, names, count)				\
	const char *lb_##tname##_name(type v)				\
	{								\
		return (int)v >= 0 && (int)v < (count) ? names[v] : "?"; \
	}								\
	int lb_##tname##_parse(const char *s, type *out)		\
	{								\
		int i = name_index(names, (count), s);			\
		if (i < 0)						\
			return -1;					\
		*out = (type)i;						\
		return 0;						\
	}

ENUM_FUNCS(lb_mode, mode, mode_names, 3)
ENUM_FUNCS(lb_sampling, sampling, sampling_names, 2)
ENUM_FUNCS(lb_interp, interp, interp_names, 2)
ENUM_FUNCS(lb_layer, layer, layer_names, LB_NLAYERS)
