#!/usr/bin/env python3
"""Fault injection (issue 6): thousands of idle connections. The daemon,
started with the usual soft open-files limit of 1024, raises it itself and
with its default max_connections holds 3000 connections that send nothing
(fewer, but at least 1000, where the open-files limits are lower);
meanwhile it answers new requests promptly and renders a job. Connections
the clients close are released at once, the others when request_timeout
passes, and its descriptor count returns to the idle count. A daemon whose
hard open-files limit is too small for max_connections serves fewer
connections and says so; at its connection limit it logs that once, keeps
the rest waiting in the listen queue, and serves them as slots free up.
"""

import os
import resource
import select
import socket
import stat
import sys
import time

sys.dont_write_bytecode = True
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import faultkit as fk  # noqa: E402
from faultkit import R, lt  # noqa: E402

WANT = 3000         # idle connections
MIN_WANT = 1000     # fewer would not be thousands
TIMEOUT = 10        # the daemon's request_timeout here
SMALL_NOFILE = 512  # the hard limit of the second daemon


def connect_many(port, n):
    socks = []
    for _ in range(n):
        s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        s.settimeout(10)
        s.connect(("127.0.0.1", port))
        socks.append(s)
    return socks


def wait_closed(socks, timeout):
    """Wait until the daemon has closed every socket (EOF or reset);
    returns how many it closed."""
    left = {s.fileno(): s for s in socks}
    p = select.poll()
    for fd in left:
        p.register(fd, select.POLLIN)
    closed = 0
    deadline = time.monotonic() + timeout
    while left and time.monotonic() < deadline:
        for fd, _ in p.poll(500):
            s = left.get(fd)
            if s is None:
                continue
            try:
                data = s.recv(4096)
            except OSError:
                data = b""
            if data == b"":
                closed += 1
                p.unregister(fd)
                del left[fd]
    return closed


