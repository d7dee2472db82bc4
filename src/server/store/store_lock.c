/* One daemon per state dir: an exclusive flock(2) on STATE/lock, taken
 * when the daemon opens its store, before anything in the dir changes
 * (the trash, the temporary files, recovery), and held until the store
 * is freed. The file holds the holder's pid, written once the lock is
 * held; it is only information: the kernel lets the lock go with the
 * process, so a daemon killed with -9 leaves a file that blocks nobody.
 * The descriptor is O_CLOEXEC: no child process inherits the lock. The
 * Slurm nodes (the litblit CLI) never take it. */
#include <config.h>

#include "server/store/store_int.h"
#include "server/store/store_lock.h"

#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

/* The pid written in the lock file, 0 when there is none (yet) or it
 * cannot be read. */
static long
holder_pid(int fd)
{
	char buf[32];
	ssize_t n = pread(fd, buf, sizeof buf - 1, 0);
	char *end;
	long pid;

	if (n <= 0)
		return 0;
	buf[n] = '\0';
	errno = 0;
	pid = strtol(buf, &end, 10);
	return errno == 0 && end != buf && pid > 0 ? pid : 0;
}

int
lbd_store_lock_take(lbd_store *s, int *busy, lb_error *err)
{
	char path[PATH_MAX], text[32];
	int wfd, fd, n, rc, e;

	*busy = 0;
	if (lbd_store_fmt_path(path, sizeof path, "%s/" LBD_STORE_LOCK_FILE,
			       s->dir) < 0)
		return lb_error_set(err, LB_EINVAL, NULL,
				    "state dir path is too long: %s", s->dir);
	wfd = open(path, O_RDWR | O_CREAT | O_CLOEXEC | O_NOFOLLOW, 0644);
	if (wfd < 0)
		return lb_error_set(err, LB_EIO, NULL, "cannot open %s: %s", path,
				    LB_STRERROR(errno));
	/* The lock is held on a read-only descriptor where the filesystem
	 * allows it, so that no file stays open for writing while the
	 * daemon runs (a remount read-only, which a full or failing disk
	 * may get, is not refused as busy); NFS emulates flock with a
	 * write lock, which needs the writable one. */
	fd = open(path, O_RDONLY | O_CLOEXEC | O_NOFOLLOW);
	rc = fd >= 0 ? flock(fd, LOCK_EX | LOCK_NB) : -1;
	e = errno;
	if (fd >= 0 && rc < 0 && e == EBADF) {
		close(fd);
		fd = -1;
	}
	if (fd < 0) {
		fd = wfd;
		wfd = -1;
		rc = flock(fd, LOCK_EX | LOCK_NB);
		e = errno;
	}
	if (rc < 0)
		goto refused;
	/* the pid is information only: a disk too full for it leaves the
	 * file empty (a second daemon's message then names no pid), and
	 * the daemon starts, as it would without it */
	n = snprintf(text, sizeof text, "%ld\n", (long)getpid());
	{
		int w = wfd >= 0 ? wfd : fd;

		if (ftruncate(w, 0) == 0 && n > 0 && n < (int)sizeof text)
			(void)!pwrite(w, text, (size_t)n, 0);
	}
	if (wfd >= 0)
		close(wfd);
	s->lock_fd = fd;
	return 0;
refused:
	{
		long pid;

		if (wfd >= 0)
			close(wfd);
		if (e != EWOULDBLOCK) {
			close(fd);
			return lb_error_set(err, LB_EIO, NULL, "cannot lock %s: %s",
					    path, LB_STRERROR(e));
		}
		/* the holder writes its pid right after it has the lock */
		pid = holder_pid(fd);
		for (int i = 0; pid == 0 && i < 10; i++) {
			usleep(20000);
			pid = holder_pid(fd);
		}
		close(fd);
		*busy = 1;
		if (pid > 0)
			return lb_error_set(err, LB_EIO, NULL,
					    "state dir %s is in use by another litblitd (pid %ld, %s); stop it or use another --state-dir",
					    s->dir, pid, path);
		return lb_error_set(err, LB_EIO, NULL,
				    "state dir %s is in use by another litblitd (%s is locked); stop it or use another --state-dir",
				    s->dir, path);
	}
}

void
lbd_store_lock_release(lbd_store *s)
{
	/* the file stays: removing it would let a third daemon lock a new
	 * file while a second one waits on the old */
	if (s->lock_fd >= 0)
		close(s->lock_fd);
	s->lock_fd = -1;
}
