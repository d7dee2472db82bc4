/* The defaults table and the spec's rules: look-ups, range messages,
 * defaults, the choices (lb_enum_defs: choices and sets, the prepared
 * column), cross-field checks. */
#include "testutil.h"

#include "core/spec.h"

static void
expect_msg(const lb_error *err, const char *field, const char *msg)
{
	assert_int_equal(err->code, LB_EINVAL);
	assert_string_equal(err->field, field);
	assert_string_equal(err->msg, msg);
}

/* A spec that passes lb_spec_check: one map, defaults. */
static void
valid_spec(lb_spec *s, char **one)
{
	lb_spec_init(s);
	s->normals = one;
	s->n_normals = 1;
}

static void
test_find_by_key_and_flag(void **state)
{
	const lb_param_def *k = lb_param_find("params.k");
	const lb_param_def *br = lb_param_find("params.blend_radius");

	(void)state;
	assert_non_null(k);
	assert_ptr_equal(lb_param_find("k"), k);
	assert_string_equal(k->key, "params.k");
	assert_string_equal(k->flag, "k");
	assert_int_equal(k->type, LB_PT_INT);
	assert_int_equal(k->offset, offsetof(lb_spec, k));

	assert_non_null(br);
	assert_ptr_equal(lb_param_find("blend-radius"), br);
	assert_ptr_equal(lb_param_find("bit-depth"),
			 lb_param_find("output.bit_depth"));
	assert_string_equal(lb_param_find("frames")->key, "frames");
	assert_null(lb_param_find("lighting.theta[0]")->flag);
	assert_non_null(lb_param_find("lighting.phi[1]"));

	assert_null(lb_param_find("nope"));
	assert_null(lb_param_find(""));
	assert_null(lb_param_find("K"));		/* case matters */
	assert_null(lb_param_find("params.k "));
	assert_null(lb_param_find("blend_radius"));	/* the flag uses '-' */
}

/* Every entry is usable: unique key and flag, default inside its range,
 * accepted by lb_param_set, documented. */
static void
test_table_is_consistent(void **state)
{
	lb_spec s;
	lb_error err;
	int n = 0;

	(void)state;
	lb_spec_init(&s);
	for (const lb_param_def *d = lb_param_defs; d->key != NULL; d++, n++) {
		assert_true(d->min <= d->def && d->def <= d->max);
		assert_int_equal(lb_param_set(&s, d, d->def, &err), 0);
		assert_non_null(d->help);
		assert_true(strlen(d->help) > 0);
		assert_true(d->offset < sizeof(lb_spec));
		for (const lb_param_def *e = d + 1; e->key != NULL; e++) {
			assert_string_not_equal(d->key, e->key);
			if (d->flag != NULL && e->flag != NULL)
				assert_string_not_equal(d->flag, e->flag);
			assert_true(d->offset != e->offset);
		}
	}
	assert_true(n >= 17);
}

