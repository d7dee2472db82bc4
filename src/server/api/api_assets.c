/* POST /api/v1/assets and GET|HEAD /api/v1/assets/{id}: content-addressed
 * PNG and OpenEXR uploads, checked from the header before anything is
 * allocated and decoded once so truncated data is refused, on the
 * verification pool (sched/verify.h) while the request is suspended, or
 * from the header alone when the same bytes are stored already; plus the
 * reply helpers the other api_*.c handlers share (api.h). */
#include <config.h>

#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>
#include <unistd.h>

#include "io/exr.h"
#include "io/map.h"
#include "io/png.h"
#include "server/api/api.h"
#include "server/sched/sched_assets.h"

#define MAX_ANCILLARY ((size_t)1 << 20)	/* PNG text and private chunks */

/* The reply to a refused image: 413 over a limit, 503 out of memory, 400
 * bad_png / bad_exr for what is not a valid file of its kind; 413
 * verify_timeout past the deadline, 503 shutting_down when the daemon
 * stopped the check. */
static int
refused(const lb_error *err, lb_map_format f, unsigned *status,
	const char **code)
{
	if (err->code == LB_ENOMEM) {
		*status = MHD_HTTP_SERVICE_UNAVAILABLE;
		*code = "out_of_memory";
	} else if (err->code == LB_ELIMIT &&
		   strncmp(err->field, "exr.", 4) == 0) {
		*status = 413;		/* chunks, channels or samples */
		*code = "exr_too_large";
	} else if (err->code == LB_ELIMIT) {
		*status = 413;
		*code = "too_many_pixels";
	} else if (err->code == LB_ECANCELED) {
		*status = MHD_HTTP_SERVICE_UNAVAILABLE;
		*code = "shutting_down";
	} else {
		*status = MHD_HTTP_BAD_REQUEST;
		*code = f == LB_MAP_EXR ? "bad_exr" : "bad_png";
	}
	return -1;
}

/* c's file is an EXR the normal-map reader can read (the layer it would
 * pick: guide.layer's, or *.Normal, Normal, N, R,G,B): 0, or -1 with the
 * 422 no_normal_layer answer naming the layers the file has. Header only. */
static int
check_normals(lbd_server *srv, lbd_check *c)
{
	lb_exr_info xi;
	const char **code = &c->code;

	if (!c->normals || lb_map_sniff(c->data, c->len) != LB_MAP_EXR)
		return 0;
	if (lb_exr_probe(c->data, c->len, srv->cfg.max_pixels,
			 c->layer[0] != '\0' ? c->layer : NULL, &xi,
			 &c->err) == 0)
		return 0;
	if (c->err.code == LB_EFORMAT && strcmp(c->err.field, "guide.layer") == 0) {
		c->status = 422;
		*code = "no_normal_layer";
		return -1;
	}
	return refused(&c->err, LB_MAP_EXR, &c->status, &c->code);
}

static void
fill_asset(lbd_check *c, lb_map_format f, int w, int h, int channels,
	   int bit_depth)
{
	lbd_asset *a = &c->a;

	memset(a, 0, sizeof *a);
	a->format = f == LB_MAP_EXR ? LB_MAP_EXR : LB_MAP_PNG;
	memcpy(a->id, c->id, sizeof a->id);
	a->width = w;
	a->height = h;
	a->channels = channels;
	a->bit_depth = bit_depth;
	a->bytes = c->len;
}

/* c's file as the exemplar's normal map (c->exn): decoded by its
 * exemplar_guide as the render decodes it (lb_map_decode_exemplar_guide),
 * unless the verdict on the same id and settings is remembered; `decode`
 * 0 (on the HTTP thread): the memo only. 0 accepted; -1 refused with the
 * answer (422 invalid_job for what the file holds, 503 out of memory);
 * 1 not remembered and not decoded. */
