/* GET /api/v1/jobs/{id}/events: the job's events as Server-Sent Events.
 * A waiting client costs no thread: when nothing is pending the content
 * reader suspends its connection, and the scheduler's wake callback (or
 * the heartbeat timer) resumes it. One timer thread per server, from
 * lbd_http_start to lbd_http_stop, sends a comment line
 * every LBD_SSE_HEARTBEAT_S to every stream: it keeps proxies from closing
 * an idle stream and lets MHD notice a client that went away (a suspended
 * connection is not watched). */
#include <config.h>

#include <errno.h>
#include <pthread.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <sys/socket.h>

#include "server/api/api.h"
#include "server/api/auth.h"

#define LBD_SSE_HEARTBEAT_S 15
#define SSE_BUF 65536

/* One open stream, owned by its response (sse_free). */
typedef struct stream {
	struct stream *prev, *next;	/* the heartbeat list (ev->lock) */
	lbd_server *srv;
	struct MHD_Connection *conn;
	lbd_sub *sub;
	char id[LBD_JOB_ID_LEN + 1];
	char client[LBD_CLIENT_MAX];	/* lbd_auth_client: its share */
	uint64_t last;			/* last event id delivered */

	pthread_mutex_t lock;		/* guards the fields below */
	int suspended;			/* MHD_suspend_connection was called
					 * and no resume has been made yet */
	int pending;			/* a wake since the last look */
	int heartbeat;			/* the timer asked for a comment line */
	int closing;			/* the daemon is stopping: end now */
	int gone;			/* the client hung up while suspended */
	int finished;			/* freed soon: never resume again */

	int started;			/* the retry: line has been sent */
	int ended;			/* the "done" event has been staged */
	char buf[SSE_BUF];		/* staged text not yet given to MHD */
	size_t len, off;
} stream;

/* A server's open event streams and their heartbeat timer, made by
 * lbd_api_events_start and ended by lbd_api_events_stop. */
struct lbd_events {
	pthread_mutex_t lock;
	pthread_cond_t cond;		/* the timer's sleep; signalled to quit */
	stream *head;
	pthread_t timer;
	int closed;			/* lbd_api_events_close_all was called */
	int open;			/* streams in the list */
	int quit;			/* the timer thread should end */
};

/* 1 if the client of a suspended connection has hung up. MHD does not
 * watch a suspended socket, and the first heartbeat written after a hang-up
 * still succeeds, so without this a gone client would be noticed only at
 * the second heartbeat. An EventSource sends nothing after its request:
 * a readable socket with no data is the end of the connection. */
static int
peer_gone(struct MHD_Connection *conn)
{
	const union MHD_ConnectionInfo *ci =
		MHD_get_connection_info(conn, MHD_CONNECTION_INFO_CONNECTION_FD);
	char c;
	ssize_t n;

	if (ci == NULL)
		return 0;
	n = recv(ci->connect_fd, &c, 1, MSG_PEEK | MSG_DONTWAIT);
	return n == 0 ||
	       (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK &&
		errno != EINTR);
}

/* Wake a stream: note why, and resume its connection if (and only if) it
 * is suspended; resuming one that is not is undefined behaviour in MHD. */
static void
stream_poke(stream *s, int heartbeat, int closing)
{
	pthread_mutex_lock(&s->lock);
	if (!s->finished) {
		if (heartbeat && s->suspended && peer_gone(s->conn))
			s->gone = 1;
		else if (heartbeat)
			s->heartbeat = 1;
		else if (closing)
			s->closing = 1;
		else
			s->pending = 1;
		if (s->suspended) {
			s->suspended = 0;
			MHD_resume_connection(s->conn);
		}
	}
	pthread_mutex_unlock(&s->lock);
}

/* The scheduler's callback (a worker thread, no scheduler lock held). */
static void
sse_wake(void *ctx)
{
	stream_poke(ctx, 0, 0);
}

/* The heartbeat timer: every LBD_SSE_HEARTBEAT_S, poke every stream. */
static void *
heartbeat_main(void *arg)
{
	lbd_events *ev = arg;
	struct timespec t;

	pthread_mutex_lock(&ev->lock);
	clock_gettime(CLOCK_MONOTONIC, &t);
	while (!ev->quit) {
		t.tv_sec += LBD_SSE_HEARTBEAT_S;
		while (!ev->quit &&
		       pthread_cond_timedwait(&ev->cond, &ev->lock, &t) != ETIMEDOUT)
			;
		if (ev->quit)
			break;
		for (stream *s = ev->head; s != NULL; s = s->next)
			stream_poke(s, 1, 0);
	}
	pthread_mutex_unlock(&ev->lock);
	return NULL;
}

