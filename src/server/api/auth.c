/* Bearer tokens: loading the tokens file, swapping it in on SIGHUP, and
 * checking requests against it in constant time (nettle's SHA-256 and
 * memeql_sec). */
#define _GNU_SOURCE 1	/* pthread_rwlockattr_setkind_np */
#include <config.h>

#include "server/api/auth.h"
#include "server/api/api.h"
#include "core/clock.h"

#include <arpa/inet.h>
#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>
#include <unistd.h>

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

static void digest(const char *s, size_t n, uint8_t out[SHA256_DIGEST_SIZE]);

/* The client name of a token of n bytes: "token:" + 12 hex digits of its
 * SHA-256. */
static void
client_name(const char *t, size_t n, char *buf, size_t cap)
{
	uint8_t d[SHA256_DIGEST_SIZE];

	digest(t, n, d);
	snprintf(buf, cap, "token:%02x%02x%02x%02x%02x%02x", d[0], d[1], d[2],
		 d[3], d[4], d[5]);
}

/* The tokens file opened for reading: a regular file of a sane size (a
 * warning when every user may read it). NULL with err. */
static FILE *
open_tokens(const char *path, lb_error *err)
{
	struct stat st;
	FILE *f;
	int fd;

	/* O_NONBLOCK: opening a FIFO with no writer would wait for one for
	 * ever; what is not a regular file is refused below */
	fd = open(path, O_RDONLY | O_CLOEXEC | O_NONBLOCK);
	if (fd < 0) {
		lb_error_set(err, LB_EIO, "tokens_file", "tokens_file: %s: %s",
			     path, LB_STRERROR(errno));
		return NULL;
	}
	/* a regular file of a sane size: /dev/zero or a FIFO would be read
	 * for ever */
	if (fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
		close(fd);
		lb_error_set(err, LB_EINVAL, "tokens_file",
			     "tokens_file: %s is not a regular file (a FIFO, a device or a folder cannot be a tokens file)",
			     path);
		return NULL;
	}
	if ((f = fdopen(fd, "r")) == NULL) {
		close(fd);
		lb_error_set(err, LB_EIO, "tokens_file", "tokens_file: %s: %s",
			     path, LB_STRERROR(errno));
		return NULL;
	}
	if (st.st_size > MAX_FILE_BYTES) {
		fclose(f);
		lb_error_set(err, LB_ELIMIT, "tokens_file",
			     "tokens_file: %s is %lld bytes, over the %d a tokens file may have",
			     path, (long long)st.st_size, MAX_FILE_BYTES);
		return NULL;
	}
	if (st.st_mode & S_IROTH)
		lbd_log("warning: tokens file %s is readable by every user "
			"(chmod 600 or 640 it)", path);
	return f;
}

/* Line `lineno` of the tokens file (`got` bytes read), its blanks
 * trimmed in place: 0 with *tok NULL for a blank or comment line, else
 * *tok and *end the token, *admin 1 for an "admin TOKEN" line; -1 with
 * err when it is neither. */
static int
token_line(char *line, ssize_t got, const char *path, int lineno,
	   char **tok, char **end, int *admin, lb_error *err)
{
	char *s, *e;

	*tok = NULL;
	*admin = 0;
	if ((size_t)got != strlen(line))
		return lb_error_set(err, LB_EINVAL, "tokens_file",
				    "tokens_file: %s:%d: contains a NUL byte",
				    path, lineno);
	s = line;
	while (is_blank((unsigned char)*s))
		s++;
	e = s + strlen(s);
	while (e > s && is_blank((unsigned char)e[-1]))
		e--;
	*e = '\0';
	if (*s == '\0' || *s == '#')
		return 0;
	/* "admin TOKEN": a token that sees every client's data */
	if (strncmp(s, "admin", 5) == 0 && (s[5] == ' ' || s[5] == '\t')) {
		*admin = 1;
		s += 5;
		while (is_blank((unsigned char)*s))
			s++;
	}
	if (e - s > MAX_TOKEN_LEN || strpbrk(s, " \t") != NULL)
		return lb_error_set(err, LB_EINVAL, "tokens_file",
				    "tokens_file: %s:%d: a line is a token, or \"admin\" and a token: one word of at most %d characters",
				    path, lineno, MAX_TOKEN_LEN);
	*tok = s;
	*end = e;
	return 0;
}

