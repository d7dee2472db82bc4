/* lb_error: the one error convention of the project. */
#include "error.h"

#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include <errno.h>

#include "utf8.h"

/* What vsnprintf left in tmp (r: its return) into dst: cut between
 * characters when it was truncated, then made valid UTF-8 (utf8.h: a
 * stray byte becomes \xNN), again cut between characters to fit. */
static void
store_text(char *dst, size_t cap, const char *tmp, size_t tmpcap, int r)
{
	size_t n = (size_t)r < tmpcap ? (size_t)r : lb_utf8_cut(tmp, tmpcap - 1);

	lb_utf8_clean(dst, cap, tmp, n);
}

void
lb_error_clear(lb_error *err)
{
	if (err == NULL)
		return;
	err->code = LB_OK;
	err->field_id = 0;
	err->field[0] = '\0';
	err->msg[0] = '\0';
}

/* lb_error_set and lb_error_set_id: the field as a path or an id. */
static int set_verror(lb_error *err, lb_errcode code, const char *field,
		      int field_id, const char *fmt, va_list ap)
	__attribute__((format(printf, 5, 0)));

static int
set_verror(lb_error *err, lb_errcode code, const char *field, int field_id,
	   const char *fmt, va_list ap)
{
	char tmp[LB_ERROR_MSG_MAX], f[LB_ERROR_FIELD_MAX];
	int r;

	if (err == NULL)
		return -1;
	/* into locals first: an argument may be err's own field or msg */
	field = field ? field : "";
	store_text(f, sizeof f, field, sizeof f, (int)strnlen(field, sizeof f));
	r = vsnprintf(tmp, sizeof tmp, fmt, ap);
	err->code = code;
	err->field_id = field_id;
	memcpy(err->field, f, sizeof f);
	if (r < 0)
		snprintf(err->msg, sizeof err->msg, "unformattable error");
	else
		store_text(err->msg, sizeof err->msg, tmp, sizeof tmp, r);
	return -1;
}

int
lb_error_set(lb_error *err, lb_errcode code, const char *field,
	     const char *fmt, ...)
{
	va_list ap;

	va_start(ap, fmt);
	set_verror(err, code, field, 0, fmt, ap);
	va_end(ap);
	return -1;
}

int
lb_error_set_id(lb_error *err, lb_errcode code, int field_id,
		const char *fmt, ...)
{
	va_list ap;

	va_start(ap, fmt);
	set_verror(err, code, NULL, field_id, fmt, ap);
	va_end(ap);
	return -1;
}

void
lb_error_prefix(lb_error *err, const char *fmt, ...)
{
	char head[LB_ERROR_MSG_MAX], msg[LB_ERROR_MSG_MAX];
	char tmp[LB_ERROR_MSG_MAX];
	va_list ap;
	int r;

	if (err == NULL)
		return;
	va_start(ap, fmt);
	r = vsnprintf(head, sizeof head, fmt, ap);
	va_end(ap);
	if (r < 0)
		return;
	if ((size_t)r >= sizeof head)
		head[lb_utf8_cut(head, sizeof head - 1)] = '\0';
	memcpy(msg, err->msg, sizeof msg);
	msg[sizeof msg - 1] = '\0';
	r = snprintf(tmp, sizeof tmp, "%s%s", head, msg);
	if (r >= 0)	/* else the original stays */
		store_text(err->msg, sizeof err->msg, tmp, sizeof tmp, r);
}

void
lb_error_name_file(lb_error *err, const char *path, lb_path_style style)
{
	if (style == LB_PATH_QUOTED)
		lb_error_prefix(err, "'%s': ", path);
	else
		lb_error_prefix(err, "%s: ", path);
}

int
lb_error_nomem(lb_error *err, const char *what)
{
	return lb_error_set(err, LB_ENOMEM, NULL, "out of memory (%s)", what);
}

const char *
lb_strerror(int e, char *buf, size_t cap)
{
#if defined(__GLIBC__) && defined(_GNU_SOURCE)
	return strerror_r(e, buf, cap);
#else
	if (strerror_r(e, buf, cap) != 0)
		snprintf(buf, cap, "error %d", e);
	return buf;
#endif
}

const char *
lb_errcode_name(lb_errcode code)
{
	switch (code) {
	case LB_OK:		return "ok";
	case LB_EINVAL:		return "invalid";
	case LB_ENOMEM:		return "out_of_memory";
	case LB_ELIMIT:		return "limit";
	case LB_EFORMAT:	return "format";
	case LB_EIO:		return "io";
	case LB_ECANCELED:	return "canceled";
	case LB_EINTERNAL:	return "internal";
	case LB_ENOSPACE:	return "no_space";
	}
	return "unknown";
}

int
lb_size_mul(size_t a, size_t b, size_t c, size_t max, size_t *out,
	    lb_error *err)
{
	size_t r;

	if (a != 0 && b > SIZE_MAX / a)
		goto over;
	r = a * b;
	if (r != 0 && c > SIZE_MAX / r)
		goto over;
	r *= c;
	if (r > max)
		goto over;
	*out = r;
	return 0;
over:
	return lb_error_set(err, LB_ELIMIT, NULL,
			    "buffer of %zu x %zu x %zu bytes exceeds the limit of %zu bytes",
			    a, b, c, max);
}
