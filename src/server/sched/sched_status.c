/* status.json (sched_status.h): the status names, the JSON of a job's
 * status and its writes, serialised and never going backwards. */
#include "server/sched/sched_status.h"

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/utf8.h"
#include "server/log.h"
#include "server/sched/sched_backend.h"
#include "server/sched/sched_job.h"

static const char *const status_names[LBD_NSTATUS] = {
	"queued", "running", "succeeded", "failed", "canceled"
};

const char *
lbd_status_name(lbd_status st)
{
	return (int)st >= 0 && st < LBD_NSTATUS ? status_names[st] : "unknown";
}

int
lbd_status_parse(const char *name, lbd_status *out)
{
	for (int i = 0; i < LBD_NSTATUS; i++)
		if (name != NULL && strcmp(name, status_names[i]) == 0) {
			*out = (lbd_status)i;
			return 0;
		}
	return -1;
}


json_t *
lbd_json_text(const char *s, size_t n)
{
	char *clean;
	json_t *v;

	if (s == NULL)
		return json_null();
	if (lb_utf8_valid(s, n))
		return json_stringn(s, n);
	if (n > (SIZE_MAX - 1) / 4 || (clean = malloc(4 * n + 1)) == NULL)
		return NULL;
	v = json_stringn(clean, lb_utf8_clean(clean, 4 * n + 1, s, n));
	free(clean);
	return v;
}

json_t *
lbd_sched_warnings_json(const char *warnings)
{
	json_t *a = json_array();
	const char *p = warnings;

	while (a != NULL && p != NULL && *p != '\0') {
		const char *nl = strchr(p, '\n');
		size_t n = nl ? (size_t)(nl - p) : strlen(p);

		if (json_array_append_new(a, lbd_json_text(p, n)) != 0) {
			json_decref(a);
			return NULL;
		}
		p = nl ? nl + 1 : NULL;
	}
	return a;
}

/* lbd_json_text of a whole string (NULL: JSON null). */
static json_t *
text_json(const char *s)
{
	return lbd_json_text(s, s != NULL ? strlen(s) : 0);
}

/* ---- status.json ---- */

static json_t *
time_json(double t)
{
	return t > 0 ? json_real(t) : json_null();
}

double
lbd_time_value(const json_t *v)
{
	return json_is_number(v) ? json_number_value(v) : 0;
}

char *
lbd_job_status_text_locked(const lbd_sched *s, const job *j)
{
	json_t *doc = json_object();
	char *text = NULL;

	if (doc == NULL)
		return NULL;
	if (json_object_set_new(doc, "status",
				json_string(lbd_status_name(j->status))) == 0 &&
	    json_object_set_new(doc, "created_at", time_json(j->created)) == 0 &&
	    json_object_set_new(doc, "started_at", time_json(j->started)) == 0 &&
	    json_object_set_new(doc, "finished_at", time_json(j->finished)) == 0 &&
	    json_object_set_new(doc, "error", text_json(j->error)) == 0 &&
	    json_object_set_new(doc, "done", json_integer(j->done)) == 0 &&
	    json_object_set_new(doc, "warnings", lbd_sched_warnings_json(j->warnings)) == 0 &&
	    (j->cl == NULL ||
	     json_object_set_new(doc, "client", text_json(j->cl->name)) == 0) &&
	    (s == NULL || s->be->status == NULL || s->be->status(j, doc) == 0))
		text = json_dumps(doc, JSON_INDENT(2) | JSON_REAL_PRECISION(17));
	json_decref(doc);
	return text;
}

/* An ended job whose status document cannot be built (out of memory):
 * it fails with a generic error, which the client sees, and its
 * status.json says so (a fixed text when even that cannot be built), so
 * a restart does not run it again. Returns the text to write, the
 * caller's to free. */
#define UNRECORDABLE "the job's status could not be recorded (out of memory); it is marked failed"

static char *
unrecordable_locked(lbd_sched *s, job *j)
{
	char buf[512], *text;
	int n;

	if (j->status != LBD_FAILED)
		lbd_job_set_status(s, j, LBD_FAILED);
	else
		j->ver++;
	free(j->error);
	j->error = strdup(UNRECORDABLE);
	lbd_log("job %s: %s", j->id, UNRECORDABLE);
	if ((text = lbd_job_status_text_locked(s, j)) != NULL)
		return text;
	n = snprintf(buf, sizeof buf,
		     "{\"status\": \"failed\", \"created_at\": %.17g, \"started_at\": null, \"finished_at\": %.17g, \"error\": \"%s\", \"done\": %d, \"warnings\": []}\n",
		     j->created, j->finished > 0 ? j->finished : j->created,
		     UNRECORDABLE, j->done);
	return n > 0 && (size_t)n < sizeof buf ? strdup(buf) : NULL;
}

/* Write the job's current status.json unless a newer one was written; a
 * failed write marks the job unsaved for lbd_sched_flush. Returns 1 when
 * what it wrote (or tried to) was a terminal status. Called without s->mu. */
int
lbd_job_persist(lbd_sched *s, job *j)
{
	lb_error err;
	char *text;
	uint64_t ver;
	int terminal, was;

	pthread_mutex_lock(&j->pmu);
	pthread_mutex_lock(&s->mu);
	text = lbd_job_status_text_locked(s, j);
	terminal = lbd_status_terminal(j->status);
	if (text == NULL && terminal && !j->removed)
		text = unrecordable_locked(s, j);
	ver = j->ver;
	pthread_mutex_unlock(&s->mu);
	if (j->removed || ver <= j->written_ver) {
		pthread_mutex_lock(&s->mu);
		j->unsaved = 0;		/* nothing newer to write */
		pthread_mutex_unlock(&s->mu);
		pthread_mutex_unlock(&j->pmu);
		free(text);
		return 0;
	}
	lb_error_clear(&err);
	if (text == NULL)
		lb_error_nomem(&err, "status.json");
	else if (lbd_store_job_write(s->store, j->id, "status.json", text,
				     &err) == 0)
		j->written_ver = ver;
	/* a failure is logged once, not at every retry of lbd_sched_flush */
	pthread_mutex_lock(&s->mu);
	was = j->unsaved;
	j->unsaved = j->written_ver != ver;
	pthread_mutex_unlock(&s->mu);
	if (j->written_ver != ver && !was)
		lbd_log("job %s: status not saved, retrying until it can be: %s",
			j->id, err.msg);
	else if (j->written_ver == ver && was)
		lbd_log("job %s: status saved (the state dir takes writes again)",
			j->id);
	pthread_mutex_unlock(&j->pmu);
	free(text);
	return terminal;
}
