/* The daemon's log: one line per event to stderr (journald), and
 * libmicrohttpd's own messages routed into it. */
#include <config.h>

#include "server/http_int.h"

#include <errno.h>
#include <math.h>
#include <netdb.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "server/api.h"
#include "server/auth.h"

/* ---- log ---------------------------------------------------------------- */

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
	char line[2048];
	size_t n = 0, i, start;
	int k;
	struct timespec ts;
	struct tm tm;
	ssize_t w;

	k = snprintf(line, sizeof line, "litblitd: ");
	n = (size_t)k;
	if (!stderr_is_journal()) {
		clock_gettime(CLOCK_REALTIME, &ts);
		gmtime_r(&ts.tv_sec, &tm);
		n += strftime(line + n, sizeof line - n, "%Y-%m-%dT%H:%M:%S", &tm);
		k = snprintf(line + n, sizeof line - n, ".%03ldZ ",
			     ts.tv_nsec / 1000000);
		if (k > 0 && (size_t)k < sizeof line - n)
			n += (size_t)k;
	}
	start = n;
	k = vsnprintf(line + n, sizeof line - n - 1, fmt, ap);
	if (k < 0)
		k = 0;
	n += (size_t)k < sizeof line - n - 1 ? (size_t)k : sizeof line - n - 2;
	while (n > start && (line[n - 1] == '\n' || line[n - 1] == '\r'))
		n--;
	/* one line per call, whatever the message carries (paths, names) */
	for (i = start; i < n; i++)
		if ((unsigned char)line[i] < 0x20 || line[i] == 0x7f)
			line[i] = '?';
	line[n++] = '\n';
	/* one write: lines of concurrent threads do not interleave */
	do
		w = write(STDERR_FILENO, line, n);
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

/* MHD's own messages (bind failures, protocol errors) go to the same log;
 * the last one of the starting thread is kept for lbd_http_start's error. */
_Thread_local char lbd_http_mhd_last[LBD_HTTP_MHD_MSG];


void
lbd_http_mhd_logger(void *cls, const char *fm, va_list ap)
{
	va_list aq;
	size_t n;

	(void)cls;
	va_copy(aq, ap);
	if (vsnprintf(lbd_http_mhd_last, sizeof lbd_http_mhd_last, fm, aq) < 0)
		lbd_http_mhd_last[0] = '\0';
	va_end(aq);
	n = strlen(lbd_http_mhd_last);
	while (n > 0 && (lbd_http_mhd_last[n - 1] == '\n' || lbd_http_mhd_last[n - 1] == '.'))
		lbd_http_mhd_last[--n] = '\0';
	lbd_log("libmicrohttpd: %s", lbd_http_mhd_last);
}

/* MHD's fatal errors: logged, then the process ends without a core dump
 * (the state on disk is consistent at every moment). */
void
lbd_http_mhd_panic(void *cls, const char *file, unsigned int line, const char *reason)
{
	(void)cls;
	lbd_log("libmicrohttpd fatal error at %s:%u: %s", file != NULL ? file : "?",
		line, reason != NULL ? reason : "");
	_exit(1);
}
