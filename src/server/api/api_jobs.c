/* POST|GET /api/v1/jobs, GET|DELETE /api/v1/jobs/{id} and
 * POST /api/v1/jobs/{id}/cancel: job submission (a JSON job document whose
 * exemplar/normals are asset ids, or multipart/form-data with the PNGs as
 * parts) and the job's status. The handlers never render and never wait
 * for a render; they read the scheduler's snapshots. */
#include <config.h>

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "io/job.h"
#include "server/api/api.h"
#include "server/api/auth.h"

/* The resolver's context: it accepts only asset ids present in the store
 * and remembers that a reference was unknown, so the reply can say so with
 * its own code. */
/* An uploaded file (multipart): its part, the part's file name, and the
 * asset it is checked to be (stored once the job is accepted). */
typedef struct upload {
	const lbd_part *part;
	const char *filename;
	char field[48];		/* "exemplar", "normals[i]", ... */
	char id[LBD_ASSET_ID_LEN + 1];
	lbd_asset a;
} upload;

typedef struct resolve_ctx {
	lbd_store *store;
	int multipart;
	int unknown;
	const upload *pending;	/* multipart: checked parts, not yet stored */
	size_t npending;
} resolve_ctx;

/* 1 if ref is the id of one of ctx's pending uploads. */
static int
is_pending(const resolve_ctx *ctx, const char *ref)
{
	for (size_t i = 0; i < ctx->npending; i++)
		if (strcmp(ctx->pending[i].id, ref) == 0)
			return 1;
	return 0;
}

