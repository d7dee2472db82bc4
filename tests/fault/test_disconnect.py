#!/usr/bin/env python3
"""Fault injection (issue 6): clients that go away in the middle. Uploads
(a raw PNG, a multipart job, a chunked body) cut after half their body;
downloads (frames.zip, a large frame) closed after a few kilobytes; event
streams closed after their first event, also streams of a queued job that
send nothing for a while. Each way of leaving is tried with a normal close
(FIN) and with a reset (SO_LINGER 0). Afterwards the daemon holds as many
descriptors and threads as when it was idle, nothing of a cut upload is
stored (no asset, no job, no temporary file), and everything works as
before.
"""

import io
import os
import sys
import time
import zipfile

sys.dont_write_bytecode = True
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import faultkit as fk  # noqa: E402
from faultkit import R, lt  # noqa: E402

ROUNDS = 8
LAYERS = ["final", "base", "detail"]
SLOW = {"edits": {"posterize": 256}}


def head(method, path, headers):
    lines = ["%s %s HTTP/1.1" % (method, path), "Host: 127.0.0.1"]
    lines += ["%s: %s" % kv for kv in headers.items()]
    return ("\r\n".join(lines) + "\r\n\r\n").encode()


def cut(d, data, k, recv=0):
    """Send `data` (a request) on a new connection, read `recv` bytes of
    the answer, and leave: a reset on odd k, a plain close on even k."""
    s = fk.raw_connect(d.port, linger0=bool(k % 2))
    try:
        s.sendall(data)
        got = 0
        while got < recv:
            b = s.recv(min(65536, recv - got))
            if not b:
                break
            got += len(b)
        return got
    finally:
        s.close()


