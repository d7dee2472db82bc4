/* The idempotency keys (store_idem.h): an open-addressing table keyed by
 * SHA-256(client NUL key), so that neither is kept as text, with linear
 * probing and deletion by backward shift; the log is one line a committed
 * key, "TIME KEYHASH FINGERPRINT JOBID". */
#include <config.h>

#include "server/store/store_idem.h"

#include <errno.h>
#include <fcntl.h>
#include <pthread.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <nettle/base16.h>
#include <nettle/sha2.h>

#include "io/file.h"

#define LOG_NAME "idempotency.log"
#define LOG_MAX_BYTES ((size_t)64 << 20)	/* LBD_IDEM_MAX lines and more */
#define INITIAL_SLOTS 256

enum { SLOT_EMPTY = 0, SLOT_BUSY, SLOT_DONE };

typedef struct slot {
	unsigned char h[SHA256_DIGEST_SIZE];
	unsigned char fp[LBD_IDEM_FP_LEN];
	char job[LBD_JOB_ID_LEN + 1];
	double t;		/* first used, CLOCK_REALTIME */
	int state;
} slot;

struct lbd_idem {
	pthread_mutex_t mu;
	slot *slots;
	size_t cap;		/* a power of two */
	size_t n;		/* slots in use */
	char path[4096];	/* the log, opened for each commit (a
				 * descriptor kept open for writing would
				 * keep the state dir from being remounted
				 * read-only) */
};

static void
key_hash(const char *client, const char *key, unsigned char h[SHA256_DIGEST_SIZE])
{
	struct sha256_ctx c;

	sha256_init(&c);
	sha256_update(&c, strlen(client) + 1, (const uint8_t *)client);
	sha256_update(&c, strlen(key), (const uint8_t *)key);
	sha256_digest(&c, SHA256_DIGEST_SIZE, h);
}

static size_t
home(const lbd_idem *t, const unsigned char *h)
{
	uint64_t v;

	memcpy(&v, h, sizeof v);
	return (size_t)v & (t->cap - 1);
}

/* The slot of h, or the empty slot where it would go (*found 0). */
static size_t
find(const lbd_idem *t, const unsigned char *h, int *found)
{
	size_t i = home(t, h);

	while (t->slots[i].state != SLOT_EMPTY) {
		if (memcmp(t->slots[i].h, h, SHA256_DIGEST_SIZE) == 0) {
			*found = 1;
			return i;
		}
		i = (i + 1) & (t->cap - 1);
	}
	*found = 0;
	return i;
}

/* Empty slot i, shifting back the entries whose probe ran through it. */
static void
remove_at(lbd_idem *t, size_t i)
{
	size_t j = i, mask = t->cap - 1;

	for (;;) {
		size_t k;

		j = (j + 1) & mask;
		if (t->slots[j].state == SLOT_EMPTY)
			break;
		k = home(t, t->slots[j].h);
		/* j's entry stays when its home lies cyclically in (i, j] */
		if (i <= j ? (i < k && k <= j) : (i < k || k <= j))
			continue;
		t->slots[i] = t->slots[j];
		i = j;
	}
	memset(&t->slots[i], 0, sizeof t->slots[i]);
	t->n--;
}

/* Rebuild into `cap` slots, leaving out what expired before `now` (0:
 * keep all). -1 out of memory (the table as it was). */
static int
rebuild(lbd_idem *t, size_t cap, double now)
{
	slot *old = t->slots, *s = calloc(cap, sizeof *s);
	size_t ocap = t->cap;

	if (s == NULL)
		return -1;
	t->slots = s;
	t->cap = cap;
	t->n = 0;
	for (size_t i = 0; i < ocap; i++) {
		int found;
		size_t at;

		if (old[i].state == SLOT_EMPTY ||
		    (now > 0 && old[i].state == SLOT_DONE &&
		     old[i].t + LBD_IDEM_TTL < now))
			continue;
		at = find(t, old[i].h, &found);
		t->slots[at] = old[i];
		t->n++;
	}
	free(old);
	return 0;
}

/* Room for one more entry: grown at half full; at LBD_IDEM_MAX, what
 * expired is dropped. -1 when there is none. */
