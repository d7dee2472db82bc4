#!/usr/bin/env python3
"""Uploads checked off the HTTP threads (issue 23, findings 2 and 10b).

- CPU bombs: four EXRs of 2 MB whose ZIP chunks decode to 2 GiB each
  (4096 x 4096, 32 float channels of zeros, written here byte by byte),
  uploaded at once. Meanwhile GET /healthz answers within 3 s every time
  (a hang detector: the HTTP threads are free while the checks run on the
  verification pool), and each upload ends, within a generous bound, in
  413 verify_timeout naming verify_timeout (1 s in this daemon's config)
  or, once the EXR reader refuses such a file from its header, in another
  413. /metrics counts the checks that timed out.
- The same bomb as a multipart job's normal part, and as a multipart
  preview's: 413 (field normals[0], naming the part), nothing stored.
- A client that hangs up mid-check: the check still ends at the deadline,
  and the daemon serves on.
- The pool is bounded: with verify_threads = 1 and verify_queue = 0, an
  upload sent while a bomb is being checked gets 429 too_many_uploads with
  Retry-After; with 2 + 2 and two tokens, client A's third upload is
  refused naming its share while client B's is taken.
- SIGTERM while a bomb is checked under verify_timeout = 60: the check
  stops, the upload gets 503 shutting_down, the daemon exits 0.
- Re-uploading bytes that are stored answers from the store: 200 with the
  same id, and /metrics counts it as "stored", not as another check; the
  same for a multipart job whose normal part is stored already.
- A normal map without a normal layer (an EXR written by OpenImageIO with
  only ViewLayer.Combined and ViewLayer.Depth): POST /api/v1/assets?
  purpose=normals and a multipart job's "normal" part get 422
  no_normal_layer naming both layers, and the job stores nothing; the
  same file without purpose (any use) is accepted, and with
  purpose=normals&layer=ViewLayer.Combined too (the layer a job's
  guide.layer would name). A bad purpose gets 400 bad_parameter.

Needs Debian's python3 with python3-openimageio and python3-numpy (for
the files another program writes); skips (77) without them.
"""

import json
import os
import struct
import subprocess
import sys
import threading
import time
import zlib

sys.dont_write_bytecode = True
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import lbtest as lt  # noqa: E402
R = lt.Report()

PY = "/usr/bin/python3"
HEALTHZ_BOUND = 3.0 * lt.SLOW     # hang detector, not a speed limit
UPLOAD_BOUND = 120.0 * lt.SLOW    # likewise, for a bomb's answer


# --- OpenEXR files written here ---------------------------------------------

def _attr(name, typ, value):
    return (name.encode() + b"\0" + typ.encode() + b"\0" +
            struct.pack("<i", len(value)) + value)


def exr_bomb(w=4096, h=4096, nch=32, tag=b""):
    """A valid scanline EXR, ZIP compressed (16 lines a chunk), of nch float
    channels of zeros: each chunk's 8 MiB compress to ~8 KB, so the file is
    ~2 MB and its chunks decode to w * h * nch * 4 bytes (2 GiB), under the
    reader's 1100:1 ratio of the whole file. `tag` (an extra attribute)
    makes files of other bytes."""
    lines = 16
    names = sorted("c%02d" % i for i in range(nch))
    chl = b"".join(n.encode() + b"\0" + struct.pack("<iB3xii", 2, 0, 1, 1)
                   for n in names) + b"\0"
    box = struct.pack("<iiii", 0, 0, w - 1, h - 1)
    head = (b"\x76\x2f\x31\x01" + struct.pack("<i", 2) +
            _attr("channels", "chlist", chl) +
            _attr("compression", "compression", b"\x03") +
            _attr("dataWindow", "box2i", box) +
            _attr("displayWindow", "box2i", box) +
            _attr("lineOrder", "lineOrder", b"\x00") +
            _attr("pixelAspectRatio", "float", struct.pack("<f", 1.0)) +
            _attr("screenWindowCenter", "v2f", struct.pack("<ff", 0, 0)) +
            _attr("screenWindowWidth", "float", struct.pack("<f", 1.0)))
    if tag:
        head += _attr("comments", "string", tag)
    head += b"\0"
    packed = zlib.compress(b"\0" * (w * nch * 4 * lines), 9)
    nchunks = (h + lines - 1) // lines
    chunk = lambda y: struct.pack("<ii", y, len(packed)) + packed  # noqa: E731
    first = len(head) + 8 * nchunks
    size = 8 + len(packed)
    offsets = b"".join(struct.pack("<Q", first + i * size)
                       for i in range(nchunks))
    return head + offsets + b"".join(chunk(i * lines) for i in range(nchunks))


