/* GET|HEAD /api/v1/assets/{id}/coverage.png: what an exemplar's normal map
 * shows, drawn on a lit sphere of 128 px (core lb_coverage_sphere:
 * the normals the painting shows opaque white, the others faint), for the
 * form beside its "Exemplar normal map" input. The asset is decoded as a
 * job's exemplar_normals would be, by the exemplar_guide conventions the
 * query names (space, y, z, encoding, alpha, layer: the values of the job
 * keys), on the verification pool (sched/verify.h) while the request is
 * suspended, never on an HTTP thread. The same owner rules and caching
 * headers as GET /api/v1/assets/{id}; the entity tag names the asset, the
 * conventions and the daemon's version, so a 304 costs no decode. */
#include <config.h>

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/plan.h"
#include "io/job.h"
#include "io/map.h"
#include "io/png.h"
#include "server/api/api.h"
#include "server/sched/sched_assets.h"

#define COVERAGE_SIZE 128	/* the sphere's side in pixels */

/* The query parameters that are exemplar_guide keys (strings). */
static const char *const conv_keys[] = {
	"space", "y", "z", "encoding", "alpha", "layer"
};

typedef struct cov_call {
	lbd_verify_req vr;
	lbd_server *srv;
	lbd_suspended susp;
	lb_spec spec;		/* exemplar_normals = the asset, its guide */
	char etag[LBD_ASSET_ID_LEN + 16];
	/* results */
	unsigned char *png;
	size_t len;
	unsigned status;	/* of a refusal */
	const char *code;
	lb_error err;
	lb_error refusal;	/* the pool's */
} cov_call;

static void
cov_free(void *priv)
{
	cov_call *c = priv;

	lb_spec_free(&c->spec);
	free(c->png);
	free(c);
}

/* The answer to err (a map that is no normal map, a limit, memory):
 * *status and *code. Returns -1. */
static int
refuse(const lb_error *err, unsigned *status, const char **code)
{
	switch (err->code) {
	case LB_ENOMEM:
		*status = 503;
		*code = "out_of_memory";
		break;
	case LB_ELIMIT:
		*status = 413;
		*code = "too_many_pixels";
		break;
	case LB_EIO:
		*status = 500;
		*code = "store_failed";
		break;
	default:	/* no normals litblit reads there */
		*status = 422;
		*code = "not_normal_map";
		break;
	}
	return -1;
}

/* On a verification thread: the asset decoded, its sphere drawn and
 * encoded. The decode is bounded by max_pixels, so `cancel` is not
 * polled. */
static int
cov_run(void *ctx, const lb_cancel *cancel)
{
	cov_call *c = ctx;
	lb_guide *g;
	lb_raster *img;

	(void)cancel;
	lb_error_clear(&c->err);
	/* a map that holds no normals (a painting, a photograph) is refused
	 * by the decode, as a job's is */
	g = lbd_asset_exemplar_normals(c->srv->store, &c->srv->cfg, &c->spec,
				       &c->err);
	if (g == NULL)
		return refuse(&c->err, &c->status, &c->code);
	img = lb_coverage_sphere(g, COVERAGE_SIZE, &c->err);
	lb_guide_free(g);
	if (img == NULL)
		return refuse(&c->err, &c->status, &c->code);
	if (lb_png_encode(img, 6, &c->png, &c->len, &c->err) < 0) {
		lb_raster_free(img);
		return refuse(&c->err, &c->status, &c->code);
	}
	lb_raster_free(img);
	return 0;
}

static void
cov_done(void *ctx)
{
	cov_call *c = ctx;

	lbd_suspend_done(&c->susp);
}

/* Cache-Control as GET /api/v1/assets/{id} answers it. */
static const char *
cache_control(lbd_request *r)
{
	/* behind a token: no shared cache may keep it */
	return lbd_auth_on(lbd_srv(r)) ?
	       "private, max-age=31536000, immutable" :
	       "public, max-age=31536000, immutable";
}

