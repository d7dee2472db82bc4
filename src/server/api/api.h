/* litblitd's API: the daemon's state that every handler reaches, the
 * resource handlers (one file per resource) and the route table
 * (routes.c) that maps methods and paths to them. */
#ifndef LBD_API_H
#define LBD_API_H

#include <pthread.h>
#include <stdatomic.h>

#include "server/api/api_hooks.h"
#include "server/api/auth.h"
#include "server/http/http.h"
#include "server/sched/preview.h"
#include "server/sched/sched.h"
#include "server/sched/verify.h"
#include "server/store/store.h"
#include "server/store/store_idem.h"

typedef struct lbd_events lbd_events;	/* event streams (api_events.c) */
typedef struct lbd_checks lbd_checks;	/* uploads being checked (api_assets.c) */

/* Everything a handler may reach. One per daemon, filled by main (the
 * config, the tokens, the store, the scheduler); read-only once it
 * listens except for the HTTP layer's counters and the tokens, which
 * SIGHUP swaps (read them through auth.h under auth_lock). */
typedef struct lbd_waits lbd_waits;
typedef struct lbd_wait lbd_wait;

typedef struct lbd_server {
	lbd_config cfg;
	lbd_store *store;
	lbd_sched *sched;
	char **tokens;			/* NULL-terminated; NULL = no auth */
	char **admins;			/* the admin tokens' client names
					 * (lbd_auth_load), NULL-terminated */
	pthread_rwlock_t auth_lock;	/* tokens and admins (auth.c) */
	lbd_events *events;		/* open event streams (api_events.c) */
	lbd_previewer *previewer;	/* POST /api/v1/preview (api_preview.c) */
	lbd_verifier *verifier;		/* uploads' checks (api_assets.c) */
	lbd_waits *waits;		/* Prefer: wait (api_wait.c) */
	lbd_hooks *hooks;		/* webhooks (api_hooks.c); NULL: none */
	lbd_idem *idem;			/* Idempotency-Keys (api_idem.c); NULL:
					 * none kept, the header is refused */
	double started_at;		/* CLOCK_REALTIME seconds */
	lbd_http http;			/* the HTTP layer serving the routes */
	lbd_auth_guard guard;		/* failed authentications (auth.c) */
	int guard_ready;		/* guard and auth_lock made */
} lbd_server;

/* A request suspended while a pool's thread works for it
 * (api_suspend.c), in the handler's call state (r->priv): begin
 * suspends the connection (before the submit, so that the pool cannot
 * resume it first); the pool's `done` calls lbd_suspend_done, a refused
 * submit lbd_suspend_refused, both resume it; the handler, called again,
 * asks lbd_suspend_was_refused. */
typedef struct lbd_suspended {
	struct MHD_Connection *conn;
	atomic_int state;
} lbd_suspended;

enum {
	LBD_SUSPENDED_RUNNING = 1, LBD_SUSPENDED_DONE, LBD_SUSPENDED_REFUSED
};

void lbd_suspend_begin(lbd_request *r, lbd_suspended *s);
void lbd_suspend_refused(lbd_suspended *s);
void lbd_suspend_done(lbd_suspended *s);
int lbd_suspend_was_refused(lbd_suspended *s);

/* The server a request is for. */
static inline lbd_server *
lbd_srv(const lbd_request *r)
{
	return (lbd_server *)r->app;
}

/* server.c: serve the API over HTTP (lbd_http_start with the route table
 * and the event streams' hooks). 0, or -1 with err. */
int lbd_server_listen(lbd_server *srv, lb_error *err);

/* server.c: the port served (see lbd_http_port). */
int lbd_server_port(const lbd_server *srv);

/* server.c: stop serving, then stop the scheduler (waiting up to
 * stop_s seconds for the frames in progress), close the store, free
 * the tokens. Each part that is open is closed; a no-op on a zeroed
 * srv. */
void lbd_server_close(lbd_server *srv, int stop_s);

/* api_errors.c: answer an lb_error: its code gives the status (when
 * `status` is 0) and the API's error code (LB_EINVAL 422 "invalid_job",
 * LB_EFORMAT 400 "bad_request", LB_ELIMIT 413 "too_large", LB_ENOMEM 503
 * "out_of_memory", LB_EIO 500 "store_failed", LB_ENOSPACE 507
 * "insufficient_storage", others 500 "internal"; another status gets
 * its own name); 5xx answers are logged. */
enum MHD_Result lbd_api_reply_lb_error(lbd_request *r, unsigned status,
				       const lb_error *err);

