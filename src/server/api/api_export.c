/* GET /api/v1/jobs/{id}/animation.{format}?layer=&quality=&background=:
 * a succeeded job's frames as an animated WebP, MP4, WebM or GIF. The
 * first request queues the encode on the worker pool (sched_export.c)
 * and is answered 202 with Retry-After, as are the requests while it
 * runs; once the file is made it is served like a frame: an ETag,
 * Content-Disposition, byte ranges for a player that seeks. Nothing is
 * encoded on an HTTP thread. */
#include <config.h>

#include <errno.h>
#include <fcntl.h>
#include <inttypes.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "server/api/api.h"
#include "server/api/auth.h"

/* Cached by the browser for a day; a changed file (made again after it
 * was trimmed) has another entity tag. */
static const char *const cache_export = "private, max-age=86400";

static enum MHD_Result
bad(lbd_request *r, const char *field, const char *fmt, ...)
	__attribute__((format(printf, 3, 4)));

/* 422 "invalid_export" naming the parameter. */
static enum MHD_Result
bad(lbd_request *r, const char *field, const char *fmt, ...)
{
	char msg[LB_ERROR_MSG_MAX];
	va_list ap;

	va_start(ap, fmt);
	if (vsnprintf(msg, sizeof msg, fmt, ap) < 0)
		msg[0] = '\0';
	va_end(ap);
	return lbd_reply_error(r, 422, "invalid_export", field, "%s", msg);
}

/* The query into req; -1 with the 422 queued (*ret). */
static int
parse_query(lbd_request *r, lbd_export_req *req, enum MHD_Result *ret)
{
	const char *layer = lbd_query(r, "layer");
	const char *quality = lbd_query(r, "quality");
	const char *bg = lbd_query(r, "background");
	lb_error err;

	lb_error_clear(&err);
	if (lb_anim_format_parse(r->params[1], &req->format, &err) < 0) {
		*ret = bad(r, "format",
			   "animation.%.20s: not an animation format (webp, mp4, webm, gif)",
			   r->params[1]);
		return -1;
	}
	req->layer = LB_LAYER_FINAL;
	if (layer != NULL && lb_layer_parse(layer, &req->layer) != 0) {
		char list[128];

		lb_enum_list(lb_enum_find("layers"), list, sizeof list);
		*ret = bad(r, "layer", "layer: \"%.40s\" is not one of %s",
			   layer, list);
		return -1;
	}
	req->quality = -1;
	if (quality != NULL) {
		char *end;
		long v;

		errno = 0;
		v = strtol(quality, &end, 10);
		if (quality[0] < '0' || quality[0] > '9' || *end != '\0' ||
		    errno != 0 || v > 100) {
			*ret = bad(r, "quality",
				   "quality: \"%.20s\" is not an integer in 0..100 (higher is better; leave it out for the format's default: lossless WebP)",
				   quality);
			return -1;
		}
		/* to the nearest multiple of 10: a few variants, not 101 */
		req->quality = (int)(v + 5) / 10 * 10;
	}
	memset(req->background, 255, sizeof req->background);
	if (bg != NULL && lb_anim_parse_background(bg, req->background) < 0) {
		*ret = bad(r, "background",
			   "background: \"%.20s\" is not a colour RRGGBB in hex (ffffff is white)",
			   bg);
		return -1;
	}
	return 0;
}

static enum MHD_Result
reply_pending(lbd_request *r, const char *id, const lbd_export_req *req,
	      const lbd_export *ex)
{
	static const char *const hdrs[] = { MHD_HTTP_HEADER_RETRY_AFTER, "1",
					    NULL };

	return lbd_reply_json_hdrs(r, MHD_HTTP_ACCEPTED,
		json_pack("{s:s, s:s, s:s, s:s}",
			  "status", ex->running ? "encoding" : "queued",
			  "job", id,
			  "format", lb_anim_format_name(req->format),
			  "layer", lb_layer_name(req->layer)), hdrs);
}

static enum MHD_Result
reply_error(lbd_request *r, const lb_error *err)
{
	static const char *const hdrs[] = { MHD_HTTP_HEADER_RETRY_AFTER, "2",
					    NULL };

	if (err->code == LB_EINVAL)
		return lbd_reply_error(r, 422, "invalid_export",
				       err->field[0] != '\0' ? err->field : NULL,
				       "%s", err->msg);
	if (err->code == LB_ELIMIT)
		return lbd_reply_error_hdrs(r, 429, hdrs, "too_many_exports",
					    NULL, "%s", err->msg);
	return lbd_api_reply_lb_error(r, 0, err);
}

