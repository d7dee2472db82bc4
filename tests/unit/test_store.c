/* The state dir: content-addressed assets and their owners, strict ids,
 * job folders, the job list and the garbage collection of unreferenced
 * assets. */
#include "testutil.h"

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <time.h>
#include <unistd.h>

#include "io/file.h"
#include "server/store/store.h"

typedef struct fixture {
	char dir[64];
	lbd_store *s;
} fixture;

static int
setup(void **state)
{
	fixture *fx = calloc(1, sizeof *fx);
	char nested[128];
	lb_error err;

	assert_non_null(fx);
	snprintf(fx->dir, sizeof fx->dir, "/tmp/test_store.XXXXXX");
	assert_non_null(mkdtemp(fx->dir));
	/* a nested, missing state dir is created */
	snprintf(nested, sizeof nested, "%s/a/b/state", fx->dir);
	fx->s = lbd_store_open(nested, &err);
	if (fx->s == NULL)
		fail_msg("lbd_store_open: %s", err.msg);
	*state = fx;
	return 0;
}

static int
teardown(void **state)
{
	fixture *fx = *state;

	lbd_store_free(fx->s);
	tu_rm_rf(fx->dir);
	free(fx);
	return 0;
}

static int
path_exists(const char *p)
{
	struct stat st;

	return stat(p, &st) == 0;
}

static void
test_open(void **state)
{
	fixture *fx = *state;
	char p[PATH_MAX];
	lb_error err;

	assert_true(lbd_store_writable(fx->s));
	snprintf(p, sizeof p, "%s/assets", lbd_store_dir(fx->s));
	assert_true(path_exists(p));
	snprintf(p, sizeof p, "%s/jobs", lbd_store_dir(fx->s));
	assert_true(path_exists(p));
	assert_null(lbd_store_open("", &err));
	assert_int_equal(err.code, LB_EINVAL);
	lbd_store_free(NULL);
}

