/* Files (src/io/file.c): whole reads under a cap, a file's first bytes,
 * atomic writes, a temporary file beside its target and its commit, and
 * mkdir -p, with every error's message: the path and the system's
 * reason. Each test works in a folder of its own under /tmp. */
#include "testutil.h"

#include <errno.h>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include "io/file.h"

static char tmpdir[64];

static int
setup_dir(void **state)
{
	(void)state;
	return tu_tmpdir_new(tmpdir, sizeof tmpdir, "file");
}

static int
teardown_dir(void **state)
{
	(void)state;
	tu_rm_rf(tmpdir);
	return 0;
}

/* err's message is exactly `want`. */
static void
assert_msg(const lb_error *err, lb_errcode code, const char *want)
{
	if (err->code != code || strcmp(err->msg, want) != 0)
		fail_msg("error %d \"%s\", expected %d \"%s\"", err->code,
			 err->msg, code, want);
}

/* ---- whole reads and atomic writes (moved from test_png.c) ---- */

static void
test_file_round_trip(void **state)
{
	char path[128], names[256];
	unsigned char *data = malloc(300000), *back = NULL;
	size_t len = 0;
	struct stat st;
	lb_error err;

	(void)state;
	assert_non_null(data);
	for (size_t i = 0; i < 300000; i++)
		data[i] = (unsigned char)(i * 131 >> 3);
	tu_path_in(path, sizeof path, tmpdir, "a.bin");
	assert_int_equal(lb_file_write_atomic(path, data, 300000, &err), 0);
	assert_int_equal(lb_file_read(path, 300000, &back, &len, &err), 0);
	assert_int_equal(len, 300000);
	assert_memory_equal(back, data, len);
	assert_int_equal(back[len], 0);
	free(back);
	assert_int_equal(stat(path, &st), 0);
	assert_int_equal(st.st_mode & 0777, 0644);
	tu_list_dir(tmpdir, names, sizeof names);
	assert_string_equal(names, "a.bin");

	/* Overwrite with less: the old bytes are gone, the mode is kept. */
	assert_int_equal(chmod(path, 0600), 0);
	assert_int_equal(lb_file_write_atomic(path, "text", 4, &err), 0);
	assert_int_equal(lb_file_read(path, 100, &back, &len, &err), 0);
	assert_int_equal(len, 4);
	assert_string_equal((char *)back, "text");
	free(back);
	assert_int_equal(stat(path, &st), 0);
	assert_int_equal(st.st_mode & 0777, 0600);

	/* Empty files are fine too. */
	assert_int_equal(lb_file_write_atomic(path, NULL, 0, &err), 0);
	assert_int_equal(lb_file_read(path, 0, &back, &len, &err), 0);
	assert_int_equal(len, 0);
	assert_int_equal(back[0], 0);
	free(back);
	tu_list_dir(tmpdir, names, sizeof names);
	assert_string_equal(names, "a.bin");
	free(data);
}

static void
test_file_read_refusals(void **state)
{
	char path[128], missing[128], want[256];
	unsigned char *buf = (unsigned char *)"untouched";
	size_t len = 0;
	lb_error err;

	(void)state;
	tu_path_in(path, sizeof path, tmpdir, "k.bin");
	assert_int_equal(lb_file_write_atomic(path, "0123456789", 10, &err), 0);
	assert_int_equal(lb_file_read(path, 9, &buf, &len, &err), -1);
	snprintf(want, sizeof want,
		 "file %s is 10 bytes, over the limit of 9 bytes", path);
	assert_msg(&err, LB_ELIMIT, want);
	assert_string_equal((char *)buf, "untouched");
	/* at the cap exactly: read */
	assert_int_equal(lb_file_read(path, 10, &buf, &len, &err), 0);
	assert_int_equal(len, 10);
	free(buf);
	buf = (unsigned char *)"untouched";

	tu_path_in(missing, sizeof missing, tmpdir, "nope.png");
	assert_int_equal(lb_file_read(missing, 100, &buf, &len, &err), -1);
	snprintf(want, sizeof want, "cannot open %s: No such file or directory",
		 missing);
	assert_msg(&err, LB_EIO, want);

	assert_int_equal(lb_file_read(tmpdir, 100, &buf, &len, &err), -1);
	snprintf(want, sizeof want, "cannot read %s: it is a folder", tmpdir);
	assert_msg(&err, LB_EIO, want);

	/* /proc files say size 0: read to EOF, the cap still counts. */
	assert_int_equal(lb_file_read("/proc/self/status", 1 << 20, &buf, &len,
				      &err), 0);
	assert_true(len > 100);
	assert_non_null(strstr((char *)buf, "Pid:"));
	assert_int_equal(strlen((char *)buf), len);
	free(buf);
	buf = (unsigned char *)"untouched";
	assert_int_equal(lb_file_read("/proc/self/status", 16, &buf, &len,
				      &err), -1);
	assert_msg(&err, LB_ELIMIT,
		   "file /proc/self/status is over the limit of 16 bytes");
	assert_string_equal((char *)buf, "untouched");
}

