#!/usr/bin/env python3
"""Never silently wrong, the daemon's part (issue 22):

- One daemon per state dir. A second litblitd on a state dir a running
  one uses exits 3 at once, naming the dir, the lock file and the first
  one's pid, and touches none of its jobs (it does not "recover" the
  running one); a daemon killed with -9 does not block its restart (the
  lock is the kernel's; the pid in the file is only information).
- Every error reaches the client. A request refused before its body is
  all in (413 by Content-Length and while streaming, chunked or not; 401
  and 403 before the body; 415 and the multipart 422 of a job over
  max_job_cost; 429 of the auth backoff) is answered with its status and
  its JSON error even when the client is still sending a body of several
  MiB, larger than the socket buffers: the daemon drains a bounded amount
  and closes the connection in stages (its answer first, then the rest it
  reads and drops) instead of with a reset. Several clients at once, many
  times over. Both are bounded in time too: a client that keeps sending
  after the refusal has its connection ended within seconds.

Every check asserts what a client or an operator sees: exit statuses,
messages, HTTP status codes, error codes.
"""

import os
import re
import select
import socket
import struct
import subprocess
import sys
import threading
import time
import zlib

sys.dont_write_bytecode = True
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import lbtest as lt  # noqa: E402
R = lt.Report()
SLOW = lt.SLOW
TOKEN = "trust-test-token-0123456789abcdef"


# --- one daemon per state dir ---------------------------------------------

def read_or_none(path):
    try:
        with open(path) as f:
            return f.read().strip()
    except OSError:
        return None