OIIO_SCRIPT = r"""
import sys
import numpy as np
import OpenImageIO as oiio
out, kind = sys.argv[1], sys.argv[2]
w = h = 64
y, x = np.mgrid[0:h, 0:w].astype(np.float32)
nx = (x + 0.5) / w * 2 - 1
ny = 1 - (y + 0.5) / h * 2
nz = np.sqrt(np.clip(1 - nx * nx - ny * ny, 0, 1))
if kind == "normals":
    names = ["R", "G", "B"]
    px = np.stack([nx, ny, nz], axis=-1)
else:
    names = ["ViewLayer.Combined.R", "ViewLayer.Combined.G",
             "ViewLayer.Combined.B", "ViewLayer.Combined.A",
             "ViewLayer.Depth.Z"]
    px = np.stack([nx, ny, nz, np.ones_like(nx), 5 + nz], axis=-1)
spec = oiio.ImageSpec(w, h, len(names), "float")
spec.channelnames = tuple(names)
spec.attribute("compression", "zip")
o = oiio.ImageOutput.create(out)
if o is None or not o.open(out, spec) or \
        not o.write_image(np.ascontiguousarray(px, dtype=np.float32)):
    sys.exit("cannot write %s: %s" % (out, oiio.geterror()))
o.close()
"""


def oiio_exr(tmp, kind):
    """An EXR written by OpenImageIO: "normals" (R, G, B) or "combined"
    (ViewLayer.Combined.RGBA and ViewLayer.Depth.Z: no normal layer)."""
    out = os.path.join(tmp, kind + ".exr")
    subprocess.run([PY, "-c", OIIO_SCRIPT, out, kind], check=True,
                   capture_output=True, timeout=120 * lt.SLOW)
    with open(out, "rb") as f:
        return f.read()


# --- the checks -------------------------------------------------------------

TOK_A = "client-a-" + "a" * 24
TOK_B = "client-b-" + "b" * 24


def post_asset(d, data, query="", timeout=None):
    return d.request("POST", "/api/v1/assets" + query, body=data,
                     headers={"Content-Type": "image/x-exr"},
                     timeout=timeout or UPLOAD_BOUND)


def msg(r):
    """The message of an error answer, "" for another."""
    return (r.error() or {}).get("message", "") if isinstance(r, lt.Resp) \
        else ""


def metric(d, result):
    return d.metric("litblit_upload_checks_total", '{result="%s"}' % result)