static void
test_set_messages(void **state)
{
	lb_spec s;
	lb_error err;
	const lb_param_def *k = lb_param_find("k");
	const lb_param_def *sigma = lb_param_find("sigma");
	const lb_param_def *seed = lb_param_find("seed");
	const lb_param_def *bd = lb_param_find("output.bit_depth");
	const lb_param_def *phi0 = lb_param_find("lighting.phi[0]");

	(void)state;
	lb_spec_init(&s);

	assert_int_equal(lb_param_set(&s, k, 0, &err), -1);
	expect_msg(&err, "params.k", "params.k: must be an integer in 1..4096");
	assert_int_equal(lb_param_set(&s, k, 4097, &err), -1);
	expect_msg(&err, "params.k", "params.k: must be an integer in 1..4096");
	assert_int_equal(lb_param_set(&s, k, 2.5, &err), -1);
	expect_msg(&err, "params.k", "params.k: must be an integer in 1..4096");
	assert_int_equal(lb_param_set(&s, k, NAN, &err), -1);
	expect_msg(&err, "params.k", "params.k: must be an integer in 1..4096");
	assert_int_equal(lb_param_set(&s, k, INFINITY, &err), -1);
	assert_int_equal(s.k, 200);	/* failures leave the field alone */

	assert_int_equal(lb_param_set(&s, sigma, 1.5, &err), -1);
	expect_msg(&err, "params.sigma", "params.sigma: must be a number in 0..1");
	assert_int_equal(lb_param_set(&s, sigma, -0.001, &err), -1);
	assert_true(s.sigma == 0.03);

	assert_int_equal(lb_param_set(&s, phi0, -361, &err), -1);
	expect_msg(&err, "lighting.phi[0]",
		   "lighting.phi[0]: must be a number in -360..360");

	assert_int_equal(lb_param_set(&s, bd, 12, &err), -1);
	expect_msg(&err, "output.bit_depth", "output.bit_depth: must be 8 or 16");
	assert_int_equal(lb_param_set(&s, bd, 17, &err), -1);
	assert_int_equal(s.bit_depth, 8);

	assert_int_equal(lb_param_set(&s, seed, -1, &err), -1);
	expect_msg(&err, "params.seed",
		   "params.seed: must be an integer in 0..9007199254740992");
	assert_int_equal(lb_param_set(&s, seed, 0.5, &err), -1);

	/* accepted values land in the field and read back */
	assert_int_equal(lb_param_set(&s, k, 4096, &err), 0);
	assert_int_equal(s.k, 4096);
	assert_int_equal(lb_param_set(&s, k, 1, &err), 0);
	assert_int_equal(s.k, 1);
	assert_true(lb_param_get(&s, k) == 1);
	assert_int_equal(lb_param_set(&s, sigma, 0, &err), 0);
	assert_true(s.sigma == 0);
	assert_int_equal(lb_param_set(&s, sigma, 1, &err), 0);
	assert_true(s.sigma == 1);
	assert_int_equal(lb_param_set(&s, seed, 9007199254740992.0, &err), 0);
	assert_true(s.seed == UINT64_C(9007199254740992));
	assert_true(lb_param_get(&s, seed) == 9007199254740992.0);
	assert_int_equal(lb_param_set(&s, bd, 16, &err), 0);
	assert_int_equal(s.bit_depth, 16);
	assert_int_equal(lb_param_set(&s, phi0, -12.25, &err), 0);
	assert_true(s.phi0 == -12.25);

	/* a NULL error slot is allowed */
	assert_int_equal(lb_param_set(&s, k, 0, NULL), -1);
}

static void
test_init_applies_table(void **state)
{
	lb_spec s;

	(void)state;
	memset(&s, 0x5a, sizeof s);
	lb_spec_init(&s);
	for (const lb_param_def *d = lb_param_defs; d->key != NULL; d++)
		assert_true(lb_param_get(&s, d) == d->def);

	tu_assert_issue_defaults(&s);
	assert_int_equal(s.mode, LB_MODE_MULTILAYER);
	assert_int_equal(s.sampling, LB_SAMPLING_NEAREST);
	assert_int_equal(s.interpolation, LB_INTERP_SPLINE);
	assert_int_equal(s.layers, LB_LAYER_BIT(LB_LAYER_FINAL));
	assert_int_equal(s.posterize, 0);
	assert_true(s.smooth == 0);
	assert_int_equal(s.bit_depth, 8);

	/* owns nothing */
	assert_string_equal(s.name, "");
	assert_null(s.exemplar);
	assert_null(s.normals);
	assert_int_equal(s.n_normals, 0);
	assert_null(s.keyframes);
	assert_int_equal(s.n_keyframes, 0);
	assert_null(s.local);
	assert_int_equal(s.n_local, 0);
	assert_int_equal(s.flip_y, 0);
}

