/* A job's plan prepared from its inputs in two halves that may run at once:
 * the exemplar's (decode, lb_plan_add_exemplar) on the calling thread and,
 * for a one-map job, the map's (decode, lb_plan_add_map) on a thread of its
 * own, so that the frames wait for the slower half rather than for both.
 * The caller says where the inputs come from: the CLI reads files by path,
 * the daemon its stored assets; this file reads nothing itself. In the
 * core, below both programs, because it is pure orchestration of the
 * plan (plan.h) over the caller's decoders: the one core file that starts
 * a thread, joined before it returns. */
#ifndef LB_PREPARE_H
#define LB_PREPARE_H

#include "error.h"
#include "guide.h"
#include "image.h"
#include "plan.h"

/* The caller's decoders. Each fills only the err it is given and may run
 * at the same time as the other, on another thread. */
typedef struct lb_prepare_inputs {
	void *ctx;
	/* The exemplar, or NULL with err. */
	lb_image *(*exemplar)(void *ctx, lb_error *err);
	/* A one-map job's map as a guide (with its position pass when the job
	 * has one), or NULL with err. */
	lb_guide *(*map)(void *ctx, lb_error *err);
	/* Ends either half early: the exemplar's blur (LB_ECANCELED in
	 * ex_err) and the map's clustering (in map_err); NULL: never. */
	const lb_cancel *stop;
	/* The exemplar's own normal map (the job's exemplar_normals), or
	 * NULL with err; decoded in the exemplar's half, before
	 * lb_plan_add_exemplar. The member NULL: none, the sphere. Last, so
	 * that initialisers of the members above stay as they are. */
	lb_guide *(*exemplar_normals)(void *ctx, lb_error *err);
} lb_prepare_inputs;

/* What each half came to, apart, so that a caller reports in the order it
 * chooses. The images belong to the caller, who frees them after the plan
 * (which borrows them), whatever happened. */
typedef struct lb_prepared {
	lb_image *ex;		/* NULL: the decode failed, ex_err says why */
	int ex_rc;		/* 0 once lb_plan_add_exemplar succeeded, else
				 * -1 (its error in ex_err when ex != NULL) */
	lb_error ex_err;	/* also the exemplar normals' decode or
				 * lb_plan_set_exemplar_normals' error */
	lb_guide *exn;		/* the exemplar normals when the job has them
				 * and they decoded (the caller frees them) */
	lb_guide *map;		/* NULL for a sequence, when the map's half did
				 * not run (the exemplar did not decode and it
				 * would have run after it), or when the decode
				 * failed (map_err says why) */
	int map_rc;		/* 0 once lb_plan_add_map succeeded, or for a
				 * sequence (no map half), else -1 (its error
				 * in map_err when map != NULL) */
	lb_error map_err;
} lb_prepared;

/* Prepare `plan` (from lb_plan_alloc) from `in`: the exemplar's half, and
 * for a one-map job (!lb_plan_is_sequence) the map's half, on a second
 * thread when `threads` > 1 and one can be started, else after the
 * exemplar's half when the exemplar decoded. A sequence's surface grid
 * (lb_plan_set_surface) is left to the caller. Returns 0 when every half
 * the job needs succeeded, else -1; either way *out says what each half
 * came to and hands over the decoded images. */
int lb_prepare_plan(lb_plan *plan, int threads, const lb_prepare_inputs *in,
		    lb_prepared *out);

/* The error to report for a failed lb_prepare_plan when the exemplar's
 * comes first: the exemplar's (decode or add), else the map's; NULL when
 * the preparation succeeded. Points into `p`. */
const lb_error *lb_prepared_error(const lb_prepared *p);

#endif
