/* The webhooks' delivery thread (api_hooks.h). It watches each job with a
 * hook through the scheduler's events (lbd_sched_subscribe: the wake only
 * signals this thread), queues a delivery when an asked-for event comes
 * (the status document as it is then), and delivers what is due with
 * libcurl, never on an HTTP or render thread. A delivery is a file in
 * STATE/webhooks/ from when it is queued until it is delivered or given
 * up, so a restart resumes it with its attempts. */
#include <config.h>

#include "server/api/api_hooks.h"

#include <arpa/inet.h>
#include <dirent.h>
#include <errno.h>
#include <netdb.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include <curl/curl.h>
#include <nettle/base64.h>
#include <nettle/hmac.h>

#include "core/clock.h"
#include "io/file.h"
#include "server/api/api.h"
#include "server/log.h"

#define TRY_TIMEOUT_S 10
#define PROGRESS_MIN_S 2.0	/* at most one progress delivery per job */
static const double backoff_s[] = { 5, 60, 600, 3600 };	/* after try 1.. */
#define MAX_TRIES ((int)(sizeof backoff_s / sizeof backoff_s[0]) + 1)

static const char *const event_names[] = {
	"succeeded", "failed", "canceled", "progress", NULL
};

/* A delivery: one message, the same id on every try. */
typedef struct delivery {
	struct delivery *next;
	char id[48];			/* "msg_" + 32 hex */
	char job[LBD_JOB_ID_LEN + 1];
	char url[LBD_HOOK_URL_MAX];
	char event[16];
	char *body;
	int tries;
	double next_at;			/* CLOCK_REALTIME */
	int progress;			/* a progress message (coalesced) */
} delivery;

/* A job with a hook. */
typedef struct hook_job {
	struct hook_job *next;
	char id[LBD_JOB_ID_LEN + 1];
	lbd_hook_spec spec;
	lbd_sub *sub;			/* NULL once its end is queued */
	uint64_t last;			/* the last event read */
	int woken;
	int progress_due;		/* a progress message waits its turn */
	double last_progress;
	int attempts, last_status, delivered;
	struct lbd_hooks *h;
} hook_job;

struct lbd_hooks {
	lbd_server *srv;
	lbd_hook_doc_fn doc;		/* a message's body */
	pthread_t thread;
	pthread_mutex_t mu;
	pthread_cond_t cond;
	int quit;
	hook_job *jobs;
	delivery *queue;
	unsigned char key[64];		/* the secret's bytes */
	size_t keylen;
	char dir[4096];			/* STATE/webhooks */
	lbd_hook_stats stats;
};

static unsigned
event_bit(const char *name)
{
	for (int i = 0; event_names[i] != NULL; i++)
		if (strcmp(name, event_names[i]) == 0)
			return 1u << i;
	return 0;
}

/* The host of url (brackets off an IPv6 literal) and its port; 0, or -1
 * for what is not an http(s) URL. */
static int
url_parts(const char *url, char *host, size_t cap, long *port, int *https)
{
	CURLU *u = curl_url();
	char *scheme = NULL, *h = NULL, *p = NULL;
	int rc = -1;

	if (u != NULL &&
	    curl_url_set(u, CURLUPART_URL, url, 0) == CURLUE_OK &&
	    curl_url_get(u, CURLUPART_SCHEME, &scheme, 0) == CURLUE_OK &&
	    curl_url_get(u, CURLUPART_HOST, &h, 0) == CURLUE_OK &&
	    curl_url_get(u, CURLUPART_PORT, &p, CURLU_DEFAULT_PORT) == CURLUE_OK &&
	    (strcmp(scheme, "http") == 0 || strcmp(scheme, "https") == 0)) {
		size_t n = strlen(h);
		const char *s = h;

		if (n >= 2 && h[0] == '[' && h[n - 1] == ']') {
			s = h + 1;
			n -= 2;
		}
		if (n > 0 && n < cap) {
			memcpy(host, s, n);
			host[n] = '\0';
			*port = strtol(p, NULL, 10);
			*https = strcmp(scheme, "https") == 0;
			rc = 0;
		}
	}
	curl_free(scheme);
	curl_free(h);
	curl_free(p);
	curl_url_cleanup(u);
	return rc;
}

