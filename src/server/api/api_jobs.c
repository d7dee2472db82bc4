/* POST|GET /api/v1/jobs, GET|DELETE /api/v1/jobs/{id} and
 * POST /api/v1/jobs/{id}/cancel: job submission (a JSON job document whose
 * exemplar/normals are asset ids, or multipart/form-data with the images
 * as parts, whose parts api_multipart.c reads; the document is parsed by
 * api_parse.c; a JSON job's exemplar_normals asset decoded on the
 * verification pool before the job is made, for what it holds) and the
 * job's status. The
 * handlers never render and never wait for a render; they read the
 * scheduler's snapshots. */
#include <config.h>

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "io/job.h"
#include "io/map.h"
#include "server/api/api.h"
#include "server/api/auth.h"
#include "server/sched/sched_assets.h"

/* 429 for a submission the scheduler cannot take now: the queue is full
 * (no field), or the job's frames are over its client's quota. */
static enum MHD_Result
reply_queue_full(lbd_request *r, const lb_error *err)
{
	static const char *const hdrs[] = { MHD_HTTP_HEADER_RETRY_AFTER, "5",
					    NULL };

	if (err->field[0] != '\0')
		return lbd_reply_error_hdrs(r, 429, hdrs, "quota_exceeded",
					    err->field, "%s", err->msg);
	return lbd_reply_error_hdrs(r, 429, hdrs, "queue_full", NULL, "%s",
				    err->msg);
}

/* ---- a JSON job's exemplar_normals decoded on the verification pool ---- */

/* The check of a JSON job's exemplar_normals asset, in r->priv while
 * the request is suspended: the job's spec (for its exemplar_guide and
 * the asset id) and the verdict. */
typedef struct exn_call {
	lbd_verify_req vr;
	lbd_server *srv;
	lbd_suspended susp;
	lb_spec spec;
	unsigned char key[LBD_EXN_KEY_LEN];
	int rc;
	lb_error err;
	lb_error refusal;	/* the pool's */
} exn_call;

static void
exn_free(void *priv)
{
	exn_call *c = priv;

	lb_spec_free(&c->spec);
	free(c);
}

/* The asset decoded as the worker decodes it (lbd_asset_bytes,
 * lb_map_decode_exemplar_guide) and the verdict remembered. On a
 * verification thread, or on the HTTP thread without a pool (the unit
 * tests' servers). An asset that cannot be read is not this check's to
 * answer: accepted here, the submission says what is wrong. */
static int
exn_run(void *ctx, const lb_cancel *cancel)
{
	exn_call *c = ctx;
	unsigned char *buf;
	size_t len;
	lb_guide *g;

	(void)cancel;	/* a decode bounded by max_pixels, as check_full's PNG */
	lb_error_clear(&c->err);
	c->rc = 0;
	if (lbd_asset_bytes(c->srv->store, &c->srv->cfg, "exemplar_normals",
			    c->spec.exemplar_normals, &buf, &len, &c->err) < 0) {
		lb_error_clear(&c->err);
		return 0;
	}
	g = lb_map_decode_exemplar_guide(buf, len, c->srv->cfg.max_pixels,
					 &c->spec, &c->err);
	free(buf);
	c->rc = g != NULL ? 0 : -1;
	lb_guide_free(g);
	if (lbd_exn_verdict(c->rc, &c->err))
		lbd_verifier_memo_put(c->srv->verifier, c->key, c->rc, &c->err);
	return c->rc;
}

static void
exn_done(void *ctx)
{
	exn_call *c = ctx;

	lbd_suspend_done(&c->susp);
}

/* A JSON job's exemplar_normals (an asset in the store) checked for what
 * it holds before the job is made, as a multipart part is (api.h,
 * lbd_check.exn): the verdict remembered for the asset and settings, or
 * the asset decoded on the verification pool while r is suspended.
 * 0: accepted (or nothing to check here: the submission's checks say
 * what is wrong with an asset that is not there); 1: suspended (*ret =
 * MHD_YES, spec taken: the handler is called again, submits the same
 * document again and finds the verdict); -1: answered (*ret: 422
 * invalid_job naming exemplar_normals, 429 / 503 when the pool cannot
 * take it). */
