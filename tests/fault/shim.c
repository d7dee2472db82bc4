/* Fault injection for litblitd's tests, loaded with LD_PRELOAD: real
 * failures inside a running daemon, armed by the test while it runs.
 *
 *   LBSHIM_ALLOC_CTL=FILE   the next K large allocations (malloc, calloc,
 *                           realloc of at least LBSHIM_ALLOC_MIN bytes,
 *                           default 1 MiB: image and PNG buffers, not
 *                           strings) fail with ENOMEM
 *   LBSHIM_WRITE_CTL=FILE   the next K write()s to a file whose path
 *                           contains LBSHIM_WRITE_MATCH (default "/.frame_",
 *                           the temporary file of a frame being written)
 *                           fail with EIO
 *
 * FILE holds "K", or "K TEXT" to count only files whose path contains
 * TEXT (one job's folder); it is written back with K decremented. A
 * missing or empty FILE, or K = 0, arms nothing. Each injected
 * failure is logged to stderr as "lbshim: ...". The control file is read
 * with plain system calls under a lock: no allocation, no stdio, so the
 * shim can run inside malloc. Built by tests/fault/fault.mk. */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/syscall.h>
#include <sys/types.h>
#include <unistd.h>

/* glibc's own entry points: interposing without dlsym, which allocates */
extern void *__libc_malloc(size_t n);
extern void *__libc_calloc(size_t n, size_t m);
extern void *__libc_realloc(void *p, size_t n);

static pthread_mutex_t lock = PTHREAD_MUTEX_INITIALIZER;

static void
say(const char *what, const char *path, size_t n)
{
	char buf[512];
	int k = path != NULL
		? snprintf(buf, sizeof buf, "lbshim: failing a %s to %s (EIO)\n",
			   what, path)
		: snprintf(buf, sizeof buf, "lbshim: failing %s of %zu bytes (ENOMEM)\n",
			   what, n);

	if (k > 0)
		(void)syscall(SYS_write, 2, buf, (size_t)k < sizeof buf ?
			      (size_t)k : sizeof buf - 1);
}

/* Take one from the count in the control file `path`: "K" or "K TEXT",
 * where TEXT must occur in `subject` (a file's path) for the count to
 * apply. 1 when one was taken. */
static int
take(const char *path, const char *subject)
{
	char buf[512], *text;
	long k = 0;
	ssize_t n;
	int fd, hit = 0;

	if (path == NULL || path[0] == '\0')
		return 0;
	pthread_mutex_lock(&lock);
	fd = (int)syscall(SYS_openat, AT_FDCWD, path, O_RDWR | O_CLOEXEC);
	if (fd < 0)
		goto out;
	n = syscall(SYS_read, fd, buf, sizeof buf - 1);
	if (n > 0) {
		buf[n] = '\0';
		k = strtol(buf, &text, 10);
		text += strspn(text, " \t");
		text[strcspn(text, "\r\n")] = '\0';
		if (text[0] != '\0' && (subject == NULL || !strstr(subject, text)))
			k = 0;
	}
	if (k > 0) {
		char out[sizeof buf + 32];
		int len = snprintf(out, sizeof out, "%ld %s\n", k - 1, text);

		if (len > 0 && (size_t)len < sizeof out) {
			(void)syscall(SYS_ftruncate, fd, 0);
			(void)syscall(SYS_pwrite64, fd, out, (size_t)len, 0);
		}
		hit = 1;
	}
	(void)syscall(SYS_close, fd);
out:
	pthread_mutex_unlock(&lock);
	return hit;
}

/* LBSHIM_ALLOC_MIN, read once (getenv does not allocate). */
static size_t
alloc_min(void)
{
	static size_t min;
	size_t v = __atomic_load_n(&min, __ATOMIC_RELAXED);

	if (v == 0) {
		const char *e = getenv("LBSHIM_ALLOC_MIN");

		v = e != NULL && e[0] != '\0' ? (size_t)strtoull(e, NULL, 10)
					      : (size_t)1 << 20;
		if (v == 0)
			v = 1;
		__atomic_store_n(&min, v, __ATOMIC_RELAXED);
	}
	return v;
}

static int
fail_alloc(size_t n)
{
	static __thread int inside;
	int hit;

	if (n < alloc_min() || inside)
		return 0;
	inside = 1;
	hit = take(getenv("LBSHIM_ALLOC_CTL"), NULL);
	if (hit)
		say("an allocation", NULL, n);
	inside = 0;
	return hit;
}

void *
malloc(size_t n)
{
	if (fail_alloc(n)) {
		errno = ENOMEM;
		return NULL;
	}
	return __libc_malloc(n);
}

void *
calloc(size_t n, size_t m)
{
	if (m != 0 && n <= (size_t)-1 / m && fail_alloc(n * m)) {
		errno = ENOMEM;
		return NULL;
	}
	return __libc_calloc(n, m);
}

void *
realloc(void *p, size_t n)
{
	if (fail_alloc(n)) {
		errno = ENOMEM;
		return NULL;
	}
	return __libc_realloc(p, n);
}

/* 1 when fd is a file whose path holds the match string. */
static int
fd_matches(int fd, char *path, size_t cap)
{
	const char *m = getenv("LBSHIM_WRITE_MATCH");
	char link[64];
	ssize_t n;

	if (m == NULL || m[0] == '\0')
		m = "/.frame_";
	snprintf(link, sizeof link, "/proc/self/fd/%d", fd);
	n = syscall(SYS_readlinkat, AT_FDCWD, link, path, cap - 1);
	if (n <= 0)
		return 0;
	path[n] = '\0';
	return strstr(path, m) != NULL;
}

ssize_t
write(int fd, const void *buf, size_t n)
{
	const char *ctl = getenv("LBSHIM_WRITE_CTL");
	char path[4096];

	if (ctl != NULL && ctl[0] != '\0' && fd > 2 &&
	    fd_matches(fd, path, sizeof path) && take(ctl, path)) {
		say("write", path, 0);
		errno = EIO;
		return -1;
	}
	return syscall(SYS_write, fd, buf, n);
}
