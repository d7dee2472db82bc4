#!/usr/bin/env python3
"""Per-client shares of the daemon's global queues (issue 23, finding 6,
and the exports' points of finding 10).

Two clients, A and B, told apart by their bearer tokens (a tokens file)
or, for connections, by their source address (127.0.0.2 and 127.0.0.3).
With client_share at its default (50 %), one client holds at most half of
each global queue, so the other always finds room:

- jobs: max_queued_jobs = 20; A's 11th unfinished job is 429 queue_full
  naming its share (client_share, max_queued_jobs), and B's job is still
  taken (202);
- event streams: max_event_streams = 100; A holds 50 streams (its
  share), /healthz answers meanwhile, A's 51st stream is 429
  too_many_streams naming its share, and B's opens (200);
- connections: max_connections = 300; A's 300 connections from 127.0.0.2
  are cut to its share (150), and B's /healthz from 127.0.0.3 answers;
- exports (with an encoder that hangs, so that they stay pending): a
  ninth variant of one job is 429 while its eight are young, A's 17th
  pending export is 429 too_many_exports naming its share, and B's export
  is queued (202);
- HEAD of an animation not made is 404 not_made and queues nothing;
  quality 41 is the variant of quality 40 (no second encode queued).

On the code before the shares, A took all 20 jobs, all 100 streams and
300 connections and 29 of the 32 exports (B's took the others), and B got
429 or no answer at all; HEAD queued an encode, quality 41 was another
variant than 40, and a ninth variant of a job was queued.
"""

import os
import select
import socket
import sys
import time

sys.dont_write_bytecode = True
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import lbtest as lt  # noqa: E402
R = lt.Report()

TOK_A = "shares-client-a-0123456789abcdef"
TOK_B = "shares-client-b-fedcba9876543210"
STREAMS = 100       # max_event_streams
CONNS = 300         # max_connections


def msg(r):
    return (r.error() or {}).get("message", "")


def submit(d, doc, token):
    return d.request("POST", "/api/v1/jobs", body=doc, token=token)


def share_assets(d, *data):
    """B uploads the same bytes as A, so that it may use them too (an
    asset belongs to the tokens that uploaded it)."""
    d.token = TOK_B
    for x in data:
        d.upload_id(x)
    d.token = TOK_A


def jobs(d, ex, big, nm):
    """A fills its share of max_queued_jobs = 20; B still gets in."""
    # A's jobs render 20 frames of 1024^2 each, so that none ends while
    # A submits (one worker; the others wait queued)
    slow = {"exemplar": ex, "normals": big, "frames": 20}
    ids, last = [], None
    for _ in range(20):
        last = submit(d, slow, TOK_A)
        if last.status != 202:
            break
        ids.append(last.json()["id"])
    R.check(len(ids) == 10, "client A gets 10 of max_queued_jobs = 20 in "
            "(its client_share of 50 %%): %d" % len(ids), len(ids))
    R.check(last is not None and last.status == 429 and
            lt.error_code(last) == "queue_full" and
            "client_share" in msg(last) and "max_queued_jobs" in msg(last)
            and last.header("Retry-After") is not None,
            "A's next job: 429 queue_full naming its share", last)
    r = submit(d, {"exemplar": ex, "normals": nm, "frames": 1}, TOK_B)
    R.check(r.status == 202, "client B's job is still taken (202), while A "
            "has its share", r)
    b_id = r.json()["id"] if r.status == 202 else None
    return ids, b_id