static int
check_exn_asset(lbd_request *r, lb_spec *spec, enum MHD_Result *ret)
{
	lbd_server *srv = lbd_srv(r);
	exn_call *c = r->priv;
	lb_error err;
	int rc;

	if (c != NULL && r->priv_free == exn_free) {
		/* resumed: the verdict is in (or the pool refused) */
		if (lbd_suspend_was_refused(&c->susp)) {
			static const char *const retry[] = {
				MHD_HTTP_HEADER_RETRY_AFTER, "2", NULL
			};

			*ret = c->refusal.code == LB_ELIMIT ?
			       lbd_reply_error_hdrs(r, 429, retry,
						    "too_many_uploads", NULL,
						    "%s", c->refusal.msg) :
			       lbd_reply_error(r, MHD_HTTP_SERVICE_UNAVAILABLE,
					       "shutting_down", NULL, "%s",
					       c->refusal.msg);
			return -1;
		}
		rc = c->rc;
		err = c->err;
	} else {
		unsigned char key[LBD_EXN_KEY_LEN];

		if (spec->exemplar_normals == NULL || r->priv != NULL ||
		    !lbd_store_asset_exists(srv->store, spec->exemplar_normals))
			return 0;
		lbd_exn_memo_key(spec, spec->exemplar_normals, key);
		lb_error_clear(&err);
		if (!lbd_verifier_memo_get(srv->verifier, key, &rc, &err)) {
			if ((c = calloc(1, sizeof *c)) == NULL) {
				*ret = lbd_reply_error(r, MHD_HTTP_SERVICE_UNAVAILABLE,
						       "out_of_memory", NULL,
						       "out of memory checking exemplar_normals");
				return -1;
			}
			c->srv = srv;
			c->spec = *spec;	/* taken */
			lb_spec_init(spec);
			memcpy(c->key, key, sizeof key);
			r->priv = c;
			r->priv_free = exn_free;
			if (srv->verifier == NULL) {
				rc = exn_run(c, NULL);
				err = c->err;
				/* the caller's spec back */
				*spec = c->spec;
				lb_spec_init(&c->spec);
			} else {
				c->vr.run = exn_run;
				c->vr.task.done = exn_done;
				c->vr.task.ctx = c;
				lbd_auth_client(r, c->vr.task.client,
						sizeof c->vr.task.client);
				lbd_suspend_begin(r, &c->susp);
				if (lbd_verifier_submit(srv->verifier, &c->vr,
							&c->refusal) < 0)
					lbd_suspend_refused(&c->susp);
				*ret = MHD_YES;
				return 1;
			}
		}
	}
	if (rc == 0)
		return 0;
	lbd_exn_name_asset(&err, spec->exemplar_normals);
	if (lbd_exn_verdict(rc, &err))
		*ret = lbd_api_reply_invalid(r, &err);
	else
		*ret = lbd_api_reply_lb_error(r, 0, &err);
	return -1;
}

/* Validate `doc` into a spec, submit it and answer 202 with the status
 * document; every failure is answered here. `p`: a multipart request's
 * checked files, stored once the job is taken; NULL for JSON. */
