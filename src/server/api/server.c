/* The daemon's state as the API serves it: the HTTP layer started with the
 * route table and the hooks of the auth check and the event streams, and
 * one way to close it all. */
#include <config.h>

#include "server/api/api.h"

#include "server/api/auth.h"

static int
events_start(void *cls, lb_error *err)
{
	if (lbd_api_events_start(cls, err) < 0)
		return -1;
	if (lbd_api_waits_start(cls, err) < 0) {
		lbd_api_events_stop(cls);
		return -1;
	}
	return 0;
}

static void
events_drain(void *cls)
{
	lbd_server *srv = cls;

	lbd_api_events_close_all(cls);
	/* the waiting requests answer now */
	lbd_api_waits_close_all(cls);
	/* the previews in progress end and resume their connections */
	lbd_previewer_drain(srv->previewer);
	/* so do the uploads' checks, stopped where they are */
	lbd_verifier_drain(srv->verifier);
}

static void
events_stop(void *cls)
{
	lbd_api_waits_stop(cls);
	lbd_api_events_stop(cls);
}

int
lbd_server_listen(lbd_server *srv, lb_error *err)
{
	if (srv->previewer == NULL &&
	    (srv->previewer = lbd_previewer_new(srv->store, &srv->cfg,
						err)) == NULL)
		return -1;
	if (srv->verifier == NULL &&
	    (srv->verifier = lbd_verifier_new(&srv->cfg, err)) == NULL)
		return -1;
	if (lbd_auth_lock_init(srv) < 0)
		return lb_error_set(err, LB_ENOMEM, "", "cannot create the tokens' lock");
	lbd_auth_guard_init(&srv->guard);
	srv->guard_ready = 1;
	srv->http.cfg = &srv->cfg;
	srv->http.app = (lbd_http_app){
		.routes = lbd_routes,
		.cls = srv,
		.authorize = lbd_auth_request,
		.credentials_ok = lbd_auth_credentials_ok,
		.start = events_start,
		.drain = events_drain,
		.stop = events_stop,
	};
	return lbd_http_start(&srv->http, err);
}

int
lbd_server_port(const lbd_server *srv)
{
	return lbd_http_port(&srv->http);
}

void
lbd_server_close(lbd_server *srv, int stop_s)
{
	lbd_http_stop(&srv->http);
	lbd_previewer_free(srv->previewer);
	srv->previewer = NULL;
	lbd_verifier_free(srv->verifier);
	srv->verifier = NULL;
	/* before the scheduler, whose events it follows */
	lbd_hooks_stop(srv->hooks);
	srv->hooks = NULL;
	if (srv->sched != NULL)
		lbd_sched_free(srv->sched, stop_s);
	lbd_store_free(srv->store);
	lbd_idem_free(srv->idem);
	srv->idem = NULL;
	lbd_auth_free(srv->tokens);
	lbd_auth_free(srv->admins);
	if (srv->guard_ready) {
		lbd_auth_guard_destroy(&srv->guard);
		lbd_auth_lock_destroy(srv);
	}
	srv->guard_ready = 0;
	srv->sched = NULL;
	srv->store = NULL;
	srv->tokens = NULL;
	srv->admins = NULL;
}
