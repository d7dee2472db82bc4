/* The daemon's log: one line per event to stderr (journald) or to
 * log_file, reopened on SIGHUP, and the timestamps its documents carry. */
#define _GNU_SOURCE 1	/* dup3 */
#include <config.h>

#include "server/log.h"

#include "core/utf8.h"

#include <errno.h>
#include <fcntl.h>
#include <stdarg.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

/* The log file's descriptor, -1 (stderr) until lbd_log_file first opens
 * it. A reopen puts the new file in the same descriptor (dup3), so a
 * thread writing a line never holds a descriptor that is closed or,
 * worse, reused for another file. */
static int log_fd = -1;

/* 1 when stderr is systemd's journal, which stamps every line itself */
static int
stderr_is_journal(void)
{
	static int cached = -1;
	const char *js;
	unsigned long long dev, ino;
	struct stat st;
	int v = 0;

	if (__atomic_load_n(&cached, __ATOMIC_RELAXED) >= 0)
		return cached;
	js = getenv("JOURNAL_STREAM");
	if (js != NULL && sscanf(js, "%llu:%llu", &dev, &ino) == 2 &&
	    fstat(STDERR_FILENO, &st) == 0 &&
	    (unsigned long long)st.st_dev == dev &&
	    (unsigned long long)st.st_ino == ino)
		v = 1;
	__atomic_store_n(&cached, v, __ATOMIC_RELAXED);
	return v;
}

static void
vlog(const char *fmt, va_list ap) __attribute__((format(printf, 1, 0)));

static void
vlog(const char *fmt, va_list ap)
{
	char line[2048], msg[2048];
	size_t n = 0, i, start;
	int k;
	struct timespec ts;
	struct tm tm;
	ssize_t w;
	int fd;

	k = snprintf(line, sizeof line, "litblitd: ");
	n = (size_t)k;
	fd = __atomic_load_n(&log_fd, __ATOMIC_ACQUIRE);
	if (fd >= 0 || !stderr_is_journal()) {
		clock_gettime(CLOCK_REALTIME, &ts);
		gmtime_r(&ts.tv_sec, &tm);
		n += strftime(line + n, sizeof line - n, "%Y-%m-%dT%H:%M:%S", &tm);
		k = snprintf(line + n, sizeof line - n, ".%03ldZ ",
			     ts.tv_nsec / 1000000);
		if (k > 0 && (size_t)k < sizeof line - n)
			n += (size_t)k;
	}
	start = n;
	/* the message as valid UTF-8, cut between characters, with room for
	 * the newline: no raw bytes of a client's or a file's in the journal */
	k = vsnprintf(msg, sizeof msg, fmt, ap);
	if (k < 0)
		k = 0;
	n += lb_utf8_clean(line + n, sizeof line - n - 1, msg,
			   (size_t)k < sizeof msg ? (size_t)k :
			   lb_utf8_cut(msg, sizeof msg - 1));
	while (n > start && (line[n - 1] == '\n' || line[n - 1] == '\r'))
		n--;
	/* one line per call, whatever the message carries (paths, names) */
	for (i = start; i < n; i++)
		if ((unsigned char)line[i] < 0x20 || line[i] == 0x7f)
			line[i] = '?';
	line[n++] = '\n';
	/* one write: lines of concurrent threads do not interleave */
	do
		w = write(fd >= 0 ? fd : STDERR_FILENO, line, n);
	while (w < 0 && errno == EINTR);
}

void
lbd_log(const char *fmt, ...)
{
	va_list ap;
	int saved = errno;	/* callers may log between a failure and errno */

	va_start(ap, fmt);
	vlog(fmt, ap);
	va_end(ap);
	errno = saved;
}

int
lbd_log_file(const char *path, lb_error *err)
{
	int fd, cur, fl;

	/* O_NONBLOCK: a FIFO nobody reads would block the open for ever
	 * (it fails at once instead); writes block again as usual below */
	fd = open(path, O_WRONLY | O_APPEND | O_CREAT | O_CLOEXEC | O_NOCTTY |
		  O_NONBLOCK, 0640);
	if (fd < 0)
		return lb_error_set(err, LB_EIO, "log_file", "log_file: %s: %s",
				    path, LB_STRERROR(errno));
	if ((fl = fcntl(fd, F_GETFL)) < 0 ||
	    fcntl(fd, F_SETFL, fl & ~O_NONBLOCK) < 0) {
		lb_error_set(err, LB_EIO, "log_file", "log_file: %s: %s", path,
			     LB_STRERROR(errno));
		close(fd);
		return -1;
	}
	cur = __atomic_load_n(&log_fd, __ATOMIC_ACQUIRE);
	if (cur < 0) {
		__atomic_store_n(&log_fd, fd, __ATOMIC_RELEASE);
		return 0;
	}
	/* atomic in the kernel: a write lands in the old file or the new */
	if (dup3(fd, cur, O_CLOEXEC) < 0) {
		lb_error_set(err, LB_EIO, "log_file", "log_file: %s: %s", path,
			     LB_STRERROR(errno));
		close(fd);
		return -1;
	}
	close(fd);
	return 0;
}

void
lbd_rfc3339(double t, char *buf, size_t cap)
{
	time_t s = (time_t)floor(t);
	struct tm tm;

	if (cap == 0)
		return;
	if (gmtime_r(&s, &tm) == NULL ||
	    strftime(buf, cap, "%Y-%m-%dT%H:%M:%SZ", &tm) == 0)
		buf[0] = '\0';
}
