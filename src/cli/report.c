/* Errors, progress lines and the progress bar. Errors go to stderr as
 * "litblit: message". Plain mode prints the Flamenco /
 * Blender-style "Saved: 'PATH'" marker that render-farm managers parse on
 * stdout; openjd mode adds the Open Job Description stdout protocol lines
 * ("openjd_progress: <0..100>", "openjd_status: <text>"), each flushed;
 * the bar and the summary go to stderr so stdout stays parseable. */
#include "config.h"

#include "cli/report.h"

#include <stdarg.h>
#include <stdio.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include <litblit/version.h>

#include "core/clock.h"
#include "io/field.h"

void
lb_cli_err(const char *fmt, ...)
{
	va_list ap;

	fflush(stdout);	/* keep stdout progress and stderr errors in order */
	fputs("litblit: ", stderr);
	va_start(ap, fmt);
	vfprintf(stderr, fmt, ap);
	va_end(ap);
	fputc('\n', stderr);
}

const char *
lb_cli_err_text(const lb_error *err, char *buf, size_t cap)
{
	const lb_param_def *p = lb_field_param(err->field_id);
	const lb_enum_def *e = p == NULL ? lb_field_enum(err->field_id) : NULL;
	const char *flag = p != NULL ? p->flag : e != NULL ? e->flag : NULL;
	const char *path = lb_field_path(err->field_id);
	int r;

	if (err->field_id == 0 || err->field[0] != '\0')
		return err->msg;	/* the message names it */
	if (flag != NULL)
		r = snprintf(buf, cap, "--%s: %s", flag, err->msg);
	else if (path != NULL)
		r = snprintf(buf, cap, "%s: %s", path, err->msg);
	else
		return err->msg;
	return r >= 0 && (size_t)r < cap ? buf : err->msg;
}

void
lb_cli_err_report(const lb_error *err)
{
	char buf[LB_ERROR_MSG_MAX + 64];

	lb_cli_err("%s", lb_cli_err_text(err, buf, sizeof buf));
}

#define BAR_WIDTH 30

static void draw_bar(lb_progress *p);

int
lb_progress_parse(const char *s, lb_progress_mode *out)
{
	static const char *const names[] = {
		"auto", "bar", "plain", "none", "openjd"
	};

	for (int i = 0; i < (int)(sizeof names / sizeof names[0]); i++)
		if (strcmp(s, names[i]) == 0) {
			*out = (lb_progress_mode)i;
			return 0;
		}
	return -1;
}

void
lb_progress_start(lb_progress *p, lb_progress_mode mode, int total)
{
	if (mode == LB_PROGRESS_AUTO)
		mode = isatty(STDERR_FILENO) ? LB_PROGRESS_BAR : LB_PROGRESS_PLAIN;
	p->mode = mode;
	p->total = total;
	p->rendered = 0;
	p->skipped = 0;
	p->bar_len = 0;
	p->t0 = lb_clock_mono();
	pthread_mutex_init(&p->lock, NULL);
	if (mode == LB_PROGRESS_BAR)
		draw_bar(p);	/* the empty bar, before the first frame */
	if (mode == LB_PROGRESS_OPENJD) {
		printf("openjd_status: rendering %d frame%s\n", total,
		       total == 1 ? "" : "s");
		fflush(stdout);
	}
}

/* Redraw the bar; the lock is held. */
static void
draw_bar(lb_progress *p)
{
	char line[160], eta[32];
	int done = p->rendered + p->skipped, fill, n;
	double dt = lb_clock_mono() - p->t0;
	double fps = dt > 0 ? p->rendered / dt : 0;

	fill = p->total > 0 ? (int)((long)BAR_WIDTH * done / p->total) : BAR_WIDTH;
	if (fps > 0 && done < p->total) {
		double s = (p->total - done) / fps;

		snprintf(eta, sizeof eta, "ETA %d:%02d", (int)(s / 60),
			 (int)s % 60);
	} else {
		snprintf(eta, sizeof eta, "%s", done < p->total ? "ETA --:--" : "");
	}
	n = snprintf(line, sizeof line, "[%.*s%*s] %d/%d frames  %.1f fps  %s",
		     fill, "##############################", BAR_WIDTH - fill, "",
		     done, p->total, fps, eta);
	if (n < 0)
		return;
	if (n >= (int)sizeof line)
		n = (int)sizeof line - 1;
	/* pad over the previous, possibly longer, line */
	fprintf(stderr, "\r%s%*s", line, p->bar_len > n ? p->bar_len - n : 0, "");
	fflush(stderr);
	p->bar_len = n;
}

static void
report(lb_progress *p, const char *what, const char *path, int skipped)
{
	pthread_mutex_lock(&p->lock);
	if (skipped)
		p->skipped++;
	else
		p->rendered++;
	if (p->mode == LB_PROGRESS_PLAIN || p->mode == LB_PROGRESS_OPENJD) {
		printf("%s: '%s'%s\n", what, path,
		       skipped ? " (present and valid, not rendered)" : "");
		fflush(stdout);
	}
	if (p->mode == LB_PROGRESS_OPENJD) {
		int done = p->rendered + p->skipped;

		printf("openjd_progress: %d\n", p->total > 0 ?
		       (int)((long)done * 100 / p->total) : 100);
		fflush(stdout);
	} else if (p->mode == LB_PROGRESS_BAR) {
		draw_bar(p);
	}
	pthread_mutex_unlock(&p->lock);
}

void
lb_progress_saved(lb_progress *p, const char *path)
{
	report(p, "Saved", path, 0);
}

void
lb_progress_skipped(lb_progress *p, const char *path)
{
	report(p, "Skipped", path, 1);
}

void
lb_progress_end(lb_progress *p, int ok, const char *out_dir)
{
	double dt = lb_clock_mono() - p->t0;

	if (p->mode == LB_PROGRESS_BAR && p->bar_len > 0)
		fputc('\n', stderr);
	if (p->mode == LB_PROGRESS_OPENJD) {
		if (ok)
			printf("openjd_status: done (%d rendered, %d skipped)\n",
			       p->rendered, p->skipped);
		else
			printf("openjd_status: failed\n");
		fflush(stdout);
	}
	if (ok && p->mode != LB_PROGRESS_NONE) {
		fflush(stdout);
		fprintf(stderr,
			"litblit: %d frame%s rendered, %d skipped in %.2f s (%.1f fps) -> %s\n",
			p->rendered, p->rendered == 1 ? "" : "s", p->skipped, dt,
			dt > 0 ? p->rendered / dt : 0.0, out_dir);
	}
	pthread_mutex_destroy(&p->lock);
}

void
lb_cli_version(void)
{
	if (strcmp(lb_version(), PACKAGE_VERSION) == 0)
		printf("litblit %s\n", PACKAGE_VERSION);
	else
		printf("litblit %s (liblitblit %s)\n", PACKAGE_VERSION, lb_version());
}
