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
	  "number of frames (default: the number of normal maps of a sequence)", 0, 0 },
	{ "fps", "fps", LB_PT_DOUBLE, 24, 0.1, 240, OFF(fps),
	  "playback rate of the animation", 0, 0 },
	{ "shot.first", "shot-first", LB_PT_INT, 0, 0, 99999, OFF(shot_first),
	  "a chunk of a shot: the shot frame (0-based) of the job's first frame; the light sweep and the keyframes count shot frames", 0, 0 },
	{ "shot.frames", "shot-frames", LB_PT_INT, 0, 0, 100000, OFF(shot_frames),
	  "a chunk of a shot: the number of frames of the whole shot (0 = the job is the whole shot)", 0, 0 },
	{ "lighting.theta[0]", NULL, LB_PT_DOUBLE, LB_DEFAULT_THETA0, -360, 360,
	  OFF(theta0), "start rotation about x, degrees (tilts the light up/down)", 0, 0 },
	{ "lighting.theta[1]", NULL, LB_PT_DOUBLE, LB_DEFAULT_THETA1, -360, 360,
	  OFF(theta1), "end rotation about x, degrees", 0, 0 },
	{ "lighting.phi[0]", NULL, LB_PT_DOUBLE, LB_DEFAULT_PHI0, -360, 360,
	  OFF(phi0), "start rotation about y, degrees (swings the light sideways)", 0, 0 },
	{ "lighting.phi[1]", NULL, LB_PT_DOUBLE, LB_DEFAULT_PHI1, -360, 360,
	  OFF(phi1), "end rotation about y, degrees", 0, 0 },
	{ "params.sigma", "sigma", LB_PT_DOUBLE, 0.03, 0, 1, OFF(sigma),
	  "base/detail separation blur, fraction of exemplar width (0 = no detail layer)", 0, 1 },
	{ "params.k", "k", LB_PT_INT, 200, 1, 4096, OFF(k),
	  "number of k-means clusters of the detail transfer", 0, 1 },
	{ "params.wp", "wp", LB_PT_DOUBLE, 4.0, 0, 1000, OFF(wp),
	  "weight of pixel position against normal in the clustering", 0, 1 },
	{ "params.alpha", "alpha", LB_PT_DOUBLE, 1.5, 0, 64, OFF(alpha),
	  "patch scale: exemplar pixels per target pixel in the detail transfer", 0, 0 },
	{ "params.anchor_grid", "anchor-grid", LB_PT_DOUBLE, 0.125, 0, 1, OFF(anchor_grid),
	  "spacing of the lattice each detail patch's source offset snaps to, fraction of exemplar width: the detail holds still while the light or the view turns (0 = the paper's offsets, which slide with them)", 0, 0 },
	{ "params.seed", "seed", LB_PT_SEED, 1, 0, 9007199254740992.0, OFF(seed),
	  "seed of every random choice (styleblit jitter, posterize start)", 0, 1 },
	{ "params.threshold", "threshold", LB_PT_DOUBLE, 24, 0, 765, OFF(threshold),
	  "styleblit: accept a chunk while the summed guide difference x 255 is below this", 0, 1 },
	{ "params.blend_radius", "blend-radius", LB_PT_INT, 1, 0, 8, OFF(blend_radius),
	  "styleblit: radius of the voting that blends chunk seams", 0, 1 },
	{ "edits.posterize", "posterize", LB_PT_INT, 0, 0, 256, OFF(posterize),
	  "flatten the guidance into K normal clusters (0 = off)", 0, 1 },
	{ "edits.smooth", "smooth", LB_PT_DOUBLE, 0, 0, 1, OFF(smooth),
	  "Gaussian smoothing of the guidance, fraction of target width (0 = off)", 0, 1 },
	{ "output.bit_depth", "bit-depth", LB_PT_INT, 8, 8, 16, OFF(bit_depth),
	  "bits per sample of final, base, detail and guidance PNGs (8 or 16)", 1, 1 },
	{ "output.compression", "compression", LB_PT_INT, 1, 0, 9, OFF(compression),
	  "zlib level of the PNG encoder (1 = fast, 9 = small)", 0, 0 },
	{ "guide.fov", "fov", LB_PT_DOUBLE, 0, 0, 179, OFF(fov),
	  "horizontal field of view in degrees, for guide.projection perspective (0 = not given)", 0, 0 },
	{ NULL, NULL, LB_PT_INT, 0, 0, 0, 0, NULL, 0, 0 }
};

