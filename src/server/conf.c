/* litblitd's configuration: one table of keys (keys[] below: parser,
 * field, range, linked job parameter, default), the config file read with
 * libinih (key = value, no sections), and the checks that need several
 * keys at once. The same per-key parser serves the defaults, the file and
 * the flags. */
#include <config.h>

#include "server/conf.h"

#include <arpa/inet.h>
#include <ctype.h>
#include <stddef.h>
#include <errno.h>
#include <fcntl.h>
#include <ini.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>
#include <unistd.h>

#include "core/spec.h"

#ifndef LBD_LOCALSTATEDIR
#define LBD_LOCALSTATEDIR "/var"
#endif
#ifndef LBD_PKGDATADIR
#define LBD_PKGDATADIR "/usr/share/litblit"
#endif
#ifndef LBD_SRCDIR
#define LBD_SRCDIR "."
#endif
#ifndef LBD_BINDIR
#define LBD_BINDIR "/usr/local/bin"
#endif
#ifndef LBD_BUILDDIR
#define LBD_BUILDDIR "."
#endif

/* An integer in lo..hi, optionally with a binary size suffix (K, M, G, T)
 * when `sizes` is set; messages name the key as `shown`. */
static int
parse_u64(const char *key, const char *shown, const char *v, int sizes,
	  uint64_t lo, uint64_t hi, uint64_t *out, lb_error *err)
{
	char *end;
	unsigned long long x;
	uint64_t mul = 1;

	errno = 0;
	if (*v == '-' || *v == '+' || *v == '\0')
		goto bad;
	x = strtoull(v, &end, 10);
	if (errno != 0 || end == v)
		goto bad;
	if (sizes && *end != '\0') {
		switch (*end) {
		case 'k': case 'K': mul = (uint64_t)1 << 10; break;
		case 'm': case 'M': mul = (uint64_t)1 << 20; break;
		case 'g': case 'G': mul = (uint64_t)1 << 30; break;
		case 't': case 'T': mul = (uint64_t)1 << 40; break;
		default: goto bad;
		}
		end++;
		if (*end == 'i')	/* "64MiB", "64MB" */
			end++;
		if (*end == 'B')
			end++;
	}
	if (*end != '\0')
		goto bad;
	if (x > UINT64_MAX / mul)
		goto range;
	x *= mul;
	if (x < lo || x > hi)
		goto range;
	*out = x;
	return 0;
bad:
	return lb_error_set(err, LB_EINVAL, key,
			    "%s: '%s' is not %s", shown, v,
			    sizes ? "a size (an integer, optionally with K, M or G)"
				  : "an integer");
range:
	return lb_error_set(err, LB_EINVAL, key,
			    "%s: must be in %llu..%llu, not '%s'", shown,
			    (unsigned long long)lo, (unsigned long long)hi, v);
}

static int
parse_bool(const char *key, const char *shown, const char *v, int *out,
	   lb_error *err)
{
	static const char *const yes[] = { "true", "yes", "on", "1" };
	static const char *const no[] = { "false", "no", "off", "0" };
	size_t i;

	for (i = 0; i < sizeof yes / sizeof yes[0]; i++) {
		if (strcasecmp(v, yes[i]) == 0) {
			*out = 1;
			return 0;
		}
		if (strcasecmp(v, no[i]) == 0) {
			*out = 0;
			return 0;
		}
	}
	return lb_error_set(err, LB_EINVAL, key,
			    "%s: '%s' is not a boolean (true or false)", shown, v);
}

/* "ADDR:PORT" with a numeric IPv4 address, "[IPv6]:PORT", or
 * "localhost:PORT"; port 0 picks a free port. */
