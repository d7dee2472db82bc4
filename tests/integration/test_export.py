#!/usr/bin/env python3
"""GET /api/v1/jobs/{id}/animation.{webp,mp4,webm,gif} (issue 16, part 1):
a succeeded job's frames as one animation, made once on the worker pool.

- Before the job has succeeded: 409 not_ready, saying how far it is (and
  for a canceled job that it never will be).
- The first request is answered 202 + Retry-After (queued or encoding),
  then 200 with the file: its type, ETag, Content-Disposition and
  Accept-Ranges; decoded by decoders that are not litblit's
  (tests/cli/check_anim.py: Pillow, webpmux, ffprobe, ffmpeg) it is the
  job's frames: the lossless WebP pixel for pixel, the MP4 within a PSNR
  bound on the background asked for, the WebM with alpha, the GIF with
  its delays; frame count, size and fps each time.
- Made once: a burst of requests for a new variant is one encode
  (/metrics), and the file stays the same (ETag, 304 for If-None-Match).
- Byte ranges: 206 with the bytes asked for, a suffix range, 416 past the
  end, If-Range with another tag gives the whole file.
- Bad requests name the parameter: an unknown format, quality, background
  or layer (422 invalid_export), a layer the job does not render (409
  layer_not_rendered), a GIF of a 60 fps job (422, fps), no such job
  (404); an animation over max_job_cost is refused naming the budget.
- An encoder that fails is 500 export_failed quoting it, without the
  daemon's paths, and the next request tries again; one that hangs is
  killed when its job is deleted, while the daemon goes on answering.
- At most 8 variants are kept a job; they go with the job. While the 8
  are young (LBD_EXPORT_KEEP_S), another is 429, not made by evicting one;
  quality goes in steps of 10.
- kill -9 of the daemon during a long encode: the encoder dies with it.
"""

import hashlib
import json
import os
import subprocess
import sys
import threading
import time

sys.dont_write_bytecode = True
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import lbtest as lt  # noqa: E402
R = lt.Report()

CHECK_ANIM = os.path.join(os.path.dirname(os.path.abspath(__file__)),
                          "..", "cli", "check_anim.py")
# Debian's python3, with python3-pil (scripts/run installs it), not
# another on PATH
PY = "/usr/bin/python3" if os.access("/usr/bin/python3", os.X_OK) \
    else sys.executable
FRAMES = 6
FPS = 12


def url(jid, fmt, query=""):
    return "/api/v1/jobs/%s/animation.%s%s" % (jid, fmt, query)


def fetch(d, jid, fmt, query="", timeout=60.0):
    """GET until the answer is not 202: (the first answer, the last)."""
    first = r = d.request("GET", url(jid, fmt, query), timeout=60)
    deadline = time.monotonic() + timeout * lt.SLOW
    while r.status == 202 and time.monotonic() < deadline:
        time.sleep(0.1)
        r = d.request("GET", url(jid, fmt, query), timeout=60)
    return first, r


def msg_of(r):
    """The message of an error answer, or ""."""
    return (r.error() or {}).get("message", "")


def job_dir(d, jid):
    return os.path.join(d.state_dir, "jobs", jid)


def exports_in(d, jid):
    return sorted(f for f in os.listdir(job_dir(d, jid))
                  if f.startswith("animation_"))


def write_conf(tmp, name, text):
    path = os.path.join(tmp, name)
    with open(path, "w") as f:
        f.write(text)
    return path


def check_file(tmp, fmt, body, jdir, extra=()):
    """check_anim.py on an answer's bytes against the job's frames."""
    path = os.path.join(tmp, "got." + fmt)
    with open(path, "wb") as f:
        f.write(body)
    p = subprocess.run([PY, CHECK_ANIM, fmt, path, jdir,
                        "--frames", str(FRAMES), "--fps", str(FPS)] +
                       list(extra), capture_output=True, text=True,
                       timeout=300)
    return p.returncode == 0, (p.stdout + p.stderr).strip()


