#!/usr/bin/env python3
"""Exemplar preparation under the same clock as frames (issue 23,
finding 4): a large exemplar at a large sigma blurs for a long time
(minutes on a big one), and before the fix nothing stopped it.

- A deleted (or canceled) job's preparation stops: with one worker, a
  second job submitted after the delete (the cancel) succeeds within a
  bound, instead of waiting for the first one's blur to end.
- frame_timeout stops a slow preparation: the job fails within a bound
  with "the preparation stopped after S s: it took longer than
  frame_timeout".
- preview_timeout: two slow previews (max_previews = 2) answer 504
  timeout naming preview_timeout within preview_timeout + slack, and a
  third client's preview is served right afterwards.
- A preview that would prepare more than the whole preview cache is
  refused at once with 413 too_large naming its size and
  preview_cache_bytes, instead of being prepared and dropped at every
  repeat.

The exemplar is made here with numpy and PIL: a painted disc with alpha,
BIG pixels square. The bounds are hang detectors (scaled by LB_TEST_SLOW),
far below how long the blur takes uncut, and far above a row of it.
"""

import io
import os
import sys
import threading
import time

sys.dont_write_bytecode = True
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import lbtest as lt  # noqa: E402
R = lt.Report()

# Debian's python3 has python3-numpy and python3-pil (scripts/run installs
# them), another python3 first on PATH may not: then run under Debian's.
DEBIAN_PY = "/usr/bin/python3"
try:
    import numpy as np
    from PIL import Image
except ImportError as e:
    if os.path.realpath(sys.executable) != os.path.realpath(DEBIAN_PY) and \
            os.access(DEBIAN_PY, os.X_OK):
        os.execv(DEBIAN_PY, [DEBIAN_PY] + sys.argv)
    print("skip: %s lacks numpy or PIL (%s): install the Debian packages "
          "python3-numpy python3-pil (scripts/run check installs them)"
          % (sys.executable, e))
    sys.exit(77)

# The exemplar's side, and the sigma of the slow jobs and previews: the
# largest sigma that is still blurred exactly (above 0.1 the blur is
# cheap whatever sigma is, src/core/separate.c). 3072² at 0.1 takes about
# 40 s on one core of the loaded test machine (before the fix, sigma 1
# on 2048² took 80 s); one row of it a few tens of milliseconds.
BIG = 3072
SIGMA = 0.1


