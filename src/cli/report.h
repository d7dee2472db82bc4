/* What the tool tells its user: errors ("litblit: message" on stderr, an
 * lb_error with its field named as the flag that sets it) and the progress
 * of a render: one "Saved: 'PATH'" line per frame on stdout for farm
 * managers (plain), the same plus the Open Job Description stdout protocol
 * lines "openjd_progress: N" and "openjd_status: TEXT" (openjd), or a
 * redrawn bar on stderr for people (bar), and the closing summary on
 * stderr; and the version line. The progress calls are safe to call from
 * workers. Every file of
 * the CLI reports through here; this file calls none of them. */
#ifndef LB_CLI_REPORT_H
#define LB_CLI_REPORT_H

#include <pthread.h>

#include "core/error.h"

/* Print "litblit: <message>" and a newline on stderr (stdout flushed
 * first, so that progress and errors keep their order). */
void lb_cli_err(const char *fmt, ...) __attribute__((format(printf, 1, 2)));

/* err's message as the CLI shows it: an error whose field the core names
 * by id only (err->field_id, core/error.h) names it as the flag that sets
 * it ("--k: must be at least 1"), or as its job path when no flag does
 * ("guide.position: ..."); other messages name their field already and
 * are err->msg. The text is in buf (cap bytes) or err->msg; when buf is
 * too small, err->msg. */
const char *lb_cli_err_text(const lb_error *err, char *buf, size_t cap);

/* lb_cli_err of lb_cli_err_text(err). */
void lb_cli_err_report(const lb_error *err);

/* Print `litblit --version` on stdout: "litblit 0.1.0", and the
 * library's release when the liblitblit.so loaded is another one's
 * ("litblit 0.1.0 (liblitblit 0.2.0)"). */
void lb_cli_version(void);

typedef enum lb_progress_mode {
	LB_PROGRESS_AUTO = 0,	/* bar when stderr is a terminal, else plain */
	LB_PROGRESS_BAR,
	LB_PROGRESS_PLAIN,
	LB_PROGRESS_NONE,	/* nothing but errors */
	LB_PROGRESS_OPENJD	/* plain, plus openjd_progress/openjd_status */
} lb_progress_mode;

typedef struct lb_progress {
	lb_progress_mode mode;	/* resolved: never AUTO */
	int total;		/* frames in the range */
	int rendered, skipped;
	double t0;
	int bar_len;		/* characters of the bar line on screen */
	pthread_mutex_t lock;
} lb_progress;

/* "auto", "bar", "plain", "none", "openjd"; -1 for anything else. */
int lb_progress_parse(const char *s, lb_progress_mode *out);

/* Start reporting on `total` frames; AUTO is resolved here. OPENJD prints
 * "openjd_status: rendering N frames". */
void lb_progress_start(lb_progress *p, lb_progress_mode mode, int total);

/* A frame was written; `path` is its final layer (or first layer) file.
 * OPENJD follows the Saved line with "openjd_progress: P", P the integer
 * percent (0..100) of the range done, rendered and skipped frames alike. */
void lb_progress_saved(lb_progress *p, const char *path);

/* A frame was already present and valid. */
void lb_progress_skipped(lb_progress *p, const char *path);

/* Finish the bar line (before any error or summary is printed), print the
 * summary on success and release the lock. OPENJD prints "openjd_status:
 * done (...)" on success, "openjd_status: failed" otherwise. */
void lb_progress_end(lb_progress *p, int ok, const char *out_dir);

#endif