static void
test_free_resets(void **state)
{
	lb_spec s;

	(void)state;
	lb_spec_free(NULL);
	lb_spec_init(&s);
	s.exemplar = strdup("a.png");
	s.normals = calloc(2, sizeof *s.normals);
	assert_non_null(s.normals);
	s.normals[0] = strdup("n0.png");
	s.normals[1] = strdup("n1.png");
	s.n_normals = 2;
	s.keyframes = calloc(1, sizeof *s.keyframes);
	s.n_keyframes = 1;
	s.local = calloc(1, sizeof *s.local);
	s.n_local = 1;
	s.k = 7;
	lb_spec_free(&s);
	assert_null(s.exemplar);
	assert_null(s.normals);
	assert_int_equal(s.n_normals, 0);
	assert_null(s.keyframes);
	assert_null(s.local);
	assert_int_equal(s.k, 200);
	lb_spec_free(&s);	/* twice is harmless */
}

static void
test_enum_names(void **state)
{
	static const char *const modes[] = { "multilayer", "litsphere", "styleblit" };
	static const char *const layers[] = {
		"final", "base", "detail", "clusters", "labels", "guidance"
	};
	lb_layer l;

	(void)state;
	for (int i = 0; i < 3; i++)
		assert_string_equal(lb_mode_name((lb_mode)i), modes[i]);
	for (int i = 0; i < LB_NLAYERS; i++) {
		assert_string_equal(lb_layer_name((lb_layer)i), layers[i]);
		assert_int_equal(lb_layer_parse(layers[i], &l), 0);
		assert_int_equal(l, i);
	}
	/* unknown names fail and leave the output alone */
	l = LB_LAYER_LABELS;
	assert_int_equal(lb_layer_parse("frame", &l), -1);
	assert_int_equal(lb_layer_parse("", &l), -1);
	assert_int_equal(l, LB_LAYER_LABELS);
	assert_string_equal(lb_mode_name((lb_mode)7), "?");
	assert_string_equal(lb_layer_name(LB_NLAYERS), "?");
}

/* mode, sampling, interpolation and layers are rows of lb_enum_defs:
 * found by key and flag, their values in the order of the C enums, the
 * first the default. */
static void
test_enum_rows(void **state)
{
	static const struct {
		const char *key, *flag, *names[4];
		size_t offset;
		int values[3];
	} rows[] = {
		{ "mode", "mode", { "multilayer", "litsphere", "styleblit" },
		  offsetof(lb_spec, mode),
		  { LB_MODE_MULTILAYER, LB_MODE_LITSPHERE, LB_MODE_STYLEBLIT } },
		{ "params.sampling", "sampling", { "nearest", "bilinear" },
		  offsetof(lb_spec, sampling),
		  { LB_SAMPLING_NEAREST, LB_SAMPLING_BILINEAR } },
		{ "lighting.interpolation", "interpolation", { "spline", "linear" },
		  offsetof(lb_spec, interpolation),
		  { LB_INTERP_SPLINE, LB_INTERP_LINEAR } },
	};
	lb_spec s;
	lb_error err;

	(void)state;
	lb_spec_init(&s);
	for (size_t r = 0; r < sizeof rows / sizeof rows[0]; r++) {
		const lb_enum_def *d = lb_enum_find(rows[r].key);

		assert_non_null(d);
		assert_ptr_equal(lb_enum_find(rows[r].flag), d);
		assert_string_equal(d->flag, rows[r].flag);
		assert_int_equal(d->offset, rows[r].offset);
		assert_false(d->set);
		assert_int_equal(lb_enum_value(&s, d), 0);	/* the default */
		for (int i = 0; rows[r].names[i] != NULL; i++) {
			assert_string_equal(lb_enum_name(d, i), rows[r].names[i]);
			assert_int_equal(lb_enum_index(d, rows[r].names[i]), i);
			assert_int_equal(lb_enum_set(&s, d, rows[r].names[i], &err), 0);
			assert_int_equal(lb_enum_value(&s, d), rows[r].values[i]);
			assert_string_equal(lb_enum_get(&s, d), rows[r].names[i]);
		}
	}
	assert_int_equal(s.mode, LB_MODE_STYLEBLIT);
	assert_int_equal(s.sampling, LB_SAMPLING_BILINEAR);
	assert_int_equal(s.interpolation, LB_INTERP_LINEAR);

	/* unknown names: the key and the values, the field left alone */
	assert_int_equal(lb_enum_set(&s, lb_enum_find("mode"), "Multilayer", &err), -1);
	expect_msg(&err, "mode", "mode: must be one of multilayer, litsphere, styleblit");
	assert_int_equal(lb_enum_set(&s, lb_enum_find("sampling"), "cubic", &err), -1);
	expect_msg(&err, "params.sampling",
		   "params.sampling: must be one of nearest, bilinear");
	assert_int_equal(lb_enum_set(&s, lb_enum_find("interpolation"), NULL, &err), -1);
	expect_msg(&err, "lighting.interpolation",
		   "lighting.interpolation: must be one of spline, linear");
	assert_int_equal(s.mode, LB_MODE_STYLEBLIT);
	assert_int_equal(lb_enum_index(lb_enum_find("mode"), ""), -1);
	assert_null(lb_enum_find("modes"));
}