def bombs(d, files):
    answers = [None] * len(files)
    ended = [None] * len(files)
    t0 = time.monotonic()

    def up(i):
        try:
            answers[i] = post_asset(d, files[i])
        except OSError as e:
            answers[i] = e
        ended[i] = time.monotonic() - t0

    threads = [threading.Thread(target=up, args=(i,), daemon=True)
               for i in range(len(files))]
    for t in threads:
        t.start()
    worst, polls, failed = 0.0, 0, []
    while any(t.is_alive() for t in threads) and \
            time.monotonic() - t0 < UPLOAD_BOUND:
        t1 = time.monotonic()
        try:
            r = d.request("GET", "/healthz", timeout=60)
            if r.status != 200:
                failed.append(r)
        except OSError as e:
            failed.append(e)
        worst = max(worst, time.monotonic() - t1)
        polls += 1
        time.sleep(0.2)
    for t in threads:
        t.join(5)
    lt.note("%d bombs: answers after %s s; /healthz polled %d times, "
            "slowest %.2f s" % (len(files),
                                ["%.1f" % e if e else None for e in ended],
                                polls, worst))
    R.check(polls > 0 and worst <= HEALTHZ_BOUND and not failed,
            "GET /healthz answers 200 within %.0f s while %d bombs are checked"
            % (HEALTHZ_BOUND, len(files)),
            "slowest %.2f s of %d polls; failed: %s" % (worst, polls, failed))
    codes = [(a.status, lt.error_code(a)) if isinstance(a, lt.Resp) else a
             for a in answers]
    R.check(all(isinstance(a, lt.Resp) and a.status == 413 for a in answers),
            "each bomb is refused with 413 within %.0f s" % UPLOAD_BOUND,
            codes)
    timed = [a for a in answers if isinstance(a, lt.Resp) and
             lt.error_code(a) == "verify_timeout"]
    R.check(all("verify_timeout (1 s)" in msg(a) for a in timed),
            "a refusal at the deadline names verify_timeout and its value",
            [msg(a) for a in timed])
    if len(timed) == len(files):
        R.check(metric(d, "timed_out") == len(files),
                "/metrics counts %d checks that timed out" % len(files),
                metric(d, "timed_out"))
    else:
        lt.note("refused from the header, not at the deadline: %s" % codes)
    R.check(lt.stored_assets(d) == [], "nothing of them is stored",
            lt.stored_assets(d))


def parts(d, bomb, ex_png, nm_png):
    """A bomb as a multipart job's normal part, and as a preview's."""
    ctype, body = lt.multipart([
        ("job", None, "application/json", json.dumps(
            {"name": "bomb part", "frames": 1}).encode()),
        ("exemplar", "exemplar.png", "image/png", ex_png),
        ("normal", "bomb.exr", "application/octet-stream", bomb),
    ])
    r = d.request("POST", "/api/v1/jobs", body=body,
                  headers={"Content-Type": ctype}, timeout=UPLOAD_BOUND)
    R.check(r.status == 413 and lt.error_code(r) in ("verify_timeout",
                                                     "too_many_pixels") and
            (r.error() or {}).get("field") == "normals[0]" and
            "bomb.exr" in msg(r),
            "a multipart job with a bomb as its normal part: 413, field "
            "normals[0], naming the part", r)
    R.check(lt.stored_assets(d) == [], "nothing of the job is stored",
            lt.stored_assets(d))
    ctype, body = lt.multipart([
        ("job", None, "application/json", json.dumps(
            {"job": {"frames": 1}, "size": 64}).encode()),
        ("exemplar", "exemplar.png", "image/png", ex_png),
        ("normal", "bomb.exr", "application/octet-stream", bomb),
    ])
    r = d.request("POST", "/api/v1/preview", body=body,
                  headers={"Content-Type": ctype}, timeout=UPLOAD_BOUND)
    R.check(r.status == 413 and lt.error_code(r) in ("verify_timeout",
                                                     "too_many_pixels"),
            "a multipart preview with a bomb as its normal part: 413", r)
    acc = metric(d, "accepted")
    ctype, body = lt.multipart([
        ("job", None, "application/json", json.dumps(
            {"job": {"frames": 1}, "size": 64}).encode()),
        ("exemplar", "exemplar.png", "image/png", ex_png),
        ("normal", "normals.png", "image/png", nm_png),
    ])
    r = d.request("POST", "/api/v1/preview", body=body,
                  headers={"Content-Type": ctype}, timeout=UPLOAD_BOUND)
    R.check(r.status == 200 and r.header("Content-Type") == "image/png" and
            lt.png_info(r.body)[:2] == (64, 64),
            "a multipart preview of new files: checked on the pool, then "
            "rendered: 200, a 64 px PNG", r)
    R.check(metric(d, "accepted") == (acc or 0) + 1,
            "its files were one check on the pool",
            (acc, metric(d, "accepted")))


