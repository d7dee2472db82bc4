/* The durable state dir: content-addressed assets (SHA-256, nettle) and one
 * folder per job, written atomically through lb_file_write_atomic. Every
 * id is checked character by character before it becomes part of a path,
 * so nothing a client sends can name a file outside the state dir. */
#include <config.h>

#include "server/store/store.h"
#include "server/store/store_int.h"
#include "server/store/store_lock.h"

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <time.h>
#include <unistd.h>
#ifdef HAVE_GETRANDOM
#include <sys/random.h>
#endif

#include <jansson.h>
#include <nettle/sha2.h>

#include "io/file.h"


static int
sys_error(lb_error *err, const char *what, const char *path, int e)
{
	char buf[128];

	return lb_error_set(err, e == ENOSPC || e == EDQUOT ? LB_ENOSPACE : LB_EIO,
			    NULL, "cannot %s %s: %s", what, path,
			    lb_strerror(e, buf, sizeof buf));
}

int
lbd_store_job_id_valid(const char *id)
{
	return id != NULL && strlen(id) == LBD_JOB_ID_LEN &&
	       lbd_store_hex_ok(id, LBD_JOB_ID_LEN);
}

/* The job files the store reads and writes: a plain name, never a path. */
static int
job_file_valid(const char *file)
{
	return file != NULL && file[0] != '\0' && file[0] != '.' &&
	       strchr(file, '/') == NULL && strlen(file) < 64;
}

/* Remove every entry of a folder (one level: job folders hold files only)
 * and the folder itself, uncounting their bytes. A missing folder is not
 * an error. */
static int
remove_tree(lbd_store *s, const char *dir, lb_error *err)
{
	DIR *d = opendir(dir);
	struct dirent *de;
	int rc = 0;

	if (d == NULL)
		return errno == ENOENT ? 0 : sys_error(err, "open", dir, errno);
	while ((de = readdir(d)) != NULL) {
		char p[PATH_MAX];

		if (strcmp(de->d_name, ".") == 0 || strcmp(de->d_name, "..") == 0)
			continue;
		if (lbd_store_fmt_path(p, sizeof p, "%s/%s", dir, de->d_name) < 0) {
			rc = lb_error_set(err, LB_EIO, NULL,
					  "cannot remove %s/%s: path too long",
					  dir, de->d_name);
			continue;
		}
		{
			struct stat st;
			off_t size = lstat(p, &st) == 0 &&
				     !lbd_store_uncounted(de->d_name) ? st.st_size : 0;

			if (unlink(p) == 0)
				lbd_store_uncount(s, (uint64_t)size);
			else if (errno != ENOENT)
				rc = sys_error(err, "remove", p, errno);
		}
	}
	closedir(d);
	if (rc == 0 && rmdir(dir) < 0 && errno != ENOENT)
		rc = sys_error(err, "remove", dir, errno);
	return rc;
}

/* Finish removals that a crash interrupted. */
static void
remove_trash(lbd_store *s)
{
	DIR *d = opendir(s->jobs);
	struct dirent *de;

	if (d == NULL)
		return;
	while ((de = readdir(d)) != NULL) {
		char p[PATH_MAX];

		if (strncmp(de->d_name, TRASH_PREFIX, sizeof TRASH_PREFIX - 1) != 0 ||
		    lbd_store_fmt_path(p, sizeof p, "%s/%s", s->jobs, de->d_name) < 0)
			continue;
		(void)remove_tree(s, p, NULL);
	}
	closedir(d);
}

/* Open the state dir; lock != NULL: take its lock first (*lock is the
 * busy flag). */