def made(d, fmt, result="made"):
    return d.metric("litblit_exports_total",
                    '{format="%s",result="%s"}' % (fmt, result)) or 0


def not_ready(d, ex, nm):
    # a job of many frames is still queued or running right after it is
    # submitted
    jid = d.submit({"exemplar": ex, "normals": nm, "frames": 400,
                    "name": "long"})
    r = d.request("GET", url(jid, "webp"))
    R.check(r.status == 409 and lt.error_code(r) == "not_ready" and
            "once it has succeeded" in msg_of(r) and
            " frames done" in msg_of(r),
            "a job still rendering: 409 not_ready saying how far it is",
            r)
    d.request("POST", "/api/v1/jobs/%s/cancel" % jid)
    d.wait_job(jid, until=("canceled",))
    r = d.request("GET", url(jid, "mp4"))
    R.check(r.status == 409 and lt.error_code(r) == "not_ready" and
            "canceled" in msg_of(r),
            "a canceled job: 409 not_ready, it never has one", r)
    R.check(d.request("DELETE", "/api/v1/jobs/" + jid).status == 204,
            "the long job deleted")


def formats(d, tmp, jid, name):
    jdir = job_dir(d, jid)
    types = {"webp": "image/webp", "mp4": "video/mp4",
             "webm": "video/webm", "gif": "image/gif"}
    # 64 px frames of fine strokes: 4:2:0 chroma costs a few dB more than
    # at the CLI test's sizes; a wrong background would be under 10 dB
    checks = {"webp": (), "mp4": ("--background", "000000",
                                  "--min-psnr", "26", "--max-psnr", "10"),
              "webm": ("--min-psnr", "25"), "gif": ("--min-psnr", "20")}
    queries = {"mp4": "?background=000000"}
    got = {}
    for fmt in ("webp", "mp4", "webm", "gif"):
        first, r = fetch(d, jid, fmt, queries.get(fmt, ""))
        R.check(first.status == 202 and first.header("Retry-After") == "1" and
                first.json().get("status") in ("queued", "encoding") and
                first.json().get("format") == fmt,
                "%s: the first request is 202 (queued or encoding) with "
                "Retry-After: 1" % fmt, first)
        R.check(r.status == 200 and r.header("Content-Type") == types[fmt],
                "%s: then 200 %s" % (fmt, types[fmt]), r)
        if r.status != 200:
            continue
        got[fmt] = r
        R.check(r.header("Content-Disposition") ==
                'attachment; filename="%s-final.%s"' % (name, fmt) and
                r.header("Accept-Ranges") == "bytes" and
                (r.header("ETag") or "").startswith('"%s-' % jid),
                "%s: Content-Disposition names the job, Accept-Ranges, "
                "an ETag" % fmt,
                (r.header("Content-Disposition"), r.header("ETag")))
        ok, out = check_file(tmp, fmt, r.body, jdir, checks[fmt])
        R.check(ok, "%s: decoded independently, it is the job's %d frames "
                "at %d fps (%s)" % (fmt, FRAMES, FPS,
                                    "pixel for pixel" if fmt == "webp"
                                    else "check_anim.py"), out)
    R.check(made(d, "webp") == 1 and made(d, "mp4") == 1 and
            made(d, "gif") == 1 and made(d, "webm") == 1,
            "/metrics: one encode made of each format",
            [made(d, f) for f in ("webp", "mp4", "webm", "gif")])
    secs = d.metric("litblit_export_seconds_total", '{format="mp4"}')
    R.check(secs is not None and secs > 0,
            "/metrics: the encodes' seconds", secs)
    return got


