/* A job document a request sends (POST /api/v1/jobs, its multipart
 * form's "job" part, POST /api/v1/preview): the JSON loaded under the
 * job size limit, its asset references resolved (ids in the store, or
 * the multipart request's checked parts) and the document parsed into a
 * spec, every refusal answered. */
#include <config.h>

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "io/job.h"
#include "server/api/api.h"

json_t *
lbd_api_load_doc(lbd_request *r, const unsigned char *buf, size_t len,
	 const char *what, enum MHD_Result *ret)
{
	json_error_t jerr;
	json_t *doc;

	if (len > LB_JOB_MAX_BYTES) {
		*ret = lbd_reply_error(r, 413, "too_large", NULL,
				       "%s is %zu bytes, over the job document limit of %u",
				       what, len, LB_JOB_MAX_BYTES);
		return NULL;
	}
	if (len == 0) {
		*ret = lbd_reply_error(r, MHD_HTTP_BAD_REQUEST, "bad_json",
				       NULL, "%s is empty", what);
		return NULL;
	}
	doc = json_loadb((const char *)buf, len, JSON_REJECT_DUPLICATES, &jerr);
	if (doc == NULL)
		*ret = lbd_reply_error(r, MHD_HTTP_BAD_REQUEST, "bad_json",
				       NULL,
				       "%s is not valid JSON: line %d, column %d: %s",
				       what, jerr.line, jerr.column, jerr.text);
	return doc;
}

/* 1 if ref is the id of one of ctx's pending uploads. */
static int
is_pending(const lbd_resolve *ctx, const char *ref)
{
	for (size_t i = 0; i < ctx->npending; i++)
		if (strcmp(ctx->pending[i].id, ref) == 0)
			return 1;
	return 0;
}

int
lbd_api_resolve_asset(void *vctx, const char *field, const char *ref, char **out,
	      lb_error *err)
{
	lbd_resolve *ctx = vctx;
	char path[4096];
	lb_error perr;

	lb_error_clear(&perr);
	if (lbd_store_asset_path(ctx->store, ref, path, sizeof(path),
				 &perr) != 0) {
		ctx->unknown = 1;
		if (ctx->multipart)
			return lb_error_set(err, LB_EINVAL, field,
					    "%s: \"%.80s\" is neither the file name of an uploaded part nor an asset id (sha256:<64 hex>)",
					    field, ref);
		return lb_error_set(err, LB_EINVAL, field,
				    "%s: \"%.80s\" is not an asset id (sha256:<64 hex>): upload the PNG first with POST /api/v1/assets and use the id it returns",
				    field, ref);
	}
	if (!is_pending(ctx, ref) &&
	    (!lbd_store_asset_exists(ctx->store, ref) ||
	     /* another client's: as if there were none */
	     (ctx->req != NULL && !lbd_auth_may_read_asset(ctx->req, ref)))) {
		ctx->unknown = 1;
		return lb_error_set(err, LB_EINVAL, field,
				    "%s: no asset %s, upload it first with POST /api/v1/assets",
				    field, ref);
	}
	*out = strdup(ref);
	if (*out == NULL)
		return lb_error_nomem(err, "an asset id");
	return 0;
}

int
lbd_api_parse_job(lbd_request *r, const json_t *doc, const lbd_parts *p,
		  lb_spec *spec, enum MHD_Result *ret)
{
	lbd_resolve ctx = { lbd_srv(r)->store, p != NULL, 0,
			    p != NULL ? p->all : NULL,
			    p != NULL ? p->n : 0, r };
	lb_error err;

	lb_error_clear(&err);
	if (lb_job_from_json(doc, spec, 1, lbd_api_resolve_asset, &ctx, &err) == 0)
		return 0;
	*ret = lbd_api_reply_job_error(r, &err, ctx.unknown);
	return -1;
}