static enum MHD_Result
submit_doc(lbd_request *r, const json_t *doc, lbd_parts *p,
	   const lbd_hook_spec *hook)
{
	size_t nups = p != NULL ? p->n : 0;
	lbd_upload *ups = p != NULL ? p->all : NULL;
	char id[LBD_JOB_ID_LEN + 1], location[96], client[LBD_CLIENT_MAX];
	enum MHD_Result ret;
	lb_spec spec;
	lb_error err;
	json_t *status;

	lb_error_clear(&err);
	lbd_auth_client(r, client, sizeof client);
	if (lbd_api_parse_job(r, doc, p, &spec, &ret) != 0)
		return ret;
	/* a JSON job's exemplar normal map, for what it holds (a multipart
	 * part's was checked with the upload), after the limits and its
	 * header's checks (lbd_sched_submit makes them again: a few reads) */
	if (nups == 0 && spec.exemplar_normals != NULL) {
		int rc = lbd_sched_check(lbd_srv(r)->sched, &spec, &err);

		if (rc == 0)
			rc = lbd_sched_check_exn_header(lbd_srv(r)->sched, &spec,
							&err);

		if (rc != 0) {
			lb_spec_free(&spec);
			if (err.code == LB_EINVAL)
				return lbd_api_reply_invalid(r, &err);
			return lbd_api_reply_lb_error(r, 0, &err);
		}
		rc = check_exn_asset(r, &spec, &ret);
		if (rc != 0) {
			lb_spec_free(&spec);	/* taken when suspended */
			return ret;
		}
	}
	/* the uploads are stored only for a job the daemon takes: its
	 * limits first, then the files */
	if (nups > 0 && lbd_sched_check(lbd_srv(r)->sched, &spec, &err) != 0) {
		lb_spec_free(&spec);
		return lbd_api_reply_invalid(r, &err);
	}
	if (nups > 0 && lbd_sched_check_quota(lbd_srv(r)->sched, client,
					      spec.frames, &err) != 0) {
		lb_spec_free(&spec);
		return reply_queue_full(r, &err);
	}
	/* the cost budget, from the uploaded map 0's size and the uploaded
	 * exemplar's (the submission checks the stored maps, every one); an
	 * uploaded exemplar_normals against the exemplar's size */
	{
		int ew = 0, eh = 0;

		for (size_t i = 0; i < nups && spec.exemplar != NULL; i++)
			if (strcmp(ups[i].id, spec.exemplar) == 0) {
				ew = ups[i].a.width;
				eh = ups[i].a.height;
			}
		for (size_t i = 0; i < nups && spec.exemplar_normals != NULL; i++) {
			const lbd_asset *a = &ups[i].a;

			if (strcmp(ups[i].id, spec.exemplar_normals) == 0 &&
			    lbd_sched_check_exn(&spec, a->format == LB_MAP_PNG ?
						a->channels : 0, a->width,
						a->height, ew, eh, &err) != 0) {
				lb_spec_free(&spec);
				return lbd_api_reply_invalid(r, &err);
			}
		}
		for (size_t i = 0; i < nups && spec.n_normals > 0; i++)
			if (strcmp(ups[i].id, spec.normals[0]) == 0 &&
			    lbd_sched_check_cost(lbd_srv(r)->sched, &spec,
						 ups[i].a.width, ups[i].a.height,
						 ew, eh, &err) != 0) {
				lb_spec_free(&spec);
				return lbd_api_reply_invalid(r, &err);
			}
	}
	if (nups > 0 && lbd_api_parts_store(r, p, &ret) != 0) {
		lb_spec_free(&spec);
		return ret;
	}
	if (lbd_sched_submit(lbd_srv(r)->sched, client, &spec, id, &err) != 0) {
		lb_spec_free(&spec);
		if (err.code == LB_ELIMIT)
			return reply_queue_full(r, &err);
		if (err.code == LB_EINVAL)
			return lbd_api_reply_invalid(r, &err);
		return lbd_api_reply_lb_error(r, 0, &err);
	}
	lb_spec_free(&spec);
	lbd_hooks_watch(lbd_srv(r)->hooks, id, hook);
	lbd_api_idem_done(r, id);
	if (snprintf(location, sizeof(location), "/api/v1/jobs/%s", id) >=
	    (int)sizeof(location))
		return lbd_reply_error(r, MHD_HTTP_INTERNAL_SERVER_ERROR,
				       "internal", NULL, "job id too long");
	status = lbd_api_job_status(lbd_srv(r), id);
	{
		const char *hdrs[] = { MHD_HTTP_HEADER_LOCATION, location, NULL };

		return lbd_reply_json_hdrs(r, MHD_HTTP_ACCEPTED, status, hdrs);
	}
}

/* The job's webhook out of its document (api_hooks.h); 0, or -1 with
 * the 422 queued. */
static int
take_hook(lbd_request *r, json_t *doc, lbd_hook_spec *hook,
	  enum MHD_Result *ret)
{
	lb_error err;

	lb_error_clear(&err);
	if (lbd_hooks_take(lbd_srv(r), doc, hook, &err) == 0)
		return 0;
	*ret = lbd_api_reply_invalid(r, &err);
	return -1;
}

static enum MHD_Result
post_multipart(lbd_request *r)
{
	enum MHD_Result ret = MHD_NO;
	lbd_hook_spec hook;
	json_t *doc = NULL;
	lbd_parts p;

	if (lbd_api_parts_collect(r, &p, &ret) == 0 &&
	    (doc = lbd_api_load_doc(r, p.job->data, p.job->len, "the job part",
				    &ret)) != NULL &&
	    take_hook(r, doc, &hook, &ret) == 0 &&
	    lbd_api_parts_check(r, doc, &p, &ret) == 0 &&	/* 1: suspended */
	    lbd_api_parts_point(r, doc, &p, &ret) == 0)
		ret = submit_doc(r, doc, &p, &hook);
	json_decref(doc);
	lbd_api_parts_free(&p);
	return ret;
}

