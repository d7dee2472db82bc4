/* What every benchmark program here measures with: medians (the machine
 * is shared, so a mean is moved by the runs something else slowed) and
 * CPU clocks (less moved than the wall clock by what else runs). Static
 * inline, for standalone programs that each use a part. */
#ifndef LB_BENCH_STATS_H
#define LB_BENCH_STATS_H

#include <stdlib.h>
#include <time.h>

static inline int
bench_cmp_double(const void *a, const void *b)
{
	double x = *(const double *)a, y = *(const double *)b;

	return (x > y) - (x < y);
}

/* The median of v[0..n) (reordered; 0 for none), and its lowest and
 * highest in *lo and *hi unless NULL. */
static inline double
bench_median(double *v, int n, double *lo, double *hi)
{
	if (n <= 0)
		return 0.0;
	qsort(v, (size_t)n, sizeof(double), bench_cmp_double);
	if (lo != NULL)
		*lo = v[0];
	if (hi != NULL)
		*hi = v[n - 1];
	return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

static inline double
bench_clock(clockid_t id)
{
	struct timespec ts;

	clock_gettime(id, &ts);
	return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* This thread's CPU seconds: one core's work, whatever else runs. */
static inline double
bench_thread_cpu(void)
{
	return bench_clock(CLOCK_THREAD_CPUTIME_ID);
}

/* The process's CPU seconds, over all its threads. */
static inline double
bench_process_cpu(void)
{
	return bench_clock(CLOCK_PROCESS_CPUTIME_ID);
}

#endif
