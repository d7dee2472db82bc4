/* Error reporting for every litblit layer: a code plus a message that names
 * the problem, filled by the function that detects it and passed up as is. */
#ifndef LB_ERROR_H
#define LB_ERROR_H

#include <stddef.h>

typedef enum lb_errcode {
	LB_OK = 0,
	LB_EINVAL,	/* bad argument or job field */
	LB_ENOMEM,	/* allocation failed */
	LB_ELIMIT,	/* input larger than a configured limit */
	LB_EFORMAT,	/* malformed or unsupported file data */
	LB_EIO,		/* read/write failure */
	LB_ECANCELED,	/* the caller asked to stop */
	LB_EINTERNAL,	/* a bug: should not happen */
	LB_ENOSPACE	/* a write found no room: disk full, quota */
} lb_errcode;

#define LB_ERROR_MSG_MAX 512
#define LB_ERROR_FIELD_MAX 96

/* Caller-provided error slot; one per call chain, never global. `field` is
 * the job field the error is about as the job document's path
 * ("params.k"), empty when none: io and the daemon, which know the
 * document, write it. The core, which does not, names the field by id
 * instead (`field_id`, LB_FIELD_ID; 0: none) and leaves `field` empty
 * and the path out of its message: io's lb_field_name (io/field.h) turns
 * the id into the path, the CLI into the flag that sets it. */
typedef struct lb_error {
	lb_errcode code;
	int field_id;
	char field[LB_ERROR_FIELD_MAX];
	char msg[LB_ERROR_MSG_MAX];
} lb_error;

/* The id of the job field that lb_spec's `member` holds: its offset + 1,
 * the offset the lb_param_defs and lb_enum_defs rows (core/spec.h) hold,
 * so a table's field has the id of its row. Where it is used, core/spec.h
 * must be included. */
#define LB_FIELD_ID(member) ((int)offsetof(lb_spec, member) + 1)

/* Reset to LB_OK with empty strings and no field id. `err` may be NULL. */
void lb_error_clear(lb_error *err);

/* Record an error and return -1, so detectors can `return lb_error_set(...)`.
 * `err` may be NULL (the error is then dropped); `field` may be NULL. The
 * message and the field are valid UTF-8 whatever the arguments held (a
 * stray byte becomes \xNN, core/utf8.h), truncated between characters to
 * fit. */
int lb_error_set(lb_error *err, lb_errcode code, const char *field,
		 const char *fmt, ...) __attribute__((format(printf, 4, 5)));

/* lb_error_set for the core: the field by id (LB_FIELD_ID), `field` left
 * empty; the message does not name the field ("must be at least 1"), its
 * readers do (io/field.h). */
int lb_error_set_id(lb_error *err, lb_errcode code, int field_id,
		    const char *fmt, ...) __attribute__((format(printf, 4, 5)));

/* Put formatted text before err's message ("PATH: " + message), keeping
 * its code, field and field id; the message is made valid UTF-8 and truncated
 * between characters to fit, as lb_error_set's. NULL is a no-op. */
void lb_error_prefix(lb_error *err, const char *fmt, ...)
	__attribute__((format(printf, 2, 3)));

/* How lb_error_name_file writes the path: as is ("PATH: message", the io
 * layer's form) or quoted ("'PATH': message", the CLI's). */
typedef enum lb_path_style {
	LB_PATH_BARE,
	LB_PATH_QUOTED
} lb_path_style;

/* Name the file err is about: put "PATH: " (or "'PATH': ") before its
 * message, keeping its code and field; the message is truncated to fit.
 * For an error from a function that never saw the path (a decoder of
 * bytes); functions given a path name it themselves. NULL is a no-op. */
void lb_error_name_file(lb_error *err, const char *path, lb_path_style style);

/* Shorthand for an allocation failure of `what`. Returns -1. */
int lb_error_nomem(lb_error *err, const char *what);

/* The text of errno value e, thread-safe (strerror_r of either flavour);
 * uses buf (cap bytes) when it needs room. */
const char *lb_strerror(int e, char *buf, size_t cap);

/* lb_strerror with a buffer of its own, which lasts to the end of the
 * enclosing block: for a message argument, lbd_log("%s", LB_STRERROR(e)). */
#define LB_STRERROR(e) lb_strerror((e), (char[128]){ 0 }, 128)

/* Stable lowercase name of a code ("invalid", "limit", ...). */
const char *lb_errcode_name(lb_errcode code);

/* Check that a*b*c (element counts, then element size) fits in size_t and
 * under `max` bytes; returns 0 and stores the product, or -1 with an
 * LB_ELIMIT error. */
int lb_size_mul(size_t a, size_t b, size_t c, size_t max, size_t *out,
		lb_error *err);

#endif
