/* lb_error: the one error convention of the project. */
#include "error.h"

#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include <errno.h>

void
lb_error_clear(lb_error *err)
{
	if (err == NULL)
		return;
	err->code = LB_OK;
	err->field[0] = '\0';
	err->msg[0] = '\0';
}

int
lb_error_set(lb_error *err, lb_errcode code, const char *field,
	     const char *fmt, ...)
{
	va_list ap;

	if (err == NULL)
		return -1;
	err->code = code;
	snprintf(err->field, sizeof err->field, "%s", field ? field : "");
	va_start(ap, fmt);
	if (vsnprintf(err->msg, sizeof err->msg, fmt, ap) < 0)
		snprintf(err->msg, sizeof err->msg, "unformattable error");
	va_end(ap);
	return -1;
}

void
lb_error_prefix(lb_error *err, const char *fmt, ...)
{
	char head[LB_ERROR_MSG_MAX], msg[LB_ERROR_MSG_MAX];
	va_list ap;
	int r;

	if (err == NULL)
		return;
	va_start(ap, fmt);
	r = vsnprintf(head, sizeof head, fmt, ap);
	va_end(ap);
	if (r < 0)
		return;
	memcpy(msg, err->msg, sizeof msg);
	msg[sizeof msg - 1] = '\0';
	if (snprintf(err->msg, sizeof err->msg, "%s%s", head, msg) < 0)
		memcpy(err->msg, msg, sizeof msg);	/* keep the original */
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
