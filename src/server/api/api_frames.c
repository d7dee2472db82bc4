/* GET /api/v1/jobs/{id}/frames/{n}.png?layer=... and
 * GET /api/v1/jobs/{id}/frames.zip: a rendered frame as soon as it is on
 * disk (frames never change once written, so they carry a strong ETag),
 * and every rendered frame of a job streamed as a zip (libarchive, PNGs
 * stored, not deflated again) without the archive ever being in memory. */
#include <config.h>

#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <archive.h>
#include <archive_entry.h>

#include "server/api/api.h"

#define ZIP_READ_CHUNK (64 * 1024)
/* What one step of the archive may produce at most: a chunk of file data
 * with an entry header, or the central directory (~100 bytes an entry). */
#define ZIP_OUT_MAX ((size_t)64 * 1024 * 1024)

static const char *const cache_frame = "private, max-age=86400, immutable";

void
lbd_api_layer_list(unsigned layers, char *buf, size_t cap)
{
	size_t n = 0;
	int l;

	buf[0] = '\0';
	for (l = 0; l < LB_NLAYERS; l++) {
		int w;

		if (!(layers & LB_LAYER_BIT(l)))
			continue;
		w = snprintf(buf + n, cap - n, "%s%s", n > 0 ? ", " : "",
			     lb_layer_name((lb_layer)l));
		if (w < 0 || (size_t)w >= cap - n)
			return;
		n += (size_t)w;
	}
}

/* A frame number as written in the path: decimal digits, no sign, no
 * leading zeros, in 0..frames-1. */
static int
parse_frame(const char *s, int frames, int *out)
{
	long v = 0;
	const char *p = s;

	if (*p == '\0' || (p[0] == '0' && p[1] != '\0'))
		return -1;
	for (; *p != '\0'; p++) {
		if (*p < '0' || *p > '9' || v >= frames)
			return -1;
		v = v * 10 + (*p - '0');
	}
	if (v >= frames)
		return -1;
	*out = (int)v;
	return 0;
}