def body(ctx):
    d = ctx.daemon("disc", workers=1)
    d.start()
    pid = d.proc.pid
    inp = ctx.inputs(256)
    small = ctx.inputs(96)
    half = ctx.inputs(200, "in200")     # never uploaded whole until the end
    ex, nm = d.upload_id(inp["ex"]), d.upload_id(inp["nm"])
    sex, snm = d.upload_id(small["ex"]), d.upload_id(small["nm"])
    j = d.submit({"name": "big", "exemplar": ex, "normals": nm, "frames": 12,
                  "layers": LAYERS, "output": {"compression": 0}})
    d.wait_job(j, timeout=120)
    zurl = "/api/v1/jobs/%s/frames.zip" % j
    furl = "/api/v1/jobs/%s/frames/3.png?layer=detail" % j
    # warm up every path once, then take the idle counts
    full_zip = d.request("GET", zurl, timeout=60)
    big_frame = d.request("GET", furl)
    lt.sse_read(d, "/api/v1/jobs/%s/events" % j, timeout=30)
    lt.note("frames.zip %d bytes, a frame %d bytes"
            % (len(full_zip.body), len(big_frame.body)))
    time.sleep(1.0)
    fds0, thr0 = fk.fd_count(pid), fk.threads(pid)
    jobs0 = sorted(os.listdir(os.path.join(d.state_dir, "jobs")))
    lt.note("idle: %d descriptors, %d threads" % (fds0, thr0))
    slow = {"exemplar": sex, "normals": snm, "frames": 2000, **SLOW}
    # one worker and at most two running jobs: the third stays queued
    s1 = d.submit(dict(slow, name="slow 1"))
    s2 = d.submit(dict(slow, name="slow 2"))
    q = d.submit(dict(slow, name="queued"))

    def uploads():
        png = half["ex"]
        raw = head("POST", "/api/v1/assets",
                   {"Content-Type": "image/png",
                    "Content-Length": len(png)}) + png[:len(png) // 2]
        ct, mp = lt.multipart([
            ("job", None, "application/json", b'{"frames": 2}'),
            ("exemplar", "ex.png", "image/png", png),
            ("normal", "nm.png", "image/png", half["nm"])])
        multi = head("POST", "/api/v1/jobs",
                     {"Content-Type": ct, "Content-Length": len(mp)}) + \
            mp[:len(mp) // 2]
        chunked = head("POST", "/api/v1/assets",
                       {"Content-Type": "image/png",
                        "Transfer-Encoding": "chunked"}) + \
            b"".join(b"%x\r\n%s\r\n" % (len(c), c)
                     for c in (png[i:i + 4096]
                               for i in range(0, len(png) // 2, 4096)))
        for k in range(ROUNDS):
            cut(d, raw, k)
            cut(d, multi, k)
            cut(d, chunked, k)
        time.sleep(0.5)
        r = d.request("GET", "/api/v1/assets/" + fk.asset_id(png))
        R.check(r.status == 404, "no asset from the cut uploads", r)
        R.check(sorted(os.listdir(os.path.join(d.state_dir, "jobs"))) ==
                sorted(jobs0 + [s1, s2, q]),
                "no job from the cut multipart submissions", "")
        # (the running jobs' folders have their frames' temporary files)
        tmps = fk.temp_files(os.path.join(d.state_dir, "assets"))
        R.check(tmps == [], "no temporary file in the assets folder", tmps)

    def downloads():
        got = [cut(d, head("GET", zurl, {}), k, recv=200000)
               for k in range(ROUNDS)]
        got += [cut(d, head("GET", furl, {}), k, recv=3000)
                for k in range(ROUNDS)]
        R.check(all(g > 0 for g in got),
                "%d downloads began, each closed after a few kilobytes"
                % len(got), got)

    def streams():
        n = 0
        for k in range(ROUNDS):
            # the first event of a running job, then away
            s = fk.raw_connect(d.port, linger0=bool(k % 2))
            s.sendall(head("GET", "/api/v1/jobs/%s/events" % s1,
                           {"Accept": "text/event-stream"}))
            data = b""
            while b"event:" not in data:
                b = s.recv(4096)
                if not b:
                    break
                data += b
            n += b"event:" in data
            s.close()
        for k in range(4):
            # a queued job's stream: "retry:", then nothing for a while
            s = fk.raw_connect(d.port, linger0=bool(k % 2))
            s.sendall(head("GET", "/api/v1/jobs/%s/events" % q,
                           {"Accept": "text/event-stream"}))
            data = b""
            while b"retry:" not in data:
                b = s.recv(4096)
                if not b:
                    break
                data += b
            n += b"retry:" in data
            s.close()
        R.check(n == ROUNDS + 4, "%d event streams opened and left" % n, n)

    def settled():
        # a suspended stream's hang-up is noticed at its next event or
        # heartbeat (15 s)
        fds, thr = fk.settle(pid, fds0, thr0, timeout=45)
        R.check(fds <= fds0, "descriptors back to the idle count (%d)"
                % fds0, "%d now:\n%s" % (fds, "\n".join(fk.fd_names(pid))))
        R.check(thr <= thr0, "threads back to the idle count (%d)" % thr0,
                thr)
        conns = fk.metric(d, "litblit_http_connections")
        R.check(conns == 1, "litblit_http_connections is 1 (this request)",
                conns)

    def still_serving():
        for jid in (s1, s2, q):
            d.request("POST", "/api/v1/jobs/%s/cancel" % jid)
        r = d.upload(half["ex"])
        R.check(r.status == 201, "a whole upload of the same PNG: 201", r)
        r = d.request("GET", zurl, timeout=60)
        try:
            z = zipfile.ZipFile(io.BytesIO(r.body))
            ok = z.testzip() is None and len(z.namelist()) == 12 * 3
        except zipfile.BadZipFile as e:
            ok = False
            lt.note(e)
        R.check(r.status == 200 and ok and r.body == full_zip.body,
                "frames.zip in full: a valid zip, the same bytes as before",
                r)
        r = d.request("GET", furl)
        R.check(r.body == big_frame.body, "the frame in full: same bytes", r)
        resp, evs, _ = lt.sse_read(d, "/api/v1/jobs/%s/events" % q,
                                   timeout=30)
        R.check(evs and evs[-1]["event"] == "done",
                "an event stream to its end ('done')",
                [e["event"] for e in evs][-3:])
        R.check(d.request("GET", "/healthz").status == 200,
                "GET /healthz: 200", "")

    ctx.section("clients that leave mid-upload", uploads)
    ctx.section("clients that leave mid-download", downloads)
    ctx.section("clients that leave mid-stream", streams)
    ctx.section("nothing leaked", settled)
    ctx.section("the daemon serves as before", still_serving)


if __name__ == "__main__":
    sys.exit(fk.run(body, limit_s=180))
