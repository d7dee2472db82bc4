/* The state dir's budget (sched_room.c): room made within
 * max_store_bytes, in step with the submissions' asset checks (gc_mu);
 * lbd_sched_make_room (sched.h) takes gc_mu itself. */
#ifndef LBD_SCHED_ROOM_H
#define LBD_SCHED_ROOM_H

#include "server/sched/sched_types.h"

/* lbd_store_make_room with gc_mu held (the caller's); logs evictions. */
int lbd_sched_make_room_locked(lbd_sched *s, uint64_t bytes, lb_error *err);

#endif