def gone(d, bomb):
    """A client that hangs up while its upload is checked."""
    before = metric(d, "timed_out") or 0
    head = ("POST /api/v1/assets HTTP/1.1\r\nHost: 127.0.0.1\r\n"
            "Content-Type: image/x-exr\r\nContent-Length: %d\r\n\r\n"
            % len(bomb)).encode()
    import socket
    s = socket.create_connection(("127.0.0.1", d.port), timeout=30)
    s.sendall(head + bomb)
    deadline = time.monotonic() + 30 * lt.SLOW
    while (d.metric("litblit_upload_checks_running") or 0) < 1 and \
            time.monotonic() < deadline:
        time.sleep(0.02)
    s.close()
    while ((metric(d, "timed_out") or 0) <= before or
           (d.metric("litblit_upload_checks_running") or 0) > 0) and \
            time.monotonic() < deadline:
        time.sleep(0.1)
    R.check((metric(d, "timed_out") or 0) == before + 1 and
            d.metric("litblit_upload_checks_running") == 0,
            "a client gone mid-check: its check ends at the deadline all "
            "the same", (before, metric(d, "timed_out")))
    r = d.request("GET", "/healthz")
    R.check(r.status == 200 and d.alive(), "and the daemon serves on", r)


def shutdown(d, bomb):
    """SIGTERM while an upload is checked (verify_timeout 60 s): the check
    stops, the client hears 503 shutting_down, the daemon exits 0."""
    got = []
    t = threading.Thread(target=lambda: got.append(post_asset(d, bomb)),
                         daemon=True)
    t.start()
    deadline = time.monotonic() + 30 * lt.SLOW
    while (d.metric("litblit_upload_checks_running") or 0) < 1 and \
            time.monotonic() < deadline:
        time.sleep(0.02)
    rc, secs, killed = d.stop(30)
    t.join(30 * lt.SLOW)
    lt.note("stopped in %.1f s while a check ran" % secs)
    R.check(rc == 0 and not killed, "SIGTERM during a check: exit 0, no "
            "SIGKILL needed", (rc, secs, killed))
    R.check(got and isinstance(got[0], lt.Resp) and got[0].status == 503 and
            lt.error_code(got[0]) == "shutting_down",
            "the upload is answered 503 shutting_down", got)


def pool_full(d, bomb, small):
    slow = []
    t = threading.Thread(target=lambda: slow.append(post_asset(d, bomb)),
                         daemon=True)
    t.start()
    deadline = time.monotonic() + 30 * lt.SLOW
    while (d.metric("litblit_upload_checks_running") or 0) < 1 and \
            t.is_alive() and time.monotonic() < deadline:
        time.sleep(0.02)
    running = d.metric("litblit_upload_checks_running")
    r = post_asset(d, small)
    t.join(UPLOAD_BOUND)
    if not R.check(running == 1 and t.is_alive() is False and slow,
                   "a bomb is being checked (litblit_upload_checks_running 1)",
                   (running, slow)):
        return
    R.check(r.status == 429 and lt.error_code(r) == "too_many_uploads" and
            r.header("Retry-After") is not None and
            "verify_queue" in msg(r),
            "an upload beyond verify_threads + verify_queue: 429 "
            "too_many_uploads with Retry-After", r)
    R.check(metric(d, "busy") == 1, "/metrics counts it (busy 1)",
            metric(d, "busy"))
    r = post_asset(d, small)
    R.check(r.status == 201, "once the pool is free, the same upload: 201", r)