static void
test_atomic_write_failures_leave_nothing(void **state)
{
	char path[128], sub[128], names[256], want[256];
	lb_error err;

	(void)state;
	/* Renaming over a folder fails after the temporary file exists. */
	tu_path_in(sub, sizeof sub, tmpdir, "sub");
	assert_int_equal(mkdir(sub, 0755), 0);
	assert_int_equal(lb_file_write_atomic(sub, "x", 1, &err), -1);
	snprintf(want, sizeof want,
		 "cannot write %s: Is a directory (renaming the temporary file into place)",
		 sub);
	assert_msg(&err, LB_EIO, want);
	tu_list_dir(tmpdir, names, sizeof names);
	assert_string_equal(names, "sub");
	assert_int_equal(rmdir(sub), 0);

	/* No folder to put it in. */
	tu_path_in(path, sizeof path, tmpdir, "none/x.png");
	assert_int_equal(lb_file_write_atomic(path, "x", 1, &err), -1);
	snprintf(want, sizeof want,
		 "cannot write %s: No such file or directory (creating the temporary file)",
		 path);
	assert_msg(&err, LB_EIO, want);

	assert_int_equal(lb_file_write_atomic("", "x", 1, &err), -1);
	assert_msg(&err, LB_EINVAL, "cannot write '': not a file name");
	tu_path_in(path, sizeof path, tmpdir, "dir/");
	assert_int_equal(lb_file_write_atomic(path, "x", 1, &err), -1);
	assert_int_equal(err.code, LB_EINVAL);
	tu_list_dir(tmpdir, names, sizeof names);
	assert_string_equal(names, "");
}

/* ---- a file's first bytes ---- */

static void
test_read_head(void **state)
{
	char path[128], want[256];
	unsigned char data[100], buf[200];
	size_t len = 12345;
	lb_error err;

	(void)state;
	for (int i = 0; i < 100; i++)
		data[i] = (unsigned char)(i * 7 + 1);
	tu_path_in(path, sizeof path, tmpdir, "h.bin");
	tu_put_file(path, data, sizeof data);

	/* a prefix: exactly cap bytes, the file's first */
	memset(buf, 0xee, sizeof buf);
	assert_int_equal(lb_file_read_head(path, buf, 64, &len, &err), 0);
	assert_int_equal(len, 64);
	assert_memory_equal(buf, data, 64);
	assert_int_equal(buf[64], 0xee);	/* nothing past cap */
	/* the whole file: len < cap says so */
	assert_int_equal(lb_file_read_head(path, buf, sizeof buf, &len, &err), 0);
	assert_int_equal(len, 100);
	assert_memory_equal(buf, data, 100);
	/* cap = size: all of it, len == cap */
	assert_int_equal(lb_file_read_head(path, buf, 100, &len, &err), 0);
	assert_int_equal(len, 100);
	/* an empty file */
	tu_path_in(path, sizeof path, tmpdir, "empty");
	tu_put_file(path, "", 0);
	assert_int_equal(lb_file_read_head(path, buf, 64, &len, &err), 0);
	assert_int_equal(len, 0);

	/* failures name the path; *len stays */
	len = 12345;
	tu_path_in(path, sizeof path, tmpdir, "missing.png");
	assert_int_equal(lb_file_read_head(path, buf, 64, &len, &err), -1);
	snprintf(want, sizeof want, "cannot open %s: No such file or directory",
		 path);
	assert_msg(&err, LB_EIO, want);
	assert_int_equal(len, 12345);
	assert_int_equal(lb_file_read_head(tmpdir, buf, 64, &len, &err), -1);
	snprintf(want, sizeof want, "cannot read %s: it is a folder", tmpdir);
	assert_msg(&err, LB_EIO, want);
	assert_int_equal(len, 12345);
	tu_path_in(path, sizeof path, tmpdir, "h.bin/x");
	assert_int_equal(lb_file_read_head(path, buf, 64, &len, &err), -1);
	snprintf(want, sizeof want, "cannot open %s: Not a directory", path);
	assert_msg(&err, LB_EIO, want);
}

