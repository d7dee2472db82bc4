/* The job document: what a full document parses into, the defaults, one
 * test per class of error with the exact message a user sees, the
 * resolver, and the round trip through lb_job_to_json. */
#include "testutil.h"

#include "core/spec.h"
#include "io/job.h"

/* Documents are written with ' for " to stay readable. */
static char *
dq(const char *q)
{
	char *s = strdup(q);

	assert_non_null(s);
	for (char *p = s; *p != '\0'; p++)
		if (*p == '\'')
			*p = '"';
	return s;
}

static int
parse_with(const char *q, lb_spec *s, int require_inputs,
	   lb_job_resolve_fn fn, void *ctx, lb_error *err)
{
	char *text = dq(q);
	int r;

	lb_error_clear(err);
	r = lb_job_parse(text, strlen(text), s, require_inputs, fn, ctx, err);
	free(text);
	return r;
}

static int
parse(const char *q, lb_spec *s, lb_error *err)
{
	return parse_with(q, s, 1, NULL, NULL, err);
}

/* The spec of a failed parse owns nothing and holds the defaults. */
static void
assert_empty_spec(const lb_spec *s)
{
	assert_null(s->exemplar);
	assert_null(s->exemplar_normals);
	assert_null(s->ex_camera);
	assert_null(s->normals);
	assert_int_equal(s->n_normals, 0);
	assert_null(s->keyframes);
	assert_int_equal(s->n_keyframes, 0);
	assert_null(s->local);
	assert_int_equal(s->n_local, 0);
	assert_int_equal(s->k, 200);
}

static void
expect_error_req(const char *q, int require_inputs, const char *field,
		 const char *msg)
{
	lb_spec s;
	lb_error err;

	assert_int_equal(parse_with(q, &s, require_inputs, NULL, NULL, &err), -1);
	assert_string_equal(err.msg, msg);
	assert_string_equal(err.field, field);
	assert_int_equal(err.code, LB_EINVAL);
	assert_empty_spec(&s);
}

static void
expect_error(const char *q, const char *field, const char *msg)
{
	expect_error_req(q, 1, field, msg);
}

#define INPUTS "'exemplar': 's.png', 'normals': 'n.png'"

/* ---- what parses ---- */

static const char full_doc[] =
	"{ 'name': 'golem turn',"
	"  'exemplar': 'style.png',"
	"  'normals': ['n0.png', 'n1.png', 'n2.png'],"
	"  'flip_y': true,"
	"  'mode': 'multilayer',"
	"  'fps': 12.5,"
	"  'lighting': { 'keyframes': [ {'frame': 0, 'theta': -10, 'phi': -45},"
	"                               {'phi': 45.25, 'frame': 2, 'theta': 5.5} ],"
	"                'interpolation': 'linear' },"
	"  'params': { 'sigma': 0.05, 'k': 64, 'wp': 2.5, 'alpha': 1.0,"
	"              'seed': 9007199254740992, 'threshold': 30.5,"
	"              'blend_radius': 2, 'sampling': 'bilinear' },"
	"  'edits': { 'local': [ {'x': 0.25, 'y': 0.75, 'radius': 0.2,"
	"                         'strength': 2, 'dir': [1, 0, 0.5]},"
	"                        {'x': -1, 'y': 2, 'radius': 4, 'strength': -16} ],"
	"             'posterize': 8, 'smooth': 0.01 },"
	"  'layers': ['guidance', 'final', 'base', 'detail', 'clusters', 'labels'],"
	"  'output': { 'bit_depth': 16, 'compression': 6 } }";

static void
test_full_document(void **state)
{
	lb_spec s;
	lb_error err;

	(void)state;
	assert_int_equal(parse(full_doc, &s, &err), 0);
	assert_string_equal(s.name, "golem turn");
	assert_string_equal(s.exemplar, "style.png");
	assert_int_equal(s.n_normals, 3);
	assert_string_equal(s.normals[0], "n0.png");
	assert_string_equal(s.normals[2], "n2.png");
	assert_int_equal(s.flip_y, 1);
	assert_int_equal(s.mode, LB_MODE_MULTILAYER);
	assert_int_equal(s.frames, 3);		/* one frame per map */
	assert_true(s.fps == 12.5);

	assert_int_equal(s.n_keyframes, 2);
	assert_int_equal(s.keyframes[0].frame, 0);
	assert_true(s.keyframes[0].theta == -10);
	assert_true(s.keyframes[0].phi == -45);
	assert_int_equal(s.keyframes[1].frame, 2);
	assert_true(s.keyframes[1].theta == 5.5);
	assert_true(s.keyframes[1].phi == 45.25);
	assert_int_equal(s.interpolation, LB_INTERP_LINEAR);

	assert_true(s.sigma == 0.05);
	assert_int_equal(s.k, 64);
	assert_true(s.wp == 2.5);
	assert_true(s.alpha == 1.0);
	assert_true(s.seed == UINT64_C(9007199254740992));
	assert_true(s.threshold == 30.5);
	assert_int_equal(s.blend_radius, 2);
	assert_int_equal(s.sampling, LB_SAMPLING_BILINEAR);

	assert_int_equal(s.n_local, 2);
	assert_true(s.local[0].x == 0.25 && s.local[0].y == 0.75);
	assert_true(s.local[0].radius == 0.2 && s.local[0].strength == 2);
	assert_true(s.local[0].dir[0] == 1 && s.local[0].dir[1] == 0 &&
		    s.local[0].dir[2] == 0.5);
	assert_true(s.local[1].x == -1 && s.local[1].y == 2);
	assert_true(s.local[1].radius == 4 && s.local[1].strength == -16);
	assert_true(s.local[1].dir[0] == 0 && s.local[1].dir[1] == 0 &&
		    s.local[1].dir[2] == 1);	/* default direction */
	assert_int_equal(s.posterize, 8);
	assert_true(s.smooth == 0.01);

	assert_int_equal(s.layers, (1u << LB_NLAYERS) - 1);
	assert_int_equal(s.bit_depth, 16);
	assert_int_equal(s.compression, 6);
	lb_spec_free(&s);
	assert_empty_spec(&s);
}

static void
test_rotation_document(void **state)
{
	lb_spec s;
	lb_error err;

	(void)state;
	assert_int_equal(parse("{ " INPUTS ", 'frames': 48, 'mode': 'styleblit',"
			       "  'lighting': { 'theta': 10, 'phi': [-60, 60.5] },"
			       "  'layers': ['final', 'labels'],"
			       "  'params': { 'k': 200.0 } }", &s, &err), 0);
	assert_int_equal(s.frames, 48);
	assert_int_equal(s.n_normals, 1);
	assert_string_equal(s.normals[0], "n.png");
	assert_int_equal(s.mode, LB_MODE_STYLEBLIT);
	assert_true(s.theta0 == 10 && s.theta1 == 10);	/* one number: constant */
	assert_true(s.phi0 == -60 && s.phi1 == 60.5);
	assert_int_equal(s.n_keyframes, 0);
	assert_int_equal(s.k, 200);			/* integral real accepted */
	assert_int_equal(s.layers, LB_LAYER_BIT(LB_LAYER_FINAL) |
				   LB_LAYER_BIT(LB_LAYER_LABELS));
	lb_spec_free(&s);

	/* only phi given: theta keeps its default */
	assert_int_equal(parse("{ " INPUTS ", 'lighting': { 'phi': [0, 90] } }",
			       &s, &err), 0);
	assert_true(s.theta0 == 0 && s.theta1 == 0);
	assert_true(s.phi0 == 0 && s.phi1 == 90);
	lb_spec_free(&s);

	/* a one-map list is a rotation job, frames keeps its default */
	assert_int_equal(parse("{ 'exemplar': 's.png', 'normals': ['n.png'] }",
			       &s, &err), 0);
	assert_int_equal(s.n_normals, 1);
	assert_int_equal(s.frames, 32);
	lb_spec_free(&s);
}