static void
test_asset_put(void **state)
{
	fixture *fx = *state;
	char id[LBD_ASSET_ID_LEN + 1], id2[LBD_ASSET_ID_LEN + 1];
	char path[PATH_MAX];
	unsigned char *back = NULL;
	size_t len = 0;
	lb_error err;
	int created = -1;

	/* the FIPS 180-2 test vector: the id is the real SHA-256 */
	assert_int_equal(lbd_store_put_asset(fx->s, "abc", 3, id, &created,
					     &err), 0);
	assert_int_equal(created, 1);
	assert_string_equal(id, "sha256:ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
	assert_int_equal(strlen(id), LBD_ASSET_ID_LEN);
	assert_int_equal(lbd_store_put_asset(fx->s, "abc", 3, id2, &created,
					     &err), 0);
	assert_int_equal(created, 0);
	assert_string_equal(id, id2);
	assert_true(lbd_store_asset_exists(fx->s, id));

	assert_int_equal(lbd_store_asset_path(fx->s, id, path, sizeof path,
					      &err), 0);
	assert_non_null(strstr(path, "/assets/ba7816bf"));
	assert_int_equal(lb_file_read(path, 1024, &back, &len, &err), 0);
	assert_int_equal(len, 3);
	assert_memory_equal(back, "abc", 3);
	free(back);

	/* a different content gets a different id */
	assert_int_equal(lbd_store_put_asset(fx->s, "abd", 3, id2, &created,
					     &err), 0);
	assert_int_equal(created, 1);
	assert_string_not_equal(id, id2);
	/* path too small for the buffer */
	assert_int_equal(lbd_store_asset_path(fx->s, id, path, 8, &err), -1);
}

/* Owners of an asset: recorded once each, read back, a line a crash cut
 * short never counts, and they go with the asset. */
static void
test_asset_owners(void **state)
{
	fixture *fx = *state;
	char id[LBD_ASSET_ID_LEN + 1], path[PATH_MAX], *text = NULL;
	size_t len = 0;
	lb_error err;
	int created, fd;

	assert_int_equal(lbd_store_put_asset(fx->s, "loose", 5, id, &created,
					     &err), 0);
	assert_false(lbd_store_asset_owned(fx->s, id, "token:aaaaaaaaaaaa"));
	assert_int_equal(lbd_store_asset_own(fx->s, id, "token:aaaaaaaaaaaa",
					     &err), 0);
	assert_int_equal(lbd_store_asset_own(fx->s, id, "token:aaaaaaaaaaaa",
					     &err), 0);
	assert_int_equal(lbd_store_asset_own(fx->s, id, "token:bbbbbbbbbbbb",
					     &err), 0);
	assert_true(lbd_store_asset_owned(fx->s, id, "token:aaaaaaaaaaaa"));
	assert_true(lbd_store_asset_owned(fx->s, id, "token:bbbbbbbbbbbb"));
	/* whole lines only: no prefix, no other name */
	assert_false(lbd_store_asset_owned(fx->s, id, "token:aaaaaa"));
	assert_false(lbd_store_asset_owned(fx->s, id, "token:cccccccccccc"));
	assert_false(lbd_store_asset_owned(fx->s, id, ""));
	assert_int_equal(lbd_store_asset_own(fx->s, id, "two\nlines", &err), -1);
	assert_int_equal(lbd_store_asset_own(fx->s, "sha256:../x", "token:a",
					     &err), -1);
	/* each owner once, one a line */
	snprintf(path, sizeof path, "%s/owners/%s", lbd_store_dir(fx->s),
		 id + 7);
	assert_int_equal(lb_file_read(path, 4096, (unsigned char **)&text, &len,
				      &err), 0);
	assert_int_equal(len, 38);
	assert_memory_equal(text, "token:aaaaaaaaaaaa\ntoken:bbbbbbbbbbbb\n", 38);
	free(text);
	/* a last line without its newline (a cut write) does not count */
	fd = open(path, O_WRONLY | O_APPEND);
	assert_true(fd >= 0);
	assert_int_equal(write(fd, "token:dddddddddddd", 18), 18);
	close(fd);
	assert_false(lbd_store_asset_owned(fx->s, id, "token:dddddddddddd"));
	/* collected with its asset */
	assert_int_equal(lbd_store_gc_assets(fx->s, 0), 1);
	assert_false(path_exists(path));
	assert_false(lbd_store_asset_owned(fx->s, id, "token:aaaaaaaaaaaa"));
}

static void
test_asset_bad_ids(void **state)
{
	fixture *fx = *state;
	static const char *const bad[] = {
		"",
		"sha256:",
		"ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad",
		"sha256:BA7816BF8F01CFEA414140DE5DAE2223B00361A396177A9CB410FF61F20015AD",
		"sha256:ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015a",
		"sha256:ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad0",
		"sha256:../../../../../../../../../../../../../../../../../etc/passwd",
		"sha256:ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f200/5ad",
		"sha512:ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad",
		"sha256:ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ag",
	};
	char path[PATH_MAX];
	lb_error err;

	for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
		lb_error_clear(&err);
		assert_int_equal(lbd_store_asset_path(fx->s, bad[i], path,
						      sizeof path, &err), -1);
		assert_int_equal(err.code, LB_EINVAL);
		assert_false(lbd_store_asset_exists(fx->s, bad[i]));
	}
	assert_int_equal(lbd_store_asset_path(fx->s, NULL, path, sizeof path,
					      &err), -1);
	/* a well-formed id that was never stored */
	assert_false(lbd_store_asset_exists(fx->s, "sha256:0000000000000000000000000000000000000000000000000000000000000000"));
}

