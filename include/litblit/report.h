/* What a call came to: a status, a message that names the problem, the
 * setting it is about, and the warnings collected on the way. */
#ifndef LITBLIT_REPORT_H
#define LITBLIT_REPORT_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

/* The outcome of a call. The values are stable. */
typedef enum lb_status {
	LB_STATUS_OK = 0,
	LB_STATUS_INVALID = 1,	/* a bad argument or setting */
	LB_STATUS_NOMEM = 2,	/* out of memory */
	LB_STATUS_LIMIT = 3,	/* an input over a size limit */
	LB_STATUS_FORMAT = 4,	/* a file that is not what it should be */
	LB_STATUS_IO = 5,	/* a file that cannot be read or written */
	LB_STATUS_CANCELED = 6,	/* stopped before it finished */
	LB_STATUS_INTERNAL = 7,	/* a bug in litblit: please report it */
	LB_STATUS_NOSPACE = 8	/* a write found no room (disk full) */
} lb_status;

/* A stable lowercase name of a status ("ok", "invalid", "limit", ...);
 * "unknown" for a value that is none of them. */
const char *lb_status_name(lb_status status);

/* A report: give one to each call (or NULL, to learn only the status or
 * NULL the call returns). A call that fails sets the report's status
 * and message; a call that succeeds leaves them as they were, so one
 * report can follow a series of calls and say what the first failure
 * was. Warnings (an input that looks wrong but renders) are added by
 * any call and kept until lb_report_clear. */
typedef struct lb_report lb_report;

/* A new, empty report (status LB_STATUS_OK); NULL when out of memory. */
lb_report *lb_report_new(void);

/* Free the report; NULL is a no-op. */
void lb_report_free(lb_report *report);

/* Empty the report: status OK, no message, no warnings. */
void lb_report_clear(lb_report *report);

/* The status of the first failure since the report was made or cleared,
 * LB_STATUS_OK if none. */
lb_status lb_report_status(const lb_report *report);

/* The message of that failure, naming the problem and, where there is
 * one, the file and the setting ("params.k: must be an integer in
 * 1..4096"; "paint.png: not a PNG file (bad signature)"); "" if none.
 * Valid UTF-8. */
const char *lb_report_message(const lb_report *report);

/* The job-document key of the setting the failure is about
 * ("params.k", "normals[3]"), "" when it is about none. */
const char *lb_report_field(const lb_report *report);

/* How many warnings the report holds. */
size_t lb_report_warning_count(const lb_report *report);

/* Warning i (0-based, in the order they came), as one line naming the
 * input ("normals.png: most normals face away from the viewer: ...");
 * NULL when there is no warning i. */
const char *lb_report_warning(const lb_report *report, size_t i);

#ifdef __cplusplus
}
#endif

#endif