static int
parse_listen(lbd_config *c, const char *shown, const char *v, lb_error *err)
{
	char host[sizeof c->listen_host];
	const char *colon, *hs;
	size_t hn;
	unsigned char addr[16];
	uint64_t port;

	if (v[0] == '[') {
		const char *close = strchr(v, ']');

		if (close == NULL || close[1] != ':')
			goto bad;
		hs = v + 1;
		hn = (size_t)(close - hs);
		colon = close + 1;
	} else {
		colon = strrchr(v, ':');
		if (colon == NULL || memchr(v, ':', (size_t)(colon - v)) != NULL)
			goto bad;	/* bare IPv6 needs brackets */
		hs = v;
		hn = (size_t)(colon - v);
	}
	if (hn == 0 || hn >= sizeof host)
		goto bad;
	memcpy(host, hs, hn);
	host[hn] = '\0';
	if (strcmp(host, "localhost") != 0 &&
	    inet_pton(AF_INET, host, addr) != 1 &&
	    inet_pton(AF_INET6, host, addr) != 1)
		return lb_error_set(err, LB_EINVAL, "listen",
				    "%s: '%s' is not a numeric IPv4 or IPv6 address (or localhost)",
				    shown, host);
	if (parse_u64("listen", shown, colon + 1, 0, 0, 65535, &port, err) < 0)
		return lb_error_set(err, LB_EINVAL, "listen",
				    "%s: '%s' is not a port number in 0..65535",
				    shown, colon + 1);
	memcpy(c->listen_host, host, hn + 1);
	c->listen_port = (int)port;
	return 0;
bad:
	return lb_error_set(err, LB_EINVAL, "listen",
			    "%s: '%s' is not ADDR:PORT (e.g. 127.0.0.1:8080 or [::1]:8080)",
			    shown, v);
}

/* A Slurm partition name (or a comma-separated list of them). */
static int
partition_ok(const char *v)
{
	for (const char *p = v; *p != '\0'; p++)
		if (!(isalnum((unsigned char)*p) || *p == '_' || *p == '-' ||
		      *p == '.' || *p == ','))
			return 0;
	return 1;
}

/* public_url: http:// or https://, a host (no user info), an optional
 * port and path, no query, fragment or trailing slash. */
static int
url_ok(const char *v)
{
	const char *h = strncmp(v, "https://", 8) == 0 ? v + 8 :
			strncmp(v, "http://", 7) == 0 ? v + 7 : NULL;
	size_t n = strlen(v);

	if (h == NULL || *h == '\0' || *h == '/' || v[n - 1] == '/')
		return 0;
	for (const char *p = h; *p != '\0'; p++)
		if ((unsigned char)*p <= 0x20 || *p == 0x7f || *p == '@' ||
		    *p == '?' || *p == '#' || *p == '\\' || *p == '"')
			return 0;
	return 1;
}

