#!/usr/bin/env python3
"""Fault injection (issue 6): litblitd's state dir turns read-only while a
job renders (it is a bind mount on a tmpfs, remounted read-only; root
ignores permission bits, so chmod would prove nothing). The job fails with an error naming the
frame and "Read-only file system"; /readyz says not ready; uploads and
submits get a JSON error naming the cause; everything stored before is
served with the same bytes. Once the disk takes writes again the failed
job's status reaches the disk by itself, a new job renders, and a restart
after kill -9 keeps every job as it ended: the failed one is not resumed.

Runs in a private mount namespace (root: unshare -m; otherwise unshare -rm);
skips (77) when no tmpfs can be mounted.
"""

import json
import os
import re
import subprocess
import sys
import time

sys.dont_write_bytecode = True
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import faultkit as fk  # noqa: E402
from faultkit import R, lt  # noqa: E402

# posterize runs a k-means per frame: tens of milliseconds a frame at
# 128 px, so the job is caught mid-way
SLOW = {"edits": {"posterize": 256}}
FRAMES = 200


def remount(path, how, timeout=20.0):
    """mount -o remount,bind,HOW; a mount with a file open for writing
    refuses to go read-only (EBUSY), so retry until a frame write is
    between files."""
    deadline = time.monotonic() + timeout
    while True:
        try:
            fk.remount_bind(path, how)
            return
        except subprocess.CalledProcessError as e:
            if time.monotonic() > deadline:
                raise lt.DaemonError("mount -o remount,%s: %s"
                                     % (how, e.stderr.decode().strip()))
            time.sleep(0.002)


def disk_status(state, jid):
    try:
        with open(os.path.join(state, "jobs", jid, "status.json")) as f:
            return json.load(f).get("status")
    except (OSError, ValueError):
        return None


def body(ctx):
    mnt = ctx.path("mnt")
    fk.mount_tmpfs(mnt, "16m")
    ctx.cleanups.append(lambda: fk.umount(mnt))
    state = os.path.join(mnt, "state")
    fk.bind_self(state)
    inp = ctx.inputs(128)
    new = ctx.inputs(112, "in112")
    d = ctx.daemon("ro", state_dir=state, workers=2)
    d.start()
    ex, nm = d.upload_id(inp["ex"]), d.upload_id(inp["nm"])
    job = {"exemplar": ex, "normals": nm, "frames": 4}
    a = d.submit(dict(job, name="before"))
    d.wait_job(a, timeout=60)
    frames_a = fk.frames(d, a, range(4))
    s = {}

    def turns_readonly():
        b = d.submit(dict(job, **SLOW, name="cut short", frames=FRAMES))
        s["b"] = b
        d.wait_done(b, 3, timeout=60)
        remount(state, "ro")
        s["before"] = fk.tree(state)
        st = d.wait_job(b, until=("failed",), timeout=60)
        err = st.get("error") or ""
        m = re.match(r"frame (\d+): cannot write \S+/jobs/%s/frame_(\d{4})"
                     r"\.png: Read-only file system" % b, err)
        R.check(m and int(m.group(1)) == int(m.group(2)),
                "the running job fails with 'frame N: cannot write "
                ".../frame_NNNN.png: Read-only file system'", err)
        s["b_done"] = [f["index"] for f in st["frames"]]
        R.check(3 <= len(s["b_done"]) < FRAMES,
                "the frames rendered before are listed", st["progress"])
        lt.note("job failed after %d frames; status.json on disk: %s"
                % (len(s["b_done"]), disk_status(state, b)))

    def refusals():
        r = d.request("GET", "/readyz")
        R.check(r.status == 503 and "not writable" in
                ((r.error() or {}).get("message") or ""),
                "GET /readyz: 503, the state dir is not writable", r)
        r = d.request("GET", "/healthz")
        R.check(r.status == 200, "GET /healthz: 200 (alive)", r)
        for what, r in (
                ("POST /api/v1/assets", d.upload(new["ex"])),
                ("POST /api/v1/jobs", d.request(
                    "POST", "/api/v1/jobs", body=dict(job, name="ro")))):
            e = r.error() or {}
            R.check(r.status >= 500 and e.get("code") and
                    "Read-only file system" in (e.get("message") or ""),
                    what + " on a read-only state dir: 5xx JSON error "
                    "naming 'Read-only file system'", r)
        r = d.request("GET", "/api/v1/assets/" + fk.asset_id(new["ex"]))
        R.check(r.status == 404, "the refused upload is not an asset", r)

    def reads():
        R.check(d.job(a)["status"] == "succeeded" and
                fk.frames(d, a, range(4)) == frames_a,
                "the earlier job's frames are served, same bytes", "")
        r = d.request("GET", "/api/v1/assets/" + nm)
        R.check(r.status == 200 and r.body == inp["nm"],
                "GET of an asset: same bytes", r)
        r = d.request("GET", "/api/v1/jobs/%s/frames.zip" % s["b"])
        R.check(r.status == 200 and r.body[:2] == b"PK",
                "frames.zip of the failed job: its frames", r)
        s["b_frames"] = fk.frames(d, s["b"], s["b_done"])

    def writable_again():
        remount(state, "rw")
        # the failed job's final status could not be written; the daemon
        # writes it by itself once it can
        got = fk.wait_until(lambda: disk_status(state, s["b"]) == "failed",
                            20.0, 0.2)
        R.check(got, "the failed job's status.json says 'failed' once the "
                "disk takes writes again", disk_status(state, s["b"]))
        R.check(d.request("GET", "/readyz").status == 200,
                "GET /readyz: 200 again", "")
        after = fk.tree(state)
        bad = [p for p in fk.changed(s["before"], after)
               if p != "jobs/%s/status.json" % s["b"]]
        R.check(not bad, "no file stored before was changed (but the failed "
                "job's status)", bad)
        r = d.upload(new["ex"])
        R.check(r.status == 201, "an upload is stored again", r)
        c = d.submit(dict(job, **SLOW, name="after", frames=FRAMES))
        s["c"] = c
        R.check(d.wait_job(c, timeout=90)["status"] == "succeeded",
                "a new job renders", "")
        R.check(fk.frames(d, c, s["b_done"]) == s["b_frames"],
                "the frames the failed job wrote equal the new job's", "")

    def restart():
        # kill -9: what is on disk is all a restart has (a SIGTERM would
        # write every status on the way out)
        d.kill9()
        d.start()
        got = [d.job(j)["status"] for j in (a, s["b"], s["c"])]
        R.check(got == ["succeeded", "failed", "succeeded"],
                "after kill -9 and a restart every job is as it ended; the "
                "failed one is not resumed", got)
        time.sleep(0.5)
        st = d.job(s["b"])
        R.check(st["status"] == "failed" and
                [f["index"] for f in st["frames"]] == s["b_done"],
                "the failed job renders nothing more after the restart",
                st["progress"])
        R.check(fk.frames(d, a, range(4)) == frames_a and
                fk.frames(d, s["b"], s["b_done"]) == s["b_frames"],
                "after a restart: the same frame bytes", "")

    ctx.section("the state dir turns read-only mid-job", turns_readonly)
    ctx.section("writes refused with a clear error", refusals)
    ctx.section("reads served", reads)
    ctx.section("writable again", writable_again)
    ctx.section("restart", restart)
    R.check(d.alive(), "the daemon is running at the end", d.log_tail())


if __name__ == "__main__":
    sys.exit(fk.run(body, limit_s=180, mount_namespace=True))
