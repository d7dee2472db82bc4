/* The daemon's log and time stamps, used by every part of litblitd. */
#ifndef LBD_LOG_H
#define LBD_LOG_H

#include <stddef.h>

#include "core/error.h"

/* One line to stderr (journald), prefixed "litblitd: " (and a UTC time
 * stamp when stderr is not the journal, which stamps lines itself),
 * valid UTF-8 (a stray byte as \xNN, core/utf8.h: lb_utf8_clean), cut
 * between characters when long, control characters replaced;
 * thread-safe, errno kept. */
void lbd_log(const char *fmt, ...) __attribute__((format(printf, 1, 2)));

/* Send lbd_log's lines to the file `path` from now on (log_file),
 * appended to and created 0640 when missing, every line time-stamped; a
 * second call opens `path` again in place of the file open (SIGHUP, after
 * logrotate renamed it), safely while other threads log. 0, or -1 with
 * err ("log_file: PATH: reason") and the log where it was. Call from one
 * thread at a time. */
int lbd_log_file(const char *path, lb_error *err);

/* Format a CLOCK_REALTIME time as RFC 3339 UTC ("2026-12-13T14:05:09Z")
 * into buf (at least 32 bytes). */
void lbd_rfc3339(double t, char *buf, size_t cap);

#endif
