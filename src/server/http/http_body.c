/* Request bodies: raw uploads and multipart/form-data collected in
 * memory under the configured cap, 413 as early as it can be told. */
#include <config.h>

#include "server/http/http_int.h"

#include <errno.h>
#include <math.h>
#include <netdb.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "core/clock.h"

/* ---- request bodies ----------------------------------------------------- */

static size_t
body_limit(const lbd_request *r)
{
	return r->route->body == LBD_BODY_NONE ? NONE_BODY_MAX
					       : r->http->cfg->max_upload_bytes;
}

static void
body_too_large(lbd_request *r)
{
	size_t lim = body_limit(r);

	r->body_error = ST_TOO_LARGE;
	if (r->route->body == LBD_BODY_NONE)
		snprintf(r->body_msg, sizeof r->body_msg,
			 "%s %s takes no body; a body is larger than the limit of %zu bytes",
			 r->method, r->route->pattern, lim);
	else
		snprintf(r->body_msg, sizeof r->body_msg,
			 "body is larger than the limit of %zu bytes (max_upload_bytes)",
			 lim);
	/* stop holding what came so far */
	free(r->body);
	r->body = NULL;
	r->body_len = r->body_cap = 0;
}

/* Smallest power of two >= n (n > 0), at least 4 KiB; 0 on overflow. */
static size_t
grow_cap(size_t n)
{
	size_t c = 4096;

	while (c < n) {
		if (c > SIZE_MAX / 2)
			return 0;
		c *= 2;
	}
	return c;
}

/* Append to a buffer whose capacity is grow_cap(len): *data is
 * reallocated only when the power-of-two size class changes. */
static int
append(unsigned char **data, size_t *len, size_t *capp, const char *src,
       size_t n)
{
	size_t need = *len + n + 1;	/* +1: NUL after the data, for text */
	size_t cap = capp != NULL ? *capp : (*len > 0 ? grow_cap(*len + 1) : 0);

	if (need > cap) {
		size_t nc = grow_cap(need);
		unsigned char *p;

		if (nc == 0)
			return -1;
		p = realloc(*data, nc);
		if (p == NULL)
			return -1;
		*data = p;
		if (capp != NULL)
			*capp = nc;
	}
	memcpy(*data + *len, src, n);
	*len += n;
	(*data)[*len] = '\0';
	return 0;
}

static char *
dup_or_null(const char *s)
{
	return s != NULL ? strdup(s) : NULL;
}

static enum MHD_Result
on_part(void *cls, enum MHD_ValueKind kind, const char *key,
	const char *filename, const char *content_type,
	const char *transfer_encoding, const char *data, uint64_t off,
	size_t size)
{
	lbd_request *r = cls;
	lbd_part *p = r->nparts > 0 ? &r->parts[r->nparts - 1] : NULL;

	(void)kind;
	(void)transfer_encoding;
	if (r->body_error)
		return MHD_NO;
	if (key == NULL)
		key = "";
	/* a part starts at offset 0; an empty first call of the same part
	 * may precede its data */
	if (off == 0 && !(p != NULL && p->len == 0 && strcmp(p->name, key) == 0 &&
			  (p->filename == NULL) == (filename == NULL))) {
		if (r->nparts >= LBD_MAX_PARTS) {
			r->body_error = ST_TOO_LARGE;
			snprintf(r->body_msg, sizeof r->body_msg,
				 "multipart body has more than %d parts",
				 LBD_MAX_PARTS);
			return MHD_NO;
		}
		/* capacity is the power of two >= nparts: grow at 0, 1, 2, 4... */
		if ((r->nparts & (r->nparts - 1)) == 0) {
			size_t nc = r->nparts == 0 ? 1 : r->nparts * 2;
			lbd_part *np = realloc(r->parts, nc * sizeof *np);

			if (np == NULL)
				goto nomem;
			r->parts = np;
		}
		p = &r->parts[r->nparts];
		memset(p, 0, sizeof *p);
		r->nparts++;
		p->name = strdup(key);
		p->filename = dup_or_null(filename);
		p->content_type = dup_or_null(content_type);
		if (p->name == NULL || (filename != NULL && p->filename == NULL) ||
		    (content_type != NULL && p->content_type == NULL))
			goto nomem;
	}
	if (size > 0 && append(&p->data, &p->len, NULL, data, size) < 0)
		goto nomem;
	return MHD_YES;
nomem:
	r->body_error = MHD_HTTP_SERVICE_UNAVAILABLE;
	snprintf(r->body_msg, sizeof r->body_msg,
		 "out of memory while reading the multipart body");
	return MHD_NO;
}

