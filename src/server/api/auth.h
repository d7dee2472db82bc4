/* Bearer-token access control of litblitd: the tokens file, the
 * constant-time check of "Authorization: Bearer <token>", and the 401
 * answer. Routes marked public skip it. */
#ifndef LBD_AUTH_H
#define LBD_AUTH_H

#include <pthread.h>

#include "core/error.h"
#include "server/http/http.h"

/* Failed authentications per peer address, for a backoff: after
 * LBD_AUTH_FAILS wrong tokens within LBD_AUTH_WINDOW_S seconds, the peer
 * is refused (429 with Retry-After) for 1 s, doubling with each further
 * failure up to LBD_AUTH_BLOCK_MAX_S. A fixed table: the least recently
 * failed peer makes room. */
#define LBD_AUTH_FAILS 10
#define LBD_AUTH_WINDOW_S 60
#define LBD_AUTH_BLOCK_MAX_S 300
#define LBD_AUTH_PEERS 256

typedef struct lbd_auth_guard {
	pthread_mutex_t mu;
	struct {
		char peer[64];
		int fails;
		double first, last, until;	/* CLOCK_MONOTONIC */
	} peers[LBD_AUTH_PEERS];
} lbd_auth_guard;

void lbd_auth_guard_init(lbd_auth_guard *g);
void lbd_auth_guard_destroy(lbd_auth_guard *g);

/* Read the tokens file: one token per line, surrounding blanks trimmed,
 * blank lines and lines starting with '#' ignored. A file readable by
 * every user is accepted with a warning in the log. On success *tokens is
 * a malloc'd NULL-terminated array of malloc'd strings (free it with
 * lbd_auth_free); a file without any token is an error, as it would lock
 * every client out. -1 with err (LB_EIO, LB_EINVAL), *tokens untouched. */
int lbd_auth_load(const char *path, char ***tokens, lb_error *err);

/* Free what lbd_auth_load returned; NULL is a no-op. */
void lbd_auth_free(char **tokens);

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

/* Check r against its server's tokens (NULL: no authentication, always 1).
 * A peer in its backoff gets 429 "too_many_failures" with Retry-After,
 * whatever it sends; a wrong token counts a failure, a right one clears
 * them.
 * On failure queues 401 with "WWW-Authenticate: Bearer" and a JSON error
 * and returns 0; *ret receives what queueing returned. */
int lbd_auth_request(lbd_request *r, enum MHD_Result *ret);

#endif