static void
test_defaults(void **state)
{
	lb_spec s;
	lb_error err;

	(void)state;
	assert_int_equal(parse("{" INPUTS "}", &s, &err), 0);
	for (const lb_param_def *d = lb_param_defs; d->key != NULL; d++)
		assert_true(lb_param_get(&s, d) == d->def);
	tu_assert_issue_defaults(&s);
	assert_int_equal(s.mode, LB_MODE_MULTILAYER);
	assert_int_equal(s.sampling, LB_SAMPLING_NEAREST);
	assert_int_equal(s.interpolation, LB_INTERP_SPLINE);
	assert_int_equal(s.layers, LB_LAYER_BIT(LB_LAYER_FINAL));
	assert_string_equal(s.name, "");
	assert_int_equal(s.flip_y, 0);
	assert_int_equal(s.n_keyframes, 0);
	assert_int_equal(s.n_local, 0);
	assert_string_equal(s.exemplar, "s.png");
	lb_spec_free(&s);

	/* empty sub-objects change nothing */
	assert_int_equal(parse("{" INPUTS ", 'lighting': {}, 'params': {},"
			       " 'edits': {'local': []}, 'output': {}}", &s, &err), 0);
	assert_true(s.phi0 == -30 && s.k == 200 && s.n_local == 0);
	lb_spec_free(&s);
}

static void
test_inputs_optional(void **state)
{
	lb_spec s;
	lb_error err;

	(void)state;
	/* the CLI fills exemplar and normals from flags later */
	assert_int_equal(parse_with("{ 'params': { 'k': 12 } }", &s, 0, NULL,
				    NULL, &err), 0);
	assert_int_equal(s.k, 12);
	assert_null(s.exemplar);
	assert_int_equal(s.n_normals, 0);
	lb_spec_free(&s);
	assert_int_equal(parse_with("{}", &s, 0, NULL, NULL, &err), 0);
	lb_spec_free(&s);

	/* with normals given, the cross-field checks still run */
	expect_error_req("{ 'normals': ['a', 'b'], 'frames': 4 }", 0, "frames",
			 "frames: a sequence of 2 normal maps renders 2 frames, not 4");
}

/* ---- errors, one class each ---- */

static void
test_error_range(void **state)
{
	(void)state;
	expect_error("{" INPUTS ", 'params': {'k': 5000}}", "params.k",
		     "params.k: must be an integer in 1..4096");
	expect_error("{" INPUTS ", 'params': {'k': 0}}", "params.k",
		     "params.k: must be an integer in 1..4096");
	expect_error("{" INPUTS ", 'params': {'sigma': 1.5}}", "params.sigma",
		     "params.sigma: must be a number in 0..1");
	expect_error("{" INPUTS ", 'frames': 0}", "frames",
		     "frames: must be an integer in 1..100000");
	expect_error("{" INPUTS ", 'output': {'bit_depth': 12}}", "output.bit_depth",
		     "output.bit_depth: must be 8 or 16");
	expect_error("{" INPUTS ", 'output': {'compression': 10}}",
		     "output.compression",
		     "output.compression: must be an integer in 0..9");
	expect_error("{" INPUTS ", 'edits': {'posterize': 300}}", "edits.posterize",
		     "edits.posterize: must be an integer in 0..256");
	expect_error("{" INPUTS ", 'edits': {'posterize': 1}}", "edits.posterize",
		     "edits.posterize: must be 0 (off) or an integer in 2..256");
	/* 2^53 + 1 cannot be held exactly: refused, not rounded */
	expect_error("{" INPUTS ", 'params': {'seed': 9007199254740993}}",
		     "params.seed",
		     "params.seed: must be an integer in 0..9007199254740992");
	expect_error("{" INPUTS ", 'lighting': {'phi': [0, 400]}}",
		     "lighting.phi[1]",
		     "lighting.phi[1]: must be a number in -360..360");
	expect_error("{" INPUTS ", 'lighting': {'theta': -361}}", "lighting.theta",
		     "lighting.theta: must be a number in -360..360");
}

static void
test_error_type(void **state)
{
	static const char *const bad_k[] = {
		"'x'", "2.5", "true", "null", "[]", "{}", "200.5"
	};

	(void)state;
	for (size_t i = 0; i < sizeof bad_k / sizeof bad_k[0]; i++) {
		char doc[256];

		snprintf(doc, sizeof doc, "{" INPUTS ", 'params': {'k': %s}}",
			 bad_k[i]);
		expect_error(doc, "params.k", "params.k: must be an integer in 1..4096");
	}
	expect_error("{" INPUTS ", 'fps': '24'}", "fps",
		     "fps: must be a number in 0.1..240");
	expect_error("{" INPUTS ", 'flip_y': 1}", "flip_y",
		     "flip_y: must be true or false");
	expect_error("{" INPUTS ", 'params': 5}", "params",
		     "params: must be an object");
	expect_error("{" INPUTS ", 'lighting': []}", "lighting",
		     "lighting: must be an object");
	expect_error("{" INPUTS ", 'lighting': {'theta': [1, 2, 3]}}",
		     "lighting.theta",
		     "lighting.theta: must be [start, end] or a single number, degrees in -360..360");
	expect_error("{" INPUTS ", 'lighting': {'phi': ['a', 2]}}",
		     "lighting.phi[0]",
		     "lighting.phi[0]: must be a number in -360..360");
	expect_error("{ 'exemplar': 7, 'normals': 'n.png' }", "exemplar",
		     "exemplar: must be a non-empty string (a file path or asset id)");
	expect_error("{ 'exemplar': 's.png', 'normals': '' }", "normals",
		     "normals: must be a non-empty string (a file path or asset id)");
	expect_error("{ 'exemplar': 's.png', 'normals': ['a', 3] }", "normals[1]",
		     "normals[1]: must be a non-empty string (a file path or asset id)");
	expect_error("{ 'exemplar': 's.png', 'normals': [] }", "normals",
		     "normals: must be a string or an array of 1..100000 strings");
	expect_error("{" INPUTS ", 'name': 5}", "name",
		     "name: must be a string of at most 127 printable characters");
	expect_error("{" INPUTS ", 'name': 'a\\nb'}", "name",
		     "name: must be a string of at most 127 printable characters");
	expect_error("{" INPUTS ", 'params': {'sampling': 'cubic'}}",
		     "params.sampling",
		     "params.sampling: must be one of nearest, bilinear");
	expect_error("{" INPUTS ", 'lighting': {'interpolation': 1}}",
		     "lighting.interpolation",
		     "lighting.interpolation: must be one of spline, linear");
}

static void
test_error_name_length(void **state)
{
	char doc[512];
	char name[129];
	lb_spec s;
	lb_error err;

	(void)state;
	memset(name, 'a', 127);
	name[127] = '\0';
	snprintf(doc, sizeof doc, "{" INPUTS ", 'name': '%s'}", name);
	assert_int_equal(parse(doc, &s, &err), 0);
	assert_string_equal(s.name, name);
	lb_spec_free(&s);

	memset(name, 'a', 128);
	name[128] = '\0';
	snprintf(doc, sizeof doc, "{" INPUTS ", 'name': '%s'}", name);
	expect_error(doc, "name",
		     "name: must be a string of at most 127 printable characters");

	/* UTF-8 is printable */
	assert_int_equal(parse("{" INPUTS ", 'name': 'Gol\xc3\xa9m'}", &s, &err), 0);
	assert_string_equal(s.name, "Gol\xc3\xa9m");
	lb_spec_free(&s);
}

