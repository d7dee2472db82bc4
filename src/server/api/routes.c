/* litblitd's route table: every endpoint of the API, the method it takes,
 * how its body is read, its handler, the query parameters it takes and
 * whether it needs a token. The first route whose method and pattern
 * match serves the request; HEAD is served wherever GET is. */
#include <config.h>

#include "server/api/api.h"
#include "server/http/http.h"

const lbd_route lbd_routes[] = {
	/* assets: content-addressed PNGs, uploaded once */
	{ .method = "POST", .pattern = "/api/v1/assets",
	  .body = LBD_BODY_RAW, .fn = lbd_api_asset_post,
	  .query = "purpose,layer" },
	{ .method = "GET", .pattern = "/api/v1/assets/{id}",
	  .fn = lbd_api_asset_get },
	/* what an exemplar's normal map shows, on a sphere */
	{ .method = "GET", .pattern = "/api/v1/assets/{id}/coverage.png",
	  .fn = lbd_api_asset_coverage,
	  .query = "space,y,z,encoding,alpha,layer" },

	/* jobs */
	{ .method = "POST", .pattern = "/api/v1/jobs",
	  .body = LBD_BODY_MULTIPART, .fn = lbd_api_jobs_post },
	{ .method = "GET", .pattern = "/api/v1/jobs", .fn = lbd_api_jobs_list,
	  .query = "status,limit,cursor" },
	{ .method = "POST", .pattern = "/api/v1/preview",
	  .body = LBD_BODY_MULTIPART, .fn = lbd_api_preview_post },
	{ .method = "GET", .pattern = "/api/v1/jobs/{id}",
	  .fn = lbd_api_job_get, .query = "wait" },
	{ .method = "DELETE", .pattern = "/api/v1/jobs/{id}",
	  .fn = lbd_api_job_delete },
	{ .method = "POST", .pattern = "/api/v1/jobs/{id}/cancel",
	  .fn = lbd_api_job_cancel },
	{ .method = "GET", .pattern = "/api/v1/jobs/{id}/events",
	  .fn = lbd_api_job_events, .query = "last_event_id" },

	/* frames */
	{ .method = "GET", .pattern = "/api/v1/jobs/{id}/frames/{n}.png",
	  .fn = lbd_api_frame_get, .query = "layer" },
	{ .method = "GET", .pattern = "/api/v1/jobs/{id}/frames.zip",
	  .fn = lbd_api_frames_zip },
	/* animations, encoded once on the worker pool */
	{ .method = "GET", .pattern = "/api/v1/jobs/{id}/animation.{format}",
	  .fn = lbd_api_export_get, .query = "layer,quality,background,wait" },

	/* operations: probes and the contract are public, metrics and info
	 * are not */
	{ .method = "GET", .pattern = "/healthz", .fn = lbd_api_healthz,
	  .public = 1 },
	{ .method = "GET", .pattern = "/readyz", .fn = lbd_api_readyz,
	  .public = 1 },
	{ .method = "GET", .pattern = "/metrics", .fn = lbd_api_metrics },
	{ .method = "GET", .pattern = "/api/v1/info", .fn = lbd_api_info },
	/* the API's contract (doc/openapi.yaml): public, so a client can
	 * learn the routes, and how to authenticate, before it has a token */
	{ .method = "GET", .pattern = "/api/v1/openapi.json",
	  .fn = lbd_api_openapi, .public = 1 },

	/* the browser form: public, so it loads before the user has typed
	 * a token (the form then sends it with every API call) */
	{ .method = "GET", .pattern = "/", .fn = lbd_api_static, .public = 1,
	  .query = "*" },
	{ .method = "GET", .pattern = "/{file}", .fn = lbd_api_static,
	  .public = 1, .query = "*" },

	{ .method = NULL }
};
