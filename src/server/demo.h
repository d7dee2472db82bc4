/* `litblitd --demo`: the built-in sample job, submitted at start so a new
 * user sees the service render something straight away. */
#ifndef LBD_DEMO_H
#define LBD_DEMO_H

#include "core/error.h"
#include "server/sched/sched.h"
#include "server/store/store.h"

/* Generate the built-in sample (core/sample.h), store its exemplar and
 * normal map as assets and submit the sample job. id receives the job's
 * id. 0, or -1 with err. */
int lbd_demo_submit(lbd_store *store, lbd_sched *sched,
		    char id[LBD_JOB_ID_LEN + 1], lb_error *err);

#endif
