/* Whole-file reads with a size cap, atomic whole-file writes and mkdir -p,
 * with errors that name the path and the system's reason. */
#include "io/file.h"

#include <errno.h>
#include <fcntl.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

/* Largest single read()/write() request: Linux moves at most ~2 GiB. */
#define IO_CHUNK ((size_t)1 << 30)
/* First buffer for files whose size fstat cannot tell (pipes, /proc). */
#define UNSIZED_START ((size_t)64 << 10)

/* A full disk or quota is LB_ENOSPACE (the daemon answers 507 for it, a
 * condition that clears when space is freed); every other failure LB_EIO. */
static lb_errcode
errno_code(int e)
{
	return e == ENOSPC || e == EDQUOT ? LB_ENOSPACE : LB_EIO;
}

static int
io_error(lb_error *err, const char *what, const char *path, int e)
{
	char buf[128];

	return lb_error_set(err, errno_code(e), NULL, "cannot %s %s: %s", what,
			    path, lb_strerror(e, buf, sizeof buf));
}

/* Every failure of an atomic write names the file it was for. */
static int
write_error(lb_error *err, const char *path, const char *stage, int e)
{
	char buf[128];

	return lb_error_set(err, errno_code(e), NULL,
			    "cannot write %s: %s (%s)", path,
			    lb_strerror(e, buf, sizeof buf), stage);
}

/* Read until EOF into a buffer of *cap bytes, growing it while the total
 * stays within max; *buf is replaced when it grows. */
static int
read_all(int fd, const char *path, size_t max, unsigned char **buf,
	 size_t *cap, size_t *len, lb_error *err)
{
	size_t n = 0;

	for (;;) {
		ssize_t got;
		size_t want;

		if (n == *cap - 1) {	/* keep one byte for the NUL */
			size_t room = *cap - 1, ncap;
			unsigned char *p;

			if (n >= max) {
				/* Full at the cap: one more byte means over. */
				unsigned char extra;

				do
					got = read(fd, &extra, 1);
				while (got < 0 && errno == EINTR);
				if (got < 0)
					return io_error(err, "read", path, errno);
				if (got == 0)
					break;
				return lb_error_set(err, LB_ELIMIT, NULL,
						    "file %s is over the limit of %zu bytes",
						    path, max);
			}
			/* Double (at least UNSIZED_START), never past max. */
			room = room < UNSIZED_START ? UNSIZED_START :
			       room > max / 2 ? max : 2 * room;
			if (room > max)
				room = max;
			ncap = room + 1;
			p = realloc(*buf, ncap);
			if (p == NULL)
				return lb_error_nomem(err, path);
			*buf = p;
			*cap = ncap;
		}
		want = *cap - 1 - n;
		if (want > IO_CHUNK)
			want = IO_CHUNK;
		got = read(fd, *buf + n, want);
		if (got < 0) {
			if (errno == EINTR)
				continue;
			return io_error(err, "read", path, errno);
		}
		if (got == 0)
			break;
		n += (size_t)got;
	}
	*len = n;
	return 0;
}

int
lb_file_read(const char *path, size_t max, unsigned char **buf, size_t *len,
	     lb_error *err)
{
	struct stat st;
	unsigned char *p = NULL;
	size_t cap, n = 0;
	int fd;

	if (max == SIZE_MAX)
		max--;	/* room for the NUL */
	fd = open(path, O_RDONLY | O_CLOEXEC);
	if (fd < 0)
		return io_error(err, "open", path, errno);
	if (fstat(fd, &st) < 0) {
		io_error(err, "stat", path, errno);
		goto fail;
	}
	if (S_ISDIR(st.st_mode)) {
		lb_error_set(err, LB_EIO, NULL, "cannot read %s: it is a folder",
			     path);
		goto fail;
	}
	if (S_ISREG(st.st_mode)) {
		if ((uintmax_t)st.st_size > max) {
			lb_error_set(err, LB_ELIMIT, NULL,
				     "file %s is %jd bytes, over the limit of %zu bytes",
				     path, (intmax_t)st.st_size, max);
			goto fail;
		}
		/* +1 for the NUL; reading sees EOF without growing unless the
		 * file grows meanwhile, and then the cap still holds. */
		cap = (size_t)st.st_size + 1;
	} else {
		cap = (max < UNSIZED_START ? max : UNSIZED_START) + 1;
	}
	p = malloc(cap);
	if (p == NULL) {
		lb_error_nomem(err, path);
		goto fail;
	}
	if (read_all(fd, path, max, &p, &cap, &n, err) < 0)
		goto fail;
	close(fd);
	p[n] = '\0';
	*buf = p;
	*len = n;
	return 0;
fail:
	free(p);
	close(fd);
	return -1;
}