def once(d, jid, webp):
    # the same file again: no encode, the same tag, 304 for it
    before = made(d, "webp")
    r = d.request("GET", url(jid, "webp"))
    R.check(r.status == 200 and r.body == webp.body and
            r.header("ETag") == webp.header("ETag") and
            made(d, "webp") == before,
            "asked again: the same bytes and ETag, no new encode", r)
    r = d.request("GET", url(jid, "webp"),
                  headers={"If-None-Match": webp.header("ETag")})
    R.check(r.status == 304 and not r.body, "If-None-Match: 304", r)
    r = d.request("HEAD", url(jid, "webp"))
    R.check(r.status == 200 and not r.body and
            r.header("Content-Length") == str(len(webp.body)),
            "HEAD: the headers, no body", r)

    # a burst of first requests for a new variant is one encode
    n = 8
    start = threading.Barrier(n)
    codes = [None] * n

    def one(i):
        start.wait()
        codes[i] = d.request("GET", url(jid, "webp", "?quality=40")).status

    ts = [threading.Thread(target=one, args=(i,)) for i in range(n)]
    for t in ts:
        t.start()
    for t in ts:
        t.join(60)
    _, r = fetch(d, jid, "webp", "?quality=40")
    R.check(all(c in (200, 202) for c in codes) and r.status == 200 and
            made(d, "webp") == before + 1,
            "%d simultaneous requests for a lossy WebP: 202s, then one "
            "encode (/metrics)" % n, (codes, made(d, "webp") - before))
    R.check(r.status == 200 and len(r.body) < len(webp.body),
            "quality=40 is another, smaller file than the lossless one",
            (len(r.body), len(webp.body)))


def ranges(d, jid, mp4):
    body = mp4.body
    q = "?background=000000"
    r = d.request("GET", url(jid, "mp4", q), headers={"Range": "bytes=10-99"})
    R.check(r.status == 206 and r.body == body[10:100] and
            r.header("Content-Range") == "bytes 10-99/%d" % len(body),
            "Range bytes=10-99: 206 with those 90 bytes and Content-Range", r)
    r = d.request("GET", url(jid, "mp4", q), headers={"Range": "bytes=-16"})
    R.check(r.status == 206 and r.body == body[-16:],
            "Range bytes=-16: the last 16 bytes", r)
    r = d.request("GET", url(jid, "mp4", q),
                  headers={"Range": "bytes=%d-" % len(body)})
    R.check(r.status == 416 and lt.error_code(r) == "range_not_satisfiable"
            and r.header("Content-Range") == "bytes */%d" % len(body),
            "a range past the end: 416 with Content-Range: bytes */size", r)
    r = d.request("GET", url(jid, "mp4", q),
                  headers={"Range": "bytes=0-9", "If-Range": '"other"'})
    R.check(r.status == 200 and r.body == body,
            "If-Range with another tag: the whole file", r)
    r = d.request("GET", url(jid, "mp4", q),
                  headers={"Range": "bytes=0-9",
                           "If-Range": mp4.header("ETag")})
    R.check(r.status == 206 and r.body == body[:10],
            "If-Range with its tag: the range", r)


def bad(d, jid, fast_id):
    cases = [
        ("animation.avi", "", "format", "avi"),
        ("animation.webp", "?quality=abc", "quality", "0..100"),
        ("animation.webp", "?quality=101", "quality", "0..100"),
        ("animation.mp4", "?background=12345", "background", "RRGGBB"),
        ("animation.webp", "?layer=nope", "layer", "final, base"),
    ]
    for path, q, field, word in cases:
        r = d.request("GET", "/api/v1/jobs/%s/%s%s" % (jid, path, q))
        e = r.error() or {}
        R.check(r.status == 422 and e.get("code") == "invalid_export" and
                e.get("field") == field and word in e.get("message", ""),
                "%s%s: 422 invalid_export naming %s" % (path, q, field), r)
    r = d.request("GET", url(jid, "webp", "?layer=base"))
    e = r.error() or {}
    R.check(r.status == 409 and e.get("code") == "layer_not_rendered" and
            e.get("field") == "layer" and
            "final, clusters" in e.get("message", ""),
            "a layer the job does not render: 409 layer_not_rendered "
            "listing its layers", r)
    r = d.request("GET", url("0" * 32, "webp"))
    R.check(r.status == 404 and lt.error_code(r) == "no_such_job",
            "no such job: 404", r)
    r = d.request("GET", url("not-a-job", "webp"))
    R.check(r.status == 404 and lt.error_code(r) == "no_such_job",
            "not a job id: 404", r)
    # a GIF holds at most 50 fps
    r = d.request("GET", url(fast_id, "gif"))
    e = r.error() or {}
    R.check(r.status == 422 and e.get("code") == "invalid_export" and
            e.get("field") == "fps" and "50" in e.get("message", ""),
            "a GIF of a 60 fps job: 422 naming fps and the limit", r)
    _, r = fetch(d, fast_id, "webp")
    R.check(r.status == 200, "its WebP is made", r)