/* api_errors.c: answer a job the daemon refuses (its document, its
 * limits): 422 with the table's code for LB_EINVAL ("invalid_job"),
 * whatever err's code, naming err's field (none when it is empty); the
 * same with a message of its own. */
enum MHD_Result lbd_api_reply_invalid(lbd_request *r, const lb_error *err);
enum MHD_Result lbd_api_reply_invalid_msg(lbd_request *r, const char *field,
					  const char *fmt, ...)
	__attribute__((format(printf, 3, 4)));

/* api_errors.c: answer lb_job_from_json's refusal: LB_ENOMEM as
 * lbd_api_reply_lb_error does, 422 "unknown_asset" when `unknown` (the
 * resolver found no such asset), else lbd_api_reply_invalid. */
enum MHD_Result lbd_api_reply_job_error(lbd_request *r, const lb_error *err,
					int unknown);

/* api_parse.c: parse a job document of r's body, answering 413
 * "too_large" over the job size limit, 400 "bad_json" (with jansson's
 * position) when it is not JSON; NULL when the reply has been queued
 * (*ret). `what` names the document in those messages. */
json_t *lbd_api_load_doc(lbd_request *r, const unsigned char *buf, size_t len,
			 const char *what, enum MHD_Result *ret);

typedef struct lbd_parts lbd_parts;

/* api_parse.c: a job document into spec (0), or -1 with the answer
 * queued (*ret, lbd_api_reply_job_error: 422 "invalid_job" /
 * "unknown_asset"). Its asset references are ids in the store r may
 * read; with `p` (a multipart request's checked parts, NULL for JSON)
 * also those parts' ids, and the messages speak of file names. */
int lbd_api_parse_job(lbd_request *r, const json_t *doc, const lbd_parts *p,
		      lb_spec *spec, enum MHD_Result *ret);

/* api_docs.c: the URL of frame f of job id into buf; its length, or -1
 * when it does not fit. */
int lbd_api_frame_url(const char *id, int f, char *buf, size_t cap);

/* api_docs.c: a job's status document (new reference, NULL out of
 * memory): {"id","name","status","progress":{"done","total"},
 * "created_at","started_at","finished_at","error","warnings","spec" (when
 * the view has it),"frames":[{"index","url"}]}, times RFC 3339 UTC or
 * null. */
json_t *lbd_api_job_doc(const lbd_job_view *v);

/* api_docs.c: the status document of job id, NULL when there is no such
 * job (or out of memory). */
json_t *lbd_api_job_json(lbd_sched *s, const char *id);

/* api_docs.c: the status document as GET /api/v1/jobs/{id} answers it:
 * lbd_api_job_json's with "outputs" (every layer's frame URL template and
 * frames done, the zip, the animations and whether each is made), every
 * URL absolute when public_url is set. NULL as lbd_api_job_json. */
json_t *lbd_api_job_status(lbd_server *srv, const char *id);

/* api_wait.c: Prefer: wait=N (or ?wait=N) on a job's status and an
 * animation. start/close_all/stop: the waits' timer, with the HTTP layer's
 * start, drain and stop. lbd_api_wait, in a handler that has looked
 * whether what it serves is `done` (the job ended, the file made): 0 to
 * answer now (done, no wait asked, the wait over, no room to wait); 1
 * suspended (*ret: return it; the handler is called again); 2 to look
 * again and call it again; -1 answered (*ret: 400 for a malformed wait).
 * `job_id` wakes it on the job's events; NULL: it looks four times a
 * second. lbd_api_waited: the N a request waited for, 0 when it did not. */
#define LBD_WAIT_MAX_S 60
int lbd_api_waits_start(lbd_server *srv, lb_error *err);
void lbd_api_waits_close_all(lbd_server *srv);
void lbd_api_waits_stop(lbd_server *srv);
int lbd_api_wait(lbd_request *r, const char *job_id, int done,
		 enum MHD_Result *ret);
int lbd_api_waited(const lbd_request *r);

/* api_idem.c: the Idempotency-Key of POST /api/v1/jobs. begin: 0 to go
 * on (no key, or the key claimed for r until it ends); -1 answered (*ret:
 * the first job again, 422 idempotency_key_reused, 409
 * idempotency_key_in_use, 400 for a malformed key). done: r made job
 * job_id, which the key now names for 24 hours. */
int lbd_api_idem_begin(lbd_request *r, enum MHD_Result *ret);
void lbd_api_idem_done(lbd_request *r, const char *job_id);

/* api_docs.c: all jobs newest first, filtered by status when `filter` >=
 * 0, at most `limit` (<= 0: all): {"jobs":[status documents without
 * "spec"]}; NULL out of memory. */