/* A PNG (png, len; taken) or, png NULL, a 304: ETag and Cache-Control. */
static enum MHD_Result
reply_png(lbd_request *r, unsigned status, unsigned char *png, size_t len,
	  const char *etag)
{
	struct MHD_Response *resp;

	resp = png != NULL ?
	       MHD_create_response_from_buffer(len, png, MHD_RESPMEM_MUST_FREE) :
	       MHD_create_response_from_buffer(0, NULL, MHD_RESPMEM_PERSISTENT);
	if (resp == NULL) {
		free(png);
		return MHD_NO;
	}
	if ((png != NULL &&
	     MHD_add_response_header(resp, MHD_HTTP_HEADER_CONTENT_TYPE,
				     "image/png") != MHD_YES) ||
	    MHD_add_response_header(resp, MHD_HTTP_HEADER_ETAG, etag) != MHD_YES ||
	    MHD_add_response_header(resp, MHD_HTTP_HEADER_CACHE_CONTROL,
				    cache_control(r)) != MHD_YES) {
		MHD_destroy_response(resp);
		return MHD_NO;
	}
	return lbd_reply(r, status, resp);
}

/* The job document that names the asset as an exemplar's normal map with
 * the query's conventions, parsed into c->spec (its own validation and
 * messages, "exemplar_guide.y: must be one of ..."). 0, or -1 with the
 * 400 bad_parameter answer. */
static int
parse_query(lbd_request *r, const char *id, cov_call *c, enum MHD_Result *ret)
{
	json_t *doc = json_pack("{s:s, s:s, s:s}", "exemplar", id, "normals", id,
				"exemplar_normals", id), *guide = json_object();
	lb_error err;
	int any = 0, rc;

	if (doc == NULL || guide == NULL) {
		json_decref(doc);
		json_decref(guide);
		*ret = lbd_reply_error(r, MHD_HTTP_SERVICE_UNAVAILABLE,
				       "out_of_memory", NULL, "out of memory");
		return -1;
	}
	for (size_t i = 0; i < sizeof conv_keys / sizeof conv_keys[0]; i++) {
		const char *v = lbd_query(r, conv_keys[i]);

		if (v == NULL)
			continue;
		json_object_set_new(guide, conv_keys[i], json_string(v));
		any = 1;
	}
	if (any)
		json_object_set_new(doc, "exemplar_guide", guide);
	else
		json_decref(guide);
	lb_error_clear(&err);
	rc = lb_job_from_json(doc, &c->spec, 1, NULL, NULL, &err);
	json_decref(doc);
	if (rc == 0)
		return 0;
	if (err.code == LB_ENOMEM) {
		*ret = lbd_api_reply_lb_error(r, 0, &err);
		return -1;
	}
	/* "exemplar_guide.y" is the query's "y" */
	{
		const char *dot = strchr(err.field, '.');

		*ret = lbd_reply_error(r, MHD_HTTP_BAD_REQUEST, "bad_parameter",
				       dot != NULL ? dot + 1 : NULL, "%s",
				       err.msg);
	}
	return -1;
}

/* The entity tag: the asset, the conventions as the spec holds them and
 * the daemon's version (the drawing is the code's). */
static int
make_etag(cov_call *c)
{
	char text[512], key[LBD_ASSET_ID_LEN + 1];
	int n = snprintf(text, sizeof text, "%s|%d|%d|%d|%d|%d|%s|%s",
			 c->spec.exemplar_normals, c->spec.ex_space,
			 c->spec.ex_flip_y, c->spec.ex_flip_z,
			 c->spec.ex_encoding, c->spec.ex_map_alpha,
			 c->spec.ex_layer, PACKAGE_VERSION);

	if (n < 0 || n >= (int)sizeof text)
		return -1;
	lbd_store_asset_id(text, (size_t)n, key);
	/* "sha256:" off: the tag is not an asset id */
	n = snprintf(c->etag, sizeof c->etag, "\"coverage-%.16s\"",
		     key + strlen("sha256:"));
	return n > 0 && n < (int)sizeof c->etag ? 0 : -1;
}

