/* Clients and the fair choice of work (sched_fair.c), all with s->mu
 * held. Queued jobs start while fewer than max_running jobs run (max(2,
 * workers): enough that a short job submitted behind a long one starts at
 * once, few enough that prepared plans do not pile up in memory), the
 * client with the fewest running jobs first, and a client with none
 * running may start one even past max_running; workers take frames
 * round-robin across clients, then across a client's running jobs.
 * "Unfinished" jobs (queued or running) count against max_queued_jobs,
 * their frames not yet rendered against their client's
 * max_client_frames. */
#ifndef LBD_SCHED_FAIR_H
#define LBD_SCHED_FAIR_H

#include "server/sched/sched_types.h"

/* lbd_client_get finds or makes the named client and counts a job for
 * it (NULL out of memory); lbd_client_put uncounts one, dropping the
 * client with its last job. */
client *lbd_client_get(lbd_sched *s, const char *name);
void lbd_client_put(lbd_sched *s, client *c);
/* Frames not yet rendered of the client's unfinished jobs. */
long long lbd_client_frames(const lbd_sched *s, const client *c);
/* Those of the named client plus `frames` within max_client_frames: 0,
 * or -1 with lbd_sched_submit's LB_ELIMIT err for it. */
int lbd_client_quota_locked(lbd_sched *s, const char *name, int frames,
			    lb_error *err);
/* The named client's unfinished jobs below its client_share of
 * max_queued_jobs (lbd_config_share): 0, or -1 with an LB_ELIMIT err
 * (no field) naming the share. */
int lbd_client_share_locked(lbd_sched *s, const char *name, lb_error *err);
/* The queued job to start next, or NULL. */
job *lbd_fair_promote(lbd_sched *s);
/* The running job to give a worker next, among those has_work says a
 * worker can take something of, or NULL; the client's and the job's
 * turns are taken. */
job *lbd_fair_next(lbd_sched *s, int (*has_work)(lbd_sched *s, job *j));

#endif
