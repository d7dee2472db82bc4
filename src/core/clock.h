/* Seconds as doubles, for timings (monotonic) and timestamps (wall clock).
 * Reading a clock is the only outside fact the core takes in: the times a
 * frame reports, never its pixels. */
#ifndef LB_CLOCK_H
#define LB_CLOCK_H

#include <time.h>

static inline double
lb_clock_mono(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

static inline double
lb_clock_real(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_REALTIME, &ts);
	return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

#endif