def layers_and_trim(d, jid):
    _, r = fetch(d, jid, "webp", "?layer=clusters")
    R.check(r.status == 200 and
            r.header("Content-Disposition", "").endswith('-clusters.webp"'),
            "another layer: the clusters as a WebP", r)
    codes = [fetch(d, jid, "webm", "?quality=%d" % q)[1].status
             for q in range(10, 100, 10)]
    files = exports_in(d, jid)
    R.check(len(files) <= 8,
            "after 9 more variants at most 8 are kept in the job's folder",
            files)
    # the eight kept are young: a ninth is refused, not made by evicting
    # one (which the next request would make again, and so on)
    before = set(files)
    _, r = fetch(d, jid, "webm", "?quality=0")
    R.check(len(files) == 8 and codes[-1] == 429 and
            r.status == 429 and lt.error_code(r) == "too_many_exports" and
            "keeps 8 animations" in msg_of(r) and
            set(exports_in(d, jid)) == before,
            "with 8 young variants kept, another is 429 too_many_exports "
            "and none is evicted", (codes, r.status, lt.error_code(r)))
    first, r = fetch(d, jid, "webm", "?quality=10")
    R.check(first.status == 200, "a kept variant is still served at once",
            first)
    h = d.request("HEAD", url(jid, "webm", "?quality=10"))
    R.check(h.status == 200 and h.header("ETag") == first.header("ETag") and
            h.body == b"", "HEAD of a made animation: 200 with its ETag, no "
            "body", (h.status, h.header("ETag")))
    _, r = fetch(d, jid, "webm", "?quality=14")
    R.check(r.status == 200 and "q10" in (r.header("ETag") or ""),
            "quality 14 is quality 10's variant (steps of 10)",
            (r.status, r.header("ETag")))


def deleted(d, jid):
    R.check(len(exports_in(d, jid)) > 0, "the job's folder holds its "
            "animations", exports_in(d, jid))
    R.check(d.request("DELETE", "/api/v1/jobs/" + jid).status == 204,
            "DELETE the job")
    deadline = time.monotonic() + 10 * lt.SLOW
    while os.path.exists(job_dir(d, jid)) and time.monotonic() < deadline:
        time.sleep(0.05)
    R.check(not os.path.exists(job_dir(d, jid)),
            "its folder, animations and all, is gone")
    r = d.request("GET", url(jid, "webp"))
    R.check(r.status == 404, "and the animation is 404", r)


def budget(exe, tmp, cli_path, ex, nm):
    """Made under the default budget, asked for under max_job_cost = 1:
    a 256^2 job of 20 frames is 1.3 megapixel-frames."""
    st = os.path.join(tmp, "budget-state")
    conf = write_conf(tmp, "budget0.conf", "litblit_cli = %s\n" % cli_path)
    d = lt.Daemon(exe, st, os.path.join(tmp, "budget.log"), config=conf)
    d.start()
    jid = d.submit({"exemplar": d.upload_id(ex), "normals": d.upload_id(nm),
                    "frames": 20, "params": {"k": 4}})
    d.wait_job(jid, timeout=120)
    d.stop()
    d.config = write_conf(tmp, "budget1.conf",
                          "litblit_cli = %s\nmax_job_cost = 1\n" % cli_path)
    d.start()
    r = d.request("GET", url(jid, "webp"))
    msg = msg_of(r) if r.status >= 400 else ""
    R.check(r.status == 422 and lt.error_code(r) == "invalid_export" and
            "max_job_cost 1" in msg and "20 frames of 256x256" in msg,
            "over max_job_cost: 422 naming the budget and the animation's "
            "cost", r)
    d.stop()


