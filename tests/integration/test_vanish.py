#!/usr/bin/env python3
"""A job never vanishes (issue 23, finding 3).

An OpenEXR normal pass (written by OpenImageIO, Debian's
python3-openimageio) whose layers have long Japanese names, submitted with
a guide.layer it lacks: the render fails with "no layer ... (layers: ...)",
a list long enough to be cut, and the names are laid out so that the cut
falls inside a three-byte character. Before the fix the message went into
the status document as it was: jansson refused the invalid UTF-8, the job
answered 404, GET /api/v1/jobs 503 out_of_memory for every client, its
event stream never sent "done", and status.json stayed "running", so the
job re-ran at every restart.

Checked here: the job ends "failed" with a readable error (the layer asked
for, the list cut on a character boundary: no U+FFFD, no \\xNN escape);
GET job 200; the list 200 and holding it; the event stream sends "done"
with the same error; status.json on disk is valid JSON saying "failed"; the daemon's log
is valid UTF-8; after a restart the job is still "failed" with the same
error and was not run again. And: a job whose status.json was damaged
while the daemon was down comes back "failed" with an error that says so,
once, not queued to run again.
"""

import json
import os
import subprocess
import sys
import time

sys.dont_write_bytecode = True
HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import lbtest as lt  # noqa: E402
R = lt.Report()

PY = "/usr/bin/python3" if os.access("/usr/bin/python3", os.X_OK) \
    else "python3"
WANT = "存在しないレイヤー"   # the guide.layer the file lacks

# Writes ARGV[1]: 8x8 half channels N.X, N.Y, N.Z (a usable normal layer,
# so the file passes any upload check) and one channel per name of
# ARGV[2:] (NAME.Y). Prints the channel names in the file's order.
WRITER = r"""
import sys
import numpy as np
import OpenImageIO as oiio
out, names = sys.argv[1], sys.argv[2:]
chans = ["N.X", "N.Y", "N.Z"] + [n + ".Y" for n in names]
spec = oiio.ImageSpec(8, 8, len(chans), "half")
spec.channelnames = tuple(chans)
px = np.zeros((8, 8, len(chans)), dtype=np.float16)
px[..., 2] = 1.0
o = oiio.ImageOutput.create(out)
if o is None or not o.open(out, spec) or not o.write_image(px):
    sys.exit("cannot write %s: %s" % (out, oiio.geterror()))
o.close()
i = oiio.ImageInput.open(out)
print("\n".join(i.spec().channelnames))
i.close()
"""


def layers_list(chans):
    """The "a, b, c" list exr_channels.c builds: distinct layers in channel order."""
    out = []
    for c in chans:
        lay = c.rsplit(".", 1)[0] if "." in c else c
        if not out or out[-1] != lay:
            out.append(lay)
    return ", ".join(out).encode()


def write_exr(tmp):
    """The EXR whose "layers:" list (256 bytes, cut to 252 + "...") is cut
    inside a character; returns (bytes, the layer names)."""
    for pad in range(3):
        names = ["%s日本語の非常に長いレイヤーの名前その%02d" % ("a" * pad, i)
                 for i in range(12)]
        path = os.path.join(tmp, "jp%d.exr" % pad)
        p = subprocess.run([PY, "-c", WRITER, path] + names,
                           capture_output=True, timeout=120)
        if p.returncode != 0:
            raise lt.DaemonError("the EXR writer failed: %s"
                                 % p.stderr.decode("utf-8", "replace"))
        lst = layers_list(p.stdout.decode().split())
        if len(lst) > 255 and 0x80 <= lst[252] <= 0xbf:
            with open(path, "rb") as f:
                return f.read(), names
    raise lt.DaemonError("no layout cuts the layer list inside a character")


def status_json(d, jid):
    with open(os.path.join(d.state_dir, "jobs", jid, "status.json"),
              "rb") as f:
        return f.read()


def wait_end(d, jid, timeout=60.0):
    """Poll GET job until it ends (or answers other than 200); returns the
    last answer."""
    deadline = time.monotonic() + timeout * lt.SLOW
    while True:
        r = d.request("GET", "/api/v1/jobs/" + jid)
        doc = r.try_json() if r.status == 200 else None
        if r.status != 200 or (doc or {}).get("status") in (
                "succeeded", "failed", "canceled") or \
                time.monotonic() > deadline:
            return r
        time.sleep(0.05)


def log_text(d):
    with open(d.log_path, "rb") as f:
        return f.read()


