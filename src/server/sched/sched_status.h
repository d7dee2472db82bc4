/* status.json (sched_status.c): a job's status document, written on
 * every state change (and for progress at most once a second); a job's
 * "done" event is only appended once its final status is on disk and no
 * frame of it is in flight, so an SSE client that saw "done" can rely on
 * it. The frames on disk, not status.json's count, are the truth about
 * progress on recovery (sched_recover.c reads it back). */
#ifndef LBD_SCHED_STATUS_H
#define LBD_SCHED_STATUS_H

#include <jansson.h>

#include "server/sched/sched_types.h"

/* A time field of status.json: its value, 0 when unset. */
double lbd_time_value(const json_t *v);
/* j's status.json (s->mu held; s NULL: without the backend's fields),
 * malloc'd, or NULL out of memory. */
char *lbd_job_status_text_locked(const lbd_sched *s, const job *j);
/* Write the job's current status.json unless a newer one was written; a
 * failed write marks the job unsaved for lbd_sched_flush. Returns 1 when
 * what it wrote (or tried to) was a terminal status. Called without s->mu. */
int lbd_job_persist(lbd_sched *s, job *j);

#endif