enum MHD_Result
lbd_api_jobs_post(lbd_request *r)
{
	enum MHD_Result ret = MHD_NO;
	lbd_hook_spec hook;
	json_t *doc;

	if (lbd_api_idem_begin(r, &ret) != 0)
		return ret;

	if (lbd_content_type_is(r, "multipart/form-data"))
		return post_multipart(r);
	if (!lbd_content_type_is(r, "application/json"))
		return lbd_reply_error(r, MHD_HTTP_UNSUPPORTED_MEDIA_TYPE,
				       "unsupported_media_type", NULL,
				       "a job is application/json (a job document with asset ids) or multipart/form-data (parts job, exemplar, exemplar_normals, normal, position); got %.80s",
				       lbd_header(r, MHD_HTTP_HEADER_CONTENT_TYPE) != NULL ?
				       lbd_header(r, MHD_HTTP_HEADER_CONTENT_TYPE) : "no Content-Type");
	doc = lbd_api_load_doc(r, r->body, r->body_len, "the job document", &ret);
	if (doc == NULL)
		return ret;
	if (take_hook(r, doc, &hook, &ret) == 0)
		ret = submit_doc(r, doc, NULL, &hook);
	json_decref(doc);
	return ret;
}

/* A decimal integer in lo..hi with nothing around it. */
static int
parse_int(const char *s, long lo, long hi, long *out)
{
	long v = 0;
	const char *p = s;

	if (*p == '\0' || (p[0] == '0' && p[1] != '\0'))
		return -1;
	for (; *p != '\0'; p++) {
		if (*p < '0' || *p > '9' || v > hi)
			return -1;
		v = v * 10 + (*p - '0');
	}
	if (v < lo || v > hi)
		return -1;
	*out = v;
	return 0;
}

/* The URL of the list's next page: this one's status filter and limit,
 * the cursor after its last job; `base` (public_url, "" = none) before. */
static int
next_page_url(const char *base, const char *st, long limit,
	      const lbd_page_key *next, char *buf, size_t cap)
{
	char cursor[16 + LBD_JOB_ID_LEN + 1];
	int n;

	lbd_api_cursor_text(next, cursor, sizeof cursor);
	n = snprintf(buf, cap, "%s/api/v1/jobs?%s%s%slimit=%ld&cursor=%s",
		     base, st != NULL ? "status=" : "", st != NULL ? st : "",
		     st != NULL ? "&" : "", limit, cursor);
	return n < 0 || (size_t)n >= cap ? -1 : 0;
}

enum MHD_Result
lbd_api_jobs_list(lbd_request *r)
{
	const char *st = lbd_query(r, "status"), *lim = lbd_query(r, "limit");
	const char *cur = lbd_query(r, "cursor");
	lbd_status filter = LBD_QUEUED;
	lbd_page_key after, next;
	long limit = 100;
	char me[LBD_CLIENT_MAX], url[700], link[720];
	json_t *doc;

	if (st != NULL && lbd_status_parse(st, &filter) != 0)
		return lbd_reply_error(r, MHD_HTTP_BAD_REQUEST, "bad_parameter",
				       "status",
				       "status: \"%.40s\" is not one of queued, running, succeeded, failed, canceled",
				       st);
	if (lim != NULL && parse_int(lim, 1, 1000, &limit) != 0)
		return lbd_reply_error(r, MHD_HTTP_BAD_REQUEST, "bad_parameter",
				       "limit",
				       "limit: \"%.40s\" is not an integer in 1..1000",
				       lim);
	if (cur != NULL && lbd_api_cursor_parse(cur, &after) != 0)
		return lbd_reply_error(r, MHD_HTTP_BAD_REQUEST, "bad_parameter",
				       "cursor",
				       "cursor: \"%.64s\" is not a cursor of this list (take the one in \"next\")",
				       cur);
	/* one's own jobs; an admin token's list has everyone's */
	doc = lbd_api_jobs_page_json(lbd_srv(r)->sched,
				     lbd_auth_scope(r, me, sizeof me),
				     st != NULL ? (int)filter : -1, (int)limit,
				     cur != NULL ? &after : NULL, &next);
	if (doc == NULL)
		return lbd_reply_error(r, MHD_HTTP_SERVICE_UNAVAILABLE,
				       "out_of_memory", NULL,
				       "out of memory listing the jobs");
	if (next.id[0] != '\0' &&
	    next_page_url(lbd_srv(r)->cfg.public_url, st, limit, &next, url,
			  sizeof url) == 0 &&
	    json_object_set_new(doc, "next", json_string(url)) == 0) {
		const char *hdrs[] = { "Link", link, NULL };

		snprintf(link, sizeof link, "<%s>; rel=\"next\"", url);
		return lbd_reply_json_hdrs(r, MHD_HTTP_OK, doc, hdrs);
	}
	return lbd_reply_json(r, MHD_HTTP_OK, doc);
}

