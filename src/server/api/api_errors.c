/* The API's answer to an lb_error: one table from the error's code to the
 * HTTP status and the API's error code (doc/api.md, "Errors"). */
#include <config.h>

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