json_t *lbd_api_jobs_json(lbd_sched *s, int filter, int limit);
/* The same of `client`'s jobs only (NULL: everyone's). */
json_t *lbd_api_jobs_json_of(lbd_sched *s, const char *client, int filter,
			     int limit);
/* A page of it (lbd_sched_job_page): the jobs after `after` (NULL: from
 * the newest), at most `limit`; *next holds the last job's key when
 * others follow, else next->id is "". NULL out of memory. */
json_t *lbd_api_jobs_page_json(lbd_sched *s, const char *client, int filter,
			       int limit, const lbd_page_key *after,
			       lbd_page_key *next);

/* api_docs.c: a page key as the list's opaque cursor (the bits of its
 * time and its id in hex: 48 characters and a NUL in buf), and back: 0,
 * or -1 for text that is no cursor. */
void lbd_api_cursor_text(const lbd_page_key *k, char *buf, size_t cap);
int lbd_api_cursor_parse(const char *text, lbd_page_key *k);

/* api_docs.c: append to buf (at most cap bytes, NUL-terminated) the
 * Server-Sent Events text of the job's events with number > *last
 * ("progress" {"done","total"}, "frame" {"index","url"}, "done"
 * {"status","error","warnings"}), and advance *last. Returns the bytes
 * written; *ended is set once the "done" event has been delivered. */
size_t lbd_api_events_text(lbd_sched *s, lbd_sub *sub, uint64_t *last,
			   char *buf, size_t cap, int *ended);

/* routes.c: the route table, terminated by { NULL }. */
extern const lbd_route lbd_routes[];

/* api_assets.c: POST /api/v1/assets, GET|HEAD /api/v1/assets/{id} */
enum MHD_Result lbd_api_asset_post(lbd_request *r);
enum MHD_Result lbd_api_asset_get(lbd_request *r);

/* api_coverage.c: GET|HEAD /api/v1/assets/{id}/coverage.png, the normals
 * an exemplar's normal map shows on a 128 px sphere (?space, y, z,
 * encoding, alpha, layer: its exemplar_guide) */
enum MHD_Result lbd_api_asset_coverage(lbd_request *r);

/* api_jobs.c: POST|GET /api/v1/jobs, GET|DELETE /api/v1/jobs/{id},
 * POST /api/v1/jobs/{id}/cancel */
enum MHD_Result lbd_api_jobs_post(lbd_request *r);
enum MHD_Result lbd_api_preview_post(lbd_request *r);	/* api_preview.c */
enum MHD_Result lbd_api_jobs_list(lbd_request *r);
enum MHD_Result lbd_api_job_get(lbd_request *r);
enum MHD_Result lbd_api_job_delete(lbd_request *r);
enum MHD_Result lbd_api_job_cancel(lbd_request *r);

/* api_frames.c: GET /api/v1/jobs/{id}/frames/{n}.png?layer=...,
 * GET /api/v1/jobs/{id}/frames.zip */
enum MHD_Result lbd_api_frame_get(lbd_request *r);
enum MHD_Result lbd_api_frames_zip(lbd_request *r);
/* api_frames.c: the job's name made safe for a file name (letters,
 * digits, ".-_"), or its id when it has none; a set of layers as
 * "final, base, ..." for messages. */
void lbd_api_job_file_name(lbd_request *r, const char *id, char *buf,
			   size_t cap);
void lbd_api_layer_list(unsigned layers, char *buf, size_t cap);

/* api_export.c: GET /api/v1/jobs/{id}/animation.{format} */
enum MHD_Result lbd_api_export_get(lbd_request *r);

/* api_events.c: GET /api/v1/jobs/{id}/events (Server-Sent Events) */
enum MHD_Result lbd_api_job_events(lbd_request *r);

/* api_probes.c: GET /healthz, /readyz; api_metrics.c: GET /metrics;
 * api_info.c: GET /api/v1/info */
enum MHD_Result lbd_api_healthz(lbd_request *r);
enum MHD_Result lbd_api_readyz(lbd_request *r);
enum MHD_Result lbd_api_metrics(lbd_request *r);
enum MHD_Result lbd_api_info(lbd_request *r);

/* static.c: GET|HEAD / and /<file> from cfg.www_dir */
enum MHD_Result lbd_api_static(lbd_request *r);

/* api_openapi.c: GET|HEAD /api/v1/openapi.json (public), with ETag and
 * If-None-Match */
enum MHD_Result lbd_api_openapi(lbd_request *r);

