/* The job specification: what to render, after parsing and defaults, plus
 * the one table of the method's defaults and limits that the job parser, the
 * CLI, the daemon's /api/v1/info and the documentation all read. */
#ifndef LB_SPEC_H
#define LB_SPEC_H

#include <stddef.h>
#include <stdint.h>

#include "error.h"

typedef enum lb_mode {
	LB_MODE_MULTILAYER = 0,	/* the paper: lit-sphere base + cluster detail */
	LB_MODE_LITSPHERE,	/* T = S at L(n), Sloan et al. 2001 */
	LB_MODE_STYLEBLIT	/* Sykora et al. 2019, jittered-grid chunks */
} lb_mode;

typedef enum lb_sampling {
	LB_SAMPLING_NEAREST = 0,
	LB_SAMPLING_BILINEAR
} lb_sampling;

typedef enum lb_interp {
	LB_INTERP_SPLINE = 0,	/* C1 Catmull-Rom, clamped (zero-slope) ends */
	LB_INTERP_LINEAR
} lb_interp;

/* Output layers; a frame renders the set in lb_spec.layers. */
typedef enum lb_layer {
	LB_LAYER_FINAL = 0,
	LB_LAYER_BASE,
	LB_LAYER_DETAIL,
	LB_LAYER_CLUSTERS,
	LB_LAYER_LABELS,
	LB_LAYER_GUIDANCE,
	LB_NLAYERS
} lb_layer;

#define LB_LAYER_BIT(l) (1u << (l))

/* The conventions of the normal maps: the job's "guide" object. The first
 * value of each is the default and keeps maps that are view-space PNGs
 * packed as n * 0.5 + 0.5 as they were. */
typedef enum lb_space {
	LB_SPACE_VIEW = 0,	/* x right, y up, z towards the viewer */
	LB_SPACE_WORLD		/* n_view = R^T n, R of guide.camera */
} lb_space;

/* guide.position_space: what the position passes hold. The clustering
 * (kmeans_surface.c) treats them alike; the meaning says which points
 * are the same surface point from frame to frame. */
typedef enum lb_position_space {
	LB_POSITION_WORLD = 0,	/* world space: slides over a figure that moves */
	LB_POSITION_REST,	/* undeformed (rest) coordinates: fixed on the surface */
	LB_POSITION_UV		/* (u, v, 0): fixed on the surface, a flat box */
} lb_position_space;

typedef enum lb_encoding {
	LB_ENCODING_AUTO = 0,	/* float EXR channels signed, PNG packed */
	LB_ENCODING_PACKED,	/* n = 2v - 1 */
	LB_ENCODING_SIGNED	/* n = v */
} lb_encoding;

/* guide.alpha: how a map's colour relates to its alpha (io/map.c). */
typedef enum lb_alpha {
	LB_ALPHA_AUTO = 0,	/* told from the fringe (core/inspect.h) */
	LB_ALPHA_STRAIGHT,	/* the samples are the normal's */
	LB_ALPHA_PREMULTIPLIED	/* the samples are alpha times the normal's */
} lb_alpha;

typedef enum lb_projection {
	LB_PROJECTION_ORTHOGRAPHIC = 0,	/* the paper: L(n) from n.xy */
	LB_PROJECTION_PERSPECTIVE	/* L(n) in each pixel's view basis */
} lb_projection;

typedef struct lb_keyframe {
	int frame;
	double theta, phi;	/* degrees */
} lb_keyframe;

/* A local guidance edit, the paper's pseudo point light. */
typedef struct lb_local_op {
	double x, y;		/* centre, fractions of target width / height */
	double radius;		/* fraction of target width */
	double strength;
	double dir[3];		/* added direction, default (0, 0, 1) */
} lb_local_op;

/* The numbers of a local edit (edits.local[i]), one table for the job
 * parser, /api/v1/info and the form: per op, so not in lb_param_defs. */
typedef struct lb_local_def {
	const char *key;	/* "radius" */
	double min, max;
	int open_min;		/* 1: min itself is refused ((min, max]) */
	double def;		/* a new spot's value; NAN: none (x, y) */
	size_t offset;		/* offsetof(lb_local_op, field), a double */
	const char *help;
} lb_local_def;

/* Terminated by an entry with key == NULL. */
extern const lb_local_def lb_local_defs[];

#define LB_MAX_NORMALS 100000
#define LB_MAX_KEYFRAMES 1024
#define LB_MAX_LOCAL_OPS 64
#define LB_NAME_MAX 128
#define LB_EXR_LAYER_MAX 128

/* A validated job. Strings and arrays are heap-owned by the spec and freed
 * by lb_spec_free. `exemplar`, `normals` and `exemplar_normals` are what the
 * job document said:
 * file paths for the CLI (already resolved), asset ids for the daemon. */