static const char *const space_names[] = { "view", "world", NULL };
static const char *const y_names[] = { "up", "down", NULL };
static const char *const z_names[] = { "toward", "away", NULL };
static const char *const encoding_names[] = { "auto", "packed", "signed", NULL };
static const char *const alpha_names[] = { "auto", "straight", "premultiplied", NULL };
static const char *const position_space_names[] = { "world", "rest", "uv", NULL };
static const char *const projection_names[] = { "orthographic", "perspective", NULL };
/* in the order of lb_mode, lb_sampling, lb_interp and lb_layer */
static const char *const mode_names[] = { "multilayer", "litsphere", "styleblit", NULL };
static const char *const sampling_names[] = { "nearest", "bilinear", NULL };
static const char *const interp_names[] = { "spline", "linear", NULL };
static const char *const layer_names[] = {
	"final", "base", "detail", "clusters", "labels", "guidance", NULL
};

_Static_assert(sizeof layer_names / sizeof layer_names[0] == LB_NLAYERS + 1,
	       "a name per lb_layer");
_Static_assert(sizeof position_space_names / sizeof position_space_names[0] ==
	       LB_POSITION_UV + 2, "a name per lb_position_space");
_Static_assert(sizeof mode_names / sizeof mode_names[0] == LB_MODE_STYLEBLIT + 2,
	       "a name per lb_mode");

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

/* The guide's choices come first: the help lists them with the inputs. */
const lb_enum_def lb_enum_defs[] = {
	{ "guide.space", "space", space_names, OFF(space), 0, 0,
	  "space of the normals: view (the camera's), or world (needs guide.camera)", 0 },
	{ "guide.y", "normal-y", y_names, OFF(flip_y), 0, 0,
	  "direction of +y in the map: up (OpenGL) or down (DirectX)", 0 },
	{ "guide.z", "normal-z", z_names, OFF(flip_z), 0, 0,
	  "direction of +z in the map: toward the viewer or away", 0 },
	{ "guide.encoding", "encoding", encoding_names, OFF(encoding), 0, 0,
	  "samples as packed n*0.5+0.5 or signed n; auto: float EXR signed, PNG packed", 0 },
	{ "guide.alpha", "map-alpha", alpha_names, OFF(map_alpha), 0, 0,
	  "the maps' colour against their alpha: straight, or premultiplied (times alpha, divided again); auto: told from the antialiased fringe", 0 },
	{ "exemplar_guide.space", "exemplar-space", space_names, OFF(ex_space), 0, 1,
	  "space of the exemplar's normal map (exemplar_normals): view, or world (needs exemplar_guide.camera)", 0 },
	{ "exemplar_guide.y", "exemplar-normal-y", y_names, OFF(ex_flip_y), 0, 1,
	  "direction of +y in the exemplar's normal map: up (OpenGL) or down (DirectX)", 0 },
	{ "exemplar_guide.z", "exemplar-normal-z", z_names, OFF(ex_flip_z), 0, 1,
	  "direction of +z in the exemplar's normal map: toward the viewer or away", 0 },
	{ "exemplar_guide.encoding", "exemplar-encoding", encoding_names, OFF(ex_encoding), 0, 1,
	  "the exemplar's normal map's samples as packed n*0.5+0.5 or signed n; auto: float EXR signed, PNG packed", 0 },
	{ "exemplar_guide.alpha", "exemplar-map-alpha", alpha_names, OFF(ex_map_alpha), 0, 1,
	  "the exemplar's normal map's colour against its alpha: straight, or premultiplied; auto: told from the antialiased fringe", 0 },
	{ "guide.projection", "projection", projection_names, OFF(projection), 0, 0,
	  "orthographic (the paper's L(n) from n.xy) or perspective (each pixel's view basis, needs guide.fov)", 0 },
	{ "guide.position_space", "position-space", position_space_names,
	  OFF(position_space), 0, 0,
	  "what guide.position holds: world positions (slide over a figure that moves or deforms), rest (undeformed) coordinates or uv (u, v, 0), both the same surface point in every frame",
	  1 },
	{ "mode", "mode", mode_names, OFF(mode), 0, 1,
	  "the method: multilayer (the paper: lit-sphere base plus cluster detail), litsphere (Sloan et al. 2001) or styleblit (Sykora et al. 2019)", 0 },
	{ "params.sampling", "sampling", sampling_names, OFF(sampling), 0, 1,
	  "exemplar lookups: nearest keeps strokes crisp, bilinear is smoother", 0 },
	{ "lighting.interpolation", "interpolation", interp_names,
	  OFF(interpolation), 0, 0,
	  "keyframe interpolation: spline (C1 Catmull-Rom) or linear", 0 },
	{ "layers", "layers", layer_names, OFF(layers), 1, 0,
	  "layers to write", 0 },
	{ NULL, NULL, NULL, 0, 0, 0, NULL, 0 }
};