/* layers is a set: bit i for value i, given as a list of names */
static void
test_enum_set(void **state)
{
	const lb_enum_def *d = lb_enum_find("layers");
	const char *two[] = { "guidance", "final" };
	const char *bad[] = { "final", "albedo" };
	const char *twice[] = { "final", "base", "base" };
	const char *nul[] = { "final", NULL };
	lb_spec s;
	lb_error err;

	(void)state;
	assert_non_null(d);
	assert_true(d->set);
	assert_int_equal(d->offset, offsetof(lb_spec, layers));
	lb_spec_init(&s);
	assert_int_equal(lb_enum_value(&s, d), LB_LAYER_BIT(LB_LAYER_FINAL));

	assert_int_equal(lb_enum_set_names(&s, d, two, 2, &err), 0);
	assert_int_equal(s.layers, LB_LAYER_BIT(LB_LAYER_FINAL) |
				   LB_LAYER_BIT(LB_LAYER_GUIDANCE));
	assert_int_equal(lb_enum_set(&s, d, "labels", &err), 0);
	assert_int_equal(s.layers, LB_LAYER_BIT(LB_LAYER_LABELS));

	assert_int_equal(lb_enum_set_names(&s, d, bad, 2, &err), -1);
	expect_msg(&err, "layers[1]",
		   "layers[1]: must be one of final, base, detail, clusters, labels, guidance");
	assert_int_equal(lb_enum_set_names(&s, d, nul, 2, &err), -1);
	expect_msg(&err, "layers[1]",
		   "layers[1]: must be one of final, base, detail, clusters, labels, guidance");
	assert_int_equal(lb_enum_set_names(&s, d, twice, 3, &err), -1);
	expect_msg(&err, "layers[2]", "layers[2]: 'base' is listed twice");
	assert_int_equal(lb_enum_set_names(&s, d, NULL, 0, &err), -1);
	expect_msg(&err, "layers",
		   "layers: must be a non-empty array of names, each one of final, base, detail, clusters, labels, guidance");
	assert_int_equal(s.layers, LB_LAYER_BIT(LB_LAYER_LABELS));	/* untouched */

	/* a choice takes exactly one name */
	assert_int_equal(lb_enum_set_names(&s, lb_enum_find("mode"), two, 2, &err), -1);
	expect_msg(&err, "mode", "mode: must be one of multilayer, litsphere, styleblit");
}

/* Every choice is usable: unique key and flag (also against the numbers'
 * flags), its own field, at most 32 distinct values, documented. */
static void
test_enum_table_is_consistent(void **state)
{
	int n = 0;

	(void)state;
	for (const lb_enum_def *d = lb_enum_defs; d->key != NULL; d++, n++) {
		int nv = 0;

		assert_non_null(d->flag);
		assert_non_null(d->help);
		assert_true(strlen(d->help) > 0);
		assert_true(d->offset < sizeof(lb_spec));
		for (; d->names[nv] != NULL; nv++)
			for (int j = 0; j < nv; j++)
				assert_string_not_equal(d->names[j], d->names[nv]);
		assert_true(nv >= 2 && nv <= 32);
		for (const lb_enum_def *e = d + 1; e->key != NULL; e++) {
			assert_string_not_equal(d->key, e->key);
			assert_string_not_equal(d->flag, e->flag);
			assert_true(d->offset != e->offset);
		}
		for (const lb_param_def *p = lb_param_defs; p->key != NULL; p++) {
			assert_string_not_equal(d->key, p->key);
			if (p->flag != NULL)
				assert_string_not_equal(d->flag, p->flag);
			assert_true(d->offset != p->offset);
		}
	}
	assert_true(n >= 10);
}

