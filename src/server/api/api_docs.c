/* The job and event documents of the API, made from the scheduler's plain
 * views and events: a job's status document, the job list, and the
 * Server-Sent Events text of a job's events. The frame URL is written
 * here only. */
#include <config.h>

#include "server/api/api.h"

#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <nettle/base16.h>

#include "server/log.h"

int
lbd_api_frame_url(const char *id, int f, char *buf, size_t cap)
{
	int n = snprintf(buf, cap, "/api/v1/jobs/%s/frames/%d.png", id, f);

	return n < 0 || (size_t)n >= cap ? -1 : n;
}

static json_t *
time_doc(double t)
{
	char buf[40];

	if (t <= 0)
		return json_null();
	lbd_rfc3339(t, buf, sizeof buf);
	return json_string(buf);
}

static json_t *
frame_url(const char *id, int f)
{
	char url[96];

	return lbd_api_frame_url(id, f, url, sizeof url) < 0 ? NULL
							     : json_string(url);
}

json_t *
lbd_api_job_doc(const lbd_job_view *v)
{
	json_t *doc = json_object(), *prog = json_object(), *frames = json_array();
	int bad = doc == NULL || prog == NULL || frames == NULL;

	if (!bad) {
		bad |= json_object_set_new(prog, "done", json_integer(v->done));
		bad |= json_object_set_new(prog, "total", json_integer(v->total));
		for (int f = 0; f < v->total && !bad; f++) {
			json_t *o;

			if (!v->rendered[f])
				continue;
			o = json_pack("{s:i,s:o}", "index", f, "url",
				      frame_url(v->id, f));
			bad |= json_array_append_new(frames, o);
		}
		bad |= json_object_set_new(doc, "id", json_string(v->id));
		bad |= json_object_set_new(doc, "name", lbd_json_text(v->name ?
					   v->name : "", v->name ? strlen(v->name) : 0));
		bad |= json_object_set_new(doc, "status",
					   json_string(v->deleting ? "deleting" :
						       lbd_status_name(v->status)));
		bad |= json_object_set_new(doc, "progress", prog);
		prog = NULL;
		bad |= json_object_set_new(doc, "created_at", time_doc(v->created));
		bad |= json_object_set_new(doc, "started_at", time_doc(v->started));
		bad |= json_object_set_new(doc, "finished_at",
					   time_doc(v->finished));
		bad |= json_object_set_new(doc, "error", lbd_json_text(v->error,
					   v->error ? strlen(v->error) : 0));
		bad |= json_object_set_new(doc, "warnings",
					   lbd_sched_warnings_json(v->warnings));
		if (v->spec != NULL)
			bad |= json_object_set(doc, "spec", v->spec);
		bad |= json_object_set_new(doc, "frames", frames);
		frames = NULL;
	}
	json_decref(prog);
	json_decref(frames);
	if (bad) {
		json_decref(doc);
		return NULL;
	}
	return doc;
}

json_t *
lbd_api_job_json(lbd_sched *s, const char *id)
{
	lbd_job_view v;
	json_t *doc;

	if (lbd_sched_job_view(s, id, 1, &v) != 1)
		return NULL;
	doc = lbd_api_job_doc(&v);
	lbd_job_view_release(&v);
	return doc;
}

/* url (a path) with the server's public_url before it, as a string. */
static json_t *
public(const lbd_server *srv, const char *url)
{
	char buf[1024];

	if (srv->cfg.public_url[0] == '\0')
		return json_string(url);
	snprintf(buf, sizeof buf, "%s%s", srv->cfg.public_url, url);
	return json_string(buf);
}

/* The job's outputs (doc/api.md, "The status document"): per layer the
 * frame URL template and the frames done, the zip, and the animations
 * with whether each is made (for the final layer at the defaults: ?layer=
 * and the rest make others). */
