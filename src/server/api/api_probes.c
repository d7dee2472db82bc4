/* The probes: GET /healthz (the process answers) and GET /readyz (it can
 * take work: the state dir is writable and a render worker runs). */
#include <config.h>

#include <limits.h>
#include <stdio.h>

#include "server/api/api.h"

enum MHD_Result
lbd_api_healthz(lbd_request *r)
{
	return lbd_reply_json(r, MHD_HTTP_OK, json_pack("{s:s}", "status", "ok"));
}

enum MHD_Result
lbd_api_readyz(lbd_request *r)
{
	lbd_stats st;
	char why[PATH_MAX + 128];
	int n = 0;

	why[0] = '\0';
	if (!lbd_store_writable(lbd_srv(r)->store))
		n += snprintf(why, sizeof why, "the state dir %s is not writable",
			      lbd_store_dir(lbd_srv(r)->store));
	lbd_sched_stats(lbd_srv(r)->sched, &st);
	if (st.workers <= 0 && n >= 0 && (size_t)n < sizeof why)
		snprintf(why + n, sizeof why - (size_t)n, "%sno render worker is running",
			 n > 0 ? "; " : "");
	if (why[0] != '\0')
		return lbd_reply_error(r, MHD_HTTP_SERVICE_UNAVAILABLE,
				       "not_ready", NULL, "not ready: %s", why);
	return lbd_reply_json(r, MHD_HTTP_OK,
			      json_pack("{s:s}", "status", "ready"));
}
