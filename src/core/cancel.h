/* A caller's way to stop a long computation from outside it: a flag that
 * another thread sets (the job was canceled or deleted) and a deadline on
 * the monotonic clock (the frame's time limit). The method polls it
 * between its stages and between k-means iterations, so a stop takes
 * effect within one stage; what it leaves is freed and the call fails
 * with LB_ECANCELED. NULL, a NULL flag and a zero deadline mean "never". */
#ifndef LB_CANCEL_H
#define LB_CANCEL_H

#include <stdatomic.h>

#include "core/error.h"

typedef struct lb_cancel {
	const atomic_int *flag;	/* nonzero: stop; NULL: none */
	double deadline;	/* lb_clock_mono() seconds; 0: none */
} lb_cancel;

/* 0 to go on; else -1 with an LB_ECANCELED err: "canceled" when the flag
 * is set, "past its deadline" when the clock passed it. */
int lb_cancel_check(const lb_cancel *c, lb_error *err);

/* 1 if the stop came from the deadline, not the flag (for the caller's
 * message); 0 otherwise. */
int lb_cancel_timed_out(const lb_cancel *c);

#endif