static int
is_multipart(const char *ct)
{
	while (ct != NULL && (*ct == ' ' || *ct == '\t'))
		ct++;
	return ct != NULL && strncasecmp(ct, "multipart/form-data", 19) == 0;
}

/* First call of a request with a body: set up its reading. A body over
 * the limit is refused at once when the client waits for "100 Continue"
 * (it has sent nothing yet) or announces far too much (the connection
 * then closes lingering: the caller marks it); otherwise it is read and
 * dropped, so that the client, busy sending, reads the 413 rather than a
 * reset connection. 1 to go on, 0 when a response was queued (*ret). */
int
lbd_http_body_begin(lbd_request *r, int early, enum MHD_Result *ret)
{
	const char *cl = lbd_header(r, MHD_HTTP_HEADER_CONTENT_LENGTH);
	size_t lim = body_limit(r);
	unsigned long long n = 0;

	if (cl != NULL) {
		char *end;

		errno = 0;
		n = strtoull(cl, &end, 10);
		if (errno != 0 || n > lim) {
			body_too_large(r);
			if (!early && errno == 0 && n - lim <= DISCARD_MAX)
				return 1;
			*ret = lbd_reply_error(r, ST_TOO_LARGE, "too_large", NULL,
					       "%s", r->body_msg);
			return 0;
		}
	}
	if (r->route->body == LBD_BODY_MULTIPART &&
	    is_multipart(lbd_header(r, MHD_HTTP_HEADER_CONTENT_TYPE))) {
		r->pp = MHD_create_post_processor(r->conn, PP_BUFFER, on_part, r);
		if (r->pp == NULL) {
			*ret = lbd_reply_error(r, MHD_HTTP_BAD_REQUEST, "bad_request",
					       NULL,
					       "multipart/form-data without a usable boundary");
			return 0;
		}
	} else if (r->route->body != LBD_BODY_NONE && n > 0) {
		/* reserve what Content-Length announced, already checked */
		r->body_cap = grow_cap((size_t)n + 1);
		r->body = r->body_cap > 0 ? malloc(r->body_cap) : NULL;
		if (r->body == NULL)
			r->body_cap = 0;
	}
	return 1;
}

/* A piece of the body. Never queues a response (MHD allows that only
 * before or after the body); errors are kept in r->body_error. -1 when a
 * refused body has been drained as far as it is (DISCARD_MAX bytes past
 * the limit, DRAIN_S seconds): the caller answers at once. */
int
lbd_http_body_take(lbd_request *r, const char *data, size_t size)
{
	size_t lim = body_limit(r);

	r->body_total += size;
	if (r->body_error) {
		/* drain a bounded amount so the client, busy sending, reads
		 * the answer at the end of its body rather than a reset */
		double now = lb_clock_mono();

		if (r->t_refused == 0)
			r->t_refused = now;
		return (r->body_total <= lim ||
			r->body_total - lim <= DISCARD_MAX) &&
		       now - r->t_refused <= DRAIN_S ? 0 : -1;
	}
	if (r->body_total > lim) {
		body_too_large(r);
		if (r->pp != NULL) {
			MHD_destroy_post_processor(r->pp);
			r->pp = NULL;
		}
		return 0;
	}
	if (r->route->body == LBD_BODY_NONE)
		return 0;
	if (r->pp != NULL) {
		if (MHD_post_process(r->pp, data, size) != MHD_YES &&
		    !r->body_error) {
			r->body_error = MHD_HTTP_BAD_REQUEST;
			snprintf(r->body_msg, sizeof r->body_msg,
				 "malformed multipart/form-data body");
		}
		return 0;
	}
	if (append(&r->body, &r->body_len, &r->body_cap, data, size) < 0) {
		r->body_error = MHD_HTTP_SERVICE_UNAVAILABLE;
		snprintf(r->body_msg, sizeof r->body_msg,
			 "out of memory while reading the body");
		free(r->body);
		r->body = NULL;
		r->body_len = r->body_cap = 0;
	}
	return 0;
}

/* The body is complete: finish the post processor. */
void
lbd_http_body_end(lbd_request *r)
{
	if (r->pp == NULL)
		return;
	if (MHD_destroy_post_processor(r->pp) != MHD_YES && !r->body_error) {
		r->body_error = MHD_HTTP_BAD_REQUEST;
		snprintf(r->body_msg, sizeof r->body_msg,
			 "truncated or malformed multipart/form-data body");
	}
	r->pp = NULL;
}
