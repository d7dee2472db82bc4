/* The in-process litblitd of the HTTP fuzz targets: started as
 * src/server/main.c starts it (tokens, store, scheduler, HTTP), with limits
 * small enough that any job an input manages to submit renders in
 * milliseconds, and an exchange of one connection per input. */
#include <config.h>

#include "fuzz_daemon.h"

#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include <linux/sockios.h>

#include "core/clock.h"
#include "core/sample.h"
#include "fuzz.h"
#include "fuzz_util.h"
#include "io/job.h"
#include "io/png.h"
#include "server/api/auth.h"
#include "server/api/api.h"

/* Limits: 64x64 images, 4 frames, k <= 16, 4 queued jobs, 256 KiB bodies. */
#define FZ_MAX_PIXELS 4096
#define FZ_MAX_FRAMES 4
#define FZ_MAX_K 16
#define FZ_MAX_QUEUED 4
#define FZ_MAX_UPLOAD (256 * 1024)
#define FZ_ASSET_SIZE 32

#define REPLY_KEEP (64 * 1024)	/* reply bytes kept for the checks */
#define EXCHANGE_MS 5000	/* no reply by then: a hang (or a very slow
				 * answer: waiting on up to HANG_MS tells) */
#define HANG_MS 30000		/* one exchange at most (SSE of a running job) */
#define DRAIN_MS 200		/* then half-close even if the daemon still
				 * has unread bytes (it stopped reading) */
#define CLEAN_EVERY 256		/* exchanges between clean-ups */
#define MAX_MARKS 64		/* marks expanded per input */

static struct {
	int started;
	char dir[PATH_MAX];
	lbd_server srv;
	char exemplar[LBD_ASSET_ID_LEN + 1];
	char normal[LBD_ASSET_ID_LEN + 1];
	char job[LBD_JOB_ID_LEN + 1];
	unsigned long exchanges;
	int verbose;		/* LB_FUZZ_VERBOSE set: a line per reply */
} d;

static double
now_ms(void)
{
	return lb_clock_mono() * 1e3;
}

static void
sleep_ms(int ms)
{
	struct timespec ts = { ms / 1000, (long)(ms % 1000) * 1000000L };

	nanosleep(&ts, NULL);
}

/* ---- the fixed job and its assets ---- */

static void
put_image(lb_image *img, int depth, char *id, lb_error *err)
{
	lb_raster *r;
	unsigned char *png = NULL;
	size_t len = 0;
	int created;

	if (img == NULL)
		fz_fail("sample image: %s", err->msg);
	r = lb_raster_from_image(img, depth, err);
	if (r == NULL || lb_png_encode(r, 1, &png, &len, err) != 0 ||
	    lbd_store_put_asset(d.srv.store, png, len, id, &created, err) != 0)
		fz_fail("storing a sample asset: %s", err->msg);
	lb_raster_free(r);
	lb_image_free(img);
	free(png);
}

static void
put_assets(void)
{
	lb_error err;

	lb_error_clear(&err);
	put_image(lb_sample_exemplar(FZ_ASSET_SIZE, 1, &err), 8, d.exemplar,
		  &err);
	put_image(lb_sample_normals(FZ_ASSET_SIZE, FZ_ASSET_SIZE, 10.0, &err),
		  16, d.normal, &err);
}

static const char *
job_status(const char *id)
{
	static char buf[32];
	json_t *doc = lbd_api_job_json(d.srv.sched, id);
	const char *s;

	if (doc == NULL)
		return NULL;
	s = json_string_value(json_object_get(doc, "status"));
	snprintf(buf, sizeof buf, "%s", s != NULL ? s : "?");
	json_decref(doc);
	return buf;
}

/* Delete every job the inputs made (all but the fixed one). */
static void
delete_other_jobs(void)
{
	json_t *list = lbd_api_jobs_json(d.srv.sched, -1, 0);
	json_t *jobs = json_object_get(list, "jobs"), *j;
	size_t i;

	json_array_foreach(jobs, i, j) {
		const char *id = json_string_value(json_object_get(j, "id"));

		if (id != NULL && strcmp(id, d.job) != 0)
			(void)lbd_sched_delete(d.srv.sched, id);
	}
	json_decref(list);
}

