/* GET /metrics: the daemon's figures in Prometheus' text format, from one
 * table: each metric's name, type, help, when it is shown, its labels and
 * how to get its value from one snapshot of the scheduler, the previewer,
 * the verification pool, the store and the HTTP layer. A new metric is a
 * row (and, when it needs one, a getter line above the table). */
#include <config.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/heap.h"
#include "server/api/api.h"

/* What the figures are read from, taken once per request. */
typedef struct snap {
	lbd_server *srv;
	lbd_stats st;
	lbd_client_stats *cs;		/* malloc'd, ncs of them */
	int ncs, cs_ok;			/* cs_ok: the client list was made */
	lbd_preview_stats ps;
	lbd_verify_stats vs;
	lbd_export_stats es;
	lbd_hook_stats hs;
	uint64_t answered[500];		/* the HTTP statuses answered: how
					 * often, and their names */
	int ncodes;
	char code_names[500][4];
} snap;

/* A sample's value, written as the text format wants its kind. */
typedef struct mval {
	enum { MV_INT, MV_UINT, MV_REAL } kind;
	long long i;
	unsigned long long u;
	double d;
} mval;

static mval
mv_int(long long v)
{
	return (mval){ MV_INT, v, 0, 0 };
}

static mval
mv_uint(unsigned long long v)
{
	return (mval){ MV_UINT, 0, v, 0 };
}

static mval
mv_real(double v)
{
	return (mval){ MV_REAL, 0, 0, v };
}

/* One metric. Its samples: one without labels; with `label`, one per
 * value of it (`values`, NULL-terminated, or `count` values named by
 * `name`), and with `label2` that many times each of `values2`; `put`
 * writes the samples itself (a histogram). `get` gives sample (i, j): i
 * the index of the first label's value, j the second's. */
typedef struct metric {
	const char *name, *type, *help;
	int (*when)(const snap *s);		/* NULL: always shown */
	const char *label;
	const char *const *values;
	int (*count)(const snap *s);
	const char *(*name_of)(const snap *s, int i);
	const char *label2;
	const char *const *values2;
	mval (*get)(const snap *s, int i, int j);
	void (*put)(FILE *f, const snap *s);
} metric;

/* A number in Prometheus' text format. */
static void
put_num(FILE *f, double v)
{
	if (isinf(v))
		fputs(v > 0 ? "+Inf" : "-Inf", f);
	else if (isnan(v))
		fputs("NaN", f);
	else
		fprintf(f, "%.15g", v);
}

/* A label value, escaped as the text format wants it. */
static void
put_label(FILE *f, const char *v)
{
	for (; *v != '\0'; v++) {
		if (*v == '\\' || *v == '"')
			fputc('\\', f);
		if (*v == '\n')
			fputs("\\n", f);
		else
			fputc(*v, f);
	}
}

static void
put_value(FILE *f, mval v)
{
	if (v.kind == MV_INT)
		fprintf(f, "%lld", v.i);
	else if (v.kind == MV_UINT)
		fprintf(f, "%llu", v.u);
	else
		put_num(f, v.d);
}

/* litblit_frame_render_seconds: the scheduler's buckets, +Inf added when
 * it has none, then _sum and _count. */
static void
put_render_histogram(FILE *f, const snap *s)
{
	const lbd_stats *st = &s->st;
	int has_inf = 0;

	for (int i = 0; i < st->nbuckets && i < 12; i++) {
		fputs("litblit_frame_render_seconds_bucket{le=\"", f);
		put_num(f, st->bucket_le[i]);
		fprintf(f, "\"} %llu\n", (unsigned long long)st->bucket_count[i]);
		has_inf |= isinf(st->bucket_le[i]) && st->bucket_le[i] > 0;
	}
	if (!has_inf)
		fprintf(f, "litblit_frame_render_seconds_bucket{le=\"+Inf\"} %llu\n",
			(unsigned long long)st->render_count);
	fputs("litblit_frame_render_seconds_sum ", f);
	put_num(f, st->render_seconds_sum);
	fprintf(f, "\nlitblit_frame_render_seconds_count %llu\n",
		(unsigned long long)st->render_count);
}

/* when */
static int has_clients(const snap *s) { return s->cs_ok; }
static int has_previewer(const snap *s) { return s->srv->previewer != NULL; }
static int has_verifier(const snap *s) { return s->srv->verifier != NULL; }
static int has_budget(const snap *s) { return lbd_store_budget(s->srv->store) > 0; }
static int has_heap(const snap *s) { (void)s; return lb_heap_in_use() > 0; }

