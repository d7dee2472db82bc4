/* Clients and their fair share of the scheduler (sched.h, "Clients"): who
 * submitted each job, the per-client quotas, and the choice of the next
 * job to start and the next job to take work from. Everything here runs
 * with s->mu held. */
#include "server/sched/sched_fair.h"

#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

client *
lbd_client_get(lbd_sched *s, const char *name)
{
	client *c;

	for (int i = 0; i < s->nclients; i++)
		if (strcmp(s->clients[i]->name, name) == 0) {
			s->clients[i]->jobs++;
			return s->clients[i];
		}
	if (s->nclients == s->capclients) {
		int nc = s->capclients ? s->capclients * 2 : 16;
		client **cs;

		if (nc > INT_MAX / 2 ||
		    (cs = realloc(s->clients, (size_t)nc * sizeof *cs)) == NULL)
			return NULL;
		s->clients = cs;
		s->capclients = nc;
	}
	if ((c = calloc(1, sizeof *c)) == NULL)
		return NULL;
	snprintf(c->name, sizeof c->name, "%s", name);
	c->jobs = 1;
	s->clients[s->nclients++] = c;
	return c;
}

void
lbd_client_put(lbd_sched *s, client *c)
{
	if (c == NULL || --c->jobs > 0)
		return;
	for (int i = 0; i < s->nclients; i++)
		if (s->clients[i] == c) {
			s->clients[i] = s->clients[--s->nclients];
			break;
		}
	free(c);
}

long long
lbd_client_frames(const lbd_sched *s, const client *c)
{
	long long n = 0;

	for (int i = 0; i < s->njobs; i++) {
		const job *j = s->jobs[i];

		if (j->cl == c && !lbd_status_terminal(j->status))
			n += j->total - j->done;
	}
	return n;
}

int
lbd_client_quota_locked(lbd_sched *s, const char *name, int frames,
			lb_error *err)
{
	long long have = 0;
	int cap = s->cfg.max_client_frames;

	if (cap <= 0)
		return 0;
	for (int i = 0; i < s->nclients; i++)
		if (strcmp(s->clients[i]->name, name) == 0)
			have += lbd_client_frames(s, s->clients[i]);
	if (have + frames <= cap)
		return 0;
	return lb_error_set(err, LB_ELIMIT, "frames",
			    "frames: %d more would put this client over its quota of %d frames queued or rendering (max_client_frames; it has %lld); retry when some have rendered",
			    frames, cap, have);
}

int
lbd_client_share_locked(lbd_sched *s, const char *name, lb_error *err)
{
	int cap = s->cfg.max_queued_jobs;
	int share = lbd_config_share(&s->cfg, cap), have = 0;

	if (share <= 0 || share >= cap)
		return 0;
	for (int i = 0; i < s->njobs; i++) {
		const job *j = s->jobs[i];

		if (strcmp(j->cl->name, name) == 0 && !j->deleting &&
		    (j->status == LBD_QUEUED || j->status == LBD_RUNNING))
			have++;
	}
	if (have < share)
		return 0;
	return lb_error_set(err, LB_ELIMIT, NULL,
			    "this client already has %d unfinished jobs, its share of the queue (client_share %d%% of max_queued_jobs %d), so that others keep room; retry when some have finished",
			    have, s->cfg.client_share, cap);
}

int
lbd_sched_check_quota(lbd_sched *s, const char *name, int frames,
		      lb_error *err)
{
	int rc;

	pthread_mutex_lock(&s->mu);
	rc = lbd_client_share_locked(s, name, err);
	if (rc == 0)
		rc = lbd_client_quota_locked(s, name, frames, err);
	pthread_mutex_unlock(&s->mu);
	return rc;
}

job *
lbd_fair_promote(lbd_sched *s)
{
	int cap = s->cfg.max_client_running_jobs;
	job *best = NULL;

	if (s->count[LBD_QUEUED] == 0)
		return NULL;
	/* s->jobs is in submission order: the first of the least-running
	 * client's queued jobs wins */
	for (int i = 0; i < s->njobs; i++) {
		job *j = s->jobs[i];
		const client *c = j->cl;

		if (j->status != LBD_QUEUED || j->deleting)
			continue;
		if (cap > 0 && c->running >= cap)
			continue;
		if (s->count[LBD_RUNNING] >= s->max_running && c->running > 0)
			continue;
		if (best == NULL || c->running < best->cl->running)
			best = j;
	}
	return best;
}

job *
lbd_fair_next(lbd_sched *s, int (*has_work)(lbd_sched *s, job *j))
{
	client *turn = NULL;
	job *first = NULL, *next = NULL;

	/* the client served longest ago among those with work */
	for (int i = 0; i < s->njobs; i++) {
		job *j = s->jobs[i];

		if (has_work(s, j) &&
		    (turn == NULL || j->cl->served < turn->served))
			turn = j->cl;
	}
	if (turn == NULL)
		return NULL;
	/* then its job after the one it was last given work of, in
	 * submission order, wrapping around */
	for (int i = 0; i < s->njobs; i++) {
		job *j = s->jobs[i];

		if (j->cl != turn || !has_work(s, j))
			continue;
		if (first == NULL)
			first = j;
		if (j->order > turn->rr) {
			next = j;
			break;
		}
	}
	if (next == NULL)
		next = first;
	turn->served = ++s->serial;
	turn->rr = next->order;
	return next;
}

int
lbd_sched_client_stats(lbd_sched *s, lbd_client_stats **out, int *n)
{
	lbd_client_stats *st = NULL;
	int k = 0;

	pthread_mutex_lock(&s->mu);
	if (s->nclients > 0 &&
	    (st = calloc((size_t)s->nclients, sizeof *st)) == NULL) {
		pthread_mutex_unlock(&s->mu);
		return -1;
	}
	for (int i = 0; i < s->nclients; i++) {
		const client *c = s->clients[i];
		lbd_client_stats *e = &st[k];

		memset(e, 0, sizeof *e);
		for (int q = 0; q < s->njobs; q++) {
			const job *j = s->jobs[q];

			if (j->cl != c)
				continue;
			e->queued += j->status == LBD_QUEUED;
			e->running += j->status == LBD_RUNNING;
			if (!lbd_status_terminal(j->status))
				e->frames += j->total - j->done;
		}
		if (e->queued + e->running == 0)
			continue;
		snprintf(e->name, sizeof e->name, "%s", c->name);
		k++;
	}
	pthread_mutex_unlock(&s->mu);
	*out = st;
	*n = k;
	return 0;
}