static void
test_job_ids(void **state)
{
	char a[LBD_JOB_ID_LEN + 1], b[LBD_JOB_ID_LEN + 1];
	lb_error err;

	(void)state;
	assert_int_equal(lbd_store_new_job_id(a, &err), 0);
	assert_int_equal(lbd_store_new_job_id(b, &err), 0);
	assert_int_equal(strlen(a), LBD_JOB_ID_LEN);
	assert_true(lbd_store_job_id_valid(a));
	assert_true(lbd_store_job_id_valid(b));
	assert_string_not_equal(a, b);
	for (int i = 0; i < LBD_JOB_ID_LEN; i++)
		assert_non_null(strchr("0123456789abcdef", a[i]));

	assert_false(lbd_store_job_id_valid(NULL));
	assert_false(lbd_store_job_id_valid(""));
	assert_false(lbd_store_job_id_valid("0123456789abcdef0123456789abcde"));
	assert_false(lbd_store_job_id_valid("0123456789abcdef0123456789abcdef0"));
	assert_false(lbd_store_job_id_valid("0123456789ABCDEF0123456789abcdef"));
	assert_false(lbd_store_job_id_valid("../../../../../../../../../../etc"));
	assert_false(lbd_store_job_id_valid("0123456789abcdef0123456789abcd/."));
	assert_true(lbd_store_job_id_valid("0123456789abcdef0123456789abcdef"));
}

static void
test_job_files(void **state)
{
	fixture *fx = *state;
	char id[LBD_JOB_ID_LEN + 1], path[PATH_MAX], dir[PATH_MAX];
	lb_error err;
	char *text;

	assert_int_equal(lbd_store_new_job_id(id, &err), 0);
	assert_int_equal(lbd_store_job_create(fx->s, id, "{\"frames\": 4}",
					      &err), 0);
	text = lbd_store_job_read(fx->s, id, "spec.json", &err);
	assert_non_null(text);
	assert_string_equal(text, "{\"frames\": 4}");
	free(text);

	lb_error_clear(&err);
	assert_null(lbd_store_job_read(fx->s, id, "status.json", &err));
	assert_int_equal(err.code, LB_EIO);
	assert_int_equal(lbd_store_job_write(fx->s, id, "status.json",
					     "{\"status\": \"queued\"}", &err), 0);
	assert_int_equal(lbd_store_job_write(fx->s, id, "status.json",
					     "{\"status\": \"running\"}", &err), 0);
	text = lbd_store_job_read(fx->s, id, "status.json", &err);
	assert_string_equal(text, "{\"status\": \"running\"}");
	free(text);

	/* names that are paths are refused */
	assert_int_equal(lbd_store_job_write(fx->s, id, "../x.json", "{}", &err),
			 -1);
	assert_int_equal(err.code, LB_EINVAL);
	assert_int_equal(lbd_store_job_write(fx->s, "../../../tmp", "x.json",
					     "{}", &err), -1);
	assert_null(lbd_store_job_read(fx->s, id, "/etc/passwd", &err));
	assert_int_equal(lbd_store_job_create(fx->s, "not-a-job", "{}", &err),
			 -1);

	/* frame paths: the CLI's names, four digits */
	assert_int_equal(lbd_store_frame_path(fx->s, id, LB_LAYER_FINAL, 7, path,
					      sizeof path), 0);
	snprintf(dir, sizeof dir, "%s/jobs/%s/frame_0007.png",
		 lbd_store_dir(fx->s), id);
	assert_string_equal(path, dir);
	assert_int_equal(lbd_store_frame_path(fx->s, id, LB_LAYER_CLUSTERS, 12,
					      path, sizeof path), 0);
	assert_non_null(strstr(path, "/clusters_0012.png"));
	assert_int_equal(lbd_store_frame_path(fx->s, id, LB_LAYER_FINAL, 7, path,
					      10), -1);
	assert_int_equal(lbd_store_frame_path(fx->s, id, LB_LAYER_FINAL, -1, path,
					      sizeof path), -1);
	assert_int_equal(lbd_store_frame_path(fx->s, "x", LB_LAYER_FINAL, 1, path,
					      sizeof path), -1);

	/* remove takes the folder and every file in it */
	assert_int_equal(lbd_store_frame_path(fx->s, id, LB_LAYER_FINAL, 0, path,
					      sizeof path), 0);
	{
		FILE *f = fopen(path, "w");

		assert_non_null(f);
		fputs("x", f);
		fclose(f);
	}
	snprintf(dir, sizeof dir, "%s/jobs/%s", lbd_store_dir(fx->s), id);
	assert_true(path_exists(dir));
	assert_int_equal(lbd_store_job_remove(fx->s, id, &err), 0);
	assert_false(path_exists(dir));
	assert_int_equal(lbd_store_job_remove(fx->s, id, &err), 0);
	assert_int_equal(lbd_store_job_remove(fx->s, "../assets", &err), -1);
}