/* the labels' values */
static int n_status(const snap *s) { (void)s; return LBD_NSTATUS; }
static const char *status_of(const snap *s, int i) { (void)s; return lbd_status_name((lbd_status)i); }
static int n_clients(const snap *s) { return s->ncs; }
static const char *client_of(const snap *s, int i) { return s->cs[i].name; }
static int n_formats(const snap *s) { (void)s; return LB_ANIM_NFORMATS; }
static const char *format_of(const snap *s, int i) { (void)s; return lb_anim_format_name((lb_anim_format)i); }
static int n_codes(const snap *s) { return s->ncodes; }
static const char *code_of(const snap *s, int i) { return s->code_names[i]; }

/* the values: GET(name, value of sample (i, j) of snapshot s) */
#define GET(fn, expr)							\
	static mval fn(const snap *s, int i, int j)			\
	{ (void)s; (void)i; (void)j; return expr; }
GET(jobs, mv_int(s->st.jobs[i]))
GET(frames_rendered, mv_uint(s->st.frames_rendered))
GET(queue_depth, mv_int(s->st.queue_depth))
GET(workers_busy, mv_int(s->st.busy))
GET(workers, mv_int(s->st.workers))
GET(quota_frames, mv_int(s->srv->cfg.max_client_frames))
GET(quota_running, mv_int(s->srv->cfg.max_client_running_jobs))
GET(client_jobs, mv_int(j ? s->cs[i].running : s->cs[i].queued))
GET(client_frames, mv_int(s->cs[i].frames))
GET(previews, mv_uint((uint64_t[]){ s->ps.rendered, s->ps.failed,
				    s->ps.refused }[i]))
GET(preview_seconds, mv_real(s->ps.seconds))
GET(preview_lookups, mv_uint(i ? s->ps.misses : s->ps.hits))
GET(preview_cache_bytes, mv_uint(s->ps.cache_bytes))
GET(preview_cache_entries, mv_uint(s->ps.cache_entries))
GET(previews_busy, mv_int(s->ps.busy))
GET(checks, mv_uint((uint64_t[]){ s->vs.accepted, s->vs.refused,
				  s->vs.timed_out, s->vs.stored,
				  s->vs.busy_refused }[i]))
GET(check_seconds, mv_real(s->vs.seconds))
GET(checks_running, mv_int(s->vs.running))
GET(checks_queued, mv_int(s->vs.queued))
GET(exports, mv_uint(j ? s->es.failed[i] : s->es.ok[i]))
GET(export_seconds, mv_real(s->es.seconds[i]))
GET(exports_queued, mv_int(s->es.queued))
GET(exports_running, mv_int(s->es.running))
GET(webhooks, mv_uint(i == 0 ? s->hs.delivered : s->hs.failed))
GET(webhook_attempts, mv_uint(s->hs.attempts))
GET(webhooks_pending, mv_int(s->hs.pending))
GET(store_bytes, mv_uint(lbd_store_used(s->srv->store)))
GET(store_budget, mv_uint(lbd_store_budget(s->srv->store)))
GET(http_requests, mv_uint(s->answered[i]))
GET(http_connections, mv_int(lbd_http_connections(&s->srv->http)))
GET(http_connections_max, mv_int(s->srv->cfg.max_connections))
GET(heap_bytes, mv_uint(lb_heap_in_use()))
GET(start_time, mv_real(floor(s->srv->started_at)))
#undef GET

#define VALUES(...) ((const char *const[]){ __VA_ARGS__, NULL })