/* Submit the job the marks name and wait until it has rendered. */
static void
submit_fixed_job(void)
{
	char text[1024];
	const char *st;
	lb_spec spec;
	lb_error err;
	double t0;

	snprintf(text, sizeof text,
		 "{\"name\": \"fuzz job/1\", \"exemplar\": \"%s\", \"normals\": \"%s\","
		 " \"frames\": 2, \"params\": {\"k\": 4},"
		 " \"layers\": [\"final\", \"base\", \"detail\", \"clusters\","
		 " \"labels\", \"guidance\"]}",
		 d.exemplar, d.normal);
	lb_error_clear(&err);
	if (lb_job_parse(text, strlen(text), &spec, 1, NULL, NULL, &err) != 0)
		fz_fail("the fixed job: %s", err.msg);
	if (lbd_sched_submit(d.srv.sched, "test", &spec, d.job, &err) != 0) {
		/* the queue is full of the inputs' jobs: make room */
		if (err.code != LB_ELIMIT)
			fz_fail("submitting the fixed job: %s", err.msg);
		delete_other_jobs();
		if (lbd_sched_submit(d.srv.sched, "test", &spec, d.job, &err) != 0)
			fz_fail("submitting the fixed job: %s", err.msg);
	}
	lb_spec_free(&spec);
	t0 = now_ms();
	while ((st = job_status(d.job)) != NULL && strcmp(st, "succeeded") != 0) {
		if (strcmp(st, "failed") == 0 || strcmp(st, "canceled") == 0)
			fz_fail("the fixed job %s %s", d.job, st);
		if (now_ms() - t0 > 120000)
			fz_fail("the fixed job did not render in 120 s");
		sleep_ms(2);
	}
	if (st == NULL)
		fz_fail("the fixed job vanished");
}

/* The fixed job as the marks promise it: there, all frames rendered. An
 * input may have canceled or deleted it; then it is made again. */
static void
ensure_fixed_job(void)
{
	const char *st = job_status(d.job);

	if (st != NULL && strcmp(st, "succeeded") == 0)
		return;
	if (st != NULL)
		(void)lbd_sched_delete(d.srv.sched, d.job);
	put_assets();
	submit_fixed_job();
}

/* Every job but the fixed one, then the assets no job references. */
static void
clean_up(void)
{
	delete_other_jobs();
	ensure_fixed_job();
	(void)lbd_store_gc_assets(d.srv.store, 0);
}

static void
stop(void)
{
	if (!d.started)
		return;
	lbd_server_close(&d.srv, 8);
	d.started = 0;
}

void
fz_daemon_start(void)
{
	lbd_config *c = &d.srv.cfg;
	char path[PATH_MAX + 32];
	lb_error err;
	FILE *f;

	if (d.started)
		return;
	signal(SIGPIPE, SIG_IGN);
	d.verbose = getenv("LB_FUZZ_VERBOSE") != NULL;
	fz_tempdir("fuzz_daemon", d.dir, sizeof d.dir);
	lbd_config_defaults(c, 0);
	c->listen_port = 0;
	c->workers = 1;
	c->max_upload_bytes = FZ_MAX_UPLOAD;
	c->max_pixels = FZ_MAX_PIXELS;
	c->max_frames = FZ_MAX_FRAMES;
	c->max_k = FZ_MAX_K;
	c->max_queued_jobs = FZ_MAX_QUEUED;
	c->max_connections = 64;
	c->request_timeout_s = 5;
	if (snprintf(c->state_dir, sizeof c->state_dir, "%s/state", d.dir) >=
	    (int)sizeof c->state_dir ||
	    snprintf(c->tokens_file, sizeof c->tokens_file, "%s/tokens",
		     d.dir) >= (int)sizeof c->tokens_file)
		fz_fail("state dir path too long");
	snprintf(path, sizeof path, "%s", c->tokens_file);
	f = fopen(path, "w");
	if (f == NULL || fputs(FZ_TOKEN "\n", f) < 0 || fclose(f) != 0)
		fz_fail("cannot write %s", path);
	chmod(path, 0600);

	lb_error_clear(&err);
	if (lbd_config_check(c, &err) != 0)
		fz_fail("config: %s", err.msg);
	d.srv.started_at = lb_clock_real();
	if (lbd_auth_load(c->tokens_file, &d.srv.tokens, NULL, &err) != 0)
		fz_fail("tokens: %s", err.msg);
	d.srv.store = lbd_store_open(c->state_dir, &err);
	if (d.srv.store == NULL)
		fz_fail("state dir: %s", err.msg);
	d.srv.sched = lbd_sched_new(d.srv.store, c, &err);
	if (d.srv.sched == NULL)
		fz_fail("scheduler: %s", err.msg);
	if (lbd_server_listen(&d.srv, &err) != 0)
		fz_fail("http: %s", err.msg);
	d.started = 1;
	atexit(stop);	/* runs before fz_tempdir's removal (LIFO) */
	put_assets();
	submit_fixed_job();
}

/* ---- one connection ---- */