static void
test_error_unknown_field(void **state)
{
	(void)state;
	expect_error("{" INPUTS ", 'foo': 1}", "foo", "foo: unknown field");
	/* a dotted key is not a path */
	expect_error("{" INPUTS ", 'params.k': 3}", "params.k",
		     "params.k: unknown field");
	expect_error("{" INPUTS ", 'sigma': 0.1}", "sigma", "sigma: unknown field");
}

static void
test_error_unknown_nested(void **state)
{
	(void)state;
	expect_error("{" INPUTS ", 'params': {'k': 3, 'foo': 1}}", "params.foo",
		     "params.foo: unknown field");
	expect_error("{" INPUTS ", 'params': {'frames': 3}}", "params.frames",
		     "params.frames: unknown field");
	expect_error("{" INPUTS ", 'output': {'depth': 8}}", "output.depth",
		     "output.depth: unknown field");
	expect_error("{" INPUTS ", 'lighting': {'theta[0]': 8}}",
		     "lighting.theta[0]", "lighting.theta[0]: unknown field");
	expect_error("{" INPUTS ", 'edits': {'local': [{'x': 0, 'y': 0,"
		     " 'radius': 1, 'strength': 1, 'r': 2}]}}",
		     "edits.local[0].r", "edits.local[0].r: unknown field");
	expect_error("{" INPUTS ", 'lighting': {'keyframes': [{'frame': 0,"
		     " 'theta': 0, 'phi': 0, 'time': 1}]}}",
		     "lighting.keyframes[0].time",
		     "lighting.keyframes[0].time: unknown field");
}

static void
test_error_mode(void **state)
{
	(void)state;
	expect_error("{" INPUTS ", 'mode': 'paper'}", "mode",
		     "mode: must be one of multilayer, litsphere, styleblit");
	expect_error("{" INPUTS ", 'mode': ['multilayer']}", "mode",
		     "mode: must be one of multilayer, litsphere, styleblit");
}

static void
test_error_layers(void **state)
{
	(void)state;
	expect_error("{" INPUTS ", 'layers': ['final', 'frame']}", "layers[1]",
		     "layers[1]: must be one of final, base, detail, clusters, labels, guidance");
	expect_error("{" INPUTS ", 'layers': ['base', 'final', 'base']}", "layers[2]",
		     "layers[2]: 'base' is listed twice");
	expect_error("{" INPUTS ", 'layers': []}", "layers",
		     "layers: must be a non-empty array of names, each one of final, base, detail, clusters, labels, guidance");
	expect_error("{" INPUTS ", 'layers': 'final'}", "layers",
		     "layers: must be a non-empty array of names, each one of final, base, detail, clusters, labels, guidance");
	expect_error("{" INPUTS ", 'layers': ['final', 7]}", "layers[1]",
		     "layers[1]: must be one of final, base, detail, clusters, labels, guidance");
	/* a long list: its first bad entry, however long it is */
	expect_error("{" INPUTS ", 'layers': ['final', 'base', 'detail', 'clusters',"
		     " 'labels', 'guidance', 'final', 'base', 'base', 'base', 'base',"
		     " 'base', 'base', 'base', 'base', 'base', 'base', 'base', 'base',"
		     " 'base', 'base', 'base', 'base', 'base', 'base', 'base', 'base',"
		     " 'base', 'base', 'base', 'base', 'base', 'base', 'base', 'x']}",
		     "layers[6]", "layers[6]: 'final' is listed twice");
	/* the tables' choices live in their sections only */
	expect_error("{" INPUTS ", 'sampling': 'nearest'}", "sampling",
		     "sampling: unknown field");
	expect_error("{" INPUTS ", 'params': {'mode': 'multilayer'}}", "params.mode",
		     "params.mode: unknown field");
	expect_error("{" INPUTS ", 'output': {'layers': ['final']}}", "output.layers",
		     "output.layers: unknown field");
	/* a layer the mode cannot produce */
	expect_error("{" INPUTS ", 'mode': 'litsphere', 'layers': ['final', 'clusters']}",
		     "layers", "layers: 'clusters' is not produced in litsphere mode");
}

/* shot: a chunk of a shot, whose keyframes count the shot's frames */
static void
test_shot(void **state)
{
	lb_spec s;
	lb_error err;
	json_t *doc;

	(void)state;
	assert_int_equal(parse("{'exemplar': 's.png', 'normals': ['a.exr', 'b.exr'],"
			       " 'shot': {'first': 1, 'frames': 5},"
			       " 'lighting': {'keyframes': [{'frame': 0, 'theta': 0, 'phi': 0},"
			       " {'frame': 4, 'theta': 10, 'phi': 20}]}}", &s, &err), 0);
	assert_int_equal(s.frames, 2);
	assert_int_equal(s.shot_first, 1);
	assert_int_equal(s.shot_frames, 5);
	assert_int_equal(lb_spec_shot_frames(&s), 5);
	assert_int_equal(s.keyframes[1].frame, 4);
	doc = lb_job_to_json(&s);
	assert_non_null(doc);
	assert_int_equal(json_integer_value(json_object_get(
		json_object_get(doc, "shot"), "first")), 1);
	assert_int_equal(json_integer_value(json_object_get(
		json_object_get(doc, "shot"), "frames")), 5);
	json_decref(doc);
	lb_spec_free(&s);
	assert_int_equal(parse("{" INPUTS "}", &s, &err), 0);
	assert_int_equal(lb_spec_shot_frames(&s), s.frames);
	lb_spec_free(&s);

	expect_error("{'exemplar': 's.png', 'normals': ['a.exr', 'b.exr'],"
		     " 'shot': {'first': 4, 'frames': 5}}", "shot.first",
		     "shot.first: the job's 2 frames from shot frame 4 end after the shot's 5 frames (0..4)");
	expect_error("{" INPUTS ", 'frames': 3, 'shot': {'first': 2}}", "shot.frames",
		     "shot.frames: a chunk (shot.first 2) needs the number of frames of the whole shot");
	expect_error("{" INPUTS ", 'shot': {'start': 2}}", "shot.start",
		     "shot.start: unknown field");
	expect_error("{" INPUTS ", 'shot': 5}", "shot", "shot: must be an object");
	expect_error("{" INPUTS ", 'shot': {'frames': -1}}", "shot.frames",
		     "shot.frames: must be an integer in 0..100000");
	expect_error("{'exemplar': 's.png', 'normals': ['a.exr', 'b.exr'],"
		     " 'shot': {'first': 1, 'frames': 5}, 'lighting': {'keyframes': ["
		     "{'frame': 5, 'theta': 0, 'phi': 0}]}}",
		     "lighting.keyframes[0].frame",
		     "lighting.keyframes[0].frame: must be an integer in 0..4");
	/* a sequence's surface box is its frame 0's: a chunk has not got it */
	expect_error("{'exemplar': 's.png', 'normals': ['a.exr', 'b.exr'],"
		     " 'guide': {'position': ['a.exr', 'b.exr']},"
		     " 'shot': {'first': 1, 'frames': 5}}", "shot.first",
		     "shot.first: a sequence with guide.position measures its surface in the box of the shot's frame 0, which a chunk does not have: render the whole shot's job with litblit render --range instead");
}