def pool_share(d, bombs, small):
    """verify_threads 2 + verify_queue 2 = 4 checks at once, client A's
    share 2 (client_share 50 %): A's third is refused, B still gets in."""
    got = []
    ts = [threading.Thread(target=lambda b=b: got.append(post_asset(d, b)),
                           daemon=True) for b in bombs[:2]]
    for t in ts:
        t.start()
    deadline = time.monotonic() + 30 * lt.SLOW
    while (d.metric("litblit_upload_checks_running") or 0) < 2 and \
            time.monotonic() < deadline:
        time.sleep(0.02)
    r = post_asset(d, bombs[2])
    R.check(r.status == 429 and lt.error_code(r) == "too_many_uploads" and
            "share" in msg(r) and "client_share" in msg(r),
            "client A's third upload while two are checked: 429 naming its "
            "share", r)
    d.token = TOK_B
    try:
        r = post_asset(d, small)
    finally:
        d.token = TOK_A
    R.check(r.status == 201, "client B's upload is taken beside A's two "
            "(201)", r)
    for t in ts:
        t.join(UPLOAD_BOUND)


def stored(d, normals, ex_png):
    r = post_asset(d, normals)
    R.check(r.status == 201, "an EXR normal map (OpenImageIO's): 201", r)
    aid = r.json().get("id") if r.status == 201 else None
    acc = metric(d, "accepted")
    st = metric(d, "stored")
    r = post_asset(d, normals)
    R.check(r.status == 200 and r.json().get("id") == aid and
            r.json().get("width") == 64 and r.json().get("channels") == 3,
            "the same bytes again: 200, the same id and size", r)
    R.check(acc is not None and metric(d, "accepted") == acc and
            metric(d, "stored") == (st or 0) + 1,
            "answered from the store: counted as stored, not checked again",
            (acc, metric(d, "accepted"), st, metric(d, "stored")))
    ctype, body = lt.multipart([
        ("job", None, "application/json", json.dumps(
            {"name": "stored", "frames": 1}).encode()),
        ("exemplar", "exemplar.png", "image/png", ex_png),
        ("normal", "n.exr", "application/octet-stream", normals),
    ])
    st = metric(d, "stored")
    r = d.request("POST", "/api/v1/jobs", body=body,
                  headers={"Content-Type": ctype}, timeout=UPLOAD_BOUND)
    R.check(r.status == 202, "a multipart job with that map as its part: 202",
            r)
    R.check(metric(d, "stored") == st + 2 and metric(d, "accepted") == acc,
            "its parts (the exemplar the preview stored, the map) are "
            "answered from the store too, none checked again",
            (st, metric(d, "stored"), acc, metric(d, "accepted")))


def no_normal_layer(d, combined, ex_png):
    before = lt.stored_assets(d)
    ctype, body = lt.multipart([
        ("job", None, "application/json", json.dumps(
            {"name": "no normals", "frames": 1}).encode()),
        ("exemplar", "exemplar.png", "image/png", ex_png),
        ("normal", "beauty.exr", "application/octet-stream", combined),
    ])
    r = d.request("POST", "/api/v1/jobs", body=body,
                  headers={"Content-Type": ctype}, timeout=UPLOAD_BOUND)
    text = msg(r)
    R.check(r.status == 422 and lt.error_code(r) == "no_normal_layer" and
            (r.error() or {}).get("field") == "normals[0]",
            "a multipart job whose normal part has no normal layer: 422 "
            "no_normal_layer, field normals[0]", r)
    R.check("ViewLayer.Combined" in text and "ViewLayer.Depth" in text and
            "beauty.exr" in text,
            "the message names the part and the layers the file has", text)
    R.check(lt.stored_assets(d) == before, "and nothing is stored",
            (before, lt.stored_assets(d)))
    r = post_asset(d, combined, "?purpose=normals")
    text = msg(r)
    R.check(r.status == 422 and lt.error_code(r) == "no_normal_layer" and
            "ViewLayer.Combined" in text and "ViewLayer.Depth" in text,
            "POST /api/v1/assets?purpose=normals of it: 422 no_normal_layer "
            "naming its layers", r)
    r = post_asset(d, combined, "?purpose=normals&layer=ViewLayer.Combined")
    R.check(r.status == 201,
            "with the layer a job would name (layer=ViewLayer.Combined): 201",
            r)
    r = post_asset(d, combined, "?purpose=normals")
    R.check(r.status == 422 and lt.error_code(r) == "no_normal_layer",
            "stored now, ?purpose=normals is still refused (from the header)",
            r)
    r = post_asset(d, combined)
    R.check(r.status == 200, "without purpose (any use): accepted", r)
    r = post_asset(d, combined, "?purpose=banana")
    R.check(r.status == 400 and lt.error_code(r) == "bad_parameter" and
            "normals, any" in msg(r),
            "an unknown purpose: 400 bad_parameter naming the choices", r)


