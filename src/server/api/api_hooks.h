/* Webhooks (Standard Webhooks): a job's "webhook" URL is POSTed the job's
 * status document when it ends (succeeded, failed, canceled) and, when
 * asked, as it progresses, signed with webhook_secret, by a thread of its
 * own (libcurl, 10 s a try, no redirects, only to the addresses of
 * webhook_hosts), with retries after 5 s, 1 min, 10 min and 1 h. What is
 * still to deliver lives in STATE/webhooks/, a job's hook in its folder
 * (webhook.json): both survive a restart. */
#ifndef LBD_API_HOOKS_H
#define LBD_API_HOOKS_H

#include <jansson.h>

#include "core/error.h"

struct lbd_server;
typedef struct lbd_hooks lbd_hooks;

/* The events a hook may ask for, as a bit set. */
enum {
	LBD_HOOK_SUCCEEDED = 1u << 0,
	LBD_HOOK_FAILED = 1u << 1,
	LBD_HOOK_CANCELED = 1u << 2,
	LBD_HOOK_PROGRESS = 1u << 3
};
#define LBD_HOOK_DEFAULT (LBD_HOOK_SUCCEEDED | LBD_HOOK_FAILED | LBD_HOOK_CANCELED)
#define LBD_HOOK_URL_MAX 2048

/* A job's hook as its document asked for it. */
typedef struct lbd_hook_spec {
	char url[LBD_HOOK_URL_MAX];	/* "" = none */
	unsigned events;
} lbd_hook_spec;

/* What a message's body is made of: the job's status document
 * (lbd_api_job_status), NULL when it cannot be made. */
typedef json_t *(*lbd_hook_doc_fn)(struct lbd_server *srv, const char *id);

/* Start the delivery thread of srv (its config, store and scheduler):
 * the pending deliveries and the hooks of unfinished jobs read back.
 * 0, or -1 with err. */
int lbd_hooks_start(struct lbd_server *srv, lbd_hook_doc_fn doc,
		    lb_error *err);

/* Stop it (a delivery under way ends within its 10 s); NULL is a no-op. */
void lbd_hooks_stop(lbd_hooks *h);

/* Take "webhook" and "webhook_events" out of a job document (they are
 * the daemon's, not the renderer's) into *out and check them: the URL
 * http(s), its host one of webhook_hosts, the events known. 0, or -1
 * with an LB_EINVAL err naming the field. */
int lbd_hooks_take(const struct lbd_server *srv, json_t *doc,
		   lbd_hook_spec *out, lb_error *err);

/* Job id (just submitted) has hook `spec`: kept in its folder, watched. */
void lbd_hooks_watch(lbd_hooks *h, const char *id, const lbd_hook_spec *spec);

/* The status document's "webhook" of job id: {url, events, attempts,
 * last_status, delivered}; NULL when it has none. */
json_t *lbd_hooks_job_json(lbd_hooks *h, const char *id);

/* For /metrics: deliveries made, failed for good, tries, still pending. */
typedef struct lbd_hook_stats {
	unsigned long long delivered, failed, attempts;
	unsigned pending;
} lbd_hook_stats;
void lbd_hooks_stats(lbd_hooks *h, lbd_hook_stats *out);

#endif