static lbd_store *
store_open(const char *dir, int *lock, lb_error *err)
{
	lbd_store *s;
	size_t n;

	if (dir == NULL || dir[0] == '\0') {
		lb_error_set(err, LB_EINVAL, NULL, "state dir: must not be empty");
		return NULL;
	}
	s = calloc(1, sizeof *s);
	if (s == NULL) {
		lb_error_nomem(err, "store");
		return NULL;
	}
	s->lock_fd = -1;
	n = strlen(dir);
	while (n > 1 && dir[n - 1] == '/')
		n--;
	if (n >= sizeof s->dir ||
	    lbd_store_fmt_path(s->assets, sizeof s->assets, "%.*s/assets", (int)n, dir) < 0 ||
	    lbd_store_fmt_path(s->jobs, sizeof s->jobs, "%.*s/jobs", (int)n, dir) < 0 ||
	    lbd_store_fmt_path(s->owners, sizeof s->owners, "%.*s/owners", (int)n, dir) < 0) {
		lb_error_set(err, LB_EINVAL, NULL, "state dir path is too long: %s",
			     dir);
		goto fail;
	}
	memcpy(s->dir, dir, n);
	s->dir[n] = '\0';
	if (lb_file_mkdir_p(s->dir, 0755, NULL, err) < 0 ||
	    lb_file_mkdir_p(s->assets, 0755, NULL, err) < 0 ||
	    lb_file_mkdir_p(s->jobs, 0755, NULL, err) < 0 ||
	    lb_file_mkdir_p(s->owners, 0755, NULL, err) < 0)
		goto fail;
	if (lock != NULL && lbd_store_lock_take(s, lock, err) < 0)
		goto fail;
	if (!lbd_store_writable(s)) {
		char buf[128];

		lb_error_set(err, LB_EIO, NULL, "state dir %s is not writable: %s",
			     s->dir, lb_strerror(errno, buf, sizeof buf));
		goto fail;
	}
	remove_trash(s);
	return s;
fail:
	lbd_store_lock_release(s);
	free(s);
	return NULL;
}

lbd_store *
lbd_store_open(const char *dir, lb_error *err)
{
	return store_open(dir, NULL, err);
}

lbd_store *
lbd_store_open_locked(const char *dir, int *busy, lb_error *err)
{
	*busy = 0;
	return store_open(dir, busy, err);
}

void
lbd_store_free(lbd_store *s)
{
	if (s != NULL)
		lbd_store_lock_release(s);
	free(s);
}

const char *
lbd_store_dir(const lbd_store *s)
{
	return s->dir;
}

/* Create and remove a file in each folder the daemon writes to: that is
 * what "writable" has to mean (a read-only mount, a full inode table, a
 * changed owner all show up here). errno is left set on failure. */
static int
probe_dir(const char *dir)
{
	char p[PATH_MAX];
	int fd;

	if (lbd_store_fmt_path(p, sizeof p, "%s/.probe.XXXXXX", dir) < 0) {
		errno = ENAMETOOLONG;
		return 0;
	}
	fd = mkstemp(p);
	if (fd < 0)
		return 0;
	close(fd);
	unlink(p);
	return 1;
}

int
lbd_store_writable(const lbd_store *s)
{
	return probe_dir(s->assets) && probe_dir(s->jobs);
}

static void
to_hex(const unsigned char *b, size_t n, char *out)
{
	static const char digits[] = "0123456789abcdef";

	for (size_t i = 0; i < n; i++) {
		out[2 * i] = digits[b[i] >> 4];
		out[2 * i + 1] = digits[b[i] & 15];
	}
	out[2 * n] = '\0';
}

void
lbd_store_asset_id(const void *buf, size_t len, char id[LBD_ASSET_ID_LEN + 1])
{
	unsigned char digest[SHA256_DIGEST_SIZE];
	struct sha256_ctx ctx;

	sha256_init(&ctx);
	sha256_update(&ctx, len, buf);
	sha256_digest(&ctx, sizeof digest, digest);
	memcpy(id, ASSET_PREFIX, ASSET_PREFIX_LEN);
	to_hex(digest, sizeof digest, id + ASSET_PREFIX_LEN);
}

/* Write a file atomically, counting its bytes in place of those of the
 * file it replaces. */
static int
write_counted(lbd_store *s, const char *path, const void *buf, size_t len,
	      lb_error *err)
{
	struct stat st;
	uint64_t old = 0;

	if (s->budget > 0 && lstat(path, &st) == 0 && S_ISREG(st.st_mode))
		old = (uint64_t)st.st_size;
	if (lb_file_write_atomic(path, buf, len, err) < 0)
		return -1;
	lbd_store_count(s, len);
	lbd_store_uncount(s, old);
	return 0;
}

int
lbd_store_put_asset(lbd_store *s, const void *buf, size_t len,
		    char id[LBD_ASSET_ID_LEN + 1], int *created, lb_error *err)
{
	char hex[HEX_LEN + 1], path[PATH_MAX];
	struct stat st;

	lbd_store_asset_id(buf, len, id);
	memcpy(hex, id + ASSET_PREFIX_LEN, HEX_LEN + 1);
	if (lbd_store_asset_file(s, hex, path, sizeof path) < 0)
		return lb_error_set(err, LB_EIO, NULL, "asset path too long");
	if (stat(path, &st) == 0 && S_ISREG(st.st_mode) &&
	    (uintmax_t)st.st_size == (uintmax_t)len) {
		/* Same content (the name is its hash). Refresh the time so
		 * a garbage collection with a minimum age does not take an
		 * asset that a client is about to reference. */
		(void)utimensat(AT_FDCWD, path, NULL, 0);
		*created = 0;
	} else {
		if (write_counted(s, path, buf, len, err) < 0)
			return -1;
		*created = 1;
	}
	return 0;
}

