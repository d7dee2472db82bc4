/* lb_error's field ids: the core names the field of its errors by id, with
 * messages that do not spell the job document's path; io (io/field.h)
 * turns the id into the path, as the daemon's documents show it. */
#include "testutil.h"

#include "core/kmeans.h"
#include "core/plan.h"
#include "io/field.h"

/* lb_cluster with k = 0: the id of params.k, no path anywhere in the
 * error; io names it as the daemon shows it, once. */
static void
test_cluster_k_by_id(void **state)
{
	(void)state;
	lb_guide *g = tu_bumpy_guide(32, 24);
	lb_error err;

	lb_error_clear(&err);
	assert_null(lb_cluster(g, g->n, 0, 4.0, NULL, NULL, &err));
	assert_int_equal(err.code, LB_EINVAL);
	assert_int_equal(err.field_id, LB_FIELD_ID(k));
	assert_string_equal(err.field, "");
	assert_string_equal(err.msg, "must be at least 1");
	assert_string_equal(lb_field_path(err.field_id), "params.k");
	assert_non_null(lb_field_param(err.field_id));
	assert_string_equal(lb_field_param(err.field_id)->flag, "k");
	lb_field_name(&err);
	assert_string_equal(err.field, "params.k");
	assert_string_equal(err.msg, "params.k: must be at least 1");
	lb_field_name(&err);	/* named already: unchanged */
	assert_string_equal(err.msg, "params.k: must be at least 1");
	lb_guide_free(g);
}

/* lb_cluster_surface: k by id, and a map without its position pass names
 * guide.position by id. */
static void
test_cluster_surface_by_id(void **state)
{
	(void)state;
	lb_guide *g = tu_bumpy_guide(32, 24);
	lb_surface_grid grid;
	lb_error err;

	memset(&grid, 0, sizeof grid);
	grid.unit = 1.0f;
	grid.side = 0.25f;
	lb_error_clear(&err);
	assert_null(lb_cluster_surface(g, g->n, &grid, 8, 4.0, NULL, &err));
	assert_int_equal(err.field_id, LB_FIELD_ID(position));
	assert_string_equal(err.field, "");
	assert_string_equal(err.msg, "the map has no position pass");
	lb_field_name(&err);
	assert_string_equal(err.field, "guide.position");
	assert_string_equal(err.msg, "guide.position: the map has no position pass");
	assert_null(lb_field_param(LB_FIELD_ID(position)));
	assert_null(lb_field_enum(LB_FIELD_ID(position)));
	lb_guide_free(g);
}

/* No foreground: normals, by id, in both k-means. */
static void
test_no_foreground_by_id(void **state)
{
	(void)state;
	lb_guide *g = lb_guide_new(8, 8, NULL);
	int32_t labels[64];
	float centres[3 * 4];
	lb_error err;

	assert_non_null(g);
	lb_error_clear(&err);
	assert_null(lb_cluster(g, g->n, 4, 4.0, NULL, NULL, &err));
	assert_int_equal(err.field_id, LB_FIELD_ID(normals));
	assert_string_equal(err.msg, "the normal map has no foreground pixel");
	lb_error_clear(&err);
	assert_int_equal(lb_kmeans_normals(g, g->n, 4, 1, labels, centres, &err), -1);
	assert_int_equal(err.field_id, LB_FIELD_ID(normals));
	lb_field_name(&err);
	assert_string_equal(err.msg, "normals: the normal map has no foreground pixel");
	assert_string_equal(err.field, "normals");
	lb_guide_free(g);
}

/* The plan's check of a map (plan.c): normals, by id. */
static void
test_plan_map_by_id(void **state)
{
	(void)state;
	lb_guide *g = lb_guide_new(8, 8, NULL);
	lb_spec spec;
	lb_plan *p;
	lb_error err;

	lb_spec_init(&spec);
	lb_error_clear(&err);
	p = lb_plan_alloc(&spec, &err);
	assert_non_null(p);
	assert_int_equal(lb_plan_add_map(p, g, &err), -1);
	assert_int_equal(err.field_id, LB_FIELD_ID(normals));
	assert_string_equal(err.msg, "the normal map has no foreground pixel (all transparent or black)");
	lb_field_name(&err);
	assert_string_equal(err.msg, "normals: the normal map has no foreground pixel (all transparent or black)");
	lb_plan_free(p);
	lb_guide_free(g);
	lb_spec_free(&spec);
}

/* Every row of the spec tables has an id of its own that names the row
 * back (no two rows share an lb_spec member), and lb_error's calls keep
 * or drop the id as documented. */
static void
test_table_ids(void **state)
{
	(void)state;
	lb_error err;

	for (const lb_param_def *d = lb_param_defs; d->key != NULL; d++) {
		assert_ptr_equal(lb_field_param((int)d->offset + 1), d);
		assert_null(lb_field_enum((int)d->offset + 1));
		assert_string_equal(lb_field_path((int)d->offset + 1), d->key);
	}
	for (const lb_enum_def *d = lb_enum_defs; d->key != NULL; d++) {
		assert_ptr_equal(lb_field_enum((int)d->offset + 1), d);
		assert_string_equal(lb_field_path((int)d->offset + 1), d->key);
	}
	assert_null(lb_field_path(0));
	assert_null(lb_field_path(-3));

	lb_error_set_id(&err, LB_EINVAL, LB_FIELD_ID(sigma), "out of range");
	lb_error_prefix(&err, "frame %d: ", 3);
	assert_int_equal(err.field_id, LB_FIELD_ID(sigma));
	assert_string_equal(err.msg, "frame 3: out of range");
	lb_error_set(&err, LB_EIO, NULL, "disk");
	assert_int_equal(err.field_id, 0);
	lb_field_name(&err);	/* no id: unchanged */
	assert_string_equal(err.msg, "disk");
	assert_string_equal(err.field, "");
	lb_error_set_id(&err, LB_EINVAL, LB_FIELD_ID(k), "x");
	lb_error_clear(&err);
	assert_int_equal(err.field_id, 0);
	lb_error_set_id(NULL, LB_EINVAL, LB_FIELD_ID(k), "dropped");
	lb_field_name(NULL);
}

int
main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_cluster_k_by_id),
		cmocka_unit_test(test_cluster_surface_by_id),
		cmocka_unit_test(test_no_foreground_by_id),
		cmocka_unit_test(test_plan_map_by_id),
		cmocka_unit_test(test_table_ids),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
