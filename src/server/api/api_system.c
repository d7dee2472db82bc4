/* The operational endpoints: liveness, readiness, Prometheus metrics and
 * the service description (version, limits, the method's defaults). */
#include <config.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/spec.h"
#include "io/heap.h"
#include "server/api/api.h"

enum MHD_Result
lbd_api_healthz(lbd_request *r)
{
	return lbd_reply_json(r, MHD_HTTP_OK, json_pack("{s:s}", "status", "ok"));
}

enum MHD_Result
lbd_api_readyz(lbd_request *r)
{
	lbd_stats st;
	char why[PATH_MAX + 128];
	int n = 0;

	why[0] = '\0';
	if (!lbd_store_writable(lbd_srv(r)->store))
		n += snprintf(why, sizeof why, "the state dir %s is not writable",
			      lbd_store_dir(lbd_srv(r)->store));
	lbd_sched_stats(lbd_srv(r)->sched, &st);
	if (st.workers <= 0 && n >= 0 && (size_t)n < sizeof why)
		snprintf(why + n, sizeof why - (size_t)n, "%sno render worker is running",
			 n > 0 ? "; " : "");
	if (why[0] != '\0')
		return lbd_reply_error(r, MHD_HTTP_SERVICE_UNAVAILABLE,
				       "not_ready", NULL, "not ready: %s", why);
	return lbd_reply_json(r, MHD_HTTP_OK,
			      json_pack("{s:s}", "status", "ready"));
}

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