const lb_enum_def *
lb_enum_find(const char *name)
{
	for (const lb_enum_def *d = lb_enum_defs; d->key != NULL; d++)
		if (strcmp(d->key, name) == 0 || strcmp(d->flag, name) == 0)
			return d;
	return NULL;
}

int
lb_enum_index(const lb_enum_def *d, const char *name)
{
	for (int i = 0; name != NULL && d->names[i] != NULL; i++)
		if (strcmp(d->names[i], name) == 0)
			return i;
	return -1;
}

const char *
lb_enum_name(const lb_enum_def *d, int i)
{
	int n = 0;

	while (d->names[n] != NULL)
		n++;
	return i >= 0 && i < n ? d->names[i] : "?";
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

/* "key: must be one of a, b, c", under `path` (the key or one entry of a
 * set, "layers[1]"). */
static int
not_a_value(const lb_enum_def *d, const char *path, lb_error *err)
{
	char list[256];

	lb_enum_list(d, list, sizeof list);
	return lb_error_set(err, LB_EINVAL, path, "%s: must be one of %s",
			    path, list);
}

int
lb_enum_set(lb_spec *spec, const lb_enum_def *d, const char *name,
	    lb_error *err)
{
	char *field = (char *)spec + d->offset;
	int i = lb_enum_index(d, name);

	if (i < 0)
		return not_a_value(d, d->key, err);
	if (d->set)
		*(unsigned *)(void *)field = 1u << i;
	else
		*(int *)(void *)field = i;
	return 0;
}

int
lb_enum_set_names(lb_spec *spec, const lb_enum_def *d,
		  const char *const *names, size_t n, lb_error *err)
{
	char list[256], path[LB_ERROR_FIELD_MAX];
	unsigned set = 0;

	if (!d->set)
		return n == 1 ? lb_enum_set(spec, d, names[0], err) :
		       not_a_value(d, d->key, err);
	if (n == 0) {
		lb_enum_list(d, list, sizeof list);
		return lb_error_set(err, LB_EINVAL, d->key,
				    "%s: must be a non-empty array of names, each one of %s",
				    d->key, list);
	}
	for (size_t j = 0; j < n; j++) {
		int i = lb_enum_index(d, names[j]);
		int r = snprintf(path, sizeof path, "%s[%zu]", d->key, j);

		if (r < 0 || (size_t)r >= sizeof path)
			path[0] = '\0';
		if (i < 0)
			return not_a_value(d, path, err);
		if (set & (1u << i))
			return lb_error_set(err, LB_EINVAL, path,
					    "%s: '%s' is listed twice", path,
					    d->names[i]);
		set |= 1u << i;
	}
	*(unsigned *)(void *)((char *)spec + d->offset) = set;
	return 0;
}

unsigned
lb_enum_value(const lb_spec *spec, const lb_enum_def *d)
{
	const char *field = (const char *)spec + d->offset;

	if (d->set)
		return *(const unsigned *)(const void *)field;
	return (unsigned)*(const int *)(const void *)field;
}

const char *
lb_enum_get(const lb_spec *spec, const lb_enum_def *d)
{
	return lb_enum_name(d, (int)lb_enum_value(spec, d));
}

/* The member name of `key` inside the object at `prefix`, or NULL when it
 * lives elsewhere or deeper, or is an array element. */
static const char *
key_leaf(const char *key, const char *prefix)
{
	size_t n = strlen(prefix);
	const char *leaf;

	if (n == 0)
		leaf = key;
	else if (strncmp(key, prefix, n) == 0 && key[n] == '.')
		leaf = key + n + 1;
	else
		return NULL;
	return strpbrk(leaf, ".[") == NULL ? leaf : NULL;
}

const char *
lb_enum_leaf(const lb_enum_def *d, const char *prefix)
{
	return key_leaf(d->key, prefix);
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
	return key_leaf(d->key, prefix);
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
	for (const lb_enum_def *d = lb_enum_defs; d->key != NULL; d++)
		(void)lb_enum_set(spec, d, d->names[0], NULL);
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
	free(spec->exemplar_normals);
	free(spec->ex_camera);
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

/* Whether anything of exemplar_guide differs from its defaults. */
static int
exemplar_guide_given(const lb_spec *spec)
{
	if (spec->ex_layer[0] != '\0' || spec->n_ex_camera > 0)
		return 1;
	for (const lb_enum_def *d = lb_enum_defs; d->key != NULL; d++)
		if (strncmp(d->key, "exemplar_guide.", 15) == 0 &&
		    lb_enum_value(spec, d) != 0)
			return 1;
	return 0;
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
	if (spec->exemplar_normals == NULL && exemplar_guide_given(spec))
		return lb_error_set(err, LB_EINVAL, "exemplar_guide",
				    "exemplar_guide: only with exemplar_normals (the exemplar's own normal map, which it describes)");
	if (spec->ex_space == LB_SPACE_WORLD && spec->n_ex_camera == 0)
		return lb_error_set(err, LB_EINVAL, "exemplar_guide.camera",
				    "exemplar_guide.camera: a world-space exemplar normal map needs its camera's 4x4 camera-to-world matrix");
	if (spec->ex_space == LB_SPACE_VIEW && spec->n_ex_camera > 0)
		return lb_error_set(err, LB_EINVAL, "exemplar_guide.camera",
				    "exemplar_guide.camera: given with exemplar_guide.space view, where it is not used (set exemplar_guide.space to world, or leave the camera out)");
	if (spec->projection == LB_PROJECTION_PERSPECTIVE && !(spec->fov > 0))
		return lb_error_set(err, LB_EINVAL, "guide.fov",
				    "guide.fov: perspective needs the horizontal field of view: degrees above 0, at most 179");
	if (spec->projection == LB_PROJECTION_ORTHOGRAPHIC && spec->fov > 0)
		return lb_error_set(err, LB_EINVAL, "guide.fov",
				    "guide.fov: given with guide.projection orthographic, where it is not used (set guide.projection to perspective, or leave the field of view out)");
	if (spec->position_space != LB_POSITION_WORLD && spec->n_position == 0)
		return lb_error_set(err, LB_EINVAL, "guide.position_space",
				    "guide.position_space: %s given without guide.position, where it is not used (give the position passes, or leave guide.position_space out)",
				    position_space_names[spec->position_space]);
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

/* The entry of lb_enum_defs that lives at `offset`. */
static const lb_enum_def *
enum_at(size_t offset)
{
	for (const lb_enum_def *d = lb_enum_defs; d->key != NULL; d++)
		if (d->offset == offset)
			return d;
	return NULL;
}

const char *
lb_mode_name(lb_mode m)
{
	const lb_enum_def *d = enum_at(OFF(mode));

	return d != NULL ? lb_enum_name(d, (int)m) : "?";
}

const char *
lb_layer_name(lb_layer l)
{
	const lb_enum_def *d = enum_at(OFF(layers));

	return d != NULL ? lb_enum_name(d, (int)l) : "?";
}

int
lb_layer_parse(const char *s, lb_layer *out)
{
	const lb_enum_def *d = enum_at(OFF(layers));
	int i = d != NULL ? lb_enum_index(d, s) : -1;

	if (i < 0)
		return -1;
	*out = (lb_layer)i;
	return 0;
}