/* openapi_json.c, made at build time from doc/openapi.yaml by
 * scripts/openapi2c.py: the OpenAPI description as compact UTF-8 JSON
 * (lbd_openapi_json_len bytes, NUL-terminated) and its strong entity tag
 * (quotes included). Static, read-only. */
extern const char lbd_openapi_json[];
extern const size_t lbd_openapi_json_len;
extern const char lbd_openapi_etag[];
/* The same with info.version "0", for server_tokens = off. */
extern const char lbd_openapi_anon_json[];
extern const size_t lbd_openapi_anon_json_len;
extern const char lbd_openapi_anon_etag[];

/* Helpers the api_*.c handlers share (additive; defined where noted). */

/* What storing an uploaded PNG produced. */
typedef struct lbd_asset {
	char id[LBD_ASSET_ID_LEN + 1];	/* "sha256:<64 hex>" */
	int created;			/* 1 new, 0 it already existed */
	int width, height, channels, bit_depth;
	int format;			/* lb_map_format: PNG or EXR */
	size_t bytes;
} lbd_asset;

/* api_assets.c: one upload to check (PNG or OpenEXR, told apart by its
 * magic number): the caller fills data/len (which must stay valid until
 * the request completes: r's body or parts), and `normals` when the file
 * is a normal map, which an EXR must then hold a layer for (`layer`, a
 * job's guide.layer, "" = the reader's choice: *.Normal, Normal, N,
 * R,G,B). The check fills the rest: rc 0 with `a` (its id too, nothing
 * stored), or -1 with err and the answer to give, status / code: 400
 * "bad_png" or "bad_exr", 413 "too_many_pixels", 413 "verify_timeout"
 * (its chunks took longer than verify_timeout to decode), 422
 * "no_normal_layer" (err names the layers it has), 503 "out_of_memory" or
 * "shutting_down". With `exn` (the exemplar's normal map; exn_spec holds
 * the job's exemplar_guide, owned by the item, lb_spec_free'd with it)
 * the file is also decoded as the render decodes it, off the HTTP
 * thread, and refused as it would be there (422 "invalid_job", field
 * exemplar_normals: its vectors are no normals), the verdict remembered
 * (verify.h) so that the same file and settings are decoded once. With
 * exn_stored as well the item is no upload but the stored asset `id` a
 * multipart job names as its exemplar_normals (the caller fills id; data
 * and len stay unset): only its content is checked, read from the store
 * on the pool (an asset that cannot be read is accepted: the job's
 * parser answers it). */
typedef struct lbd_check {
	const void *data;
	size_t len;
	int normals;
	char layer[LB_EXR_LAYER_MAX];
	int exn, exn_stored;
	lb_spec exn_spec;
	/* results */
	char id[LBD_ASSET_ID_LEN + 1];
	int checked, rc;
	lbd_asset a;
	unsigned status;
	const char *code;
	lb_error err;
} lbd_check;

/* api_assets.c: check r's n uploads `items` (malloc'd; taken) off the
 * HTTP thread. Those whose bytes are stored already (their SHA-256 id
 * exists) are checked at once from their header; the rest, in order up
 * to the first refused, by one check on the verification pool, under
 * verify_timeout, while r's connection is suspended. Uses r->priv, which
 * must be free on the first call. Returns 0 with *out = the checked
 * items (r's, valid until it completes; each item's rc says), 1 when r
 * was suspended (*ret = MHD_YES: the handler returns it and is called
 * again once the check is done, and calls this again with the same
 * items, which then returns 0), or -1 with the answer queued (*ret): 429
 * "too_many_uploads" with Retry-After when the pool is full, 503. */
int lbd_api_checks_run(lbd_request *r, lbd_check *items, size_t n,
		       lbd_check **out, enum MHD_Result *ret);

/* api_assets.c: store an upload lbd_api_checks_run accepted (sets
 * a->created): 507 "insufficient_storage" when the disk is full, 500
 * "store_failed". */
int lbd_api_put_image(lbd_server *srv, const void *data, size_t len,
		      lbd_asset *a, unsigned *status, const char **code,
		      lb_error *err);

/* api_assets.c: {"id","width","height","channels","bit_depth","bytes"}
 * (new reference, NULL when out of memory). */
json_t *lbd_api_asset_json(const lbd_asset *a);

/* api_multipart.c: a job sent as multipart/form-data. An uploaded file:
 * its part, the part's file name, the job field it is for and the asset
 * it was checked to be (stored once the job is accepted). */