static void
test_error_keyframes(void **state)
{
	(void)state;
	expect_error("{" INPUTS ", 'lighting': {'keyframes': ["
		     "{'frame': 0, 'theta': 0, 'phi': 0},"
		     "{'frame': 20, 'theta': 0, 'phi': 10},"
		     "{'frame': 10, 'theta': 0, 'phi': 20}]}}",
		     "lighting.keyframes",
		     "lighting.keyframes[2].frame: keyframes must be in increasing frame order");
	expect_error("{" INPUTS ", 'lighting': {'theta': [0, 0], 'keyframes': ["
		     "{'frame': 0, 'theta': 0, 'phi': 0}]}}",
		     "lighting", "lighting: give either theta/phi or keyframes");
	expect_error("{" INPUTS ", 'lighting': {'keyframes': [{'frame': 0, 'phi': 0},"
		     "{'frame': 1, 'theta': 0, 'phi': 0}, {'frame': 2, 'phi': 1}]}}",
		     "lighting.keyframes[0].theta",
		     "lighting.keyframes[0].theta: required field is missing");
	expect_error("{" INPUTS ", 'lighting': {'keyframes': [{'frame': 0, 'theta': 0,"
		     " 'phi': 0}, {'frame': 1, 'theta': 0, 'phi': 'left'}]}}",
		     "lighting.keyframes[1].phi",
		     "lighting.keyframes[1].phi: must be a number in -360..360");
	/* the document fixes frames: keyframes must lie inside */
	expect_error("{" INPUTS ", 'frames': 10, 'lighting': {'keyframes': ["
		     "{'frame': 10, 'theta': 0, 'phi': 0}]}}",
		     "lighting.keyframes[0].frame",
		     "lighting.keyframes[0].frame: must be an integer in 0..9");
	expect_error("{" INPUTS ", 'frames': 10, 'lighting': {'keyframes': ["
		     "{'frame': 1.5, 'theta': 0, 'phi': 0}]}}",
		     "lighting.keyframes[0].frame",
		     "lighting.keyframes[0].frame: must be an integer in 0..9");
	/* default frames: lb_spec_check has the last word */
	expect_error("{" INPUTS ", 'lighting': {'keyframes': ["
		     "{'frame': 32, 'theta': 0, 'phi': 0}]}}",
		     "lighting.keyframes",
		     "lighting.keyframes[0].frame: must be an integer in 0..31");
	expect_error("{" INPUTS ", 'lighting': {'keyframes': []}}",
		     "lighting.keyframes",
		     "lighting.keyframes: must be an array of 1..1024 objects {frame, theta, phi}");
	expect_error("{" INPUTS ", 'lighting': {'keyframes': [5]}}",
		     "lighting.keyframes[0]",
		     "lighting.keyframes[0]: must be an object {frame, theta, phi}");
}

static void
test_error_local(void **state)
{
	(void)state;
	expect_error("{" INPUTS ", 'edits': {'local': [{'x': 0.5, 'y': 0.5,"
		     " 'radius': 0, 'strength': 1}]}}", "edits.local[0].radius",
		     "edits.local[0].radius: must be a number in (0, 4]");
	expect_error("{" INPUTS ", 'edits': {'local': [{'x': 0.5, 'y': 0.5,"
		     " 'radius': 4.5, 'strength': 1}]}}", "edits.local[0].radius",
		     "edits.local[0].radius: must be a number in (0, 4]");
	expect_error("{" INPUTS ", 'edits': {'local': [{'x': 0.5, 'y': 0.5,"
		     " 'radius': 'big', 'strength': 1}]}}", "edits.local[0].radius",
		     "edits.local[0].radius: must be a number in (0, 4]");
	expect_error("{" INPUTS ", 'edits': {'local': [{'x': 0.5, 'y': 0.5,"
		     " 'radius': 1, 'strength': 1}, {'x': 2.5, 'y': 0,"
		     " 'radius': 1, 'strength': 1}]}}", "edits.local[1].x",
		     "edits.local[1].x: must be a number in -1..2");
	expect_error("{" INPUTS ", 'edits': {'local': [{'x': 0.5, 'y': 0.5,"
		     " 'radius': 1, 'strength': -17}]}}", "edits.local[0].strength",
		     "edits.local[0].strength: must be a number in -16..16");
	expect_error("{" INPUTS ", 'edits': {'local': [{'x': 0.5,"
		     " 'radius': 1, 'strength': 1}]}}", "edits.local[0].y",
		     "edits.local[0].y: required field is missing");
	expect_error("{" INPUTS ", 'edits': {'local': [{'x': 0.5, 'y': 0.5,"
		     " 'radius': 1, 'strength': 1, 'dir': [0, 0, 0]}]}}",
		     "edits.local[0].dir",
		     "edits.local[0].dir: must be [dx, dy, dz], three numbers, not all zero");
	expect_error("{" INPUTS ", 'edits': {'local': [{'x': 0.5, 'y': 0.5,"
		     " 'radius': 1, 'strength': 1, 'dir': [0, 1]}]}}",
		     "edits.local[0].dir",
		     "edits.local[0].dir: must be [dx, dy, dz], three numbers, not all zero");
	expect_error("{" INPUTS ", 'edits': {'local': {'x': 0}}}", "edits.local",
		     "edits.local: must be an array of at most 64 objects {x, y, radius, strength, dir}");
}

static void
test_error_too_many_local(void **state)
{
	size_t cap = 65 * 64 + 256, used;
	char *doc = malloc(cap);

	(void)state;
	assert_non_null(doc);
	used = (size_t)snprintf(doc, cap, "{" INPUTS ", 'edits': {'local': [");
	for (int i = 0; i < 65; i++)
		used += (size_t)snprintf(doc + used, cap - used,
					 "%s{'x': 0, 'y': 0, 'radius': 1, 'strength': 1}",
					 i ? "," : "");
	snprintf(doc + used, cap - used, "]}}");
	expect_error(doc, "edits.local",
		     "edits.local: must be an array of at most 64 objects {x, y, radius, strength, dir}");
	free(doc);
}

static void
test_error_malformed(void **state)
{
	(void)state;
	expect_error("{\n  'exemplar': 'a',\n  'k' 5\n}", "",
		     "job document is not valid JSON: line 3, column 7: ':' expected near '5'");
	expect_error("{'exemplar': 'a',\n'exemplar': 'b'}", "",
		     "job document is not valid JSON: line 2, column 10: duplicate object key near '\"exemplar\"'");
}

static void
test_error_not_object(void **state)
{
	(void)state;
	expect_error("['exemplar', 'normals']", "", "job document must be a JSON object");
	expect_error("5", "", "job document must be a JSON object");
	expect_error("'job'", "", "job document must be a JSON object");
	expect_error("", "", "job document is empty");
	expect_error(" \n\t ", "", "job document is empty");
}

static void
test_error_oversized(void **state)
{
	size_t n = LB_JOB_MAX_BYTES + 1;
	char *big = malloc(n);
	lb_spec s;
	lb_error err;

	(void)state;
	assert_non_null(big);
	memset(big, ' ', n);
	big[0] = '{';
	big[n - 1] = '}';
	assert_int_equal(lb_job_parse(big, n, &s, 1, NULL, NULL, &err), -1);
	assert_int_equal(err.code, LB_ELIMIT);
	assert_string_equal(err.msg, "job document is larger than 1048576 bytes");
	assert_empty_spec(&s);
	free(big);
}

static void
test_error_missing_inputs(void **state)
{
	(void)state;
	expect_error("{ 'normals': 'n.png' }", "exemplar",
		     "exemplar: required field is missing");
	expect_error("{ 'exemplar': 's.png' }", "normals",
		     "normals: required field is missing");
}

static void
test_error_sequence_frames(void **state)
{
	(void)state;
	expect_error("{ 'exemplar': 's.png', 'normals': ['a', 'b', 'c'], 'frames': 5 }",
		     "frames", "frames: a sequence of 3 normal maps renders 3 frames, not 5");
}

/* ---- the resolver ---- */

typedef struct calls {
	int n;
	char field[8][32];
	char ref[8][32];
	const char *fail_on;	/* field to refuse, NULL = none */
} calls;

