/* Polling a caller's stop request (cancel.h). */
#include "core/cancel.h"

#include "core/clock.h"

int
lb_cancel_timed_out(const lb_cancel *c)
{
	if (c == NULL || c->deadline <= 0.0)
		return 0;
	if (c->flag != NULL && atomic_load_explicit(c->flag, memory_order_relaxed))
		return 0;
	return lb_clock_mono() >= c->deadline;
}

int
lb_cancel_check(const lb_cancel *c, lb_error *err)
{
	if (c == NULL)
		return 0;
	if (c->flag != NULL && atomic_load_explicit(c->flag, memory_order_relaxed))
		return lb_error_set(err, LB_ECANCELED, NULL, "canceled");
	if (c->deadline > 0.0 && lb_clock_mono() >= c->deadline)
		return lb_error_set(err, LB_ECANCELED, NULL, "past its deadline");
	return 0;
}
