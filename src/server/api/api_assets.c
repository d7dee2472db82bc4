/* POST /api/v1/assets and GET|HEAD /api/v1/assets/{id}: content-addressed
 * PNG and OpenEXR uploads, checked from the header before anything is
 * allocated and decoded once so truncated data is refused; plus the reply
 * helpers the other api_*.c handlers share (api.h). */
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

#define MAX_ANCILLARY ((size_t)1 << 20)	/* PNG text and private chunks */

/* The reply to a refused image: 413 over a limit, 503 out of memory, 400
 * bad_png / bad_exr for what is not a valid file of its kind. */
static int
refused(const lb_error *err, lb_map_format f, unsigned *status,
	const char **code)
{
	if (err->code == LB_ENOMEM) {
		*status = MHD_HTTP_SERVICE_UNAVAILABLE;
		*code = "out_of_memory";
	} else if (err->code == LB_ELIMIT) {
		*status = 413;
		*code = "too_many_pixels";
	} else {
		*status = MHD_HTTP_BAD_REQUEST;
		*code = f == LB_MAP_EXR ? "bad_exr" : "bad_png";
	}
	return -1;
}

int
lbd_api_check_image(lbd_server *srv, const void *data, size_t len,
		    lbd_asset *out, unsigned *status, const char **code,
		    lb_error *err)
{
	lb_map_format f = lb_map_sniff(data, len);
	lb_png_info info;
	lb_exr_info xi;

	memset(&info, 0, sizeof info);
	if (f == LB_MAP_EXR) {
		/* the header's limits first, then every chunk decoded */
		if (lb_exr_verify(data, len, srv->cfg.max_pixels, &xi, err) != 0)
			return refused(err, f, status, code);
		info.w = xi.w;
		info.h = xi.h;
		info.channels = xi.channels;
		info.bit_depth = xi.bit_depth;
	} else {
		if (lb_png_probe(data, len, srv->cfg.max_pixels, &info, err) != 0)
			return refused(err, f, status, code);
		/* Every row decoded, none kept: proves the data is complete
		 * and not corrupt without holding the image (up to 256 MiB as
		 * floats). */
		if (lb_png_verify(data, len, srv->cfg.max_pixels, &info, err) != 0)
			return refused(err, f, status, code);
		/* what is kept is the image: no payload after it, little
		 * beside it */
		if (lb_png_check_container(data, len, MAX_ANCILLARY, err) != 0) {
			refused(err, f, status, code);
			*status = MHD_HTTP_BAD_REQUEST;
			*code = "bad_png";
			return -1;
		}
	}
	memset(out, 0, sizeof(*out));
	out->format = f == LB_MAP_EXR ? LB_MAP_EXR : LB_MAP_PNG;
	lbd_store_asset_id(data, len, out->id);
	out->width = info.w;
	out->height = info.h;
	out->channels = info.channels;
	out->bit_depth = info.bit_depth;
	out->bytes = len;
	return 0;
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

int
lbd_api_store_image(lbd_server *srv, const void *data, size_t len,
		    lbd_asset *out, unsigned *status, const char **code,
		    lb_error *err)
{
	if (lbd_api_check_image(srv, data, len, out, status, code, err) != 0)
		return -1;
	return lbd_api_put_image(srv, data, len, out, status, code, err);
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

enum MHD_Result
lbd_api_asset_post(lbd_request *r)
{
	unsigned status = 0;
	const char *code = NULL;
	lbd_asset a;
	lb_error err;
	char location[128];
	json_t *doc;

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
	lb_error_clear(&err);
	if (lbd_api_store_image(lbd_srv(r), r->body, r->body_len, &a, &status, &code,
				&err) != 0)
		return lbd_reply_error(r, status, code, NULL, "%s", err.msg);
	/* the same bytes are stored once; each uploader may read them */
	if (lbd_auth_claim_asset(r, a.id, &err) != 0)
		return lbd_api_reply_lb_error(r, 0, &err);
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
					  etag, lbd_srv(r)->tokens != NULL ?
					  /* behind a token: no shared cache may keep it */
					  "private, max-age=31536000, immutable" :
					  "public, max-age=31536000, immutable");
	}
}
