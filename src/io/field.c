/* Field ids to the job document's paths: the spec tables' keys, and the
 * fields of the document that no table row holds. */
#include "io/field.h"

#include <string.h>

/* The fields the core names by id that are no row of lb_param_defs or
 * lb_enum_defs: the inputs, by the lb_spec member that holds them. */
typedef struct list_field {
	int id;
	const char *path;
} list_field;

static const list_field list_fields[] = {
	{ LB_FIELD_ID(exemplar), "exemplar" },
	{ LB_FIELD_ID(exemplar_normals), "exemplar_normals" },
	{ LB_FIELD_ID(ex_camera), "exemplar_guide.camera" },
	{ LB_FIELD_ID(ex_layer), "exemplar_guide.layer" },
	{ LB_FIELD_ID(normals), "normals" },
	{ LB_FIELD_ID(position), "guide.position" },
	{ LB_FIELD_ID(camera), "guide.camera" },
	{ LB_FIELD_ID(keyframes), "lighting.keyframes" },
	{ LB_FIELD_ID(local), "edits.local" },
	{ 0, NULL }
};

const lb_param_def *
lb_field_param(int field_id)
{
	if (field_id <= 0)
		return NULL;
	for (const lb_param_def *d = lb_param_defs; d->key != NULL; d++)
		if (d->offset + 1 == (size_t)field_id)
			return d;
	return NULL;
}

const lb_enum_def *
lb_field_enum(int field_id)
{
	if (field_id <= 0)
		return NULL;
	for (const lb_enum_def *d = lb_enum_defs; d->key != NULL; d++)
		if (d->offset + 1 == (size_t)field_id)
			return d;
	return NULL;
}

const char *
lb_field_path(int field_id)
{
	const lb_param_def *p = lb_field_param(field_id);
	const lb_enum_def *e = p == NULL ? lb_field_enum(field_id) : NULL;

	if (p != NULL)
		return p->key;
	if (e != NULL)
		return e->key;
	for (const list_field *f = list_fields; field_id > 0 && f->path; f++)
		if (f->id == field_id)
			return f->path;
	return NULL;
}

void
lb_field_name(lb_error *err)
{
	const char *path;

	if (err == NULL || err->field_id == 0 || err->field[0] != '\0')
		return;
	path = lb_field_path(err->field_id);
	if (path == NULL || strlen(path) >= sizeof err->field)
		return;
	memcpy(err->field, path, strlen(path) + 1);
	lb_error_prefix(err, "%s: ", path);
}