static int
record_resolver(void *ctx, const char *field, const char *ref, char **out,
		lb_error *err)
{
	calls *c = ctx;
	char buf[64];

	assert_true(c->n < 8);
	snprintf(c->field[c->n], sizeof c->field[0], "%s", field);
	snprintf(c->ref[c->n], sizeof c->ref[0], "%s", ref);
	c->n++;
	if (c->fail_on != NULL && strcmp(field, c->fail_on) == 0)
		return lb_error_set(err, LB_EINVAL, field,
				    "%s: no asset with id '%s'", field, ref);
	snprintf(buf, sizeof buf, "/jobs/%s", ref);
	*out = strdup(buf);
	return *out ? 0 : -1;
}

static void
test_resolver(void **state)
{
	calls c = { 0 };
	lb_spec s;
	lb_error err;

	(void)state;
	assert_int_equal(parse_with("{ 'normals': ['a.png', 'b.png'],"
				    "  'exemplar': 'ex.png' }", &s, 1,
				    record_resolver, &c, &err), 0);
	assert_int_equal(c.n, 3);
	assert_string_equal(c.field[0], "exemplar");
	assert_string_equal(c.ref[0], "ex.png");
	assert_string_equal(c.field[1], "normals[0]");
	assert_string_equal(c.ref[1], "a.png");
	assert_string_equal(c.field[2], "normals[1]");
	assert_string_equal(c.ref[2], "b.png");
	assert_string_equal(s.exemplar, "/jobs/ex.png");
	assert_string_equal(s.normals[0], "/jobs/a.png");
	assert_string_equal(s.normals[1], "/jobs/b.png");
	assert_int_equal(s.frames, 2);
	lb_spec_free(&s);

	/* a single map is the field "normals" */
	memset(&c, 0, sizeof c);
	assert_int_equal(parse_with("{" INPUTS "}", &s, 1, record_resolver, &c,
				    &err), 0);
	assert_int_equal(c.n, 2);
	assert_string_equal(c.field[1], "normals");
	assert_string_equal(s.normals[0], "/jobs/n.png");
	lb_spec_free(&s);

	/* its error reaches the caller unchanged, and nothing leaks */
	memset(&c, 0, sizeof c);
	c.fail_on = "normals[2]";
	assert_int_equal(parse_with("{ 'exemplar': 'ex', 'normals': ['a', 'b', 'zz'] }",
				    &s, 1, record_resolver, &c, &err), -1);
	assert_int_equal(c.n, 4);
	assert_int_equal(err.code, LB_EINVAL);
	assert_string_equal(err.field, "normals[2]");
	assert_string_equal(err.msg, "normals[2]: no asset with id 'zz'");
	assert_empty_spec(&s);

	memset(&c, 0, sizeof c);
	c.fail_on = "exemplar";
	assert_int_equal(parse_with("{" INPUTS "}", &s, 1, record_resolver, &c,
				    &err), -1);
	assert_int_equal(c.n, 1);
	assert_string_equal(err.msg, "exemplar: no asset with id 's.png'");
	assert_empty_spec(&s);
}

/* ---- round trip ---- */

static void
assert_spec_equal(const lb_spec *a, const lb_spec *b)
{
	assert_string_equal(a->name, b->name);
	if (a->exemplar == NULL || b->exemplar == NULL)
		assert_ptr_equal(a->exemplar, b->exemplar);
	else
		assert_string_equal(a->exemplar, b->exemplar);
	if (a->exemplar_normals == NULL || b->exemplar_normals == NULL)
		assert_ptr_equal(a->exemplar_normals, b->exemplar_normals);
	else
		assert_string_equal(a->exemplar_normals, b->exemplar_normals);
	assert_int_equal(a->ex_space, b->ex_space);
	assert_int_equal(a->ex_flip_y, b->ex_flip_y);
	assert_int_equal(a->ex_flip_z, b->ex_flip_z);
	assert_int_equal(a->ex_encoding, b->ex_encoding);
	assert_int_equal(a->ex_map_alpha, b->ex_map_alpha);
	assert_string_equal(a->ex_layer, b->ex_layer);
	assert_int_equal(a->n_ex_camera, b->n_ex_camera);
	for (int i = 0; i < a->n_ex_camera; i++)
		assert_memory_equal(a->ex_camera[i], b->ex_camera[i],
				    sizeof a->ex_camera[i]);
	assert_int_equal(a->n_normals, b->n_normals);
	for (int i = 0; i < a->n_normals; i++)
		assert_string_equal(a->normals[i], b->normals[i]);
	assert_int_equal(a->flip_y, b->flip_y);
	assert_int_equal(a->flip_z, b->flip_z);
	assert_int_equal(a->space, b->space);
	assert_int_equal(a->encoding, b->encoding);
	assert_int_equal(a->projection, b->projection);
	assert_string_equal(a->layer, b->layer);
	assert_int_equal(a->n_camera, b->n_camera);
	for (int i = 0; i < a->n_camera; i++)
		assert_memory_equal(a->camera[i], b->camera[i], sizeof a->camera[i]);
	assert_int_equal(a->n_position, b->n_position);
	for (int i = 0; i < a->n_position; i++)
		assert_string_equal(a->position[i], b->position[i]);
	assert_int_equal(a->mode, b->mode);
	for (const lb_param_def *d = lb_param_defs; d->key != NULL; d++) {
		if (lb_param_get(a, d) != lb_param_get(b, d))
			fail_msg("%s: %.17g != %.17g", d->key, lb_param_get(a, d),
				 lb_param_get(b, d));
	}
	assert_true(a->seed == b->seed);
	assert_int_equal(a->n_keyframes, b->n_keyframes);
	for (int i = 0; i < a->n_keyframes; i++) {
		assert_int_equal(a->keyframes[i].frame, b->keyframes[i].frame);
		assert_true(a->keyframes[i].theta == b->keyframes[i].theta);
		assert_true(a->keyframes[i].phi == b->keyframes[i].phi);
	}
	assert_int_equal(a->interpolation, b->interpolation);
	assert_int_equal(a->sampling, b->sampling);
	assert_int_equal(a->n_local, b->n_local);
	for (int i = 0; i < a->n_local; i++) {
		const lb_local_op *p = &a->local[i], *q = &b->local[i];

		assert_true(p->x == q->x && p->y == q->y);
		assert_true(p->radius == q->radius && p->strength == q->strength);
		assert_true(p->dir[0] == q->dir[0] && p->dir[1] == q->dir[1] &&
			    p->dir[2] == q->dir[2]);
	}
	assert_int_equal(a->layers, b->layers);
}

/* to_json -> text -> parse, compared field by field. */
static void
round_trip(const lb_spec *in, int require_inputs)
{
	json_t *doc = lb_job_to_json(in);
	char *text;
	lb_spec out;
	lb_error err;

	assert_non_null(doc);
	text = json_dumps(doc, JSON_INDENT(2));
	assert_non_null(text);
	json_decref(doc);
	if (lb_job_parse(text, strlen(text), &out, require_inputs, NULL, NULL,
			 &err) != 0)
		fail_msg("%s\nin:\n%s", err.msg, text);
	assert_spec_equal(in, &out);
	lb_spec_free(&out);
	free(text);
}

