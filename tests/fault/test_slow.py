#!/usr/bin/env python3
"""Fault injection (issue 6): slow clients, one byte a second. One trickles
its request head, one its upload body, four read a frames.zip download a
byte a second through a small receive window. Meanwhile /healthz answers
(every request answered) and a job is submitted and renders; the daemon's memory does not
grow with the unread downloads (the zip is streamed, not built per
client); and with request_timeout = 3 the daemon cuts every slow client
off (after 3-5 s; only a hang detector's minute is asserted): the head and the body for being too slow (neither is
ever idle, so an idle timeout alone would never fire), the readers for not
taking what is sent.
"""

import os
import socket
import sys
import threading
import time

sys.dont_write_bytecode = True
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import faultkit as fk  # noqa: E402
from faultkit import R, lt  # noqa: E402

TIMEOUT = 3         # the daemon's request_timeout in this test
# A slow client still connected after this long is a hang: the cut comes
# 3-5 s after request_timeout; how long it took is reported, not asserted.
HANG = 60.0 * lt.SLOW
READERS = 4
LAYERS = ["final", "base", "detail"]


class Trickle(threading.Thread):
    """Send `data` a byte a second; note when the daemon ends it."""

    def __init__(self, port, data, rest=b""):
        super().__init__(daemon=True)
        self.port, self.data, self.rest = port, data, rest
        self.cut_after = None
        self.answer = b""
        self.sent = 0

    def run(self):
        s = fk.raw_connect(self.port)
        t0 = time.monotonic()
        try:
            s.sendall(self.rest)
            for b in self.data:
                s.sendall(bytes([b]))
                self.sent += 1
                s.settimeout(1.0)
                try:
                    got = s.recv(4096)
                    if got == b"":
                        break
                    self.answer += got
                except socket.timeout:
                    pass
                if time.monotonic() - t0 > HANG + 10:
                    return
        except OSError:
            pass
        self.cut_after = time.monotonic() - t0
        s.close()


class SlowReader(threading.Thread):
    """GET `path` and read one byte a second until told to stop; then read
    what is left at full speed to see whether the daemon ended the
    download (EOF or reset before all of it)."""

    def __init__(self, port, path):
        super().__init__(daemon=True)
        self.port, self.path = port, path
        self.stop = threading.Event()
        self.got = 0
        self.ended = False
        self.error = None

    def run(self):
        try:
            s = fk.raw_connect(self.port, rcvbuf=4096)
            s.sendall(("GET %s HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n"
                       % self.path).encode())
            while not self.stop.wait(1.0):
                b = s.recv(1)
                if not b:
                    self.ended = True
                    return
                self.got += 1
            s.settimeout(5.0)
            while True:
                b = s.recv(65536)
                if not b:
                    self.ended = True
                    return
                self.got += len(b)
        except (ConnectionResetError, BrokenPipeError):
            self.ended = True
        except OSError as e:
            self.error = e


def body(ctx):
    d = ctx.daemon("slow", workers=2,
                   config="request_timeout = %d\n" % TIMEOUT)
    d.start()
    pid = d.proc.pid
    big, small = ctx.inputs(384), ctx.inputs(96)
    ex, nm = d.upload_id(big["ex"]), d.upload_id(big["nm"])
    sex, snm = d.upload_id(small["ex"]), d.upload_id(small["nm"])
    j = d.submit({"exemplar": ex, "normals": nm, "frames": 12,
                  "layers": LAYERS, "output": {"compression": 0}})
    d.wait_job(j, timeout=120)
    zpath = "/api/v1/jobs/%s/frames.zip" % j
    zsize = len(d.request("GET", zpath, timeout=60).body)
    d.request("GET", zpath, timeout=60)     # warm the allocator up
    rss0 = fk.rss_kib(pid)
    lt.note("frames.zip: %d bytes; daemon RSS %d KiB" % (zsize, rss0))

    head = Trickle(d.port, b"GET /healthz HTTP/1.1\r\nHost: 127.0.0.1\r\n"
                   b"X-Slow: " + b"a" * 60 + b"\r\n\r\n")
    upload = Trickle(d.port, b"\x89PNG" + b"\0" * 200,
                     rest=b"POST /api/v1/assets HTTP/1.1\r\nHost: 127.0.0.1"
                     b"\r\nContent-Type: image/png\r\nContent-Length: "
                     b"100000\r\n\r\n")
    readers = [SlowReader(d.port, zpath) for _ in range(READERS)]
    for t in [head, upload] + readers:
        t.start()
    t0 = time.monotonic()

    lat, codes, rss = [], [], [rss0]
    jid = d.submit({"exemplar": sex, "normals": snm, "frames": 8,
                    "name": "meanwhile"})
    conns = None
    while time.monotonic() - t0 < HANG:
        r = d.request("GET", "/healthz", timeout=30)
        lat.append(r.elapsed)
        codes.append(r.status)
        rss.append(fk.rss_kib(pid))
        conns = fk.metric(d, "litblit_http_connections")
        if time.monotonic() - t0 > 2 and conns == 1:
            break     # the slow ones are gone, only this request is left
        time.sleep(0.5)
    cut_s = time.monotonic() - t0
    st = d.wait_job(jid, timeout=60)
    for t in readers:
        t.stop.set()
    for t in [head, upload] + readers:
        t.join(30)

    R.check(all(c == 200 for c in codes),
            "GET /healthz answered meanwhile (%d requests, slowest %.0f ms)"
            % (len(lat), max(lat) * 1e3), codes)
    R.check(st["status"] == "succeeded",
            "a job submitted meanwhile renders", st["status"])
    grew = (max(rss) - rss0) * 1024
    R.check(grew < zsize,
            "memory does not grow with %d unread downloads of %d bytes "
            "(RSS +%d KiB)" % (READERS, zsize, grew // 1024),
            "RSS %d -> %d KiB" % (rss0, max(rss)))
    R.check(conns == 1, "every slow client cut off, after %.0f s "
            "(litblit_http_connections back to 1)" % cut_s, conns)
    R.check(head.cut_after is not None and not head.answer,
            "a request head trickled a byte a second: closed unanswered "
            "after %s s (%d bytes sent)" % (
                "%.1f" % head.cut_after if head.cut_after else "?",
                head.sent), head.answer[:80])
    r = d.request("GET", "/api/v1/assets/" + fk.asset_id(
        b"\x89PNG" + b"\0" * 200))
    R.check(upload.cut_after is not None,
            "an upload body trickled a byte a second: closed after %s s "
            "(%d bytes sent)" % ("%.1f" % upload.cut_after
                                 if upload.cut_after else "?", upload.sent),
            upload.answer[:80])
    R.check(all(t.ended and t.got < zsize for t in readers),
            "the %d slow readers: the download ended by the daemon before "
            "its end" % READERS,
            [(t.got, t.ended, str(t.error)) for t in readers])
    log = ctx.log(d)
    R.check("request head did not arrive within" in log and
            "body too slow" in log and
            log.count("frames.zip 200") >= READERS and
            "(timed out)" in log,
            "the log says why each was cut off", "")
    r = d.request("GET", "/healthz")
    R.check(r.status == 200 and d.alive(), "the daemon serves on", r)


if __name__ == "__main__":
    sys.exit(fk.run(body, limit_s=240))