int
lbd_api_events_start(lbd_server *srv, lb_error *err)
{
	lbd_events *ev = calloc(1, sizeof(*ev));
	pthread_condattr_t ca;
	int ok;

	if (ev == NULL)
		return lb_error_nomem(err, "event streams");
	ok = pthread_mutex_init(&ev->lock, NULL) == 0;
	if (ok && pthread_condattr_init(&ca) == 0) {
		/* the timer sleeps on CLOCK_MONOTONIC: wall-clock steps do
		 * not stretch or skip heartbeats */
		ok = pthread_condattr_setclock(&ca, CLOCK_MONOTONIC) == 0 &&
		     pthread_cond_init(&ev->cond, &ca) == 0;
		pthread_condattr_destroy(&ca);
		if (ok && pthread_create(&ev->timer, NULL, heartbeat_main, ev) != 0) {
			pthread_cond_destroy(&ev->cond);
			ok = 0;
		}
		if (!ok)
			pthread_mutex_destroy(&ev->lock);
	} else if (ok) {
		pthread_mutex_destroy(&ev->lock);
		ok = 0;
	}
	if (!ok) {
		free(ev);
		return lb_error_set(err, LB_EIO, NULL,
				    "cannot start the event streams' heartbeat timer");
	}
	srv->events = ev;
	return 0;
}

void
lbd_api_events_stop(lbd_server *srv)
{
	lbd_events *ev = srv->events;

	if (ev == NULL)
		return;
	pthread_mutex_lock(&ev->lock);
	ev->quit = 1;
	pthread_cond_signal(&ev->cond);
	pthread_mutex_unlock(&ev->lock);
	pthread_join(ev->timer, NULL);
	pthread_cond_destroy(&ev->cond);
	pthread_mutex_destroy(&ev->lock);
	free(ev);
	srv->events = NULL;
}

/* Streams of s's client in the list (ev->lock held). */
static int
client_streams(const lbd_events *ev, const stream *s)
{
	int n = 0;

	for (const stream *o = ev->head; o != NULL; o = o->next)
		n += strcmp(o->client, s->client) == 0;
	return n;
}

/* Add s to its server's list. 0; -1 when the server is shutting down
 * (checked under the same lock lbd_api_events_close_all takes, so no
 * stream can slip in after it); -2 at max_event_streams; -3 when s's
 * client has its share of them (*have). */
static int
reg_add(stream *s, int *have)
{
	lbd_events *ev = s->srv->events;
	int cap = s->srv->cfg.max_event_streams, r = 0;
	int share = lbd_config_share(&s->srv->cfg, cap);

	pthread_mutex_lock(&ev->lock);
	if (ev->closed) {
		r = -1;
	} else if (cap > 0 && ev->open >= cap) {
		r = -2;
	} else if (share > 0 && share < cap &&
		   (*have = client_streams(ev, s)) >= share) {
		r = -3;
	} else {
		ev->open++;
		s->next = ev->head;
		if (ev->head != NULL)
			ev->head->prev = s;
		ev->head = s;
	}
	pthread_mutex_unlock(&ev->lock);
	return r;
}

static void
reg_remove(stream *s)
{
	lbd_events *ev = s->srv->events;

	pthread_mutex_lock(&ev->lock);
	if (s->prev != NULL || ev->head == s)
		ev->open--;
	if (s->prev != NULL)
		s->prev->next = s->next;
	else if (ev->head == s)
		ev->head = s->next;
	if (s->next != NULL)
		s->next->prev = s->prev;
	s->prev = s->next = NULL;
	pthread_mutex_unlock(&ev->lock);
}

void
lbd_api_events_close_all(lbd_server *srv)
{
	lbd_events *ev = srv->events;

	if (ev == NULL)
		return;
	pthread_mutex_lock(&ev->lock);
	ev->closed = 1;
	for (stream *s = ev->head; s != NULL; s = s->next)
		stream_poke(s, 0, 1);
	pthread_mutex_unlock(&ev->lock);
}