/* webhook_secret: "whsec_" and base64 of 24..64 bytes. */
static int
secret_ok(const char *v)
{
	size_t n;

	if (strncmp(v, "whsec_", 6) != 0)
		return 0;
	v += 6;
	n = strlen(v);
	if (n < 32 || n > 88 || n % 4 != 0)
		return 0;
	for (size_t i = 0; i < n; i++) {
		char c = v[i];

		if (!((c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') ||
		      (c >= '0' && c <= '9') || c == '+' || c == '/' ||
		      (c == '=' && i >= n - 2)))
			return 0;
	}
	return 1;
}

/* The keys: how each is parsed, where it goes, its range, the job
 * parameter it limits and its default. One row a key: lbd_config_defaults
 * parses the defaults as the file's lines are, etc/litblitd.conf lists
 * them (tests/unit/test_conf.c compares the two), /api/v1/info and the
 * scheduler read the limits through lbd_config_param_max. */
typedef enum key_kind {
	K_LISTEN,	/* listen_host and listen_port */
	K_PATH,		/* a string of at most `cap` - 1 bytes, not empty */
	K_PATH_OPT,	/* the same, may be empty */
	K_LIST,		/* names separated by spaces or commas, may be empty */
	K_URL,		/* http(s)://host[:port][/path], no trailing /; may be empty */
	K_SECRET,	/* whsec_ + base64 of 24..64 bytes; may be empty */
	K_INT,		/* an int in lo..hi */
	K_SIZE,		/* a size_t in lo..hi, with K/M/G/T suffixes */
	K_U64,		/* a uint64_t in lo..hi, with suffixes */
	K_BOOL,
	K_BACKEND,
	K_PARTITION
} key_kind;

#define F(field) offsetof(lbd_config, field), sizeof(((lbd_config *)0)->field)

static const struct key {
	const char *name;
	key_kind kind;
	size_t off, cap;
	uint64_t lo, hi;
	const char *param;	/* the key limits this job parameter (its
				 * value is the parameter's maximum on this
				 * server), and hi is within the parameter's
				 * own maximum */
	/* the default as a config file writes it: for an installed daemon,
	 * and (when not NULL) for one run from its build tree; "@DIR@"
	 * names a folder of lbd_config_dirs */
	const char *def, *def_tree;
} keys[] = {
	{ "listen", K_LISTEN, 0, 0, 0, 0, NULL,
	  "127.0.0.1:8080", NULL },
	{ "state_dir", K_PATH, F(state_dir), 0, 0, NULL,
	  "@localstatedir@/lib/litblit", "./litblit-state" },
	{ "workers", K_INT, F(workers), 0, 1024, NULL,
	  "0", NULL },
	{ "www_dir", K_PATH, F(www_dir), 0, 0, NULL,
	  "@pkgdatadir@/www", "@srcdir@/www" },
	{ "log_file", K_PATH_OPT, F(log_file), 0, 0, NULL,
	  "", NULL },
	{ "max_upload_bytes", K_SIZE, F(max_upload_bytes), 1024, (uint64_t)1 << 40, NULL,
	  "64M", NULL },
	{ "verify_threads", K_INT, F(verify_threads), 1, 64, NULL,
	  "2", NULL },
	{ "verify_queue", K_INT, F(verify_queue), 0, 4096, NULL,
	  "8", NULL },
	{ "verify_timeout", K_INT, F(verify_timeout_s), 1, 86400, NULL,
	  "20", NULL },
	{ "max_pixels", K_U64, F(max_pixels), 1, (uint64_t)1 << 32, NULL,
	  "16777216", NULL },
	{ "max_frames", K_INT, F(max_frames), 1, 9999, "frames",
	  "2000", NULL },
	{ "max_k", K_INT, F(max_k), 1, 4096, "params.k",
	  "4096", NULL },
	{ "max_queued_jobs", K_INT, F(max_queued_jobs), 1, 1000000, NULL,
	  "1000", NULL },
	{ "max_job_cost", K_INT, F(max_job_cost), 0, 2000000000, NULL,
	  "3000", NULL },
	{ "max_client_frames", K_INT, F(max_client_frames), 0, 2000000000, NULL,
	  "20000", NULL },
	{ "max_client_running_jobs", K_INT, F(max_client_running_jobs), 0, 1000000, NULL,
	  "0", NULL },
	{ "frame_timeout", K_INT, F(frame_timeout_s), 0, 7 * 86400, NULL,
	  "600", NULL },
	{ "max_store_bytes", K_U64, F(max_store_bytes), 0, (uint64_t)1 << 50, NULL,
	  "0", NULL },
	{ "max_previews", K_INT, F(max_previews), 1, 64, NULL,
	  "2", NULL },
	{ "preview_cache_bytes", K_SIZE, F(preview_cache_bytes), 0, (uint64_t)1 << 40, NULL,
	  "256M", NULL },
	{ "preview_timeout", K_INT, F(preview_timeout_s), 0, 86400, NULL,
	  "10", NULL },
	{ "max_exports", K_INT, F(max_exports), 1, 64, NULL,
	  "1", NULL },
	{ "litblit_cli", K_PATH, F(litblit_cli), 0, 0, NULL,
	  "@bindir@/litblit", "@builddir@/litblit" },
	{ "max_connections", K_INT, F(max_connections), 1, 100000, NULL,
	  "4096", NULL },
	{ "max_connections_per_client", K_INT, F(max_connections_per_client), 0, 100000, NULL,
	  "256", NULL },
	{ "max_event_streams", K_INT, F(max_event_streams), 0, 100000, NULL,
	  "1024", NULL },
	{ "client_share", K_INT, F(client_share), 1, 100, NULL,
	  "50", NULL },
	{ "request_timeout", K_INT, F(request_timeout_s), 0, 86400, NULL,
	  "60", NULL },
	{ "stop_timeout", K_INT, F(stop_timeout_s), 2, 86400, NULL,
	  "10", NULL },
	{ "job_ttl", K_INT, F(job_ttl_s), 1, 10 * 365 * 86400, NULL,
	  "604800", NULL },
	{ "asset_ttl", K_INT, F(asset_ttl_s), 1, 10 * 365 * 86400, NULL,
	  "86400", NULL },
	{ "tokens_file", K_PATH_OPT, F(tokens_file), 0, 0, NULL,
	  "", NULL },
	{ "allow_unauthenticated", K_BOOL, F(allow_unauthenticated), 0, 0, NULL,
	  "false", NULL },
	{ "allowed_hosts", K_LIST, F(allowed_hosts), 0, 0, NULL,
	  "", NULL },
	{ "cors_origins", K_LIST, F(cors_origins), 0, 0, NULL,
	  "", NULL },
	{ "server_tokens", K_BOOL, F(server_tokens), 0, 0, NULL,
	  "on", NULL },
	{ "public_url", K_URL, F(public_url), 0, 0, NULL,
	  "", NULL },
	{ "webhook_hosts", K_LIST, F(webhook_hosts), 0, 0, NULL,
	  "", NULL },
	{ "webhook_secret", K_SECRET, F(webhook_secret), 0, 0, NULL,
	  "", NULL },
	{ "backend", K_BACKEND, F(backend), 0, 0, NULL,
	  "local", NULL },
	{ "slurm_partition", K_PARTITION, F(slurm_partition), 0, 0, NULL,
	  "", NULL },
	{ "slurm_chunk", K_INT, F(slurm_chunk), 1, 100000, NULL,
	  "4", NULL },
	{ "sbatch", K_PATH, F(sbatch), 0, 0, NULL,
	  "sbatch", NULL },
	{ "squeue", K_PATH, F(squeue), 0, 0, NULL,
	  "squeue", NULL },
	{ "scancel", K_PATH, F(scancel), 0, 0, NULL,
	  "scancel", NULL },
	{ "slurm_litblit", K_PATH_OPT, F(slurm_litblit), 0, 0, NULL,
	  "", NULL },
};
#define NKEYS (sizeof keys / sizeof keys[0])

#undef F

static const struct key *
find_key(const char *name)
{
	for (size_t i = 0; i < NKEYS; i++)
		if (strcmp(keys[i].name, name) == 0)
			return &keys[i];
	return NULL;
}

const char *
lbd_config_key_name(size_t i)
{
	return i < NKEYS ? keys[i].name : NULL;
}

/* Append `s` to buf (cap bytes, *len used); -1 when it does not fit. */
static int
append(char *buf, size_t cap, size_t *len, const char *s, size_t n)
{
	if (n >= cap - *len)
		return -1;
	memcpy(buf + *len, s, n);
	*len += n;
	buf[*len] = '\0';
	return 0;
}

int
lbd_config_default_text(const char *key, int installed,
			const lbd_config_dirs *dirs, char *buf, size_t cap,
			lb_error *err)
{
	static const lbd_config_dirs built = {
		LBD_LOCALSTATEDIR, LBD_PKGDATADIR, LBD_BINDIR, LBD_SRCDIR,
		LBD_BUILDDIR
	};
	const struct key *k = find_key(key);
	const char *t, *p;
	size_t len = 0, d;

	if (k == NULL)
		return lb_error_set(err, LB_EINVAL, key, "unknown key '%s'", key);
	if (cap == 0)
		return lb_error_set(err, LB_EINTERNAL, key, "%s: no room", key);
	if (dirs == NULL)
		dirs = &built;
	const struct { const char *name, *value; } dir[] = {
		{ "@localstatedir@", dirs->localstatedir },
		{ "@pkgdatadir@", dirs->pkgdatadir },
		{ "@bindir@", dirs->bindir },
		{ "@srcdir@", dirs->srcdir },
		{ "@builddir@", dirs->builddir },
	};

	t = !installed && k->def_tree != NULL ? k->def_tree : k->def;
	buf[0] = '\0';
	for (p = t; *p != '\0';) {
		size_t n = strcspn(p + 1, "@") + 1;	/* up to the next '@' */

		for (d = 0; *p == '@' && d < sizeof dir / sizeof dir[0]; d++)
			if (strncmp(p, dir[d].name, strlen(dir[d].name)) == 0)
				break;
		if (*p == '@' && d < sizeof dir / sizeof dir[0]) {
			if (append(buf, cap, &len, dir[d].value,
				   strlen(dir[d].value)) < 0)
				goto toolong;
			p += strlen(dir[d].name);
			continue;
		}
		if (append(buf, cap, &len, p, n) < 0)
			goto toolong;
		p += n;
	}
	return 0;
toolong:
	return lb_error_set(err, LB_ELIMIT, key,
			    "%s: the default (%s) is longer than %zu bytes",
			    key, t, cap - 1);
}

void
lbd_config_defaults(lbd_config *c, int installed)
{
	char v[PATH_MAX + 64];
	const char *sd;
	lb_error err;
	size_t n;

	/* a default that does not fit (a build folder longer than PATH_MAX)
	 * leaves its key empty: lbd_config_check names it */
	memset(c, 0, sizeof *c);
	for (size_t i = 0; i < NKEYS; i++)
		if (lbd_config_default_text(keys[i].name, installed, NULL, v,
					    sizeof v, &err) == 0)
			(void)lbd_config_set(c, keys[i].name, v, &err);
	if (!installed)
		return;
	/* systemd's StateDirectory= exports the folder it made for us; with
	 * several it is a colon-separated list and ours is the first */
	sd = getenv("STATE_DIRECTORY");
	n = sd != NULL ? strcspn(sd, ":") : 0;
	if (n > 0 && n < sizeof c->state_dir) {
		memset(c->state_dir, 0, sizeof c->state_dir);
		memcpy(c->state_dir, sd, n);
		c->state_dir[n] = '\0';
	}
}

int
lbd_config_param_max(const lbd_config *c, const char *param)
{
	for (size_t i = 0; i < NKEYS; i++)
		if (keys[i].param != NULL && strcmp(keys[i].param, param) == 0 &&
		    keys[i].kind == K_INT)
			return *(const int *)(const void *)((const char *)c +
							    keys[i].off);
	return INT_MAX;
}

/* Copy a checked text value v of key k to `at`: -1 when it is longer
 * than the field holds. */
static int
store_text(char *at, const struct key *k, const char *shown, const char *v,
	   lb_error *err)
{
	if (strlen(v) >= k->cap)
		return lb_error_set(err, LB_EINVAL, k->name,
				    "%s: longer than %zu bytes", shown, k->cap - 1);
	memcpy(at, v, strlen(v) + 1);
	return 0;
}

int
lbd_config_set_as(lbd_config *c, const char *key, const char *shown,
		  const char *v, lb_error *err)
{
	const struct key *k = find_key(key);
	char *at = (char *)c + (k != NULL ? k->off : 0);
	uint64_t hi, u;

	if (k == NULL)
		return lb_error_set(err, LB_EINVAL, key, "unknown key '%s'", key);
	hi = k->hi;
	if (k->param != NULL) {	/* the job table's maximum, within hi */
		const lb_param_def *d = lb_param_find(k->param);

		if (d != NULL && d->max < (double)hi)
			hi = (uint64_t)d->max;
	}
	switch (k->kind) {
	case K_LISTEN:
		return parse_listen(c, shown, v, err);
	case K_PATH:
	case K_PATH_OPT:
		if (*v == '\0' && k->kind == K_PATH)
			return lb_error_set(err, LB_EINVAL, key,
					    "%s: must not be empty", shown);
		if (strlen(v) >= k->cap)
			return lb_error_set(err, LB_EINVAL, key,
					    "%s: path is longer than %zu bytes",
					    shown, k->cap - 1);
		memcpy(at, v, strlen(v) + 1);
		return 0;
	case K_LIST:
		for (const char *p = v; *p != '\0'; p++)
			if ((unsigned char)*p < 0x20 || *p == 0x7f)
				return lb_error_set(err, LB_EINVAL, key,
						    "%s: a control character in the list",
						    shown);
		return store_text(at, k, shown, v, err);
	case K_URL:
		if (*v != '\0' && !url_ok(v))
			return lb_error_set(err, LB_EINVAL, key,
					    "%s: '%.80s' is not http://HOST[:PORT][/PATH] or https://... without a trailing / (the URL clients reach this daemon at)",
					    shown, v);
		return store_text(at, k, shown, v, err);
	case K_SECRET:
		if (*v != '\0' && !secret_ok(v))
			return lb_error_set(err, LB_EINVAL, key,
					    "%s: must be whsec_ and the base64 of 24 to 64 random bytes (e.g. whsec_$(head -c 32 /dev/urandom | base64))",
					    shown);
		return store_text(at, k, shown, v, err);
	case K_INT:
		if (parse_u64(key, shown, v, 0, k->lo, hi, &u, err) < 0)
			return -1;
		*(int *)(void *)at = (int)u;
		return 0;
	case K_SIZE:
		if (parse_u64(key, shown, v, 1, k->lo, hi, &u, err) < 0)
			return -1;
		if (u > SIZE_MAX)
			return lb_error_set(err, LB_EINVAL, key,
					    "%s: too large for this machine", shown);
		*(size_t *)(void *)at = (size_t)u;
		return 0;
	case K_U64:
		return parse_u64(key, shown, v, 1, k->lo, hi,
				 (uint64_t *)(void *)at, err);
	case K_BOOL:
		return parse_bool(key, shown, v, (int *)(void *)at, err);
	case K_BACKEND:
		if (strcmp(v, "local") == 0)
			c->backend = LBD_BACKEND_LOCAL;
		else if (strcmp(v, "slurm") == 0)
			c->backend = LBD_BACKEND_SLURM;
		else
			return lb_error_set(err, LB_EINVAL, key,
					    "%s: '%s' is not one of local (its own worker threads) and slurm (sbatch --array)",
					    shown, v);
		return 0;
	case K_PARTITION:
		if (!partition_ok(v))
			return lb_error_set(err, LB_EINVAL, key,
					    "%s: '%s' is not a partition name",
					    shown, v);
		if (strlen(v) >= k->cap)
			return lb_error_set(err, LB_EINVAL, key, "%s: too long",
					    shown);
		memcpy(at, v, strlen(v) + 1);
		return 0;
	}
	return lb_error_set(err, LB_EINTERNAL, key, "%s: no parser", shown);
}

int
lbd_config_set(lbd_config *c, const char *key, const char *v, lb_error *err)
{
	return lbd_config_set_as(c, key, key, v, err);
}

typedef struct load_ctx {
	lbd_config *c;
	lb_error err;	/* the first error, with its key; line added later */
	int failed;
	int seen[NKEYS];
} load_ctx;

static int
on_pair(void *user, const char *section, const char *name, const char *value)
{
	load_ctx *x = user;
	const struct key *k;

	if (x->failed)
		return 1;	/* keep the first error; its line is returned */
	if (section[0] != '\0') {
		lb_error_set(&x->err, LB_EINVAL, name,
			     "key '%s' is in section [%s]; litblitd.conf has no sections",
			     name, section);
		goto fail;
	}
	k = find_key(name);
	if (k != NULL && x->seen[k - keys]) {
		lb_error_set(&x->err, LB_EINVAL, name, "%s: set more than once",
			     name);
		goto fail;
	}
	if (lbd_config_set(x->c, name, value, &x->err) < 0)
		goto fail;
	x->seen[k - keys] = 1;
	return 1;
fail:
	x->failed = 1;
	return 0;
}

int
lbd_config_load(lbd_config *c, const char *path, lb_error *err)
{
	load_ctx x;
	struct stat st;
	FILE *f;
	int line, fd;

	memset(&x, 0, sizeof x);
	x.c = c;
	/* without blocking, and a regular file only: a FIFO would wait for
	 * a writer, /dev/zero be read for ever */
	fd = open(path, O_RDONLY | O_CLOEXEC | O_NONBLOCK);
	if (fd < 0)
		return lb_error_set(err, LB_EIO, NULL, "%s: cannot open: %s",
				    path, LB_STRERROR(errno));
	if (fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
		close(fd);
		return lb_error_set(err, LB_EINVAL, NULL,
				    "%s: not a regular file (a FIFO, a device or a folder cannot be a config file)",
				    path);
	}
	if ((f = fdopen(fd, "r")) == NULL) {
		int e = errno;

		close(fd);
		return lb_error_set(err, LB_EIO, NULL, "%s: cannot open: %s",
				    path, LB_STRERROR(e));
	}
	line = ini_parse_file(f, on_pair, &x);
	fclose(f);
	if (line == 0)
		return 0;
	if (line < 0)
		return lb_error_set(err, LB_ENOMEM, NULL,
				    "%s: out of memory while reading", path);
	if (!x.failed)
		return lb_error_set(err, LB_EINVAL, NULL,
				    "%s:%d: syntax error: expected 'key = value' (lines are at most %d characters)",
				    path, line, INI_MAX_LINE - 2);
	return lb_error_set(err, LB_EINVAL, x.err.field, "%s:%d: %s", path, line,
			    x.err.msg);
}

int
lbd_config_share(const lbd_config *c, int cap)
{
	long long n;

	if (cap <= 0)
		return 0;
	if (c->client_share >= 100)
		return cap;
	n = (long long)cap * (c->client_share > 0 ? c->client_share : 1) / 100;
	return n < 1 ? 1 : (int)n;
}

int
lbd_host_is_loopback(const char *host)
{
	unsigned char a[16];
	static const unsigned char v6_loop[16] = { [15] = 1 };
	static const unsigned char v4_mapped[12] = { [10] = 0xff, [11] = 0xff };

	if (host == NULL)
		return 0;
	if (strcasecmp(host, "localhost") == 0)
		return 1;
	if (inet_pton(AF_INET, host, a) == 1)
		return a[0] == 127;
	if (inet_pton(AF_INET6, host, a) == 1)
		return memcmp(a, v6_loop, 16) == 0 ||
		       (memcmp(a, v4_mapped, 12) == 0 && a[12] == 127);
	return 0;
}

int
lbd_config_check(const lbd_config *c, lb_error *err)
{
	if (c->listen_port < 0 || c->listen_port > 65535)
		return lb_error_set(err, LB_EINVAL, "listen",
				    "listen: port %d is not in 0..65535",
				    c->listen_port);
	if (c->state_dir[0] == '\0')
		return lb_error_set(err, LB_EINVAL, "state_dir",
				    "state_dir: no state folder (set state_dir or --state-dir)");
	if (c->www_dir[0] == '\0')
		return lb_error_set(err, LB_EINVAL, "www_dir",
				    "www_dir: no folder for the browser form (set www_dir or --www)");
	if (c->workers < 0 || c->max_frames < 1 || c->max_k < 1 ||
	    c->max_queued_jobs < 1 || c->max_connections < 1 ||
	    c->max_upload_bytes < 1 || c->max_pixels < 1 ||
	    c->request_timeout_s < 0 || c->job_ttl_s < 1)
		return lb_error_set(err, LB_EINVAL, NULL,
				    "a limit is out of range (see litblitd.conf)");
	if (!lbd_host_is_loopback(c->listen_host) && c->tokens_file[0] == '\0' &&
	    !c->allow_unauthenticated)
		return lb_error_set(err, LB_EINVAL, "listen",
				    "listen: %s is not a loopback address and no tokens_file is set, so anyone who can reach the port could submit jobs; "
				    "set tokens_file = FILE (one bearer token per line), listen on 127.0.0.1, "
				    "or set allow_unauthenticated = true to serve without authentication on purpose",
				    c->listen_host);
	return 0;
}
