/* Idempotency-Key on POST /api/v1/jobs (the IETF httpapi draft): the
 * first request with a key claims it for its client (lbd_auth_client)
 * and its body's fingerprint; the job it makes is kept with it for 24
 * hours (store_idem.h). A retry with the same key and body is answered
 * with that job (202, as the first, Idempotent-Replayed: true), another
 * body with 422 idempotency_key_reused, and one that comes while the
 * first is still being taken with 409 idempotency_key_in_use. */
#include <config.h>

#include "server/api/api.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <nettle/sha2.h>

#include "core/clock.h"
#include "server/log.h"

typedef struct idem_hold {
	lbd_idem *t;
	char client[LBD_CLIENT_MAX];
	char key[LBD_IDEM_KEY_MAX + 1];
	int committed;
} idem_hold;

static void
hold_free(void *p)
{
	idem_hold *h = p;

	if (!h->committed)
		lbd_idem_release(h->t, h->client, h->key);
	free(h);
}

/* The key of the header: a structured-field string ("...", as the draft
 * writes it) or a bare token, 1..LBD_IDEM_KEY_MAX printable ASCII
 * characters. 0, or -1 for one that is neither. */
static int
parse_key(const char *v, char *out)
{
	size_t n = strlen(v);

	if (n >= 2 && v[0] == '"' && v[n - 1] == '"') {
		v++;
		n -= 2;
	}
	if (n == 0 || n > LBD_IDEM_KEY_MAX)
		return -1;
	for (size_t i = 0; i < n; i++)
		if (v[i] < 0x20 || v[i] > 0x7e || v[i] == '"' || v[i] == '\\')
			return -1;
	memcpy(out, v, n);
	out[n] = '\0';
	return 0;
}

/* The request's body as one fingerprint: a JSON body's bytes, or each
 * multipart part's name, file name and bytes, length-prefixed. */
static void
fingerprint(const lbd_request *r, unsigned char fp[LBD_IDEM_FP_LEN])
{
	struct sha256_ctx c;

	sha256_init(&c);
	if (r->nparts == 0) {
		sha256_update(&c, r->body_len, r->body != NULL ? r->body :
			      (const uint8_t *)"");
	}
	for (size_t i = 0; i < r->nparts; i++) {
		const lbd_part *p = &r->parts[i];
		const char *fields[2] = { p->name, p->filename };

		for (int k = 0; k < 2; k++) {
			uint64_t n = fields[k] != NULL ? strlen(fields[k]) : UINT64_MAX;

			sha256_update(&c, sizeof n, (const uint8_t *)&n);
			if (fields[k] != NULL)
				sha256_update(&c, (size_t)n, (const uint8_t *)fields[k]);
		}
		{
			uint64_t n = p->len;

			sha256_update(&c, sizeof n, (const uint8_t *)&n);
			sha256_update(&c, p->len, p->data);
		}
	}
	sha256_digest(&c, LBD_IDEM_FP_LEN, fp);
}

/* The first request's answer again: the job's status document now (or,
 * once it was deleted, its id and "deleted"). */
static enum MHD_Result
replay(lbd_request *r, const char *id)
{
	char location[96];
	const char *hdrs[] = { MHD_HTTP_HEADER_LOCATION, location,
			       "Idempotent-Replayed", "true", NULL };
	json_t *doc = lbd_api_job_status(lbd_srv(r), id);

	snprintf(location, sizeof location, "/api/v1/jobs/%s", id);
	if (doc == NULL)
		doc = json_pack("{s:s,s:s}", "id", id, "status", "deleted");
	return lbd_reply_json_hdrs(r, MHD_HTTP_ACCEPTED, doc, hdrs);
}

int
lbd_api_idem_begin(lbd_request *r, enum MHD_Result *ret)
{
	static const char *const retry[] = { MHD_HTTP_HEADER_RETRY_AFTER, "1", NULL };
	const char *v = lbd_header(r, "Idempotency-Key");
	unsigned char fp[LBD_IDEM_FP_LEN];
	char job[LBD_JOB_ID_LEN + 1];
	lbd_server *srv = lbd_srv(r);
	idem_hold *h;

	if (v == NULL || r->hold != NULL)
		return 0;	/* none, or claimed on the first call */
	h = calloc(1, sizeof *h);
	if (h == NULL) {
		*ret = lbd_reply_error(r, MHD_HTTP_SERVICE_UNAVAILABLE,
				       "out_of_memory", NULL,
				       "out of memory reading Idempotency-Key");
		return -1;
	}
	if (parse_key(v, h->key) < 0) {
		free(h);
		*ret = lbd_reply_error(r, MHD_HTTP_BAD_REQUEST, "bad_request",
				       "Idempotency-Key",
				       "Idempotency-Key: must be 1 to %d printable ASCII characters, as a bare token or a quoted string",
				       LBD_IDEM_KEY_MAX);
		return -1;
	}
	if (srv->idem == NULL) {
		free(h);
		*ret = lbd_reply_error(r, MHD_HTTP_SERVICE_UNAVAILABLE,
				       "shutting_down", "Idempotency-Key",
				       "Idempotency-Key: this server keeps no keys");
		return -1;
	}
	h->t = srv->idem;
	lbd_auth_client(r, h->client, sizeof h->client);
	fingerprint(r, fp);
	switch (lbd_idem_claim(srv->idem, h->client, h->key, fp, lb_clock_real(),
			       job)) {
	case LBD_IDEM_NEW:
		r->hold = h;
		r->hold_free = hold_free;
		return 0;
	case LBD_IDEM_REPLAY:
		free(h);
		*ret = replay(r, job);
		return -1;
	case LBD_IDEM_REUSED:
		free(h);
		*ret = lbd_reply_error(r, 422, "idempotency_key_reused",
				       "Idempotency-Key",
				       "Idempotency-Key: this key was used in the last 24 hours with another request body; use a new key for a new job");
		return -1;
	case LBD_IDEM_BUSY:
		free(h);
		*ret = lbd_reply_error_hdrs(r, MHD_HTTP_CONFLICT, retry,
					    "idempotency_key_in_use",
					    "Idempotency-Key",
					    "Idempotency-Key: a request with this key is still being taken; retry it in a moment");
		return -1;
	case LBD_IDEM_FULL:
	default:
		free(h);
		*ret = lbd_reply_error_hdrs(r, MHD_HTTP_SERVICE_UNAVAILABLE, retry,
					    "too_many_idempotency_keys",
					    "Idempotency-Key",
					    "Idempotency-Key: %d keys are kept for the last 24 hours already; retry later or without a key",
					    LBD_IDEM_MAX);
		return -1;
	}
}

void
lbd_api_idem_done(lbd_request *r, const char *job_id)
{
	idem_hold *h = r->hold;
	lb_error err;

	if (h == NULL || r->hold_free != hold_free)
		return;
	lb_error_clear(&err);
	if (lbd_idem_commit(h->t, h->client, h->key, job_id, &err) < 0)
		lbd_log("idempotency: %s", err.msg);
	h->committed = 1;
}