def failing(exe, tmp, ex, nm):
    """An encoder that fails, then one that hangs."""
    script = os.path.join(tmp, "encoder.sh")
    with open(script, "w") as f:
        f.write("#!/bin/sh\n"
                "# args: encode DIR -o OUT ...\n"
                "if [ -e \"$(dirname \"$0\")/hang\" ]; then\n"
                "  echo $$ > \"$(dirname \"$0\")/hang.pid\"; exec sleep 60\n"
                "fi\n"
                "echo \"litblit: encode: cannot read '$2/frame_0003.png': "
                "broken\" >&2\nexit 3\n")
    os.chmod(script, 0o755)
    conf = write_conf(tmp, "fail.conf", "litblit_cli = %s\n" % script)
    d = lt.Daemon(exe, os.path.join(tmp, "fail-state"),
                  os.path.join(tmp, "fail.log"), config=conf)
    d.start()
    jid = d.submit({"exemplar": d.upload_id(ex), "normals": d.upload_id(nm),
                    "frames": 2})
    d.wait_job(jid)
    first, r = fetch(d, jid, "mp4")
    e = r.error() or {}
    msg = e.get("message", "")
    R.check(first.status == 202 and r.status == 500 and
            e.get("code") == "export_failed" and "exit status 3" in msg and
            "frame_0003.png" in msg and d.state_dir not in msg,
            "a failing encoder: 500 export_failed quoting it, without the "
            "daemon's paths", r)
    r = d.request("GET", url(jid, "mp4"))
    R.check(r.status == 202, "the next request tries again (202)", r)
    fetch(d, jid, "mp4")
    R.check(made(d, "mp4", "failed") == 2, "/metrics counts the failures",
            made(d, "mp4", "failed"))

    # one that hangs: killed when the job is deleted
    open(os.path.join(tmp, "hang"), "w").close()
    r = d.request("GET", url(jid, "webp"))
    pidfile = os.path.join(tmp, "hang.pid")
    deadline = time.monotonic() + 10 * lt.SLOW
    while not os.path.exists(pidfile) and time.monotonic() < deadline:
        time.sleep(0.05)
    pid = int(open(pidfile).read()) if os.path.exists(pidfile) else 0
    t0 = time.monotonic()
    h = d.request("GET", "/healthz")
    R.check(pid > 0 and h.status == 200 and time.monotonic() - t0 < 1,
            "while an encode runs the daemon answers at once", h)
    r = d.request("GET", url(jid, "webp"))
    R.check(r.status == 202 and r.json().get("status") == "encoding",
            "meanwhile the export is 202 encoding", r)
    t0 = time.monotonic()
    R.check(d.request("DELETE", "/api/v1/jobs/" + jid).status == 204,
            "DELETE answers at once", time.monotonic() - t0)
    deadline = time.monotonic() + 5 * lt.SLOW
    gone = False
    while time.monotonic() < deadline and pid > 0:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            gone = True
            break
        time.sleep(0.05)
    R.check(gone, "the hanging encoder is killed with its job", pid)
    R.check(d.metric("litblit_exports_running") == 0,
            "no encode left running", d.metric("litblit_exports_running"))
    d.stop()