static void
test_list(void **state)
{
	fixture *fx = *state;
	char ids[3][LBD_JOB_ID_LEN + 1], p[PATH_MAX];
	char **list = NULL;
	lb_error err;
	int n = -1;

	assert_int_equal(lbd_store_list_jobs(fx->s, &list, &n, &err), 0);
	assert_int_equal(n, 0);
	free(list);
	for (int i = 0; i < 3; i++) {
		assert_int_equal(lbd_store_new_job_id(ids[i], &err), 0);
		assert_int_equal(lbd_store_job_create(fx->s, ids[i], "{}", &err),
				 0);
	}
	/* what is no job folder is not listed */
	snprintf(p, sizeof p, "%s/jobs/not-a-job", lbd_store_dir(fx->s));
	assert_int_equal(mkdir(p, 0755), 0);
	snprintf(p, sizeof p, "%s/jobs/.trash-0123", lbd_store_dir(fx->s));
	assert_int_equal(mkdir(p, 0755), 0);
	snprintf(p, sizeof p, "%s/jobs/0123456789abcdef0123456789abcdef",
		 lbd_store_dir(fx->s));
	{
		FILE *f = fopen(p, "w");	/* a file, not a folder */

		assert_non_null(f);
		fclose(f);
	}
	assert_int_equal(lbd_store_list_jobs(fx->s, &list, &n, &err), 0);
	assert_int_equal(n, 3);
	for (int i = 0; i < n; i++) {
		int found = 0;

		for (int k = 0; k < 3; k++)
			found += strcmp(list[i], ids[k]) == 0;
		assert_int_equal(found, 1);
		if (i > 0)
			assert_true(strcmp(list[i - 1], list[i]) < 0);
	}
	for (int i = 0; i < n; i++)
		free(list[i]);
	free(list);
}

/* A kill -9 mid-write leaves ".frame_0003.png.Ab12Cd": the sweep removes
 * such files (when old enough) and nothing else. */
static void
test_sweep_temps(void **state)
{
	fixture *fx = *state;
	char id[LBD_JOB_ID_LEN + 1], frame[PATH_MAX], dir[PATH_MAX],
	     tmp[PATH_MAX + 32];
	lb_error err;
	char *slash;

	assert_int_equal(lbd_store_new_job_id(id, &err), 0);
	assert_int_equal(lbd_store_job_create(fx->s, id, "{}", &err), 0);
	assert_int_equal(lbd_store_frame_path(fx->s, id, LB_LAYER_FINAL, 3, frame,
					      sizeof frame), 0);
	assert_int_equal(lb_file_write_atomic(frame, "png", 3, &err), 0);
	snprintf(dir, sizeof dir, "%s", frame);
	slash = strrchr(dir, '/');
	assert_non_null(slash);
	*slash = '\0';
	snprintf(tmp, sizeof tmp, "%s/.frame_0003.png.Ab12Cd", dir);
	assert_int_equal(lb_file_write_atomic(tmp, "half", 4, &err), 0);

	/* younger than the minimum age: kept */
	assert_int_equal(lbd_store_sweep_job_temps(fx->s, 3600), 0);
	assert_true(path_exists(tmp));
	assert_int_equal(lbd_store_sweep_job_temps(fx->s, 0), 1);
	assert_false(path_exists(tmp));
	assert_true(path_exists(frame));
	{
		char *spec = lbd_store_job_read(fx->s, id, "spec.json", &err);

		assert_non_null(spec);
		assert_string_equal(spec, "{}");
		free(spec);
	}
	assert_int_equal(lbd_store_sweep_job_temps(fx->s, 0), 0);
}