/* 1 if `host` is one of webhook_hosts' names or addresses. */
static int
host_listed(const char *list, const char *host)
{
	char buf[1024], *save = NULL;

	snprintf(buf, sizeof buf, "%s", list);
	for (char *t = strtok_r(buf, " ,\t", &save); t != NULL;
	     t = strtok_r(NULL, " ,\t", &save))
		if (strcasecmp(t, host) == 0)
			return 1;
	return 0;
}

int
lbd_hooks_take(const lbd_server *srv, json_t *doc, lbd_hook_spec *out,
	       lb_error *err)
{
	json_t *u = json_object_get(doc, "webhook");
	json_t *ev = json_object_get(doc, "webhook_events");
	char host[256];
	long port;
	int https;

	memset(out, 0, sizeof *out);
	out->events = LBD_HOOK_DEFAULT;
	if (u == NULL && ev == NULL)
		return 0;
	if (u == NULL)
		return lb_error_set(err, LB_EINVAL, "webhook_events",
				    "webhook_events: only with a webhook");
	if (!json_is_string(u) || json_string_length(u) >= LBD_HOOK_URL_MAX ||
	    url_parts(json_string_value(u), host, sizeof host, &port, &https) < 0)
		return lb_error_set(err, LB_EINVAL, "webhook",
				    "webhook: must be an http:// or https:// URL of at most %d bytes",
				    LBD_HOOK_URL_MAX - 1);
	if (srv->cfg.webhook_hosts[0] == '\0')
		return lb_error_set(err, LB_EINVAL, "webhook",
				    "webhook: this server delivers no webhooks (its webhook_hosts is empty)");
	if (!host_listed(srv->cfg.webhook_hosts, host))
		return lb_error_set(err, LB_EINVAL, "webhook",
				    "webhook: the host %.200s is not one of this server's webhook_hosts (%.300s)",
				    host, srv->cfg.webhook_hosts);
	snprintf(out->url, sizeof out->url, "%s", json_string_value(u));
	if (ev != NULL) {
		size_t i;
		json_t *e;

		if (!json_is_array(ev) || json_array_size(ev) == 0)
			return lb_error_set(err, LB_EINVAL, "webhook_events",
					    "webhook_events: must be a non-empty array of succeeded, failed, canceled, progress");
		out->events = 0;
		json_array_foreach(ev, i, e) {
			unsigned b = json_is_string(e) ? event_bit(json_string_value(e)) : 0;

			if (b == 0)
				return lb_error_set(err, LB_EINVAL, "webhook_events",
						    "webhook_events[%zu]: must be one of succeeded, failed, canceled, progress",
						    i);
			if (out->events & b)
				return lb_error_set(err, LB_EINVAL, "webhook_events",
						    "webhook_events[%zu]: '%s' is listed twice",
						    i, json_string_value(e));
			out->events |= b;
		}
	}
	json_object_del(doc, "webhook");
	json_object_del(doc, "webhook_events");
	return 0;
}

/* ---- persistence ---- */

static json_t *
events_json(unsigned events)
{
	json_t *a = json_array();

	for (int i = 0; event_names[i] != NULL; i++)
		if (events & (1u << i))
			json_array_append_new(a, json_string(event_names[i]));
	return a;
}

/* webhook.json in the job's folder: the hook and where it stands. */
static void
save_job(lbd_hooks *h, const hook_job *j)
{
	json_t *doc = json_pack("{s:s,s:o,s:i,s:i,s:b,s:b}", "url", j->spec.url,
				"events", events_json(j->spec.events),
				"attempts", j->attempts,
				"last_status", j->last_status,
				"delivered", j->delivered, "ended", j->sub == NULL);
	char *text = doc != NULL ? json_dumps(doc, JSON_COMPACT) : NULL;
	lb_error err;

	if (text != NULL &&
	    lbd_store_job_write(h->srv->store, j->id, "webhook.json", text, &err) < 0)
		lbd_log("webhook of job %s: %s", j->id, err.msg);
	free(text);
	json_decref(doc);
}

static void
delivery_path(const lbd_hooks *h, const delivery *d, char *buf, size_t cap)
{
	snprintf(buf, cap, "%s/%s.json", h->dir, d->id);
}

