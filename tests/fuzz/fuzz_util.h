/* Helpers of the fuzz harnesses (not of the code under test): temporary
 * folders that are removed at exit, and the check of a refusal. */
#ifndef LB_FUZZ_UTIL_H
#define LB_FUZZ_UTIL_H

#include <stddef.h>

/* Make a fresh folder "<base>/lb-<what>.XXXXXX" in /dev/shm when it is
 * writable (the store fsyncs every file: a RAM disk keeps iterations
 * fast), else in $TMPDIR or /tmp; it is removed with everything in it
 * when the process exits normally. Writes the path into dir (cap bytes);
 * aborts with fz_fail when it cannot. */
void fz_tempdir(const char *what, char *dir, size_t cap);

struct lb_error;
struct lb_guide;

/* A guide keeps its contract: unit normals (to 1e-5) and alpha in (0, 1]
 * on the foreground, zero normal and alpha elsewhere, fg listing exactly
 * the foreground in raster order; fz_fail otherwise. */
void fz_check_guide(const struct lb_guide *g);

/* A refusal must say why, and never be an internal error: fz_fail
 * otherwise, naming `what` (the entry point). */
void fz_check_error(const char *what, const struct lb_error *err);

#endif