int
lbd_store_asset_path(const lbd_store *s, const char *id, char *path,
		     size_t cap, lb_error *err)
{
	if (!lbd_store_asset_id_ok(id))
		return lb_error_set(err, LB_EINVAL, NULL,
				    "not an asset id (expected sha256:<64 lowercase hex digits>)");
	if (lbd_store_asset_file(s, id + ASSET_PREFIX_LEN, path, cap) < 0)
		return lb_error_set(err, LB_EINVAL, NULL,
				    "asset path does not fit %zu bytes", cap);
	return 0;
}

int
lbd_store_asset_exists(const lbd_store *s, const char *id)
{
	char path[PATH_MAX];
	struct stat st;

	if (lbd_store_asset_path(s, id, path, sizeof path, NULL) < 0)
		return 0;
	return stat(path, &st) == 0 && S_ISREG(st.st_mode);
}

/* n random bytes from the kernel: getrandom(2), else /dev/urandom. */
static int
random_bytes(unsigned char *b, size_t n, lb_error *err)
{
	size_t got = 0;
	int fd;

#ifdef HAVE_GETRANDOM
	while (got < n) {
		ssize_t r = getrandom(b + got, n - got, 0);

		if (r < 0) {
			if (errno == EINTR)
				continue;
			if (errno == ENOSYS)
				break;	/* old kernel: the device below */
			return sys_error(err, "read", "random bytes", errno);
		}
		got += (size_t)r;
	}
	if (got == n)
		return 0;
	got = 0;
#endif
	fd = open("/dev/urandom", O_RDONLY | O_CLOEXEC);
	if (fd < 0)
		return sys_error(err, "open", "/dev/urandom", errno);
	while (got < n) {
		ssize_t r = read(fd, b + got, n - got);

		if (r < 0 && errno == EINTR)
			continue;
		if (r <= 0) {
			int e = r < 0 ? errno : EIO;

			close(fd);
			return sys_error(err, "read", "/dev/urandom", e);
		}
		got += (size_t)r;
	}
	close(fd);
	return 0;
}

int
lbd_store_new_job_id(char id[LBD_JOB_ID_LEN + 1], lb_error *err)
{
	unsigned char b[LBD_JOB_ID_LEN / 2];

	if (random_bytes(b, sizeof b, err) < 0)
		return -1;
	to_hex(b, sizeof b, id);
	return 0;
}

int
lbd_store_job_dir(const lbd_store *s, const char *id, char *path, size_t cap,
		  lb_error *err)
{
	if (!lbd_store_job_id_valid(id))
		return lb_error_set(err, LB_EINVAL, NULL,
				    "not a job id (expected 32 lowercase hex digits)");
	if (lbd_store_fmt_path(path, cap, "%s/%s", s->jobs, id) < 0)
		return lb_error_set(err, LB_EIO, NULL, "job path too long");
	return 0;
}

int
lbd_store_job_file_path(const lbd_store *s, const char *id, const char *file,
			char *path, size_t cap, lb_error *err)
{
	if (!job_file_valid(file))
		return lb_error_set(err, LB_EINVAL, NULL,
				    "not a job file name: '%s'", file ? file : "");
	if (!lbd_store_job_id_valid(id))
		return lb_error_set(err, LB_EINVAL, NULL,
				    "not a job id (expected 32 lowercase hex digits)");
	if (lbd_store_fmt_path(path, cap, "%s/%s/%s", s->jobs, id, file) < 0)
		return lb_error_set(err, LB_EIO, NULL, "job path too long");
	return 0;
}

int
lbd_store_job_create(lbd_store *s, const char *id, const char *spec_json,
		     lb_error *err)
{
	char dir[PATH_MAX];

	if (lbd_store_job_dir(s, id, dir, sizeof dir, err) < 0)
		return -1;
	if (mkdir(dir, 0755) < 0)
		return sys_error(err, "create job folder", dir, errno);
	if (lbd_store_job_write(s, id, "spec.json", spec_json, err) < 0) {
		(void)remove_tree(s, dir, NULL);
		return -1;
	}
	return 0;
}