static void
save_delivery(lbd_hooks *h, const delivery *d)
{
	char path[4200];
	json_t *doc = json_pack("{s:s,s:s,s:s,s:s,s:s,s:i,s:f,s:b}", "id", d->id,
				"job", d->job, "url", d->url, "event", d->event,
				"body", d->body, "tries", d->tries, "next_at",
				d->next_at, "progress", d->progress);
	char *text = doc != NULL ? json_dumps(doc, JSON_COMPACT) : NULL;
	lb_error err;

	delivery_path(h, d, path, sizeof path);
	lb_error_clear(&err);
	if (text == NULL ||
	    lb_file_write_atomic(path, text, strlen(text), &err) < 0)
		lbd_log("webhook delivery %s: not saved: %s", d->id,
			text == NULL ? "out of memory" : err.msg);
	free(text);
	json_decref(doc);
}

static void
delivery_free(delivery *d)
{
	if (d == NULL)
		return;
	free(d->body);
	free(d);
}

static hook_job *
find_job(lbd_hooks *h, const char *id)
{
	for (hook_job *j = h->jobs; j != NULL; j = j->next)
		if (strcmp(j->id, id) == 0)
			return j;
	return NULL;
}

static void
wake(void *ctx)
{
	hook_job *j = ctx;
	lbd_hooks *h = j->h;

	pthread_mutex_lock(&h->mu);
	j->woken = 1;
	pthread_cond_signal(&h->cond);
	pthread_mutex_unlock(&h->mu);
}

/* Queue a message of job j (h->mu held); a pending progress message of
 * the job not tried yet is replaced rather than queued again. */
static void
enqueue(lbd_hooks *h, hook_job *j, const char *event, int progress)
{
	char rnd[LBD_JOB_ID_LEN + 1], *body;
	delivery *d, **tail;
	json_t *doc;

	/* the document without the lock: it asks this file for the job's
	 * "webhook" (j stays: only lbd_hooks_stop frees jobs) */
	pthread_mutex_unlock(&h->mu);
	doc = h->doc(h->srv, j->id);
	body = doc != NULL ? json_dumps(doc, JSON_COMPACT) : NULL;
	json_decref(doc);
	pthread_mutex_lock(&h->mu);
	if (body == NULL) {
		lbd_log("webhook of job %s: no status document (out of memory)", j->id);
		return;
	}
	for (d = h->queue; d != NULL && progress; d = d->next)
		if (d->progress && d->tries == 0 && strcmp(d->job, j->id) == 0) {
			free(d->body);
			d->body = body;
			save_delivery(h, d);
			return;
		}
	d = calloc(1, sizeof *d);
	if (d == NULL || lbd_store_new_job_id(rnd, NULL) < 0) {
		free(d);
		free(body);
		return;
	}
	snprintf(d->id, sizeof d->id, "msg_%s", rnd);
	memcpy(d->job, j->id, sizeof d->job);
	snprintf(d->url, sizeof d->url, "%s", j->spec.url);
	snprintf(d->event, sizeof d->event, "%s", event);
	d->body = body;
	d->next_at = lb_clock_real();
	d->progress = progress;
	save_delivery(h, d);
	for (tail = &h->queue; *tail != NULL; tail = &(*tail)->next)
		;
	*tail = d;
	h->stats.pending++;
}

/* ---- a try ---- */

/* The first address of host that webhook_hosts allows (its literal
 * addresses and what its names resolve to now), into addr. 0, or -1
 * with why in msg. */
static int
allowed_address(const char *list, const char *host, long port, char *addr,
		size_t cap, char *msg, size_t mcap)
{
	struct addrinfo hints = { .ai_socktype = SOCK_STREAM }, *res = NULL;
	char allowed[64][INET6_ADDRSTRLEN], buf[1024], *save = NULL;
	int na = 0, rc = -1;
	char portstr[16];

	snprintf(portstr, sizeof portstr, "%ld", port);
	snprintf(buf, sizeof buf, "%s", list);
	for (char *t = strtok_r(buf, " ,\t", &save); t != NULL && na < 64;
	     t = strtok_r(NULL, " ,\t", &save)) {
		struct addrinfo *r = NULL;

		if (getaddrinfo(t, NULL, &hints, &r) != 0)
			continue;
		for (struct addrinfo *a = r; a != NULL && na < 64; a = a->ai_next)
			if (getnameinfo(a->ai_addr, a->ai_addrlen, allowed[na],
					sizeof allowed[na], NULL, 0,
					NI_NUMERICHOST) == 0)
				na++;
		freeaddrinfo(r);
	}
	if (getaddrinfo(host, portstr, &hints, &res) != 0) {
		snprintf(msg, mcap, "%.200s does not resolve", host);
		return -1;
	}
	for (struct addrinfo *a = res; a != NULL && rc < 0; a = a->ai_next) {
		char s[INET6_ADDRSTRLEN];

		if (getnameinfo(a->ai_addr, a->ai_addrlen, s, sizeof s, NULL, 0,
				NI_NUMERICHOST) != 0)
			continue;
		for (int i = 0; i < na && rc < 0; i++)
			if (strcmp(s, allowed[i]) == 0) {
				snprintf(addr, cap, "%s", s);
				rc = 0;
			}
		if (rc < 0)
			snprintf(msg, mcap, "%.120s resolves to %.60s, which is not an address of webhook_hosts",
				 host, s);
	}
	freeaddrinfo(res);
	return rc;
}