static int
check_exn(lbd_server *srv, lbd_check *c, int decode)
{
	unsigned char key[LBD_EXN_KEY_LEN];
	lb_guide *g;
	int rc;

	lbd_exn_memo_key(&c->exn_spec, c->id, key);
	if (!lbd_verifier_memo_get(srv->verifier, key, &rc, &c->err)) {
		if (!decode)
			return 1;
		g = lb_map_decode_exemplar_guide(c->data, c->len,
						 srv->cfg.max_pixels,
						 &c->exn_spec, &c->err);
		rc = g != NULL ? 0 : -1;
		lb_guide_free(g);
		if (lbd_exn_verdict(rc, &c->err))
			lbd_verifier_memo_put(srv->verifier, key, rc, &c->err);
	}
	if (rc == 0)
		return 0;
	if (c->err.code == LB_ENOMEM) {
		c->status = MHD_HTTP_SERVICE_UNAVAILABLE;
		c->code = "out_of_memory";
	} else {
		c->status = 422;
		c->code = "invalid_job";
	}
	return -1;
}

/* check_exn of the stored asset c->id (c->exn_stored), read from the
 * store here, on a verification thread. */
static int
check_exn_stored(lbd_server *srv, lbd_check *c)
{
	unsigned char *buf;
	size_t len;
	int rc;

	if (lbd_asset_bytes(srv->store, &srv->cfg, "exemplar_normals", c->id,
			    &buf, &len, &c->err) < 0) {
		lb_error_clear(&c->err);
		return 0;
	}
	c->data = buf;
	c->len = len;
	rc = check_exn(srv, c, 1);
	free(buf);
	c->data = NULL;
	c->len = 0;
	return rc;
}

/* The whole check of c's file, on a verification thread: the header's
 * limits first, then every chunk (EXR, polling `cancel`) or row (PNG)
 * decoded, then, for a normal map, its layer. */
static int
check_full(lbd_server *srv, lbd_check *c, const lb_cancel *cancel)
{
	lb_map_format f = lb_map_sniff(c->data, c->len);
	lb_png_info info;
	lb_exr_info xi;
	lb_error *err = &c->err;
	const char **code = &c->code;

	memset(&info, 0, sizeof info);
	if (f == LB_MAP_EXR) {
		if (lb_exr_verify_until(c->data, c->len, srv->cfg.max_pixels,
					cancel, &xi, err) != 0) {
			refused(err, f, &c->status, &c->code);
			if (err->code == LB_ECANCELED && lb_cancel_timed_out(cancel)) {
				c->status = 413;
				*code = "verify_timeout";
				lb_error_set(err, LB_ELIMIT, NULL,
					     "the file's chunks did not decode within verify_timeout (%d s): an EXR whose pixels take that long to check is refused; compress less or send smaller parts",
					     srv->cfg.verify_timeout_s);
			}
			return -1;
		}
		info.w = xi.w;
		info.h = xi.h;
		info.channels = xi.channels;
		info.bit_depth = xi.bit_depth;
	} else {
		if (lb_png_probe(c->data, c->len, srv->cfg.max_pixels, &info,
				 err) != 0)
			return refused(err, f, &c->status, &c->code);
		/* Every row decoded, none kept: proves the data is complete
		 * and not corrupt without holding the image (up to 256 MiB as
		 * floats). Bounded by max_pixels, so not polled. */
		if (lb_png_verify(c->data, c->len, srv->cfg.max_pixels, &info,
				  err) != 0)
			return refused(err, f, &c->status, &c->code);
		/* what is kept is the image: no payload after it, little
		 * beside it */
		if (lb_png_check_container(c->data, c->len, MAX_ANCILLARY,
					   err) != 0) {
			c->status = MHD_HTTP_BAD_REQUEST;
			*code = "bad_png";
			return -1;
		}
	}
	if (check_normals(srv, c) != 0)
		return -1;
	fill_asset(c, f, info.w, info.h, info.channels, info.bit_depth);
	return c->exn ? check_exn(srv, c, 1) : 0;
}

