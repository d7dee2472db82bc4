/* lb_report: the status and message of a call's first failure, and the
 * warnings collected on the way (include/litblit/report.h). */
#include "lib/lib_int.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "io/field.h"

/* The public statuses are the layers' codes, value for value. */
_Static_assert((int)LB_STATUS_INVALID == (int)LB_EINVAL &&
	       (int)LB_STATUS_NOMEM == (int)LB_ENOMEM &&
	       (int)LB_STATUS_LIMIT == (int)LB_ELIMIT &&
	       (int)LB_STATUS_FORMAT == (int)LB_EFORMAT &&
	       (int)LB_STATUS_IO == (int)LB_EIO &&
	       (int)LB_STATUS_CANCELED == (int)LB_ECANCELED &&
	       (int)LB_STATUS_INTERNAL == (int)LB_EINTERNAL &&
	       (int)LB_STATUS_NOSPACE == (int)LB_ENOSPACE,
	       "lb_status and lb_errcode differ");

const char *
lb_status_name(lb_status status)
{
	if ((int)status < 0 || (int)status > (int)LB_STATUS_NOSPACE)
		return "unknown";
	return lb_errcode_name((lb_errcode)status);
}

lb_report *
lb_report_new(void)
{
	return calloc(1, sizeof(lb_report));
}

void
lb_report_clear(lb_report *rep)
{
	if (rep == NULL)
		return;
	for (size_t i = 0; i < rep->n_warning; i++)
		free(rep->warning[i]);
	free(rep->warning);
	memset(rep, 0, sizeof *rep);
}

void
lb_report_free(lb_report *rep)
{
	lb_report_clear(rep);
	free(rep);
}

lb_status
lb_report_status(const lb_report *rep)
{
	return rep != NULL ? rep->status : LB_STATUS_OK;
}

const char *
lb_report_message(const lb_report *rep)
{
	return rep != NULL ? rep->msg : "";
}

const char *
lb_report_field(const lb_report *rep)
{
	return rep != NULL ? rep->field : "";
}

size_t
lb_report_warning_count(const lb_report *rep)
{
	return rep != NULL ? rep->n_warning : 0;
}

const char *
lb_report_warning(const lb_report *rep, size_t i)
{
	return rep != NULL && i < rep->n_warning ? rep->warning[i] : NULL;
}

lb_status
lbl_fail(lb_report *rep, const lb_error *err)
{
	lb_status st = err->code == LB_OK ? LB_STATUS_INTERNAL :
		       (lb_status)err->code;
	lb_error named = *err;

	if (rep == NULL || rep->status != LB_STATUS_OK)
		return st;
	lb_field_name(&named);	/* the core names its fields by id */
	rep->status = st;
	memcpy(rep->msg, named.msg, sizeof rep->msg);
	memcpy(rep->field, named.field, sizeof rep->field);
	if (rep->msg[0] == '\0')
		strcpy(rep->msg, "failed with no message (a bug in litblit)");
	return st;
}

lb_status
lbl_failf(lb_report *rep, lb_errcode code, const char *field,
	  const char *fmt, ...)
{
	lb_error err;
	char text[LB_ERROR_MSG_MAX];
	va_list ap;

	va_start(ap, fmt);
	vsnprintf(text, sizeof text, fmt, ap);
	va_end(ap);
	lb_error_clear(&err);
	lb_error_set(&err, code, field, "%s", text);
	return lbl_fail(rep, &err);
}

static void
add_warning(lb_report *rep, const char *name, const char *line, size_t n)
{
	size_t nl = name != NULL ? strlen(name) + 2 : 0;
	char *w;

	if (rep->n_warning == rep->cap_warning) {
		size_t cap = rep->cap_warning ? 2 * rep->cap_warning : 8;
		char **v = realloc(rep->warning, cap * sizeof *v);

		if (v == NULL)
			return;
		rep->warning = v;
		rep->cap_warning = cap;
	}
	w = malloc(nl + n + 1);
	if (w == NULL)
		return;
	if (name != NULL) {
		memcpy(w, name, nl - 2);
		memcpy(w + nl - 2, ": ", 2);
	}
	memcpy(w + nl, line, n);
	w[nl + n] = '\0';
	rep->warning[rep->n_warning++] = w;
}

void
lbl_warn_lines(lb_report *rep, const char *name, const char *text)
{
	const char *line, *end;

	if (rep == NULL)
		return;
	for (line = text; *line != '\0'; line = *end ? end + 1 : end) {
		end = strchr(line, '\n');
		if (end == NULL)
			end = line + strlen(line);
		if (end > line)
			add_warning(rep, name, line, (size_t)(end - line));
	}
}