/* The `prepared` column: what lb_plan_derive refuses to change. */
static void
test_prepared_column(void **state)
{
	static const char *const prepared[] = {
		"mode", "params.sampling", "params.sigma", "params.k",
		"params.wp", "params.seed", "params.threshold",
		"params.blend_radius", "edits.posterize", "edits.smooth",
		"output.bit_depth", "exemplar_guide.space", "exemplar_guide.y",
		"exemplar_guide.z", "exemplar_guide.encoding",
		"exemplar_guide.alpha", NULL
	};
	int n = 0;

	(void)state;
	for (const lb_enum_def *d = lb_enum_defs; d->key != NULL; d++) {
		int want = 0;

		for (int i = 0; prepared[i] != NULL; i++)
			want |= strcmp(prepared[i], d->key) == 0;
		assert_int_equal(d->prepared, want);
		n += want;
	}
	for (const lb_param_def *d = lb_param_defs; d->key != NULL; d++) {
		int want = 0;

		for (int i = 0; prepared[i] != NULL; i++)
			want |= strcmp(prepared[i], d->key) == 0;
		assert_int_equal(d->prepared, want);
		n += want;
	}
	assert_int_equal(n, 16);
}

static void
test_mode_layers(void **state)
{
	unsigned all = (1u << LB_NLAYERS) - 1;
	unsigned common = LB_LAYER_BIT(LB_LAYER_FINAL) |
			  LB_LAYER_BIT(LB_LAYER_GUIDANCE);

	(void)state;
	assert_int_equal(lb_mode_layers(LB_MODE_MULTILAYER), all);
	assert_int_equal(lb_mode_layers(LB_MODE_LITSPHERE), common);
	assert_int_equal(lb_mode_layers(LB_MODE_STYLEBLIT),
			 common | LB_LAYER_BIT(LB_LAYER_CLUSTERS) |
			 LB_LAYER_BIT(LB_LAYER_LABELS));
}