def state_lock(exe, cli, tmp):
    ex, nm = lt.sample_pngs(cli, os.path.join(tmp, "in"), 256)
    state = os.path.join(tmp, "shared-state")
    a = lt.Daemon(exe, state, os.path.join(tmp, "first.log"), workers=1)
    a.start()
    jid = a.submit({"exemplar": a.upload_id(ex), "normals": a.upload_id(nm),
                    "frames": 2000})
    a.wait_done(jid, 1, timeout=60)
    lock = os.path.join(state, "lock")
    held = read_or_none(lock)
    R.check(held == str(a.proc.pid), "STATE/lock holds the running "
            "daemon's pid", "%r, pid %d" % (held, a.proc.pid))

    b = lt.Daemon(exe, state, os.path.join(tmp, "second.log"), workers=1)
    b.port = lt.free_port()
    t0 = time.monotonic()
    p = subprocess.Popen(b.argv(), stdin=subprocess.DEVNULL,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        out, err = p.communicate(timeout=10 * SLOW)
        rc = p.returncode
    except subprocess.TimeoutExpired:
        p.kill()
        out, err = p.communicate()
        rc = None
    err = err.decode("utf-8", "replace")
    want = ("state dir %s is in use by another litblitd (pid %d, %s); stop "
            "it or use another --state-dir" % (state, a.proc.pid, lock))
    R.check(rc == 3, "a second litblitd on the same state dir exits 3 "
            "(%.1f s)" % (time.monotonic() - t0),
            "exit %r (None: still running after 10 s)\n%s" % (rc, err[-600:]))
    R.check(want in err, "its message names the dir, the holder's pid and "
            "the lock file", err[-600:])
    R.check("recover" not in err and "listening" not in err,
            "it neither recovered nor served anything", err[-600:])
    doc = a.job(jid)
    R.check(doc["status"] == "running" and a.alive(),
            "the first daemon's job is still running, on the first daemon",
            doc.get("status"))
    R.check(read_or_none(lock) == str(a.proc.pid),
            "the lock file still names the first daemon", read_or_none(lock))

    # kill -9: the kernel drops the lock; the file and its pid stay
    a.kill9()
    t = b.start(ready_timeout=10)
    now = read_or_none(lock)
    R.check(now == str(b.proc.pid), "after kill -9 of the first one a new "
            "daemon starts on the state dir at once (%.1f s) and takes the "
            "lock" % t, "%r, pid %d" % (now, b.proc.pid))
    doc = b.job(jid)
    R.check(doc["status"] in ("queued", "running"), "and takes the job "
            "over", doc.get("status"))
    b.request("DELETE", "/api/v1/jobs/" + jid)
    rc, _, killed = b.stop()
    R.check(rc == 0 and not killed, "it stops with 0", rc)


# --- every error reaches the client ----------------------------------------

def send_and_read(port, head, body, chunked=False, piece=65536):
    """One request by hand on its own connection: the head, then the body
    (chunked or not), tolerating a connection the server ends while we
    send; then whatever the server answered. (status, error code, how the
    sending ended) or raises OSError when nothing came back."""
    s = socket.create_connection(("127.0.0.1", port), timeout=20 * SLOW)
    sent = "all sent"
    data = b""
    try:
        try:
            s.sendall(head.encode() + b"\r\n\r\n")
            for i in range(0, len(body), piece):
                p = body[i:i + piece]
                if chunked:
                    p = b"%x\r\n" % len(p) + p + b"\r\n"
                s.sendall(p)
            if chunked:
                s.sendall(b"0\r\n\r\n")
        except OSError as e:
            sent = "%s after sending" % type(e).__name__
        try:
            while True:
                c = s.recv(65536)
                if not c:
                    break
                data += c
                h, _, rest = data.partition(b"\r\n\r\n")
                m = re.search(rb"(?im)^content-length:\s*(\d+)", h)
                if m and len(rest) >= int(m.group(1)):
                    break
        except OSError as e:
            raise OSError("%s (%s), %d bytes read" % (type(e).__name__, sent,
                                                       len(data)))
    finally:
        s.close()
    if not data:
        raise OSError("no answer (%s)" % sent)
    h, _, rest = data.partition(b"\r\n\r\n")
    status = int(h.split(b" ", 2)[1])
    m = re.search(rb'"code"\s*:\s*"([a-z_]+)"', rest)
    return status, (m.group(1).decode() if m else None), sent


def at_once(n, fn):
    """fn() in n threads at once; the results (or exceptions) in order."""
    out = [None] * n

    def run(i):
        try:
            out[i] = fn()
        except Exception as e:  # noqa: BLE001 - one result each
            out[i] = e

    ts = [threading.Thread(target=run, args=(i,)) for i in range(n)]
    for t in ts:
        t.start()
    for t in ts:
        t.join(120 * SLOW)      # a hang detector
    return out


def noise_png(side):
    """A side x side RGB PNG of random bytes (about 3 side^2 bytes)."""
    row = 3 * side
    raw = b"".join(b"\0" + os.urandom(row) for _ in range(side))
    ihdr = struct.pack(">IIBBBBB", side, side, 8, 2, 0, 0, 0)
    return (lt.PNG_SIG + lt.png_chunk(b"IHDR", ihdr) +
            lt.png_chunk(b"IDAT", zlib.compress(raw, 1)) +
            lt.png_chunk(b"IEND", b""))


def refusals(d, ex, nm):
    mib = 1 << 20
    big = os.urandom(40 * mib)      # past the limit and the drain bound
    host = "Host: 127.0.0.1:%d\r\n" % d.port
    auth = "Authorization: Bearer %s\r\n" % TOKEN
    # a job over max_job_cost with a 12 MiB normal map (noise: it does
    # not compress)
    job = lt.multipart([("job", None, "application/json",
                         b'{"frames": 2000}'),
                        ("exemplar", "ex.png", "image/png", ex),
                        ("normal", "nm.png", "image/png", noise_png(2048))])
    cases = [
        ("413 by Content-Length", 413, "too_large",
         "POST /api/v1/assets HTTP/1.1\r\n%s%sContent-Type: image/png\r\n"
         "Content-Length: %d" % (host, auth, len(big)), big, False),
        ("413 while streaming a chunked body", 413, "too_large",
         "POST /api/v1/assets HTTP/1.1\r\n%s%sContent-Type: image/png\r\n"
         "Transfer-Encoding: chunked" % (host, auth), big, True),
        ("401 before the body", 401, "unauthorized",
         "POST /api/v1/assets HTTP/1.1\r\n%sContent-Type: image/png\r\n"
         "Content-Length: %d" % (host, len(big)), big, False),
        ("401 before a chunked body", 401, "unauthorized",
         "POST /api/v1/assets HTTP/1.1\r\n%sContent-Type: image/png\r\n"
         "Transfer-Encoding: chunked" % host, big, True),
        ("403 of a foreign Origin before the body", 403, "cross_origin",
         "POST /api/v1/assets HTTP/1.1\r\n%s%sOrigin: https://evil.example"
         "\r\nContent-Type: image/png\r\nContent-Length: %d"
         % (host, auth, len(big)), big, False),
        ("415 of a body of the wrong type", 415, "unsupported_media_type",
         "POST /api/v1/assets HTTP/1.1\r\n%s%sContent-Type: text/plain\r\n"
         "Content-Length: %d" % (host, auth, 12 * mib), big[:12 * mib], False),
        ("422 of a multipart job over max_job_cost", 422, None,
         "POST /api/v1/jobs HTTP/1.1\r\n%s%sContent-Type: %s\r\n"
         "Content-Length: %d" % (host, auth, job[0], len(job[1])), job[1],
         False),
    ]
    rounds = int(os.environ.get("LB_TRUST_ROUNDS", "5"))
    for name, status, code, head, body, chunked in cases:
        bad = []
        got = 0
        for _ in range(rounds):
            for res in at_once(4, lambda: send_and_read(d.port, head, body,
                                                        chunked)):
                if isinstance(res, Exception):
                    bad.append("%s: %s" % (type(res).__name__, res))
                elif res[0] != status or (code and res[1] != code) or \
                        res[1] is None:
                    bad.append("HTTP %d %s (%s)" % res)
                else:
                    got += 1
        R.check(not bad, "%s: %d clients still sending %d MiB read HTTP %d "
                "and the JSON error each time" % (name, got, len(body) >> 20,
                                                  status),
                "%d of %d failed: %s" % (len(bad), got + len(bad),
                                         "; ".join(sorted(set(bad))[:4])))

    # a client that sends its whole body before it reads (http.client):
    # within the bounds (16 MiB) it reads the answer too
    for name, status, path, hdrs, data in (
            ("401 before an 8 MiB body", 401, "/api/v1/assets",
             {"Authorization": "Bearer wrong-but-long-enough-token"},
             big[:8 * mib]),
            ("413 by Content-Length of 16 MiB + 4 MiB", 413,
             "/api/v1/assets", {}, big[:20 * mib])):
        bad = []
        for res in at_once(4, lambda: d.request(
                "POST", path, body=data, timeout=30,
                headers=dict(hdrs, **{"Content-Type": "image/png"}))):
            if isinstance(res, Exception):
                bad.append("%s: %s" % (type(res).__name__, res))
            elif res.status != status or lt.error_code(res) is None:
                bad.append(repr(res))
        R.check(not bad, "http.client, sending all before reading: %s "
                "read by all 4" % name, "; ".join(sorted(set(bad))[:4]))

    # the backoff of wrong tokens: 429 before the body, read as well
    for i in range(12):
        d.request("GET", "/api/v1/jobs", token="wrong-token-%02d-xxxxxxxx" % i)
    head = ("POST /api/v1/assets HTTP/1.1\r\n%sAuthorization: Bearer "
            "wrong-token-99-xxxxxxxx\r\nContent-Type: image/png\r\n"
            "Content-Length: %d" % (host, len(big)))
    res = at_once(4, lambda: send_and_read(d.port, head, big))
    bad = [r for r in res if isinstance(r, Exception) or r[0] != 429 or
           r[1] != "too_many_failures"]
    R.check(not bad, "429 too_many_failures of the backoff, before a 40 MiB "
            "body: read by all 4 clients", bad)
    # and the daemon is none the worse: served, with no connection left
    r = d.request("GET", "/healthz", token="")
    R.check(r.status == 200, "the daemon serves on afterwards", r)

def trickle(port, head, first, chunked, seconds):
    """Send the head and `first` at once, then 4 KiB every 50 ms for at
    most `seconds` (a hang detector), reading what comes back meanwhile.
    Returns (status or None, error code, seconds until the daemon closed
    the connection, so that a send failed, or None if it never did)."""
    s = socket.create_connection(("127.0.0.1", port), timeout=20 * SLOW)
    data = b""
    t0 = time.monotonic()
    gone = None
    fin = False

    def frame(p):
        return b"%x\r\n" % len(p) + p + b"\r\n" if chunked else p
    try:
        s.sendall(head.encode() + b"\r\n\r\n")
        for i in range(0, len(first), 65536):
            s.sendall(frame(first[i:i + 65536]))
        piece = frame(b"t" * 4096)
        while time.monotonic() - t0 < seconds:
            r, _, _ = select.select([] if fin else [s], [], [], 0.05)
            if r:
                try:
                    c = s.recv(65536)
                except OSError:
                    c = b""
                fin = not c     # its side ended: it may still read
                data += c
                continue
            try:
                s.sendall(piece)
            except OSError:
                gone = time.monotonic() - t0
                break
        if not fin:
            s.settimeout(2)
            try:
                while True:
                    c = s.recv(65536)
                    if not c:
                        break
                    data += c
            except OSError:
                pass
    finally:
        s.close()
    m = re.match(rb"HTTP/1\.1 (\d+)", data)
    code = re.search(rb'"code"\s*:\s*"([a-z_]+)"', data)
    return (int(m.group(1)) if m else None,
            code.group(1).decode() if code else None, gone)


def bounded(d):
    """A client that refuses to stop sending cannot keep its connection:
    the drain and the lingering close are bounded in time."""
    mib = 1 << 20
    host = "Host: 127.0.0.1:%d\r\n" % d.port
    auth = "Authorization: Bearer %s\r\n" % TOKEN
    limit = 15 * SLOW      # a hang detector: the bounds are 2 s each
    st, code, ended = trickle(
        d.port, "POST /api/v1/assets HTTP/1.1\r\n%sContent-Type: image/png"
        "\r\nTransfer-Encoding: chunked" % host, b"", True, limit)
    R.check(st == 401 and code == "unauthorized" and ended is not None,
            "401, then a body that trickles on: answered, and the connection "
            "closed by the daemon (after %s s)" % (
                "%.1f" % ended if ended is not None else "never"),
            (st, code, ended))
    st, code, ended = trickle(
        d.port, "POST /api/v1/assets HTTP/1.1\r\n%s%sContent-Type: image/png"
        "\r\nTransfer-Encoding: chunked" % (host, auth),
        os.urandom(17 * mib), True, limit)
    R.check(st == 413 and code == "too_large" and ended is not None,
            "a chunked body past the limit that trickles on: 413, and the "
            "connection closed by the daemon (after %s s)" % (
                "%.1f" % ended if ended is not None else "never"),
            (st, code, ended))


def drain(exe, cli, tmp):
    ex, nm = lt.sample_pngs(cli, os.path.join(tmp, "in48"), 48)
    tok = os.path.join(tmp, "tokens")
    with open(tok, "w") as f:
        f.write(TOKEN + "\n")
    os.chmod(tok, 0o600)
    conf = os.path.join(tmp, "drain.conf")
    with open(conf, "w") as f:
        f.write("max_upload_bytes = 16M\ntokens_file = %s\n"
                "max_job_cost = 10\n" % tok)
    d = lt.Daemon(exe, os.path.join(tmp, "drain-state"),
                  os.path.join(tmp, "drain.log"), config=conf)
    d.token = TOKEN
    d.start()
    # under load: a job renders meanwhile
    jid = d.submit({"exemplar": d.upload_id(ex), "normals": d.upload_id(nm),
                    "frames": 400})
    lt.section(R, "bounded", bounded, d)
    lt.section(R, "refusals", refusals, d, ex, nm)
    d.request("DELETE", "/api/v1/jobs/" + jid)


def body(exe, cli, tmp):
    lt.section(R, "one daemon per state dir", state_lock, exe, cli, tmp)
    lt.section(R, "every error reaches the client", drain, exe, cli, tmp)


if __name__ == "__main__":
    sys.exit(lt.run_test(R, "trust", body))
