/* The two-thread preparation of a job's plan: the exemplar's half on the
 * calling thread, a one-map job's map half on a short-lived thread of its
 * own. */
#include "prepare.h"

#include <pthread.h>
#include <string.h>

typedef struct map_half {
	lb_plan *plan;
	const lb_prepare_inputs *in;
	lb_prepared *out;
} map_half;

/* Decode the map, then cluster it into the plan. */
static void *
map_half_run(void *arg)
{
	map_half *h = arg;
	lb_prepared *o = h->out;

	o->map = h->in->map(h->in->ctx, &o->map_err);
	if (o->map != NULL)
		o->map_rc = lb_plan_add_map_until(h->plan, o->map, h->in->stop,
						  &o->map_err);
	return NULL;
}

int
lb_prepare_plan(lb_plan *plan, int threads, const lb_prepare_inputs *in,
		lb_prepared *out)
{
	map_half mh = { plan, in, out };
	int one_map = !lb_plan_is_sequence(plan), threaded = 0;
	pthread_t tid;

	memset(out, 0, sizeof *out);
	out->ex_rc = -1;
	out->map_rc = one_map ? -1 : 0;
	lb_error_clear(&out->ex_err);
	lb_error_clear(&out->map_err);
	if (one_map && threads > 1)
		threaded = pthread_create(&tid, NULL, map_half_run, &mh) == 0;
	out->ex = in->exemplar(in->ctx, &out->ex_err);
	if (out->ex != NULL && in->exemplar_normals != NULL) {
		out->exn = in->exemplar_normals(in->ctx, &out->ex_err);
		if (out->exn == NULL ||
		    lb_plan_set_exemplar_normals(plan, out->exn, &out->ex_err) < 0)
			goto ex_done;
	}
	if (out->ex != NULL)
		out->ex_rc = lb_plan_add_exemplar_until(plan, out->ex, in->stop,
							&out->ex_err);
ex_done:
	if (threaded)
		pthread_join(tid, NULL);
	else if (one_map && out->ex != NULL)
		map_half_run(&mh);
	return out->ex_rc == 0 && out->map_rc == 0 ? 0 : -1;
}

const lb_error *
lb_prepared_error(const lb_prepared *p)
{
	if (p->ex == NULL || p->ex_rc < 0)
		return &p->ex_err;
	if (p->map_rc < 0)
		return &p->map_err;
	return NULL;
}