static void
test_check_rules(void **state)
{
	char *one[] = { "n.png" };
	char *three[] = { "a.png", "b.png", "c.png" };
	lb_keyframe kf[3] = { { 0, 0, -30 }, { 10, 5, 0 }, { 31, 0, 30 } };
	lb_spec s;
	lb_error err;

	(void)state;
	valid_spec(&s, one);
	assert_int_equal(lb_spec_check(&s, &err), 0);

	s.n_normals = 0;
	assert_int_equal(lb_spec_check(&s, &err), -1);
	expect_msg(&err, "normals", "normals: at least one normal map is required");

	/* a sequence renders one frame per map */
	valid_spec(&s, three);
	s.n_normals = 3;
	s.frames = 5;
	assert_int_equal(lb_spec_check(&s, &err), -1);
	expect_msg(&err, "frames",
		   "frames: a sequence of 3 normal maps renders 3 frames, not 5");
	s.frames = 3;
	assert_int_equal(lb_spec_check(&s, &err), 0);

	/* keyframes: inside 0..frames-1, strictly increasing */
	valid_spec(&s, one);
	s.keyframes = kf;
	s.n_keyframes = 3;
	assert_int_equal(lb_spec_check(&s, &err), 0);
	kf[2].frame = 32;
	assert_int_equal(lb_spec_check(&s, &err), -1);
	expect_msg(&err, "lighting.keyframes",
		   "lighting.keyframes[2].frame: must be an integer in 0..31");
	kf[2].frame = 31;
	kf[1].frame = 0;
	assert_int_equal(lb_spec_check(&s, &err), -1);
	expect_msg(&err, "lighting.keyframes",
		   "lighting.keyframes[1].frame: keyframes must be in increasing frame order");
	kf[1].frame = 40;
	assert_int_equal(lb_spec_check(&s, &err), -1);
	expect_msg(&err, "lighting.keyframes",
		   "lighting.keyframes[1].frame: must be an integer in 0..31");
	kf[1].frame = -1;
	assert_int_equal(lb_spec_check(&s, &err), -1);
	kf[1].frame = 10;

	/* posterize into one cluster would erase the guidance */
	valid_spec(&s, one);
	s.posterize = 1;
	assert_int_equal(lb_spec_check(&s, &err), -1);
	expect_msg(&err, "edits.posterize",
		   "edits.posterize: must be 0 (off) or an integer in 2..256");
	s.posterize = 2;
	assert_int_equal(lb_spec_check(&s, &err), 0);

	/* layers: at least one, and only what the mode makes */
	valid_spec(&s, one);
	s.layers = 0;
	assert_int_equal(lb_spec_check(&s, &err), -1);
	expect_msg(&err, "layers", "layers: at least one layer is required");
	s.mode = LB_MODE_LITSPHERE;
	s.layers = LB_LAYER_BIT(LB_LAYER_FINAL) | LB_LAYER_BIT(LB_LAYER_CLUSTERS);
	assert_int_equal(lb_spec_check(&s, &err), -1);
	expect_msg(&err, "layers", "layers: 'clusters' is not produced in litsphere mode");
	s.mode = LB_MODE_STYLEBLIT;
	assert_int_equal(lb_spec_check(&s, &err), 0);
	s.layers |= LB_LAYER_BIT(LB_LAYER_DETAIL);
	assert_int_equal(lb_spec_check(&s, &err), -1);
	expect_msg(&err, "layers", "layers: 'detail' is not produced in styleblit mode");
	s.mode = LB_MODE_MULTILAYER;
	s.layers = (1u << LB_NLAYERS) - 1;
	assert_int_equal(lb_spec_check(&s, &err), 0);

	/* exemplar_guide describes exemplar_normals: not without it (the
	 * CLI's --exemplar-* flags alone), world space needs its camera */
	valid_spec(&s, one);
	s.ex_flip_y = 1;
	assert_int_equal(lb_spec_check(&s, &err), -1);
	expect_msg(&err, "exemplar_guide",
		   "exemplar_guide: only with exemplar_normals (the exemplar's own normal map, which it describes)");
	s.ex_flip_y = 0;
	snprintf(s.ex_layer, sizeof s.ex_layer, "N");
	assert_int_equal(lb_spec_check(&s, &err), -1);
	expect_msg(&err, "exemplar_guide",
		   "exemplar_guide: only with exemplar_normals (the exemplar's own normal map, which it describes)");
	s.exemplar_normals = one[0];
	assert_int_equal(lb_spec_check(&s, &err), 0);
	s.ex_space = LB_SPACE_WORLD;
	assert_int_equal(lb_spec_check(&s, &err), -1);
	expect_msg(&err, "exemplar_guide.camera",
		   "exemplar_guide.camera: a world-space exemplar normal map needs its camera's 4x4 camera-to-world matrix");
	{
		double cam[1][16] = { { 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1 } };

		s.ex_camera = cam;
		s.n_ex_camera = 1;
		assert_int_equal(lb_spec_check(&s, &err), 0);
		s.ex_space = LB_SPACE_VIEW;
		assert_int_equal(lb_spec_check(&s, &err), -1);
		expect_msg(&err, "exemplar_guide.camera",
			   "exemplar_guide.camera: given with exemplar_guide.space view, where it is not used (set exemplar_guide.space to world, or leave the camera out)");
	}
}

int
main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_find_by_key_and_flag),
		cmocka_unit_test(test_table_is_consistent),
		cmocka_unit_test(test_set_messages),
		cmocka_unit_test(test_init_applies_table),
		cmocka_unit_test(test_free_resets),
		cmocka_unit_test(test_enum_names),
		cmocka_unit_test(test_enum_rows),
		cmocka_unit_test(test_enum_set),
		cmocka_unit_test(test_enum_table_is_consistent),
		cmocka_unit_test(test_prepared_column),
		cmocka_unit_test(test_mode_layers),
		cmocka_unit_test(test_check_rules),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