static void
test_round_trip_full(void **state)
{
	lb_spec s;
	lb_error err;

	(void)state;
	assert_int_equal(parse(full_doc, &s, &err), 0);
	round_trip(&s, 1);
	lb_spec_free(&s);

	/* theta/phi pairs, one map, awkward doubles, spare mode */
	assert_int_equal(parse("{ 'name': 'x', " INPUTS ", 'mode': 'litsphere',"
			       " 'frames': 7, 'fps': 29.97,"
			       " 'lighting': {'theta': [0.1, -0.3], 'phi': [1e-9, 359.999]},"
			       " 'params': {'sigma': 0.333333333333333314829616256247,"
			       "            'seed': 0, 'wp': 0, 'alpha': 64},"
			       " 'edits': {'smooth': 1, 'posterize': 256,"
			       "           'local': [{'x': 0.1, 'y': 0.2, 'radius': 1e-3,"
			       "                      'strength': 0.7, 'dir': [-0.1, 2, 3e5]}]},"
			       " 'layers': ['guidance', 'final'],"
			       " 'output': {'bit_depth': 8, 'compression': 0} }",
			       &s, &err), 0);
	assert_true(s.phi0 == 1e-9);
	round_trip(&s, 1);
	lb_spec_free(&s);
}

/* The guide object: every key, its errors, and the round trip. */
static void
test_guide(void **state)
{
	lb_spec s;
	lb_error err;

	(void)state;
	assert_int_equal(parse("{ 'exemplar': 's.png', 'normals': ['a.exr', 'b.exr'],"
			       "  'guide': { 'space': 'world', 'y': 'down', 'z': 'away',"
			       "    'encoding': 'signed', 'projection': 'perspective',"
			       "    'fov': 39.6, 'layer': 'ViewLayer.Normal',"
			       "    'camera': [ [[1,0,0,0],[0,1,0,0],[0,0,1,5],[0,0,0,1]],"
			       "                [[0,-1,0,0],[1,0,0,0],[0,0,1,5],[0,0,0,1]] ],"
			       "    'position': ['pa.exr', 'pb.exr'] } }", &s, &err), 0);
	assert_int_equal(s.space, LB_SPACE_WORLD);
	assert_int_equal(s.flip_y, 1);
	assert_int_equal(s.flip_z, 1);
	assert_int_equal(s.encoding, LB_ENCODING_SIGNED);
	assert_int_equal(s.projection, LB_PROJECTION_PERSPECTIVE);
	assert_true(s.fov == 39.6);
	assert_string_equal(s.layer, "ViewLayer.Normal");
	assert_int_equal(s.n_camera, 2);
	assert_true(s.camera[0][11] == 5 && s.camera[1][1] == -1);
	assert_int_equal(s.n_position, 2);
	assert_string_equal(s.position[1], "pb.exr");
	round_trip(&s, 1);
	lb_spec_free(&s);
	/* one camera for every map, written as one matrix */
	assert_int_equal(parse("{" INPUTS ", 'guide': {'space': 'world', 'camera':"
			       " [[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]}}", &s, &err), 0);
	assert_int_equal(s.n_camera, 1);
	round_trip(&s, 1);
	lb_spec_free(&s);
	/* flip_y stays accepted and means guide.y down */
	assert_int_equal(parse("{" INPUTS ", 'flip_y': true, 'guide': {'y': 'down'}}",
			       &s, &err), 0);
	assert_int_equal(s.flip_y, 1);
	lb_spec_free(&s);

	expect_error("{" INPUTS ", 'flip_y': true, 'guide': {'y': 'up'}}", "guide.y",
		     "guide.y: \"up\" disagrees with flip_y: true (give one of them)");
	expect_error("{" INPUTS ", 'guide': {'space': 'camera'}}", "guide.space",
		     "guide.space: must be one of view, world");
	expect_error("{" INPUTS ", 'guide': {'y': 1}}", "guide.y",
		     "guide.y: must be one of up, down");
	expect_error("{" INPUTS ", 'guide': {'axes': 'xyz'}}", "guide.axes",
		     "guide.axes: unknown field");
	expect_error("{" INPUTS ", 'guide': {'space': 'world'}}", "guide.camera",
		     "guide.camera: world-space normals need the camera's 4x4 camera-to-world matrix");
	expect_error("{" INPUTS ", 'guide': {'projection': 'perspective'}}", "guide.fov",
		     "guide.fov: perspective needs the horizontal field of view: degrees above 0, at most 179");
	expect_error("{" INPUTS ", 'guide': {'camera': [[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]}}",
		     "guide.camera",
		     "guide.camera: given with guide.space view, where it is not used (set guide.space to world, or leave the camera out)");
	expect_error("{" INPUTS ", 'guide': {'fov': 40}}", "guide.fov",
		     "guide.fov: given with guide.projection orthographic, where it is not used (set guide.projection to perspective, or leave the field of view out)");
	expect_error("{" INPUTS ", 'guide': {'fov': 180}}", "guide.fov",
		     "guide.fov: must be a number in 0..179");
	expect_error("{" INPUTS ", 'guide': {'camera': [[1,0,0],[0,1,0],[0,0,1]]}}",
		     "guide.camera",
		     "guide.camera: must be a 4x4 camera-to-world matrix as 4 rows of 4 numbers");
	expect_error("{" INPUTS ", 'guide': {'camera': [[[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]],"
		     " [[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,'x']]]}}",
		     "guide.camera[1]",
		     "guide.camera[1]: must be a 4x4 camera-to-world matrix as 4 rows of 4 numbers");
	expect_error("{ 'exemplar': 's.png', 'normals': ['a', 'b', 'c'], 'guide': {"
		     " 'space': 'world', 'camera': [[[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]],"
		     " [[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]]}}", "guide.camera",
		     "guide.camera: 2 matrices for 3 normal maps (give one, or one per map)");
	expect_error("{ 'exemplar': 's.png', 'normals': ['a', 'b'], 'guide': {"
		     " 'position': 'p.exr'}}", "guide.position",
		     "guide.position: 1 position passes for 2 normal maps (one per map)");
	expect_error("{" INPUTS ", 'guide': {'layer': 5}}", "guide.layer",
		     "guide.layer: must be an EXR layer name of at most 127 printable characters");
	expect_error("{" INPUTS ", 'guide': []}", "guide", "guide: must be an object");
}

/* exemplar_normals and exemplar_guide: every key, the errors, the round
 * trip, and the dump that leaves them out when there is no such map. */
