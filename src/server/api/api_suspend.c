/* A request suspended while a pool's thread works for it (api.h,
 * lbd_suspended): the uploads' checks, a job's exemplar_normals check and
 * the coverage sphere on the verification pool, a preview on the
 * previewer's. */
#include "server/api/api.h"

void
lbd_suspend_begin(lbd_request *r, lbd_suspended *s)
{
	s->conn = r->conn;
	atomic_store(&s->state, LBD_SUSPENDED_RUNNING);
	/* suspended before the pool can resume it */
	MHD_suspend_connection(r->conn);
}

void
lbd_suspend_refused(lbd_suspended *s)
{
	atomic_store(&s->state, LBD_SUSPENDED_REFUSED);
	MHD_resume_connection(s->conn);
}

void
lbd_suspend_done(lbd_suspended *s)
{
	atomic_store(&s->state, LBD_SUSPENDED_DONE);
	MHD_resume_connection(s->conn);
}

int
lbd_suspend_was_refused(lbd_suspended *s)
{
	return atomic_load(&s->state) == LBD_SUSPENDED_REFUSED;
}