static void
test_gc(void **state)
{
	fixture *fx = *state;
	char ex[LBD_ASSET_ID_LEN + 1], n0[LBD_ASSET_ID_LEN + 1],
	     n1[LBD_ASSET_ID_LEN + 1], loose[LBD_ASSET_ID_LEN + 1],
	     single[LBD_ASSET_ID_LEN + 1];
	char job[LBD_JOB_ID_LEN + 1], job2[LBD_JOB_ID_LEN + 1], spec[512];
	lb_error err;
	int created;

	assert_int_equal(lbd_store_put_asset(fx->s, "exemplar", 8, ex, &created,
					     &err), 0);
	assert_int_equal(lbd_store_put_asset(fx->s, "normal 0", 8, n0, &created,
					     &err), 0);
	assert_int_equal(lbd_store_put_asset(fx->s, "normal 1", 8, n1, &created,
					     &err), 0);
	assert_int_equal(lbd_store_put_asset(fx->s, "single", 6, single,
					     &created, &err), 0);
	assert_int_equal(lbd_store_put_asset(fx->s, "loose", 5, loose, &created,
					     &err), 0);
	/* a sequence job names its maps in a list, a rotation job in a string */
	snprintf(spec, sizeof spec,
		 "{\"exemplar\": \"%s\", \"normals\": [\"%s\", \"%s\"]}", ex, n0,
		 n1);
	assert_int_equal(lbd_store_new_job_id(job, &err), 0);
	assert_int_equal(lbd_store_job_create(fx->s, job, spec, &err), 0);
	snprintf(spec, sizeof spec, "{\"exemplar\": \"%s\", \"normals\": \"%s\"}",
		 ex, single);
	assert_int_equal(lbd_store_new_job_id(job2, &err), 0);
	assert_int_equal(lbd_store_job_create(fx->s, job2, spec, &err), 0);

	/* everything is younger than an hour: nothing goes */
	assert_int_equal(lbd_store_gc_assets(fx->s, 3600), 0);
	assert_true(lbd_store_asset_exists(fx->s, loose));
	/* without a minimum age only the unreferenced one goes */
	assert_int_equal(lbd_store_gc_assets(fx->s, 0), 1);
	assert_false(lbd_store_asset_exists(fx->s, loose));
	assert_true(lbd_store_asset_exists(fx->s, ex));
	assert_true(lbd_store_asset_exists(fx->s, n0));
	assert_true(lbd_store_asset_exists(fx->s, n1));
	assert_true(lbd_store_asset_exists(fx->s, single));
	/* once the sequence job is gone its maps follow; the exemplar stays */
	assert_int_equal(lbd_store_job_remove(fx->s, job, &err), 0);
	assert_int_equal(lbd_store_gc_assets(fx->s, 0), 2);
	assert_true(lbd_store_asset_exists(fx->s, ex));
	assert_true(lbd_store_asset_exists(fx->s, single));
	assert_false(lbd_store_asset_exists(fx->s, n0));
	assert_int_equal(lbd_store_gc_assets(fx->s, 0), 0);
}

