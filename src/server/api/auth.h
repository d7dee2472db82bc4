/* Bearer-token access control of litblitd: the tokens file, the
 * constant-time check of "Authorization: Bearer <token>", and the 401
 * answer. Routes marked public skip it. */
#ifndef LBD_AUTH_H
#define LBD_AUTH_H

#include <pthread.h>

#include "core/error.h"
#include "server/http/http.h"

/* The backoff after wrong tokens (see litblitd(8), "Authentication").
 * Failures are counted per network, a /24 for IPv4 and a /64 for IPv6
 * (an address is in its network): after LBD_AUTH_FAILS wrong tokens
 * within LBD_AUTH_WINDOW_S seconds the network is blocked for 1 s,
 * doubling with each further failure (refused ones too) up to
 * LBD_AUTH_BLOCK_MAX_S. A block
 * refuses (429) only tokens that cannot be right: those whose digest does
 * not begin with the LBD_AUTH_PREFIX bytes of any configured token's. So
 * a right token is always checked and never refused for others' wrong
 * ones, while guesses from a blocked network are not even compared. The
 * table is bounded: a new network takes the least recently failed slot
 * that is not blocked; when every slot is blocked, failures count in one
 * shared overflow slot, which then blocks for every untracked network. */
#define LBD_AUTH_FAILS 10
#define LBD_AUTH_WINDOW_S 60
#define LBD_AUTH_BLOCK_MAX_S 300
#define LBD_AUTH_PEERS 256
#define LBD_AUTH_PREFIX 4

typedef struct lbd_auth_slot {
	char net[64];		/* "192.0.2.0/24", "2001:db8::/64"; "" free */
	int fails;
	double first, last, until;	/* CLOCK_MONOTONIC */
} lbd_auth_slot;

typedef struct lbd_auth_guard {
	pthread_mutex_t mu;
	lbd_auth_slot peers[LBD_AUTH_PEERS];
	lbd_auth_slot overflow;	/* every network without a slot */
} lbd_auth_guard;

void lbd_auth_guard_init(lbd_auth_guard *g);
void lbd_auth_guard_destroy(lbd_auth_guard *g);

/* Read the tokens file: one token per line, or "admin TOKEN" for a token
 * that sees every client's jobs and assets; surrounding blanks trimmed,
 * blank lines and lines starting with '#' ignored. The file is opened
 * without blocking and must be a regular file (a FIFO or a device is
 * refused at once). A file readable by every user is accepted with a
 * warning in the log. Two tokens whose client names (lbd_auth_client)
 * would be the same are refused. On success *tokens is a malloc'd
 * NULL-terminated array of malloc'd strings, every token (free it with
 * lbd_auth_free), and, when admins is not NULL, *admins the client names
 * ("token:<12 hex>") of the admin tokens, NULL-terminated (possibly
 * empty; lbd_auth_free too). A file without any token is an error, as it
 * would lock every client out. -1 with err (LB_EIO, LB_EINVAL, LB_ELIMIT),
 * *tokens and *admins untouched. */
int lbd_auth_load(const char *path, char ***tokens, char ***admins,
		  lb_error *err);

/* Free what lbd_auth_load returned; NULL is a no-op. */
void lbd_auth_free(char **tokens);

struct lbd_server;	/* api.h */

/* The tokens in use (srv->tokens, srv->admins) are read by the request
 * threads under srv->auth_lock, and swapped under it by lbd_auth_reload;
 * the functions below that take a request take the lock themselves (none
 * while holding it). init: 0, or -1 (the lock could not be made);
 * destroy only after init. */
int lbd_auth_lock_init(struct lbd_server *srv);
void lbd_auth_lock_destroy(struct lbd_server *srv);

/* 1 if srv checks bearer tokens. Fixed for the daemon's life: it is on
 * with a tokens_file, and a reload swaps one list for another, never for
 * none. */
int lbd_auth_on(struct lbd_server *srv);

/* Read srv->cfg.tokens_file again (SIGHUP) as lbd_auth_load does, and
 * swap the tokens and admin names in use for what it holds now; the old
 * lists are freed once no request thread can be reading them. A file
 * with no token is not an error here: authentication stays on and every
 * token is refused (401) until the file has one again and is reloaded,
 * since turning authentication off, or keeping tokens the file no longer
 * has, is not what the one who emptied it meant. On success 0 with
 * *ntokens and *nadmins the new counts; -1 with err (as lbd_auth_load's,
 * naming the file and the problem) and the tokens in use untouched. Call
 * only with auth on (lbd_auth_on), from one thread at a time. */
int lbd_auth_reload(struct lbd_server *srv, int *ntokens, int *nadmins,
		    lb_error *err);

/* 1 if the Authorization header value `authorization` (may be NULL) is
 * "Bearer <t>" with t one of `tokens`. Every token is compared, through
 * SHA-256 digests and a constant-time comparison, so the time taken does
 * not depend on how much of a token matched or which one. */
int lbd_auth_match(char *const *tokens, const char *authorization);

/* The client r counts against for quotas and fair scheduling: with
 * tokens, "token:" and the first 12 hex digits of its token's SHA-256
 * (the token itself is never shown); without, "peer:" and its address.
 * buf: LBD_CLIENT_MAX bytes (sched.h). */
void lbd_auth_client(lbd_request *r, char *buf, size_t cap);

/* 1 if r's Authorization header passes lbd_auth_request (nothing
 * queued): the check made before a request body is read. */
int lbd_auth_credentials_ok(lbd_request *r);

/* 1 if r's client is an admin token (see lbd_auth_load). */
int lbd_auth_is_admin(lbd_request *r);

/* The owner r's jobs and assets get and the owner filter of what it may
 * see: NULL when every client sees everything (no tokens, or an admin
 * token), else its client name (lbd_auth_client) in buf
 * (LBD_CLIENT_MAX bytes). */
const char *lbd_auth_scope(lbd_request *r, char *buf, size_t cap);

/* 1 if r may see job id: no tokens, an admin token, or the token that
 * submitted it. A job r may not see is answered exactly as one that does
 * not exist. */
int lbd_auth_may_see_job(lbd_request *r, const char *id);

/* 1 if r may read asset id: no tokens, an admin token, a token that
 * uploaded those bytes (lbd_store_asset_owned), or the owner of a job
 * that uses it (lbd_sched_client_uses_asset). */
int lbd_auth_may_read_asset(lbd_request *r, const char *id);

/* Record r's client as an owner of stored asset id (a no-op without
 * tokens): 0, or -1 with err. */
int lbd_auth_claim_asset(lbd_request *r, const char *id, lb_error *err);

/* Check r against its server's tokens (NULL: no authentication, always 1).
 * A right token always passes. A wrong one from a network in its backoff
 * gets 429 "too_many_failures" with Retry-After when it cannot be right
 * (see LBD_AUTH_PREFIX); any other wrong one counts a failure.
 * On failure queues 401 with "WWW-Authenticate: Bearer" and a JSON error
 * and returns 0; *ret receives what queueing returned. */
int lbd_auth_request(lbd_request *r, enum MHD_Result *ret);

#endif
