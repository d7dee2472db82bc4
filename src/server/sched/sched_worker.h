/* The scheduler's worker threads (sched_worker.c). */
#ifndef LBD_SCHED_WORKER_H
#define LBD_SCHED_WORKER_H

/* A worker (pthread_create's start routine, arg the lbd_sched): an
 * export a client waits for, else a queued job started, else the
 * backend's turn at the running jobs; until s->stopping. */
void *lbd_sched_worker(void *arg);

#endif