unsigned char *
fz_daemon_expand(const uint8_t *req, size_t len, size_t *outlen)
{
	static const char *const marks[] = { FZ_JOB_MARK, FZ_EXEMPLAR_MARK,
					     FZ_NORMAL_MARK };
	const char *vals[] = { d.job, d.exemplar, d.normal };
	size_t cap = len + MAX_MARKS * (LBD_ASSET_ID_LEN + 1) + 1, n = 0, i = 0;
	unsigned char *out = malloc(cap);
	int nmarks = 0, has_job = 0;

	fz_daemon_start();
	if (out == NULL)
		fz_fail("out of memory");
	while (i < len) {
		int hit = -1;

		if (req[i] == '@' && nmarks < MAX_MARKS)
			for (int k = 0; k < 3 && hit < 0; k++)
				if (len - i >= strlen(marks[k]) &&
				    memcmp(req + i, marks[k], strlen(marks[k])) == 0)
					hit = k;
		if (hit < 0) {
			out[n++] = req[i++];
			continue;
		}
		memcpy(out + n, vals[hit], strlen(vals[hit]));
		n += strlen(vals[hit]);
		i += strlen(marks[hit]);
		nmarks++;
		if (hit == 0)
			has_job = 1;
	}
	if (has_job)
		ensure_fixed_job();
	*outlen = n;
	return out;
}

/* A socketpair whose far end MHD serves as if a client had connected
 * from 127.0.0.1. Our end, non-blocking. */
static int
conn_open(void)
{
	struct sockaddr_in sa;
	int sv[2];

	if (socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, sv) != 0)
		fz_fail("socketpair: %s", strerror(errno));
	memset(&sa, 0, sizeof sa);
	sa.sin_family = AF_INET;
	sa.sin_port = htons(40000);
	sa.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
	/* MHD owns (and closes) sv[1] from here, also on failure */
	if (MHD_add_connection(d.srv.http.mhd, sv[1], (struct sockaddr *)&sa,
			       sizeof sa) != MHD_YES) {
		close(sv[0]);
		return -1;
	}
	if (fcntl(sv[0], F_SETFL, fcntl(sv[0], F_GETFL) | O_NONBLOCK) != 0)
		fz_fail("fcntl: %s", strerror(errno));
	return sv[0];
}

/* The end of the header block that starts at p (after its blank line),
 * or NULL when it has not all arrived. */
static const char *
head_end(const char *p, size_t n)
{
	for (size_t i = 0; i + 4 <= n; i++)
		if (memcmp(p + i, "\r\n\r\n", 4) == 0)
			return p + i + 4;
	return NULL;
}

/* Status of an HTTP status line at p (n bytes), or 0 when it is not one. */
static unsigned
status_of(const char *p, size_t n)
{
	unsigned code;

	if (n < 12 || (memcmp(p, "HTTP/1.1 ", 9) != 0 &&
		       memcmp(p, "HTTP/1.0 ", 9) != 0))
		return 0;
	if (p[9] < '1' || p[9] > '5' || p[10] < '0' || p[10] > '9' ||
	    p[11] < '0' || p[11] > '9')
		return 0;
	code = (unsigned)(p[9] - '0') * 100 + (unsigned)(p[10] - '0') * 10 +
	       (unsigned)(p[11] - '0');
	return code >= 100 && code <= 599 ? code : 0;
}

/* The status of the first final response in what was read: skips 1xx
 * interim responses (100 Continue). 0 while not known yet. */
static unsigned
final_status(const char *buf, size_t n)
{
	size_t off = 0;

	while (off < n) {
		const char *end;
		unsigned st = status_of(buf + off, n - off);

		if (st == 0)
			return 0;
		if (st >= 200)
			return st;
		end = head_end(buf + off, n - off);
		if (end == NULL)
			return 0;
		off = (size_t)(end - buf);
	}
	return 0;
}

/* LB_FUZZ_HANG_DUMP=FILE: the stacks of every thread (gdb) into FILE when
 * an exchange hangs, to see what the daemon waits for. */
static void
hang_dump(void)
{
	const char *path = getenv("LB_FUZZ_HANG_DUMP");
	char cmd[PATH_MAX + 128];

	if (path == NULL || strchr(path, '\'') != NULL ||
	    snprintf(cmd, sizeof cmd,
		     "gdb -p %d -batch -ex 'thread apply all bt' > '%s' 2>&1",
		     (int)getpid(), path) >= (int)sizeof cmd)
		return;
	if (system(cmd) != 0)
		fprintf(stderr, "fuzz: %s failed\n", cmd);
}

/* What any reply must be: nothing (the daemon may close on garbage), or
 * HTTP responses whose first status line is well formed; never a 500.
 * And something must happen: a connection the client has half-closed that
 * the daemon neither answers nor closes for EXCHANGE_MS is a hang. */