static void
test_exemplar_guide(void **state)
{
	calls c = { 0 };
	lb_spec s;
	lb_error err;
	json_t *doc, *o;

	(void)state;
	assert_int_equal(parse("{" INPUTS ", 'exemplar_normals': 'paint_n.exr',"
			       "  'exemplar_guide': { 'space': 'world', 'y': 'down',"
			       "    'z': 'away', 'encoding': 'signed', 'alpha': 'premultiplied',"
			       "    'layer': 'ViewLayer.Normal',"
			       "    'camera': [[0,-1,0,0],[1,0,0,0],[0,0,1,5],[0,0,0,1]] } }",
			       &s, &err), 0);
	assert_string_equal(s.exemplar_normals, "paint_n.exr");
	assert_int_equal(s.ex_space, LB_SPACE_WORLD);
	assert_int_equal(s.ex_flip_y, 1);
	assert_int_equal(s.ex_flip_z, 1);
	assert_int_equal(s.ex_encoding, LB_ENCODING_SIGNED);
	assert_int_equal(s.ex_map_alpha, LB_ALPHA_PREMULTIPLIED);
	assert_string_equal(s.ex_layer, "ViewLayer.Normal");
	assert_int_equal(s.n_ex_camera, 1);
	assert_true(s.ex_camera[0][1] == -1 && s.ex_camera[0][11] == 5);
	/* the frames' guide is untouched */
	assert_int_equal(s.space, LB_SPACE_VIEW);
	assert_int_equal(s.flip_y, 0);
	assert_int_equal(s.encoding, LB_ENCODING_AUTO);
	assert_string_equal(s.layer, "");
	assert_int_equal(s.n_camera, 0);
	round_trip(&s, 1);
	doc = lb_job_to_json(&s);
	o = json_object_get(doc, "exemplar_guide");
	assert_non_null(o);
	assert_string_equal(json_string_value(json_object_get(o, "space")), "world");
	assert_string_equal(json_string_value(json_object_get(o, "alpha")),
			    "premultiplied");
	assert_null(json_object_get(o, "projection"));
	assert_int_equal(json_array_size(json_object_get(o, "camera")), 4);
	json_decref(doc);
	lb_spec_free(&s);

	/* exemplar_normals alone: the guide's defaults, written out */
	assert_int_equal(parse("{" INPUTS ", 'exemplar_normals': 'en.png'}", &s,
			       &err), 0);
	round_trip(&s, 1);
	doc = lb_job_to_json(&s);
	assert_string_equal(json_string_value(json_object_get(doc,
			    "exemplar_normals")), "en.png");
	o = json_object_get(doc, "exemplar_guide");
	assert_string_equal(json_string_value(json_object_get(o, "y")), "up");
	assert_string_equal(json_string_value(json_object_get(o, "layer")), "");
	assert_null(json_object_get(o, "camera"));
	json_decref(doc);
	lb_spec_free(&s);

	/* without it, neither key is written: every other job's dump stays */
	assert_int_equal(parse("{" INPUTS "}", &s, &err), 0);
	doc = lb_job_to_json(&s);
	assert_null(json_object_get(doc, "exemplar_normals"));
	assert_null(json_object_get(doc, "exemplar_guide"));
	json_decref(doc);
	lb_spec_free(&s);

	/* the resolver sees it as the field exemplar_normals */
	assert_int_equal(parse_with("{" INPUTS ", 'exemplar_normals': 'en.png'}",
				    &s, 1, record_resolver, &c, &err), 0);
	assert_int_equal(c.n, 3);
	assert_string_equal(c.field[1], "exemplar_normals");
	assert_string_equal(s.exemplar_normals, "/jobs/en.png");
	lb_spec_free(&s);
	memset(&c, 0, sizeof c);
	c.fail_on = "exemplar_normals";
	assert_int_equal(parse_with("{" INPUTS ", 'exemplar_normals': 'zz'}", &s, 1,
				    record_resolver, &c, &err), -1);
	assert_string_equal(err.msg, "exemplar_normals: no asset with id 'zz'");
	assert_empty_spec(&s);

	expect_error("{" INPUTS ", 'exemplar_guide': {'y': 'down'}}", "exemplar_guide",
		     "exemplar_guide: only with exemplar_normals (the exemplar's own normal map, which it describes)");
	expect_error("{" INPUTS ", 'exemplar_guide': {}}", "exemplar_guide",
		     "exemplar_guide: only with exemplar_normals (the exemplar's own normal map, which it describes)");
	expect_error_req("{ 'exemplar_guide': {'space': 'view'} }", 0, "exemplar_guide",
			 "exemplar_guide: only with exemplar_normals (the exemplar's own normal map, which it describes)");
	expect_error("{" INPUTS ", 'exemplar_normals': '', 'exemplar_guide': {}}",
		     "exemplar_normals",
		     "exemplar_normals: must be a non-empty string (a file path or asset id)");
	expect_error("{" INPUTS ", 'exemplar_normals': ['a.png']}", "exemplar_normals",
		     "exemplar_normals: must be a non-empty string (a file path or asset id)");
	expect_error("{" INPUTS ", 'exemplar_normals': 'e', 'exemplar_guide': 'view'}",
		     "exemplar_guide", "exemplar_guide: must be an object");
	expect_error("{" INPUTS ", 'exemplar_normals': 'e', 'exemplar_guide': {'space': 'camera'}}",
		     "exemplar_guide.space", "exemplar_guide.space: must be one of view, world");
	expect_error("{" INPUTS ", 'exemplar_normals': 'e', 'exemplar_guide': {'y': 1}}",
		     "exemplar_guide.y", "exemplar_guide.y: must be one of up, down");
	expect_error("{" INPUTS ", 'exemplar_normals': 'e', 'exemplar_guide': {'z': 'up'}}",
		     "exemplar_guide.z", "exemplar_guide.z: must be one of toward, away");
	expect_error("{" INPUTS ", 'exemplar_normals': 'e', 'exemplar_guide': {'encoding': 'raw'}}",
		     "exemplar_guide.encoding",
		     "exemplar_guide.encoding: must be one of auto, packed, signed");
	expect_error("{" INPUTS ", 'exemplar_normals': 'e', 'exemplar_guide': {'alpha': 'x'}}",
		     "exemplar_guide.alpha",
		     "exemplar_guide.alpha: must be one of auto, straight, premultiplied");
	/* the guide's other keys are not the exemplar's */
	expect_error("{" INPUTS ", 'exemplar_normals': 'e', 'exemplar_guide': {'projection': 'perspective'}}",
		     "exemplar_guide.projection", "exemplar_guide.projection: unknown field");
	expect_error("{" INPUTS ", 'exemplar_normals': 'e', 'exemplar_guide': {'fov': 40}}",
		     "exemplar_guide.fov", "exemplar_guide.fov: unknown field");
	expect_error("{" INPUTS ", 'exemplar_normals': 'e', 'exemplar_guide': {'position': 'p.exr'}}",
		     "exemplar_guide.position", "exemplar_guide.position: unknown field");
	expect_error("{" INPUTS ", 'exemplar_normals': 'e', 'exemplar_guide': {'space': 'world'}}",
		     "exemplar_guide.camera",
		     "exemplar_guide.camera: a world-space exemplar normal map needs its camera's 4x4 camera-to-world matrix");
	expect_error("{" INPUTS ", 'exemplar_normals': 'e', 'exemplar_guide': {"
		     " 'camera': [[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]}}",
		     "exemplar_guide.camera",
		     "exemplar_guide.camera: given with exemplar_guide.space view, where it is not used (set exemplar_guide.space to world, or leave the camera out)");
	/* one picture, one matrix */
	expect_error("{" INPUTS ", 'exemplar_normals': 'e', 'exemplar_guide': {'space': 'world',"
		     " 'camera': [[[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]]}}",
		     "exemplar_guide.camera",
		     "exemplar_guide.camera: must be a 4x4 camera-to-world matrix as 4 rows of 4 numbers");
	expect_error("{" INPUTS ", 'exemplar_normals': 'e', 'exemplar_guide': {'layer': 5}}",
		     "exemplar_guide.layer",
		     "exemplar_guide.layer: must be an EXR layer name of at most 127 printable characters");
	/* and the top level has no exemplar_guide.* (or guide.*) keys of
	 * its own: they were once taken and ignored */
	expect_error("{" INPUTS ", 'exemplar_normals': 'e', 'exemplar_guide.y': 'down'}",
		     "exemplar_guide.y", "exemplar_guide.y: unknown field");
	expect_error("{" INPUTS ", 'guide.y': 'down'}", "guide.y",
		     "guide.y: unknown field");
}

