/* A job's subscribers (sched.h, "Events"): subscribed and woken after
 * every change of their job, and the events they read. */
#include "server/sched/sched_subs.h"

#include <stdlib.h>
#include <string.h>

#include "server/sched/sched_job.h"
#include "server/sched/sched_status.h"
#include "server/sched/sched_views.h"

struct lbd_sub {
	job *j;
	lbd_wake_fn wake;
	void *ctx;
	pthread_mutex_t mu;	/* held while wake runs */
	int active;		/* under mu */
	int refs;		/* under s->mu: the subscriber's and notifiers' */
	lbd_sub *next;		/* in j->subs, under s->mu */
};

static void
sub_unref(lbd_sub *sub)
{
	if (--sub->refs == 0) {
		lbd_job_unref(sub->j);
		pthread_mutex_destroy(&sub->mu);
		free(sub);
	}
}

/* Call every subscriber's wake with no scheduler lock held. */
static void
notify(lbd_sched *s, job *j)
{
	lbd_sub **list = NULL;
	size_t n = 0, k = 0;

	pthread_mutex_lock(&s->mu);
	for (lbd_sub *u = j->subs; u != NULL; u = u->next)
		n++;
	if (n > 0 && (list = malloc(n * sizeof *list)) != NULL)
		for (lbd_sub *u = j->subs; u != NULL; u = u->next) {
			u->refs++;
			list[k++] = u;
		}
	pthread_mutex_unlock(&s->mu);
	if (k == 0)
		return;
	for (size_t i = 0; i < k; i++) {
		pthread_mutex_lock(&list[i]->mu);
		if (list[i]->active)
			list[i]->wake(list[i]->ctx);
		pthread_mutex_unlock(&list[i]->mu);
	}
	pthread_mutex_lock(&s->mu);
	for (size_t i = 0; i < k; i++)
		sub_unref(list[i]);
	pthread_mutex_unlock(&s->mu);
	free(list);
}

/* After a change to j, with no lock held: lbd_job_persist its status when asked,
 * settle it, free what it gave up, wake its subscribers; then drop `drop`
 * references. */
void
lbd_job_changed(lbd_sched *s, job *j, int write_status, int drop)
{
	detached d = { NULL, NULL, NULL };
	int wrote_final = write_status ? lbd_job_persist(s, j) : 0;

	pthread_mutex_lock(&s->mu);
	if (wrote_final)
		j->final_persisted = 1;
	(void)lbd_job_settle_locked(s, j, &d);
	pthread_mutex_unlock(&s->mu);
	lb_plan_free(d.plan);
	lb_guide_free(d.map);
	lb_image_free(d.ex);
	notify(s, j);
	if (drop > 0) {
		pthread_mutex_lock(&s->mu);
		while (drop-- > 0)
			lbd_job_unref(j);
		pthread_mutex_unlock(&s->mu);
	}
}

/* ---- events ---- */

lbd_sub *
lbd_sched_subscribe(lbd_sched *s, const char *id, lbd_wake_fn wake, void *ctx)
{
	lbd_sub *sub;
	job *j;

	pthread_mutex_lock(&s->mu);
	j = lbd_job_find(s, id);
	if (j == NULL || j->deleting || (sub = calloc(1, sizeof *sub)) == NULL) {
		pthread_mutex_unlock(&s->mu);
		return NULL;
	}
	if (pthread_mutex_init(&sub->mu, NULL) != 0) {
		pthread_mutex_unlock(&s->mu);
		free(sub);
		return NULL;
	}
	sub->j = j;
	sub->wake = wake;
	sub->ctx = ctx;
	sub->active = 1;
	sub->refs = 1;
	sub->next = j->subs;
	j->subs = sub;
	j->refs++;
	pthread_mutex_unlock(&s->mu);
	return sub;
}

void
lbd_sched_unsubscribe(lbd_sched *s, lbd_sub *sub)
{
	if (sub == NULL)
		return;
	pthread_mutex_lock(&s->mu);
	for (lbd_sub **p = &sub->j->subs; *p != NULL; p = &(*p)->next)
		if (*p == sub) {
			*p = sub->next;
			break;
		}
	pthread_mutex_unlock(&s->mu);
	/* waits for a wake in progress; none starts after this */
	pthread_mutex_lock(&sub->mu);
	sub->active = 0;
	pthread_mutex_unlock(&sub->mu);
	pthread_mutex_lock(&s->mu);
	sub_unref(sub);
	pthread_mutex_unlock(&s->mu);
}

int
lbd_sched_event(lbd_sched *s, lbd_sub *sub, uint64_t last, lbd_event *ev,
		int *ended)
{
	job *j = sub->j;
	int rc = 0, bad = 0;

	memset(ev, 0, sizeof *ev);
	pthread_mutex_lock(&s->mu);
	*ended = j->done_emitted && last >= j->nev;
	if (last < j->nev) {
		const event *e = &j->evs[last];

		ev->id = last + 1;
		ev->type = e->type;
		ev->val = e->val;
		ev->total = j->total;
		memcpy(ev->job_id, j->id, sizeof ev->job_id);
		if (e->type == EV_DONE) {
			ev->status = j->status;
			ev->error = lbd_view_dup(j->error, &bad);
			ev->warnings = lbd_view_dup(j->warnings, &bad);
		}
		rc = bad ? -1 : 1;
	}
	pthread_mutex_unlock(&s->mu);
	if (bad)
		lbd_event_release(ev);
	return rc;
}

void
lbd_event_release(lbd_event *ev)
{
	if (ev == NULL)
		return;
	free(ev->error);
	free(ev->warnings);
	ev->error = ev->warnings = NULL;
}