int
lb_file_read_head(const char *path, void *buf, size_t cap, size_t *len,
		  lb_error *err)
{
	unsigned char *p = buf;
	size_t n = 0;
	int fd = open(path, O_RDONLY | O_CLOEXEC);

	if (fd < 0)
		return io_error(err, "open", path, errno);
	while (n < cap) {
		size_t want = cap - n > IO_CHUNK ? IO_CHUNK : cap - n;
		ssize_t got = read(fd, p + n, want);

		if (got < 0 && errno == EINTR)
			continue;
		if (got < 0) {
			int e = errno;

			close(fd);
			if (e == EISDIR)	/* as lb_file_read says it */
				return lb_error_set(err, LB_EIO, NULL,
					"cannot read %s: it is a folder", path);
			return io_error(err, "read", path, e);
		}
		if (got == 0)
			break;
		n += (size_t)got;
	}
	close(fd);
	*len = n;
	return 0;
}

static int
write_all(int fd, const unsigned char *p, size_t len)
{
	while (len > 0) {
		ssize_t n = write(fd, p, len > IO_CHUNK ? IO_CHUNK : len);

		if (n < 0) {
			if (errno == EINTR)
				continue;
			return -1;
		}
		if (n == 0) {	/* no progress and no reason: call it full */
			errno = ENOSPC;
			return -1;
		}
		p += n;
		len -= (size_t)n;
	}
	return 0;
}

/* fsync the folder so the rename itself survives a crash. Filesystems that
 * cannot sync a folder say EINVAL; there is nothing more to do then. */
static int
sync_dir(const char *dir, const char *path, lb_error *err)
{
	int fd = open(dir, O_RDONLY | O_DIRECTORY | O_CLOEXEC);

	if (fd < 0)
		return write_error(err, path, "opening its folder to sync it",
				   errno);
	if (fsync(fd) < 0 && errno != EINVAL) {
		int e = errno;

		close(fd);
		return write_error(err, path, "syncing its folder", e);
	}
	close(fd);
	return 0;
}

/* path's folder, malloc'd ("." when it has none); NULL when out of
 * memory. */
static char *
dir_of(const char *path)
{
	const char *slash = strrchr(path, '/');
	size_t dlen = slash == NULL ? 1 : slash == path ? 1 : (size_t)(slash - path);
	char *dir = malloc(dlen + 1);

	if (dir == NULL)
		return NULL;
	if (slash == NULL)
		memcpy(dir, ".", 2);
	else {
		memcpy(dir, slash == path ? "/" : path, dlen);
		dir[dlen] = '\0';
	}
	return dir;
}

int
lb_file_temp_beside(const char *path, char **tmp_out, lb_error *err)
{
	const char *slash = strrchr(path, '/'), *base = slash ? slash + 1 : path;
	char *dir, *tmp;
	size_t tlen = strlen(path) + 16;
	struct stat st;
	mode_t mode = 0644;
	int fd, n;

	if (*base == '\0')
		return lb_error_set(err, LB_EINVAL, NULL,
				    "cannot write '%s': not a file name", path);
	dir = dir_of(path);
	tmp = malloc(tlen);
	if (dir == NULL || tmp == NULL) {
		free(dir);
		free(tmp);
		return lb_error_nomem(err, path);
	}
	n = snprintf(tmp, tlen, "%s%s.%s.XXXXXX", dir,
		     dir[strlen(dir) - 1] == '/' ? "" : "/", base);
	free(dir);
	if (n < 0 || (size_t)n >= tlen) {
		free(tmp);
		return lb_error_set(err, LB_EINTERNAL, NULL,
				    "temporary name for %s does not fit", path);
	}
	if (stat(path, &st) == 0 && S_ISREG(st.st_mode))
		mode = st.st_mode & 07777;
	fd = mkstemp(tmp);
	if (fd < 0) {
		write_error(err, path, "creating the temporary file", errno);
		free(tmp);
		return -1;
	}
	if (fchmod(fd, mode) < 0) {
		write_error(err, path, "creating the temporary file", errno);
		close(fd);
		unlink(tmp);
		free(tmp);
		return -1;
	}
	close(fd);
	*tmp_out = tmp;
	return 0;
}

int
lb_file_commit(const char *tmp, const char *path, lb_error *err)
{
	char *dir = dir_of(path);
	int fd, rc = -1;

	if (dir == NULL) {
		lb_error_nomem(err, path);
		goto out;
	}
	fd = open(tmp, O_RDONLY | O_CLOEXEC);
	if (fd < 0 || fsync(fd) < 0) {
		write_error(err, path, "syncing the temporary file", errno);
		if (fd >= 0)
			close(fd);
		goto out;
	}
	close(fd);
	if (rename(tmp, path) < 0) {
		write_error(err, path, "renaming the temporary file into place",
			    errno);
		goto out;
	}
	rc = sync_dir(dir, path, err);
	free(dir);
	return rc;
out:
	unlink(tmp);
	free(dir);
	return rc;
}

