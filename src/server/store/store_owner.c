/* Who uploaded each asset: STATE/owners/<64 hex>, one client name a line
 * ("token:<12 hex>"), appended to when a client first stores or uses the
 * bytes. An asset stays content-addressed (one file whatever the number
 * of uploaders); the owners file is what lets a token read it back. */
#include <config.h>

#include "server/store/store.h"
#include "server/store/store_int.h"
#include "server/store/store_owner.h"

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

/* An owners file holds at most one line per token of the tokens file
 * (1024 of about 20 bytes); anything far larger is not ours. */
#define OWNERS_MAX ((size_t)256 << 10)
#define OWNER_NAME_MAX 128

static int
owners_path(const lbd_store *s, const char *id, char *path, size_t cap)
{
	if (!lbd_store_asset_id_ok(id))
		return -1;
	return lbd_store_fmt_path(path, cap, "%s/%s", s->owners,
				  id + ASSET_PREFIX_LEN);
}

static int
owner_ok(const char *owner)
{
	size_t n = owner != NULL ? strlen(owner) : 0;

	return n > 0 && n < OWNER_NAME_MAX && strchr(owner, '\n') == NULL;
}

/* 1 if `owner` is a complete line of the file at path, 0 if not (or no
 * file), -1 when it cannot be read. A last line without its newline (a
 * write a crash cut short) does not count. */
static int
owners_has(const char *path, const char *owner)
{
	size_t n = strlen(owner), len = 0;
	struct stat st;
	char *buf;
	ssize_t got;
	int fd, found = 0;

	fd = open(path, O_RDONLY | O_CLOEXEC | O_NOFOLLOW | O_NONBLOCK);
	if (fd < 0)
		return errno == ENOENT ? 0 : -1;
	if (fstat(fd, &st) != 0 || !S_ISREG(st.st_mode) ||
	    (uintmax_t)st.st_size > OWNERS_MAX) {
		close(fd);
		return -1;
	}
	buf = malloc((size_t)st.st_size + 1);
	if (buf == NULL) {
		close(fd);
		return -1;
	}
	while (len < (size_t)st.st_size &&
	       (got = read(fd, buf + len, (size_t)st.st_size - len)) > 0)
		len += (size_t)got;
	close(fd);
	for (size_t i = 0; i < len && !found; ) {
		char *nl = memchr(buf + i, '\n', len - i);

		if (nl == NULL)
			break;
		found = (size_t)(nl - (buf + i)) == n &&
			memcmp(buf + i, owner, n) == 0;
		i = (size_t)(nl - buf) + 1;
	}
	free(buf);
	return found;
}

int
lbd_store_asset_owned(const lbd_store *s, const char *id, const char *owner)
{
	char path[PATH_MAX];

	if (!owner_ok(owner) || owners_path(s, id, path, sizeof path) < 0)
		return 0;
	return owners_has(path, owner) == 1;
}

int
lbd_store_asset_own(lbd_store *s, const char *id, const char *owner,
		    lb_error *err)
{
	char path[PATH_MAX], line[OWNER_NAME_MAX + 1];
	int fd, n, has;
	char ebuf[128];

	if (!owner_ok(owner))
		return lb_error_set(err, LB_EINVAL, NULL,
				    "asset owner: not a client name");
	if (owners_path(s, id, path, sizeof path) < 0)
		return lb_error_set(err, LB_EINVAL, NULL,
				    "asset owner: bad asset id \"%.80s\"", id);
	if ((has = owners_has(path, owner)) == 1)
		return 0;
	if (has < 0)
		return lb_error_set(err, LB_EIO, NULL,
				    "cannot read the owners of %s (%s): not a small regular file or unreadable",
				    id, path);
	n = snprintf(line, sizeof line, "%s\n", owner);
	if (n < 0 || (size_t)n >= sizeof line)
		return lb_error_set(err, LB_EINVAL, NULL,
				    "asset owner: name too long");
	/* one write of a short line with O_APPEND: concurrent owners never
	 * interleave; a line a crash cut short is ignored by owners_has */
	fd = open(path, O_WRONLY | O_APPEND | O_CREAT | O_CLOEXEC | O_NOFOLLOW,
		  0644);
	if (fd < 0)
		return lb_error_set(err, errno == ENOSPC || errno == EDQUOT ?
				    LB_ENOSPACE : LB_EIO, NULL,
				    "cannot record the owner of %s in %s: %s",
				    id, path, lb_strerror(errno, ebuf, sizeof ebuf));
	if (write(fd, line, (size_t)n) != n || fsync(fd) != 0) {
		int e = errno;

		close(fd);
		return lb_error_set(err, e == ENOSPC || e == EDQUOT ?
				    LB_ENOSPACE : LB_EIO, NULL,
				    "cannot record the owner of %s in %s: %s",
				    id, path, lb_strerror(e, ebuf, sizeof ebuf));
	}
	close(fd);
	lbd_store_count(s, (uint64_t)n);
	return 0;
}

void
lbd_store_owners_drop(lbd_store *s, const char *hex)
{
	char path[PATH_MAX];
	struct stat st;

	if (lbd_store_fmt_path(path, sizeof path, "%s/%s", s->owners, hex) < 0 ||
	    lstat(path, &st) != 0 || !S_ISREG(st.st_mode))
		return;
	if (unlink(path) == 0)
		lbd_store_uncount(s, (uint64_t)st.st_size);
}

int
lbd_store_owners_sweep(lbd_store *s, int min_age_s)
{
	DIR *d = opendir(s->owners);
	struct dirent *de;
	time_t now = time(NULL);
	int removed = 0;

	if (d == NULL)
		return 0;
	while ((de = readdir(d)) != NULL) {
		char asset[PATH_MAX], p[PATH_MAX];
		struct stat st;

		if (strlen(de->d_name) != HEX_LEN ||
		    !lbd_store_hex_ok(de->d_name, HEX_LEN) ||
		    lbd_store_asset_file(s, de->d_name, asset, sizeof asset) < 0 ||
		    lstat(asset, &st) == 0 || errno != ENOENT ||
		    lbd_store_fmt_path(p, sizeof p, "%s/%s", s->owners,
				       de->d_name) < 0 ||
		    lstat(p, &st) != 0 || !S_ISREG(st.st_mode) ||
		    now - st.st_mtime < min_age_s)
			continue;
		if (unlink(p) == 0) {
			lbd_store_uncount(s, (uint64_t)st.st_size);
			removed++;
		}
	}
	closedir(d);
	return removed;
}