def orphan(exe, cli, tmp):
    """kill -9 of the daemon during a long encode: the encoder (the real
    litblit CLI, told LITBLIT_DIE_WITH) dies with it. The encoder is
    pointed at a folder of 400 links to one 1024^2 frame, a lossless WebP
    that takes far longer than this test waits."""
    frames = os.path.join(tmp, "long")
    big = lt.sample_pngs(cli, os.path.join(tmp, "long-in"), 1024)[1]
    os.makedirs(frames)
    with open(os.path.join(frames, "frame_0000.png"), "wb") as f:
        f.write(big)
    for i in range(1, 400):
        os.link(os.path.join(frames, "frame_0000.png"),
                os.path.join(frames, "frame_%04d.png" % i))
    pidfile = os.path.join(tmp, "long.pid")
    script = os.path.join(tmp, "long-encoder.sh")
    with open(script, "w") as f:
        f.write("#!/bin/sh\n# encode DIR -o OUT ...: a long one instead\n"
                "echo $$ > %s\nexec %s encode %s -o \"$4\"\n"
                % (pidfile, os.path.abspath(cli), frames))
    os.chmod(script, 0o755)
    conf = write_conf(tmp, "orphan.conf", "litblit_cli = %s\n" % script)
    d = lt.Daemon(exe, os.path.join(tmp, "orphan-state"),
                  os.path.join(tmp, "orphan.log"), config=conf)
    d.start()
    ex, nm = lt.sample_pngs(cli, os.path.join(tmp, "orphan-in"), 32)
    jid = d.submit({"exemplar": d.upload_id(ex), "normals": d.upload_id(nm),
                    "frames": 2})
    d.wait_job(jid)
    r = d.request("GET", url(jid, "webp"))
    deadline = time.monotonic() + 10 * lt.SLOW
    while not os.path.exists(pidfile) and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(0.5)     # past the exec, into the encode
    pid = int(open(pidfile).read()) if os.path.exists(pidfile) else 0

    def alive():
        try:
            with open("/proc/%d/stat" % pid) as f:
                return f.read().split(") ")[-1][:1] != "Z"
        except OSError:
            return False
    R.check(r.status == 202 and pid > 0 and alive(),
            "a long encode runs in a child (%d)" % pid, r)
    d.kill9()
    deadline = time.monotonic() + 5 * lt.SLOW
    while pid > 0 and alive() and time.monotonic() < deadline:
        time.sleep(0.05)
    gone = pid > 0 and not alive()
    if not gone and pid > 0:
        os.kill(pid, 9)
    R.check(gone, "kill -9 of the daemon: the encoder dies with it", pid)


def body(exe, cli, tmp):
    ex, nm = lt.sample_pngs(cli, os.path.join(tmp, "in"), 64)
    cli_path = os.path.abspath(cli)
    conf = write_conf(tmp, "d.conf", "litblit_cli = %s\n" % cli_path)
    d = lt.Daemon(exe, os.path.join(tmp, "state"), os.path.join(tmp, "d.log"),
                  config=conf)
    d.start()
    exid, nmid = d.upload_id(ex), d.upload_id(nm)
    lt.section(R, "not ready", not_ready, d, exid, nmid)
    jid = d.submit({"exemplar": exid, "normals": nmid, "frames": FRAMES,
                    "fps": FPS, "name": "turn", "layers": ["final", "clusters"],
                    "lighting": {"phi": [0, 120]}})
    fast = d.submit({"exemplar": exid, "normals": nmid, "frames": 3,
                     "fps": 60})
    d.wait_job(jid)
    d.wait_job(fast)
    got = lt.section(R, "formats", formats, d, tmp, jid, "turn") or {}
    if "webp" in got:
        lt.section(R, "once", once, d, jid, got["webp"])
    if "mp4" in got:
        lt.section(R, "ranges", ranges, d, jid, got["mp4"])
    lt.section(R, "bad requests", bad, d, jid, fast)
    lt.section(R, "layers and trim", layers_and_trim, d, jid)
    lt.section(R, "deleted", deleted, d, jid)
    d.stop()
    big_ex, big_nm = lt.sample_pngs(cli, os.path.join(tmp, "big"), 256)
    lt.section(R, "budget", budget, exe, tmp, cli_path, big_ex, big_nm)
    lt.section(R, "failing encoder", failing, exe, tmp, ex, nm)
    lt.section(R, "encoder orphaned", orphan, exe, cli, tmp)


if __name__ == "__main__":
    sys.exit(lt.run_test(R, "export", body))
