#!/usr/bin/env python3
"""Fault injection (issue 6): litblitd with its state dir on a small tmpfs
that fills up. A job whose frames no longer fit fails with an error naming
the frame and "No space left on device", leaving no temporary file and no
half-written frame; uploads and submits are answered 507
insufficient_storage; everything stored before keeps its bytes and is
served; once space is freed a job renders again, and a restart keeps every
finished job.

Runs in a private mount namespace (root: unshare -m; otherwise unshare -rm);
skips (77) when no tmpfs can be mounted.
"""

import os
import re
import sys

sys.dont_write_bytecode = True
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import faultkit as fk  # noqa: E402
from faultkit import R, lt  # noqa: E402

LAYERS = ["final", "base"]


def frame_url(jid, i, layer="final"):
    return "/api/v1/jobs/%s/frames/%d.png?layer=%s" % (jid, i, layer)


def fetch(d, jid, indices):
    """{(layer, i): bytes} of the given frames; raises on a non-200."""
    out = {}
    for i in indices:
        for layer in LAYERS:
            r = d.request("GET", frame_url(jid, i, layer))
            if r.status != 200:
                raise lt.DaemonError("GET frame %d %s of %s: %r"
                                     % (i, layer, jid, r))
            out[(layer, i)] = r.body
    return out


def layer_files(state, jid):
    """{frame index: set of layers on disk} of a job's folder."""
    got = {}
    for fn in os.listdir(os.path.join(state, "jobs", jid)):
        m = re.fullmatch(r"(frame|base)_(\d{4})\.png", fn)
        if m:
            layer = "final" if m.group(1) == "frame" else m.group(1)
            got.setdefault(int(m.group(2)), set()).add(layer)
    return got


def expect_507(r, what):
    e = r.error() or {}
    R.check(r.status == 507 and e.get("code") == "insufficient_storage" and
            "No space left on device" in (e.get("message") or "") and
            r.header("Retry-After") is not None,
            what + ": 507 insufficient_storage, 'No space left on device', "
            "Retry-After", r)