/* ---- a temporary file beside its target, and its commit ---- */

static void
test_temp_beside_and_commit(void **state)
{
	char path[128], names[256], want[256], prefix[128];
	char *tmp = NULL;
	unsigned char *back;
	size_t len;
	struct stat st;
	lb_error err;

	(void)state;
	tu_path_in(path, sizeof path, tmpdir, "out.webp");
	assert_int_equal(lb_file_temp_beside(path, &tmp, &err), 0);
	/* ".NAME.XXXXXX" in the target's folder, empty, mode 0644 */
	tu_path_in(prefix, sizeof prefix, tmpdir, ".out.webp.");
	assert_int_equal(strncmp(tmp, prefix, strlen(prefix)), 0);
	assert_int_equal(strlen(tmp), strlen(prefix) + 6);
	assert_int_equal(stat(tmp, &st), 0);
	assert_true(S_ISREG(st.st_mode));
	assert_int_equal(st.st_size, 0);
	assert_int_equal(st.st_mode & 07777, 0644);
	tu_put_file(tmp, "frames", 6);
	assert_int_equal(lb_file_commit(tmp, path, &err), 0);
	free(tmp);
	tu_list_dir(tmpdir, names, sizeof names);
	assert_string_equal(names, "out.webp");
	assert_int_equal(lb_file_read(path, 100, &back, &len, &err), 0);
	assert_int_equal(len, 6);
	assert_memory_equal(back, "frames", 6);
	free(back);

	/* an existing target lends its mode to the next one */
	assert_int_equal(chmod(path, 0600), 0);
	assert_int_equal(lb_file_temp_beside(path, &tmp, &err), 0);
	assert_int_equal(stat(tmp, &st), 0);
	assert_int_equal(st.st_mode & 07777, 0600);
	tu_put_file(tmp, "again", 5);
	assert_int_equal(lb_file_commit(tmp, path, &err), 0);
	free(tmp);
	assert_int_equal(stat(path, &st), 0);
	assert_int_equal(st.st_size, 5);
	assert_int_equal(st.st_mode & 07777, 0600);

	/* a name without a file, a folder that is not there: *tmp untouched */
	tmp = (char *)"untouched";
	tu_path_in(path, sizeof path, tmpdir, "dir/");
	assert_int_equal(lb_file_temp_beside(path, &tmp, &err), -1);
	snprintf(want, sizeof want, "cannot write '%s': not a file name", path);
	assert_msg(&err, LB_EINVAL, want);
	tu_path_in(path, sizeof path, tmpdir, "none/out.gif");
	assert_int_equal(lb_file_temp_beside(path, &tmp, &err), -1);
	snprintf(want, sizeof want,
		 "cannot write %s: No such file or directory (creating the temporary file)",
		 path);
	assert_msg(&err, LB_EIO, want);
	assert_string_equal(tmp, "untouched");

	/* a commit that cannot rename removes the temporary file */
	tu_path_in(path, sizeof path, tmpdir, "full");
	assert_int_equal(mkdir(path, 0755), 0);
	tu_path_in(names, sizeof names, tmpdir, "full/keep");
	tu_put_file(names, "k", 1);
	assert_int_equal(lb_file_temp_beside(path, &tmp, &err), 0);
	assert_int_equal(lb_file_commit(tmp, path, &err), -1);
	snprintf(want, sizeof want,
		 "cannot write %s: Is a directory (renaming the temporary file into place)",
		 path);
	assert_msg(&err, LB_EIO, want);
	assert_int_equal(access(tmp, F_OK), -1);
	free(tmp);
	tu_list_dir(tmpdir, names, sizeof names);
	assert_string_equal(names, "full,out.webp");

	/* a temporary file that is gone */
	tu_path_in(path, sizeof path, tmpdir, "x.gif");
	tu_path_in(prefix, sizeof prefix, tmpdir, ".x.gif.gone");
	assert_int_equal(lb_file_commit(prefix, path, &err), -1);
	snprintf(want, sizeof want,
		 "cannot write %s: No such file or directory (syncing the temporary file)",
		 path);
	assert_msg(&err, LB_EIO, want);
}