typedef struct lb_spec {
	char name[LB_NAME_MAX];
	char *exemplar;
	char **normals;
	int n_normals;		/* 1 = rotation job, >1 = one map per frame */

	/* guide: how the maps encode their normals (lb_enum_defs); every
	 * choice of lb_enum_defs is an int holding its value's index */
	int space;		/* lb_space */
	int flip_y;		/* guide.y "down": DirectX-style maps */
	int flip_z;		/* guide.z "away": z points away from the viewer */
	int encoding;		/* lb_encoding */
	int map_alpha;		/* lb_alpha: guide.alpha */
	int projection;		/* lb_projection */
	double fov;		/* horizontal field of view, degrees (perspective) */
	double (*camera)[16];	/* camera-to-world matrices, row-major */
	int n_camera;		/* 0, 1 (every map) or n_normals (one per map) */
	char layer[LB_EXR_LAYER_MAX];	/* EXR layer prefix, "" = auto */
	char **position;	/* guide.position: like normals, or NULL */
	int n_position;
	int position_space;	/* lb_position_space: guide.position_space */

	/* exemplar_normals: the exemplar's own normal map (a path or asset
	 * id, like exemplar), NULL = the painted lit sphere; exemplar_guide:
	 * how that map encodes its normals, the guide's meanings and values
	 * (lb_enum_defs' exemplar_guide.*; no projection: orthographic) */
	char *exemplar_normals;
	int ex_space;		/* lb_space */
	int ex_flip_y;		/* exemplar_guide.y "down" */
	int ex_flip_z;		/* exemplar_guide.z "away" */
	int ex_encoding;	/* lb_encoding */
	int ex_map_alpha;	/* lb_alpha */
	char ex_layer[LB_EXR_LAYER_MAX];	/* EXR layer prefix, "" = auto */
	double (*ex_camera)[16];	/* camera-to-world, row-major */
	int n_ex_camera;	/* 0 or 1 */

	int mode;		/* lb_mode */
	int frames;
	double fps;
	/* shot: the job's frames are frames shot_first .. shot_first +
	 * frames - 1 of a shot of shot_frames (0: the job is the whole shot);
	 * the light sweep and the keyframes count shot frames */
	int shot_first;
	int shot_frames;

	/* lighting */
	double theta0, theta1, phi0, phi1;	/* degrees, used without keyframes */
	lb_keyframe *keyframes;			/* sorted by frame, unique */
	int n_keyframes;
	int interpolation;	/* lb_interp */

	/* params */
	double sigma;		/* base blur, fraction of exemplar width */
	int k;
	double wp;
	double alpha;
	double anchor_grid;	/* params.anchor_grid: lattice of the patch
				 * offsets, fraction of exemplar width */
	uint64_t seed;
	int sampling;		/* lb_sampling */
	double threshold;	/* styleblit acceptance, sum |dG| x 255 */
	int blend_radius;	/* styleblit voting radius */

	/* edits */
	lb_local_op *local;
	int n_local;
	int posterize;		/* K, 0 = off */
	double smooth;		/* sigma as a fraction of target width, 0 = off */

	/* output */
	unsigned layers;	/* LB_LAYER_BIT set (lb_enum_defs' "layers") */
	int bit_depth;		/* 8 or 16, for final/base/detail/guidance */
	int compression;	/* zlib level 0..9 of the PNG encoder */
} lb_spec;

/* Kinds of tunable numbers in the defaults table. */
typedef enum lb_ptype {
	LB_PT_INT,
	LB_PT_DOUBLE,
	LB_PT_SEED	/* integer 0..2^53, stored as uint64_t */
} lb_ptype;

/* One tunable number: its job-document path, its CLI flag, its type, its
 * default and accepted range, where it lives in lb_spec, a one-line
 * explanation, whether only the ends of the range are accepted, and
 * whether a plan prepares from it. */
typedef struct lb_param_def {
	const char *key;	/* "params.sigma" */
	const char *flag;	/* "sigma" (CLI --sigma), NULL if none */
	lb_ptype type;
	double def, min, max;
	size_t offset;		/* offsetof(lb_spec, field) */
	const char *help;
	int ends_only;		/* 1: min or max, nothing between
				 * (output.bit_depth: 8 or 16) */
	int prepared;		/* 1: lb_plan_new prepares from it, so a
				 * derived plan cannot change it
				 * (lb_plan_derive); 0: each frame reads it */
} lb_param_def;

/* The defaults table, terminated by an entry with key == NULL. */
extern const lb_param_def lb_param_defs[];

/* One named choice of the job (mode, guide.space, layers, ...): its
 * document path, its CLI flag, its values (the index is what lb_spec
 * holds, the first is the default), where it lives in lb_spec, whether it
 * is a set, whether a plan prepares from it, and a line of explanation.
 *
 * A choice holds one value: a JSON string, a CLI word, an int of lb_spec
 * (the index). A set holds any non-empty set of them: a JSON array, a CLI
 * comma list, an unsigned of lb_spec (bit i for value i); its default is
 * the first value alone. */