static const metric metrics[] = {
	{ "litblit_jobs", "gauge", "Jobs known to the daemon, by status.",
	  .label = "status", .count = n_status, .name_of = status_of,
	  .get = jobs },
	{ "litblit_frames_rendered_total", "counter",
	  "Frames rendered since the daemon started.", .get = frames_rendered },
	{ "litblit_frame_render_seconds", "histogram",
	  "Wall time of one frame render, all layers encoded.",
	  .put = put_render_histogram },
	{ "litblit_queue_depth", "gauge",
	  "Frames waiting to be rendered in queued and running jobs.",
	  .get = queue_depth },
	{ "litblit_workers_busy", "gauge",
	  "Render workers rendering a frame right now.", .get = workers_busy },
	{ "litblit_workers", "gauge", "Render worker threads.", .get = workers },
	/* the clients with unfinished jobs, and the quotas they run against */
	{ "litblit_client_quota_frames", "gauge",
	  "Frames one client may have queued or rendering (max_client_frames; 0 = no cap).",
	  .get = quota_frames },
	{ "litblit_client_quota_running_jobs", "gauge",
	  "Jobs one client may run at once (max_client_running_jobs; 0 = no cap).",
	  .get = quota_running },
	{ "litblit_client_jobs", "gauge",
	  "Unfinished jobs of each client (token digest or peer address), by status.",
	  .when = has_clients, .label = "client", .count = n_clients,
	  .name_of = client_of, .label2 = "status",
	  .values2 = VALUES("queued", "running"), .get = client_jobs },
	{ "litblit_client_frames", "gauge",
	  "Frames of each client's unfinished jobs not yet rendered (counted against max_client_frames).",
	  .when = has_clients, .label = "client", .count = n_clients,
	  .name_of = client_of, .get = client_frames },
	/* previews */
	{ "litblit_previews_total", "counter",
	  "Previews answered (POST /api/v1/preview), by result.",
	  .when = has_previewer, .label = "result",
	  .values = VALUES("rendered", "failed", "refused"), .get = previews },
	{ "litblit_preview_seconds_total", "counter",
	  "Wall time of the previews rendered, preparation included.",
	  .when = has_previewer, .get = preview_seconds },
	{ "litblit_preview_cache_lookups_total", "counter",
	  "Preview preparations found in the cache, or not.",
	  .when = has_previewer, .label = "result",
	  .values = VALUES("hit", "miss"), .get = preview_lookups },
	{ "litblit_preview_cache_bytes", "gauge",
	  "Memory of the prepared previews kept (at most preview_cache_bytes).",
	  .when = has_previewer, .get = preview_cache_bytes },
	{ "litblit_preview_cache_entries", "gauge", "Prepared previews kept.",
	  .when = has_previewer, .get = preview_cache_entries },
	{ "litblit_previews_busy", "gauge",
	  "Previews rendering now (at most max_previews).",
	  .when = has_previewer, .get = previews_busy },
	/* the uploads' checks (the verification pool) */
	{ "litblit_upload_checks_total", "counter",
	  "Uploads checked on the verification pool by result, and those answered from the store without a check (stored) or not taken, the pool full (busy).",
	  .when = has_verifier, .label = "result",
	  .values = VALUES("accepted", "refused", "timed_out", "stored", "busy"),
	  .get = checks },
	{ "litblit_upload_check_seconds_total", "counter",
	  "Wall time of the uploads' checks, summed.",
	  .when = has_verifier, .get = check_seconds },
	{ "litblit_upload_checks_running", "gauge",
	  "Uploads being checked now (at most verify_threads).",
	  .when = has_verifier, .get = checks_running },
	{ "litblit_upload_checks_queued", "gauge",
	  "Uploads waiting for a verification thread (at most verify_queue).",
	  .when = has_verifier, .get = checks_queued },
	/* animation exports */
	{ "litblit_exports_total", "counter",
	  "Animation encodes that ended (GET /api/v1/jobs/{id}/animation.*), by format and result.",
	  .label = "format", .count = n_formats, .name_of = format_of,
	  .label2 = "result", .values2 = VALUES("made", "failed"),
	  .get = exports },
	{ "litblit_export_seconds_total", "counter",
	  "Wall time of the animation encodes that ended, by format.",
	  .label = "format", .count = n_formats, .name_of = format_of,
	  .get = export_seconds },
	{ "litblit_exports_queued", "gauge",
	  "Animation encodes waiting for a worker.", .get = exports_queued },
	{ "litblit_exports_running", "gauge",
	  "Animation encodes running now (at most max_exports).",
	  .get = exports_running },
	/* webhooks */
	{ "litblit_webhooks_total", "counter",
	  "Webhook messages that ended: delivered (a 2xx answer), or failed after every try.",
	  .label = "result", .values = VALUES("delivered", "failed"),
	  .get = webhooks },
	{ "litblit_webhook_attempts_total", "counter",
	  "Webhook delivery tries, the retries included.",
	  .get = webhook_attempts },
	{ "litblit_webhooks_pending", "gauge",
	  "Webhook messages waiting for their next try.",
	  .get = webhooks_pending },
	/* the state dir's budget */
	{ "litblit_store_bytes", "gauge",
	  "Bytes the files of the state dir take (counted with max_store_bytes set).",
	  .when = has_budget, .get = store_bytes },
	{ "litblit_store_budget_bytes", "gauge",
	  "The state dir's budget, max_store_bytes.",
	  .when = has_budget, .get = store_budget },
	/* HTTP */
	{ "litblit_http_requests_total", "counter",
	  "HTTP requests answered since the daemon started, by status code.",
	  .label = "code", .count = n_codes, .name_of = code_of,
	  .get = http_requests },
	{ "litblit_http_connections", "gauge",
	  "HTTP connections open right now (at most max_connections).",
	  .get = http_connections },
	{ "litblit_http_connections_max", "gauge",
	  "The connection limit in effect (max_connections, lowered to fit the open-files limit).",
	  .get = http_connections_max },
	/* the process */
	{ "litblit_heap_bytes", "gauge",
	  "Heap memory in use: allocated and not yet freed (below the resident size by what the allocator keeps for reuse).",
	  .when = has_heap, .get = heap_bytes },
	{ "process_start_time_seconds", "gauge",
	  "Start time of the process since the Unix epoch in seconds.",
	  .get = start_time },
};