#define ANSWER_MAX ((size_t)64 << 10)	/* of a receiver's answer, read */

/* The receiver's answer body is read and dropped, at most ANSWER_MAX of
 * it: past that the transfer ends (its status is what counts). */
static size_t
discard(char *p, size_t size, size_t n, void *ctx)
{
	size_t *got = ctx;

	(void)p;
	*got += size * n;
	return *got > ANSWER_MAX ? 0 : size * n;
}

/* POST d once: the HTTP status (0: no answer), why in msg. */
static long
try_delivery(lbd_hooks *h, const delivery *d, char *msg, size_t mcap)
{
	char host[256], addr[INET6_ADDRSTRLEN], pin[600], ts[32], sig[128];
	char hid[80], hts[64], hsig[160], *signed_text;
	struct curl_slist *hdrs = NULL, *resolve = NULL;
	struct hmac_sha256_ctx hm;
	uint8_t mac[SHA256_DIGEST_SIZE];
	long port = 0, status = 0;
	size_t n, answered = 0;
	int https;
	CURL *c;
	CURLcode cc;

	msg[0] = '\0';
	if (url_parts(d->url, host, sizeof host, &port, &https) < 0) {
		snprintf(msg, mcap, "not an http(s) URL");
		return 0;
	}
	if (!host_listed(h->srv->cfg.webhook_hosts, host)) {
		snprintf(msg, mcap, "%.200s is no longer one of webhook_hosts", host);
		return 0;
	}
	if (allowed_address(h->srv->cfg.webhook_hosts, host, port, addr,
			    sizeof addr, msg, mcap) < 0)
		return 0;
	/* Standard Webhooks: HMAC-SHA256 of "id.timestamp.body" */
	snprintf(ts, sizeof ts, "%lld", (long long)time(NULL));
	n = strlen(d->id) + strlen(ts) + strlen(d->body) + 3;
	signed_text = malloc(n);
	if (signed_text == NULL) {
		snprintf(msg, mcap, "out of memory");
		return 0;
	}
	snprintf(signed_text, n, "%s.%s.%s", d->id, ts, d->body);
	hmac_sha256_set_key(&hm, h->keylen, h->key);
	hmac_sha256_update(&hm, strlen(signed_text), (const uint8_t *)signed_text);
	hmac_sha256_digest(&hm, sizeof mac, mac);
	free(signed_text);
	base64_encode_raw(sig, sizeof mac, mac);
	sig[BASE64_ENCODE_RAW_LENGTH(sizeof mac)] = '\0';
	snprintf(hid, sizeof hid, "webhook-id: %s", d->id);
	snprintf(hts, sizeof hts, "webhook-timestamp: %s", ts);
	snprintf(hsig, sizeof hsig, "webhook-signature: v1,%s", sig);
	/* the address checked is the one connected to */
	snprintf(pin, sizeof pin, "%s:%ld:%s%s%s", host, port,
		 strchr(addr, ':') ? "[" : "", addr, strchr(addr, ':') ? "]" : "");
	hdrs = curl_slist_append(hdrs, "Content-Type: application/json");
	hdrs = curl_slist_append(hdrs, hid);
	hdrs = curl_slist_append(hdrs, hts);
	hdrs = curl_slist_append(hdrs, hsig);
	resolve = curl_slist_append(resolve, pin);
	c = curl_easy_init();
	if (c == NULL || hdrs == NULL || resolve == NULL) {
		snprintf(msg, mcap, "out of memory");
	} else {
		curl_easy_setopt(c, CURLOPT_URL, d->url);
		curl_easy_setopt(c, CURLOPT_PROTOCOLS_STR, "http,https");
		curl_easy_setopt(c, CURLOPT_RESOLVE, resolve);
		curl_easy_setopt(c, CURLOPT_HTTPHEADER, hdrs);
		curl_easy_setopt(c, CURLOPT_POSTFIELDS, d->body);
		curl_easy_setopt(c, CURLOPT_POSTFIELDSIZE, (long)strlen(d->body));
		curl_easy_setopt(c, CURLOPT_TIMEOUT, (long)TRY_TIMEOUT_S);
		curl_easy_setopt(c, CURLOPT_NOSIGNAL, 1L);
		curl_easy_setopt(c, CURLOPT_FOLLOWLOCATION, 0L);
		curl_easy_setopt(c, CURLOPT_USERAGENT, "litblitd/" PACKAGE_VERSION);
		curl_easy_setopt(c, CURLOPT_WRITEFUNCTION, discard);
		curl_easy_setopt(c, CURLOPT_WRITEDATA, &answered);
		cc = curl_easy_perform(c);
		if (cc == CURLE_WRITE_ERROR && answered > ANSWER_MAX)
			cc = CURLE_OK;	/* a long answer: its status stands */
		if (cc == CURLE_OK)
			curl_easy_getinfo(c, CURLINFO_RESPONSE_CODE, &status);
		else
			snprintf(msg, mcap, "%s", curl_easy_strerror(cc));
		if (cc == CURLE_OK && (status < 200 || status > 299))
			snprintf(msg, mcap, "answered %ld", status);
	}
	curl_easy_cleanup(c);
	curl_slist_free_all(hdrs);
	curl_slist_free_all(resolve);
	return status;
}

