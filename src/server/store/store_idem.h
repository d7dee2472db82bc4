/* Idempotency keys of job submissions (the IETF httpapi draft's
 * Idempotency-Key): per client, the first request's body fingerprint and
 * the job it made, kept 24 hours in memory and in STATE/idempotency.log
 * (appended and synced as each key is used, compacted at open), so that a
 * retried POST after a timeout or a restart finds its job instead of
 * making a second one. Thread-safe. */
#ifndef LBD_STORE_IDEM_H
#define LBD_STORE_IDEM_H

#include <stddef.h>

#include "core/error.h"
#include "server/store/store.h"

#define LBD_IDEM_KEY_MAX 255		/* bytes of a key */
#define LBD_IDEM_TTL (24.0 * 3600)	/* seconds a key is kept */
#define LBD_IDEM_MAX 65536		/* keys kept at once */
#define LBD_IDEM_FP_LEN 32		/* a body fingerprint: SHA-256 */

typedef struct lbd_idem lbd_idem;

/* What a claim found. */
typedef enum lbd_idem_verdict {
	LBD_IDEM_NEW = 0,	/* claimed: the caller submits, then commits
				 * or releases */
	LBD_IDEM_REPLAY,	/* used before with this body: *job_id */
	LBD_IDEM_REUSED,	/* used before with another body */
	LBD_IDEM_BUSY,		/* claimed by a request still in progress */
	LBD_IDEM_FULL		/* LBD_IDEM_MAX keys are in use */
} lbd_idem_verdict;

/* The table of state dir `dir`: its log read (keys older than
 * LBD_IDEM_TTL at `now`, CLOCK_REALTIME seconds, dropped) and rewritten
 * without them. NULL with err only when out of memory; a log that cannot
 * be read or rewritten (a read-only state dir) leaves err set (LB_EIO,
 * to log) and the table with what could be read, so the daemon serves on
 * (its commits then fail, each logged). */
lbd_idem *lbd_idem_open(const char *dir, double now, lb_error *err);

void lbd_idem_free(lbd_idem *t);

/* Claim key `key` of client `client` for a request whose body has
 * fingerprint fp, at `now`: NEW (claimed), or what it was used for. A key
 * whose use is older than LBD_IDEM_TTL is free again. */
lbd_idem_verdict lbd_idem_claim(lbd_idem *t, const char *client,
				const char *key,
				const unsigned char fp[LBD_IDEM_FP_LEN],
				double now, char job_id[LBD_JOB_ID_LEN + 1]);

/* The claimed key made job `job_id`: kept, and appended to the log and
 * synced. 0, or -1 with err (the log could not be written: the key is
 * kept in memory all the same). */
int lbd_idem_commit(lbd_idem *t, const char *client, const char *key,
		    const char *job_id, lb_error *err);

/* The claim's request made no job (refused, failed): the key is free. */
void lbd_idem_release(lbd_idem *t, const char *client, const char *key);

/* Keys kept now (committed, within their 24 hours), for /metrics. */
size_t lbd_idem_count(lbd_idem *t, double now);

#endif