/* c's file is stored already (its id exists): it was checked in full
 * when it was stored, so only its header is read again (the limits of
 * today's config, the size for the answer) and, for a normal map, its
 * layer. On the HTTP thread: no chunk is decoded. */
static int
check_stored(lbd_server *srv, lbd_check *c)
{
	lb_map_format f = lb_map_sniff(c->data, c->len);
	lb_png_info info;
	lb_exr_info xi;

	memset(&info, 0, sizeof info);
	if (f == LB_MAP_EXR) {
		if (lb_exr_header(c->data, c->len, srv->cfg.max_pixels, &xi,
				  &c->err) != 0)
			return refused(&c->err, f, &c->status, &c->code);
		info.w = xi.w;
		info.h = xi.h;
		info.channels = xi.channels;
		info.bit_depth = xi.bit_depth;
	} else if (lb_png_probe(c->data, c->len, srv->cfg.max_pixels, &info,
				&c->err) != 0) {
		return refused(&c->err, f, &c->status, &c->code);
	}
	if (check_normals(srv, c) != 0)
		return -1;
	fill_asset(c, f, info.w, info.h, info.channels, info.bit_depth);
	return 0;
}

/* ---- a request's uploads checked on the verification pool ---- */

struct lbd_checks {
	lbd_verify_req vr;
	lbd_server *srv;
	lbd_suspended susp;
	lbd_check *items;
	size_t n;
	lb_error refusal;	/* the pool's */
};

/* Free n items and what they own. */
static void
items_free(lbd_check *items, size_t n)
{
	for (size_t i = 0; items != NULL && i < n; i++)
		if (items[i].exn)
			lb_spec_free(&items[i].exn_spec);
	free(items);
}

static void
checks_free(void *priv)
{
	lbd_checks *c = priv;

	items_free(c->items, c->n);
	free(c);
}

/* On a verification thread: every item not answered from the store, in
 * order, up to the first refused. */
static int
checks_run(void *ctx, const lb_cancel *cancel)
{
	lbd_checks *c = ctx;

	for (size_t i = 0; i < c->n; i++) {
		lbd_check *it = &c->items[i];

		if (it->checked)
			continue;
		lb_error_clear(&it->err);
		it->rc = it->exn_stored ? check_exn_stored(c->srv, it) :
			 check_full(c->srv, it, cancel);
		it->checked = 1;
		if (it->rc != 0)
			return -1;
	}
	return 0;
}

/* From the verification thread: the results are in. */
static void
checks_done(void *ctx)
{
	lbd_checks *c = ctx;

	lbd_suspend_done(&c->susp);
}

/* The answer to a request the pool did not take. */
static enum MHD_Result
reply_refusal(lbd_request *r, const lb_error *refusal)
{
	static const char *const retry[] = { MHD_HTTP_HEADER_RETRY_AFTER, "2",
					     NULL };

	if (refusal->code == LB_ELIMIT)
		return lbd_reply_error_hdrs(r, 429, retry, "too_many_uploads",
					    NULL, "%s", refusal->msg);
	return lbd_reply_error(r, MHD_HTTP_SERVICE_UNAVAILABLE,
			       "shutting_down", NULL, "%s", refusal->msg);
}

