/* Bearer tokens: loading the tokens file and checking requests against it
 * in constant time (nettle's SHA-256 and memeql_sec). */
#include <config.h>

#include "server/api/auth.h"
#include "server/api/api.h"
#include "core/clock.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>

#include <nettle/memops.h>
#include <nettle/sha2.h>

#define MAX_TOKENS 1024
#define MAX_TOKEN_LEN 4096
#define MIN_TOKEN_LEN 16
#define MAX_FILE_BYTES (MAX_TOKENS * (MAX_TOKEN_LEN + 1) + 65536)

void
lbd_auth_free(char **tokens)
{
	char **t;

	if (tokens == NULL)
		return;
	for (t = tokens; *t != NULL; t++) {
		/* do not leave secrets behind in freed memory */
		explicit_bzero(*t, strlen(*t));
		free(*t);
	}
	free(tokens);
}

static int
is_blank(int ch)
{
	return ch == ' ' || ch == '\t' || ch == '\r' || ch == '\n';
}

int
lbd_auth_load(const char *path, char ***out, lb_error *err)
{
	FILE *f;
	struct stat st;
	char *line = NULL, *s, *e;
	size_t cap = 0;
	ssize_t got;
	char **tokens;
	int n = 0, lineno = 0, rc = -1;

	tokens = calloc(MAX_TOKENS + 1, sizeof *tokens);
	if (tokens == NULL)
		return lb_error_nomem(err, "tokens");
	f = fopen(path, "re");
	if (f == NULL) {
		lb_error_set(err, LB_EIO, "tokens_file", "tokens_file: %s: %s",
			     path, LB_STRERROR(errno));
		goto out;
	}
	/* a regular file of a sane size: /dev/zero or a FIFO would be read
	 * for ever */
	if (fstat(fileno(f), &st) != 0 || !S_ISREG(st.st_mode)) {
		lb_error_set(err, LB_EINVAL, "tokens_file",
			     "tokens_file: %s is not a regular file", path);
		goto out;
	}
	if (st.st_size > MAX_FILE_BYTES) {
		lb_error_set(err, LB_ELIMIT, "tokens_file",
			     "tokens_file: %s is %lld bytes, over the %d a tokens file may have",
			     path, (long long)st.st_size, MAX_FILE_BYTES);
		goto out;
	}
	if (st.st_mode & S_IROTH)
		lbd_log("warning: tokens file %s is readable by every user "
			"(chmod 600 or 640 it)", path);
	while ((got = getline(&line, &cap, f)) >= 0) {
		lineno++;
		if ((size_t)got != strlen(line)) {
			lb_error_set(err, LB_EINVAL, "tokens_file",
				     "tokens_file: %s:%d: contains a NUL byte",
				     path, lineno);
			goto out;
		}
		s = line;
		while (is_blank((unsigned char)*s))
			s++;
		e = s + strlen(s);
		while (e > s && is_blank((unsigned char)e[-1]))
			e--;
		*e = '\0';
		if (*s == '\0' || *s == '#')
			continue;
		if (e - s > MAX_TOKEN_LEN || strpbrk(s, " \t") != NULL) {
			lb_error_set(err, LB_EINVAL, "tokens_file",
				     "tokens_file: %s:%d: a token is one word of at most %d characters",
				     path, lineno, MAX_TOKEN_LEN);
			goto out;
		}
		if (n == MAX_TOKENS) {
			lb_error_set(err, LB_ELIMIT, "tokens_file",
				     "tokens_file: %s: more than %d tokens", path,
				     MAX_TOKENS);
			goto out;
		}
		if (e - s < MIN_TOKEN_LEN) {
			lb_error_set(err, LB_EINVAL, "tokens_file",
				     "tokens_file: %s:%d: a token of %d characters is too easy to guess: use %d or more (32 from `openssl rand -hex 32`)",
				     path, lineno, (int)(e - s), MIN_TOKEN_LEN);
			goto out;
		}
		tokens[n] = strdup(s);
		if (tokens[n] == NULL) {
			lb_error_nomem(err, "tokens");
			goto out;
		}
		n++;
	}
	if (ferror(f)) {
		lb_error_set(err, LB_EIO, "tokens_file", "tokens_file: %s: %s",
			     path, LB_STRERROR(errno));
		goto out;
	}
	if (n == 0) {
		lb_error_set(err, LB_EINVAL, "tokens_file",
			     "tokens_file: %s has no token (one per line; '#' starts a comment)",
			     path);
		goto out;
	}
	*out = tokens;
	tokens = NULL;
	rc = 0;
out:
	if (line != NULL) {
		explicit_bzero(line, cap);
		free(line);
	}
	if (f != NULL)
		fclose(f);
	lbd_auth_free(tokens);
	return rc;
}

