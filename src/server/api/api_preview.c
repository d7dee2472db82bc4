/* POST /api/v1/preview: one frame of a job document at a reduced size,
 * answered with the PNG itself. The request's connection is suspended
 * while the previewer renders (sched/preview.h) and resumed by it, so no
 * HTTP thread waits; the handler runs twice, to hand the request over
 * and to answer. */
#include <config.h>

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/preview.h"
#include "server/api/api.h"

typedef struct call {
	lbd_preview_req req;
	lbd_suspended susp;
	lb_error refusal;
} call;

static void
call_free(void *priv)
{
	call *c = priv;

	lb_spec_free(&c->req.spec);
	free(c->req.png);
	free(c);
}

/* From the previewer's thread: the result is in. */
static void
call_done(void *ctx)
{
	call *c = ctx;

	lbd_suspend_done(&c->susp);
}

/* The request's frame and size from doc {"job": ..., "frame": N,
 * "size": S} (no other field); 0, or -1 with the answer queued. */
static int
parse_fields(lbd_request *r, const json_t *doc, call *c, enum MHD_Result *ret)
{
	const char *key;
	json_t *v;

	json_object_foreach((json_t *)doc, key, v)
		if (strcmp(key, "job") != 0 && strcmp(key, "frame") != 0 &&
		    strcmp(key, "size") != 0) {
			*ret = lbd_api_reply_invalid_msg(r, key,
							 "%s: unknown field (job, frame, size)",
							 key);
			return -1;
		}
	c->req.frame = 0;
	c->req.size = LB_PREVIEW_DEFAULT_SIZE;
	if ((v = json_object_get(doc, "frame")) != NULL) {
		if (!json_is_integer(v) || json_integer_value(v) < 0 ||
		    json_integer_value(v) > 9999) {
			*ret = lbd_api_reply_invalid_msg(r, "frame",
							 "frame: must be an integer in 0..9999");
			return -1;
		}
		c->req.frame = (int)json_integer_value(v);
	}
	if ((v = json_object_get(doc, "size")) != NULL) {
		if (!json_is_integer(v) ||
		    json_integer_value(v) < LB_PREVIEW_MIN_SIZE ||
		    json_integer_value(v) > LB_PREVIEW_MAX_SIZE) {
			*ret = lbd_api_reply_invalid_msg(r, "size",
							 "size: must be an integer in %d..%d (the longer side in pixels)",
							 LB_PREVIEW_MIN_SIZE,
							 LB_PREVIEW_MAX_SIZE);
			return -1;
		}
		c->req.size = (int)json_integer_value(v);
	}
	return 0;
}

/* The request into c: JSON {"job": JOB, "frame": N, "size": S} with
 * asset ids, or multipart/form-data with that JSON as the "job" part and
 * the files as parts (stored as assets, as POST /api/v1/jobs does). 0, or
 * -1 with the answer queued. */
static int
parse(lbd_request *r, call *c, enum MHD_Result *ret)
{
	json_t *doc, *job = NULL;
	int rc = -1;

	if (lbd_content_type_is(r, "multipart/form-data")) {
		doc = lbd_api_multipart_job(r, "job", &c->req.spec, ret);
		if (doc == NULL)
			return -1;
	} else {
		doc = lbd_api_load_doc(r, r->body, r->body_len,
				       "the preview request", ret);
		if (doc == NULL)
			return -1;
		if (!json_is_object(doc)) {
			*ret = lbd_api_reply_invalid_msg(r, NULL,
							 "a preview request is an object: {\"job\": {...}, \"frame\": N, \"size\": S}");
			goto out;
		}
		if ((job = json_object_get(doc, "job")) == NULL) {
			*ret = lbd_api_reply_invalid_msg(r, "job",
							 "job: missing (a job document with asset ids, as for POST /api/v1/jobs)");
			goto out;
		}
	}
	if (parse_fields(r, doc, c, ret) < 0)
		goto out;
	if (job != NULL && !json_is_object(job)) {
		*ret = lbd_api_reply_invalid_msg(r, "job",
						 "job: must be a job document (an object)");
		goto out;
	}
	if (job != NULL && lbd_api_parse_job(r, job, NULL, &c->req.spec,
					     ret) < 0)
		goto out;
	if (c->req.frame >= c->req.spec.frames) {
		*ret = lbd_api_reply_invalid_msg(r, "frame",
						 "frame: %d is outside the job's frames 0..%d",
						 c->req.frame, c->req.spec.frames - 1);
		goto out;
	}
	rc = 0;
out:
	json_decref(doc);
	return rc;
}

