/* fz_fail and the temporary folders of the fuzz harnesses. */
#include <config.h>

#include "fuzz.h"
#include "fuzz_util.h"

#include "core/error.h"
#include "core/guide.h"
#include "../rm_rf.h"

#include <dirent.h>
#include <math.h>
#include <limits.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#define MAX_DIRS 8

static char dirs[MAX_DIRS][PATH_MAX];
static int ndirs;

/* The sanitizers' report channel: libFuzzer's -close_fd_mask=2 (which the
 * daemon targets use, their daemon logging a line per request) closes
 * stderr but keeps this one. Absent without a sanitizer. */
extern void __sanitizer_report_error_summary(const char *summary)
	__attribute__((weak));

void
fz_fail(const char *fmt, ...)
{
	char msg[1024];
	va_list ap;

	va_start(ap, fmt);
	vsnprintf(msg, sizeof msg, fmt, ap);
	va_end(ap);
	if (__sanitizer_report_error_summary != NULL)
		__sanitizer_report_error_summary(msg);
	fprintf(stderr, "fuzz: %s\n", msg);
	fflush(stderr);
	abort();
}

static void
remove_dirs(void)
{
	for (int i = ndirs - 1; i >= 0; i--)
		tu_rm_rf(dirs[i]);
	ndirs = 0;
}

void
fz_tempdir(const char *what, char *dir, size_t cap)
{
	const char *base = getenv("TMPDIR");
	struct stat st;

	if (stat("/dev/shm", &st) == 0 && S_ISDIR(st.st_mode) &&
	    access("/dev/shm", W_OK | X_OK) == 0)
		base = "/dev/shm";
	else if (base == NULL || base[0] == '\0')
		base = "/tmp";
	if (ndirs == MAX_DIRS ||
	    snprintf(dir, cap, "%s/lb-%s.XXXXXX", base, what) >= (int)cap ||
	    cap > sizeof dirs[0])
		fz_fail("temporary folder name for %s does not fit", what);
	if (mkdtemp(dir) == NULL)
		fz_fail("mkdtemp %s failed", dir);
	if (ndirs == 0)
		atexit(remove_dirs);
	memcpy(dirs[ndirs++], dir, strlen(dir) + 1);
}

void
fz_check_error(const char *what, const lb_error *err)
{
	if (err->code == LB_OK || err->msg[0] == '\0')
		fz_fail("%s failed without an error code and message", what);
	if (err->code == LB_EINTERNAL)
		fz_fail("%s: internal error: %s", what, err->msg);
}

void
fz_check_guide(const lb_guide *g)
{
	size_t npx = (size_t)g->w * g->h, k = 0;

	if (g->nfg > npx)
		fz_fail("guide %dx%d lists %u fg pixels", g->w, g->h, g->nfg);
	for (size_t i = 0; i < npx; i++) {
		const float *n = g->n + 3 * i;
		double len = sqrt((double)n[0] * n[0] + (double)n[1] * n[1] +
				  (double)n[2] * n[2]);

		if (g->alpha[i] > 0.0f) {
			if (!(g->alpha[i] <= 1.0f) || !(fabs(len - 1.0) < 1e-5))
				fz_fail("fg pixel %zu: alpha %g, |n| = %.9g", i,
					(double)g->alpha[i], len);
			if (k >= g->nfg || g->fg[k] != i)
				fz_fail("fg list misses pixel %zu", i);
			k++;
		} else if (g->alpha[i] != 0.0f || len != 0.0) {
			fz_fail("bg pixel %zu: alpha %g, |n| = %g", i,
				(double)g->alpha[i], len);
		}
	}
	if (k != g->nfg)
		fz_fail("fg list has %u entries, %zu fg pixels", g->nfg, k);
}