static void
check_reply(const fz_reply *r, const char *buf, size_t kept, double ms_first)
{
	if (r->timed_out && r->status == 0)
		fz_fail("no reply and no close in %d ms (%zu bytes: \"%.80s\")",
			HANG_MS, r->bytes, buf);
	if (ms_first > EXCHANGE_MS)
		fz_fail("the first reply byte or the close came after %.0f ms (%zu bytes: \"%.80s\")",
			ms_first, r->bytes, buf);
	if (r->bytes == 0)
		return;
	if (status_of(buf, kept) == 0)
		fz_fail("reply is not HTTP: \"%.80s\"", buf);
	if (r->status == 500)
		fz_fail("500 Internal Server Error: %s", r->head);
}

void
fz_daemon_exchange(const uint8_t *req, size_t len, fz_reply *out)
{
	size_t mlen;
	unsigned char *msg = fz_daemon_expand(req, len, &mlen);

	fz_daemon_send(msg, mlen, out);
	free(msg);
}

void
fz_daemon_send(const unsigned char *msg, size_t mlen, fz_reply *out)
{
	static char buf[REPLY_KEEP + 1];
	size_t sent = 0, kept = 0;
	double t0, all_sent = 0, first = 0;
	int fd, shut = 0, dumped = 0;

	fz_daemon_start();
	if (++d.exchanges % CLEAN_EVERY == 0)
		clean_up();
	memset(out, 0, sizeof *out);
	fd = conn_open();
	if (fd < 0)
		return;		/* connection limit: nothing was served */
	t0 = now_ms();
	for (;;) {
		struct pollfd p = { .fd = fd, .events = POLLIN };
		int timeout = 50;
		double t = now_ms();

		if (t - t0 > EXCHANGE_MS && out->bytes == 0 && !dumped) {
			dumped = 1;
			hang_dump();
		}
		if (t - t0 > HANG_MS) {
			out->timed_out = 1;
			break;
		}
		if (sent < mlen) {
			p.events |= POLLOUT;
		} else if (!shut) {
			int queued = 0;

			if (all_sent == 0)
				all_sent = t;
			/* SIOCOUTQ on a unix socket: bytes the daemon has not
			 * read yet. Half-closing only after it read them all
			 * gives MHD (edge-triggered epoll) a fresh event for
			 * the end of the stream, which it would otherwise miss
			 * when data and EOF arrive together. */
			if ((ioctl(fd, SIOCOUTQ, &queued) == 0 && queued == 0) ||
			    t - all_sent > DRAIN_MS) {
				shutdown(fd, SHUT_WR);
				shut = 1;
			} else {
				timeout = 1;
			}
		}
		if (poll(&p, 1, timeout) < 0) {
			if (errno == EINTR)
				continue;
			fz_fail("poll: %s", strerror(errno));
		}
		if (p.revents & (POLLIN | POLLHUP | POLLERR)) {
			char tmp[16384];
			ssize_t n = recv(fd, tmp, sizeof tmp, 0);

			if (n == 0 || (n < 0 && errno != EAGAIN && errno != EINTR)) {
				out->closed = 1;	/* EOF or reset */
				if (first == 0)
					first = now_ms() - t0;
				break;
			}
			if (n > 0) {
				if (first == 0)
					first = now_ms() - t0;
				size_t keep = (size_t)n;

				if (keep > REPLY_KEEP - kept)
					keep = REPLY_KEEP - kept;
				memcpy(buf + kept, tmp, keep);
				kept += keep;
				out->bytes += (size_t)n;
			}
		}
		if ((p.revents & POLLOUT) && sent < mlen) {
			ssize_t n = send(fd, msg + sent, mlen - sent, MSG_NOSIGNAL);

			if (n > 0)
				sent += (size_t)n;
			else if (n < 0 && errno != EAGAIN && errno != EINTR)
				sent = mlen;	/* the daemon stopped reading */
		}
	}
	close(fd);
	buf[kept] = '\0';
	out->status = final_status(buf, kept);
	snprintf(out->head, sizeof out->head, "%.*s",
		 (int)(kept < sizeof out->head - 1 ? kept : sizeof out->head - 1),
		 buf);
	if (d.verbose) {
		const char *body = head_end(buf, kept);

		fprintf(stderr, "fuzz: reply %u, %zu bytes, %s%s in %.1f ms: %.200s\n",
			out->status, out->bytes, out->closed ? "closed" : "open",
			out->timed_out ? ", timed out" : "", now_ms() - t0,
			body != NULL && kept - (size_t)(body - buf) < 4096 ? body : "");
	}
	check_reply(out, buf, kept, first);
}