int
lbd_api_checks_run(lbd_request *r, lbd_check *items, size_t n,
		   lbd_check **out, enum MHD_Result *ret)
{
	lbd_server *srv = lbd_srv(r);
	lbd_checks *c = r->priv;
	size_t left = 0;

	if (c != NULL && r->priv_free == checks_free) {
		/* resumed: the results are in (or the pool refused) */
		items_free(items, n);
		if (lbd_suspend_was_refused(&c->susp)) {
			*ret = reply_refusal(r, &c->refusal);
			return -1;
		}
		*out = c->items;
		return 0;
	}
	if (r->priv != NULL) {	/* a handler's mistake, not the client's */
		items_free(items, n);
		*ret = lbd_reply_error(r, MHD_HTTP_INTERNAL_SERVER_ERROR,
				       "internal", NULL,
				       "the uploads cannot be checked: the request's state is taken");
		return -1;
	}
	if ((c = calloc(1, sizeof *c)) == NULL) {
		items_free(items, n);
		*ret = lbd_reply_error(r, MHD_HTTP_SERVICE_UNAVAILABLE,
				       "out_of_memory", NULL,
				       "out of memory checking the uploads");
		return -1;
	}
	c->srv = srv;
	c->items = items;
	c->n = n;
	r->priv = c;
	r->priv_free = checks_free;
	/* what is stored already is answered at once, from its header */
	for (size_t i = 0; i < n; i++) {
		lbd_check *it = &items[i];

		lb_error_clear(&it->err);
		if (it->exn_stored) {
			/* its verdict remembered, else read on the pool */
			it->rc = check_exn(srv, it, 0);
			if (it->rc == 1) {
				it->rc = 0;
				lb_error_clear(&it->err);
				left++;
				continue;
			}
			it->checked = 1;
			if (it->rc != 0)
				break;
			continue;
		}
		lbd_store_asset_id(it->data, it->len, it->id);
		if (lbd_store_asset_exists(srv->store, it->id)) {
			it->rc = check_stored(srv, it);
			/* an exemplar's normal map: its verdict remembered,
			 * else decoded on the pool (check_full) */
			if (it->rc == 0 && it->exn &&
			    (it->rc = check_exn(srv, it, 0)) == 1) {
				it->rc = 0;
				lb_error_clear(&it->err);
				left++;
				continue;
			}
			it->checked = 1;
			if (srv->verifier != NULL)
				lbd_verifier_count_stored(srv->verifier);
			if (it->rc != 0)
				break;	/* its refusal is the answer */
		} else {
			left++;
		}
	}
	for (size_t i = 0; i < n; i++)
		if (items[i].checked && items[i].rc != 0)
			left = 0;
	if (left == 0 || srv->verifier == NULL) {
		/* no pool (the unit tests' servers): checked here */
		if (left > 0)
			checks_run(c, NULL);
		*out = c->items;
		return 0;
	}
	c->vr.run = checks_run;
	c->vr.task.done = checks_done;
	c->vr.task.ctx = c;
	lbd_auth_client(r, c->vr.task.client, sizeof c->vr.task.client);
	lbd_suspend_begin(r, &c->susp);
	if (lbd_verifier_submit(srv->verifier, &c->vr, &c->refusal) < 0)
		lbd_suspend_refused(&c->susp);
	*ret = MHD_YES;
	return 1;
}

int
lbd_api_put_image(lbd_server *srv, const void *data, size_t len,
		  lbd_asset *a, unsigned *status, const char **code,
		  lb_error *err)
{
	/* room within max_store_bytes for a file not stored yet */
	if ((!lbd_store_asset_exists(srv->store, a->id) &&
	     lbd_sched_make_room(srv->sched, len, err) != 0) ||
	    lbd_store_put_asset(srv->store, data, len, a->id, &a->created,
				err) != 0) {
		/* a full disk is the operator's to fix and clears by itself
		 * when space is freed: 507, as WebDAV servers answer */
		if (err->code == LB_ENOSPACE) {
			*status = 507;
			*code = "insufficient_storage";
		} else {
			*status = MHD_HTTP_INTERNAL_SERVER_ERROR;
			*code = "store_failed";
		}
		lbd_log("storing an asset: %s", err->msg);
		return -1;
	}
	return 0;
}

json_t *
lbd_api_asset_json(const lbd_asset *a)
{
	return json_pack("{s:s, s:s, s:i, s:i, s:i, s:i, s:I}", "id", a->id,
			 "type", lb_map_mime((lb_map_format)a->format),
			 "width", a->width, "height", a->height,
			 "channels", a->channels, "bit_depth", a->bit_depth,
			 "bytes", (json_int_t)a->bytes);
}

