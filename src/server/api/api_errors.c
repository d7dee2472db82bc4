/* The API's answer to an lb_error: one table from the error's code to the
 * HTTP status and the API's error code (doc/api.md, "Errors"). */
#include <config.h>

#include <stdarg.h>
#include <stdio.h>

#include "server/api/api.h"

#include "io/field.h"

static const struct {
	lb_errcode code;
	unsigned status;	/* answered when the caller gives none */
	const char *api;	/* the API's code with that status */
} errors[] = {
	{ LB_EINVAL, 422, "invalid_job" },
	{ LB_EFORMAT, 400, "bad_request" },
	{ LB_ELIMIT, 413, "too_large" },
	{ LB_ENOMEM, 503, "out_of_memory" },
	{ LB_EIO, 500, "store_failed" },
	{ LB_ENOSPACE, 507, "insufficient_storage" },
	{ LB_ECANCELED, 504, "timeout" },
};

/* The table's answer to an lb_error code, or NULL. */
static const char *
api_code(lb_errcode code, unsigned *status)
{
	for (size_t i = 0; i < sizeof errors / sizeof errors[0]; i++)
		if (errors[i].code == code) {
			*status = errors[i].status;
			return errors[i].api;
		}
	return NULL;
}

enum MHD_Result
lbd_api_reply_invalid_msg(lbd_request *r, const char *field, const char *fmt,
			  ...)
{
	char msg[LB_ERROR_MSG_MAX + 128];	/* lbd_reply_error's room */
	unsigned status = 0;
	const char *code = api_code(LB_EINVAL, &status);
	va_list ap;

	va_start(ap, fmt);
	if (vsnprintf(msg, sizeof msg, fmt, ap) < 0)
		msg[0] = '\0';
	va_end(ap);
	return lbd_reply_error(r, status, code, field, "%s", msg);
}

enum MHD_Result
lbd_api_reply_invalid(lbd_request *r, const lb_error *err)
{
	return lbd_api_reply_invalid_msg(r, err->field[0] != '\0' ? err->field
						     : NULL, "%s", err->msg);
}

enum MHD_Result
lbd_api_reply_job_error(lbd_request *r, const lb_error *err, int unknown)
{
	if (err->code == LB_ENOMEM)
		return lbd_api_reply_lb_error(r, 0, err);
	if (unknown)
		return lbd_reply_error(r, 422, "unknown_asset",
				       err->field[0] != '\0' ? err->field : NULL,
				       "%s", err->msg);
	return lbd_api_reply_invalid(r, err);
}

enum MHD_Result
lbd_api_reply_lb_error(lbd_request *r, unsigned status, const lb_error *err)
{
	const char *code = NULL;
	lb_error named = *err;
	size_t i;

	lb_field_name(&named);	/* a core error names its field */
	err = &named;
	for (i = 0; i < sizeof errors / sizeof errors[0]; i++)
		if (errors[i].code == err->code) {
			if (status == 0)
				status = errors[i].status;
			if (status == errors[i].status)
				code = errors[i].api;
			break;
		}
	if (status == 0)
		status = MHD_HTTP_INTERNAL_SERVER_ERROR;
	if (code == NULL)
		code = lbd_http_status_name(status);
	if (status >= 500)
		lbd_log("%s %s: %u %s: %s", r->method, r->url, status, code,
			err->msg);
	return lbd_reply_error(r, status, code, err->field, "%s",
			       err->msg[0] != '\0' ? err->msg
						   : lb_errcode_name(err->code));
}