int
lbd_store_job_write(lbd_store *s, const char *id, const char *file,
		    const char *text, lb_error *err)
{
	char path[PATH_MAX];

	if (lbd_store_job_file_path(s, id, file, path, sizeof path, err) < 0)
		return -1;
	return write_counted(s, path, text, strlen(text), err);
}

char *
lbd_store_job_read(const lbd_store *s, const char *id, const char *file,
		   lb_error *err)
{
	char path[PATH_MAX];
	unsigned char *buf = NULL;
	size_t len = 0;

	if (lbd_store_job_file_path(s, id, file, path, sizeof path, err) < 0)
		return NULL;
	if (lb_file_read(path, JOB_FILE_MAX, &buf, &len, err) < 0)
		return NULL;
	if (memchr(buf, '\0', len) != NULL) {
		free(buf);
		lb_error_set(err, LB_EFORMAT, NULL, "%s: contains a NUL byte",
			     path);
		return NULL;
	}
	return (char *)buf;
}

int
lbd_store_frame_path(const lbd_store *s, const char *id, lb_layer l, int f,
		     char *path, size_t cap)
{
	const char *stem;

	if (!lbd_store_job_id_valid(id) || f < 0 || f > 9999 ||
	    (int)l < 0 || l >= LB_NLAYERS)
		return -1;
	stem = l == LB_LAYER_FINAL ? "frame" : lb_layer_name(l);
	return lbd_store_fmt_path(path, cap, "%s/%s/%s_%04d.png", s->jobs, id, stem, f);
}

int
lbd_store_frame_write(lbd_store *s, const char *id, lb_layer l, int f,
		      const void *png, size_t len, lb_error *err)
{
	char path[PATH_MAX];

	if (lbd_store_frame_path(s, id, l, f, path, sizeof path) < 0)
		return lb_error_set(err, LB_EINTERNAL, NULL,
				    "frame path does not fit");
	return write_counted(s, path, png, len, err);
}

void
lbd_store_frame_remove(lbd_store *s, const char *id, lb_layer l, int f)
{
	char path[PATH_MAX];
	struct stat st;

	if (lbd_store_frame_path(s, id, l, f, path, sizeof path) < 0 ||
	    lstat(path, &st) < 0 || !S_ISREG(st.st_mode))
		return;
	if (unlink(path) == 0)
		lbd_store_uncount(s, (uint64_t)st.st_size);
}

int
lbd_store_job_remove(lbd_store *s, const char *id, lb_error *err)
{
	char dir[PATH_MAX], trash[PATH_MAX];

	if (lbd_store_job_dir(s, id, dir, sizeof dir, err) < 0)
		return -1;
	if (lbd_store_fmt_path(trash, sizeof trash, "%s/" TRASH_PREFIX "%s", s->jobs,
		     id) < 0)
		return lb_error_set(err, LB_EIO, NULL, "job path too long");
	/* The rename makes the job vanish at once for recovery and listing;
	 * a crash during the removal below is finished by the next open. */
	if (rename(dir, trash) < 0) {
		if (errno == ENOENT)
			return 0;
		return sys_error(err, "remove job folder", dir, errno);
	}
	return remove_tree(s, trash, err);
}

int
lbd_store_list_jobs(const lbd_store *s, char ***ids, int *n, lb_error *err)
{
	DIR *d = opendir(s->jobs);
	struct dirent *de;
	char **list = NULL;
	int count = 0, cap = 0;

	if (d == NULL)
		return sys_error(err, "open", s->jobs, errno);
	while ((de = readdir(d)) != NULL) {
		char p[PATH_MAX];
		struct stat st;

		if (!lbd_store_job_id_valid(de->d_name) ||
		    lbd_store_fmt_path(p, sizeof p, "%s/%s", s->jobs, de->d_name) < 0 ||
		    stat(p, &st) < 0 || !S_ISDIR(st.st_mode))
			continue;
		if (count == cap) {
			int nc = cap ? cap * 2 : 32;
			char **nl;

			if (nc > INT_MAX / 2 ||
			    (nl = realloc(list, (size_t)nc * sizeof *nl)) == NULL)
				goto nomem;
			list = nl;
			cap = nc;
		}
		list[count] = strdup(de->d_name);
		if (list[count] == NULL)
			goto nomem;
		count++;
	}
	closedir(d);
	if (count > 1)
		qsort(list, (size_t)count, sizeof *list, lbd_store_cmp_str);
	*ids = list;
	*n = count;
	return 0;
nomem:
	closedir(d);
	for (int i = 0; i < count; i++)
		free(list[i]);
	free(list);
	return lb_error_nomem(err, "job list");
}
