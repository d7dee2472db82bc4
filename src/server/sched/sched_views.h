/* What the scheduler shows of its jobs (sched_views.c): the views of
 * sched.h, and the string copy every view and event goes through. */
#ifndef LBD_SCHED_VIEWS_H
#define LBD_SCHED_VIEWS_H

/* Copy of a string made valid UTF-8 (core/utf8.h), or NULL for NULL;
 * *bad set when it fails. Every string of a view or an event comes
 * through here, so the documents made of them can always be built. */
char *lbd_view_dup(const char *v, int *bad);

#endif
