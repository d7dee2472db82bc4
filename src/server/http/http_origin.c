/* Where a request comes from: the Host it names (a name other than an
 * address, localhost or cfg->allowed_hosts is a rebound DNS name: 421),
 * the Origin and Sec-Fetch-Site of a state-changing request (another
 * site's page: 403, unless cfg->cors_origins lists it), and CORS for the
 * listed origins (preflights answered, their replies marked). */
#include <config.h>

#include "server/http/http_int.h"

#include <arpa/inet.h>
#include <stdio.h>
#include <string.h>
#include <strings.h>

/* 1 if the list (names separated by spaces or commas) holds s[0..n),
 * case-insensitively, or "*" when `star` is set. */
static int
in_list(const char *list, const char *s, size_t n, int star)
{
	const char *p = list;

	while (*p != '\0') {
		size_t m;

		p += strspn(p, " \t,");
		m = strcspn(p, " \t,");
		if (m == 0)
			break;
		if ((star && m == 1 && *p == '*') ||
		    (m == n && strncasecmp(p, s, n) == 0))
			return 1;
		p += m;
	}
	return 0;
}

/* Split "host[:port]" or "[v6][:port]" (a Host header, or the authority
 * of an origin): host into host[cap] (without brackets), *port (0 when
 * absent). 0, or -1 when it is not of that form. */
static int
split_authority(const char *a, size_t len, char *host, size_t cap, int *port)
{
	const char *end = a + len, *colon = NULL, *h = a, *he;

	if (len > 0 && a[0] == '[') {
		const char *close = memchr(a, ']', len);

		if (close == NULL)
			return -1;
		h = a + 1;
		he = close;
		if (close + 1 < end) {
			if (close[1] != ':')
				return -1;
			colon = close + 1;
		}
	} else {
		colon = memchr(a, ':', len);
		he = colon != NULL ? colon : end;
	}
	*port = 0;
	if (colon != NULL) {
		int v = 0;

		if (colon + 1 == end || end - colon > 6)
			return -1;
		for (const char *q = colon + 1; q < end; q++) {
			if (*q < '0' || *q > '9')
				return -1;
			v = v * 10 + (*q - '0');
		}
		if (v < 1 || v > 65535)
			return -1;
		*port = v;
	}
	if (he <= h || (size_t)(he - h) >= cap)
		return -1;
	memcpy(host, h, (size_t)(he - h));
	host[he - h] = '\0';
	return 0;
}

static int
is_address(const char *host)
{
	unsigned char a[16];

	return inet_pton(AF_INET, host, a) == 1 || inet_pton(AF_INET6, host, a) == 1;
}

/* The port the request came in on, from its own connection's daemon:
 * h->mhd is being set by the starting thread while the first requests
 * may already be answered. */
static int
local_port(lbd_request *r)
{
	const union MHD_ConnectionInfo *ci =
		MHD_get_connection_info(r->conn, MHD_CONNECTION_INFO_DAEMON);
	const union MHD_DaemonInfo *di = ci != NULL && ci->daemon != NULL ?
		MHD_get_daemon_info(ci->daemon, MHD_DAEMON_INFO_BIND_PORT) : NULL;

	return di != NULL && di->port != 0 ? di->port : r->http->cfg->listen_port;
}

/* 1 if the Host header may be served. */
static int
host_ok(lbd_request *r)
{
	const char *h = lbd_header(r, MHD_HTTP_HEADER_HOST);
	const char *list = r->http->cfg->allowed_hosts;
	char host[256];
	int port, ours = local_port(r);

	if (h == NULL)		/* HTTP/1.0: nothing named, nothing rebound */
		return 1;
	if (split_authority(h, strlen(h), host, sizeof host, &port) < 0)
		return 0;
	if (in_list(list, host, strlen(host), 1) || in_list(list, h, strlen(h), 0))
		return 1;
	/* an address is no DNS name to rebind, localhost resolves here: on
	 * this port, or with none (clients that leave it out) */
	return (is_address(host) || strcasecmp(host, "localhost") == 0) &&
	       (port == 0 || port == ours);
}