/* The descriptor of the open file `path` in this process, -1 if none. */
static int
open_fd_of(const char *path)
{
	DIR *d = opendir("/proc/self/fd");
	struct dirent *de;
	int found = -1;

	assert_non_null(d);
	while ((de = readdir(d)) != NULL) {
		char link[300], target[PATH_MAX];
		ssize_t n;

		if (de->d_name[0] == '.')
			continue;
		snprintf(link, sizeof link, "/proc/self/fd/%s", de->d_name);
		n = readlink(link, target, sizeof target - 1);
		if (n <= 0)
			continue;
		target[n] = '\0';
		if (strcmp(target, path) == 0)
			found = atoi(de->d_name);
	}
	closedir(d);
	return found;
}

/* One daemon per state dir: the locked open holds STATE/lock with its
 * pid; a second one is refused naming the dir, the file and the pid; a
 * plain open (the tests', the tools') is not; the lock goes with the
 * store, and a stale file (a daemon killed with -9 leaves one) blocks
 * nobody. */
static void
test_lock(void **state)
{
	fixture *fx = *state;
	char dir[PATH_MAX], lock[PATH_MAX + 8], want[64], *text;
	lbd_store *a, *b, *c;
	size_t len;
	int busy = -1, fd;
	lb_error err;

	assert_non_null(realpath(lbd_store_dir(fx->s), dir));
	snprintf(lock, sizeof lock, "%s/lock", dir);
	a = lbd_store_open_locked(dir, &busy, &err);
	if (a == NULL)
		fail_msg("lbd_store_open_locked: %s", err.msg);
	assert_int_equal(busy, 0);
	assert_int_equal(lb_file_read(lock, 64, (unsigned char **)&text, &len,
				      &err), 0);
	snprintf(want, sizeof want, "%ld\n", (long)getpid());
	assert_int_equal(len, strlen(want));
	assert_memory_equal(text, want, len);
	free(text);
	/* not inherited by children */
	fd = open_fd_of(lock);
	assert_true(fd >= 0);
	assert_true(fcntl(fd, F_GETFD) & FD_CLOEXEC);

	b = lbd_store_open_locked(dir, &busy, &err);
	assert_null(b);
	assert_int_equal(busy, 1);
	snprintf(want, sizeof want, "pid %ld, ", (long)getpid());
	if (strstr(err.msg, dir) == NULL || strstr(err.msg, want) == NULL ||
	    strstr(err.msg, lock) == NULL ||
	    strstr(err.msg, "in use by another litblitd") == NULL)
		fail_msg("the refusal does not name the dir, pid and file: %s",
			 err.msg);
	c = lbd_store_open(dir, &err);	/* a plain open takes no lock */
	assert_non_null(c);
	lbd_store_free(c);

	lbd_store_free(a);
	assert_int_equal(open_fd_of(lock), -1);
	/* a stale file with another pid in it: taken, and rewritten */
	assert_int_equal(lb_file_write_atomic(lock, "999999999\n", 10, &err), 0);
	a = lbd_store_open_locked(dir, &busy, &err);
	if (a == NULL)
		fail_msg("a stale lock file blocks: %s", err.msg);
	assert_int_equal(lb_file_read(lock, 64, (unsigned char **)&text, &len,
				      &err), 0);
	snprintf(want, sizeof want, "%ld\n", (long)getpid());
	assert_int_equal(len, strlen(want));
	assert_memory_equal(text, want, len);
	free(text);
	lbd_store_free(a);
}

/* Frames another process wrote (the Slurm nodes) count against the
 * budget once adopted, and their removal with the job uncounts them; the
 * nodes' logs (slurm-N.out) are neither measured nor uncounted, so the
 * count stays what the state dir holds without them. */
