#!/usr/bin/env python3
"""File probing keeps its errors (issue 24): the daemon's log says which
file could not be read and why, where the scheduler used to drop it.

- Recovery: an unfinished job whose frame on disk is damaged while the
  daemon is down. At the restart the frame is rendered again, and the log
  says so: "job ID: frame 2 rendered again: PATH: not a PNG file (bad
  signature)"; the job ends succeeded with the frame as it was.
- Recovery with a damaged normal map: one line for the job (not one a
  frame) naming the map's file and its problem.
- Exports: a succeeded job whose frame 0 is damaged. The answer is the
  one it was (500 store_failed "job ID: cannot read its frame 0 (final
  layer)", no path in it); the log names the file and the problem.

Before the fix (sched_recover.c's lbd_png_file_info and lbd_map_file_size,
which returned -1 and nothing else) none of these log lines existed.
"""

import json
import os
import sys

sys.dont_write_bytecode = True
HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import lbtest as lt  # noqa: E402
R = lt.Report()

JUNK = b"GIF89a: not a frame"


def log_text(d):
    with open(d.log_path, "rb") as f:
        return f.read().decode("utf-8", "replace")


def job_dir(d, jid):
    return os.path.join(d.state_dir, "jobs", jid)


def unfinish(d, jid):
    """While the daemon is down: status.json says the job is running."""
    path = os.path.join(job_dir(d, jid), "status.json")
    with open(path) as f:
        st = json.load(f)
    st["status"] = "running"
    with open(path, "w") as f:
        json.dump(st, f)


def frame_recovery(d, exid, nmid):
    jid = d.submit({"exemplar": exid, "normals": nmid, "frames": 4})
    d.wait_job(jid, timeout=120)
    frame = os.path.join(job_dir(d, jid), "frame_0002.png")
    with open(frame, "rb") as f:
        orig = f.read()
    d.stop()
    unfinish(d, jid)
    with open(frame, "wb") as f:
        f.write(JUNK)
    d.start()
    st = d.wait_job(jid, timeout=120)
    log = log_text(d)
    want = "job %s: frame 2 rendered again: %s: not a PNG file (bad " \
        "signature)" % (jid, frame)
    R.check(want in log, "the restart logs why frame 2 is rendered again, "
            "naming its file", d.log_tail(8))
    R.check(log.count("job %s: frame " % jid) == 1,
            "... and no other frame of the job", d.log_tail(8))
    with open(frame, "rb") as f:
        again = f.read()
    R.check(st["status"] == "succeeded" and again == orig,
            "the job succeeds, frame 2 rendered again as it was",
            (st["status"], len(again), len(orig)))
    return jid


def map_recovery(d, cli, exid, tmp):
    _, nm = lt.sample_pngs(cli, os.path.join(tmp, "other"), 24)
    nmid = d.upload_id(nm)
    jid = d.submit({"exemplar": exid, "normals": nmid, "frames": 3})
    d.wait_job(jid, timeout=120)
    folder = os.path.join(d.state_dir, "assets")
    found = []
    for name in lt.stored_assets(d):
        with open(os.path.join(folder, name), "rb") as f:
            if f.read() == nm:
                found.append(os.path.join(folder, name))
    R.check(len(found) == 1, "the map's asset file is in the store", found)
    asset = found[0]
    d.stop()
    unfinish(d, jid)
    with open(asset, "wb") as f:
        f.write(JUNK)
    d.start()
    st = d.wait_job(jid, until=("failed",), timeout=120)
    log = log_text(d)
    want = "job %s: frame 0 rendered again: %s: not a PNG or OpenEXR " \
        "file (unknown signature)" % (jid, asset)
    R.check(want in log, "a damaged normal map: the restart logs its file "
            "and its problem", d.log_tail(8))
    R.check(log.count("job %s: frame " % jid) == 1,
            "... once for the job, not once a frame", d.log_tail(8))
    lt.note("the job then: %s, %r" % (st["status"], st.get("error")))


def export(d, jid):
    frame = os.path.join(job_dir(d, jid), "frame_0000.png")
    with open(frame, "wb") as f:
        f.write(JUNK)
    r = d.request("GET", "/api/v1/jobs/%s/animation.gif" % jid, timeout=60)
    msg = (r.error() or {}).get("message", "")
    R.check(r.status == 500 and lt.error_code(r) == "store_failed" and
            msg == "job %s: cannot read its frame 0 (final layer)" % jid,
            "an export of a damaged frame 0: 500 store_failed, the message "
            "it was (no path)", r)
    want = "job %s: export: %s: not a PNG file (bad signature)" % (jid,
                                                                   frame)
    R.check(want in log_text(d), "... and the log names the file and its "
            "problem", d.log_tail(5))


def body(exe, cli, tmp):
    d = lt.Daemon(exe, os.path.join(tmp, "state"), os.path.join(tmp, "d.log"))
    d.start()
    ex, nm = lt.sample_pngs(cli, os.path.join(tmp, "sample"), 32)
    exid, nmid = d.upload_id(ex), d.upload_id(nm)
    jid = lt.section(R, "a damaged frame at recovery", frame_recovery, d,
                     exid, nmid)
    lt.section(R, "a damaged map at recovery", map_recovery, d, cli, exid,
               tmp)
    if jid is not None:
        lt.section(R, "an export of a damaged frame", export, d, jid)


if __name__ == "__main__":
    sys.exit(lt.run_test(R, "probe_log", body))