typedef struct lbd_upload {
	const lbd_part *part;
	const char *filename;
	char field[48];		/* "exemplar", "exemplar_normals",
				 * "normals[i]", ... */
	char id[LBD_ASSET_ID_LEN + 1];
	lbd_asset a;
} lbd_upload;

/* A multipart body's parts: the "job" part, and in `all` (n uploads) the
 * exemplar (ex, or NULL), then its normal map (exn, or NULL), then nn
 * normal maps (nm), then np position passes (pos), in part order. */
struct lbd_parts {
	const lbd_part *job;
	lbd_upload *all, *ex, *exn, *nm, *pos;
	size_t nex, nexn, nn, np, n;
};

/* api_multipart.c, each 0 or -1 with the answer queued (*ret):
 * lbd_api_parts_collect sorts r's parts (one "job", at most one
 * "exemplar" and one "exemplar_normals", any "normal" and "position"
 * files; 400 bad_multipart
 * otherwise); lbd_api_parts_check checks the files as uploads are
 * (lbd_api_checks_run: nothing stored; the normal maps against job's
 * guide.layer, the exemplar's against its exemplar_guide.layer), and
 * returns 1 with *ret = MHD_YES when the request was
 * suspended for that (the handler returns, is called again once the
 * check is done and then runs the same calls again, which find the
 * results); lbd_api_parts_point points the job document (an
 * object; anything else is left to the parser) at them: an absent
 * exemplar, exemplar_normals, normals or guide.position takes them in
 * part order, a file name the part's asset id; lbd_api_parts_store stores them. Free with
 * lbd_api_parts_free, whatever happened. */
int lbd_api_parts_collect(lbd_request *r, lbd_parts *p, enum MHD_Result *ret);
int lbd_api_parts_check(lbd_request *r, const json_t *job, lbd_parts *p,
			enum MHD_Result *ret);
int lbd_api_parts_point(lbd_request *r, json_t *job, const lbd_parts *p,
			enum MHD_Result *ret);
int lbd_api_parts_store(lbd_request *r, lbd_parts *p, enum MHD_Result *ret);
void lbd_api_parts_free(lbd_parts *p);

/* api_parse.c: lb_job_from_json's resolver of asset references: an
 * asset id in the store, or one of `pending` (checked parts not stored
 * yet). It sets `unknown` when a reference was not one, so that the
 * answer says "unknown_asset" rather than "invalid_job"; an asset of
 * another client is answered exactly as one that does not exist. */
typedef struct lbd_resolve {
	lbd_store *store;
	int multipart;			/* the messages speak of file names */
	int unknown;
	const lbd_upload *pending;
	size_t npending;
	lbd_request *req;		/* set: a stored asset must be one req
					 * may read (lbd_auth_may_read_asset) */
} lbd_resolve;
int lbd_api_resolve_asset(void *ctx, const char *field, const char *ref,
			  char **out, lb_error *err);

/* api_multipart.c: a multipart request whose "job" part is a JSON object
 * holding the job document under `key`, with the images as parts
 * ("exemplar", "exemplar_normals", "normal", "position", as for
 * POST /api/v1/jobs): the job
 * document with the parts' asset ids into spec, the parts checked and,
 * once the job is valid, stored. Returns the job part's object (the
 * caller's reference), or NULL with the answer queued (*ret), or NULL
 * with r suspended while the files are checked (lbd_api_parts_check; *ret
 * = MHD_YES, r->priv taken: the caller keeps no state of its own in
 * r->priv before this returned a document). */
json_t *lbd_api_multipart_job(lbd_request *r, const char *key, lb_spec *spec,
			      enum MHD_Result *ret);

/* api_assets.c: lbd_reply_file of a stored file (fd is taken: closed on
 * every path), or 500 "store_failed" when it is not a readable regular
 * file. */
enum MHD_Result lbd_api_reply_file(lbd_request *r, int fd,
				   const char *content_type, const char *etag,
				   const char *cache_control);

/* api_events.c: the server's event-stream registry and heartbeat timer
 * (srv->events), made by lbd_http_start before MHD starts. 0, or -1 with
 * err. */
int lbd_api_events_start(lbd_server *srv, lb_error *err);

/* End every open event stream of srv (a suspended one is resumed and ends
 * at once) and answer new ones 503 "shutting_down" from then on.
 * lbd_http_stop must call it before MHD_stop_daemon, which aborts the
 * process while a connection is still suspended. */
void lbd_api_events_close_all(lbd_server *srv);

/* Join the timer and free the registry; after MHD_stop_daemon, when no
 * stream is left. */
void lbd_api_events_stop(lbd_server *srv);

#endif