/* ---- the thread ---- */

/* Read job j's new events (no lock held; j stays: only this thread
 * frees jobs). Returns the event to queue: 0 none, else its bit. */
static unsigned
next_event(lbd_hooks *h, hook_job *j, int *ended)
{
	unsigned want = 0;
	lbd_event ev;

	*ended = 0;
	while (j->sub != NULL) {
		int e = 0, rc = lbd_sched_event(h->srv->sched, j->sub, j->last,
						&ev, &e);

		if (rc <= 0) {
			*ended = e;
			break;
		}
		j->last = ev.id;
		if (ev.type == LBD_EV_DONE) {
			unsigned b = event_bit(lbd_status_name(ev.status));

			if (b & j->spec.events)
				want = b;
			*ended = 1;
			lbd_event_release(&ev);
			break;
		}
		if (ev.type == LBD_EV_PROGRESS && (j->spec.events & LBD_HOOK_PROGRESS))
			want = LBD_HOOK_PROGRESS;
		lbd_event_release(&ev);
	}
	return want;
}

/* The progress messages whose turn has come (at most one a job every
 * PROGRESS_MIN_S, the job's document as it is then); the time the next
 * one is due, or `next` when none waits. */
static double
progress_due(lbd_hooks *h, double next)
{
	double now = lb_clock_real();

	for (hook_job *j = h->jobs; j != NULL; j = j->next) {
		double due = j->last_progress + PROGRESS_MIN_S;

		if (!j->progress_due || j->sub == NULL)
			continue;
		if (due <= now) {
			j->progress_due = 0;
			j->last_progress = now;
			enqueue(h, j, "progress", 1);
			next = now;	/* queued: deliver it now */
		} else if (due < next) {
			next = due;
		}
	}
	return next;
}

static void
watch_events(lbd_hooks *h)
{
	for (hook_job *j = h->jobs; j != NULL; j = j->next) {
		unsigned want;
		int ended;

		if (!j->woken || j->sub == NULL)
			continue;
		j->woken = 0;
		pthread_mutex_unlock(&h->mu);
		want = next_event(h, j, &ended);
		pthread_mutex_lock(&h->mu);
		if (want == LBD_HOOK_PROGRESS && !ended)
			j->progress_due = 1;
		if (ended) {
			j->progress_due = 0;	/* the end says it all */
			if (want != 0 && want != LBD_HOOK_PROGRESS)
				for (int i = 0; event_names[i] != NULL; i++)
					if (want == 1u << i)
						enqueue(h, j, event_names[i], 0);
			pthread_mutex_unlock(&h->mu);
			lbd_sched_unsubscribe(h->srv->sched, j->sub);
			pthread_mutex_lock(&h->mu);
			j->sub = NULL;
			save_job(h, j);
		}
	}
}