enum MHD_Result
lbd_api_reply_file(lbd_request *r, int fd, const char *content_type,
		   const char *etag, const char *cache_control)
{
	struct stat st;

	if (fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
		int e = errno;

		close(fd);
		return lbd_reply_error(r, MHD_HTTP_INTERNAL_SERVER_ERROR,
				       "store_failed", NULL,
				       "cannot read a stored file: %s",
				       LB_STRERROR(e));
	}
	return lbd_reply_file(r, fd, (uint64_t)st.st_size, content_type,
			      etag, cache_control, NULL);
}

/* ?purpose= of POST /api/v1/assets into c: "normals" (with ?layer=, the
 * job's guide.layer) or "any"/absent. 0, or -1 with the 400 answer. */
static int
parse_purpose(lbd_request *r, lbd_check *c, enum MHD_Result *ret)
{
	const char *purpose = lbd_query(r, "purpose");
	const char *layer = lbd_query(r, "layer");

	if (purpose == NULL || strcmp(purpose, "any") == 0) {
		c->normals = 0;
	} else if (strcmp(purpose, "normals") == 0) {
		c->normals = 1;
	} else {
		*ret = lbd_reply_error(r, MHD_HTTP_BAD_REQUEST, "bad_parameter",
				       "purpose",
				       "purpose: \"%.64s\" is not one of normals, any",
				       purpose);
		return -1;
	}
	if (layer != NULL && layer[0] != '\0') {
		size_t n = strlen(layer);

		if (!c->normals || n >= sizeof c->layer) {
			*ret = lbd_reply_error(r, MHD_HTTP_BAD_REQUEST,
					       "bad_parameter", "layer",
					       "layer: %s", !c->normals ?
					       "only with purpose=normals (the EXR layer a job's guide.layer would name)" :
					       "longer than an EXR layer name may be");
			return -1;
		}
		memcpy(c->layer, layer, n + 1);
	}
	return 0;
}

enum MHD_Result
lbd_api_asset_post(lbd_request *r)
{
	enum MHD_Result ret = MHD_NO;
	lbd_check *c, *done = NULL;
	lbd_asset a;
	char location[128];
	json_t *doc;
	int rc;

	/* the type names the format; octet-stream leaves it to the magic */
	if (!lbd_content_type_is(r, "image/png") &&
	    !lbd_content_type_is(r, "image/x-exr") &&
	    !lbd_content_type_is(r, "application/octet-stream"))
		return lbd_reply_error(r, MHD_HTTP_UNSUPPORTED_MEDIA_TYPE,
				       "unsupported_media_type", NULL,
				       "an asset is a PNG or an OpenEXR file: send it with Content-Type: image/png, image/x-exr or application/octet-stream (got %s)",
				       lbd_header(r, MHD_HTTP_HEADER_CONTENT_TYPE) != NULL ?
				       lbd_header(r, MHD_HTTP_HEADER_CONTENT_TYPE) : "none");
	{
		lb_map_format f = lb_map_sniff(r->body, r->body_len);

		if ((lbd_content_type_is(r, "image/png") && f == LB_MAP_EXR) ||
		    (lbd_content_type_is(r, "image/x-exr") && f == LB_MAP_PNG))
			return lbd_reply_error(r, MHD_HTTP_BAD_REQUEST,
					       f == LB_MAP_EXR ? "bad_png" : "bad_exr",
					       NULL,
					       "the body is %s, but Content-Type says %s",
					       f == LB_MAP_EXR ? "an OpenEXR file" : "a PNG",
					       lbd_header(r, MHD_HTTP_HEADER_CONTENT_TYPE));
	}
	if ((c = calloc(1, sizeof *c)) == NULL)
		return lbd_reply_error(r, MHD_HTTP_SERVICE_UNAVAILABLE,
				       "out_of_memory", NULL, "out of memory");
	if (parse_purpose(r, c, &ret) != 0) {
		free(c);
		return ret;
	}
	/* the body stays the request's while it is suspended */
	c->data = r->body;
	c->len = r->body_len;
	rc = lbd_api_checks_run(r, c, 1, &done, &ret);
	if (rc != 0)
		return ret;	/* suspended, or refused */
	if (done[0].rc != 0)
		return lbd_reply_error(r, done[0].status, done[0].code,
				       done[0].normals && done[0].status == 422 ?
				       "purpose" : NULL, "%s", done[0].err.msg);
	a = done[0].a;
	lb_error_clear(&done[0].err);
	if (lbd_api_put_image(lbd_srv(r), r->body, r->body_len, &a,
			      &done[0].status, &done[0].code, &done[0].err) != 0)
		return lbd_reply_error(r, done[0].status, done[0].code, NULL,
				       "%s", done[0].err.msg);
	/* the same bytes are stored once; each uploader may read them */
	if (lbd_auth_claim_asset(r, a.id, &done[0].err) != 0)
		return lbd_api_reply_lb_error(r, 0, &done[0].err);
	if (snprintf(location, sizeof(location), "/api/v1/assets/%s", a.id) >=
	    (int)sizeof(location))
		return lbd_reply_error(r, MHD_HTTP_INTERNAL_SERVER_ERROR,
				       "internal", NULL, "asset id too long");
	doc = lbd_api_asset_json(&a);
	{
		const char *hdrs[] = { MHD_HTTP_HEADER_LOCATION, location, NULL };

		return lbd_reply_json_hdrs(r, a.created ? MHD_HTTP_CREATED :
					       MHD_HTTP_OK, doc, hdrs);
	}
}

