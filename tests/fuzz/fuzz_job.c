/* fuzz_job: bytes as a job document, read the two ways litblit reads one:
 * the CLI's (lb_job_parse, inputs optional, paths made relative to the job
 * file's folder by the CLI's own resolver) and the daemon's (json_loadb as
 * POST /api/v1/jobs does, then lb_job_from_json with every input required
 * and checked as an asset id of a real store). A refused document must say
 * why; an accepted one must survive lb_job_to_json and a second parse
 * unchanged (what `litblit render --dump-job` and the daemon's "spec"
 * field promise). The same bytes are also a job's error, as a decoder
 * writes one (lb_error_set of a message naming a file's layers) and as a
 * raw string no one cleaned, through the daemon's status.json builder and
 * its job document: both must be built, be JSON that jansson reads back,
 * and hold the error as lb_utf8_clean made it (issue 23: a job whose error
 * was cut inside a character vanished). */
#include <config.h>

#include "fuzz.h"
#include "fuzz_util.h"

#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli/inputs.h"
#include "core/utf8.h"
#include "io/job.h"
#include "server/api/api.h"
#include "server/sched/sched_job.h"
#include "server/sched/sched_status.h"
#include "server/store/store.h"

/* The two assets the daemon mode knows. Their content is not a PNG (the
 * store only hashes), so their ids are fixed: the seeds use them. */
static const char exemplar_bytes[] = "fuzz_job exemplar\n";
static const char normal_bytes[] = "fuzz_job normal map\n";
#define CLI_DIR "jobs/shots"

static lbd_store *store;
static int verbose;	/* LB_FUZZ_VERBOSE: a line per mode per input */

/* The daemon's rule (api_jobs.c's resolver): an asset id of the store. */
static int
resolve_asset(void *ctx, const char *field, const char *ref, char **out,
	      lb_error *err)
{
	char path[PATH_MAX];
	lb_error perr;

	(void)ctx;
	lb_error_clear(&perr);
	if (lbd_store_asset_path(store, ref, path, sizeof path, &perr) != 0)
		return lb_error_set(err, LB_EINVAL, field,
				    "%s: \"%.80s\" is not an asset id", field,
				    ref);
	if (!lbd_store_asset_exists(store, ref))
		return lb_error_set(err, LB_EINVAL, field, "%s: no asset %s",
				    field, ref);
	*out = strdup(ref);
	if (*out == NULL)
		return lb_error_nomem(err, "an asset id");
	return 0;
}

int
LLVMFuzzerInitialize(int *argc, char ***argv)
{
	char dir[PATH_MAX], id[LBD_ASSET_ID_LEN + 1];
	lb_error err;
	int created;

	(void)argc;
	(void)argv;
	verbose = getenv("LB_FUZZ_VERBOSE") != NULL;
	fz_tempdir("fuzz_job", dir, sizeof dir);
	lb_error_clear(&err);
	store = lbd_store_open(dir, &err);
	if (store == NULL)
		fz_fail("lbd_store_open %s: %s", dir, err.msg);
	if (lbd_store_put_asset(store, exemplar_bytes, sizeof exemplar_bytes - 1,
				id, &created, &err) != 0 ||
	    lbd_store_put_asset(store, normal_bytes, sizeof normal_bytes - 1, id,
				&created, &err) != 0)
		fz_fail("lbd_store_put_asset: %s", err.msg);
	return 0;
}

static char *
dump(const lb_spec *spec)
{
	json_t *doc = lb_job_to_json(spec);
	char *text;

	if (doc == NULL)
		fz_fail("lb_job_to_json returned NULL");
	text = json_dumps(doc, JSON_SORT_KEYS | JSON_COMPACT);
	json_decref(doc);
	if (text == NULL)
		fz_fail("json_dumps of the job failed");
	return text;
}

static void
check_refusal(const char *mode, const lb_error *err)
{
	if (verbose)
		fprintf(stderr, "fuzz_job: %s: refused: %s\n", mode, err->msg);
	if (err->code == LB_OK || err->msg[0] == '\0')
		fz_fail("%s: document refused without a message", mode);
	if (err->code == LB_EINTERNAL)
		fz_fail("%s: internal error: %s", mode, err->msg);
}

/* Dump the accepted spec, parse the dump, dump again: same text. */
static void
round_trip(const char *mode, lb_spec *spec, int require_inputs,
	   lb_job_resolve_fn resolve)
{
	char *one = dump(spec), *two;
	lb_spec again;
	lb_error err;

	if (verbose)
		fprintf(stderr, "fuzz_job: %s: accepted\n", mode);
	lb_error_clear(&err);
	if (lb_job_parse(one, strlen(one), &again, require_inputs, resolve, NULL,
			 &err) != 0)
		fz_fail("%s: the dump of an accepted job is refused: %s\n%s",
			mode, err.msg, one);
	two = dump(&again);
	if (strcmp(one, two) != 0)
		fz_fail("%s: dump, parse, dump differs:\n%s\n%s", mode, one, two);
	lb_spec_free(&again);
	free(one);
	free(two);
}