/* Try what is due; the next time something is due. */
static double
deliver_due(lbd_hooks *h)
{
	double next = lb_clock_real() + 60;

	for (delivery **p = &h->queue; *p != NULL;) {
		delivery *d = *p;
		char msg[256], path[4200];
		hook_job *j;
		long st;

		if (d->next_at > lb_clock_real()) {
			if (d->next_at < next)
				next = d->next_at;
			p = &d->next;
			continue;
		}
		pthread_mutex_unlock(&h->mu);
		st = try_delivery(h, d, msg, sizeof msg);
		pthread_mutex_lock(&h->mu);
		d->tries++;
		h->stats.attempts++;
		j = find_job(h, d->job);
		if (j != NULL) {
			j->attempts++;
			j->last_status = (int)st;
		}
		if (st >= 200 && st <= 299) {
			h->stats.delivered++;
			if (j != NULL && !d->progress)
				j->delivered = 1;
		} else if (d->tries < MAX_TRIES && !h->quit) {
			d->next_at = lb_clock_real() + backoff_s[d->tries - 1];
			lbd_log("webhook %s of job %s to %s: try %d failed (%s); again in %.0f s",
				d->event, d->job, d->url, d->tries, msg,
				backoff_s[d->tries - 1]);
			save_delivery(h, d);
			if (j != NULL)
				save_job(h, j);
			if (d->next_at < next)
				next = d->next_at;
			p = &d->next;
			continue;
		} else if (!h->quit) {
			h->stats.failed++;
			lbd_log("webhook %s of job %s to %s: given up after %d tries (%s)",
				d->event, d->job, d->url, d->tries, msg);
		} else {
			/* stopping: saved as it was, tried again after the start */
			d->tries--;
			p = &d->next;
			continue;
		}
		if (j != NULL)
			save_job(h, j);
		delivery_path(h, d, path, sizeof path);
		unlink(path);
		*p = d->next;
		delivery_free(d);
		h->stats.pending--;
	}
	return next;
}

/* Forget the hooks of jobs that are gone (deleted, expired) and have
 * nothing left to deliver (h->mu held): what the status documents no
 * longer show. The scheduler never calls here with its lock held, so
 * taking it under h->mu is safe. */
static void
prune(lbd_hooks *h)
{
	for (hook_job **p = &h->jobs; *p != NULL;) {
		hook_job *j = *p;
		unsigned layers;
		int frames, pending = 0;

		for (delivery *d = h->queue; d != NULL && !pending; d = d->next)
			pending = strcmp(d->job, j->id) == 0;
		if (j->sub != NULL || pending ||
		    lbd_sched_job_layers(h->srv->sched, j->id, &layers, &frames) == 0) {
			p = &j->next;
			continue;
		}
		*p = j->next;
		free(j);
	}
}

static void *
hooks_main(void *arg)
{
	lbd_hooks *h = arg;
	double pruned = lb_clock_mono();

	pthread_mutex_lock(&h->mu);
	while (!h->quit) {
		double next, wait;
		struct timespec t;

		watch_events(h);
		next = deliver_due(h);
		if (lb_clock_mono() - pruned > 60) {
			prune(h);
			pruned = lb_clock_mono();
		}
		if (h->quit)
			break;
		next = progress_due(h, next);
		wait = next - lb_clock_real();
		if (wait < 0.01)
			continue;
		clock_gettime(CLOCK_MONOTONIC, &t);
		t.tv_sec += (time_t)wait;
		t.tv_nsec += (long)((wait - (double)(time_t)wait) * 1e9);
		if (t.tv_nsec >= 1000000000L) {
			t.tv_sec++;
			t.tv_nsec -= 1000000000L;
		}
		(void)pthread_cond_timedwait(&h->cond, &h->mu, &t);
	}
	pthread_mutex_unlock(&h->mu);
	return NULL;
}

/* ---- start, stop, what the API shows ---- */