def vanish(d, cli, tmp):
    exr, names = write_exr(tmp)
    ex, _ = lt.sample_pngs(cli, os.path.join(tmp, "sample"), 32)
    exid = d.upload_id(ex)
    r = d.upload(exr)
    R.check(r.status in (200, 201), "the EXR with Japanese layer names is "
            "stored", r)
    nmid = r.json()["id"]
    jid = d.submit({"exemplar": exid, "normals": nmid, "frames": 1,
                    "guide": {"layer": WANT}})
    r = wait_end(d, jid)
    doc = r.try_json() or {}
    R.check(r.status == 200, "GET job: 200, not 404", r)
    err = doc.get("error") or ""
    lt.note("its error: %r" % err)
    R.check(doc.get("status") == "failed", "the job ends failed",
            doc.get("status"))
    R.check(('no layer "%s"' % WANT) in err and "(layers: N, " in err and
            names[0] in err and err.endswith("...)") and
            "\ufffd" not in err and "\\x" not in err,
            "its error names the layer asked for and lists the file's, cut "
            "on a character boundary (no U+FFFD, no \\xNN escape)", err)
    r = d.request("GET", "/api/v1/jobs")
    ids = [j.get("id") for j in (r.try_json() or {}).get("jobs", [])]
    R.check(r.status == 200 and jid in ids,
            "GET /api/v1/jobs: 200, and the job is in it", (r.status,
                                                            r.body[:300]))
    r = d.request("GET", "/api/v1/jobs?status=failed")
    ids = [j.get("id") for j in (r.try_json() or {}).get("jobs", [])]
    R.check(r.status == 200 and jid in ids,
            "GET /api/v1/jobs?status=failed: 200, the job in it", r.status)
    r, evs, _ = lt.sse_read(d, "/api/v1/jobs/%s/events" % jid, timeout=20)
    done = [e["data"] for e in evs if e["event"] == "done"]
    R.check(r.status == 200 and len(done) == 1 and
            isinstance(done[0], dict) and done[0].get("status") == "failed"
            and done[0].get("error") == err,
            "the event stream sends done: failed, with the same error",
            (r.status, [e["event"] for e in evs], done))
    raw = status_json(d, jid)
    try:
        st = json.loads(raw.decode("utf-8"))
    except ValueError as e:
        st = {"unreadable": str(e)}
    R.check(st.get("status") == "failed" and st.get("error") == err,
            "status.json: valid UTF-8 JSON, failed, the same error",
            raw[:300])
    try:
        log_text(d).decode("utf-8")
        R.ok("the daemon's log is valid UTF-8")
    except UnicodeDecodeError as e:
        R.fail("the daemon's log is valid UTF-8", e)
    return jid, err


def restart(d, jid, err):
    before = log_text(d).count(("job %s failed" % jid).encode())
    d.stop()
    d.start()
    r = d.request("GET", "/api/v1/jobs/" + jid)
    doc = r.try_json() or {}
    R.check(r.status == 200 and doc.get("status") == "failed" and
            doc.get("error") == err,
            "after a restart the job is still failed, with the same error",
            (r.status, doc.get("status"), doc.get("error")))
    time.sleep(1.0 * lt.SLOW)
    after = log_text(d).count(("job %s failed" % jid).encode())
    R.check(before == 1 and after == 1,
            "... and it was not run again (one 'failed' line in the log)",
            (before, after))


def damaged(d, cli, tmp):
    ex, nm = lt.sample_pngs(cli, os.path.join(tmp, "small"), 16)
    exid, nmid = d.upload_id(ex), d.upload_id(nm)
    # not JSON (and not UTF-8); a NUL byte, which the store refuses to read
    bad = {"bytes": b'{"status": "runn\xff\xfe',
           "NUL": b'{"status": "failed"}\n\0'}
    jids = {}
    for what in bad:
        jids[what] = d.submit({"exemplar": exid, "normals": nmid,
                               "frames": 1})
        d.wait_job(jids[what], timeout=120)
    d.stop()
    for what, data in bad.items():
        with open(os.path.join(d.state_dir, "jobs", jids[what],
                               "status.json"), "wb") as f:
            f.write(data)
    d.start()
    errs = {}
    for what, jid in jids.items():
        r = d.request("GET", "/api/v1/jobs/" + jid)
        doc = r.try_json() or {}
        e = errs[what] = doc.get("error") or ""
        R.check(r.status == 200 and doc.get("status") == "failed" and
                "status.json could not be read at restart" in e and
                "not run again" in e and d.state_dir not in e,
                "a status.json damaged (%s) while the daemon was down: the "
                "job comes back failed, its error saying so (no path)"
                % what, (r.status, doc.get("status"), e))
    lt.note("their errors: %r" % errs)
    d.stop()
    d.start()
    for what, jid in jids.items():
        doc = d.job(jid)
        R.check(doc.get("status") == "failed" and
                doc.get("error") == errs[what] and
                log_text(d).count(("job %s: " % jid).encode() +
                                  b"status.json could not") == 1,
                "... (%s) and stays so at the next restart, written, not "
                "re-read as damaged" % what, doc)


def body(exe, cli, tmp):
    if subprocess.run([PY, "-c", "import OpenImageIO, numpy"],
                      capture_output=True).returncode != 0:
        print("skip: %s lacks OpenImageIO or numpy: install the Debian "
              "packages python3-openimageio python3-numpy" % PY)
        sys.exit(77)
    d = lt.Daemon(exe, os.path.join(tmp, "state"), os.path.join(tmp, "d.log"))
    d.start()
    got = lt.section(R, "vanish", vanish, d, cli, tmp)
    if got is not None:
        lt.section(R, "restart", restart, d, *got)
    lt.section(R, "damaged", damaged, d, cli, tmp)


if __name__ == "__main__":
    sys.exit(lt.run_test(R, "vanish", body))