static void
test_budget_adopt(void **state)
{
	fixture *fx = *state;
	char id[LBD_JOB_ID_LEN + 1], path[PATH_MAX + 32], dir[PATH_MAX];
	static const char frame[1000] = { 'p' };
	uint64_t base, spec;
	lb_error err;

	assert_int_equal(lbd_store_set_budget(fx->s, 1 << 30, &err), 0);
	base = lbd_store_used(fx->s);
	assert_int_equal(lbd_store_new_job_id(id, &err), 0);
	assert_int_equal(lbd_store_job_create(fx->s, id, "{\"frames\": 2}",
					      &err), 0);
	spec = lbd_store_used(fx->s) - base;
	assert_int_equal(spec, strlen("{\"frames\": 2}"));
	assert_int_equal(lbd_store_job_dir(fx->s, id, dir, sizeof dir, &err), 0);

	/* a node writes frame 1 (final layer) and its log */
	assert_int_equal(lbd_store_frame_path(fx->s, id, LB_LAYER_FINAL, 1, path,
					      sizeof path), 0);
	assert_int_equal(lb_file_write_atomic(path, frame, sizeof frame, &err), 0);
	snprintf(path, sizeof path, "%s/slurm-0.out", dir);
	assert_int_equal(lb_file_write_atomic(path, "Saved\n", 6, &err), 0);
	assert_int_equal(lbd_store_used(fx->s), base + spec);	/* not seen */
	assert_int_equal(lbd_store_frame_adopt(fx->s, id,
					       LB_LAYER_BIT(LB_LAYER_FINAL), 1),
			 sizeof frame);
	assert_int_equal(lbd_store_used(fx->s), base + spec + sizeof frame);
	/* a layer not written counts nothing */
	assert_int_equal(lbd_store_frame_adopt(fx->s, id,
					       LB_LAYER_BIT(LB_LAYER_FINAL), 0), 0);

	/* measured again (a restart): the same, the log left out */
	assert_int_equal(lbd_store_set_budget(fx->s, 1 << 30, &err), 0);
	assert_int_equal(lbd_store_used(fx->s), base + spec + sizeof frame);

	assert_int_equal(lbd_store_job_remove(fx->s, id, &err), 0);
	assert_int_equal(lbd_store_used(fx->s), base);
}

/* An asset `id` as old as `age_s` seconds (its modification time). */
static void
age_asset(fixture *fx, const char *id, int age_s)
{
	char path[PATH_MAX];
	struct timespec ts[2];
	lb_error err;

	assert_int_equal(lbd_store_asset_path(fx->s, id, path, sizeof path,
					      &err), 0);
	ts[0].tv_sec = ts[1].tv_sec = time(NULL) - age_s;
	ts[0].tv_nsec = ts[1].tv_nsec = 0;
	assert_int_equal(utimensat(AT_FDCWD, path, ts, 0), 0);
}

/* The budget's eviction: room is made by removing the assets no job
 * names (its exemplar, its normals, its guide.position), oldest first,
 * never one younger than a minute, each with its owners file and its
 * bytes; when that is not enough, LB_ENOSPACE naming the budget. */
