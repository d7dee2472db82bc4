/* GET /api/v1/openapi.json: the API's OpenAPI 3.1 description. The build
 * turns doc/openapi.yaml into JSON compiled into the daemon (openapi_json.c,
 * made by scripts/openapi2c.py), so every daemon serves the contract of its
 * own routes, whatever its install layout. Public, like /healthz; revalidated
 * like the form's files (ETag, no-cache, 304). Under server_tokens = off
 * its info.version is "0": the daemon's version is not shown. */
#include <config.h>

#include "server/api/api.h"

enum MHD_Result
lbd_api_openapi(lbd_request *r)
{
	int shown = lbd_srv(r)->cfg.server_tokens;
	const char *json = shown ? lbd_openapi_json : lbd_openapi_anon_json;
	size_t len = shown ? lbd_openapi_json_len : lbd_openapi_anon_json_len;
	const char *etag = shown ? lbd_openapi_etag : lbd_openapi_anon_etag;
	const char *inm = lbd_header(r, MHD_HTTP_HEADER_IF_NONE_MATCH);
	int fresh = inm != NULL && lbd_etag_match(inm, etag);
	unsigned status = fresh ? MHD_HTTP_NOT_MODIFIED : MHD_HTTP_OK;
	struct MHD_Response *resp;

	/* the text is static: MHD reads it in place */
	resp = MHD_create_response_from_buffer(fresh ? 0 : len,
					       fresh ? NULL : (void *)json,
					       MHD_RESPMEM_PERSISTENT);
	if (resp == NULL)
		return MHD_NO;
	if ((!fresh &&
	     MHD_add_response_header(resp, MHD_HTTP_HEADER_CONTENT_TYPE,
				     "application/json") != MHD_YES) ||
	    MHD_add_response_header(resp, MHD_HTTP_HEADER_ETAG,
				    etag) != MHD_YES ||
	    /* a new daemon may serve a new contract at the same URL */
	    MHD_add_response_header(resp, MHD_HTTP_HEADER_CACHE_CONTROL,
				    "no-cache") != MHD_YES) {
		MHD_destroy_response(resp);
		return MHD_NO;
	}
	return lbd_reply(r, status, resp);
}