static void
digest(const char *s, size_t n, uint8_t out[SHA256_DIGEST_SIZE])
{
	struct sha256_ctx ctx;

	sha256_init(&ctx);
	sha256_update(&ctx, n, (const uint8_t *)s);
	sha256_digest(&ctx, SHA256_DIGEST_SIZE, out);
}

/* The token of an Authorization value "Bearer <t>" (blanks around it
 * trimmed): its start, and its length in *n; NULL when there is none. */
static const char *
bearer(const char *h, size_t *n)
{
	const char *e;

	if (h == NULL)
		return NULL;
	while (*h == ' ' || *h == '\t')
		h++;
	if (strncasecmp(h, "Bearer", 6) != 0 || (h[6] != ' ' && h[6] != '\t'))
		return NULL;
	h += 6;
	while (*h == ' ' || *h == '\t')
		h++;
	e = h + strlen(h);
	while (e > h && (e[-1] == ' ' || e[-1] == '\t'))
		e--;
	*n = (size_t)(e - h);
	return e == h ? NULL : h;
}

int
lbd_auth_match(char *const *tokens, const char *h)
{
	uint8_t want[SHA256_DIGEST_SIZE], got[SHA256_DIGEST_SIZE];
	size_t n;
	int ok = 0;

	if (tokens == NULL || (h = bearer(h, &n)) == NULL)
		return 0;
	digest(h, n, got);
	for (; *tokens != NULL; tokens++) {
		digest(*tokens, strlen(*tokens), want);
		ok |= memeql_sec(want, got, sizeof got);
	}
	return ok != 0;
}

void
lbd_auth_client(lbd_request *r, char *buf, size_t cap)
{
	uint8_t d[SHA256_DIGEST_SIZE];
	const char *t = NULL;
	char peer[64];
	size_t n = 0;

	if (lbd_srv(r)->tokens != NULL)
		t = bearer(lbd_header(r, MHD_HTTP_HEADER_AUTHORIZATION), &n);
	if (t == NULL) {
		lbd_peer(r, peer, sizeof peer);
		snprintf(buf, cap, "peer:%s", peer);
		return;
	}
	digest(t, n, d);
	snprintf(buf, cap, "token:%02x%02x%02x%02x%02x%02x", d[0], d[1], d[2],
		 d[3], d[4], d[5]);
}

void
lbd_auth_guard_init(lbd_auth_guard *g)
{
	memset(g->peers, 0, sizeof g->peers);
	pthread_mutex_init(&g->mu, NULL);
}

void
lbd_auth_guard_destroy(lbd_auth_guard *g)
{
	pthread_mutex_destroy(&g->mu);
}

/* The slot of `peer` (g->mu held), or -1; with `make`, a new one when it
 * has none: the least recently failed slot, cleared. */
static int
guard_slot(lbd_auth_guard *g, const char *peer, int make)
{
	int lru = 0;

	for (int i = 0; i < LBD_AUTH_PEERS; i++) {
		if (g->peers[i].peer[0] != '\0' && strcmp(g->peers[i].peer, peer) == 0)
			return i;
		if (g->peers[i].last < g->peers[lru].last)
			lru = i;
	}
	if (!make)
		return -1;
	memset(&g->peers[lru], 0, sizeof g->peers[lru]);
	snprintf(g->peers[lru].peer, sizeof g->peers[lru].peer, "%s", peer);
	return lru;
}