def body(ctx):
    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    if hard != resource.RLIM_INFINITY and hard < MIN_WANT + 200:
        raise fk.Skip("the hard open-files limit is %d, too low for %d "
                      "client sockets" % (hard, MIN_WANT))
    # thousands of connections from one address: no per-client share
    cfg = ("request_timeout = %d\nclient_share = 100\n"
           "max_connections_per_client = 0\n" % TIMEOUT)
    d = ctx.daemon("idle", workers=2, config=cfg)
    # the daemon inherits the common soft limit and must raise it itself
    resource.setrlimit(resource.RLIMIT_NOFILE, (min(1024, hard), hard))
    try:
        d.start()
    finally:
        resource.setrlimit(resource.RLIMIT_NOFILE, (hard, hard))
    pid = d.proc.pid
    info = d.get_json("/api/v1/info")
    maxc = info["limits"]["max_connections"]
    dsoft, dhard = fk.fd_limit(pid)
    lt.note("daemon: max_connections %d, open-files limit %s (hard %s)"
            % (maxc, dsoft, dhard))
    R.check(dsoft is None or dsoft >= min(2 * maxc + 64, dhard or dsoft),
            "the daemon raised its soft open-files limit from 1024 to fit "
            "max_connections", (dsoft, dhard, maxc))
    # thousands, as many as both sides' limits allow up to WANT
    n = min(WANT, maxc - 50, (hard if hard != resource.RLIM_INFINITY
                              else WANT + 200) - 200)
    if n < MIN_WANT:
        raise fk.Skip("room for %d connections only (max_connections %d, "
                      "hard open-files limit %s)" % (n, maxc, dhard))
    small = ctx.inputs(96)
    ex, nm = d.upload_id(small["ex"]), d.upload_id(small["nm"])
    time.sleep(1.0)
    fds0, thr0 = fk.fd_count(pid), fk.threads(pid)
    s = {}

    def hold():
        t0 = time.monotonic()
        s["socks"] = connect_many(d.port, n)
        lt.note("%d connections made in %.1f s" % (n, time.monotonic() - t0))
        ok = fk.wait_until(lambda: fk.fd_count(pid) >= fds0 + n, 20.0)
        R.check(ok, "the daemon holds %d idle connections" % n,
                "%d descriptors (%d idle)" % (fk.fd_count(pid), fds0))
        lat, codes = [], []
        for _ in range(5):
            r = d.request("GET", "/healthz", timeout=30)
            lat.append(r.elapsed)
            codes.append(r.status)
        # answered at all is the check (30 s is a hang detector); how fast
        # depends on the machine and is reported
        R.check(all(r == 200 for r in codes),
                "GET /healthz meanwhile: 5 answered, slowest in %.0f ms"
                % (max(lat) * 1e3), codes)
        conns = fk.metric(d, "litblit_http_connections")
        R.check(conns is not None and conns >= n,
                "litblit_http_connections counts them", conns)
        jid = d.submit({"exemplar": ex, "normals": nm, "frames": 4})
        R.check(d.wait_job(jid, timeout=60)["status"] == "succeeded",
                "a job renders meanwhile", "")
        lt.note("daemon RSS with them: %d KiB" % fk.rss_kib(pid))

    def release():
        socks = s["socks"]
        half = len(socks) // 2
        for x in socks[:half]:
            x.close()
        ok = fk.wait_until(
            lambda: fk.fd_count(pid) <= fds0 + len(socks) - half + 8, 20.0)
        R.check(ok, "%d connections closed by their clients are released"
                % half, "%d descriptors" % fk.fd_count(pid))
        closed = wait_closed(socks[half:], TIMEOUT + 20)
        R.check(closed == len(socks) - half,
                "the daemon closes the %d others after request_timeout "
                "(%d s)" % (len(socks) - half, TIMEOUT), closed)
        for x in socks[half:]:
            x.close()
        fds, thr = fk.settle(pid, fds0, thr0, timeout=20)
        R.check(fds <= fds0 and thr <= thr0,
                "descriptors and threads back to the idle count (%d, %d)"
                % (fds0, thr0), "%d, %d" % (fds, thr))

    def small_limit():
        # a wrapper that lowers the hard limit, then becomes litblitd
        wrap = ctx.path("lowfd.py")
        with open(wrap, "w") as f:
            f.write("import os, resource, sys\n"
                    "resource.setrlimit(resource.RLIMIT_NOFILE, (%d, %d))\n"
                    "os.execv(%r, [%r] + sys.argv[1:])\n"
                    % (SMALL_NOFILE, SMALL_NOFILE, ctx.exe, ctx.exe))
        exe = ctx.path("litblitd-lowfd")
        with open(exe, "w") as f:
            f.write("#!/bin/sh\nexec %s %s \"$@\"\n" % (sys.executable, wrap))
        os.chmod(exe, stat.S_IRWXU)
        e = ctx.daemon("lowfd", workers=1, config="request_timeout = 5\n"
                       "client_share = 100\nmax_connections_per_client = 0\n")
        e.exe = exe
        e.start()
        fit = (SMALL_NOFILE - 64) // 2
        maxc2 = e.get_json("/api/v1/info")["limits"]["max_connections"]
        log = ctx.log(e)
        R.check(maxc2 == fit and "max_connections 4096 lowered to %d" % fit
                in log,
                "with a hard open-files limit of %d: max_connections lowered "
                "to %d, and the log says why" % (SMALL_NOFILE, fit),
                (maxc2, [l for l in log.splitlines() if "lowered" in l]))
        socks = connect_many(e.port, fit + 20)
        at = fk.wait_until(lambda: "connection limit reached" in ctx.log(e),
                           10.0)
        R.check(at, "reaching it is logged ('connection limit reached')", "")
        # a request behind the queue is served once the idle ones time out
        r = e.request("GET", "/healthz", timeout=60)
        R.check(r.status == 200, "a request made at the limit is answered "
                "(after %.1f s)" % r.elapsed, r)
        for x in socks:
            x.close()
        below = fk.wait_until(lambda: "below the connection limit again"
                              in ctx.log(e), 20.0)
        R.check(below, "getting below it is logged", "")
        lines = [l for l in ctx.log(e).splitlines()
                 if "connection limit reached" in l]
        R.check(len(lines) == 1, "'limit reached' is logged once, not per "
                "connection", len(lines))
        R.check("Too many open files" not in ctx.log(e),
                "never out of descriptors", "")

    ctx.section("%d idle connections held" % n, hold)
    ctx.section("released by clients and by request_timeout", release)
    ctx.section("an open-files limit too small for max_connections",
                small_limit)
    R.check(d.alive(), "the daemon is running at the end", "")


if __name__ == "__main__":
    sys.exit(fk.run(body, limit_s=180))
