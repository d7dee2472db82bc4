/* The state dir's budget (sched_room.h, sched.h lbd_sched_make_room):
 * room made within max_store_bytes by evicting unreferenced assets, in
 * step with the submissions' asset checks (gc_mu). */
#include "server/sched/sched_room.h"

#include <inttypes.h>

#include "server/log.h"

int
lbd_sched_make_room_locked(lbd_sched *s, uint64_t bytes, lb_error *err)
{
	int evicted = 0, rc;

	rc = lbd_store_make_room(s->store, bytes, &evicted, err);
	if (evicted > 0)
		lbd_log("evicted %d unreferenced assets for max_store_bytes (%" PRIu64 " bytes in use)",
			evicted, lbd_store_used(s->store));
	return rc;
}

int
lbd_sched_make_room(lbd_sched *s, uint64_t bytes, lb_error *err)
{
	int rc;

	if (lbd_store_budget(s->store) == 0)
		return 0;
	pthread_mutex_lock(&s->gc_mu);
	rc = lbd_sched_make_room_locked(s, bytes, err);
	pthread_mutex_unlock(&s->gc_mu);
	return rc;
}