def big_exemplar(side, tag):
    """A side x side RGBA lit sphere: a disc of shaded colour with some
    brush-like noise, transparent outside; PNG bytes."""
    y, x = np.mgrid[0:side, 0:side].astype(np.float32)
    c = (side - 1) / 2.0
    r = np.hypot(x - c, y - c) / (side / 2.0)
    shade = np.clip(1.0 - r, 0.0, 1.0)
    rng = np.random.default_rng(len(tag) + side)
    noise = rng.random((side // 8 + 1, side // 8 + 1)).astype(np.float32)
    noise = np.kron(noise, np.ones((8, 8), np.float32))[:side, :side]
    rgba = np.zeros((side, side, 4), np.uint8)
    rgba[..., 0] = (60 + 180 * shade).astype(np.uint8)
    rgba[..., 1] = (40 + 120 * shade * noise).astype(np.uint8)
    rgba[..., 2] = (90 + 100 * noise).astype(np.uint8)
    rgba[..., 3] = np.where(r <= 1.0, 255, 0).astype(np.uint8)
    buf = io.BytesIO()
    Image.fromarray(rgba, "RGBA").save(buf, "PNG", compress_level=1)
    return lt.png_variant(buf.getvalue(), tag)


def preview(d, doc, timeout=60):
    return d.request("POST", "/api/v1/preview", body=doc, timeout=timeout)


def slow_job(ex, nm):
    return {"exemplar": ex, "normals": nm, "frames": 1,
            "params": {"sigma": SIGMA}}


def deleted(d, ex, nm, small_ex):
    """One worker: delete the job whose exemplar is blurring; the next
    job must not wait for that blur."""
    a = d.submit(slow_job(ex, nm))
    d.wait_job(a, until=("running",), timeout=30)
    time.sleep(1.0)   # its preparation (the blur) is under way
    doc = d.job(a)
    R.check(doc["status"] == "running" and doc["progress"]["done"] == 0,
            "the slow job is preparing (running, no frame done)", doc)
    r = d.request("DELETE", "/api/v1/jobs/" + a)
    R.check(r.status in (200, 202, 204), "DELETE answers", r)
    t0 = time.monotonic()
    b = d.submit({"exemplar": small_ex, "normals": nm, "frames": 1})
    bound = 8.0 * lt.SLOW
    try:
        d.wait_job(b, timeout=bound)
        dt = time.monotonic() - t0
        R.ok("a job submitted after the delete succeeds within %.0f s "
             "(%.1f s): the deleted job's blur stopped" % (bound, dt))
    except lt.DaemonError as e:
        R.fail("a job submitted after the delete succeeds within %.0f s"
               % bound, e)
    r = d.request("GET", "/api/v1/jobs/" + a)
    R.check(r.status == 404, "the deleted job is gone (404)", r)


def canceled(d, ex, nm, small_ex):
    """One worker: cancel the job whose exemplar is blurring; the next
    job must not wait for that blur either."""
    a = d.submit(slow_job(ex, nm))
    d.wait_job(a, until=("running",), timeout=30)
    time.sleep(1.0)
    r = d.request("POST", "/api/v1/jobs/%s/cancel" % a)
    R.check(r.status in (200, 202), "cancel answers", r)
    t0 = time.monotonic()
    b = d.submit({"exemplar": small_ex, "normals": nm, "frames": 1,
                  "lighting": {"phi": [5, 5]}})
    bound = 8.0 * lt.SLOW
    try:
        d.wait_job(b, timeout=bound)
        R.ok("a job submitted after the cancel succeeds within %.0f s "
             "(%.1f s): the canceled job's blur stopped"
             % (bound, time.monotonic() - t0))
    except lt.DaemonError as e:
        R.fail("a job submitted after the cancel succeeds within %.0f s"
               % bound, e)
    doc = d.job(a)
    R.check(doc["status"] == "canceled" and doc["progress"]["done"] == 0,
            "the canceled job says canceled, no frame done", doc)


def timed_out(d, ex, nm):
    """frame_timeout = 2 stops the blur of a job's preparation."""
    t0 = time.monotonic()
    a = d.submit(slow_job(ex, nm))
    bound = 2 + 6.0 * lt.SLOW
    doc = None
    while time.monotonic() - t0 < bound:
        doc = d.job(a)
        if doc["status"] in ("succeeded", "failed", "canceled"):
            break
        time.sleep(0.1)
    dt = time.monotonic() - t0
    err = (doc or {}).get("error") or ""
    R.check(doc is not None and doc["status"] == "failed" and dt < bound,
            "frame_timeout = 2: the slow preparation fails within %.0f s "
            "(%.1f s)" % (bound, dt), doc)
    R.check("the preparation stopped after" in err and
            "frame_timeout (2 s)" in err,
            "its error says the preparation took longer than frame_timeout",
            err)


def refused(d, ex, nm):
    """preview_cache_bytes = 16M: a preview whose preparation holds more
    is refused at once, and again at a repeat, with the sizes named."""
    doc = {"job": {"exemplar": ex, "normals": nm, "frames": 1},
           "size": 64}
    got = [preview(d, doc) for _ in range(2)]
    for i, r in enumerate(got):
        err = r.error() or {}
        msg = err.get("message", "")
        R.check(r.status == 413 and err.get("code") == "too_large" and
                "preview_cache_bytes" in msg and "%dx%d" % (BIG, BIG) in msg
                and err.get("field") == "exemplar",
                "%s preview larger than the whole cache: 413 too_large "
                "naming the exemplar's size and preview_cache_bytes"
                % ("a" if i == 0 else "its repeat:"), r)
    R.check(d.metric("litblit_preview_cache_entries") == 0,
            "nothing entered the cache",
            d.metric("litblit_preview_cache_entries"))


def previews(d, ex, nm, small_ex):
    """max_previews = 2, preview_timeout = 2: two slow previews time out
    and free their threads for a third client."""
    slow = [{"job": dict(slow_job(ex, nm), lighting={"phi": [i * 10, 60]}),
             "size": 64} for i in range(2)]
    got = [None, None]
    took = [None, None]
    start = threading.Barrier(2)
    bound = 2 + 6.0 * lt.SLOW

    def one(i):
        start.wait()
        t0 = time.monotonic()
        try:
            got[i] = preview(d, slow[i], timeout=bound + 5)
        except OSError as e:
            got[i] = e
        took[i] = time.monotonic() - t0

    ts = [threading.Thread(target=one, args=(i,)) for i in range(2)]
    for t in ts:
        t.start()
    for t in ts:
        t.join(bound + 30)
    for i in range(2):
        r = got[i]
        err = r.error() if isinstance(r, lt.Resp) else None
        R.check(isinstance(r, lt.Resp) and r.status == 504 and
                (err or {}).get("code") == "timeout" and
                "preview_timeout (2 s)" in err.get("message", "") and
                took[i] is not None and took[i] < bound,
                "slow preview %d: 504 timeout naming preview_timeout within "
                "%.0f s (%s s)" % (i + 1, bound,
                                   "%.1f" % took[i] if took[i] else "-"), r)
    t0 = time.monotonic()
    r = preview(d, {"job": {"exemplar": small_ex, "normals": nm,
                            "frames": 1}, "size": 64}, timeout=30)
    R.check(r.status == 200 and r.header("Content-Type") == "image/png",
            "a third client's preview is served afterwards (%.1f s)"
            % (time.monotonic() - t0), r)
    R.check(d.metric("litblit_previews_total", '{result="failed"}') == 2,
            "/metrics counts the two timed-out previews as failed",
            d.metric("litblit_previews_total", '{result="failed"}'))


def body(exe, cli, tmp):
    small_ex, nm = lt.sample_pngs(cli, os.path.join(tmp, "in"), 64)
    ex_png = big_exemplar(BIG, "a")
    lt.note("a %dx%d exemplar, %d bytes" % (BIG, BIG, len(ex_png)))

    # jobs: one worker, the job cost not in the way (the exemplar's share
    # of it is another test's), a small preview cache
    conf = os.path.join(tmp, "jobs.conf")
    with open(conf, "w") as f:
        f.write("max_job_cost = 0\npreview_cache_bytes = 16M\n")
    d = lt.Daemon(exe, os.path.join(tmp, "state"), os.path.join(tmp, "d.log"),
                  workers=1, config=conf)
    d.start()
    ex = d.upload_id(ex_png)
    nmid = d.upload_id(nm)
    sm = d.upload_id(small_ex)
    lt.section(R, "delete", deleted, d, ex, nmid, sm)
    lt.section(R, "cancel", canceled, d, ex, nmid, sm)
    lt.section(R, "refused", refused, d, ex, nmid)
    d.stop()

    conf = os.path.join(tmp, "timeout.conf")
    with open(conf, "w") as f:
        f.write("max_job_cost = 0\nframe_timeout = 2\nmax_previews = 2\n"
                "preview_timeout = 2\npreview_cache_bytes = 1G\n")
    t = lt.Daemon(exe, os.path.join(tmp, "state2"),
                  os.path.join(tmp, "t.log"), workers=1, config=conf)
    if lt.section(R, "start with preview_timeout", t.start) is None:
        return
    ex = t.upload_id(ex_png)
    nmid = t.upload_id(nm)
    sm = t.upload_id(small_ex)
    lt.section(R, "frame_timeout", timed_out, t, ex, nmid)
    lt.section(R, "preview_timeout", previews, t, ex, nmid, sm)


if __name__ == "__main__":
    sys.exit(lt.run_test(R, "deadlines", body))