static int
make_room(lbd_idem *t, double now)
{
	if (t->n >= LBD_IDEM_MAX && rebuild(t, t->cap, now) < 0)
		return -1;
	if (t->n >= LBD_IDEM_MAX)
		return -1;
	if (2 * (t->n + 1) > t->cap)
		return rebuild(t, 2 * t->cap, 0);
	return 0;
}

/* n bytes from 2n hex digits (nettle's base16); -1 for what is not. */
static int
hex_in(const char *s, unsigned char *out, size_t n)
{
	struct base16_decode_ctx c;
	size_t got = n;

	base16_decode_init(&c);
	if (!base16_decode_update(&c, &got, out, 2 * n, s) ||
	    !base16_decode_final(&c) || got != n)
		return -1;
	return 0;
}

static void
hex_out(const unsigned char *in, size_t n, char *s)
{
	base16_encode_update(s, n, in);
	s[2 * n] = '\0';
}

/* One log line as the entry e; -1 for a line that is not one. */
static int
parse_line(const char *line, slot *e)
{
	char hh[2 * SHA256_DIGEST_SIZE + 1], fh[2 * LBD_IDEM_FP_LEN + 1];

	memset(e, 0, sizeof *e);
	if (sscanf(line, "%lf %64s %64s %32s", &e->t, hh, fh, e->job) != 4 ||
	    strlen(hh) != 2 * SHA256_DIGEST_SIZE || strlen(fh) != 2 * LBD_IDEM_FP_LEN ||
	    !lbd_store_job_id_valid(e->job) ||
	    hex_in(hh, e->h, SHA256_DIGEST_SIZE) < 0 ||
	    hex_in(fh, e->fp, LBD_IDEM_FP_LEN) < 0)
		return -1;
	e->state = SLOT_DONE;
	return 0;
}

/* e as a log line into buf (at least 200 bytes); its length. */
static int
format_line(const slot *e, char *buf, size_t cap)
{
	char hh[2 * SHA256_DIGEST_SIZE + 1], fh[2 * LBD_IDEM_FP_LEN + 1];

	hex_out(e->h, SHA256_DIGEST_SIZE, hh);
	hex_out(e->fp, LBD_IDEM_FP_LEN, fh);
	return snprintf(buf, cap, "%.6f %s %s %s\n", e->t, hh, fh, e->job);
}

/* Read the log into t: later lines win, expired ones are left out. */
static int
load(lbd_idem *t, double now, lb_error *err)
{
	unsigned char *buf;
	size_t len;
	char *line, *next;

	if (access(t->path, F_OK) != 0)
		return 0;
	if (lb_file_read(t->path, LOG_MAX_BYTES, &buf, &len, err) < 0)
		return -1;
	for (line = (char *)buf; line != NULL && *line != '\0'; line = next) {
		slot e;
		size_t at;
		int found;

		next = strchr(line, '\n');
		if (next != NULL)
			*next++ = '\0';
		if (parse_line(line, &e) < 0 || e.t + LBD_IDEM_TTL < now)
			continue;
		at = find(t, e.h, &found);
		if (!found) {
			if (make_room(t, now) < 0)
				continue;
			at = find(t, e.h, &found);
			t->n++;
		}
		t->slots[at] = e;
	}
	free(buf);
	return 0;
}

/* The log rewritten with the keys kept, then opened for appending. */
static int
compact(lbd_idem *t, lb_error *err)
{
	size_t cap = t->n * 200 + 1, len = 0;
	char *text = malloc(cap);
	int rc;

	if (text == NULL)
		return lb_error_nomem(err, "idempotency keys");
	for (size_t i = 0; i < t->cap; i++)
		if (t->slots[i].state == SLOT_DONE)
			len += (size_t)format_line(&t->slots[i], text + len, cap - len);
	rc = lb_file_write_atomic(t->path, text, len, err);
	free(text);
	return rc;
}

lbd_idem *
lbd_idem_open(const char *dir, double now, lb_error *err)
{
	lbd_idem *t = calloc(1, sizeof *t);

	if (t == NULL || (t->slots = calloc(INITIAL_SLOTS, sizeof *t->slots)) == NULL) {
		free(t);
		lb_error_nomem(err, "idempotency keys");
		return NULL;
	}
	t->cap = INITIAL_SLOTS;
	pthread_mutex_init(&t->mu, NULL);
	if (snprintf(t->path, sizeof t->path, "%s/" LOG_NAME, dir) >=
	    (int)sizeof t->path) {
		lb_error_set(err, LB_EINVAL, "state_dir", "state_dir: path too long");
		lbd_idem_free(t);
		return NULL;
	}
	if (load(t, now, err) == 0)
		(void)compact(t, err);
	return t;
}