void
lbd_api_job_file_name(lbd_request *r, const char *id, char *buf, size_t cap)
{
	json_t *doc = lbd_api_job_json(lbd_srv(r)->sched, id);
	const char *name = doc != NULL ?
		json_string_value(json_object_get(doc, "name")) : NULL;
	size_t i, n = 0;

	for (i = 0; name != NULL && name[i] != '\0' && n + 1 < cap; i++) {
		char c = name[i];

		if ((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') ||
		    (c >= '0' && c <= '9') || c == '-' || c == '_' ||
		    (c == '.' && n > 0))
			buf[n++] = c;
		else
			buf[n++] = '_';
	}
	buf[n] = '\0';
	if (n == 0)
		snprintf(buf, cap, "%s", id);
	json_decref(doc);
}

/* Rendered frames of the job as "done of total", for messages. */
static void
progress_text(lbd_request *r, const char *id, char *buf, size_t cap)
{
	json_t *doc = lbd_api_job_json(lbd_srv(r)->sched, id);
	json_t *p = json_object_get(doc, "progress");

	snprintf(buf, cap, "%" JSON_INTEGER_FORMAT " of %" JSON_INTEGER_FORMAT " done",
		 json_integer_value(json_object_get(p, "done")),
		 json_integer_value(json_object_get(p, "total")));
	json_decref(doc);
}

enum MHD_Result
lbd_api_frame_get(lbd_request *r)
{
	const char *id = r->params[0], *lname = lbd_query(r, "layer");
	char path[4096], etag[128], names[96], prog[64];
	lb_layer layer = LB_LAYER_FINAL;
	unsigned layers = 0;
	int frames = 0, f = 0, ready, fd;

	if (r->nparams < 2 || !lbd_store_job_id_valid(id) ||
	    !lbd_auth_may_see_job(r, id) ||
	    lbd_sched_job_layers(lbd_srv(r)->sched, id, &layers, &frames) != 0)
		return lbd_reply_error(r, MHD_HTTP_NOT_FOUND, "no_such_job",
				       NULL, "no job \"%.64s\"", id);
	if (lname != NULL && lb_layer_parse(lname, &layer) != 0) {
		char list[128];

		lb_enum_list(lb_enum_find("layers"), list, sizeof list);
		return lbd_reply_error(r, MHD_HTTP_BAD_REQUEST, "bad_parameter",
				       "layer", "layer: \"%.40s\" is not one of %s",
				       lname, list);
	}
	if (parse_frame(r->params[1], frames, &f) != 0)
		return lbd_reply_error(r, MHD_HTTP_NOT_FOUND, "no_such_frame",
				       NULL,
				       "no frame \"%.20s\" in job %s: its frames are 0..%d",
				       r->params[1], id, frames - 1);
	if (!(layers & LB_LAYER_BIT(layer))) {
		lbd_api_layer_list(layers, names, sizeof(names));
		return lbd_reply_error(r, MHD_HTTP_NOT_FOUND,
				       "layer_not_rendered", "layer",
				       "job %s does not render the %s layer; its layers are %s",
				       id, lb_layer_name(layer), names);
	}
	ready = lbd_sched_frame_ready(lbd_srv(r)->sched, id, f);
	if (ready < 0)
		return lbd_reply_error(r, MHD_HTTP_NOT_FOUND, "no_such_job",
				       NULL, "no job \"%.64s\"", id);
	if (ready == 0) {
		progress_text(r, id, prog, sizeof(prog));
		return lbd_reply_error(r, MHD_HTTP_NOT_FOUND, "frame_not_ready",
				       NULL,
				       "frame %d of job %s is not rendered yet (%s)",
				       f, id, prog);
	}
	if (lbd_store_frame_path(lbd_srv(r)->store, id, layer, f, path,
				 sizeof(path)) != 0 ||
	    snprintf(etag, sizeof(etag), "\"%s-%s-%d\"", id,
		     lb_layer_name(layer), f) >= (int)sizeof(etag))
		return lbd_reply_error(r, MHD_HTTP_INTERNAL_SERVER_ERROR,
				       "internal", NULL, "frame path too long");
	fd = open(path, O_RDONLY | O_CLOEXEC);
	if (fd < 0) {
		if (errno == ENOENT)	/* the job was deleted meanwhile */
			return lbd_reply_error(r, MHD_HTTP_NOT_FOUND,
					       "no_such_job", NULL,
					       "no job \"%.64s\"", id);
		return lbd_reply_error(r, MHD_HTTP_INTERNAL_SERVER_ERROR,
				       "store_failed", NULL,
				       "cannot open frame %d of job %s: %s", f,
				       id, LB_STRERROR(errno));
	}
	return lbd_api_reply_file(r, fd, "image/png", etag, cache_frame);
}

/* ---- frames.zip ---- */

/* One download: the frames that were rendered when it started, walked
 * file by file; the archive writes into `out`, the content reader hands
 * `out` to MHD and then asks for the next step. Owned by the response
 * (freed in zip_free, also when the client goes away). */
typedef struct zipstream {
	struct archive *a;
	lbd_store *store;
	char id[LBD_JOB_ID_LEN + 1];
	char prefix[LB_NAME_MAX + 1];
	int *frames;		/* ready frame numbers, ascending */
	int nframes;
	lb_layer layer[LB_NLAYERS];	/* the job's layers */
	int nlayers;
	size_t next;		/* next file: frame index * nlayers + layer */
	int fd;			/* the file being copied, or -1 */
	unsigned char *out;	/* archive bytes not yet given to MHD */
	size_t out_len, out_off, out_cap;
	int overflow;		/* the archive wrote more than ZIP_OUT_MAX */
	int closed, failed;
	int discard;		/* freeing: drop what the archive writes */
	unsigned char chunk[ZIP_READ_CHUNK];
} zipstream;

static la_ssize_t
zip_write_cb(struct archive *a, void *cls, const void *buf, size_t n)
{
	zipstream *z = cls;

	(void)a;
	if (z->discard)
		return (la_ssize_t)n;
	if (n > ZIP_OUT_MAX - z->out_len) {
		z->overflow = 1;
		return -1;
	}
	if (z->out_len + n > z->out_cap) {
		size_t cap = z->out_cap > 0 ? z->out_cap : 2 * ZIP_READ_CHUNK;
		unsigned char *p;

		while (cap < z->out_len + n)
			cap *= 2;
		p = realloc(z->out, cap);
		if (p == NULL)
			return -1;
		z->out = p;
		z->out_cap = cap;
	}
	memcpy(z->out + z->out_len, buf, n);
	z->out_len += n;
	return (la_ssize_t)n;
}

static void
zip_free(void *cls)
{
	zipstream *z = cls;

	if (z == NULL)
		return;
	if (z->a != NULL) {
		/* An unfinished archive (client gone, or a failed step):
		 * close it with its output dropped. archive_write_fail would
		 * skip the close, and older libarchive (3.6, Debian 12's)
		 * frees its output state only there: archive_write_fail +
		 * archive_write_free leak ~80 bytes per aborted download
		 * (libarchive issue #1568). */
		z->discard = 1;
		if (!z->closed)
			(void)archive_write_close(z->a);
		archive_write_free(z->a);
	}
	if (z->fd >= 0)
		close(z->fd);
	free(z->out);
	free(z->frames);
	free(z);
}

/* Start the next file's entry. 0, 1 when there is none left, -1. */
static int
zip_next_entry(zipstream *z)
{
	char path[4096], name[LB_NAME_MAX + 64];
	const char *base;
	struct archive_entry *e;
	struct stat st;
	int f, r;
	lb_layer l;

	if (z->next >= (size_t)z->nframes * (size_t)z->nlayers)
		return 1;
	f = z->frames[z->next / (size_t)z->nlayers];
	l = z->layer[z->next % (size_t)z->nlayers];
	z->next++;
	if (lbd_store_frame_path(z->store, z->id, l, f, path, sizeof(path)) != 0)
		return -1;
	z->fd = open(path, O_RDONLY | O_CLOEXEC);
	if (z->fd < 0) {
		lbd_log("frames.zip of job %s: cannot open %s: %s", z->id, path,
			LB_STRERROR(errno));
		return -1;
	}
	if (fstat(z->fd, &st) != 0)
		return -1;
	base = strrchr(path, '/');
	base = base != NULL ? base + 1 : path;
	if (snprintf(name, sizeof(name), "%s/%s", z->prefix, base) >=
	    (int)sizeof(name))
		return -1;
	e = archive_entry_new();
	if (e == NULL)
		return -1;
	archive_entry_set_pathname(e, name);
	archive_entry_set_filetype(e, AE_IFREG);
	archive_entry_set_perm(e, 0644);
	archive_entry_set_size(e, (la_int64_t)st.st_size);
	archive_entry_set_mtime(e, st.st_mtime, 0);
	r = archive_write_header(z->a, e);
	archive_entry_free(e);
	return r == ARCHIVE_OK ? 0 : -1;
}

/* Advance the archive by one step (some file data, the next entry's
 * header, or the central directory). 0, or -1 on failure. */
static int
zip_step(zipstream *z)
{
	ssize_t n;
	int r;

	if (z->fd >= 0) {
		n = read(z->fd, z->chunk, sizeof(z->chunk));
		if (n < 0) {
			if (errno == EINTR)
				return 0;
			return -1;
		}
		if (n > 0)
			return archive_write_data(z->a, z->chunk, (size_t)n) == n ?
			       0 : -1;
		close(z->fd);
		z->fd = -1;
		return archive_write_finish_entry(z->a) == ARCHIVE_OK ? 0 : -1;
	}
	r = zip_next_entry(z);
	if (r <= 0)
		return r;
	/* no file left: the central directory and the end record */
	if (archive_write_close(z->a) != ARCHIVE_OK)
		return -1;
	z->closed = 1;
	return 0;
}

static ssize_t
zip_read(void *cls, uint64_t pos, char *buf, size_t max)
{
	zipstream *z = cls;
	size_t n;

	(void)pos;
	while (z->out_off == z->out_len) {
		z->out_off = z->out_len = 0;
		if (z->failed)
			return MHD_CONTENT_READER_END_WITH_ERROR;
		if (z->closed)
			return MHD_CONTENT_READER_END_OF_STREAM;
		if (zip_step(z) != 0) {
			lbd_log("frames.zip of job %s failed: %s", z->id,
				z->overflow ? "archive step too large" :
				archive_error_string(z->a) != NULL ?
				archive_error_string(z->a) : "read error");
			z->failed = 1;
		}
	}
	n = z->out_len - z->out_off;
	if (n > max)
		n = max;
	memcpy(buf, z->out + z->out_off, n);
	z->out_off += n;
	return (ssize_t)n;
}

enum MHD_Result
lbd_api_frames_zip(lbd_request *r)
{
	const char *id = r->params[0];
	char disp[LB_NAME_MAX + 64];
	struct MHD_Response *resp;
	unsigned layers = 0;
	int frames = 0, f, l;
	zipstream *z;

	if (r->nparams < 1 || !lbd_store_job_id_valid(id) ||
	    !lbd_auth_may_see_job(r, id) ||
	    lbd_sched_job_layers(lbd_srv(r)->sched, id, &layers, &frames) != 0)
		return lbd_reply_error(r, MHD_HTTP_NOT_FOUND, "no_such_job",
				       NULL, "no job \"%.64s\"", id);
	z = calloc(1, sizeof(*z));
	if (z == NULL || frames <= 0 ||
	    (z->frames = calloc((size_t)frames, sizeof(int))) == NULL) {
		free(z);
		return lbd_reply_error(r, MHD_HTTP_SERVICE_UNAVAILABLE,
				       "out_of_memory", NULL,
				       "out of memory starting the download");
	}
	z->fd = -1;
	z->store = lbd_srv(r)->store;
	memcpy(z->id, id, sizeof(z->id));
	for (l = 0; l < LB_NLAYERS; l++)
		if (layers & LB_LAYER_BIT(l))
			z->layer[z->nlayers++] = (lb_layer)l;
	for (f = 0; f < frames; f++)
		if (lbd_sched_frame_ready(lbd_srv(r)->sched, id, f) == 1)
			z->frames[z->nframes++] = f;
	if (z->nframes == 0 || z->nlayers == 0) {
		char prog[64];

		zip_free(z);
		progress_text(r, id, prog, sizeof(prog));
		return lbd_reply_error(r, MHD_HTTP_NOT_FOUND, "no_frames", NULL,
				       "job %s has no rendered frame yet (%s)",
				       id, prog);
	}
	lbd_api_job_file_name(r, id, z->prefix, sizeof(z->prefix));
	z->a = archive_write_new();
	if (z->a == NULL ||
	    archive_write_set_format_zip(z->a) != ARCHIVE_OK ||
	    archive_write_zip_set_compression_store(z->a) != ARCHIVE_OK ||
	    /* no blocking: every write reaches zip_write_cb as it is made,
	     * and the end is not padded */
	    archive_write_set_bytes_per_block(z->a, 0) != ARCHIVE_OK ||
	    archive_write_open(z->a, z, NULL, zip_write_cb, NULL) != ARCHIVE_OK) {
		lbd_log("frames.zip of job %s: libarchive: %s", id,
			z->a != NULL && archive_error_string(z->a) != NULL ?
			archive_error_string(z->a) : "cannot start");
		zip_free(z);
		return lbd_reply_error(r, MHD_HTTP_INTERNAL_SERVER_ERROR,
				       "internal", NULL,
				       "cannot start the zip archive");
	}
	if (snprintf(disp, sizeof(disp), "attachment; filename=\"%s.zip\"",
		     z->prefix) >= (int)sizeof(disp)) {
		zip_free(z);
		return lbd_reply_error(r, MHD_HTTP_INTERNAL_SERVER_ERROR,
				       "internal", NULL, "job name too long");
	}
	resp = MHD_create_response_from_callback(MHD_SIZE_UNKNOWN,
						 ZIP_READ_CHUNK, zip_read, z,
						 zip_free);
	if (resp == NULL) {
		zip_free(z);
		return MHD_NO;
	}
	/* from here the response owns z: zip_free runs when it is destroyed */
	if (MHD_add_response_header(resp, MHD_HTTP_HEADER_CONTENT_TYPE,
				    "application/zip") != MHD_YES ||
	    MHD_add_response_header(resp, MHD_HTTP_HEADER_CONTENT_DISPOSITION,
				    disp) != MHD_YES ||
	    MHD_add_response_header(resp, MHD_HTTP_HEADER_CACHE_CONTROL,
				    "no-store") != MHD_YES) {
		MHD_destroy_response(resp);
		return MHD_NO;
	}
	return lbd_reply(r, MHD_HTTP_OK, resp);
}