/* 1 if `origin` ("scheme://authority") names the host the request was
 * sent to (its Host header, default ports understood). */
static int
same_origin(lbd_request *r, const char *origin)
{
	const char *h = lbd_header(r, MHD_HTTP_HEADER_HOST), *sep;
	char oh[256], hh[256];
	int op, hp, dflt;

	sep = strstr(origin, "://");
	if (h == NULL || sep == NULL)
		return 0;
	dflt = strncasecmp(origin, "https", (size_t)(sep - origin)) == 0 &&
	       sep - origin == 5 ? 443 : 80;
	if (split_authority(sep + 3, strlen(sep + 3), oh, sizeof oh, &op) < 0 ||
	    split_authority(h, strlen(h), hh, sizeof hh, &hp) < 0)
		return 0;
	return strcasecmp(oh, hh) == 0 &&
	       (op == 0 ? dflt : op) == (hp == 0 ? dflt : hp);
}

static int
state_changing(const char *method)
{
	return strcmp(method, "GET") != 0 && strcmp(method, "HEAD") != 0 &&
	       strcmp(method, "OPTIONS") != 0;
}

unsigned
lbd_http_origin_status(lbd_request *r)
{
	const char *origin = lbd_header(r, "Origin");
	const char *site = lbd_header(r, "Sec-Fetch-Site");
	const char *cors = r->http->cfg->cors_origins;
	int listed = origin != NULL && in_list(cors, origin, strlen(origin), 0);

	if (!host_ok(r))
		return 421;
	if (listed)
		r->cors_origin = origin;
	if (!state_changing(r->method) || listed)
		return 0;
	if ((site != NULL && strcasecmp(site, "cross-site") == 0) ||
	    (origin != NULL && !same_origin(r, origin)))
		return 403;
	return 0;
}

int
lbd_http_check_origin(lbd_request *r, enum MHD_Result *ret)
{
	const char *origin = lbd_header(r, "Origin");
	unsigned st = lbd_http_origin_status(r);

	if (st == 421)
		*ret = lbd_reply_error(r, 421, "misdirected_request", NULL,
				       "this server does not answer to the host \"%.64s\" (add it to allowed_hosts)",
				       lbd_header(r, MHD_HTTP_HEADER_HOST));
	else if (st == 403)
		*ret = lbd_reply_error(r, 403, "cross_origin", NULL,
				       "a %s from another site%s%.64s%s is refused (add its origin to cors_origins to allow it)",
				       r->method, origin != NULL ? " (" : "",
				       origin != NULL ? origin : "",
				       origin != NULL ? ")" : "");
	return st == 0;
}

int
lbd_http_preflight(lbd_request *r, enum MHD_Result *ret)
{
	static const char *const hdrs[] = {
		"Access-Control-Allow-Methods", "GET, HEAD, POST, DELETE",
		"Access-Control-Allow-Headers",
		"Authorization, Content-Type, If-None-Match, Last-Event-ID",
		"Access-Control-Max-Age", "600",
		NULL
	};
	struct MHD_Response *resp;

	if (strcmp(r->method, "OPTIONS") != 0 ||
	    lbd_header(r, "Origin") == NULL ||
	    lbd_header(r, "Access-Control-Request-Method") == NULL)
		return 0;
	if (r->cors_origin == NULL) {
		*ret = lbd_reply_error(r, 403, "cross_origin", NULL,
				       "the origin %.64s may not use this API (cors_origins)",
				       lbd_header(r, "Origin"));
		return 1;
	}
	resp = MHD_create_response_from_buffer(0, NULL, MHD_RESPMEM_PERSISTENT);
	*ret = resp == NULL ? MHD_NO
			    : lbd_http_reply_hdrs(r, MHD_HTTP_NO_CONTENT, resp, hdrs);
	return 1;
}