static hook_job *
add_job(lbd_hooks *h, const char *id, const lbd_hook_spec *spec, int ended)
{
	hook_job *j = calloc(1, sizeof *j);
	lbd_sub *sub = NULL;

	if (j == NULL)
		return NULL;
	snprintf(j->id, sizeof j->id, "%s", id);
	j->spec = *spec;
	j->h = h;
	/* a wake may come before j is listed: it only marks j */
	if (!ended)
		sub = lbd_sched_subscribe(h->srv->sched, id, wake, j);
	pthread_mutex_lock(&h->mu);
	j->sub = sub;
	j->woken = 1;	/* the events so far */
	j->next = h->jobs;
	h->jobs = j;
	pthread_cond_signal(&h->cond);
	pthread_mutex_unlock(&h->mu);
	return j;
}

void
lbd_hooks_watch(lbd_hooks *h, const char *id, const lbd_hook_spec *spec)
{
	hook_job *j;

	if (h == NULL || spec->url[0] == '\0')
		return;
	j = add_job(h, id, spec, 0);
	if (j != NULL) {
		pthread_mutex_lock(&h->mu);
		save_job(h, j);
		pthread_mutex_unlock(&h->mu);
	}
}

static const char *
text_of(const json_t *o, const char *key)
{
	const char *v = json_string_value(json_object_get(o, key));

	return v != NULL ? v : "";
}

/* The hooks of the jobs in the store, and the deliveries left. */
static void
load(lbd_hooks *h)
{
	char **ids = NULL;
	int n = 0;
	DIR *dir;
	struct dirent *e;

	if (lbd_store_list_jobs(h->srv->store, &ids, &n, NULL) == 0) {
		for (int i = 0; i < n; i++) {
			char *text = lbd_store_job_read(h->srv->store, ids[i],
							"webhook.json", NULL);
			json_t *doc = text != NULL ? json_loads(text, 0, NULL) : NULL;
			lbd_hook_spec spec;
			hook_job *j;
			json_t *ev;
			size_t k;

			if (json_is_string(json_object_get(doc, "url"))) {
				memset(&spec, 0, sizeof spec);
				snprintf(spec.url, sizeof spec.url, "%s",
					 json_string_value(json_object_get(doc, "url")));
				json_array_foreach(json_object_get(doc, "events"), k, ev)
					spec.events |= event_bit(json_string_value(ev) ?
								 json_string_value(ev) : "");
				j = add_job(h, ids[i], &spec,
					    json_is_true(json_object_get(doc, "ended")));
				if (j != NULL) {
					j->attempts = (int)json_integer_value(json_object_get(doc, "attempts"));
					j->last_status = (int)json_integer_value(json_object_get(doc, "last_status"));
					j->delivered = json_is_true(json_object_get(doc, "delivered"));
				}
			}
			json_decref(doc);
			free(text);
			free(ids[i]);
		}
		free(ids);
	}
	dir = opendir(h->dir);
	while (dir != NULL && (e = readdir(dir)) != NULL) {
		char path[4200];
		unsigned char *buf;
		size_t len;
		json_t *doc;
		delivery *d;

		if (strncmp(e->d_name, "msg_", 4) != 0 ||
		    strstr(e->d_name, ".json") == NULL)
			continue;
		snprintf(path, sizeof path, "%.4000s/%.190s", h->dir, e->d_name);
		if (lb_file_read(path, (size_t)64 << 20, &buf, &len, NULL) < 0)
			continue;
		doc = json_loadb((const char *)buf, len, 0, NULL);
		free(buf);
		d = calloc(1, sizeof *d);
		if (d != NULL && json_is_string(json_object_get(doc, "body")) &&
		    json_is_string(json_object_get(doc, "url"))) {
			snprintf(d->id, sizeof d->id, "%s", text_of(doc, "id"));
			snprintf(d->job, sizeof d->job, "%s", text_of(doc, "job"));
			snprintf(d->url, sizeof d->url, "%s", text_of(doc, "url"));
			snprintf(d->event, sizeof d->event, "%s", text_of(doc, "event"));
			d->body = strdup(json_string_value(json_object_get(doc, "body")));
			d->tries = (int)json_integer_value(json_object_get(doc, "tries"));
			d->next_at = json_real_value(json_object_get(doc, "next_at"));
			d->progress = json_is_true(json_object_get(doc, "progress"));
			if (d->body != NULL && strncmp(d->id, "msg_", 4) == 0) {
				d->next = h->queue;
				h->queue = d;
				h->stats.pending++;
				d = NULL;
			}
		}
		delivery_free(d);
		json_decref(doc);
	}
	if (dir != NULL)
		closedir(dir);
}

