/* One litblitd inside the fuzzing process, for fuzz_http and
 * fuzz_multipart: the real store, scheduler and HTTP layer (every route
 * and handler), started once with small limits in a temporary state dir,
 * and one connection per input that carries the input's bytes to it and
 * reads the whole reply. */
#ifndef LB_FUZZ_DAEMON_H
#define LB_FUZZ_DAEMON_H

#include <stddef.h>
#include <stdint.h>

/* The daemon's one bearer token (its tokens file holds only this). */
#define FZ_TOKEN "fuzz-token-6d3c0a1e"

/* In a request these are replaced by the ids of a job that exists and has
 * rendered all its frames and layers, and of its two assets, so that
 * inputs reach the handlers of a real job rather than only their 404. */
#define FZ_JOB_MARK "@JOB@"
#define FZ_EXEMPLAR_MARK "@EXEMPLAR@"
#define FZ_NORMAL_MARK "@NORMAL@"

typedef struct fz_reply {
	unsigned status;	/* of the first final (non-1xx) response; 0 none */
	size_t bytes;		/* reply bytes read */
	int closed;		/* the daemon closed the connection (EOF) */
	int timed_out;		/* not closed within the 30 s */
	char head[512];		/* the reply's first bytes, NUL-terminated */
} fz_reply;

/* Start the daemon unless it runs already. Aborts (fz_fail) when it
 * cannot. */
void fz_daemon_start(void);

/* req with the marks replaced (the fixed job made again first when an
 * input has canceled or deleted it); malloc'd, *outlen its length. */
unsigned char *fz_daemon_expand(const uint8_t *req, size_t len,
				size_t *outlen);

/* fz_daemon_send of fz_daemon_expand's bytes. */
void fz_daemon_exchange(const uint8_t *req, size_t len, fz_reply *out);

/* Hand the bytes to the daemon over a fresh connection (a socketpair
 * given to MHD_add_connection), half-close it once the daemon has read
 * everything, and read until the daemon closes it (30 s at most). Aborts
 * when the reply is not HTTP (status line, code 100..599), is a 500, or
 * neither its first byte nor the close has come after 5 s. Every few
 * hundred calls the inputs' jobs and unreferenced assets are removed, so
 * the state dir stays small. */
void fz_daemon_send(const unsigned char *msg, size_t len, fz_reply *out);

#endif