/* lbd_auth_load, and with `allow_empty` a file without any token gives
 * an empty list instead of an error (a reload: see lbd_auth_reload). */
static int
load_file(const char *path, int allow_empty, char ***out, char ***admins_out,
	  lb_error *err)
{
	FILE *f = NULL;
	char *line = NULL, *s, *e;
	size_t cap = 0;
	ssize_t got;
	char **tokens, **admins, (*names)[LBD_CLIENT_MAX] = NULL;
	int n = 0, na = 0, lineno = 0, rc = -1;

	tokens = calloc(MAX_TOKENS + 1, sizeof *tokens);
	admins = calloc(MAX_TOKENS + 1, sizeof *admins);
	names = calloc(MAX_TOKENS, sizeof *names);
	if (tokens == NULL || admins == NULL || names == NULL) {
		free(names);
		lbd_auth_free(admins);
		lbd_auth_free(tokens);
		return lb_error_nomem(err, "tokens");
	}
	if ((f = open_tokens(path, err)) == NULL)
		goto out;
	while ((got = getline(&line, &cap, f)) >= 0) {
		int admin = 0;

		lineno++;
		if (token_line(line, got, path, lineno, &s, &e, &admin, err) < 0)
			goto out;
		if (s == NULL)
			continue;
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
		/* the client name owns jobs and assets: two tokens must not
		 * share one (the same token twice, or 48 bits of SHA-256 in
		 * common) */
		client_name(s, (size_t)(e - s), names[n], sizeof names[n]);
		for (int i = 0; i < n; i++)
			if (strcmp(names[i], names[n]) == 0) {
				lb_error_set(err, LB_EINVAL, "tokens_file",
					     "tokens_file: %s:%d: the same token as another line (or one with the same client name %s): every line needs a token of its own",
					     path, lineno, names[n]);
				goto out;
			}
		tokens[n] = strdup(s);
		if (tokens[n] == NULL ||
		    (admin && (admins[na++] = strdup(names[n])) == NULL)) {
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
	if (n == 0 && !allow_empty) {
		lb_error_set(err, LB_EINVAL, "tokens_file",
			     "tokens_file: %s has no token (one per line, \"admin TOKEN\" for an admin; '#' starts a comment)",
			     path);
		goto out;
	}
	*out = tokens;
	tokens = NULL;
	if (admins_out != NULL) {
		*admins_out = admins;
		admins = NULL;
	}
	rc = 0;
out:
	if (line != NULL) {
		explicit_bzero(line, cap);
		free(line);
	}
	if (f != NULL)
		fclose(f);
	free(names);
	lbd_auth_free(admins);
	lbd_auth_free(tokens);
	return rc;
}

int
lbd_auth_load(const char *path, char ***out, char ***admins_out, lb_error *err)
{
	return load_file(path, 0, out, admins_out, err);
}

static int
count(char *const *list)
{
	int n = 0;

	while (list != NULL && list[n] != NULL)
		n++;
	return n;
}

/* ---- the tokens in use: read by request threads, swapped by SIGHUP ---- */

int
lbd_auth_lock_init(lbd_server *srv)
{
	pthread_rwlockattr_t a;
	int rc;

	if (pthread_rwlockattr_init(&a) != 0)
		return -1;
	/* a reload waits for the checks in progress, not for every check
	 * that starts while it waits: under a steady load glibc's default
	 * (readers first) could keep SIGHUP waiting for ever. No thread
	 * takes the read lock twice, which this kind would not allow. */
	pthread_rwlockattr_setkind_np(&a,
		PTHREAD_RWLOCK_PREFER_WRITER_NONRECURSIVE_NP);
	rc = pthread_rwlock_init(&srv->auth_lock, &a);
	pthread_rwlockattr_destroy(&a);
	return rc == 0 ? 0 : -1;
}

void
lbd_auth_lock_destroy(lbd_server *srv)
{
	pthread_rwlock_destroy(&srv->auth_lock);
}

int
lbd_auth_on(lbd_server *srv)
{
	int on;

	pthread_rwlock_rdlock(&srv->auth_lock);
	on = srv->tokens != NULL;
	pthread_rwlock_unlock(&srv->auth_lock);
	return on;
}

int
lbd_auth_reload(lbd_server *srv, int *ntokens, int *nadmins, lb_error *err)
{
	char **tokens = NULL, **admins = NULL, **old_t, **old_a;

	if (load_file(srv->cfg.tokens_file, 1, &tokens, &admins, err) < 0)
		return -1;
	*ntokens = count(tokens);
	*nadmins = count(admins);
	pthread_rwlock_wrlock(&srv->auth_lock);
	old_t = srv->tokens;
	old_a = srv->admins;
	srv->tokens = tokens;
	srv->admins = admins;
	pthread_rwlock_unlock(&srv->auth_lock);
	/* no reader holds them now: every one took the lock to reach them */
	lbd_auth_free(old_t);
	lbd_auth_free(old_a);
	return 0;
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

/* Compare the digest `got` with every token's, in constant time: 1 if
 * one is the same; *plausible set when one begins with the same
 * LBD_AUTH_PREFIX bytes (a token that may be right). */
static int
match_digest(char *const *tokens, const uint8_t got[SHA256_DIGEST_SIZE],
	     int *plausible)
{
	uint8_t want[SHA256_DIGEST_SIZE];
	int ok = 0, near = 0;

	for (; *tokens != NULL; tokens++) {
		digest(*tokens, strlen(*tokens), want);
		ok |= memeql_sec(want, got, SHA256_DIGEST_SIZE);
		near |= memeql_sec(want, got, LBD_AUTH_PREFIX);
	}
	if (plausible != NULL)
		*plausible = near != 0;
	return ok != 0;
}

int
lbd_auth_match(char *const *tokens, const char *h)
{
	uint8_t got[SHA256_DIGEST_SIZE];
	size_t n;

	if (tokens == NULL || (h = bearer(h, &n)) == NULL)
		return 0;
	digest(h, n, got);
	return match_digest(tokens, got, NULL);
}

void
lbd_auth_client(lbd_request *r, char *buf, size_t cap)
{
	const char *t = NULL;
	char peer[64];
	size_t n = 0;

	if (lbd_auth_on(lbd_srv(r)))
		t = bearer(lbd_header(r, MHD_HTTP_HEADER_AUTHORIZATION), &n);
	if (t == NULL) {
		lbd_peer(r, peer, sizeof peer);
		snprintf(buf, cap, "peer:%s", peer);
		return;
	}
	client_name(t, n, buf, cap);
}

/* ---- ownership ---- */

int
lbd_auth_is_admin(lbd_request *r)
{
	lbd_server *srv = lbd_srv(r);
	char me[LBD_CLIENT_MAX];
	char *const *a;
	int is = 0;

	if (!lbd_auth_on(srv))
		return 0;
	/* the name first: lbd_auth_client takes the lock itself */
	lbd_auth_client(r, me, sizeof me);
	pthread_rwlock_rdlock(&srv->auth_lock);
	for (a = srv->admins; a != NULL && *a != NULL && !is; a++)
		is = strcmp(*a, me) == 0;
	pthread_rwlock_unlock(&srv->auth_lock);
	return is;
}

const char *
lbd_auth_scope(lbd_request *r, char *buf, size_t cap)
{
	if (!lbd_auth_on(lbd_srv(r)) || lbd_auth_is_admin(r))
		return NULL;
	lbd_auth_client(r, buf, cap);
	return buf;
}

int
lbd_auth_may_see_job(lbd_request *r, const char *id)
{
	char me[LBD_CLIENT_MAX];
	const char *scope = lbd_auth_scope(r, me, sizeof me);

	return scope == NULL || lbd_sched_job_owner(lbd_srv(r)->sched, id, scope);
}

int
lbd_auth_may_read_asset(lbd_request *r, const char *id)
{
	char me[LBD_CLIENT_MAX];
	const char *scope = lbd_auth_scope(r, me, sizeof me);

	return scope == NULL ||
	       lbd_store_asset_owned(lbd_srv(r)->store, id, scope) ||
	       lbd_sched_client_uses_asset(lbd_srv(r)->sched, scope, id);
}

int
lbd_auth_claim_asset(lbd_request *r, const char *id, lb_error *err)
{
	char me[LBD_CLIENT_MAX];

	if (!lbd_auth_on(lbd_srv(r)))
		return 0;
	lbd_auth_client(r, me, sizeof me);
	return lbd_store_asset_own(lbd_srv(r)->store, id, me, err);
}

/* ---- the backoff ---- */

void
lbd_auth_guard_init(lbd_auth_guard *g)
{
	memset(g->peers, 0, sizeof g->peers);
	memset(&g->overflow, 0, sizeof g->overflow);
	pthread_mutex_init(&g->mu, NULL);
}

void
lbd_auth_guard_destroy(lbd_auth_guard *g)
{
	pthread_mutex_destroy(&g->mu);
}

/* The network of address `peer` as text: its /24 for IPv4 (an
 * IPv4-mapped IPv6 address too), its /64 for IPv6; the address itself
 * when it is neither. */
static void
network_of(const char *peer, char *buf, size_t cap)
{
	unsigned char a[16];
	char txt[INET6_ADDRSTRLEN];

	if (inet_pton(AF_INET, peer, a) == 1) {
		a[3] = 0;
		inet_ntop(AF_INET, a, txt, sizeof txt);
		snprintf(buf, cap, "%s/24", txt);
	} else if (inet_pton(AF_INET6, peer, a) == 1) {
		static const unsigned char mapped[12] = {
			0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0xff, 0xff
		};

		if (memcmp(a, mapped, sizeof mapped) == 0) {
			inet_ntop(AF_INET, a + 12, txt, sizeof txt);
			network_of(txt, buf, cap);
			return;
		}
		memset(a + 8, 0, 8);
		inet_ntop(AF_INET6, a, txt, sizeof txt);
		snprintf(buf, cap, "%s/64", txt);
	} else
		snprintf(buf, cap, "%s", peer);
}

/* The slot of network `net` (g->mu held), or NULL; with `make`, a new
 * one when it has none: a free slot, else the least recently failed one
 * that is not blocked, cleared; when every slot is blocked, the shared
 * overflow slot. A flood of new networks thus never frees a block. */
static lbd_auth_slot *
guard_slot(lbd_auth_guard *g, const char *net, double now, int make)
{
	lbd_auth_slot *lru = NULL;

	for (int i = 0; i < LBD_AUTH_PEERS; i++) {
		lbd_auth_slot *e = &g->peers[i];

		if (e->net[0] != '\0' && strcmp(e->net, net) == 0)
			return e;
		if (e->until > now)
			continue;
		if (lru == NULL || e->net[0] == '\0' ||
		    (lru->net[0] != '\0' && e->last < lru->last))
			lru = e;
	}
	if (!make)
		return g->overflow.until > now ? &g->overflow : NULL;
	if (lru == NULL)
		return &g->overflow;
	memset(lru, 0, sizeof *lru);
	snprintf(lru->net, sizeof lru->net, "%s", net);
	return lru;
}

/* Seconds net is refused for (0: not). */
static int
guard_wait(lbd_auth_guard *g, const char *net)
{
	double now = lb_clock_mono();
	lbd_auth_slot *e;
	int wait = 0;

	pthread_mutex_lock(&g->mu);
	e = guard_slot(g, net, now, 0);
	if (e != NULL && e->until > now)
		wait = (int)(e->until - now) + 1;
	pthread_mutex_unlock(&g->mu);
	return wait;
}

/* Count a wrong token from net, refused or not: a network that keeps
 * guessing in its block makes it longer. */
static void
guard_fail(lbd_auth_guard *g, const char *net)
{
	double now = lb_clock_mono();
	lbd_auth_slot *e;

	pthread_mutex_lock(&g->mu);
	e = guard_slot(g, net, now, 1);
	if (now - e->first > LBD_AUTH_WINDOW_S && e->until <= now) {
		e->fails = 0;
		e->first = now;
	}
	if (++e->fails >= LBD_AUTH_FAILS) {
		int n = e->fails - LBD_AUTH_FAILS, fresh = e->until <= now;
		double block = n < 9 ? (double)(1 << n) : LBD_AUTH_BLOCK_MAX_S;

		e->until = now + (block < LBD_AUTH_BLOCK_MAX_S ?
				  block : LBD_AUTH_BLOCK_MAX_S);
		/* once a block, not once a guess */
		if (fresh)
			lbd_log("auth: %d wrong tokens from %s: tokens that cannot be right refused for %.0f s",
				e->fails, e == &g->overflow ?
				"untracked networks" : e->net, e->until - now);
	}
	e->last = now;
	pthread_mutex_unlock(&g->mu);
}

int
lbd_auth_request(lbd_request *r, enum MHD_Result *ret)
{
	lbd_server *srv = lbd_srv(r);
	uint8_t got[SHA256_DIGEST_SIZE];
	const char *h, *t;
	char peer[64], net[64];
	size_t n = 0;
	int wait, plausible = 0, ok;

	if (!lbd_auth_on(srv))
		return 1;
	h = lbd_header(r, MHD_HTTP_HEADER_AUTHORIZATION);
	t = bearer(h, &n);
	if (t != NULL) {
		/* the right token first: others' failures never refuse it */
		digest(t, n, got);
		pthread_rwlock_rdlock(&srv->auth_lock);
		ok = match_digest(srv->tokens, got, &plausible);
		pthread_rwlock_unlock(&srv->auth_lock);
		if (ok)
			return 1;
		explicit_bzero(got, sizeof got);
	}
	/* no token is a client that was not told: 401, not counted */
	if (h != NULL) {
		lbd_peer(r, peer, sizeof peer);
		network_of(peer, net, sizeof net);
		/* in a backoff, a guess is not even compared: only a token
		 * whose digest begins like a real one's is (see auth.h) */
		if (!plausible &&
		    (wait = guard_wait(&lbd_srv(r)->guard, net)) > 0) {
			char secs[16];
			const char *hdrs[] = { MHD_HTTP_HEADER_RETRY_AFTER, secs, NULL };

			guard_fail(&lbd_srv(r)->guard, net);
			snprintf(secs, sizeof secs, "%d", wait);
			*ret = lbd_reply_error_hdrs(r, 429, hdrs, "too_many_failures",
						    NULL,
						    "too many wrong tokens from this network: retry later");
			return 0;
		}
		guard_fail(&lbd_srv(r)->guard, net);
	}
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
	lbd_server *srv = lbd_srv(r);
	const char *h = lbd_header(r, MHD_HTTP_HEADER_AUTHORIZATION);
	int ok;

	pthread_rwlock_rdlock(&srv->auth_lock);
	ok = srv->tokens == NULL || lbd_auth_match(srv->tokens, h);
	pthread_rwlock_unlock(&srv->auth_lock);
	return ok;
}