static enum MHD_Result
answer(lbd_request *r, cov_call *c)
{
	static const char *const retry[] = { MHD_HTTP_HEADER_RETRY_AFTER, "2",
					     NULL };
	unsigned char *png;

	if (lbd_suspend_was_refused(&c->susp)) {
		if (c->refusal.code == LB_ELIMIT)
			return lbd_reply_error_hdrs(r, 429, retry,
						    "too_many_uploads", NULL,
						    "%s", c->refusal.msg);
		return lbd_reply_error(r, MHD_HTTP_SERVICE_UNAVAILABLE,
				       "shutting_down", NULL, "%s",
				       c->refusal.msg);
	}
	if (c->png == NULL)
		return lbd_reply_error(r, c->status, c->code,
				       c->err.field[0] != '\0' ? c->err.field :
				       NULL, "%s", c->err.msg);
	png = c->png;
	c->png = NULL;	/* the response's now */
	return reply_png(r, MHD_HTTP_OK, png, c->len, c->etag);
}

enum MHD_Result
lbd_api_asset_coverage(lbd_request *r)
{
	lbd_server *srv = lbd_srv(r);
	const char *id = r->nparams > 0 ? r->params[0] : "";
	const char *inm = lbd_header(r, MHD_HTTP_HEADER_IF_NONE_MATCH);
	enum MHD_Result ret = MHD_NO;
	cov_call *c = r->priv;
	char path[4096];
	lb_error err;

	if (c != NULL && r->priv_free == cov_free)
		return answer(r, c);	/* resumed: the result is in */
	lb_error_clear(&err);
	if (lbd_store_asset_path(srv->store, id, path, sizeof path, &err) != 0)
		return lbd_reply_error(r, MHD_HTTP_NOT_FOUND, "no_such_asset",
				       NULL,
				       "no asset \"%.80s\": an asset id is sha256:<64 lowercase hex>",
				       id);
	/* another client's asset is answered as one that is not there */
	if (!lbd_store_asset_exists(srv->store, id) ||
	    !lbd_auth_may_read_asset(r, id))
		return lbd_reply_error(r, MHD_HTTP_NOT_FOUND, "no_such_asset",
				       NULL,
				       "no asset %s: upload it with POST /api/v1/assets",
				       id);
	if ((c = calloc(1, sizeof *c)) == NULL)
		return lbd_reply_error(r, MHD_HTTP_SERVICE_UNAVAILABLE,
				       "out_of_memory", NULL, "out of memory");
	lb_spec_init(&c->spec);
	c->srv = srv;
	if (parse_query(r, id, c, &ret) != 0) {
		cov_free(c);
		return ret;
	}
	if (make_etag(c) != 0) {
		cov_free(c);
		return lbd_reply_error(r, MHD_HTTP_INTERNAL_SERVER_ERROR,
				       "internal", NULL, "entity tag too long");
	}
	if (inm != NULL && lbd_etag_match(inm, c->etag)) {
		ret = reply_png(r, MHD_HTTP_NOT_MODIFIED, NULL, 0, c->etag);
		cov_free(c);
		return ret;
	}
	r->priv = c;
	r->priv_free = cov_free;
	if (srv->verifier == NULL) {	/* the unit tests' servers */
		cov_run(c, NULL);
		return answer(r, c);
	}
	c->vr.run = cov_run;
	c->vr.task.done = cov_done;
	c->vr.task.ctx = c;
	lbd_auth_client(r, c->vr.task.client, sizeof c->vr.task.client);
	lbd_suspend_begin(r, &c->susp);
	if (lbd_verifier_submit(srv->verifier, &c->vr, &c->refusal) < 0)
		lbd_suspend_refused(&c->susp);
	return MHD_YES;
}