def streams(d, a_job, b_job):
    """A fills its share of max_event_streams = 100; B's still opens."""
    held, last = [], None
    for _ in range(STREAMS):
        c = d.connect()
        c.request("GET", "/api/v1/jobs/%s/events" % a_job,
                  headers={"Authorization": "Bearer " + TOK_A})
        r = c.getresponse()
        if r.status != 200:
            last = lt.Resp(r.status, r.headers, r.read(), 0)
            c.close()
            break
        held.append(c)
    R.check(len(held) == STREAMS // 2, "client A holds %d of "
            "max_event_streams = %d (its share): %d"
            % (STREAMS // 2, STREAMS, len(held)), len(held))
    R.check(last is not None and last.status == 429 and
            lt.error_code(last) == "too_many_streams" and
            "client_share" in msg(last), "A's next stream: 429 "
            "too_many_streams naming its share", last)
    r = None
    if b_job is not None:
        c = d.connect()
        c.request("GET", "/api/v1/jobs/%s/events" % b_job,
                  headers={"Authorization": "Bearer " + TOK_B})
        r = c.getresponse()
        c.close()
    R.check(r is not None and r.status == 200, "client B's stream opens "
            "(200) beside A's", r.status if r is not None else None)
    r = d.request("GET", "/healthz", timeout=5)
    R.check(r.status == 200, "/healthz answers while A holds its streams", r)
    for c in held:
        c.close()


def connections(d):
    """A (127.0.0.2) opens max_connections; B (127.0.0.3) answers."""
    socks = []
    for _ in range(CONNS):
        s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        s.settimeout(5)
        s.bind(("127.0.0.2", 0))
        s.connect(("127.0.0.1", d.port))
        socks.append(s)
    # those closed at once are readable (end of stream, or a reset)
    gone = set()
    deadline = time.monotonic() + 2 * lt.SLOW
    while time.monotonic() < deadline:
        ready, _, _ = select.select([s for s in socks if s not in gone],
                                    [], [], 0.2)
        for s in ready:
            try:
                if s.recv(1) == b"":
                    gone.add(s)
            except OSError:
                gone.add(s)
    closed = len(gone)
    R.check(closed == CONNS // 2, "of A's %d connections from 127.0.0.2, "
            "those past its share (%d of max_connections = %d) are closed: %d"
            % (CONNS, CONNS // 2, CONNS, closed), closed)
    got = None
    try:
        s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        s.settimeout(5 * lt.SLOW)
        s.bind(("127.0.0.3", 0))
        s.connect(("127.0.0.1", d.port))
        s.sendall(b"GET /healthz HTTP/1.1\r\nHost: 127.0.0.1\r\n"
                  b"Connection: close\r\n\r\n")
        got = s.recv(64)
        s.close()
    except OSError as e:
        got = repr(e)
    R.check(isinstance(got, bytes) and got.startswith(b"HTTP/1.1 200"),
            "client B's /healthz from 127.0.0.3 answers 200 while A holds "
            "its connections", got)
    for s in socks:
        s.close()


def exports(exe, tmp, ex, nm, conf_base):
    """Pending exports: per job, per client; HEAD; quality steps."""
    script = os.path.join(tmp, "encoder.sh")
    with open(script, "w") as f:
        f.write("#!/bin/sh\nexec sleep 120\n")
    os.chmod(script, 0o755)
    conf = os.path.join(tmp, "exports.conf")
    with open(conf, "w") as f:
        f.write(conf_base + "litblit_cli = %s\n" % script)
    d = lt.Daemon(exe, os.path.join(tmp, "state-exports"),
                  os.path.join(tmp, "exports.log"), config=conf)
    d.start()
    d.token = TOK_A
    small = {"exemplar": d.upload_id(ex), "normals": d.upload_id(nm),
             "frames": 2}
    share_assets(d, ex, nm)
    a_jobs = [d.submit(small) for _ in range(4)]
    b_job = submit(d, small, TOK_B).json()["id"]
    for j in a_jobs:
        d.wait_job(j)
    d.token = TOK_B
    d.wait_job(b_job)
    d.token = TOK_A

    def get(jid, q, token=TOK_A, method="GET", fmt="webp"):
        return d.request(method, "/api/v1/jobs/%s/animation.%s?quality=%d"
                         % (jid, fmt, q), token=token)

    def queued():
        return (d.metric("litblit_exports_queued") +
                d.metric("litblit_exports_running"))

    # HEAD never queues an encode
    before = queued()
    r = get(b_job, 50, token=TOK_B, method="HEAD")
    R.check(r.status == 404 and queued() == before,
            "HEAD of an animation not made: 404, nothing queued "
            "(exports queued or running %s -> %s)" % (before, queued()), r)
    r = d.request("GET", "/api/v1/jobs/%s/animation.webp?quality=50" % b_job,
                  token=TOK_B)
    R.check(r.status == 202, "a GET of it queues it (202)", r)

    # one job: eight variants pending, a ninth refused while they are young
    codes = [get(a_jobs[0], q).status for q in range(0, 80, 10)]
    R.check(codes == [202] * 8, "eight variants of one job are queued",
            codes)
    r = get(a_jobs[0], 80)
    R.check(r.status == 429 and lt.error_code(r) == "too_many_exports" and
            "keeps 8" in msg(r), "a ninth variant of the job: 429 "
            "too_many_exports (no eviction and re-make)", r)
    n0 = queued()
    r = get(a_jobs[0], 41)
    R.check(r.status == 202 and queued() == n0, "quality 41 is quality 40's "
            "variant: 202, no other encode queued (%s -> %s)"
            % (n0, queued()), r)
    # A's share of the 32 pending exports is 16
    taken, last = 8, None
    for jid in a_jobs[1:]:
        for q in range(0, 80, 10):
            last = get(jid, q)
            if last.status != 202:
                break
            taken += 1
        if last.status != 202:
            break
    R.check(taken == 16, "client A gets 16 exports pending, its share of "
            "32: %d" % taken, taken)
    R.check(last is not None and last.status == 429 and
            lt.error_code(last) == "too_many_exports" and
            "client_share" in msg(last), "A's next export: 429 "
            "too_many_exports naming its share", last)
    r = get(b_job, 20, token=TOK_B)
    R.check(r.status == 202, "client B's export is still queued (202)", r)
    for j in a_jobs + [b_job]:
        d.request("DELETE", "/api/v1/jobs/" + j)
    d.stop()


def body(exe, cli, tmp):
    ex, nm = lt.sample_pngs(cli, os.path.join(tmp, "in"), 48)
    big = lt.sample_pngs(cli, os.path.join(tmp, "big"), 1024)[1]
    toks = os.path.join(tmp, "tokens")
    with open(toks, "w") as f:
        f.write(TOK_A + "\n" + TOK_B + "\n")
    os.chmod(toks, 0o600)
    base = "tokens_file = %s\n" % toks
    conf = os.path.join(tmp, "shares.conf")
    with open(conf, "w") as f:
        f.write(base + "max_queued_jobs = 20\nmax_event_streams = %d\n"
                "max_connections = %d\n" % (STREAMS, CONNS))
    d = lt.Daemon(exe, os.path.join(tmp, "state"),
                  os.path.join(tmp, "shares.log"), workers=1, config=conf)
    d.start()
    d.token = TOK_A
    ex_id, big_id, nm_id = (d.upload_id(x) for x in (ex, big, nm))
    share_assets(d, ex, nm)
    got = lt.section(R, "jobs", jobs, d, ex_id, big_id, nm_id)
    a_ids, b_id = got if got else ([], None)
    if a_ids:
        lt.section(R, "event streams", streams, d, a_ids[0], b_id)
    else:
        R.fail("event streams", "no job of A to stream")
    lt.section(R, "connections", connections, d)
    for j in a_ids + ([b_id] if b_id else []):
        d.request("DELETE", "/api/v1/jobs/" + j, token=TOK_A
                  if j in a_ids else TOK_B)
    d.stop()
    lt.section(R, "exports", exports, exe, tmp, ex, nm, base)


if __name__ == "__main__":
    sys.exit(lt.run_test(R, "shares", body))