int
lbd_hooks_start(lbd_server *srv, lbd_hook_doc_fn docfn, lb_error *err)
{
	lbd_hooks *h;
	const char *sec = srv->cfg.webhook_secret;
	pthread_condattr_t ca;

	if (srv->cfg.webhook_hosts[0] != '\0' && sec[0] == '\0')
		return lb_error_set(err, LB_EINVAL, "webhook_secret",
				    "webhook_secret: webhook_hosts is set, so deliveries must be signed: set webhook_secret (whsec_ and base64)");
	h = calloc(1, sizeof *h);
	if (h == NULL)
		return lb_error_nomem(err, "webhooks");
	if (curl_global_init(CURL_GLOBAL_DEFAULT) != CURLE_OK) {
		free(h);
		return lb_error_set(err, LB_EINTERNAL, NULL, "libcurl does not start");
	}
	h->srv = srv;
	h->doc = docfn;
	if (sec[0] != '\0') {
		struct base64_decode_ctx b;
		size_t n = sizeof h->key;

		base64_decode_init(&b);
		if (!base64_decode_update(&b, &n, h->key, strlen(sec + 6),
					  (const char *)sec + 6) ||
		    !base64_decode_final(&b)) {
			free(h);
			return lb_error_set(err, LB_EINVAL, "webhook_secret",
					    "webhook_secret: not base64 after whsec_");
		}
		h->keylen = n;
	}
	snprintf(h->dir, sizeof h->dir, "%s/webhooks", lbd_store_dir(srv->store));
	if (mkdir(h->dir, 0700) != 0 && errno != EEXIST) {
		free(h);
		return lb_error_set(err, LB_EIO, NULL, "%s: %s", h->dir,
				    LB_STRERROR(errno));
	}
	pthread_mutex_init(&h->mu, NULL);
	pthread_condattr_init(&ca);
	pthread_condattr_setclock(&ca, CLOCK_MONOTONIC);
	pthread_cond_init(&h->cond, &ca);
	pthread_condattr_destroy(&ca);
	srv->hooks = h;
	load(h);
	if (pthread_create(&h->thread, NULL, hooks_main, h) != 0) {
		srv->hooks = NULL;
		lbd_hooks_stop(h);
		return lb_error_set(err, LB_EIO, NULL, "cannot start the webhooks' thread");
	}
	return 0;
}

void
lbd_hooks_stop(lbd_hooks *h)
{
	if (h == NULL)
		return;
	if (h->thread) {
		pthread_mutex_lock(&h->mu);
		h->quit = 1;
		pthread_cond_signal(&h->cond);
		pthread_mutex_unlock(&h->mu);
		pthread_join(h->thread, NULL);
	}
	while (h->jobs != NULL) {
		hook_job *j = h->jobs;

		h->jobs = j->next;
		if (j->sub != NULL)
			lbd_sched_unsubscribe(h->srv->sched, j->sub);
		free(j);
	}
	while (h->queue != NULL) {
		delivery *d = h->queue;

		h->queue = d->next;
		delivery_free(d);
	}
	pthread_cond_destroy(&h->cond);
	pthread_mutex_destroy(&h->mu);
	free(h);
	curl_global_cleanup();
}

json_t *
lbd_hooks_job_json(lbd_hooks *h, const char *id)
{
	json_t *doc = NULL;
	hook_job *j;

	if (h == NULL)
		return NULL;
	pthread_mutex_lock(&h->mu);
	j = find_job(h, id);
	if (j != NULL)
		doc = json_pack("{s:s,s:o,s:i,s:i,s:b}", "url", j->spec.url,
				"events", events_json(j->spec.events),
				"attempts", j->attempts, "last_status",
				j->last_status, "delivered", j->delivered);
	pthread_mutex_unlock(&h->mu);
	return doc;
}

void
lbd_hooks_stats(lbd_hooks *h, lbd_hook_stats *out)
{
	memset(out, 0, sizeof *out);
	if (h == NULL)
		return;
	pthread_mutex_lock(&h->mu);
	*out = h->stats;
	pthread_mutex_unlock(&h->mu);
}