int
lb_file_write_atomic(const char *path, const void *buf, size_t len,
		     lb_error *err)
{
	const char *slash, *base;
	char *dir = NULL, *tmp = NULL;
	size_t plen, dlen, tlen;
	struct stat st;
	mode_t mode = 0644;
	int fd = -1, n;

	plen = strlen(path);
	slash = strrchr(path, '/');
	base = slash ? slash + 1 : path;
	if (*base == '\0')
		return lb_error_set(err, LB_EINVAL, NULL,
				    "cannot write '%s': not a file name", path);
	dlen = slash == NULL ? 1 : slash == path ? 1 : (size_t)(slash - path);
	dir = malloc(dlen + 1);
	tlen = plen + 16;	/* "/." + ".XXXXXX" + NUL, and "./" */
	tmp = malloc(tlen);
	if (dir == NULL || tmp == NULL) {
		lb_error_nomem(err, path);
		goto fail;
	}
	if (slash == NULL)
		memcpy(dir, ".", 2);
	else {
		memcpy(dir, slash == path ? "/" : path, dlen);
		dir[dlen] = '\0';
	}
	n = snprintf(tmp, tlen, "%s%s.%s.XXXXXX", dir,
		     dir[dlen - 1] == '/' ? "" : "/", base);
	if (n < 0 || (size_t)n >= tlen) {
		lb_error_set(err, LB_EINTERNAL, NULL,
			     "temporary name for %s does not fit", path);
		goto fail;
	}
	/* An existing file keeps its permissions; a new one gets the usual
	 * 0644 rather than mkstemp's 0600 (the umask cannot be read without
	 * changing it, which is not thread-safe). */
	if (stat(path, &st) == 0 && S_ISREG(st.st_mode))
		mode = st.st_mode & 07777;

	fd = mkstemp(tmp);
	if (fd < 0) {
		write_error(err, path, "creating the temporary file", errno);
		tmp[0] = '\0';	/* nothing to remove */
		goto fail;
	}
	(void)fcntl(fd, F_SETFD, FD_CLOEXEC);
	if (fchmod(fd, mode) < 0 || write_all(fd, buf, len) < 0) {
		write_error(err, path, "writing the temporary file", errno);
		goto fail;
	}
	if (fsync(fd) < 0) {
		write_error(err, path, "syncing the temporary file", errno);
		goto fail;
	}
	n = close(fd);
	fd = -1;
	if (n < 0) {
		write_error(err, path, "closing the temporary file", errno);
		goto fail;
	}
	if (rename(tmp, path) < 0) {
		write_error(err, path, "renaming the temporary file into place",
			    errno);
		goto fail;
	}
	tmp[0] = '\0';
	if (sync_dir(dir, path, err) < 0)
		goto fail;
	free(dir);
	free(tmp);
	return 0;
fail:
	if (fd >= 0)
		close(fd);
	if (tmp != NULL && tmp[0] != '\0')
		unlink(tmp);
	free(dir);
	free(tmp);
	return -1;
}

/* mkdir of one level of `dir` (`path`, a prefix of it, or all of it) that
 * accepts an existing folder. */
static int
mkdir_one(const char *path, const char *dir, mode_t mode, const char *role,
	  lb_error *err)
{
	struct stat st;
	char buf[128];
	int e;

	if (mkdir(path, mode) == 0)
		return 0;
	e = errno;
	if (e == EEXIST && stat(path, &st) == 0 && S_ISDIR(st.st_mode))
		return 0;
	if (e == EEXIST)
		e = ENOTDIR;	/* a file where a folder should be */
	if (role == NULL)
		return io_error(err, "create folder", path, e);
	return lb_error_set(err, errno_code(e), NULL,
			    "cannot create %s '%s': %s%s%s", role, dir,
			    lb_strerror(e, buf, sizeof buf),
			    strcmp(path, dir) ? " at " : "",
			    strcmp(path, dir) ? path : "");
}

int
lb_file_mkdir_p(const char *dir, mode_t mode, const char *role, lb_error *err)
{
	char *p = strdup(dir);
	int rc = 0;

	if (p == NULL)
		return lb_error_nomem(err, "path");
	for (char *s = p + 1; *s != '\0' && rc == 0; s++) {
		if (*s != '/' || s[-1] == '/')
			continue;
		*s = '\0';
		rc = mkdir_one(p, dir, mode, role, err);
		*s = '/';
	}
	if (rc == 0)
		rc = mkdir_one(p, dir, mode, role, err);
	free(p);
	return rc;
}
