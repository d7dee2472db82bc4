/* Static files of cfg.www_dir at "/" (the browser form): one folder, no
 * listing, content type by extension, ETag revalidation. */
#include <config.h>

#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>
#include <unistd.h>

#include "server/api/api.h"

static const struct {
	const char *ext;
	const char *type;
} types[] = {
	{ ".html", "text/html; charset=utf-8" },
	{ ".htm", "text/html; charset=utf-8" },
	{ ".css", "text/css; charset=utf-8" },
	{ ".js", "text/javascript; charset=utf-8" },
	{ ".mjs", "text/javascript; charset=utf-8" },
	{ ".json", "application/json" },
	{ ".map", "application/json" },
	{ ".txt", "text/plain; charset=utf-8" },
	{ ".md", "text/markdown; charset=utf-8" },
	{ ".png", "image/png" },
	{ ".jpg", "image/jpeg" },
	{ ".jpeg", "image/jpeg" },
	{ ".gif", "image/gif" },
	{ ".webp", "image/webp" },
	{ ".svg", "image/svg+xml" },
	{ ".ico", "image/x-icon" },
	{ ".woff2", "font/woff2" },
	{ ".woff", "font/woff" },
	{ ".wasm", "application/wasm" },
};

static const char *
content_type(const char *name)
{
	const char *dot = strrchr(name, '.');
	size_t i;

	if (dot != NULL)
		for (i = 0; i < sizeof types / sizeof types[0]; i++)
			if (strcasecmp(dot, types[i].ext) == 0)
				return types[i].type;
	return "application/octet-stream";
}

/* A name is served only when it is one plain file name: no "..", no
 * hidden files, no control bytes, no backslashes. The route's capture
 * already excludes '/' and the URL decoder never yields a NUL. */
static int
name_ok(const char *name)
{
	const unsigned char *p;

	if (name[0] == '\0' || name[0] == '.' || strstr(name, "..") != NULL)
		return 0;
	for (p = (const unsigned char *)name; *p != '\0'; p++)
		if (*p < 0x20 || *p == 0x7f || *p == '\\' || *p == '/')
			return 0;
	return 1;
}

static enum MHD_Result
not_found(lbd_request *r)
{
	return lbd_reply_error(r, MHD_HTTP_NOT_FOUND, "not_found", NULL,
			       "no such file: %s", r->url);
}

/* HTML pages get a strict Content-Security-Policy and may not be framed */
static const char *const html_headers[] = {
	"Content-Security-Policy",
	"default-src 'self'; img-src 'self' blob: data:; "
	"object-src 'none'; base-uri 'none'; "
	"frame-ancestors 'none'; form-action 'self'",
	"X-Frame-Options", "DENY",
	"Referrer-Policy", "no-referrer",
	NULL
};

enum MHD_Result
lbd_api_static(lbd_request *r)
{
	const char *name = r->nparams > 0 ? r->params[0] : "index.html";
	const char *type;
	char path[PATH_MAX], etag[64];
	struct stat st;
	int fd;

	if (!name_ok(name))
		return not_found(r);
	if (snprintf(path, sizeof path, "%s/%s", lbd_srv(r)->cfg.www_dir, name) >=
	    (int)sizeof path)
		return not_found(r);
	fd = open(path, O_RDONLY | O_CLOEXEC | O_NOCTTY | O_NONBLOCK);
	if (fd < 0) {
		if (errno != ENOENT && errno != ENOTDIR)
			lbd_log("static: %s: %s", path, LB_STRERROR(errno));
		return not_found(r);
	}
	if (fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
		close(fd);
		return not_found(r);
	}
	type = content_type(name);
	snprintf(etag, sizeof etag, "\"%llx-%llx\"",
		 (unsigned long long)st.st_size,
		 (unsigned long long)st.st_mtim.tv_sec * 1000000000ull +
		 (unsigned long long)st.st_mtim.tv_nsec);
	/* always revalidate: an upgrade replaces the files in place */
	return lbd_reply_file(r, fd, (uint64_t)st.st_size, type, etag, "no-cache",
			      strncmp(type, "text/html", 9) == 0 ? html_headers : NULL);
}