def body(ctx):
    mnt = ctx.path("mnt")
    fk.mount_tmpfs(mnt, "8m")
    ctx.cleanups.append(lambda: fk.umount(mnt))
    state = os.path.join(mnt, "state")
    inp = ctx.inputs(128)
    new = ctx.inputs(112, "in112")  # PNGs the store has not seen
    d = ctx.daemon("full", state_dir=state, workers=2)
    d.start()
    ex, nm = d.upload_id(inp["ex"]), d.upload_id(inp["nm"])
    job = {"exemplar": ex, "normals": nm, "frames": 4, "layers": LAYERS,
           "output": {"compression": 0}}
    a = d.submit(dict(job, name="before"))
    d.wait_job(a, timeout=60)
    frames_a = fetch(d, a, range(4))
    zip_a = d.request("GET", "/api/v1/jobs/%s/frames.zip" % a)
    before = fk.tree(state)
    before.pop("lock", None)    # the running daemon's pid: a restart's differs
    # tmpfs gives out whole pages
    size = {l: -(-len(frames_a[(l, 0)]) // 4096) * 4096 for l in LAYERS}
    per_frame = sum(size.values())
    lt.note("a frame with its layers: %d bytes on disk; %d bytes free"
            % (per_frame, fk.free_bytes(mnt)))
    fillers = []
    s = {}

    def no_room():
        # room for the job's files, two frames, and the base layer of a
        # third (written first) but not its final layer
        fillers.append(fk.fill(mnt, leave=3 * 4096 + 2 * per_frame +
                               size["base"] + size["final"] // 2))
        b = d.submit(dict(job, name="no room", frames=12))
        s["b"] = b
        st = d.wait_job(b, until=("failed",), timeout=60)
        err = st.get("error") or ""
        m = re.match(r"frame (\d+): cannot write (\S+)/jobs/%s/"
                     r"(frame|base)_(\d{4})\.png: No space left on device"
                     % b, err)
        R.check(m and int(m.group(1)) == int(m.group(4)),
                "the job fails with 'frame N: cannot write .../frame_NNNN.png:"
                " No space left on device'", err)
        done = [f["index"] for f in st.get("frames", [])]
        R.check(0 < len(done) < 12 and st["progress"]["done"] == len(done)
                and (not m or int(m.group(1)) not in done),
                "the frames rendered before the disk filled are listed, "
                "the failed one is not", "%r, %r" % (done, st["progress"]))
        s["b_done"] = done
        s["b_frames"] = fetch(d, b, done)
        R.check(all(lt.png_info(v) and lt.png_info(v)[:2] == (128, 128)
                    for v in s["b_frames"].values()),
                "each of them is served as a whole 128x128 PNG",
                sorted(s["b_frames"]))
        on_disk = layer_files(state, b)
        R.check(sorted(on_disk) == sorted(done) and
                all(v == set(LAYERS) for v in on_disk.values()),
                "on disk: every layer of the finished frames, nothing of "
                "the failed one", on_disk)
        R.check(fk.temp_files(state) == [],
                "no temporary file left in the state dir",
                fk.temp_files(state))

    def full_disk():
        fillers.append(fk.fill(mnt, leave=0))
        jobs = sorted(os.listdir(os.path.join(state, "jobs")))
        r = d.upload(new["ex"])
        expect_507(r, "POST /api/v1/assets on a full disk")
        r = d.request("GET", "/api/v1/assets/" + fk.asset_id(new["ex"]))
        R.check(r.status == 404, "the refused upload is not an asset", r)
        r = d.request("POST", "/api/v1/jobs", body=dict(job, name="full"))
        expect_507(r, "POST /api/v1/jobs (JSON) on a full disk")
        ct, mp = lt.multipart([
            ("job", None, "application/json", b'{"frames": 2}'),
            ("exemplar", "ex.png", "image/png", new["ex"]),
            ("normal", "nm.png", "image/png", new["nm"])])
        r = d.request("POST", "/api/v1/jobs", body=mp,
                      headers={"Content-Type": ct})
        expect_507(r, "POST /api/v1/jobs (multipart) on a full disk")
        R.check(sorted(os.listdir(os.path.join(state, "jobs"))) == jobs and
                fk.temp_files(state) == [],
                "no job folder, no temporary file left by the refusals",
                "%r %r" % (os.listdir(os.path.join(state, "jobs")),
                           fk.temp_files(state)))
        lst = d.get_json("/api/v1/jobs")["jobs"]
        R.check(sorted(j["id"] for j in lst) == sorted([a, s["b"]]),
                "GET /api/v1/jobs: the two jobs, nothing of the refusals",
                [j["id"] for j in lst])

    def still_serving():
        r = d.request("GET", "/healthz")
        R.check(r.status == 200, "GET /healthz on a full disk: 200", r)
        st = d.job(a)
        R.check(st["status"] == "succeeded" and
                fetch(d, a, range(4)) == frames_a,
                "the earlier job and its frames are served, same bytes",
                st["status"])
        r = d.request("GET", "/api/v1/assets/" + ex)
        R.check(r.status == 200 and r.body == inp["ex"],
                "GET of an earlier asset: same bytes", r)
        r = d.request("GET", "/api/v1/jobs/%s/frames.zip" % a)
        R.check(r.status == 200 and r.body == zip_a.body,
                "frames.zip of the earlier job: same bytes",
                "%r, %d vs %d bytes" % (r, len(r.body), len(zip_a.body)))
        after = fk.tree(state)
        R.check(not fk.changed(before, after),
                "every file stored before the disk filled is unchanged",
                fk.changed(before, after))

    def space_freed():
        for p in fillers:
            os.unlink(p)
        c = d.submit(dict(job, name="after", frames=12))
        s["c"] = c
        st = d.wait_job(c, timeout=60)
        R.check(st["status"] == "succeeded",
                "with space freed a job renders again", st["status"])
        got = fetch(d, c, s["b_done"])
        R.check(got == s["b_frames"],
                "the frames the failed job wrote equal the same frames of "
                "the new one", sorted(k for k in got
                                      if got[k] != s["b_frames"].get(k)))
        r = d.upload(new["ex"])
        R.check(r.status == 201, "the upload refused before is stored now",
                r)

    def restart():
        rc, secs, killed = d.stop()
        R.check(rc == 0 and not killed, "SIGTERM: exit 0", (rc, killed))
        d.start()
        ids = {"a": a, "b": s["b"], "c": s["c"]}
        sts = {k: d.job(ids[k]) for k in ids}
        R.check([sts[k]["status"] for k in ("a", "b", "c")] ==
                ["succeeded", "failed", "succeeded"],
                "after a restart: the jobs as they ended (succeeded, "
                "failed, succeeded)", [sts[k]["status"] for k in sts])
        R.check(fetch(d, a, range(4)) == frames_a and
                fetch(d, s["b"], s["b_done"]) == s["b_frames"],
                "after a restart: the same frame bytes", "")
        after = fk.tree(state)
        R.check(not fk.changed(before, after),
                "after a restart: every file stored before is unchanged",
                fk.changed(before, after))

    ctx.section("a job whose frames do not fit", no_room)
    ctx.section("uploads and submits on a full disk", full_disk)
    ctx.section("the daemon keeps serving what it has", still_serving)
    ctx.section("space freed", space_freed)
    ctx.section("restart", restart)
    R.check(d.alive(), "the daemon is running at the end",
            d.log_tail())


if __name__ == "__main__":
    sys.exit(fk.run(body, limit_s=180, mount_namespace=True))
