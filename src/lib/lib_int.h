/* The public library's objects (include/litblit/) over the core and io
 * layers: what each opaque handle holds, and the helpers that turn the
 * layers' lb_error into an lb_report. Nothing here is exported. */
#ifndef LB_LIB_INT_H
#define LB_LIB_INT_H

#include <stddef.h>

#include <litblit/litblit.h>

#include "core/error.h"
#include "core/guide.h"
#include "core/image.h"
#include "core/plan.h"
#include "core/spec.h"

struct lb_report {
	lb_status status;
	char msg[LB_ERROR_MSG_MAX];
	char field[LB_ERROR_FIELD_MAX];
	char **warning;
	size_t n_warning, cap_warning;
};

/* An input file held in memory as it was read, with the name messages
 * give it: its path, or what it is ("exemplar", "normals[3]") when it came
 * from memory. */
typedef struct lbl_blob {
	unsigned char *data;
	size_t len;
	char *name;
} lbl_blob;

struct lb_exemplar {
	lb_image *img;		/* the decoded painting */
	char *name;
	lbl_blob normals;	/* exemplar_normals, data NULL: none */
};

struct lb_normals {
	lbl_blob map;
	int w, h;		/* from its header */
	lbl_blob position;	/* guide.position, data NULL: none */
};

struct lb_settings {
	lb_spec spec;		/* no inputs: exemplar and normals NULL */
	int frames_set;		/* "frames" was given, not defaulted */
};

/* A deep copy of a settings' spec (cameras, keyframes, local edits),
 * with no inputs; -1 with err (no memory), dst then owning nothing. */
int lbl_spec_copy(lb_spec *dst, const lb_spec *src, lb_error *err);

/* Record the layers' error in the report (when it holds no failure yet)
 * and return its status. */
lb_status lbl_fail(lb_report *rep, const lb_error *err);

/* lbl_fail of a new error: LB_EINVAL etc. with a message. */
lb_status lbl_failf(lb_report *rep, lb_errcode code, const char *field,
		    const char *fmt, ...) __attribute__((format(printf, 4, 5)));

/* Add each line of text as a warning "NAME: line" (name NULL: the line
 * alone). Out of memory drops the warning. */
void lbl_warn_lines(lb_report *rep, const char *name, const char *text);

#endif