static json_t *
outputs(lbd_server *srv, const char *id, json_t *doc)
{
	static const lb_anim_format formats[] = {
		LB_ANIM_WEBP, LB_ANIM_MP4, LB_ANIM_WEBM, LB_ANIM_GIF
	};
	json_t *out = json_object(), *layers = json_object(), *anims = json_array();
	json_t *spec_layers = json_object_get(json_object_get(doc, "spec"), "layers");
	json_int_t done = json_integer_value(json_object_get(
		json_object_get(doc, "progress"), "done"));
	int ended = strcmp(json_string_value(json_object_get(doc, "status")) ?
			   json_string_value(json_object_get(doc, "status")) : "",
			   "succeeded") == 0;
	char url[256];
	size_t i;
	json_t *l;
	int bad = out == NULL || layers == NULL || anims == NULL;

	json_array_foreach(spec_layers, i, l) {
		const char *name = json_string_value(l);

		if (name == NULL || bad)
			continue;
		snprintf(url, sizeof url, "/api/v1/jobs/%s/frames/{n}.png%s%s", id,
			 strcmp(name, "final") == 0 ? "" : "?layer=",
			 strcmp(name, "final") == 0 ? "" : name);
		bad |= json_object_set_new(layers, name,
			json_pack("{s:o,s:I}", "url", public(srv, url),
				  "frames_done", done));
	}
	for (i = 0; i < sizeof formats / sizeof formats[0] && !bad; i++) {
		lbd_export_req req;
		lbd_export ex;
		lb_error err;
		int made = 0;

		memset(&req, 0, sizeof req);
		req.format = formats[i];
		req.layer = LB_LAYER_FINAL;
		req.quality = -1;
		memset(req.background, 255, sizeof req.background);
		req.probe = 1;
		if (ended && lbd_sched_export(srv->sched, id, &req, &ex, &err) == 0)
			made = ex.state == LBD_EXPORT_READY;
		snprintf(url, sizeof url, "/api/v1/jobs/%s/animation.%s", id,
			 lb_anim_format_name(formats[i]));
		bad |= json_array_append_new(anims,
			json_pack("{s:s,s:o,s:b}", "format",
				  lb_anim_format_name(formats[i]), "url",
				  public(srv, url), "made", made));
	}
	snprintf(url, sizeof url, "/api/v1/jobs/%s/frames.zip", id);
	if (!bad) {
		bad |= json_object_set_new(out, "layers", layers);
		layers = NULL;
		bad |= json_object_set_new(out, "zip", public(srv, url));
		bad |= json_object_set_new(out, "animations", anims);
		anims = NULL;
	}
	json_decref(layers);
	json_decref(anims);
	if (bad) {
		json_decref(out);
		return NULL;
	}
	return out;
}

json_t *
lbd_api_job_status(lbd_server *srv, const char *id)
{
	json_t *doc = lbd_api_job_json(srv->sched, id), *frames, *f, *o;
	size_t i;

	if (doc == NULL)
		return NULL;
	if (srv->cfg.public_url[0] != '\0') {
		frames = json_object_get(doc, "frames");
		json_array_foreach(frames, i, f) {
			const char *u = json_string_value(json_object_get(f, "url"));

			if (u != NULL)
				json_object_set_new(f, "url", public(srv, u));
		}
	}
	o = outputs(srv, id, doc);
	if (o == NULL || json_object_set_new(doc, "outputs", o) != 0) {
		json_decref(doc);
		return NULL;
	}
	if ((o = lbd_hooks_job_json(srv->hooks, id)) != NULL)
		json_object_set_new(doc, "webhook", o);
	return doc;
}

json_t *
lbd_api_jobs_json(lbd_sched *s, int filter, int limit)
{
	return lbd_api_jobs_json_of(s, NULL, filter, limit);
}

json_t *
lbd_api_jobs_json_of(lbd_sched *s, const char *client, int filter, int limit)
{
	lbd_page_key next;

	return lbd_api_jobs_page_json(s, client, filter, limit, NULL, &next);
}

json_t *
lbd_api_jobs_page_json(lbd_sched *s, const char *client, int filter,
		       int limit, const lbd_page_key *after, lbd_page_key *next)
{
	json_t *doc = json_object(), *list = json_array();
	lbd_job_view *v = NULL;
	int n = 0, more = 0, bad = doc == NULL || list == NULL ||
			 lbd_sched_job_page(s, client, filter, limit, after, &v,
					    &n, &more) < 0;

	next->id[0] = '\0';
	if (!bad && more && n > 0) {
		next->created = v[n - 1].created;
		memcpy(next->id, v[n - 1].id, sizeof next->id);
	}
	for (int i = 0; i < n; i++) {
		json_t *one = bad ? NULL : lbd_api_job_doc(&v[i]);

		/* a job whose document cannot be made is listed all the same,
		 * with what is sure, and never takes the list down with it */
		if (!bad && one == NULL)
			one = json_pack("{s:s,s:s,s:s}", "id", v[i].id, "status",
					v[i].deleting ? "deleting" :
					lbd_status_name(v[i].status), "error",
					"this job's document could not be made (out of memory): GET the job");
		if (!bad)
			bad |= json_array_append_new(list, one);
		lbd_job_view_release(&v[i]);
	}
	free(v);
	if (!bad) {
		bad = json_object_set_new(doc, "jobs", list);
		list = NULL;
	}
	json_decref(list);
	if (bad) {
		json_decref(doc);
		return NULL;
	}
	return doc;
}