static enum MHD_Result
no_such_job(lbd_request *r, const char *id)
{
	return lbd_reply_error(r, MHD_HTTP_NOT_FOUND, "no_such_job", NULL,
			       "no job \"%.64s\"", id);
}

/* No document for job id: 404 when there is no such job, 503 when there
 * is one but its document could not be made (a job never vanishes). */
static enum MHD_Result
no_job_doc(lbd_request *r, const char *id)
{
	unsigned layers;
	int frames;

	if (lbd_sched_job_layers(lbd_srv(r)->sched, id, &layers, &frames) != 0)
		return no_such_job(r, id);
	return lbd_reply_error(r, MHD_HTTP_SERVICE_UNAVAILABLE, "out_of_memory",
			       NULL, "out of memory making job %s's document",
			       id);
}

/* The job id of a /api/v1/jobs/{id}... route, or NULL if it cannot name a
 * job (then no lookup is made) or names one of another client (answered
 * as one that does not exist). */
static const char *
job_id(lbd_request *r)
{
	if (r->nparams < 1 || !lbd_store_job_id_valid(r->params[0]) ||
	    !lbd_auth_may_see_job(r, r->params[0]))
		return NULL;
	return r->params[0];
}

enum MHD_Result
lbd_api_job_get(lbd_request *r)
{
	const char *id = job_id(r);
	enum MHD_Result ret;
	char applied[32];
	const char *hdrs[] = { "Preference-Applied", applied, NULL };
	json_t *doc;
	int rc;

	if (id == NULL)
		return no_such_job(r, r->params[0]);
	/* Prefer: wait: until the job ends (api_wait.c) */
	for (;;) {
		const char *st;

		doc = lbd_api_job_status(lbd_srv(r), id);
		if (doc == NULL)
			return no_job_doc(r, id);
		st = json_string_value(json_object_get(doc, "status"));
		rc = lbd_api_wait(r, id, st == NULL ||
				  strcmp(st, "succeeded") == 0 ||
				  strcmp(st, "failed") == 0 ||
				  strcmp(st, "canceled") == 0 ||
				  strcmp(st, "deleting") == 0, &ret);
		if (rc != 2)
			break;
		json_decref(doc);
	}
	if (rc != 0) {
		json_decref(doc);
		return ret;
	}
	if (lbd_api_waited(r) > 0) {
		snprintf(applied, sizeof applied, "wait=%d", lbd_api_waited(r));
		return lbd_reply_json_hdrs(r, MHD_HTTP_OK, doc, hdrs);
	}
	return lbd_reply_json(r, MHD_HTTP_OK, doc);
}

enum MHD_Result
lbd_api_job_cancel(lbd_request *r)
{
	const char *id = job_id(r);
	json_t *doc;

	if (id == NULL || lbd_sched_cancel(lbd_srv(r)->sched, id) < 0)
		return no_such_job(r, r->params[0]);
	doc = lbd_api_job_status(lbd_srv(r), id);
	if (doc == NULL)	/* deleted in between */
		return no_such_job(r, id);
	return lbd_reply_json(r, MHD_HTTP_OK, doc);
}

enum MHD_Result
lbd_api_job_delete(lbd_request *r)
{
	const char *id = job_id(r);
	struct MHD_Response *resp;

	if (id == NULL || lbd_sched_delete(lbd_srv(r)->sched, id) != 0)
		return no_such_job(r, r->params[0]);
	resp = MHD_create_response_from_buffer(0, NULL, MHD_RESPMEM_PERSISTENT);
	if (resp == NULL)
		return MHD_NO;
	return lbd_reply(r, MHD_HTTP_NO_CONTENT, resp);
}