static void
metric_head(FILE *f, const char *name, const char *type, const char *help)
{
	fprintf(f, "# HELP %s %s\n# TYPE %s %s\n", name, help, name, type);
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

/* The clients with unfinished jobs, and the quotas they run against. */
static void
client_metrics(FILE *f, lbd_server *srv)
{
	lbd_client_stats *cs = NULL;
	int n = 0;

	metric_head(f, "litblit_client_quota_frames", "gauge",
		    "Frames one client may have queued or rendering (max_client_frames; 0 = no cap).");
	fprintf(f, "litblit_client_quota_frames %d\n", srv->cfg.max_client_frames);
	metric_head(f, "litblit_client_quota_running_jobs", "gauge",
		    "Jobs one client may run at once (max_client_running_jobs; 0 = no cap).");
	fprintf(f, "litblit_client_quota_running_jobs %d\n",
		srv->cfg.max_client_running_jobs);
	if (lbd_sched_client_stats(srv->sched, &cs, &n) < 0)
		return;
	metric_head(f, "litblit_client_jobs", "gauge",
		    "Unfinished jobs of each client (token digest or peer address), by status.");
	for (int i = 0; i < n; i++)
		for (int k = 0; k < 2; k++) {
			fputs("litblit_client_jobs{client=\"", f);
			put_label(f, cs[i].name);
			fprintf(f, "\",status=\"%s\"} %d\n", k ? "running" : "queued",
				k ? cs[i].running : cs[i].queued);
		}
	metric_head(f, "litblit_client_frames", "gauge",
		    "Frames of each client's unfinished jobs not yet rendered (counted against max_client_frames).");
	for (int i = 0; i < n; i++) {
		fputs("litblit_client_frames{client=\"", f);
		put_label(f, cs[i].name);
		fprintf(f, "\"} %lld\n", cs[i].frames);
	}
	free(cs);
}

static void
export_metrics(FILE *f, lbd_server *srv)
{
	lbd_export_stats es;

	lbd_sched_export_stats(srv->sched, &es);
	metric_head(f, "litblit_exports_total", "counter",
		    "Animation encodes that ended (GET /api/v1/jobs/{id}/animation.*), by format and result.");
	for (int k = 0; k < LB_ANIM_NFORMATS; k++) {
		const char *name = lb_anim_format_name((lb_anim_format)k);

		fprintf(f, "litblit_exports_total{format=\"%s\",result=\"made\"} %llu\n",
			name, (unsigned long long)es.ok[k]);
		fprintf(f, "litblit_exports_total{format=\"%s\",result=\"failed\"} %llu\n",
			name, (unsigned long long)es.failed[k]);
	}
	metric_head(f, "litblit_export_seconds_total", "counter",
		    "Wall time of the animation encodes that ended, by format.");
	for (int k = 0; k < LB_ANIM_NFORMATS; k++) {
		fprintf(f, "litblit_export_seconds_total{format=\"%s\"} ",
			lb_anim_format_name((lb_anim_format)k));
		put_num(f, es.seconds[k]);
		fputc('\n', f);
	}
	metric_head(f, "litblit_exports_queued", "gauge",
		    "Animation encodes waiting for a worker.");
	fprintf(f, "litblit_exports_queued %d\n", es.queued);
	metric_head(f, "litblit_exports_running", "gauge",
		    "Animation encodes running now (at most max_exports).");
	fprintf(f, "litblit_exports_running %d\n", es.running);
}

/* The uploads' checks (the verification pool). */
static void
verify_metrics(FILE *f, lbd_server *srv)
{
	lbd_verify_stats vs;

	if (srv->verifier == NULL)
		return;
	lbd_verifier_stats(srv->verifier, &vs);
	metric_head(f, "litblit_upload_checks_total", "counter",
		    "Uploads checked on the verification pool by result, and those answered from the store without a check (stored) or not taken, the pool full (busy).");
	fprintf(f, "litblit_upload_checks_total{result=\"accepted\"} %llu\n",
		(unsigned long long)vs.accepted);
	fprintf(f, "litblit_upload_checks_total{result=\"refused\"} %llu\n",
		(unsigned long long)vs.refused);
	fprintf(f, "litblit_upload_checks_total{result=\"timed_out\"} %llu\n",
		(unsigned long long)vs.timed_out);
	fprintf(f, "litblit_upload_checks_total{result=\"stored\"} %llu\n",
		(unsigned long long)vs.stored);
	fprintf(f, "litblit_upload_checks_total{result=\"busy\"} %llu\n",
		(unsigned long long)vs.busy_refused);
	metric_head(f, "litblit_upload_check_seconds_total", "counter",
		    "Wall time of the uploads' checks, summed.");
	fputs("litblit_upload_check_seconds_total ", f);
	put_num(f, vs.seconds);
	fputc('\n', f);
	metric_head(f, "litblit_upload_checks_running", "gauge",
		    "Uploads being checked now (at most verify_threads).");
	fprintf(f, "litblit_upload_checks_running %d\n", vs.running);
	metric_head(f, "litblit_upload_checks_queued", "gauge",
		    "Uploads waiting for a verification thread (at most verify_queue).");
	fprintf(f, "litblit_upload_checks_queued %d\n", vs.queued);
}

static void
preview_metrics(FILE *f, lbd_server *srv)
{
	lbd_preview_stats ps;

	if (srv->previewer == NULL)
		return;
	lbd_previewer_stats(srv->previewer, &ps);
	metric_head(f, "litblit_previews_total", "counter",
		    "Previews answered (POST /api/v1/preview), by result.");
	fprintf(f, "litblit_previews_total{result=\"rendered\"} %llu\n",
		(unsigned long long)ps.rendered);
	fprintf(f, "litblit_previews_total{result=\"failed\"} %llu\n",
		(unsigned long long)ps.failed);
	fprintf(f, "litblit_previews_total{result=\"refused\"} %llu\n",
		(unsigned long long)ps.refused);
	metric_head(f, "litblit_preview_seconds_total", "counter",
		    "Wall time of the previews rendered, preparation included.");
	fputs("litblit_preview_seconds_total ", f);
	put_num(f, ps.seconds);
	fputc('\n', f);
	metric_head(f, "litblit_preview_cache_lookups_total", "counter",
		    "Preview preparations found in the cache, or not.");
	fprintf(f, "litblit_preview_cache_lookups_total{result=\"hit\"} %llu\n",
		(unsigned long long)ps.hits);
	fprintf(f, "litblit_preview_cache_lookups_total{result=\"miss\"} %llu\n",
		(unsigned long long)ps.misses);
	metric_head(f, "litblit_preview_cache_bytes", "gauge",
		    "Memory of the prepared previews kept (at most preview_cache_bytes).");
	fprintf(f, "litblit_preview_cache_bytes %zu\n", ps.cache_bytes);
	metric_head(f, "litblit_preview_cache_entries", "gauge",
		    "Prepared previews kept.");
	fprintf(f, "litblit_preview_cache_entries %zu\n", ps.cache_entries);
	metric_head(f, "litblit_previews_busy", "gauge",
		    "Previews rendering now (at most max_previews).");
	fprintf(f, "litblit_previews_busy %d\n", ps.busy);
}

enum MHD_Result
lbd_api_metrics(lbd_request *r)
{
	lbd_server *srv = lbd_srv(r);
	lbd_stats st;
	struct MHD_Response *resp;
	char *text = NULL;
	size_t len = 0;
	FILE *f;
	int i, has_inf = 0;
	unsigned code;
	size_t heap;

	memset(&st, 0, sizeof st);
	lbd_sched_stats(srv->sched, &st);
	f = open_memstream(&text, &len);
	if (f == NULL)
		return lbd_reply_error(r, MHD_HTTP_SERVICE_UNAVAILABLE,
				       "unavailable", NULL, "out of memory");

	metric_head(f, "litblit_jobs", "gauge", "Jobs known to the daemon, by status.");
	for (i = 0; i < LBD_NSTATUS; i++)
		fprintf(f, "litblit_jobs{status=\"%s\"} %d\n",
			lbd_status_name((lbd_status)i), st.jobs[i]);

	metric_head(f, "litblit_frames_rendered_total", "counter",
		    "Frames rendered since the daemon started.");
	fprintf(f, "litblit_frames_rendered_total %llu\n",
		(unsigned long long)st.frames_rendered);

	metric_head(f, "litblit_frame_render_seconds", "histogram",
		    "Wall time of one frame render, all layers encoded.");
	for (i = 0; i < st.nbuckets && i < 12; i++) {
		fputs("litblit_frame_render_seconds_bucket{le=\"", f);
		put_num(f, st.bucket_le[i]);
		fprintf(f, "\"} %llu\n", (unsigned long long)st.bucket_count[i]);
		has_inf |= isinf(st.bucket_le[i]) && st.bucket_le[i] > 0;
	}
	if (!has_inf)
		fprintf(f, "litblit_frame_render_seconds_bucket{le=\"+Inf\"} %llu\n",
			(unsigned long long)st.render_count);
	fputs("litblit_frame_render_seconds_sum ", f);
	put_num(f, st.render_seconds_sum);
	fprintf(f, "\nlitblit_frame_render_seconds_count %llu\n",
		(unsigned long long)st.render_count);

	metric_head(f, "litblit_queue_depth", "gauge",
		    "Frames waiting to be rendered in queued and running jobs.");
	fprintf(f, "litblit_queue_depth %d\n", st.queue_depth);
	metric_head(f, "litblit_workers_busy", "gauge",
		    "Render workers rendering a frame right now.");
	fprintf(f, "litblit_workers_busy %d\n", st.busy);
	metric_head(f, "litblit_workers", "gauge", "Render worker threads.");
	fprintf(f, "litblit_workers %d\n", st.workers);

	client_metrics(f, srv);
	preview_metrics(f, srv);
	verify_metrics(f, srv);
	export_metrics(f, srv);
	if (lbd_store_budget(srv->store) > 0) {
		metric_head(f, "litblit_store_bytes", "gauge",
			    "Bytes the files of the state dir take (counted with max_store_bytes set).");
		fprintf(f, "litblit_store_bytes %llu\n",
			(unsigned long long)lbd_store_used(srv->store));
		metric_head(f, "litblit_store_budget_bytes", "gauge",
			    "The state dir's budget, max_store_bytes.");
		fprintf(f, "litblit_store_budget_bytes %llu\n",
			(unsigned long long)lbd_store_budget(srv->store));
	}

	metric_head(f, "litblit_http_requests_total", "counter",
		    "HTTP requests answered since the daemon started, by status code.");
	for (code = 100; code < 600; code++) {
		uint64_t n = __atomic_load_n(&srv->http.requests[code], __ATOMIC_RELAXED);

		if (n > 0)
			fprintf(f, "litblit_http_requests_total{code=\"%u\"} %llu\n",
				code, (unsigned long long)n);
	}

	metric_head(f, "litblit_http_connections", "gauge",
		    "HTTP connections open right now (at most max_connections).");
	fprintf(f, "litblit_http_connections %d\n", lbd_http_connections(&srv->http));
	metric_head(f, "litblit_http_connections_max", "gauge",
		    "The connection limit in effect (max_connections, lowered to fit the open-files limit).");
	fprintf(f, "litblit_http_connections_max %d\n", srv->cfg.max_connections);

	heap = lb_heap_in_use();
	if (heap > 0) {
		metric_head(f, "litblit_heap_bytes", "gauge",
			    "Heap memory in use: allocated and not yet freed (below the resident size by what the allocator keeps for reuse).");
		fprintf(f, "litblit_heap_bytes %zu\n", heap);
	}

	metric_head(f, "process_start_time_seconds", "gauge",
		    "Start time of the process since the Unix epoch in seconds.");
	fputs("process_start_time_seconds ", f);
	put_num(f, floor(srv->started_at));
	fputc('\n', f);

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

/* A JSON number for a table value: an integer when it is one. */
static json_t *
num(const lb_param_def *d, double v)
{
	if (d->type != LB_PT_DOUBLE && v == floor(v) && fabs(v) < 9.1e15)
		return json_integer((json_int_t)v);
	return json_real(v);
}

static const char *
ptype_name(lb_ptype t)
{
	return t == LB_PT_INT ? "int" : t == LB_PT_SEED ? "seed" : "double";
}

enum MHD_Result
lbd_api_info(lbd_request *r)
{
	const lbd_config *c = &lbd_srv(r)->cfg;
	const lb_param_def *d;
	json_t *doc, *defs, *ml, *choices, *local;
	int m;

	defs = json_object();
	for (d = lb_param_defs; defs != NULL && d->key != NULL; d++) {
		double max = d->max;
		json_t *e;

		/* the daemon's own limits are part of the accepted range */
		if (strcmp(d->key, "frames") == 0 && c->max_frames < max)
			max = c->max_frames;
		if (strcmp(d->key, "params.k") == 0 && c->max_k < max)
			max = c->max_k;
		e = json_pack("{s:o,s:o,s:o,s:s,s:s}", "default", num(d, d->def),
			      "min", num(d, d->min), "max", num(d, max), "type",
			      ptype_name(d->type), "help", d->help);
		if (e != NULL && d->flag != NULL)
			json_object_set_new(e, "flag", json_string(d->flag));
		json_object_set_new(defs, d->key, e);
	}
	choices = json_object();
	for (const lb_enum_def *e = lb_enum_defs; choices != NULL && e->key != NULL; e++) {
		json_t *vals = json_array();

		for (int i = 0; vals != NULL && e->names[i] != NULL; i++)
			json_array_append_new(vals, json_string(e->names[i]));
		/* a set's default is its first value alone */
		json_object_set_new(choices, e->key,
				    json_pack("{s:o,s:o,s:b,s:s,s:s}", "values", vals,
					      "default", e->set ?
					      json_pack("[s]", e->names[0]) :
					      json_string(e->names[0]),
					      "set", e->set, "flag", e->flag,
					      "help", e->help));
	}
	local = json_object();
	for (const lb_local_def *l = lb_local_defs; local != NULL && l->key != NULL; l++) {
		json_t *e = json_pack("{s:f,s:f,s:b,s:s}", "min", l->min,
				      "max", l->max, "open_min", l->open_min,
				      "help", l->help);

		if (e != NULL && isfinite(l->def))
			json_object_set_new(e, "default", json_real(l->def));
		json_object_set_new(local, l->key, e);
	}
	ml = json_object();
	for (m = 0; ml != NULL && strcmp(lb_mode_name((lb_mode)m), "?") != 0; m++) {
		json_t *a = json_array();
		int l;

		for (l = 0; a != NULL && l < LB_NLAYERS; l++)
			if (lb_mode_layers((lb_mode)m) & LB_LAYER_BIT(l))
				json_array_append_new(a, json_string(lb_layer_name((lb_layer)l)));
		json_object_set_new(ml, lb_mode_name((lb_mode)m), a);
	}
	doc = json_pack("{s:s,s:{s:I,s:I,s:i,s:i,s:i,s:i,s:i,s:i},s:o,s:o,s:o,s:o,s:[ss],s:b,s:s}",
			"version", PACKAGE_VERSION,
			"limits",
			"max_upload_bytes", (json_int_t)c->max_upload_bytes,
			"max_pixels", (json_int_t)c->max_pixels,
			"max_frames", c->max_frames,
			"max_k", c->max_k,
			"max_queued_jobs", c->max_queued_jobs,
			"max_connections", c->max_connections,
			"request_timeout", c->request_timeout_s,
			"job_ttl", c->job_ttl_s,
			"defaults", defs,
			"choices", choices,
			"local", local,
			"mode_layers", ml,
			"input_types", "image/png", "image/x-exr",
			"auth", lbd_srv(r)->tokens != NULL,
			"backend", c->backend == LBD_BACKEND_SLURM ? "slurm" : "local");
	if (doc != NULL) {	/* GET /api/v1/jobs/{id}/animation.{format} */
		json_t *af = json_array();

		for (int k = 0; af != NULL && k < LB_ANIM_NFORMATS; k++)
			json_array_append_new(af, json_string(
				lb_anim_format_name((lb_anim_format)k)));
		json_object_set_new(doc, "animation_formats", af);
	}
	return lbd_reply_json(r, MHD_HTTP_OK, doc);
}
