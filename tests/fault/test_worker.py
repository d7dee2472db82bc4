#!/usr/bin/env python3
"""Fault injection (issue 6): a render worker failing mid-frame. The daemon
runs with tests/fault/libfaultshim.so preloaded, which the test arms while
jobs render: the next large allocation fails (ENOMEM), or the next write to
one job's frame file fails (EIO). The job hit fails with an error naming
the frame; a job rendering beside it succeeds with the same bytes as a
fault-free render; the frames written before the fault are intact; no
temporary file is left; no worker is lost (later jobs render on both
workers); a failure while a job is being prepared names its input; and a
restart without the shim keeps every job as it ended.

Skips (77) when the shim was not built or the daemon is built with a
sanitizer (its allocator cannot be interposed).
"""

import os
import re
import sys
import time

sys.dont_write_bytecode = True
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import faultkit as fk  # noqa: E402
from faultkit import R, lt  # noqa: E402

# Allocations the shim may fail: at least this large. A 384 px job's PNG
# output buffer (256 KiB) is; nothing a 128 px job allocates per frame is
# (its largest per-frame buffer, a 128x128x3 float image, is 196608 bytes;
# only its preparation allocates more).
ALLOC_MIN = 240000
SLOW = {"posterize": 256}


def shim_path():
    p = os.environ.get("LBFAULT_SHIM") or os.path.join(
        os.path.dirname(os.environ.get("LITBLITD", "")), "tests", "fault",
        "libfaultshim.so")
    return p if os.path.isfile(p) else None


def sanitized(exe):
    """1 when the daemon (the program itself: in the build tree exe is
    libtool's wrapper script around .libs/litblitd) or its liblitblit is
    built with a sanitizer."""
    d, name = os.path.split(exe)
    for path in (exe, os.path.join(d, ".libs", name),
                 os.path.join(d, ".libs", "liblitblit.so.0")):
        try:
            with open(path, "rb") as f:
                data = f.read()
        except OSError:
            continue
        if any(s in data for s in (b"__asan_init", b"__tsan_init",
                                   b"__msan_init")):
            return True
    return False


def done_list(st):
    return [f["index"] for f in st.get("frames", [])]


def arm(path, text):
    with open(path, "w") as f:
        f.write(text + "\n")