static void
test_round_trip_defaults(void **state)
{
	lb_spec s;
	lb_error err;
	json_t *doc, *o;

	(void)state;
	lb_spec_init(&s);
	round_trip(&s, 0);

	/* every default is written out, as the table has it */
	doc = lb_job_to_json(&s);
	assert_non_null(doc);
	for (const lb_param_def *d = lb_param_defs; d->key != NULL; d++) {
		char parent[32];
		const char *dot = strchr(d->key, '.');
		const json_t *v;

		if (strchr(d->key, '[') != NULL)
			continue;
		if (dot == NULL) {
			v = json_object_get(doc, d->key);
		} else {
			snprintf(parent, sizeof parent, "%.*s",
				 (int)(dot - d->key), d->key);
			o = json_object_get(doc, parent);
			assert_non_null(o);
			v = json_object_get(o, dot + 1);
		}
		if (v == NULL)
			fail_msg("%s not written", d->key);
		assert_true(json_number_value(v) == d->def);
		assert_int_equal(json_is_integer(v), d->type != LB_PT_DOUBLE);
	}
	assert_string_equal(json_string_value(json_object_get(doc, "mode")),
			    "multilayer");
	assert_null(json_object_get(doc, "flip_y"));	/* guide.y says it */
	o = json_object_get(doc, "guide");
	assert_string_equal(json_string_value(json_object_get(o, "space")), "view");
	assert_string_equal(json_string_value(json_object_get(o, "y")), "up");
	assert_string_equal(json_string_value(json_object_get(o, "z")), "toward");
	assert_string_equal(json_string_value(json_object_get(o, "encoding")), "auto");
	assert_string_equal(json_string_value(json_object_get(o, "projection")),
			    "orthographic");
	assert_string_equal(json_string_value(json_object_get(o, "layer")), "");
	assert_null(json_object_get(o, "camera"));
	assert_null(json_object_get(o, "position"));
	assert_string_equal(json_string_value(json_object_get(doc, "name")), "");
	o = json_object_get(doc, "lighting");
	assert_true(json_number_value(json_array_get(json_object_get(o, "phi"), 0)) == -30);
	assert_true(json_number_value(json_array_get(json_object_get(o, "phi"), 1)) == 30);
	assert_true(json_number_value(json_array_get(json_object_get(o, "theta"), 1)) == 0);
	assert_null(json_object_get(o, "keyframes"));
	assert_string_equal(json_string_value(json_object_get(o, "interpolation")),
			    "spline");
	assert_string_equal(json_string_value(json_object_get(
		json_object_get(doc, "params"), "sampling")), "nearest");
	o = json_object_get(doc, "layers");
	assert_int_equal(json_array_size(o), 1);
	assert_string_equal(json_string_value(json_array_get(o, 0)), "final");
	assert_int_equal(json_array_size(json_object_get(json_object_get(doc, "edits"),
							 "local")), 0);
	assert_null(json_object_get(doc, "exemplar"));
	assert_null(json_object_get(doc, "normals"));
	json_decref(doc);

	/* and with the inputs present, as a minimal document gives them */
	assert_int_equal(parse("{" INPUTS "}", &s, &err), 0);
	round_trip(&s, 1);
	doc = lb_job_to_json(&s);
	assert_string_equal(json_string_value(json_object_get(doc, "normals")), "n.png");
	json_decref(doc);
	lb_spec_free(&s);
}

static void
test_from_json(void **state)
{
	json_t *doc = json_pack("{s:s, s:[s,s], s:{s:i}}", "exemplar", "e",
				"normals", "a", "b", "params", "k", 9);
	lb_spec s;
	lb_error err;

	(void)state;
	assert_non_null(doc);
	assert_int_equal(lb_job_from_json(doc, &s, 1, NULL, NULL, &err), 0);
	assert_int_equal(s.k, 9);
	assert_int_equal(s.frames, 2);
	lb_spec_free(&s);
	json_decref(doc);

	/* a string with a NUL inside cannot be a path */
	doc = json_pack("{s:s%, s:s}", "exemplar", "a\0b", (size_t)3, "normals", "n");
	assert_non_null(doc);
	assert_int_equal(lb_job_from_json(doc, &s, 1, NULL, NULL, &err), -1);
	assert_string_equal(err.msg,
			    "exemplar: must be a non-empty string (a file path or asset id)");
	json_decref(doc);

	/* nor the name of a choice's value: every choice, a set's entries */
	doc = json_pack("{s:s, s:s, s:{s:s%}}", "exemplar", "e", "normals", "n",
			"guide", "y", "down\0x", (size_t)6);
	assert_non_null(doc);
	assert_int_equal(lb_job_from_json(doc, &s, 1, NULL, NULL, &err), -1);
	assert_string_equal(err.msg, "guide.y: must be one of up, down");
	assert_string_equal(err.field, "guide.y");
	json_decref(doc);
	doc = json_pack("{s:s, s:s, s:[s, s%]}", "exemplar", "e", "normals", "n",
			"layers", "final", "base\0", (size_t)5);
	assert_non_null(doc);
	assert_int_equal(lb_job_from_json(doc, &s, 1, NULL, NULL, &err), -1);
	assert_string_equal(err.msg,
			    "layers[1]: must be one of final, base, detail, clusters, labels, guidance");
	json_decref(doc);
}

/* guide.position_space: its values, the round trip, the dump that writes
 * it only when it is not the default (world), and its errors. */
static void
test_position_space(void **state)
{
	lb_spec s;
	lb_error err;
	json_t *doc, *o;

	(void)state;
	assert_int_equal(parse("{" INPUTS ", 'guide': { 'position': 'p.exr',"
			       "  'position_space': 'rest' } }", &s, &err), 0);
	assert_int_equal(s.position_space, LB_POSITION_REST);
	round_trip(&s, 1);
	doc = lb_job_to_json(&s);
	o = json_object_get(doc, "guide");
	assert_string_equal(json_string_value(json_object_get(o, "position_space")),
			    "rest");
	json_decref(doc);
	lb_spec_free(&s);

	assert_int_equal(parse("{" INPUTS ", 'guide': { 'position': 'p.exr',"
			       "  'position_space': 'uv' } }", &s, &err), 0);
	assert_int_equal(s.position_space, LB_POSITION_UV);
	lb_spec_free(&s);

	/* the default, given or not, is not written: older dumps stay */
	assert_int_equal(parse("{" INPUTS ", 'guide': { 'position': 'p.exr',"
			       "  'position_space': 'world' } }", &s, &err), 0);
	assert_int_equal(s.position_space, LB_POSITION_WORLD);
	doc = lb_job_to_json(&s);
	assert_null(json_object_get(json_object_get(doc, "guide"), "position_space"));
	json_decref(doc);
	lb_spec_free(&s);

	expect_error("{" INPUTS ", 'guide': { 'position': 'p.exr',"
		     "  'position_space': 'object' } }", "guide.position_space",
		     "guide.position_space: must be one of world, rest, uv");
	expect_error("{" INPUTS ", 'guide': { 'position_space': 'rest' } }",
		     "guide.position_space",
		     "guide.position_space: rest given without guide.position, where it is not used (give the position passes, or leave guide.position_space out)");
}

int
main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_full_document),
		cmocka_unit_test(test_guide),
		cmocka_unit_test(test_exemplar_guide),
		cmocka_unit_test(test_rotation_document),
		cmocka_unit_test(test_defaults),
		cmocka_unit_test(test_inputs_optional),
		cmocka_unit_test(test_error_range),
		cmocka_unit_test(test_error_type),
		cmocka_unit_test(test_error_name_length),
		cmocka_unit_test(test_error_unknown_field),
		cmocka_unit_test(test_error_unknown_nested),
		cmocka_unit_test(test_error_mode),
		cmocka_unit_test(test_error_layers),
		cmocka_unit_test(test_error_keyframes),
		cmocka_unit_test(test_error_local),
		cmocka_unit_test(test_error_too_many_local),
		cmocka_unit_test(test_error_malformed),
		cmocka_unit_test(test_error_not_object),
		cmocka_unit_test(test_error_oversized),
		cmocka_unit_test(test_error_missing_inputs),
		cmocka_unit_test(test_error_sequence_frames),
		cmocka_unit_test(test_resolver),
		cmocka_unit_test(test_shot),
		cmocka_unit_test(test_round_trip_full),
		cmocka_unit_test(test_round_trip_defaults),
		cmocka_unit_test(test_from_json),
		cmocka_unit_test(test_position_space),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