/* 1 when err is a stored map's decode refusing what the map holds (its
 * vectors are no normals, a gray PNG, no such EXR layer): the file was
 * verified when it was stored, so its format is sound and its content
 * is not what the field needs: 422, as a submission answers it. */
static int
is_map_content(const lb_error *err)
{
	return err->code == LB_EFORMAT &&
	       (strcmp(err->field, "exemplar_normals") == 0 ||
		strcmp(err->field, "normals") == 0 ||
		strncmp(err->field, "normals[", 8) == 0);
}

static enum MHD_Result
answer(lbd_request *r, call *c)
{
	char timing[128], cache[8];
	const char *hdrs[] = {
		MHD_HTTP_HEADER_CACHE_CONTROL, "no-store",
		"Server-Timing", timing,
		"X-Litblit-Preview-Cache", cache,
		NULL
	};
	struct MHD_Response *resp;

	if (lbd_suspend_was_refused(&c->susp)) {
		static const char *const retry[] = {
			MHD_HTTP_HEADER_RETRY_AFTER, "1", NULL
		};

		if (c->refusal.code == LB_ELIMIT)
			return lbd_reply_error_hdrs(r, 429, retry,
						    "too_many_previews", NULL,
						    "%s", c->refusal.msg);
		return lbd_reply_error(r, MHD_HTTP_SERVICE_UNAVAILABLE,
				       "shutting_down", NULL, "%s",
				       c->refusal.msg);
	}
	if (!c->req.ok && is_map_content(&c->req.err))
		return lbd_api_reply_invalid(r, &c->req.err);
	if (!c->req.ok)
		return lbd_api_reply_lb_error(r, 0, &c->req.err);
	snprintf(timing, sizeof timing, "prepare;dur=%.1f, render;dur=%.1f",
		 c->req.prepare_s * 1e3, c->req.render_s * 1e3);
	snprintf(cache, sizeof cache, "%s", c->req.cached ? "hit" : "miss");
	resp = MHD_create_response_from_buffer(c->req.len, c->req.png,
					       MHD_RESPMEM_MUST_FREE);
	if (resp == NULL)
		return MHD_NO;
	c->req.png = NULL;	/* the response's now */
	if (MHD_add_response_header(resp, MHD_HTTP_HEADER_CONTENT_TYPE,
				    "image/png") != MHD_YES) {
		MHD_destroy_response(resp);
		return MHD_NO;
	}
	for (int i = 0; hdrs[i] != NULL; i += 2)
		if (MHD_add_response_header(resp, hdrs[i], hdrs[i + 1]) != MHD_YES) {
			MHD_destroy_response(resp);
			return MHD_NO;
		}
	return lbd_reply(r, MHD_HTTP_OK, resp);
}

enum MHD_Result
lbd_api_preview_post(lbd_request *r)
{
	lbd_server *srv = lbd_srv(r);
	enum MHD_Result ret = MHD_NO;
	call *c = r->priv;

	/* resumed: the result is in (r->priv may also hold the uploads'
	 * checks, lbd_api_multipart_job's, then the request starts again) */
	if (c != NULL && r->priv_free == call_free)
		return answer(r, c);
	if (!lbd_content_type_is(r, "application/json") &&
	    !lbd_content_type_is(r, "multipart/form-data"))
		return lbd_reply_error(r, MHD_HTTP_UNSUPPORTED_MEDIA_TYPE,
				       "unsupported_media_type", NULL,
				       "a preview request is application/json ({\"job\": {...}, \"frame\": N, \"size\": S}) or multipart/form-data (that JSON as the \"job\" part, the images as parts)");
	if ((c = calloc(1, sizeof *c)) == NULL)
		return lbd_reply_error(r, MHD_HTTP_SERVICE_UNAVAILABLE,
				       "out_of_memory", NULL, "out of memory");
	lb_spec_init(&c->req.spec);
	if (parse(r, c, &ret) < 0) {	/* answered, or suspended for checks */
		call_free(c);
		return ret;
	}
	if (r->priv != NULL && r->priv_free != NULL)
		r->priv_free(r->priv);	/* the uploads' checks, done with */
	r->priv = c;
	r->priv_free = call_free;
	c->req.task.done = call_done;
	c->req.task.ctx = c;
	lbd_suspend_begin(r, &c->susp);
	if (lbd_previewer_submit(srv->previewer, &c->req, &c->refusal) < 0)
		lbd_suspend_refused(&c->susp);
	return MHD_YES;
}