void
lbd_idem_free(lbd_idem *t)
{
	if (t == NULL)
		return;
	pthread_mutex_destroy(&t->mu);
	free(t->slots);
	free(t);
}

lbd_idem_verdict
lbd_idem_claim(lbd_idem *t, const char *client, const char *key,
	       const unsigned char fp[LBD_IDEM_FP_LEN], double now,
	       char job_id[LBD_JOB_ID_LEN + 1])
{
	unsigned char h[SHA256_DIGEST_SIZE];
	lbd_idem_verdict v = LBD_IDEM_NEW;
	size_t at;
	int found;

	key_hash(client, key, h);
	pthread_mutex_lock(&t->mu);
	at = find(t, h, &found);
	if (found && t->slots[at].state == SLOT_DONE &&
	    t->slots[at].t + LBD_IDEM_TTL < now) {
		remove_at(t, at);	/* expired: free again */
		found = 0;
	}
	if (found) {
		slot *e = &t->slots[at];

		if (e->state == SLOT_BUSY)
			v = LBD_IDEM_BUSY;
		else if (memcmp(e->fp, fp, LBD_IDEM_FP_LEN) != 0)
			v = LBD_IDEM_REUSED;
		else {
			v = LBD_IDEM_REPLAY;
			memcpy(job_id, e->job, LBD_JOB_ID_LEN + 1);
		}
	} else if (make_room(t, now) < 0) {
		v = LBD_IDEM_FULL;
	} else {
		slot *e;

		at = find(t, h, &found);
		e = &t->slots[at];
		memcpy(e->h, h, sizeof e->h);
		memcpy(e->fp, fp, sizeof e->fp);
		e->job[0] = '\0';
		e->t = now;
		e->state = SLOT_BUSY;
		t->n++;
	}
	pthread_mutex_unlock(&t->mu);
	return v;
}

int
lbd_idem_commit(lbd_idem *t, const char *client, const char *key,
		const char *job_id, lb_error *err)
{
	unsigned char h[SHA256_DIGEST_SIZE];
	char line[256];
	size_t at;
	int found, n, rc = 0;

	key_hash(client, key, h);
	pthread_mutex_lock(&t->mu);
	at = find(t, h, &found);
	if (found) {
		slot *e = &t->slots[at];

		snprintf(e->job, sizeof e->job, "%s", job_id);
		e->state = SLOT_DONE;
		n = format_line(e, line, sizeof line);
		/* one write of a short line to an O_APPEND file: whole or not
		 * at all as far as a later reader sees (parse_line drops a
		 * torn one) */
		int fd = open(t->path, O_WRONLY | O_APPEND | O_CREAT | O_CLOEXEC,
			      0600);

		if (fd < 0 || write(fd, line, (size_t)n) != n ||
		    fdatasync(fd) != 0)
			rc = lb_error_set(err, LB_EIO, NULL,
					  "%s: the key of job %s is not on disk: %s",
					  t->path, job_id, LB_STRERROR(errno));
		if (fd >= 0)
			close(fd);
	}
	pthread_mutex_unlock(&t->mu);
	return rc;
}

void
lbd_idem_release(lbd_idem *t, const char *client, const char *key)
{
	unsigned char h[SHA256_DIGEST_SIZE];
	size_t at;
	int found;

	key_hash(client, key, h);
	pthread_mutex_lock(&t->mu);
	at = find(t, h, &found);
	if (found && t->slots[at].state == SLOT_BUSY)
		remove_at(t, at);
	pthread_mutex_unlock(&t->mu);
}

size_t
lbd_idem_count(lbd_idem *t, double now)
{
	size_t n = 0;

	pthread_mutex_lock(&t->mu);
	for (size_t i = 0; i < t->cap; i++)
		n += t->slots[i].state == SLOT_DONE &&
		     t->slots[i].t + LBD_IDEM_TTL >= now;
	pthread_mutex_unlock(&t->mu);
	return n;
}