def body(exe, cli, tmp):
    if subprocess.run([PY, "-c", "import OpenImageIO, numpy"],
                      capture_output=True).returncode != 0:
        print("skip: %s lacks OpenImageIO or numpy: install python3-openimageio"
              " python3-numpy (scripts/run check installs them)" % PY)
        sys.exit(77)
    t0 = time.monotonic()
    files = [exr_bomb(tag=b"bomb %d" % i) for i in range(4)]
    lt.note("4 bombs of %d bytes each (%.1f s to make)"
            % (len(files[0]), time.monotonic() - t0))
    normals = oiio_exr(tmp, "normals")
    combined = oiio_exr(tmp, "combined")
    ex_png, nm_png = lt.sample_pngs(cli, os.path.join(tmp, "in"), 64)

    conf = os.path.join(tmp, "d.conf")
    with open(conf, "w") as f:
        f.write("verify_threads = 2\nverify_queue = 8\nverify_timeout = 1\n")
    d = lt.Daemon(exe, os.path.join(tmp, "state"), os.path.join(tmp, "d.log"),
                  config=conf)
    d.start()
    lt.section(R, "bombs", bombs, d, files)
    lt.section(R, "bomb parts", parts, d, files[0], ex_png, nm_png)
    lt.section(R, "client gone", gone, d, files[1])
    lt.section(R, "stored", stored, d, normals, ex_png)
    lt.section(R, "no normal layer", no_normal_layer, d, combined, ex_png)
    d.stop()

    conf1 = os.path.join(tmp, "one.conf")
    with open(conf1, "w") as f:
        f.write("verify_threads = 1\nverify_queue = 0\nverify_timeout = 5\n")
    one = lt.Daemon(exe, os.path.join(tmp, "state1"),
                    os.path.join(tmp, "one.log"), config=conf1)
    one.start()
    lt.section(R, "pool full", pool_full, one, files[0], normals)
    one.stop()

    toks = os.path.join(tmp, "tokens")
    with open(toks, "w") as f:
        f.write(TOK_A + "\n" + TOK_B + "\n")
    os.chmod(toks, 0o600)
    conf3 = os.path.join(tmp, "share.conf")
    with open(conf3, "w") as f:
        f.write("tokens_file = %s\nverify_threads = 2\nverify_queue = 2\n"
                "verify_timeout = 5\n" % toks)
    sh = lt.Daemon(exe, os.path.join(tmp, "state3"),
                   os.path.join(tmp, "share.log"), config=conf3)
    sh.token = TOK_A
    sh.start()
    lt.section(R, "pool share", pool_share, sh, files, normals)
    sh.stop()

    conf2 = os.path.join(tmp, "long.conf")
    with open(conf2, "w") as f:
        f.write("verify_timeout = 60\n")
    long_ = lt.Daemon(exe, os.path.join(tmp, "state2"),
                      os.path.join(tmp, "long.log"), config=conf2)
    long_.start()
    lt.section(R, "shutdown", shutdown, long_, files[2])


if __name__ == "__main__":
    sys.exit(lt.run_test(R, "upload-verify", body))