void
lbd_api_cursor_text(const lbd_page_key *k, char *buf, size_t cap)
{
	uint64_t bits;

	memcpy(&bits, &k->created, sizeof bits);
	snprintf(buf, cap, "%016" PRIx64 "%s", bits, k->id);
}

int
lbd_api_cursor_parse(const char *text, lbd_page_key *k)
{
	struct base16_decode_ctx c;
	unsigned char b[8];
	size_t got = sizeof b;
	uint64_t bits = 0;

	/* 16 hex digits of the time's bits, then a job id */
	if (strlen(text) != 16 + LBD_JOB_ID_LEN ||
	    !lbd_store_job_id_valid(text + 16))
		return -1;
	base16_decode_init(&c);
	if (!base16_decode_update(&c, &got, b, 16, text) ||
	    !base16_decode_final(&c) || got != sizeof b)
		return -1;
	for (size_t i = 0; i < sizeof b; i++)
		bits = bits << 8 | b[i];
	memcpy(&k->created, &bits, sizeof bits);
	memcpy(k->id, text + 16, LBD_JOB_ID_LEN + 1);
	return isfinite(k->created) ? 0 : -1;
}

/* The data line of an event, into buf; its length or -1 when it does not
 * fit. */
static int
event_data(const lbd_event *e, char *buf, size_t cap)
{
	char url[96];
	json_t *doc;
	char *text;
	int n;

	switch (e->type) {
	case LBD_EV_PROGRESS:
		n = snprintf(buf, cap, "{\"done\":%d,\"total\":%d}", e->val,
			     e->total);
		break;
	case LBD_EV_FRAME:
		n = lbd_api_frame_url(e->job_id, e->val, url, sizeof url) < 0 ? -1 :
		    snprintf(buf, cap, "{\"index\":%d,\"url\":\"%s\"}", e->val, url);
		break;
	default:
		doc = json_pack("{s:s,s:o,s:o}", "status",
				lbd_status_name(e->status), "error",
				lbd_json_text(e->error, e->error != NULL ?
					      strlen(e->error) : 0),
				"warnings", lbd_sched_warnings_json(e->warnings));
		text = doc ? json_dumps(doc, JSON_COMPACT) : NULL;
		json_decref(doc);
		n = text ? snprintf(buf, cap, "%s", text) : -1;
		free(text);
		break;
	}
	if (n >= 0 && (size_t)n < cap)
		return n;
	/* The done event is always sent, or its clients would wait for it
	 * forever: when its document cannot be made (out of memory) or
	 * does not fit, a fixed one with the status. */
	if (e->type != LBD_EV_DONE)
		return -1;
	n = snprintf(buf, cap, "{\"status\":\"%s\",\"error\":%s,\"warnings\":[]}",
		     lbd_status_name(e->status), e->error == NULL ? "null" :
		     "\"the job's final document could not be sent (out of memory or too long): GET the job\"");
	return n < 0 || (size_t)n >= cap ? -1 : n;
}

size_t
lbd_api_events_text(lbd_sched *s, lbd_sub *sub, uint64_t *last, char *buf,
		    size_t cap, int *ended)
{
	static const char *const names[] = { "progress", "frame", "done" };
	size_t used = 0;
	lbd_event e;

	*ended = 0;
	if (cap == 0)
		return 0;
	buf[0] = '\0';
	while (lbd_sched_event(s, sub, *last, &e, ended) == 1) {
		char data[LB_ERROR_MSG_MAX * 8 + 256];	/* an escaped error */
		int n = event_data(&e, data, sizeof data);
		int m = n < 0 ? -1 :
			snprintf(buf + used, cap - used,
				 "id: %" PRIu64 "\nevent: %s\ndata: %s\n\n", e.id,
				 names[e.type], data);

		lbd_event_release(&e);
		if (m < 0 || (size_t)m >= cap - used) {
			buf[used] = '\0';
			break;
		}
		used += (size_t)m;
		*last = e.id;
	}
	/* *ended: the last lbd_sched_event found nothing past the done
	 * event (a full buffer leaves it 0) */
	return used;
}