/* Seconds the peer is refused for (0: not). Only peers that failed have
 * a slot, so a request that passes costs one look-up. */
static int
guard_wait(lbd_auth_guard *g, const char *peer)
{
	double now = lb_clock_mono();
	int i, wait = 0;

	pthread_mutex_lock(&g->mu);
	i = guard_slot(g, peer, 0);
	if (i >= 0 && g->peers[i].until > now)
		wait = (int)(g->peers[i].until - now) + 1;
	pthread_mutex_unlock(&g->mu);
	return wait;
}

/* Note a wrong token (failed) or a right one from peer. */
static void
guard_note(lbd_auth_guard *g, const char *peer, int failed)
{
	double now = lb_clock_mono();
	int i;

	pthread_mutex_lock(&g->mu);
	i = guard_slot(g, peer, failed);
	if (i < 0) {
		pthread_mutex_unlock(&g->mu);
		return;
	}
	if (!failed) {		/* the right token: forgiven */
		memset(&g->peers[i], 0, sizeof g->peers[i]);
		pthread_mutex_unlock(&g->mu);
		return;
	}
	if (now - g->peers[i].first > LBD_AUTH_WINDOW_S) {
		g->peers[i].fails = 0;
		g->peers[i].first = now;
	}
	if (++g->peers[i].fails >= LBD_AUTH_FAILS) {
		int n = g->peers[i].fails - LBD_AUTH_FAILS;
		double block = n < 9 ? (double)(1 << n) : LBD_AUTH_BLOCK_MAX_S;

		g->peers[i].until = now + (block < LBD_AUTH_BLOCK_MAX_S ?
					   block : LBD_AUTH_BLOCK_MAX_S);
		lbd_log("auth: %d wrong tokens from %s: refused for %.0f s",
			g->peers[i].fails, peer, g->peers[i].until - now);
	}
	g->peers[i].last = now;
	pthread_mutex_unlock(&g->mu);
}

int
lbd_auth_request(lbd_request *r, enum MHD_Result *ret)
{
	const char *h;
	char peer[64];
	int wait;

	if (lbd_srv(r)->tokens == NULL)
		return 1;
	lbd_peer(r, peer, sizeof peer);
	if ((wait = guard_wait(&lbd_srv(r)->guard, peer)) > 0) {
		char secs[16];
		const char *hdrs[] = { MHD_HTTP_HEADER_RETRY_AFTER, secs, NULL };

		snprintf(secs, sizeof secs, "%d", wait);
		*ret = lbd_reply_error_hdrs(r, 429, hdrs, "too_many_failures",
					    NULL,
					    "too many wrong tokens from this address: retry later");
		return 0;
	}
	h = lbd_header(r, MHD_HTTP_HEADER_AUTHORIZATION);
	if (lbd_auth_match(lbd_srv(r)->tokens, h)) {
		guard_note(&lbd_srv(r)->guard, peer, 0);
		return 1;
	}
	/* a wrong token is a guess; no token is a client that was not told */
	if (h != NULL)
		guard_note(&lbd_srv(r)->guard, peer, 1);
	{
		const char *hdrs[] = {
			MHD_HTTP_HEADER_WWW_AUTHENTICATE,
			h == NULL ? "Bearer realm=\"litblitd\"" :
			"Bearer realm=\"litblitd\", error=\"invalid_token\"",
			NULL
		};

		*ret = lbd_reply_error_hdrs(r, MHD_HTTP_UNAUTHORIZED, hdrs,
					    "unauthorized", NULL, "%s",
					    h == NULL ? "this endpoint needs an 'Authorization: Bearer <token>' header" :
					    "the bearer token is not valid");
	}
	return 0;
}

int
lbd_auth_credentials_ok(lbd_request *r)
{
	return lbd_srv(r)->tokens == NULL ||
	       lbd_auth_match(lbd_srv(r)->tokens,
			      lbd_header(r, MHD_HTTP_HEADER_AUTHORIZATION));
}