/* The "error" of a status or job document text, which must be JSON. */
static char *
error_of(const char *what, const char *text)
{
	json_error_t jerr;
	json_t *doc = text != NULL ? json_loads(text, 0, &jerr) : NULL;
	const char *e;
	char *copy;

	if (text == NULL)
		fz_fail("%s: not built", what);
	if (doc == NULL)
		fz_fail("%s: jansson cannot read it back: %s\n%s", what, jerr.text,
			text);
	e = json_string_value(json_object_get(doc, "error"));
	if (e == NULL)
		fz_fail("%s: no error in\n%s", what, text);
	copy = strdup(e);
	json_decref(doc);
	return copy;
}

/* The bytes (up to a NUL) as a failed job's error and warnings. */
static void
job_error(const uint8_t *data, size_t size)
{
	char id[LBD_JOB_ID_LEN + 1], *raw, *want, *text, *got;
	lbd_job_view v;
	lb_error err;
	lb_spec spec;
	json_t *doc;
	job *j;

	if (size > 4 * LB_ERROR_MSG_MAX)
		size = 4 * LB_ERROR_MSG_MAX;
	if ((raw = malloc(size + 1)) == NULL)
		fz_fail("out of memory");
	memcpy(raw, data, size);
	raw[size] = '\0';

	/* as a decoder writes it: valid, cut between characters */
	lb_error_clear(&err);
	lb_error_set(&err, LB_EFORMAT, raw, "no layer (layers: %s)", raw);
	if (!lb_utf8_valid(err.msg, strlen(err.msg)) ||
	    !lb_utf8_valid(err.field, strlen(err.field)))
		fz_fail("lb_error_set left invalid UTF-8: %s", err.msg);
	lb_error_prefix(&err, "%s: ", raw);
	if (!lb_utf8_valid(err.msg, strlen(err.msg)))
		fz_fail("lb_error_prefix left invalid UTF-8: %s", err.msg);

	/* as raw bytes in a failed job's record */
	memset(id, 'a', LBD_JOB_ID_LEN);
	id[LBD_JOB_ID_LEN] = '\0';
	lb_spec_init(&spec);
	if ((j = lbd_job_new(id, &spec)) == NULL)
		fz_fail("lbd_job_new: out of memory");
	j->status = LBD_FAILED;
	j->created = j->finished = 1.5e9;
	j->error = strdup(raw);
	j->warnings = strdup(raw);
	want = lb_utf8_dup(raw);
	if (j->error == NULL || j->warnings == NULL || want == NULL)
		fz_fail("out of memory");
	text = lbd_job_status_text_locked(NULL, j);
	got = error_of("status.json", text);
	if (strcmp(got, want) != 0)
		fz_fail("status.json: error %s, not %s", got, want);
	free(text);
	free(got);

	/* the job document of GET /api/v1/jobs/{id}, from a raw view */
	memset(&v, 0, sizeof v);
	memcpy(v.id, id, sizeof v.id);
	v.name = raw;
	v.status = LBD_FAILED;
	v.error = raw;
	v.warnings = raw;
	doc = lbd_api_job_doc(&v);
	text = doc != NULL ? json_dumps(doc, JSON_COMPACT) : NULL;
	json_decref(doc);
	got = error_of("the job document", text);
	if (strcmp(got, want) != 0)
		fz_fail("the job document: error %s, not %s", got, want);
	free(text);
	free(got);
	free(want);
	lbd_job_destroy(j);
	free(raw);
}

int
LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	const char *text = (const char *)data;
	json_error_t jerr;
	json_t *doc;
	lb_spec spec;
	lb_error err;

	if (store == NULL)
		LLVMFuzzerInitialize(NULL, NULL);
	job_error(data, size);

	/* the CLI: litblit render JOB.json, references relative to it */
	lb_error_clear(&err);
	if (lb_job_parse(text, size, &spec, 0, lb_cli_resolve_path,
			 (void *)CLI_DIR, &err) == 0) {
		/* the dump holds the resolved paths: read them as they are */
		round_trip("cli", &spec, 0, NULL);
		lb_spec_free(&spec);
	} else {
		check_refusal("cli", &err);
	}

	/* the daemon: POST /api/v1/jobs with asset ids */
	if (size > LB_JOB_MAX_BYTES)
		return 0;
	doc = json_loadb(text, size, JSON_REJECT_DUPLICATES, &jerr);
	if (doc == NULL)
		return 0;
	lb_error_clear(&err);
	if (lb_job_from_json(doc, &spec, 1, resolve_asset, NULL, &err) == 0) {
		if (spec.exemplar == NULL || spec.n_normals < 1)
			fz_fail("daemon: a job without its inputs was accepted");
		round_trip("daemon", &spec, 1, resolve_asset);
		lb_spec_free(&spec);
	} else {
		check_refusal("daemon", &err);
	}
	json_decref(doc);
	return 0;
}
