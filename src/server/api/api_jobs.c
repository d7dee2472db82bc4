/* POST|GET /api/v1/jobs, GET|DELETE /api/v1/jobs/{id} and
 * POST /api/v1/jobs/{id}/cancel: job submission (a JSON job document whose
 * exemplar/normals are asset ids, or multipart/form-data with the images
 * as parts, whose parts api_multipart.c reads; the document is parsed by
 * api_parse.c) and the job's status. The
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

/* Validate `doc` into a spec, submit it and answer 202 with the status
 * document; every failure is answered here. `p`: a multipart request's
 * checked files, stored once the job is taken; NULL for JSON. */
static enum MHD_Result
submit_doc(lbd_request *r, const json_t *doc, lbd_parts *p)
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

static enum MHD_Result
post_multipart(lbd_request *r)
{
	enum MHD_Result ret = MHD_NO;
	json_t *doc = NULL;
	lbd_parts p;

	if (lbd_api_parts_collect(r, &p, &ret) == 0 &&
	    (doc = lbd_api_load_doc(r, p.job->data, p.job->len, "the job part",
				    &ret)) != NULL &&
	    lbd_api_parts_check(r, doc, &p, &ret) == 0 &&	/* 1: suspended */
	    lbd_api_parts_point(r, doc, &p, &ret) == 0)
		ret = submit_doc(r, doc, &p);
	json_decref(doc);
	lbd_api_parts_free(&p);
	return ret;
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
				       "a job is application/json (a job document with asset ids) or multipart/form-data (parts job, exemplar, exemplar_normals, normal, position); got %.80s",
				       lbd_header(r, MHD_HTTP_HEADER_CONTENT_TYPE) != NULL ?
				       lbd_header(r, MHD_HTTP_HEADER_CONTENT_TYPE) : "no Content-Type");
	doc = lbd_api_load_doc(r, r->body, r->body_len, "the job document", &ret);
	if (doc == NULL)
		return ret;
	ret = submit_doc(r, doc, NULL);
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
	char me[LBD_CLIENT_MAX];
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
	/* one's own jobs; an admin token's list has everyone's */
	doc = lbd_api_jobs_json_of(lbd_srv(r)->sched,
				   lbd_auth_scope(r, me, sizeof me),
				   st != NULL ? (int)filter : -1, (int)limit);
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
	json_t *doc;

	if (id == NULL)
		return no_such_job(r, r->params[0]);
	doc = lbd_api_job_json(lbd_srv(r)->sched, id);
	if (doc == NULL)
		return no_job_doc(r, id);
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