enum MHD_Result
lbd_api_asset_get(lbd_request *r)
{
	const char *id = r->params[0];
	char path[4096], etag[LBD_ASSET_ID_LEN + 3];
	lb_error err;
	int fd;

	lb_error_clear(&err);
	if (r->nparams < 1 ||
	    lbd_store_asset_path(lbd_srv(r)->store, id, path, sizeof(path),
				 &err) != 0)
		return lbd_reply_error(r, MHD_HTTP_NOT_FOUND, "no_such_asset",
				       NULL,
				       "no asset \"%.80s\": an asset id is sha256:<64 lowercase hex>",
				       id);
	/* another client's asset is answered as one that is not there */
	if (!lbd_auth_may_read_asset(r, id))
		return lbd_reply_error(r, MHD_HTTP_NOT_FOUND, "no_such_asset",
				       NULL,
				       "no asset %s: upload it with POST /api/v1/assets",
				       id);
	fd = open(path, O_RDONLY | O_CLOEXEC);
	if (fd < 0) {
		if (errno == ENOENT)
			return lbd_reply_error(r, MHD_HTTP_NOT_FOUND,
					       "no_such_asset", NULL,
					       "no asset %s: upload it with POST /api/v1/assets",
					       id);
		return lbd_reply_error(r, MHD_HTTP_INTERNAL_SERVER_ERROR,
				       "store_failed", NULL,
				       "cannot open asset %s: %s", id,
				       LB_STRERROR(errno));
	}
	/* The id is the content's hash: the bytes behind it never change. */
	if (snprintf(etag, sizeof(etag), "\"%s\"", id) >= (int)sizeof(etag)) {
		close(fd);
		return lbd_reply_error(r, MHD_HTTP_NOT_FOUND, "no_such_asset",
				       NULL, "no asset \"%.80s\"", id);
	}
	{
		unsigned char magic[8] = { 0 };
		const char *type;

		/* served as what it is: the upload was checked to be one */
		type = pread(fd, magic, sizeof magic, 0) == (ssize_t)sizeof magic
		       ? lb_map_mime(lb_map_sniff(magic, sizeof magic)) : NULL;
		return lbd_api_reply_file(r, fd, type ? type : "application/octet-stream",
					  etag, lbd_auth_on(lbd_srv(r)) ?
					  /* behind a token: no shared cache may keep it */
					  "private, max-age=31536000, immutable" :
					  "public, max-age=31536000, immutable");
	}
}