static void
sse_free(void *cls)
{
	stream *s = cls;

	if (s == NULL)
		return;
	/* after these two nothing else can reach s */
	if (s->sub != NULL)
		lbd_sched_unsubscribe(s->srv->sched, s->sub);
	reg_remove(s);
	pthread_mutex_lock(&s->lock);
	s->finished = 1;
	pthread_mutex_unlock(&s->lock);
	pthread_mutex_destroy(&s->lock);
	free(s);
}

/* Stage what there is to send: the retry line first, then new events, or
 * a heartbeat comment when the timer asked and nothing else is due. */
static void
stage(stream *s, int heartbeat)
{
	int ended = 0;
	size_t n;

	s->len = s->off = 0;
	if (!s->started) {
		/* also makes MHD send the headers at once */
		n = (size_t)snprintf(s->buf, sizeof(s->buf), "retry: 3000\n\n");
		s->len = n;
		s->started = 1;
	}
	n = lbd_api_events_text(s->srv->sched, s->sub, &s->last, s->buf + s->len,
			     sizeof(s->buf) - s->len, &ended);
	s->len += n;
	if (ended)
		s->ended = 1;
	if (s->len == 0 && heartbeat) {
		memcpy(s->buf, ": keep-alive\n\n", 14);
		s->len = 14;
	}
}

static ssize_t
sse_read(void *cls, uint64_t pos, char *buf, size_t max)
{
	stream *s = cls;
	size_t n;

	(void)pos;
	for (;;) {
		int heartbeat, closing, gone;

		if (s->off < s->len) {
			n = s->len - s->off;
			if (n > max)
				n = max;
			memcpy(buf, s->buf + s->off, n);
			s->off += n;
			return (ssize_t)n;
		}
		if (s->ended)
			return MHD_CONTENT_READER_END_OF_STREAM;
		pthread_mutex_lock(&s->lock);
		heartbeat = s->heartbeat;
		closing = s->closing;
		gone = s->gone;
		s->pending = s->heartbeat = 0;
		pthread_mutex_unlock(&s->lock);
		if (gone)
			return MHD_CONTENT_READER_END_WITH_ERROR;
		if (closing)
			return MHD_CONTENT_READER_END_OF_STREAM;
		stage(s, heartbeat);
		if (s->len > 0 || s->ended)
			continue;
		/* Nothing to send. Suspend unless a wake came in since the
		 * look above (then look again): the flag is read and the
		 * suspension made under the lock the waker takes, so a wake
		 * is never lost and never resumes a running connection. */
		pthread_mutex_lock(&s->lock);
		if (s->pending || s->heartbeat || s->closing || s->gone) {
			pthread_mutex_unlock(&s->lock);
			continue;
		}
		s->suspended = 1;
		MHD_suspend_connection(s->conn);
		pthread_mutex_unlock(&s->lock);
		/* 0 with the connection suspended: MHD asks again after
		 * MHD_resume_connection, without polling meanwhile. */
		return 0;
	}
}

/* A Last-Event-ID (or ?last_event_id=): a decimal event number. */
static int
parse_event_id(const char *v, uint64_t *out)
{
	uint64_t n = 0;
	const char *p = v;

	while (*p == ' ')
		p++;
	if (*p == '\0')
		return -1;
	for (; *p >= '0' && *p <= '9'; p++) {
		if (n > (UINT64_MAX - 9) / 10)
			return -1;
		n = n * 10 + (uint64_t)(*p - '0');
	}
	while (*p == ' ')
		p++;
	if (*p != '\0')
		return -1;
	*out = n;
	return 0;
}

/* The event number a stream resumes after: the Last-Event-ID header (what
 * a reconnecting EventSource sends; it wins), else ?last_event_id, else
 * 0. 0, or -1 with the 400 answer queued (*ret). */
static int
resume_after(lbd_request *r, uint64_t *last, enum MHD_Result *ret)
{
	const char *hdr = lbd_header(r, MHD_HTTP_HEADER_LAST_EVENT_ID);
	const char *q = lbd_query(r, "last_event_id");

	*last = 0;
	if (hdr != NULL && hdr[0] != '\0') {
		if (parse_event_id(hdr, last) != 0) {
			*ret = lbd_reply_error(r, MHD_HTTP_BAD_REQUEST,
					       "bad_parameter", "Last-Event-ID",
					       "Last-Event-ID: \"%.40s\" is not an event number",
					       hdr);
			return -1;
		}
	} else if (q != NULL && parse_event_id(q, last) != 0) {
		*ret = lbd_reply_error(r, MHD_HTTP_BAD_REQUEST, "bad_parameter",
				       "last_event_id",
				       "last_event_id: \"%.40s\" is not an event number",
				       q);
		return -1;
	}
	return 0;
}