typedef struct lb_enum_def {
	const char *key;		/* "guide.space" */
	const char *flag;		/* "space" (CLI --space) */
	const char *const *names;	/* NULL-terminated, at most 32 */
	size_t offset;			/* offsetof(lb_spec, field): an int,
					 * or an unsigned for a set */
	int set;			/* 1: a set of values (layers) */
	int prepared;			/* as in lb_param_def */
	const char *help;
	int sparse;			/* 1: a document written back (--dump-job)
					 * holds it only when it is not the
					 * default, so that older jobs'
					 * documents stay as they were */
} lb_enum_def;

/* The table of choices, terminated by an entry with key == NULL. */
extern const lb_enum_def lb_enum_defs[];

/* By key ("guide.space") or CLI flag ("space"); NULL if none. */
const lb_enum_def *lb_enum_find(const char *key_or_flag);

/* The index of the value called `name` (NULL: none), or -1. */
int lb_enum_index(const lb_enum_def *def, const char *name);

/* A choice: store the value called `name` (NULL: not a name); -1 with an
 * LB_EINVAL error naming the key and the values ("guide.space: must be
 * one of view, world") otherwise. A set: store the set of `name` alone. */
int lb_enum_set(lb_spec *spec, const lb_enum_def *def, const char *name,
		lb_error *err);

/* A set: store the set of the `n` names (an entry NULL: not a name);
 * -1 with an LB_EINVAL error, naming the entry by its index, for an
 * empty list ("layers: must be a non-empty array of names, each one of
 * final, base, ..."), a value that is none of the names ("layers[1]:
 * must be one of final, base, ...") or one given twice ("layers[2]:
 * 'base' is listed twice"). A choice takes exactly one name. */
int lb_enum_set_names(lb_spec *spec, const lb_enum_def *def,
		      const char *const *names, size_t n, lb_error *err);

/* The field as the table stores it: a choice's index, a set's bits. */
unsigned lb_enum_value(const lb_spec *spec, const lb_enum_def *def);

/* The name of the value the spec holds (a choice; "?" if none). */
const char *lb_enum_get(const lb_spec *spec, const lb_enum_def *def);

/* The name of value i of the entry, "?" if there is none. */
const char *lb_enum_name(const lb_enum_def *def, int i);

/* "a, b, c": the values, for messages and help. */
void lb_enum_list(const lb_enum_def *def, char *buf, size_t size);

/* The member name of entry `d` inside the job-document object at
 * `prefix` ("" = top level), or NULL when it lives elsewhere. */
const char *lb_enum_leaf(const lb_enum_def *d, const char *prefix);

/* Look up a table entry by key ("params.k") or CLI flag ("k"); NULL if none. */
const lb_param_def *lb_param_find(const char *key_or_flag);

/* The member name of table entry `d` inside the job-document object at
 * `prefix` ("" = top level, "params", ...), or NULL when the entry lives
 * elsewhere or is an array element ("lighting.theta[0]", handled by its
 * owner). */
const char *lb_param_leaf(const lb_param_def *d, const char *prefix);

/* Store `v` into spec at def's field, checking type and range; on failure
 * returns -1 with an LB_EINVAL error naming the key and the accepted range
 * ("params.k: must be an integer in 1..4096"), or, for an ends_only entry
 * given a value inside its range, its two values ("output.bit_depth: must
 * be 8 or 16"). */
int lb_param_set(lb_spec *spec, const lb_param_def *def, double v,
		 lb_error *err);

/* Read the field as a double. */
double lb_param_get(const lb_spec *spec, const lb_param_def *def);

/* Default lighting (also in the table); the default layers are the
 * table's (the first value of "layers": final). */
#define LB_DEFAULT_PHI0 (-30.0)
#define LB_DEFAULT_PHI1 30.0
#define LB_DEFAULT_THETA0 0.0
#define LB_DEFAULT_THETA1 0.0

/* Fill `spec` with every default; no heap memory is owned afterwards. */
void lb_spec_init(lb_spec *spec);

/* Free owned strings and arrays and reset to defaults; NULL is a no-op. */
void lb_spec_free(lb_spec *spec);

/* Cross-field checks the per-field ranges cannot express (keyframe order,
 * frames vs the number of maps, a chunk inside its shot, layers the mode
 * cannot produce). Returns 0, or -1 with an LB_EINVAL error naming the
 * field. */
int lb_spec_check(const lb_spec *spec, lb_error *err);

/* The number of frames of the job's shot: shot.frames, or the job's own
 * frames when it is the whole shot (shot.frames 0). */
int lb_spec_shot_frames(const lb_spec *spec);

/* The names of the modes and layers (lb_enum_defs' "mode" and "layers"),
 * for the code that names a frame's files and the messages;
 * lb_layer_parse returns -1 for an unknown name. */
const char *lb_mode_name(lb_mode m);
const char *lb_layer_name(lb_layer l);
int lb_layer_parse(const char *s, lb_layer *out);

/* Layers each mode can produce, as an LB_LAYER_BIT set. */
unsigned lb_mode_layers(lb_mode m);

#endif