def body(ctx):
    shim = shim_path()
    if shim is None:
        raise fk.Skip("tests/fault/libfaultshim.so is not built (make check "
                      "builds it)")
    if sanitized(ctx.exe):
        raise fk.Skip("litblitd is built with a sanitizer, whose allocator "
                      "an LD_PRELOAD shim cannot replace")
    actl, wctl = ctx.path("alloc.ctl"), ctx.path("write.ctl")
    arm(actl, "0")
    arm(wctl, "0")
    big, small = ctx.inputs(384), ctx.inputs(128)
    d = ctx.daemon("worker", workers=2)
    with fk.environ(LD_PRELOAD=shim, LBSHIM_ALLOC_CTL=actl,
                    LBSHIM_ALLOC_MIN=str(ALLOC_MIN), LBSHIM_WRITE_CTL=wctl):
        d.start()
    pid = d.proc.pid
    with open("/proc/%d/maps" % pid) as f:
        R.check("libfaultshim.so" in f.read(),
                "the shim is loaded in the daemon", shim)
    bex, bnm = d.upload_id(big["ex"]), d.upload_id(big["nm"])
    sex, snm = d.upload_id(small["ex"]), d.upload_id(small["nm"])
    wdoc = {"exemplar": bex, "normals": bnm, "frames": 120}
    xdoc = {"exemplar": sex, "normals": snm, "frames": 40,
            "edits": SLOW}
    ref = {}
    for key, doc in (("w", wdoc), ("x", xdoc)):
        jid = d.submit(dict(doc, name="reference"))
        d.wait_job(jid, timeout=120)
        ref[key] = fk.frames(d, jid, range(doc["frames"]))
    base_threads = fk.threads(pid)
    jobs = {}

    def fails_mid_frame(what, arm_it, err_re):
        x = d.submit(dict(xdoc, name="beside " + what))
        w = d.submit(dict(wdoc, name=what))
        jobs[what] = (w, x)
        # both prepared (decoding the small job's exemplar allocates a
        # 128x128 float image, large enough to be hit) and rendering
        d.wait_done(x, 1, timeout=60)
        d.wait_done(w, 4, timeout=60)
        arm_it(w)
        st = d.wait_job(w, until=("failed",), timeout=60)
        err = st.get("error") or ""
        m = re.match(err_re % {"id": w}, err)
        R.check(m and int(m.group(1)) not in done_list(st),
                "%s: the job fails with an error naming the frame" % what,
                err)
        done = done_list(st)
        R.check(fk.frames(d, w, done) == {i: ref["w"][i] for i in done},
                "%s: the %d frames written before are intact" % (
                    what, len(done)), "")
        jdir = os.path.join(d.state_dir, "jobs", w)
        R.check(not [n for n in os.listdir(jdir) if n.startswith(".")],
                "%s: no temporary file left" % what, os.listdir(jdir))
        st = d.wait_job(x, timeout=120)
        R.check(st["status"] == "succeeded" and
                fk.frames(d, x, range(xdoc["frames"])) == ref["x"],
                "%s: the job rendering beside it succeeds, same bytes as a "
                "fault-free render" % what, st["status"])
        R.check(d.request("GET", "/healthz").status == 200,
                "%s: the daemon keeps serving" % what, "")

    def alloc():
        fails_mid_frame("an allocation fails",
                        lambda w: arm(actl, "1"),
                        r"frame (\d+): out of memory")

    def write_eio():
        fails_mid_frame("a frame write fails (EIO)",
                        lambda w: arm(wctl, "1 /jobs/%s/.frame_" % w),
                        r"frame (\d+): cannot write \S+/jobs/%(id)s/"
                        r"frame_\d{4}\.png: Input/output error")

    def prepare():
        arm(actl, "1")
        w = d.submit(dict(wdoc, name="prepare fails"))
        jobs["prepare"] = (w, None)
        st = d.wait_job(w, until=("failed",), timeout=60)
        # the exemplar and the map are decoded on two threads at once:
        # either may meet the failing allocation first
        R.check(re.match(r"(exemplar|normals): .*out of memory",
                         st.get("error") or "")
                and d.state_dir not in (st.get("error") or "")
                and st["progress"]["done"] == 0,
                "an allocation failing while a job is prepared: the job "
                "fails naming its input (not its path)", st.get("error"))
        arm(actl, "0")

    def no_worker_lost():
        log = ctx.log(d)
        R.check(log.count("lbshim: failing") == 3,
                "three faults were injected (the daemon's log)",
                log.count("lbshim: failing"))
        R.check(fk.threads(pid) == base_threads and
                fk.metric(d, "litblit_workers") == 2,
                "no thread lost: as many threads as before, 2 workers",
                "%s threads (%s before), %s workers" % (
                    fk.threads(pid), base_threads,
                    fk.metric(d, "litblit_workers")))
        y = d.submit(dict(xdoc, name="after"))
        busy = 0
        while d.job(y)["status"] in ("queued", "running"):
            busy = max(busy, fk.metric(d, "litblit_workers_busy") or 0)
            time.sleep(0.005)
        st = d.job(y)
        R.check(st["status"] == "succeeded" and
                fk.frames(d, y, range(40)) == ref["x"],
                "a later job succeeds with the fault-free bytes",
                st["status"])
        R.check(busy == 2, "it renders on both workers at once "
                "(litblit_workers_busy reached 2)", busy)

    def restart():
        d.stop()
        d.start()   # without the shim: the environment no longer has it
        with open("/proc/%d/maps" % d.proc.pid) as f:
            R.check("libfaultshim.so" not in f.read(),
                    "restarted without the shim", "")
        got = {k: [d.job(j)["status"] if j else None for j in v]
               for k, v in jobs.items()}
        want = {k: ["failed", "succeeded" if v[1] else None]
                for k, v in jobs.items()}
        R.check(got == want, "after a restart every job is as it ended",
                got)
        w, _ = jobs["an allocation fails"]
        done = done_list(d.job(w))
        R.check(fk.frames(d, w, done) == {i: ref["w"][i] for i in done},
                "after a restart the failed job's frames are intact", "")

    ctx.section("an allocation fails mid-frame", alloc)
    ctx.section("a frame file write fails with EIO", write_eio)
    ctx.section("an allocation fails while a job is prepared", prepare)
    ctx.section("no worker lost", no_worker_lost)
    ctx.section("restart without the shim", restart)


if __name__ == "__main__":
    sys.exit(fk.run(body, limit_s=240))