static enum MHD_Result
serve(lbd_request *r, const char *id, const lbd_export_req *req,
      const lbd_export *ex)
{
	char etag[256], name[LB_NAME_MAX + 1], disp[LB_NAME_MAX + 96];
	const char *hdrs[] = { "Content-Disposition", disp, NULL };
	struct stat st;
	int fd = open(ex->path, O_RDONLY | O_CLOEXEC);

	if (fd < 0 && errno == ENOENT)	/* the job was deleted meanwhile */
		return lbd_reply_error(r, MHD_HTTP_NOT_FOUND, "no_such_job",
				       NULL, "no job \"%.64s\"", id);
	if (fd < 0 || fstat(fd, &st) != 0) {
		int e = errno;

		if (fd >= 0)
			close(fd);
		return lbd_reply_error(r, MHD_HTTP_INTERNAL_SERVER_ERROR,
				       "store_failed", NULL,
				       "cannot open the %s of job %s: %s",
				       lb_anim_format_name(req->format), id,
				       LB_STRERROR(e));
	}
	/* the file's identity: its name in the job, its size and time */
	snprintf(etag, sizeof etag, "\"%s-%.40s-%" PRIx64 "-%" PRIx64 "\"", id,
		 ex->name + strlen(LBD_EXPORT_PREFIX), (uint64_t)st.st_size,
		 (uint64_t)st.st_mtim.tv_sec * 1000000000u +
		 (uint64_t)st.st_mtim.tv_nsec);
	lbd_api_job_file_name(r, id, name, sizeof name);
	snprintf(disp, sizeof disp, "attachment; filename=\"%s-%s.%s\"", name,
		 lb_layer_name(req->layer), lb_anim_format_name(req->format));
	return lbd_reply_file(r, fd, (uint64_t)st.st_size,
			      lb_anim_mime(req->format), etag, cache_export,
			      hdrs);
}

enum MHD_Result
lbd_api_export_get(lbd_request *r)
{
	const char *id = r->params[0];
	lbd_export_req req;
	lbd_export ex;
	enum MHD_Result ret;
	char names[96];
	lb_error err;

	if (r->nparams < 2 || !lbd_store_job_id_valid(id) ||
	    !lbd_auth_may_see_job(r, id))
		return lbd_reply_error(r, MHD_HTTP_NOT_FOUND, "no_such_job",
				       NULL, "no job \"%.64s\"", id);
	if (parse_query(r, &req, &ret) < 0)
		return ret;
	lbd_auth_client(r, req.client, sizeof req.client);
	req.probe = strcmp(r->method, MHD_HTTP_METHOD_HEAD) == 0;
	/* Prefer: wait: until the file is made (api_wait.c) */
	for (;;) {
		int rc;

		lb_error_clear(&err);
		if (lbd_sched_export(lbd_srv(r)->sched, id, &req, &ex, &err) < 0)
			return reply_error(r, &err);
		rc = lbd_api_wait(r, NULL, ex.state != LBD_EXPORT_PENDING, &ret);
		if (rc == 0)
			break;
		if (rc != 2)
			return ret;
	}
	switch (ex.state) {
	case LBD_EXPORT_NO_JOB:
		break;
	case LBD_EXPORT_NOT_READY:
		if (ex.status == LBD_QUEUED || ex.status == LBD_RUNNING)
			return lbd_reply_error(r, MHD_HTTP_CONFLICT, "not_ready",
					       NULL,
					       "job %s is %s (%d of %d frames done): its animation can be made once it has succeeded",
					       id, lbd_status_name(ex.status),
					       ex.done, ex.total);
		return lbd_reply_error(r, MHD_HTTP_CONFLICT, "not_ready", NULL,
				       "job %s %s: only a job that succeeded has an animation",
				       id, lbd_status_name(ex.status));
	case LBD_EXPORT_NO_LAYER:
		lbd_api_layer_list(ex.layers, names, sizeof names);
		return lbd_reply_error(r, MHD_HTTP_CONFLICT,
				       "layer_not_rendered", "layer",
				       "job %s does not render the %s layer; its layers are %s",
				       id, lb_layer_name(req.layer), names);
	case LBD_EXPORT_PENDING:
		return reply_pending(r, id, &req, &ex);
	case LBD_EXPORT_FAILED:
		return lbd_reply_error(r, MHD_HTTP_INTERNAL_SERVER_ERROR,
				       "export_failed", NULL, "%s", ex.error);
	case LBD_EXPORT_READY:
		return serve(r, id, &req, &ex);
	case LBD_EXPORT_NOT_MADE:
		return lbd_reply_error(r, MHD_HTTP_NOT_FOUND, "not_made", NULL,
				       "the %s of job %s (%s layer) has not been made; a GET makes it (HEAD never does)",
				       lb_anim_format_name(req.format), id,
				       lb_layer_name(req.layer));
	}
	return lbd_reply_error(r, MHD_HTTP_NOT_FOUND, "no_such_job", NULL,
			       "no job \"%.64s\"", id);
}