static void
test_budget_evict(void **state)
{
	fixture *fx = *state;
	char ex[LBD_ASSET_ID_LEN + 1], nm[LBD_ASSET_ID_LEN + 1],
	     pos[LBD_ASSET_ID_LEN + 1], old1[LBD_ASSET_ID_LEN + 1],
	     old2[LBD_ASSET_ID_LEN + 1], young[LBD_ASSET_ID_LEN + 1];
	char job[LBD_JOB_ID_LEN + 1], spec[512], hundred[100];
	uint64_t used;
	lb_error err;
	int created, evicted = -1;

	assert_int_equal(lbd_store_set_budget(fx->s, 1 << 30, &err), 0);
	assert_int_equal(lbd_store_put_asset(fx->s, "exemplar", 8, ex, &created,
					     &err), 0);
	assert_int_equal(lbd_store_put_asset(fx->s, "normal", 6, nm, &created,
					     &err), 0);
	assert_int_equal(lbd_store_put_asset(fx->s, "position", 8, pos,
					     &created, &err), 0);
	memset(hundred, '1', sizeof hundred);
	assert_int_equal(lbd_store_put_asset(fx->s, hundred, sizeof hundred,
					     old1, &created, &err), 0);
	memset(hundred, '2', sizeof hundred);
	assert_int_equal(lbd_store_put_asset(fx->s, hundred, sizeof hundred,
					     old2, &created, &err), 0);
	assert_int_equal(lbd_store_put_asset(fx->s, "young", 5, young,
					     &created, &err), 0);
	assert_int_equal(lbd_store_asset_own(fx->s, old1, "token:0123456789ab",
					     &err), 0);
	assert_true(lbd_store_asset_owned(fx->s, old1, "token:0123456789ab"));
	snprintf(spec, sizeof spec,
		 "{\"exemplar\": \"%s\", \"normals\": [\"%s\"], \"guide\": {\"position\": [\"%s\"]}}",
		 ex, nm, pos);
	assert_int_equal(lbd_store_new_job_id(job, &err), 0);
	assert_int_equal(lbd_store_job_create(fx->s, job, spec, &err), 0);
	/* the job's assets are the oldest of all: only its spec keeps them */
	age_asset(fx, ex, 1000);
	age_asset(fx, nm, 1000);
	age_asset(fx, pos, 1000);
	age_asset(fx, old1, 300);
	age_asset(fx, old2, 200);

	/* within the budget: nothing goes */
	used = lbd_store_used(fx->s);
	assert_int_equal(lbd_store_set_budget(fx->s, used + 50, &err), 0);
	assert_int_equal(lbd_store_used(fx->s), used);
	assert_int_equal(lbd_store_make_room(fx->s, 50, &evicted, &err), 0);
	assert_int_equal(evicted, 0);

	/* 100 more: the oldest loose asset goes, with its owners */
	assert_int_equal(lbd_store_make_room(fx->s, 100, &evicted, &err), 0);
	assert_int_equal(evicted, 1);
	assert_false(lbd_store_asset_exists(fx->s, old1));
	assert_false(lbd_store_asset_owned(fx->s, old1, "token:0123456789ab"));
	assert_true(lbd_store_asset_exists(fx->s, old2));
	assert_true(lbd_store_used(fx->s) <= used - 100);

	/* more than the loose assets hold: the other old one goes, the
	 * young one and the job's stay, and the answer names the budget */
	assert_int_equal(lbd_store_make_room(fx->s, 1000, &evicted, &err), -1);
	assert_int_equal(err.code, LB_ENOSPACE);
	assert_non_null(strstr(err.msg, "max_store_bytes"));
	assert_int_equal(evicted, 1);
	assert_false(lbd_store_asset_exists(fx->s, old2));
	assert_true(lbd_store_asset_exists(fx->s, young));
	assert_true(lbd_store_asset_exists(fx->s, ex));
	assert_true(lbd_store_asset_exists(fx->s, nm));
	assert_true(lbd_store_asset_exists(fx->s, pos));
}

int
main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test_setup_teardown(test_open, setup, teardown),
		cmocka_unit_test_setup_teardown(test_asset_put, setup, teardown),
		cmocka_unit_test_setup_teardown(test_asset_owners, setup,
						teardown),
		cmocka_unit_test_setup_teardown(test_asset_bad_ids, setup,
						teardown),
		cmocka_unit_test_setup_teardown(test_job_ids, setup, teardown),
		cmocka_unit_test_setup_teardown(test_job_files, setup, teardown),
		cmocka_unit_test_setup_teardown(test_list, setup, teardown),
		cmocka_unit_test_setup_teardown(test_gc, setup, teardown),
		cmocka_unit_test_setup_teardown(test_sweep_temps, setup,
						teardown),
		cmocka_unit_test_setup_teardown(test_lock, setup, teardown),
		cmocka_unit_test_setup_teardown(test_budget_adopt, setup,
						teardown),
		cmocka_unit_test_setup_teardown(test_budget_evict, setup,
						teardown),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