#undef VALUES

/* The number of values of a label: a list's length, or its count. */
static int
nvalues(const char *const *values, int (*count)(const snap *), const snap *s)
{
	int n = 0;

	if (count != NULL)
		return count(s);
	while (values != NULL && values[n] != NULL)
		n++;
	return n;
}

static void
put_metric(FILE *f, const metric *m, const snap *s)
{
	int n1 = m->label != NULL ? nvalues(m->values, m->count, s) : 1;
	int n2 = m->label2 != NULL ? nvalues(m->values2, NULL, s) : 1;

	fprintf(f, "# HELP %s %s\n# TYPE %s %s\n", m->name, m->help, m->name,
		m->type);
	if (m->put != NULL) {
		m->put(f, s);
		return;
	}
	for (int i = 0; i < n1; i++)
		for (int j = 0; j < n2; j++) {
			fputs(m->name, f);
			if (m->label != NULL) {
				fprintf(f, "{%s=\"", m->label);
				put_label(f, m->values != NULL ? m->values[i] :
					  m->name_of(s, i));
				if (m->label2 != NULL) {
					fprintf(f, "\",%s=\"", m->label2);
					put_label(f, m->values2[j]);
				}
				fputs("\"}", f);
			}
			fputc(' ', f);
			put_value(f, m->get(s, i, j));
			fputc('\n', f);
		}
}

/* The snapshot the table reads; free s->cs after. */
static void
take_snapshot(lbd_server *srv, snap *s)
{
	memset(s, 0, sizeof *s);
	s->srv = srv;
	lbd_sched_stats(srv->sched, &s->st);
	s->cs_ok = lbd_sched_client_stats(srv->sched, &s->cs, &s->ncs) == 0;
	if (!s->cs_ok) {
		s->cs = NULL;
		s->ncs = 0;
	}
	if (srv->previewer != NULL)
		lbd_previewer_stats(srv->previewer, &s->ps);
	if (srv->verifier != NULL)
		lbd_verifier_stats(srv->verifier, &s->vs);
	lbd_sched_export_stats(srv->sched, &s->es);
	lbd_hooks_stats(srv->hooks, &s->hs);
	for (unsigned code = 100; code < 600; code++) {
		uint64_t n = __atomic_load_n(&srv->http.requests[code],
					     __ATOMIC_RELAXED);

		if (n == 0)
			continue;
		s->answered[s->ncodes] = n;
		snprintf(s->code_names[s->ncodes], sizeof s->code_names[0], "%u",
			 code % 1000);
		s->ncodes++;
	}
}

enum MHD_Result
lbd_api_metrics(lbd_request *r)
{
	struct MHD_Response *resp;
	char *text = NULL;
	size_t len = 0;
	snap *s = malloc(sizeof *s);
	FILE *f = s != NULL ? open_memstream(&text, &len) : NULL;

	if (f == NULL) {
		free(s);
		return lbd_reply_error(r, MHD_HTTP_SERVICE_UNAVAILABLE,
				       "unavailable", NULL, "out of memory");
	}
	take_snapshot(lbd_srv(r), s);
	for (size_t k = 0; k < sizeof metrics / sizeof metrics[0]; k++)
		if (metrics[k].when == NULL || metrics[k].when(s))
			put_metric(f, &metrics[k], s);
	free(s->cs);
	free(s);
	if (fclose(f) != 0 || text == NULL) {
		free(text);
		return lbd_reply_error(r, MHD_HTTP_SERVICE_UNAVAILABLE,
				       "unavailable", NULL, "out of memory");
	}
	resp = MHD_create_response_from_buffer(len, text, MHD_RESPMEM_MUST_FREE);
	if (resp == NULL) {
		free(text);
		return MHD_NO;
	}
	MHD_add_response_header(resp, MHD_HTTP_HEADER_CONTENT_TYPE,
				"text/plain; version=0.0.4; charset=utf-8");
	MHD_add_response_header(resp, MHD_HTTP_HEADER_CACHE_CONTROL, "no-store");
	return lbd_reply(r, MHD_HTTP_OK, resp);
}