static int
resolve_asset(void *vctx, const char *field, const char *ref, char **out,
	      lb_error *err)
{
	resolve_ctx *ctx = vctx;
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
	if (!is_pending(ctx, ref) && !lbd_store_asset_exists(ctx->store, ref)) {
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

/* The 429 answer carries Retry-After, so it is built here rather than by
 * lbd_reply_error. */
/* 429 for a submission the scheduler cannot take now: the queue is full
 * (no field), or the job's frames are over its client's quota. */
static enum MHD_Result
reply_queue_full(lbd_request *r, const lb_error *err)
{
	static const char *const hdrs[] = { MHD_HTTP_HEADER_RETRY_AFTER, "5",
					    NULL };

	if (err->field[0] != '\0')
		return lbd_reply_json_hdrs(r, 429,
			json_pack("{s:{s:s, s:s, s:s}}", "error", "code",
				  "quota_exceeded", "message", err->msg,
				  "field", err->field), hdrs);
	return lbd_reply_json_hdrs(r, 429,
		json_pack("{s:{s:s, s:s}}", "error", "code", "queue_full",
			  "message", err->msg), hdrs);
}

int
lbd_api_parse_job(lbd_request *r, const json_t *doc, lb_spec *spec,
		  enum MHD_Result *ret)
{
	resolve_ctx ctx = { lbd_srv(r)->store, 0, 0, NULL, 0 };
	lb_error err;

	lb_error_clear(&err);
	if (!json_is_object(doc)) {
		*ret = lbd_reply_error(r, 422, "invalid_job", "job", "job: must be a job document (an object)");
		return -1;
	}
	if (lb_job_from_json(doc, spec, 1, resolve_asset, &ctx, &err) == 0)
		return 0;
	if (err.code == LB_ENOMEM)
		*ret = lbd_api_reply_lb_error(r, 0, &err);
	else
		*ret = lbd_reply_error(r, 422, ctx.unknown ? "unknown_asset" :
				       "invalid_job", err.field[0] != '\0' ?
				       err.field : NULL, "%s", err.msg);
	return -1;
}

/* Validate `doc` into a spec, submit it and answer 202 with the status
 * document; every failure is answered here. */
static enum MHD_Result
submit_doc(lbd_request *r, const json_t *doc, int multipart, upload *ups,
	   size_t nups)
{
	resolve_ctx ctx = { lbd_srv(r)->store, multipart, 0, ups, nups };
	char id[LBD_JOB_ID_LEN + 1], location[96], client[LBD_CLIENT_MAX];
	lb_spec spec;
	lb_error err;
	json_t *status;

	lb_error_clear(&err);
	lbd_auth_client(r, client, sizeof client);
	if (lb_job_from_json(doc, &spec, 1, resolve_asset, &ctx, &err) != 0) {
		if (err.code == LB_ENOMEM)
			return lbd_api_reply_lb_error(r, 0, &err);
		return lbd_reply_error(r, 422,
				       ctx.unknown ? "unknown_asset" : "invalid_job",
				       err.field[0] != '\0' ? err.field : NULL,
				       "%s", err.msg);
	}
	/* the uploads are stored only for a job the daemon takes: its
	 * limits first, then the files */
	if (nups > 0 && lbd_sched_check(lbd_srv(r)->sched, &spec, &err) != 0) {
		lb_spec_free(&spec);
		return lbd_reply_error(r, 422, "invalid_job",
				       err.field[0] != '\0' ? err.field : NULL,
				       "%s", err.msg);
	}
	if (nups > 0 && lbd_sched_check_quota(lbd_srv(r)->sched, client,
					      spec.frames, &err) != 0) {
		lb_spec_free(&spec);
		return reply_queue_full(r, &err);
	}
	/* the cost budget, from the uploaded map's size (a stored one is
	 * checked by the submission) */
	for (size_t i = 0; i < nups && spec.n_normals > 0; i++)
		if (strcmp(ups[i].id, spec.normals[0]) == 0 &&
		    lbd_sched_check_cost(lbd_srv(r)->sched, &spec, ups[i].a.width,
					 ups[i].a.height, &err) != 0) {
			lb_spec_free(&spec);
			return lbd_reply_error(r, 422, "invalid_job", err.field,
					       "%s", err.msg);
		}
	for (size_t i = 0; i < nups; i++) {
		unsigned st = 0;
		const char *code = NULL;

		if (lbd_api_put_image(lbd_srv(r), ups[i].part->data,
				      ups[i].part->len, &ups[i].a, &st,
				      &code, &err) != 0) {
			lb_spec_free(&spec);
			return lbd_reply_error(r, st, code, ups[i].field,
					       "%s part (\"%.80s\"): %s",
					       ups[i].part->name,
					       ups[i].filename != NULL ? ups[i].filename : "",
					       err.msg);
		}
	}
	if (lbd_sched_submit(lbd_srv(r)->sched, client, &spec, id, &err) != 0) {
		lb_spec_free(&spec);
		if (err.code == LB_ELIMIT)
			return reply_queue_full(r, &err);
		if (err.code == LB_EINVAL)
			return lbd_reply_error(r, 422, "invalid_job",
					       err.field[0] != '\0' ? err.field : NULL,
					       "%s", err.msg);
		return lbd_api_reply_lb_error(r, 0, &err);
	}
	lb_spec_free(&spec);
	if (snprintf(location, sizeof(location), "/api/v1/jobs/%s", id) >=
	    (int)sizeof(location))
		return lbd_reply_error(r, MHD_HTTP_INTERNAL_SERVER_ERROR,
				       "internal", NULL, "job id too long");
	status = lbd_api_job_json(lbd_srv(r)->sched, id);
	{
		const char *hdrs[] = { MHD_HTTP_HEADER_LOCATION, location, NULL };

		return lbd_reply_json_hdrs(r, MHD_HTTP_ACCEPTED, status, hdrs);
	}
}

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


/* Replace a reference naming an uploaded file by that upload's asset id. */
static int
swap_ref(json_t *v, const upload *ups, size_t n)
{
	size_t i;

	if (!json_is_string(v))
		return 0;
	for (i = 0; i < n; i++)
		if (ups[i].filename != NULL &&
		    strcmp(json_string_value(v), ups[i].filename) == 0)
			return json_string_set(v, ups[i].id) == 0 ? 0 : -1;
	return 0;
}

/* Point parent[key] (normals, guide.position) at n uploads: absent, it
 * takes them in part order; a name of an uploaded file takes that upload's
 * id; anything else is left for the resolver to check as an asset id. */
static int
point_refs(json_t *parent, const char *key, const upload *ups, size_t n)
{
	json_t *v, *a;
	size_t i;

	if (n == 0)
		return 0;
	v = json_object_get(parent, key);
	if (v == NULL) {
		if (n == 1)
			return json_object_set_new(parent, key,
						   json_string(ups[0].id));
		a = json_array();
		if (a == NULL)
			return -1;
		for (i = 0; i < n; i++)
			if (json_array_append_new(a, json_string(ups[i].id)) != 0) {
				json_decref(a);
				return -1;
			}
		return json_object_set_new(parent, key, a);
	}
	if (json_is_array(v)) {
		for (i = 0; i < json_array_size(v); i++)
			if (swap_ref(json_array_get(v, i), ups, n) != 0)
				return -1;
		return 0;
	}
	return swap_ref(v, ups, n);
}

/* Point the document's exemplar, normals and guide.position at the
 * uploaded assets (point_refs). */
static int
point_doc(json_t *doc, const upload *ex, const upload *nm, size_t nn,
	  const upload *pos, size_t np)
{
	json_t *v, *guide;

	if (ex != NULL) {
		v = json_object_get(doc, "exemplar");
		if (v == NULL) {
			if (json_object_set_new(doc, "exemplar",
						json_string(ex->id)) != 0)
				return -1;
		} else if (swap_ref(v, ex, 1) != 0) {
			return -1;
		}
	}
	if (point_refs(doc, "normals", nm, nn) != 0)
		return -1;
	if (np == 0)
		return 0;
	guide = json_object_get(doc, "guide");
	if (guide == NULL) {
		guide = json_object();
		if (json_object_set_new(doc, "guide", guide) != 0)
			return -1;
	}
	/* not an object: left alone, the parser says what is wrong */
	return json_is_object(guide) ? point_refs(guide, "position", pos, np) : 0;
}

/* Check one uploaded part (lbd_api_check_image: nothing stored); answers
 * the error itself. */
static int
check_part(lbd_request *r, const lbd_part *p, const char *field,
	   upload *up, enum MHD_Result *ret)
{
	unsigned status = 0;
	const char *code = NULL;
	lb_error err;

	lb_error_clear(&err);
	if (lbd_api_check_image(lbd_srv(r), p->data, p->len, &up->a, &status,
				&code, &err) != 0) {
		*ret = lbd_reply_error(r, status, code, field,
				       "%s part (\"%.80s\"): %s", p->name,
				       p->filename != NULL ? p->filename : "",
				       err.msg);
		return -1;
	}
	up->part = p;
	up->filename = p->filename;
	snprintf(up->field, sizeof up->field, "%s", field);
	memcpy(up->id, up->a.id, sizeof(up->id));
	return 0;
}

/* A multipart body's files, checked (nothing stored yet): `all` holds the
 * exemplar (ex, or NULL), then nn normal maps (nm), then np position
 * passes (pos), in part order. */
typedef struct parts {
	const lbd_part *job;
	upload *all, *ex, *nm, *pos;
	size_t nex, nn, np;
} parts;

/* Sort r's parts: one "job", at most one "exemplar", "normal" and
 * "position" files. 0, or -1 with the 400 (503) answer queued; free
 * p->all either way. */
static int
collect_parts(lbd_request *r, parts *p, enum MHD_Result *ret)
{
	size_t i;

	memset(p, 0, sizeof *p);
	for (i = 0; i < r->nparts; i++) {
		const char *name = r->parts[i].name != NULL ? r->parts[i].name : "";

		if (strcmp(name, "job") == 0) {
			if (p->job != NULL) {
				*ret = lbd_reply_error(r, MHD_HTTP_BAD_REQUEST,
						       "bad_multipart", "job",
						       "more than one \"job\" part");
				return -1;
			}
			p->job = &r->parts[i];
		} else if (strcmp(name, "exemplar") == 0) {
			if (++p->nex > 1) {
				*ret = lbd_reply_error(r, MHD_HTTP_BAD_REQUEST,
						       "bad_multipart", "exemplar",
						       "more than one \"exemplar\" part: a job has one exemplar");
				return -1;
			}
		} else if (strcmp(name, "normal") == 0) {
			p->nn++;
		} else if (strcmp(name, "position") == 0) {
			p->np++;
		} else {
			*ret = lbd_reply_error(r, MHD_HTTP_BAD_REQUEST,
					       "bad_multipart", NULL,
					       "unknown part \"%.64s\": the parts are \"job\", \"exemplar\", \"normal\" and \"position\"",
					       name);
			return -1;
		}
	}
	if (p->job == NULL) {
		*ret = lbd_reply_error(r, MHD_HTTP_BAD_REQUEST, "bad_multipart",
				       "job",
				       "no \"job\" part: a multipart request needs the job document as a part named \"job\"");
		return -1;
	}
	p->all = calloc(p->nex + p->nn + p->np + 1, sizeof(*p->all));
	if (p->all == NULL) {
		*ret = lbd_reply_error(r, MHD_HTTP_SERVICE_UNAVAILABLE,
				       "out_of_memory", NULL,
				       "out of memory for %zu normal parts",
				       p->nn + p->np);
		return -1;
	}
	p->ex = p->nex > 0 ? p->all : NULL;
	p->nm = p->all + p->nex;
	p->pos = p->all + p->nex + p->nn;
	return 0;
}

/* Check p's files as uploads are checked (nothing stored): 0, or -1 with
 * the answer queued. */
static int
check_parts(lbd_request *r, parts *p, enum MHD_Result *ret)
{
	size_t k = 0, kp = 0;
	char field[48];

	for (size_t i = 0; i < r->nparts; i++) {
		const lbd_part *q = &r->parts[i];

		if (q->name == NULL)
			continue;
		if (strcmp(q->name, "exemplar") == 0) {
			if (check_part(r, q, "exemplar", p->ex, ret) != 0)
				return -1;
		} else if (strcmp(q->name, "normal") == 0) {
			if (snprintf(field, sizeof(field), "normals[%zu]", k) >=
			    (int)sizeof(field))
				field[0] = '\0';
			if (check_part(r, q, field, &p->nm[k], ret) != 0)
				return -1;
			k++;
		} else if (strcmp(q->name, "position") == 0) {
			snprintf(field, sizeof(field), "guide.position[%zu]", kp);
			if (check_part(r, q, field, &p->pos[kp], ret) != 0)
				return -1;
			kp++;
		}
	}
	return 0;
}

/* Point job (an object) at p's files: 0, or -1 with the 503 queued. */
static int
point_parts(lbd_request *r, json_t *job, const parts *p, enum MHD_Result *ret)
{
	/* not an object: left alone, the parser says what is wrong */
	if (json_is_object(job) &&
	    point_doc(job, p->ex, p->nm, p->nn, p->pos, p->np) != 0) {
		*ret = lbd_reply_error(r, MHD_HTTP_SERVICE_UNAVAILABLE,
				       "out_of_memory", NULL,
				       "out of memory editing the job document");
		return -1;
	}
	return 0;
}

static enum MHD_Result
post_multipart(lbd_request *r)
{
	enum MHD_Result ret = MHD_NO;
	json_t *doc = NULL;
	parts p;

	if (collect_parts(r, &p, &ret) == 0 &&
	    (doc = lbd_api_load_doc(r, p.job->data, p.job->len, "the job part",
				    &ret)) != NULL &&
	    check_parts(r, &p, &ret) == 0 && point_parts(r, doc, &p, &ret) == 0)
		ret = submit_doc(r, doc, 1, p.all, p.nex + p.nn + p.np);
	json_decref(doc);
	free(p.all);
	return ret;
}

json_t *
lbd_api_multipart_job(lbd_request *r, const char *key, lb_spec *spec,
		      enum MHD_Result *ret)
{
	json_t *doc = NULL, *job;
	parts p;
	resolve_ctx ctx = { lbd_srv(r)->store, 1, 0, NULL, 0 };
	lb_error err;
	size_t n;

	lb_error_clear(&err);
	if (collect_parts(r, &p, ret) != 0 ||
	    (doc = lbd_api_load_doc(r, p.job->data, p.job->len, "the job part",
				    ret)) == NULL || check_parts(r, &p, ret) != 0)
		goto fail;
	job = json_is_object(doc) ? json_object_get(doc, key) : NULL;
	if (job == NULL) {
		*ret = lbd_reply_error(r, 422, "invalid_job", key,
				       "%s: missing in the job part", key);
		goto fail;
	}
	if (point_parts(r, job, &p, ret) != 0)
		goto fail;
	ctx.pending = p.all;
	ctx.npending = n = p.nex + p.nn + p.np;
	if (lb_job_from_json(job, spec, 1, resolve_asset, &ctx, &err) != 0) {
		*ret = err.code == LB_ENOMEM ? lbd_api_reply_lb_error(r, 0, &err) :
		       lbd_reply_error(r, 422, ctx.unknown ? "unknown_asset" :
				       "invalid_job", err.field[0] != '\0' ?
				       err.field : NULL, "%s", err.msg);
		goto fail;
	}
	/* valid: the files are kept as assets */
	for (size_t i = 0; i < n; i++) {
		unsigned st = 0;
		const char *code = NULL;

		if (lbd_api_put_image(lbd_srv(r), p.all[i].part->data,
				      p.all[i].part->len, &p.all[i].a, &st,
				      &code, &err) != 0) {
			lb_spec_free(spec);
			*ret = lbd_reply_error(r, st, code, p.all[i].field,
					       "%s part: %s", p.all[i].part->name,
					       err.msg);
			goto fail;
		}
	}
	free(p.all);
	return doc;
fail:
	json_decref(doc);
	free(p.all);
	return NULL;
}

enum MHD_Result
lbd_api_jobs_post(lbd_request *r)
{
	enum MHD_Result ret = MHD_NO;
	json_t *doc;

	if (lbd_content_type_is(r, "multipart/form-data"))
		return post_multipart(r);
	if (!lbd_content_type_is(r, "application/json"))
		return lbd_reply_error(r, MHD_HTTP_UNSUPPORTED_MEDIA_TYPE,
				       "unsupported_media_type", NULL,
				       "a job is application/json (a job document with asset ids) or multipart/form-data (parts job, exemplar, normal); got %.80s",
				       lbd_header(r, MHD_HTTP_HEADER_CONTENT_TYPE) != NULL ?
				       lbd_header(r, MHD_HTTP_HEADER_CONTENT_TYPE) : "no Content-Type");
	doc = lbd_api_load_doc(r, r->body, r->body_len, "the job document", &ret);
	if (doc == NULL)
		return ret;
	ret = submit_doc(r, doc, 0, NULL, 0);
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

enum MHD_Result
lbd_api_jobs_list(lbd_request *r)
{
	const char *st = lbd_query(r, "status"), *lim = lbd_query(r, "limit");
	lbd_status filter = LBD_QUEUED;
	long limit = 100;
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
	doc = lbd_api_jobs_json(lbd_srv(r)->sched, st != NULL ? (int)filter : -1,
				  (int)limit);
	if (doc == NULL)
		return lbd_reply_error(r, MHD_HTTP_SERVICE_UNAVAILABLE,
				       "out_of_memory", NULL,
				       "out of memory listing the jobs");
	return lbd_reply_json(r, MHD_HTTP_OK, doc);
}

static enum MHD_Result
no_such_job(lbd_request *r, const char *id)
{
	return lbd_reply_error(r, MHD_HTTP_NOT_FOUND, "no_such_job", NULL,
			       "no job \"%.64s\"", id);
}

/* The job id of a /api/v1/jobs/{id}... route, or NULL if it cannot name a
 * job (then no lookup is made). */
static const char *
job_id(lbd_request *r)
{
	if (r->nparams < 1 || !lbd_store_job_id_valid(r->params[0]))
		return NULL;
	return r->params[0];
}

enum MHD_Result
lbd_api_job_get(lbd_request *r)
{
	const char *id = job_id(r);
	json_t *doc;

	if (id == NULL)
		return no_such_job(r, r->params[0]);
	doc = lbd_api_job_json(lbd_srv(r)->sched, id);
	if (doc == NULL)
		return no_such_job(r, id);
	return lbd_reply_json(r, MHD_HTTP_OK, doc);
}

enum MHD_Result
lbd_api_job_cancel(lbd_request *r)
{
	const char *id = job_id(r);
	json_t *doc;

	if (id == NULL || lbd_sched_cancel(lbd_srv(r)->sched, id) < 0)
		return no_such_job(r, r->params[0]);
	doc = lbd_api_job_json(lbd_srv(r)->sched, id);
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