/* The answer to a stream reg_add refused (rc -1, -2 or -3; `have`: the
 * client's open streams); s is freed. */
static enum MHD_Result
refuse_stream(lbd_request *r, stream *s, int rc, int have)
{
	static const char *const hdrs[] = { MHD_HTTP_HEADER_RETRY_AFTER, "5",
					    NULL };
	const lbd_config *c = &lbd_srv(r)->cfg;

	sse_free(s);
	if (rc == -1)
		return lbd_reply_error(r, MHD_HTTP_SERVICE_UNAVAILABLE,
				       "shutting_down", NULL,
				       "the daemon is shutting down");
	if (rc == -2)
		return lbd_reply_error_hdrs(r, 429, hdrs, "too_many_streams",
					    NULL, "%s", c->max_event_streams == 1 ?
					    "1 event stream is open, the most this server keeps (max_event_streams); poll the job or retry" :
					    "the most event streams this server keeps (max_event_streams) are open; poll the job or retry");
	return lbd_reply_error_hdrs(r, 429, hdrs, "too_many_streams", NULL,
				    "this client already has %d event streams open, its share of max_event_streams %d (client_share %d%%), so that others keep room; poll the job or close one",
				    have, c->max_event_streams, c->client_share);
}

enum MHD_Result
lbd_api_job_events(lbd_request *r)
{
	const char *id = r->params[0];
	struct MHD_Response *resp;
	enum MHD_Result ret;
	uint64_t last = 0;
	int have = 0, rc;
	stream *s;

	if (r->nparams < 1 || !lbd_store_job_id_valid(id) ||
	    !lbd_auth_may_see_job(r, id))
		return lbd_reply_error(r, MHD_HTTP_NOT_FOUND, "no_such_job",
				       NULL, "no job \"%.64s\"", id);
	if (resume_after(r, &last, &ret) != 0)
		return ret;
	s = calloc(1, sizeof(*s));
	if (s == NULL)
		return lbd_reply_error(r, MHD_HTTP_SERVICE_UNAVAILABLE,
				       "out_of_memory", NULL,
				       "out of memory opening the event stream");
	if (pthread_mutex_init(&s->lock, NULL) != 0) {
		free(s);
		return lbd_reply_error(r, MHD_HTTP_SERVICE_UNAVAILABLE,
				       "out_of_memory", NULL,
				       "cannot open the event stream");
	}
	s->srv = lbd_srv(r);
	s->conn = r->conn;
	s->last = last;
	memcpy(s->id, id, sizeof(s->id));
	lbd_auth_client(r, s->client, sizeof s->client);
	s->sub = lbd_sched_subscribe(lbd_srv(r)->sched, id, sse_wake, s);
	if (s->sub == NULL) {
		sse_free(s);
		return lbd_reply_error(r, MHD_HTTP_NOT_FOUND, "no_such_job",
				       NULL, "no job \"%.64s\"", id);
	}
	rc = reg_add(s, &have);
	if (rc < 0)
		return refuse_stream(r, s, rc, have);
	resp = MHD_create_response_from_callback(MHD_SIZE_UNKNOWN, 16 * 1024,
						 sse_read, s, sse_free);
	if (resp == NULL) {
		sse_free(s);
		return MHD_NO;
	}
	/* from here the response owns s: sse_free runs when it is destroyed,
	 * whether the stream ended or the client went away */
	if (MHD_add_response_header(resp, MHD_HTTP_HEADER_CONTENT_TYPE,
				    "text/event-stream") != MHD_YES ||
	    MHD_add_response_header(resp, MHD_HTTP_HEADER_CACHE_CONTROL,
				    "no-cache") != MHD_YES ||
	    /* nginx: do not buffer the stream */
	    MHD_add_response_header(resp, "X-Accel-Buffering", "no") != MHD_YES) {
		MHD_destroy_response(resp);
		return MHD_NO;
	}
	return lbd_reply(r, MHD_HTTP_OK, resp);
}
