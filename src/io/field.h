/* The job document's names of the fields the core names by id
 * (lb_error.field_id, core/error.h): a table row's key for the numbers and
 * choices of lb_param_defs and lb_enum_defs (core/spec.h), the document's
 * path for the rest. Where an error of the core reaches a reader that
 * shows err->field or the message to a client (the daemon's job and error
 * documents), lb_field_name writes the path in. */
#ifndef LB_IO_FIELD_H
#define LB_IO_FIELD_H

#include "core/error.h"
#include "core/spec.h"

/* The job document's path of field `field_id` ("params.k",
 * "guide.position"), NULL for 0 or an id no field has. */
const char *lb_field_path(int field_id);

/* The lb_param_defs or lb_enum_defs row of field `field_id`, NULL when the
 * field is none of that table's. */
const lb_param_def *lb_field_param(int field_id);
const lb_enum_def *lb_field_enum(int field_id);

/* Name err's field as io's own errors do: when the core named it by id
 * only (err->field empty), set err->field to its path and put "PATH: "
 * before the message ("params.k: must be at least 1"). An error without
 * an id, or whose field is named already, is left as it is, so calling it
 * twice changes nothing. NULL is a no-op. */
void lb_field_name(lb_error *err);

#endif