/* ---- mkdir -p ---- */

static void
test_mkdir_p(void **state)
{
	char dir[192], file[128], want[512];
	struct stat st;
	mode_t old = umask(022);
	lb_error err;

	(void)state;
	/* every missing level, with the mode less the umask */
	tu_path_in(dir, sizeof dir, tmpdir, "a/b//c/");
	assert_int_equal(lb_file_mkdir_p(dir, 0777, NULL, &err), 0);
	tu_path_in(dir, sizeof dir, tmpdir, "a/b/c");
	assert_int_equal(stat(dir, &st), 0);
	assert_true(S_ISDIR(st.st_mode));
	assert_int_equal(st.st_mode & 0777, 0755);
	tu_path_in(dir, sizeof dir, tmpdir, "a");
	assert_int_equal(stat(dir, &st), 0);
	assert_int_equal(st.st_mode & 0777, 0755);
	/* folders that exist are fine, all of them or a part */
	tu_path_in(dir, sizeof dir, tmpdir, "a/b/c");
	assert_int_equal(lb_file_mkdir_p(dir, 0777, "output folder", &err), 0);
	tu_path_in(dir, sizeof dir, tmpdir, "a/b/d");
	assert_int_equal(lb_file_mkdir_p(dir, 0700, "output folder", &err), 0);
	assert_int_equal(stat(dir, &st), 0);
	assert_int_equal(st.st_mode & 0777, 0700);

	/* a file where a folder should be: the level that failed, by role */
	tu_path_in(file, sizeof file, tmpdir, "a/f");
	tu_put_file(file, "x", 1);
	tu_path_in(dir, sizeof dir, tmpdir, "a/f/g/h");
	assert_int_equal(lb_file_mkdir_p(dir, 0755, NULL, &err), -1);
	snprintf(want, sizeof want, "cannot create folder %s: Not a directory",
		 file);
	assert_msg(&err, LB_EIO, want);
	assert_int_equal(lb_file_mkdir_p(dir, 0755, "output folder", &err), -1);
	snprintf(want, sizeof want,
		 "cannot create output folder '%s': Not a directory at %s", dir,
		 file);
	assert_msg(&err, LB_EIO, want);
	/* the folder itself is the file: no " at " */
	assert_int_equal(lb_file_mkdir_p(file, 0755, "state dir", &err), -1);
	snprintf(want, sizeof want, "cannot create state dir '%s': Not a directory",
		 file);
	assert_msg(&err, LB_EIO, want);
	umask(old);
}

int
main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test_setup_teardown(test_file_round_trip,
						setup_dir, teardown_dir),
		cmocka_unit_test_setup_teardown(test_file_read_refusals,
						setup_dir, teardown_dir),
		cmocka_unit_test_setup_teardown(test_atomic_write_failures_leave_nothing,
						setup_dir, teardown_dir),
		cmocka_unit_test_setup_teardown(test_read_head,
						setup_dir, teardown_dir),
		cmocka_unit_test_setup_teardown(test_temp_beside_and_commit,
						setup_dir, teardown_dir),
		cmocka_unit_test_setup_teardown(test_mkdir_p,
						setup_dir, teardown_dir),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
