/* The scheduler: jobs render to the state dir byte-identical to a direct
 * render, events arrive in order, cancel/delete/limits behave, a restart
 * resumes an interrupted job to the same bytes, and round-robin lets a
 * short job overtake a long one. Test data is made here (the built-in
 * sample generators), small enough to render in milliseconds. */
#include "testutil.h"

#include <dirent.h>
#include <errno.h>
#include <limits.h>
#include <pthread.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <time.h>
#include <unistd.h>

#include "core/plan.h"
#include "core/sample.h"
#include "io/file.h"
#include "io/job.h"
#include "io/png.h"
#include "server/conf.h"
#include "server/api/api.h"
#include "server/sched/sched.h"
#include "server/store/store.h"

#define SIZE 64
#define WAIT_S 60.0

typedef struct fixture {
	char dir[64];
	lbd_config cfg;
	lbd_store *store;
	lbd_sched *s;
	char ex[LBD_ASSET_ID_LEN + 1];
	char nm[LBD_ASSET_ID_LEN + 1];
	char seq[3][LBD_ASSET_ID_LEN + 1];
} fixture;

static double
now_s(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

static void
sleep_ms(int ms)
{
	struct timespec ts = { ms / 1000, (long)(ms % 1000) * 1000000L };

	nanosleep(&ts, NULL);
}

/* A float image as a raster, then PNG bytes. */
static void
encode_image(const lb_image *img, int depth, unsigned char **png, size_t *len)
{
	lb_raster *r = lb_raster_new(img->w, img->h, img->c, depth, NULL);
	size_t n = (size_t)img->w * img->h * img->c;
	lb_error err;

	assert_non_null(r);
	for (size_t i = 0; i < n; i++) {
		if (depth == 16)
			((uint16_t *)(void *)r->data)[i] = lb_q16(img->px[i]);
		else
			r->data[i] = lb_q8(img->px[i]);
	}
	assert_int_equal(lb_png_encode(r, 1, png, len, &err), 0);
	lb_raster_free(r);
}

static void
put_image(fixture *fx, lb_image *img, int depth, char *id)
{
	unsigned char *png = NULL;
	size_t len = 0;
	lb_error err;
	int created;

	assert_non_null(img);
	encode_image(img, depth, &png, &len);
	if (lbd_store_put_asset(fx->store, png, len, id, &created, &err) < 0)
		fail_msg("put_asset: %s", err.msg);
	free(png);
	lb_image_free(img);
}

static void
open_sched(fixture *fx)
{
	lb_error err;

	lb_error_clear(&err);
	fx->s = lbd_sched_new(fx->store, &fx->cfg, &err);
	if (fx->s == NULL)
		fail_msg("lbd_sched_new: %s", err.msg);
}

static int
setup_workers(void **state, int workers)
{
	fixture *fx = calloc(1, sizeof *fx);
	lb_error err;

	assert_non_null(fx);
	snprintf(fx->dir, sizeof fx->dir, "/tmp/test_sched.XXXXXX");
	assert_non_null(mkdtemp(fx->dir));
	lbd_config_defaults(&fx->cfg, 0);
	snprintf(fx->cfg.state_dir, sizeof fx->cfg.state_dir, "%s", fx->dir);
	fx->cfg.workers = workers;
	fx->store = lbd_store_open(fx->dir, &err);
	if (fx->store == NULL)
		fail_msg("lbd_store_open: %s", err.msg);
	put_image(fx, lb_sample_exemplar(SIZE, 1, &err), 8, fx->ex);
	put_image(fx, lb_sample_normals(SIZE, SIZE, 0.0, &err), 16, fx->nm);
	for (int i = 0; i < 3; i++)
		put_image(fx, lb_sample_normals(SIZE, SIZE, -20.0 + 20.0 * i,
						&err), 16, fx->seq[i]);
	*state = fx;
	return 0;
}

static int
setup2(void **state)
{
	return setup_workers(state, 2);
}

static int
setup1(void **state)
{
	return setup_workers(state, 1);
}

static int
teardown(void **state)
{
	fixture *fx = *state;

	lbd_sched_free(fx->s, 30);
	lbd_store_free(fx->store);
	tu_rm_rf(fx->dir);
	free(fx);
	return 0;
}

/* A spec from a job document (asset ids as they are). */
static void
make_spec(lb_spec *spec, const char *doc)
{
	lb_error err;

	if (lb_job_parse(doc, strlen(doc), spec, 1, NULL, NULL, &err) < 0)
		fail_msg("lb_job_parse: %s (%s)", err.msg, doc);
}

static void
rotation_doc(const fixture *fx, char *buf, size_t cap, int frames,
	     const char *extra)
{
	snprintf(buf, cap,
		 "{\"exemplar\": \"%s\", \"normals\": \"%s\", \"frames\": %d,"
		 " \"params\": {\"k\": 12}%s}", fx->ex, fx->nm, frames, extra);
}

static void
submit_doc(fixture *fx, const char *doc, char *id)
{
	lb_spec spec;
	lb_error err;

	make_spec(&spec, doc);
	lb_error_clear(&err);
	if (lbd_sched_submit(fx->s, "test", &spec, id, &err) < 0)
		fail_msg("submit: %s", err.msg);
	assert_null(spec.exemplar);	/* the scheduler took the contents */
	lb_spec_free(&spec);
	assert_true(lbd_store_job_id_valid(id));
}

static const char *
job_status(fixture *fx, const char *id, json_t **doc_out)
{
	json_t *doc = lbd_api_job_json(fx->s, id);
	static _Thread_local char st[32];

	if (doc == NULL)
		return NULL;
	snprintf(st, sizeof st, "%s",
		 json_string_value(json_object_get(doc, "status")));
	if (doc_out != NULL)
		*doc_out = doc;
	else
		json_decref(doc);
	return st;
}

static int
is_finished(const char *st)
{
	return st != NULL && (strcmp(st, "succeeded") == 0 ||
			      strcmp(st, "failed") == 0 ||
			      strcmp(st, "canceled") == 0);
}

/* Poll until the job has ended; its status document. */
static json_t *
wait_finished(fixture *fx, const char *id)
{
	double t0 = now_s();

	for (;;) {
		json_t *doc = NULL;
		const char *st = job_status(fx, id, &doc);

		assert_non_null(st);
		if (is_finished(st))
			return doc;
		json_decref(doc);
		if (now_s() - t0 > WAIT_S)
			fail_msg("job %s still %s after %.0f s", id, st, WAIT_S);
		sleep_ms(2);
	}
}

static void
expect_status(json_t *doc, const char *want)
{
	const char *st = json_string_value(json_object_get(doc, "status"));

	if (st == NULL || strcmp(st, want) != 0)
		fail_msg("status %s, expected %s (error: %s)", st ? st : "?", want,
			 json_string_value(json_object_get(doc, "error")) ?
			 json_string_value(json_object_get(doc, "error")) : "none");
}

static unsigned char *
read_all(const char *path, size_t *len)
{
	unsigned char *buf = NULL;
	lb_error err;

	if (lb_file_read(path, (size_t)1 << 28, &buf, len, &err) < 0)
		return NULL;
	return buf;
}

static lb_image *
decode_asset(fixture *fx, const char *id)
{
	char path[PATH_MAX];
	lb_error err;
	lb_image *img;

	assert_int_equal(lbd_store_asset_path(fx->store, id, path, sizeof path,
					      &err), 0);
	img = lb_png_read_file(path, 0, NULL, &err);
	if (img == NULL)
		fail_msg("decode %s: %s", id, err.msg);
	return img;
}

static lb_guide *
guide_asset(fixture *fx, const char *id, int flip_y)
{
	lb_image *img = decode_asset(fx, id);
	lb_error err;
	lb_guide *g = lb_guide_from_image(img, flip_y, &err);

	assert_non_null(g);
	lb_image_free(img);
	return g;
}

/* Every layer of every frame of job id equals a direct render of doc. */
static void
expect_reference(fixture *fx, const char *id, const char *doc)
{
	lb_spec spec;
	lb_image *ex;
	lb_guide *map = NULL;
	lb_plan *plan;
	lb_error err;

	make_spec(&spec, doc);
	ex = decode_asset(fx, spec.exemplar);
	if (spec.n_normals == 1)
		map = guide_asset(fx, spec.normals[0], spec.flip_y);
	plan = lb_plan_new(&spec, ex, map, &err);
	if (plan == NULL)
		fail_msg("lb_plan_new: %s", err.msg);
	for (int f = 0; f < spec.frames; f++) {
		lb_guide *fm = spec.n_normals > 1 ?
			       guide_asset(fx, spec.normals[f], spec.flip_y) :
			       NULL;
		lb_frame fr;

		memset(&fr, 0, sizeof fr);
		assert_int_equal(lb_plan_render(plan, f, fm, &fr, &err), 0);
		for (int l = 0; l < LB_NLAYERS; l++) {
			unsigned char *want = NULL, *got;
			size_t wlen = 0, glen = 0;
			char path[PATH_MAX];

			if (!(spec.layers & LB_LAYER_BIT(l)))
				continue;
			assert_int_equal(lb_png_encode(fr.layer[l], spec.compression,
						       &want, &wlen, &err), 0);
			assert_int_equal(lbd_store_frame_path(fx->store, id,
							      (lb_layer)l, f, path,
							      sizeof path), 0);
			got = read_all(path, &glen);
			if (got == NULL)
				fail_msg("frame %d: no file %s", f, path);
			if (glen != wlen || memcmp(got, want, wlen) != 0)
				fail_msg("frame %d layer %s differs from the direct render",
					 f, lb_layer_name((lb_layer)l));
			free(got);
			free(want);
		}
		lb_frame_release(&fr);
		lb_guide_free(fm);
	}
	lb_plan_free(plan);
	lb_guide_free(map);
	lb_image_free(ex);
	lb_spec_free(&spec);
}

static int
frames_on_disk(fixture *fx, const char *id, int total)
{
	int n = 0;

	for (int f = 0; f < total; f++) {
		char path[PATH_MAX];

		assert_int_equal(lbd_store_frame_path(fx->store, id,
						      LB_LAYER_FINAL, f, path,
						      sizeof path), 0);
		n += access(path, F_OK) == 0;
	}
	return n;
}

/* ---- events ---- */

static int wakes;
static pthread_mutex_t wake_mu = PTHREAD_MUTEX_INITIALIZER;

static void
on_wake(void *ctx)
{
	(void)ctx;
	pthread_mutex_lock(&wake_mu);
	wakes++;
	pthread_mutex_unlock(&wake_mu);
}

/* Parse an SSE stream: checks the numbering and returns the event names
 * in order (space-separated) and the frames seen. */
static void
parse_events(const char *text, uint64_t first, char *names, size_t cap,
	     int *frames, int *last_done)
{
	uint64_t expect = first;
	const char *p = text;

	names[0] = '\0';
	*frames = 0;
	while (*p != '\0') {
		unsigned long long id;
		char ev[32], data[1024];
		int n = 0;

		if (sscanf(p, "id: %llu\nevent: %31[a-z]\ndata: %1023[^\n]\n\n%n",
			   &id, ev, data, &n) != 3 || n == 0)
			fail_msg("bad SSE text at: %.80s", p);
		assert_int_equal(id, expect);
		expect++;
		{
			size_t len = strlen(names);

			snprintf(names + len, cap - len, "%s%s", len ? " " : "",
				 ev);
		}
		if (strcmp(ev, "frame") == 0)
			(*frames)++;
		if (strcmp(ev, "progress") == 0) {
			json_t *d = json_loads(data, 0, NULL);

			assert_non_null(d);
			assert_true(json_integer_value(json_object_get(d, "done")) >=
				    *last_done);
			*last_done = (int)json_integer_value(json_object_get(d, "done"));
			json_decref(d);
		}
		if (strcmp(ev, "done") == 0) {
			json_t *d = json_loads(data, 0, NULL);

			assert_non_null(d);
			assert_string_equal(json_string_value(json_object_get(d,
						"status")), "succeeded");
			assert_true(json_is_null(json_object_get(d, "error")));
			json_decref(d);
		}
		p += n;
	}
}

/* ---- tests ---- */

static void
test_render_matches_direct(void **state)
{
	fixture *fx = *state;
	char doc[1024], id[LBD_JOB_ID_LEN + 1], all[65536], names[1024];
	json_t *st, *frames;
	uint64_t last = 0;
	lbd_sub *sub;
	lbd_stats stats;
	size_t used = 0;
	int ended = 0, nframes = 0, done = -1;
	unsigned layers;
	int total;

	open_sched(fx);
	rotation_doc(fx, doc, sizeof doc, 4,
		     ", \"name\": \"four\", \"layers\": [\"final\", \"clusters\", \"guidance\"]");
	submit_doc(fx, doc, id);
	sub = lbd_sched_subscribe(fx->s, id, on_wake, NULL);
	assert_non_null(sub);
	st = wait_finished(fx, id);
	expect_status(st, "succeeded");
	assert_string_equal(json_string_value(json_object_get(st, "id")), id);
	assert_string_equal(json_string_value(json_object_get(st, "name")), "four");
	assert_int_equal(json_integer_value(json_object_get(
		json_object_get(st, "progress"), "done")), 4);
	assert_int_equal(json_integer_value(json_object_get(
		json_object_get(st, "progress"), "total")), 4);
	assert_true(json_is_string(json_object_get(st, "created_at")));
	assert_true(json_is_string(json_object_get(st, "started_at")));
	assert_true(json_is_string(json_object_get(st, "finished_at")));
	assert_true(json_is_null(json_object_get(st, "error")));
	assert_string_equal(json_string_value(json_object_get(
		json_object_get(st, "spec"), "exemplar")), fx->ex);
	frames = json_object_get(st, "frames");
	assert_int_equal(json_array_size(frames), 4);
	for (int f = 0; f < 4; f++) {
		char url[128];

		snprintf(url, sizeof url, "/api/v1/jobs/%s/frames/%d.png", id, f);
		assert_int_equal(json_integer_value(json_object_get(
			json_array_get(frames, (size_t)f), "index")), f);
		assert_string_equal(json_string_value(json_object_get(
			json_array_get(frames, (size_t)f), "url")), url);
		assert_int_equal(lbd_sched_frame_ready(fx->s, id, f), 1);
	}
	assert_int_equal(lbd_sched_frame_ready(fx->s, id, 4), -1);
	assert_int_equal(lbd_sched_frame_ready(fx->s, "nope", 0), -1);
	assert_int_equal(lbd_sched_job_layers(fx->s, id, &layers, &total), 0);
	assert_int_equal(total, 4);
	assert_int_equal(layers, LB_LAYER_BIT(LB_LAYER_FINAL) |
			 LB_LAYER_BIT(LB_LAYER_CLUSTERS) |
			 LB_LAYER_BIT(LB_LAYER_GUIDANCE));
	json_decref(st);

	expect_reference(fx, id, doc);

	/* the events, read in small pieces: numbered from 1, in order. The
	 * status reads succeeded a moment before the done event is queued
	 * (a client is woken for it), so an empty read waits a little: 10 s
	 * at most, a hang detector */
	for (int idle = 0; !ended; ) {
		char piece[200];
		size_t n = lbd_api_events_text(fx->s, sub, &last, piece, sizeof piece,
					    &ended);

		assert_true(n < sizeof piece);
		assert_true(used + n < sizeof all);
		memcpy(all + used, piece, n);
		used += n;
		all[used] = '\0';
		if (n == 0 && !ended) {
			assert_true(++idle < 1000);
			usleep(10000);
		}
	}
	parse_events(all, 1, names, sizeof names, &nframes, &done);
	assert_int_equal(nframes, 4);
	assert_int_equal(done, 4);
	assert_non_null(strstr(names, "progress"));
	assert_int_equal(strcmp(names + strlen(names) - 4, "done"), 0);
	/* nothing after "done" */
	assert_int_equal(lbd_api_events_text(fx->s, sub, &last, all, sizeof all,
					  &ended), 0);
	assert_true(ended);
	pthread_mutex_lock(&wake_mu);
	assert_true(wakes > 0);
	pthread_mutex_unlock(&wake_mu);
	lbd_sched_unsubscribe(fx->s, sub);
	lbd_sched_unsubscribe(fx->s, NULL);

	/* a late subscriber replays everything */
	sub = lbd_sched_subscribe(fx->s, id, on_wake, NULL);
	assert_non_null(sub);
	last = 0;
	used = lbd_api_events_text(fx->s, sub, &last, all, sizeof all, &ended);
	assert_true(used > 0);
	assert_true(ended);
	parse_events(all, 1, names, sizeof names, &nframes, &(int){ -1 });
	assert_int_equal(nframes, 4);
	/* Last-Event-ID: only what follows */
	last = 3;
	used = lbd_api_events_text(fx->s, sub, &last, all, sizeof all, &ended);
	parse_events(all, 4, names, sizeof names, &nframes, &(int){ -1 });
	lbd_sched_unsubscribe(fx->s, sub);
	assert_null(lbd_sched_subscribe(fx->s, "0123456789abcdef0123456789abcdef",
					on_wake, NULL));

	lbd_sched_stats(fx->s, &stats);
	assert_int_equal(stats.jobs[LBD_SUCCEEDED], 1);
	assert_int_equal(stats.frames_rendered, 4);
	assert_int_equal(stats.render_count, 4);
	assert_int_equal(stats.workers, 2);
	assert_int_equal(stats.queue_depth, 0);
	assert_true(stats.nbuckets > 0 && stats.nbuckets <= 12);
	for (int b = 1; b < stats.nbuckets; b++) {
		assert_true(stats.bucket_le[b] > stats.bucket_le[b - 1]);
		assert_true(stats.bucket_count[b] >= stats.bucket_count[b - 1]);
	}
	assert_true(stats.bucket_count[stats.nbuckets - 1] <= 4);
	assert_true(stats.render_seconds_sum > 0);
}

static void
test_sequence(void **state)
{
	fixture *fx = *state;
	char doc[1024], id[LBD_JOB_ID_LEN + 1];
	json_t *st;

	open_sched(fx);
	snprintf(doc, sizeof doc,
		 "{\"exemplar\": \"%s\", \"normals\": [\"%s\", \"%s\", \"%s\"],"
		 " \"frames\": 3, \"params\": {\"k\": 12}}", fx->ex, fx->seq[0],
		 fx->seq[1], fx->seq[2]);
	submit_doc(fx, doc, id);
	st = wait_finished(fx, id);
	expect_status(st, "succeeded");
	json_decref(st);
	expect_reference(fx, id, doc);
}

static void
test_list_and_delete(void **state)
{
	fixture *fx = *state;
	char doc[1024], a[LBD_JOB_ID_LEN + 1], b[LBD_JOB_ID_LEN + 1];
	char path[PATH_MAX];
	json_t *list, *jobs;
	struct stat sb;

	open_sched(fx);
	rotation_doc(fx, doc, sizeof doc, 2, "");
	submit_doc(fx, doc, a);
	submit_doc(fx, doc, b);
	json_decref(wait_finished(fx, a));
	json_decref(wait_finished(fx, b));

	list = lbd_api_jobs_json(fx->s, -1, 0);
	jobs = json_object_get(list, "jobs");
	assert_int_equal(json_array_size(jobs), 2);
	/* newest first, without the spec */
	assert_string_equal(json_string_value(json_object_get(
		json_array_get(jobs, 0), "id")), b);
	assert_null(json_object_get(json_array_get(jobs, 0), "spec"));
	json_decref(list);
	list = lbd_api_jobs_json(fx->s, -1, 1);
	assert_int_equal(json_array_size(json_object_get(list, "jobs")), 1);
	json_decref(list);
	list = lbd_api_jobs_json(fx->s, LBD_QUEUED, 0);
	assert_int_equal(json_array_size(json_object_get(list, "jobs")), 0);
	json_decref(list);
	list = lbd_api_jobs_json(fx->s, LBD_SUCCEEDED, 0);
	assert_int_equal(json_array_size(json_object_get(list, "jobs")), 2);
	json_decref(list);

	snprintf(path, sizeof path, "%s/jobs/%s", lbd_store_dir(fx->store), a);
	assert_int_equal(stat(path, &sb), 0);
	assert_int_equal(lbd_sched_cancel(fx->s, a), 1);	/* already ended */
	assert_int_equal(lbd_sched_delete(fx->s, a), 0);
	assert_int_equal(stat(path, &sb), -1);
	assert_null(lbd_api_job_json(fx->s, a));
	assert_int_equal(lbd_sched_delete(fx->s, a), -1);
	assert_int_equal(lbd_sched_cancel(fx->s, a), -1);
	assert_non_null(job_status(fx, b, NULL));
}

static void
test_cancel(void **state)
{
	fixture *fx = *state;
	char doc[1024], id[LBD_JOB_ID_LEN + 1], id2[LBD_JOB_ID_LEN + 1];
	char text[65536];
	uint64_t last = 0;
	lbd_sub *sub;
	json_t *st;
	int ended = 0, done, on_disk;
	double t0 = now_s();

	open_sched(fx);
	rotation_doc(fx, doc, sizeof doc, 1500, "");
	submit_doc(fx, doc, id);
	sub = lbd_sched_subscribe(fx->s, id, on_wake, NULL);
	assert_non_null(sub);
	while (lbd_sched_frame_ready(fx->s, id, 0) != 1) {
		assert_true(now_s() - t0 < WAIT_S);
		sleep_ms(1);
	}
	assert_int_equal(lbd_sched_cancel(fx->s, id), 0);
	assert_int_equal(lbd_sched_cancel(fx->s, id), 1);
	st = wait_finished(fx, id);
	expect_status(st, "canceled");
	assert_true(json_is_string(json_object_get(st, "finished_at")));
	json_decref(st);

	/* the "done" event comes once running frames have finished; then
	 * nothing moves any more */
	t0 = now_s();
	while (!ended) {
		(void)lbd_api_events_text(fx->s, sub, &last, text, sizeof text,
				       &ended);
		assert_true(now_s() - t0 < WAIT_S);
		sleep_ms(1);
	}
	lbd_sched_unsubscribe(fx->s, sub);
	st = lbd_api_job_json(fx->s, id);
	done = (int)json_integer_value(json_object_get(
		json_object_get(st, "progress"), "done"));
	json_decref(st);
	assert_true(done >= 1 && done < 1500);
	sleep_ms(50);
	on_disk = frames_on_disk(fx, id, 1500);
	assert_int_equal(on_disk, done);

	/* a queued job can be canceled too; deleting a running one cancels
	 * it: gone at once, or, when a worker had begun its preparation, once
	 * that has ended (it reads "deleting" meanwhile) */
	submit_doc(fx, doc, id2);
	assert_int_equal(lbd_sched_delete(fx->s, id2), 0);
	t0 = now_s();
	while ((st = lbd_api_job_json(fx->s, id2)) != NULL) {
		assert_string_equal(json_string_value(json_object_get(st, "status")),
				    "deleting");
		json_decref(st);
		assert_true(now_s() - t0 < WAIT_S);
		sleep_ms(1);
	}
}

static void
expect_submit_error(fixture *fx, const char *doc, lb_errcode code,
		    const char *field, const char *msg)
{
	char id[LBD_JOB_ID_LEN + 1];
	lb_spec spec;
	lb_error err;

	make_spec(&spec, doc);
	lb_error_clear(&err);
	assert_int_equal(lbd_sched_submit(fx->s, "test", &spec, id, &err), -1);
	assert_int_equal(err.code, code);
	if (field != NULL)
		assert_string_equal(err.field, field);
	if (strncmp(err.msg, msg, strlen(msg)) != 0)
		fail_msg("message '%s', expected '%s...'", err.msg, msg);
	/* on failure the spec is still the caller's */
	assert_non_null(spec.exemplar);
	lb_spec_free(&spec);
}

static void
test_limits(void **state)
{
	fixture *fx = *state;
	char doc[1024], msg[256], id[LBD_JOB_ID_LEN + 1];
	const char *missing = "sha256:0000000000000000000000000000000000000000000000000000000000000000";
	char **jobs = NULL;
	lb_error err;
	int n = -1;

	fx->cfg.max_frames = 10;
	fx->cfg.max_k = 64;
	fx->cfg.max_queued_jobs = 1;
	open_sched(fx);

	rotation_doc(fx, doc, sizeof doc, 11, "");
	expect_submit_error(fx, doc, LB_EINVAL, "frames",
			    "frames: must be at most 10 on this server");
	snprintf(doc, sizeof doc,
		 "{\"exemplar\": \"%s\", \"normals\": \"%s\", \"frames\": 2,"
		 " \"params\": {\"k\": 65}}", fx->ex, fx->nm);
	expect_submit_error(fx, doc, LB_EINVAL, "params.k",
			    "params.k: must be at most 64 on this server");
	snprintf(doc, sizeof doc,
		 "{\"exemplar\": \"%s\", \"normals\": \"%s\", \"frames\": 2,"
		 " \"params\": {\"k\": 12}}", missing, fx->nm);
	snprintf(msg, sizeof msg, "exemplar: no asset %s", missing);
	expect_submit_error(fx, doc, LB_EINVAL, "exemplar", msg);
	snprintf(doc, sizeof doc,
		 "{\"exemplar\": \"%s\", \"normals\": [\"%s\", \"%s\", \"%s\", \"%s\"],"
		 " \"frames\": 4, \"params\": {\"k\": 12}}", fx->ex, fx->seq[0],
		 fx->seq[1], fx->seq[2], missing);
	snprintf(msg, sizeof msg, "normals[3]: no asset %s", missing);
	expect_submit_error(fx, doc, LB_EINVAL, "normals[3]", msg);
	snprintf(doc, sizeof doc,
		 "{\"exemplar\": \"%s\", \"normals\": \"../../etc/passwd\","
		 " \"frames\": 2, \"params\": {\"k\": 12}}", fx->ex);
	expect_submit_error(fx, doc, LB_EINVAL, "normals", "normals: not an asset id");
	/* nothing of the refused jobs reached the store */
	assert_int_equal(lbd_store_list_jobs(fx->store, &jobs, &n, &err), 0);
	assert_int_equal(n, 0);
	free(jobs);

	/* one unfinished job fills this queue */
	rotation_doc(fx, doc, sizeof doc, 10, "");
	submit_doc(fx, doc, id);
	expect_submit_error(fx, doc, LB_ELIMIT, NULL, "the queue is full");
	json_decref(wait_finished(fx, id));
	submit_doc(fx, doc, id);	/* room again */
	json_decref(wait_finished(fx, id));
}

static void
test_failure(void **state)
{
	fixture *fx = *state;
	char doc[1024], id[LBD_JOB_ID_LEN + 1], bad[LBD_ASSET_ID_LEN + 1];
	const char *errtext;
	lb_error err;
	json_t *st;
	int created;

	open_sched(fx);
	/* an asset that is no PNG fails the job when it is prepared */
	assert_int_equal(lbd_store_put_asset(fx->store, "not a png", 9, bad,
					     &created, &err), 0);
	snprintf(doc, sizeof doc,
		 "{\"exemplar\": \"%s\", \"normals\": \"%s\", \"frames\": 3}", bad,
		 fx->nm);
	submit_doc(fx, doc, id);
	st = wait_finished(fx, id);
	expect_status(st, "failed");
	errtext = json_string_value(json_object_get(st, "error"));
	assert_non_null(errtext);
	assert_int_equal(strncmp(errtext, "exemplar: ", 10), 0);
	assert_int_equal(json_array_size(json_object_get(st, "frames")), 0);
	json_decref(st);
}

static char *
read_status_file(fixture *fx, const char *id)
{
	lb_error err;

	return lbd_store_job_read(fx->store, id, "status.json", &err);
}

static void
test_recovery(void **state)
{
	fixture *fx = *state;
	char doc[1024], id[LBD_JOB_ID_LEN + 1], path[PATH_MAX];
	char *text;
	json_t *st, *st2;
	double t0 = now_s();
	int before, total = 24;

	open_sched(fx);
	rotation_doc(fx, doc, sizeof doc, total,
		     ", \"layers\": [\"final\", \"detail\"]");
	submit_doc(fx, doc, id);
	/* frames 0 and 1 both: the workers render frames side by side, and
	 * frame 1 can be on disk while frame 0, still in flight, is stopped
	 * below (an ASan run of CI saw one frame on disk) */
	while (lbd_sched_frame_ready(fx->s, id, 0) != 1 ||
	       lbd_sched_frame_ready(fx->s, id, 1) != 1) {
		assert_true(now_s() - t0 < WAIT_S);
		sleep_ms(1);
	}
	st = lbd_api_job_json(fx->s, id);
	lbd_sched_free(fx->s, 30);
	fx->s = NULL;
	before = frames_on_disk(fx, id, total);
	assert_true(before >= 2);
	if (before == total)
		print_message("note: the job finished before the stop\n");
	/* an interrupted job stays "running" on disk */
	text = read_status_file(fx, id);
	assert_non_null(text);
	if (before < total)
		assert_non_null(strstr(text, "\"running\""));
	free(text);
	/* one frame lost (its last layer): it is rendered again */
	assert_int_equal(lbd_store_frame_path(fx->store, id, LB_LAYER_FINAL, 0,
					      path, sizeof path), 0);
	assert_int_equal(unlink(path), 0);

	open_sched(fx);
	st2 = wait_finished(fx, id);
	expect_status(st2, "succeeded");
	assert_true(json_equal(json_object_get(st, "created_at"),
			       json_object_get(st2, "created_at")));
	assert_true(json_equal(json_object_get(st, "spec"),
			       json_object_get(st2, "spec")));
	json_decref(st);
	assert_int_equal(json_array_size(json_object_get(st2, "frames")),
			 (size_t)total);
	expect_reference(fx, id, doc);

	/* a finished job survives a restart unchanged */
	lbd_sched_free(fx->s, 30);
	fx->s = NULL;
	open_sched(fx);
	st = lbd_api_job_json(fx->s, id);
	assert_non_null(st);
	if (!json_equal(st, st2)) {
		char *a = json_dumps(st, 0), *b = json_dumps(st2, 0);

		fail_msg("after a restart:\n%s\nbefore:\n%s", a, b);
	}
	json_decref(st);
	json_decref(st2);
	expect_reference(fx, id, doc);
}

static void
test_recovery_skips_broken(void **state)
{
	fixture *fx = *state;
	char id[LBD_JOB_ID_LEN + 1], doc[1024], good[LBD_JOB_ID_LEN + 1];
	lb_error err;
	json_t *list;

	/* a folder with a broken spec.json and one without status.json */
	assert_int_equal(lbd_store_new_job_id(id, &err), 0);
	assert_int_equal(lbd_store_job_create(fx->store, id, "{\"frames\": ", &err),
			 0);
	rotation_doc(fx, doc, sizeof doc, 2, "");
	assert_int_equal(lbd_store_new_job_id(good, &err), 0);
	assert_int_equal(lbd_store_job_create(fx->store, good, doc, &err), 0);
	open_sched(fx);
	assert_null(lbd_api_job_json(fx->s, id));
	json_decref(wait_finished(fx, good));
	list = lbd_api_jobs_json(fx->s, -1, 0);
	assert_int_equal(json_array_size(json_object_get(list, "jobs")), 1);
	json_decref(list);
}

static void
test_round_robin(void **state)
{
	fixture *fx = *state;
	char doc[1024], lid[LBD_JOB_ID_LEN + 1], sid[LBD_JOB_ID_LEN + 1];
	json_t *st;
	const char *lst;

	open_sched(fx);	/* one worker */
	rotation_doc(fx, doc, sizeof doc, 60, "");
	submit_doc(fx, doc, lid);
	rotation_doc(fx, doc, sizeof doc, 3, "");
	submit_doc(fx, doc, sid);
	st = wait_finished(fx, sid);
	expect_status(st, "succeeded");
	json_decref(st);
	lst = job_status(fx, lid, NULL);
	assert_non_null(lst);
	if (strcmp(lst, "running") != 0)
		fail_msg("the long job is %s when the short one finished", lst);
	st = wait_finished(fx, lid);
	expect_status(st, "succeeded");
	json_decref(st);
}

static void
test_expire(void **state)
{
	fixture *fx = *state;
	char doc[1024], id[LBD_JOB_ID_LEN + 1], loose[LBD_ASSET_ID_LEN + 1];
	lb_error err;
	int created;

	fx->cfg.job_ttl_s = 1;
	fx->cfg.asset_ttl_s = 1;
	open_sched(fx);
	rotation_doc(fx, doc, sizeof doc, 2, "");
	submit_doc(fx, doc, id);
	json_decref(wait_finished(fx, id));
	assert_int_equal(lbd_sched_expire(fx->s), 0);	/* too young */
	assert_int_equal(lbd_store_put_asset(fx->store, "loose", 5, loose,
					     &created, &err), 0);
	sleep_ms(2100);
	assert_int_equal(lbd_sched_expire(fx->s), 1);
	assert_null(lbd_api_job_json(fx->s, id));
	assert_false(lbd_store_asset_exists(fx->store, loose));
	assert_false(lbd_store_asset_exists(fx->store, fx->ex));
}

/* An asset no job uses outlives its jobs' expiry until asset_ttl has
 * passed (here an hour: it stays). */
static void
test_asset_ttl(void **state)
{
	fixture *fx = *state;
	char loose[LBD_ASSET_ID_LEN + 1];
	lb_error err;
	int created;

	fx->cfg.job_ttl_s = 1;
	fx->cfg.asset_ttl_s = 3600;
	open_sched(fx);
	assert_int_equal(lbd_store_put_asset(fx->store, "loose", 5, loose,
					     &created, &err), 0);
	sleep_ms(1100);
	(void)lbd_sched_expire(fx->s);
	assert_true(lbd_store_asset_exists(fx->store, loose));
}

/* lbd_job_cost's terms (issue 23.5): every frame's megapixels, the
 * edits, the encode, wp near 0 and the exemplar, each where it belongs;
 * a default job keeps the cost it always had. */
static void
test_cost_terms(void **state)
{
	lb_spec sp;
	lbd_cost c, d;
	const double mp = 1024.0 * 1024.0 / 1e6;	/* 1.048576 */

	(void)state;
	lb_spec_init(&sp);
	sp.n_normals = 1;
	sp.frames = 500;
	sp.layers = LB_LAYER_BIT(LB_LAYER_FINAL) | LB_LAYER_BIT(LB_LAYER_BASE) |
		    LB_LAYER_BIT(LB_LAYER_DETAIL);
	/* the budget's documented example: 1024^2, 500 frames, k = 200,
	 * three layers: 2621, all of it the maps term */
	lbd_job_cost(&sp, 500 * mp, 1024, 0, 0, &c);
	assert_true(fabs(c.total - 2621.44) < 0.01);
	assert_true(fabs(c.maps - 2621.44) < 0.01);
	assert_true(c.clustering == 0.0 && c.edits == 0.0 && c.output == 0.0 &&
		    c.exemplar == 0.0);
	assert_string_equal(c.biggest, "maps");
	/* the exemplar at sigma 0.03 adds little: 1024^2 x radius 93 */
	lbd_job_cost(&sp, 500 * mp, 1024, 1024, 1024, &c);
	assert_true(fabs(c.exemplar - mp * 0.03 * 94) < 1e-9);
	/* sigma 0.1 on 4096^2, the widest exact blur: radius 1229,
	 * about 620 */
	sp.sigma = 0.1;
	lbd_job_cost(&sp, mp, 1024, 4096, 4096, &c);
	assert_true(c.exemplar > 600 && c.exemplar < 640);
	assert_string_equal(c.biggest, "exemplar");
	/* above it the blur is on cells, priced as radius 10 whatever
	 * sigma is: sigma 1 on 4096^2 is about 5.5 */
	sp.sigma = 1.0;
	lbd_job_cost(&sp, mp, 1024, 4096, 4096, &c);
	assert_true(fabs(c.exemplar - 16 * mp * 0.03 * 11) < 1e-6);
	sp.sigma = 0.03;

	/* posterize: x levels; once for a one-map job without local
	 * edits, every frame of a sequence */
	sp.layers = LB_LAYER_BIT(LB_LAYER_FINAL);
	sp.frames = 20;
	sp.posterize = 256;
	lbd_job_cost(&sp, 20 * mp, 1024, 0, 0, &c);
	assert_true(fabs(c.edits - mp * 256 * 2.0) < 1e-6);
	sp.n_normals = 20;
	lbd_job_cost(&sp, 20 * mp, 1024, 0, 0, &d);
	assert_true(fabs(d.edits - 20 * c.edits) < 1e-6);
	assert_string_equal(d.biggest, "edits");
	sp.posterize = 0;

	/* smooth: the blur's radius, 3 x smooth x the map's width */
	sp.smooth = 0.1;
	lbd_job_cost(&sp, 20 * mp, 1024, 0, 0, &c);
	assert_true(fabs(c.edits - 20 * mp * 0.03 * 4.0 / 3.0 * 309) < 1e-6);
	lbd_job_cost(&sp, 20 * mp, 2048, 0, 0, &d);
	assert_true(d.edits > 1.9 * c.edits);
	sp.smooth = 0.0;

	/* the encode: nothing at 8 bits, level 1; level 9 and 16 bits
	 * per layer written */
	lbd_job_cost(&sp, 20 * mp, 1024, 0, 0, &c);
	assert_true(c.output == 0.0);
	sp.compression = 9;
	lbd_job_cost(&sp, 20 * mp, 1024, 0, 0, &c);
	assert_true(fabs(c.output - 20 * mp * 30) < 1e-6);
	sp.bit_depth = 16;
	lbd_job_cost(&sp, 20 * mp, 1024, 0, 0, &d);
	assert_true(fabs(d.output - 20 * mp * 63) < 1e-6);
	assert_string_equal(d.biggest, "output");
	sp.layers |= LB_LAYER_BIT(LB_LAYER_GUIDANCE);
	lbd_job_cost(&sp, 20 * mp, 1024, 0, 0, &c);
	assert_true(fabs(c.output - 2 * d.output) < 1e-6);
	sp.layers = LB_LAYER_BIT(LB_LAYER_FINAL);
	sp.compression = 1;
	sp.bit_depth = 8;

	/* wp: nothing from 2 up (the default 4); near 0, x k, once for a
	 * one-map job; at 0 exactly the lesser of that and (the
	 * normal-space grid) 10 + k / 200; multilayer only */
	sp.n_normals = 1;
	sp.frames = 1;
	sp.k = 4096;
	lbd_job_cost(&sp, mp, 1024, 0, 0, &c);
	assert_true(c.clustering == 0.0);
	assert_true(fabs(c.total - mp * (1 + 40.96)) < 1e-6);
	sp.wp = 0.01;
	lbd_job_cost(&sp, mp, 1024, 0, 0, &c);
	assert_true(fabs(c.clustering - mp * 4096 * 0.05 / (1 + 0.04 * 0.04)) < 1e-6);
	assert_string_equal(c.biggest, "clustering");
	sp.wp = 0.25;
	lbd_job_cost(&sp, mp, 1024, 0, 0, &d);
	assert_true(fabs(d.clustering - mp * 4096 * 0.05 / 2) < 1e-6);
	sp.wp = 0.0;
	lbd_job_cost(&sp, mp, 1024, 0, 0, &d);
	assert_true(fabs(d.clustering - mp * (10 + 4096 * 0.005)) < 1e-6);
	assert_string_equal(d.biggest, "maps");
	sp.k = 200;
	lbd_job_cost(&sp, mp, 1024, 0, 0, &d);
	assert_true(fabs(d.clustering - mp * 200 * 0.05) < 1e-6);
	sp.k = 1000;
	lbd_job_cost(&sp, mp, 1024, 0, 0, &d);
	assert_true(fabs(d.clustering - mp * (10 + 1000 * 0.005)) < 1e-6);
	sp.k = 4096;
	sp.mode = LB_MODE_LITSPHERE;
	sp.wp = 0.0;
	lbd_job_cost(&sp, mp, 1024, 0, 0, &c);
	assert_true(c.clustering == 0.0 && fabs(c.total - mp) < 1e-9);
	/* styleblit's search */
	sp.mode = LB_MODE_STYLEBLIT;
	lbd_job_cost(&sp, mp, 1024, 0, 0, &c);
	assert_true(fabs(c.maps - 7 * mp) < 1e-9);
	/* the total is the sum of the terms */
	sp.mode = LB_MODE_MULTILAYER;
	sp.posterize = 8;
	sp.smooth = 0.01;
	sp.compression = 6;
	lbd_job_cost(&sp, mp, 1024, 512, 512, &c);
	assert_true(fabs(c.total - (c.maps + c.clustering + c.edits +
				    c.output + c.exemplar)) < 1e-9);
	assert_true(c.exemplar_normals == 0.0);
	sp.n_normals = 0;	/* no maps were given */
	lb_spec_free(&sp);
}

/* The exemplar's normal map (issue 25): decoded once a job, the
 * exemplar's size, 5 a megapixel; nothing without one or without the
 * exemplar's size; the biggest term for a small job on a large
 * exemplar. */
static void
test_cost_exemplar_normals(void **state)
{
	lb_spec sp;
	lbd_cost c, d;
	const double mp = 1024.0 * 1024.0 / 1e6;

	(void)state;
	lb_spec_init(&sp);
	sp.n_normals = 1;
	sp.frames = 10;
	lbd_job_cost(&sp, 10 * mp, 1024, 1024, 1024, &d);
	sp.exemplar_normals = strdup("sha256:x");
	assert_non_null(sp.exemplar_normals);
	lbd_job_cost(&sp, 10 * mp, 1024, 1024, 1024, &c);
	assert_true(fabs(c.exemplar_normals - 5.0 * mp) < 1e-9);
	assert_true(fabs(c.total - d.total - 5.0 * mp) < 1e-9);
	assert_true(fabs(c.total - (c.maps + c.clustering + c.edits +
				    c.output + c.exemplar +
				    c.exemplar_normals)) < 1e-9);
	/* the exemplar's size unknown: not counted */
	lbd_job_cost(&sp, 10 * mp, 1024, 0, 0, &c);
	assert_true(c.exemplar_normals == 0.0);
	/* a 16x16 map, one frame, on a 4096^2 exemplar at sigma 1 (its
	 * blur on cells, about 5.5): about 84 */
	sp.frames = 1;
	sp.sigma = 1.0;
	lbd_job_cost(&sp, 256 / 1e6, 16, 4096, 4096, &c);
	assert_true(fabs(c.exemplar_normals - 16 * mp * 5.0) < 1e-9);
	assert_string_equal(c.biggest, "exemplar_normals");
	sp.n_normals = 0;	/* no maps were given */
	lb_spec_free(&sp);
}

/* The submission counts every map: a 16x16 map 0 does not make a
 * sequence of larger maps cheap; posterize over a sequence counts every
 * frame; the message names the cost, the biggest term and the budget. */
static void
test_cost_every_map(void **state)
{
	fixture *fx = *state;
	char doc[1024], id[LBD_JOB_ID_LEN + 1], small[LBD_ASSET_ID_LEN + 1];
	char large[LBD_ASSET_ID_LEN + 1];
	lb_spec spec;
	lb_error err;

	fx->cfg.max_job_cost = 1;
	open_sched(fx);
	put_image(fx, lb_sample_normals(16, 16, 0.0, &err), 16, small);
	put_image(fx, lb_sample_normals(256, 256, 0.0, &err), 16, large);
	/* 16^2 then two 256^2 at k = 4096: 0.13 megapixel-frames x 41.96,
	 * 5.5; from map 0 alone it was 0.03 */
	snprintf(doc, sizeof doc,
		 "{\"exemplar\": \"%s\", \"normals\": [\"%s\", \"%s\", \"%s\"],"
		 " \"frames\": 3, \"params\": {\"k\": 4096}}", fx->ex, small,
		 large, large);
	make_spec(&spec, doc);
	lb_error_clear(&err);
	assert_int_equal(lbd_sched_submit(fx->s, "c", &spec, id, &err), -1);
	lb_spec_free(&spec);
	assert_int_equal(err.code, LB_EINVAL);
	assert_non_null(strstr(err.msg, "the job costs 6 (0 megapixel-frames; maps 6,"));
	assert_non_null(strstr(err.msg, "max_job_cost of 1"));
	assert_non_null(strstr(err.msg, "most of it is the maps term"));
	/* three 64^2 maps at k = 4096: 0.52, taken */
	snprintf(doc, sizeof doc,
		 "{\"exemplar\": \"%s\", \"normals\": [\"%s\", \"%s\", \"%s\"],"
		 " \"frames\": 3, \"params\": {\"k\": 4096}%s}", fx->ex,
		 fx->seq[0], fx->seq[1], fx->seq[2], "");
	submit_doc(fx, doc, id);
	/* with posterize 64: 3 x 0.004 x 128 more, 2.1 */
	snprintf(doc, sizeof doc,
		 "{\"exemplar\": \"%s\", \"normals\": [\"%s\", \"%s\", \"%s\"],"
		 " \"frames\": 3, \"params\": {\"k\": 4096},"
		 " \"edits\": {\"posterize\": 64}}", fx->ex, fx->seq[0],
		 fx->seq[1], fx->seq[2]);
	make_spec(&spec, doc);
	assert_int_equal(lbd_sched_submit(fx->s, "c", &spec, id, &err), -1);
	lb_spec_free(&spec);
	assert_non_null(strstr(err.msg, "the job costs 2 ("));
	assert_non_null(strstr(err.msg, "most of it is the edits term"));
}

int
main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test_setup_teardown(test_render_matches_direct, setup2,
						teardown),
		cmocka_unit_test_setup_teardown(test_sequence, setup2, teardown),
		cmocka_unit_test_setup_teardown(test_list_and_delete, setup2,
						teardown),
		cmocka_unit_test_setup_teardown(test_cancel, setup2, teardown),
		cmocka_unit_test_setup_teardown(test_limits, setup2, teardown),
		cmocka_unit_test_setup_teardown(test_failure, setup2, teardown),
		cmocka_unit_test_setup_teardown(test_recovery, setup2, teardown),
		cmocka_unit_test_setup_teardown(test_recovery_skips_broken, setup2,
						teardown),
		cmocka_unit_test_setup_teardown(test_round_robin, setup1,
						teardown),
		cmocka_unit_test_setup_teardown(test_expire, setup2, teardown),
		cmocka_unit_test_setup_teardown(test_asset_ttl, setup2, teardown),
		cmocka_unit_test(test_cost_terms),
		cmocka_unit_test(test_cost_exemplar_normals),
		cmocka_unit_test_setup_teardown(test_cost_every_map, setup2,
						teardown),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
