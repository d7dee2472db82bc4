"""The Blender add-on against a hostile server (issue 23, finding 8).

    python3 tests/blender/hostile.py ADDON SCENE.blend WORKDIR

SCENE.blend: a 2-frame scene of 16x16 px (tests/blender/scene.py). This
starts two HTTP servers on loopback (threads of this process, stopped at
the end): a hostile "litblitd" that answers the add-on's calls like
litblitd except for one thing per scenario (the scenario is the first part
of the server URL's path, /s/NAME), and an "elsewhere" server on another
port that a redirect points to and that records every request and its
Authorization header. For each scenario it runs the add-on headless in
real Blender (blender -b, Cycles, 1 sample) against the hostile server
and checks what a user sees:

  good          a well-behaved fake: exit 0, the 4 frames, and a symlink
                named like a frame in the output folder is replaced, its
                target untouched (the baseline of the memory bound);
  layers        the job's answer names the layers ../../escaped and an
                absolute path;
  redirect      GET /api/v1/info answers 302 to the other port;
  redirect-frame  a frame download answers 302 to the other port;
  hugejson      GET /api/v1/info answers an endless (256 MiB) JSON body;
  hugeframe     a frame is a PNG signature and then 256 MiB;
  hugeevent     the event stream sends one endless (256 MiB) line;
  endless       the event stream sends progress events and never "done";
  total         the server says the job has 1000000 frames and serves any;
  frames        the event stream announces frame 7 of a 2-frame job;
  notpng        a frame is an HTML page;
  badsize       a frame is a PNG of 17x16, not 16x16;
  joblayer      (a well-behaved server) the partial job's layers name
                ../../mine: refused before anything is rendered.

Every hostile scenario must end with exit 1 (not the hang detector) and
an error that names what was wrong, nothing may be written outside the
output folder (nor any file in it but the job's frames), the other port
must never see an Authorization header, the hostile server must not have
sent much more than the add-on's caps, and Blender's peak RSS must stay
within 128 MiB of the good run's. Output: TAP-ish "ok - " / "not ok - "
lines and a last line "N passed, M failed"; exit 0 when none failed.
"""

import hashlib
import http.server
import json
import os
import re
import socket
import struct
import subprocess
import sys
import threading
import time
import zlib

W, H = 16, 16                   # the scene's frames
HUGE = 256 << 20                # what a "huge" answer sends at most
TOKEN = "hostile-test-secret-token"
SLOW = int(os.environ.get("LB_TEST_SLOW") or 1)
TMO = 150 * SLOW                # a hang detector for one Blender run


def png(w, h):
    """An 8-bit RGBA PNG of w x h, mid grey."""
    raw = b"".join(b"\0" + b"\x80\x80\x80\xff" * w for _ in range(h))

    def chunk(kind, data):
        c = kind + data
        return struct.pack(">I", len(data)) + c + struct.pack(
            ">I", zlib.crc32(c) & 0xffffffff)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(
        ">IIBBBBB", w, h, 8, 6, 0, 0, 0)) + chunk(b"IDAT", zlib.compress(raw))
        + chunk(b"IEND", b""))


FRAME = png(W, H)


class Record:
    """What the servers saw and sent, per scenario."""

    def __init__(self):
        self.lock = threading.Lock()
        self.sent = {}          # scenario -> bytes of its huge answer sent
        self.elsewhere = []     # (method, path, Authorization or None)
        self.requests = {}      # scenario -> ["GET /path", ...]

    def add_sent(self, name, n):
        with self.lock:
            self.sent[name] = self.sent.get(name, 0) + n


class Elsewhere(http.server.BaseHTTPRequestHandler):
    """The other origin a redirect points to: records, answers like
    litblitd would (so that a client that follows goes on)."""
    rec = None

    def log_message(self, *a):
        pass

    def do_GET(self):
        self.rec.elsewhere.append((self.command, self.path,
                                   self.headers.get("Authorization")))
        if self.path.partition("?")[0].endswith(".png"):
            body, ctype = FRAME, "image/png"
        else:
            body, ctype = b'{"name": "litblitd", "version": "elsewhere"}', \
                "application/json"
        self.send_response(200)
        self.send_header("Content-Type", ctype)
        self.send_header("Content-Length", str(len(body)))
        self.end_headers()
        self.wfile.write(body)

    do_POST = do_GET


class Hostile(http.server.BaseHTTPRequestHandler):
    rec = None
    other = None                # the Elsewhere port
    abs_root = None             # WORK/abs: SCENARIO/escaped is a layer name
    jobs = {}                   # scenario -> the job submitted

    def log_message(self, *a):
        pass

    # answers ---------------------------------------------------------------
    def send(self, code, body, ctype="application/json", length=True):
        if isinstance(body, (dict, list)):
            body = json.dumps(body).encode()
        self.send_response(code)
        self.send_header("Content-Type", ctype)
        if length:
            self.send_header("Content-Length", str(len(body)))
        self.end_headers()
        self.wfile.write(body)

    def redirect(self, path):
        self.send_response(302)
        self.send_header("Location", "http://127.0.0.1:%d%s" % (self.other, path))
        self.send_header("Content-Length", "0")
        self.end_headers()

    def endless(self, ctype, head, fill):
        """head, then fill until HUGE bytes or the client hangs up; no
        Content-Length (the body ends when the connection closes)."""
        self.send_response(200)
        self.send_header("Content-Type", ctype)
        self.end_headers()
        block = fill * (65536 // len(fill))
        sent = 0
        try:
            self.wfile.write(head)
            sent = len(head)
            while sent < HUGE:
                self.wfile.write(block)
                sent += len(block)
        except OSError:
            pass
        finally:
            self.rec.add_sent(self.scen, sent)
        self.close_connection = True

    def body(self):
        n = int(self.headers.get("Content-Length") or 0)
        return self.rfile.read(n) if n else b""

    # routes ----------------------------------------------------------------
    def route(self):
        m = re.match(r"/s/([a-z-]+)(/[^?]*)(?:\?(.*))?$", self.path)
        if not m:
            return self.send(404, {"error": {"code": "no_route"}})
        self.scen, path, query = m.group(1), m.group(2), m.group(3) or ""
        s = self.scen
        with self.rec.lock:
            self.rec.requests.setdefault(s, []).append(
                "%s %s" % (self.command, self.path))
        job = self.jobs.get(s) or {}
        n = int(job.get("frames") or 1)
        total = 1000000 if s == "total" else n
        if path == "/api/v1/info":
            if s == "redirect":
                return self.redirect("/api/v1/info")
            if s == "hugejson":
                return self.endless("application/json", b'{"pad": "', b"a")
            return self.send(200, {"name": "litblitd", "version": "hostile"})
        if path == "/api/v1/assets" and self.command == "POST":
            return self.send(201, {"id": "sha256:" + hashlib.sha256(
                self.body()).hexdigest()})
        if path == "/api/v1/jobs" and self.command == "POST":
            job = json.loads(self.body())
            self.jobs[s] = job
            n = int(job.get("frames") or 1)
            layers = list(job.get("layers") or ["final"])
            if s == "layers":
                absdir = os.path.join(self.abs_root, s)
                os.makedirs(absdir, exist_ok=True)
                layers += ["../../escaped", os.path.join(absdir, "escaped")]
            return self.send(201, {
                "id": "0123456789abcdef0123456789abcdef", "status": "queued",
                "progress": {"done": 0, "total": 1000000 if s == "total" else n},
                "spec": dict(job, layers=layers)})
        jm = re.fullmatch(r"/api/v1/jobs/(\w+)(/.*)?", path)
        if not jm:
            return self.send(404, {"error": {"code": "no_route"}})
        rest = jm.group(2) or ""
        if rest == "":
            return self.send(200, {"status": "succeeded", "warnings": [],
                                   "progress": {"done": total, "total": total}})
        if rest == "/cancel":
            return self.send(200, {"status": "canceled"})
        if rest == "/events":
            return self.events(s, n, total)
        fm = re.fullmatch(r"/frames/(\d+)\.png", rest)
        if not fm:
            return self.send(404, {"error": {"code": "no_route"}})
        i = int(fm.group(1))
        if s == "redirect-frame":
            return self.redirect("/frames/%d.png?%s" % (i, query))
        if s == "hugeframe":
            return self.endless("image/png", b"\x89PNG\r\n\x1a\n", b"\0")
        if s == "notpng":
            return self.send(200, b"<html><body>login first</body></html>",
                             "text/html")
        if s == "badsize":
            return self.send(200, png(W + 1, H), "image/png")
        # any frame for "total" (200 more), frame 7 for "frames"
        if i >= n + (200 if s == "total" else 8 if s == "frames" else 0):
            return self.send(404, {"error": {"code": "no_such_frame",
                                             "message": "no frame %d" % i}})
        return self.send(200, FRAME, "image/png")

    def events(self, s, n, total):
        self.send_response(200)
        self.send_header("Content-Type", "text/event-stream")
        self.end_headers()
        eid = [0]

        def ev(kind, data):
            eid[0] += 1
            self.wfile.write(("id: %d\nevent: %s\ndata: %s\n\n" % (
                eid[0], kind, json.dumps(data))).encode())
        try:
            self.wfile.write(b"retry: 3000\n\n")
            if s == "hugeevent":
                self.wfile.write(b"event: progress\n")
                return self.endless_line()
            if s == "endless":
                # progress for ever (a throttle: 10k events/s at most)
                for k in range(10 ** 6):
                    ev("progress", {"done": 0, "total": n})
                    if k % 100 == 99:
                        time.sleep(0.01)
                return
            ev("progress", {"done": 0, "total": total})
            order = list(range(n))
            if s == "frames":
                order.insert(1, 7)
            for i in order:
                ev("frame", {"index": i, "url": "/x"})
                ev("progress", {"done": min(i + 1, n), "total": total})
            ev("done", {"status": "succeeded", "error": None, "warnings": []})
        except OSError:
            pass
        self.close_connection = True

    def endless_line(self):
        sent = 0
        block = b"data: " + b"x" * 65530
        try:
            while sent < HUGE:
                self.wfile.write(block)
                sent += len(block)
                block = b"x" * 65536
        except OSError:
            pass
        finally:
            self.rec.add_sent(self.scen, sent)

    do_GET = do_POST = route


class Server(http.server.ThreadingHTTPServer):
    daemon_threads = True


def serve(handler):
    srv = Server(("127.0.0.1", 0), handler)
    threading.Thread(target=srv.serve_forever, daemon=True).start()
    return srv


def run_blender(args, log):
    """Run args with its output in log; (exit status, peak RSS in KiB of
    it and its waited children: timeout's child, Blender)."""
    with open(log, "wb") as f:
        p = subprocess.Popen(args, stdin=subprocess.DEVNULL, stdout=f,
                             stderr=subprocess.STDOUT)
        _, status, ru = os.wait4(p.pid, 0)
    p.returncode = os.waitstatus_to_exitcode(status)
    return p.returncode, ru.ru_maxrss


# name: (message the error must contain, bound on the bytes the hostile
# server sent for its huge answer)
JSON_CAP = 16 << 20
SCENARIOS = [
    ("good", None, None),
    ("layers", "names the layer '../../escaped'", None),
    ("redirect", "answered 302, a redirect to 'http://127.0.0.1:OTHER/api/v1/info'", None),
    ("redirect-frame", "answered 302, a redirect to 'http://127.0.0.1:OTHER/frames/0.png", None),
    ("hugejson", "GET /api/v1/info: the answer is over %d bytes" % JSON_CAP,
     JSON_CAP + (16 << 20)),
    ("hugeframe", "frame 0 (final): the answer is over", 16 << 20),
    ("hugeevent", "a line of the event stream is over 65536 bytes", 16 << 20),
    ("endless", "over 288 events", None),
    ("total", "says 1000000 frames, the job submitted has 2", None),
    ("frames", "announces frame 7, the job submitted has frames 0-1", None),
    ("notpng", "frame 0 (final): the answer is not a PNG", None),
    ("badsize", "frame 0 (final): the PNG is 17x16, the job's frames are 16x16", None),
    ("joblayer", "layers: '../../mine' is not a layer litblit writes", None),
]
WANT = ["clusters_0001.png", "clusters_0002.png", "frame_0001.png",
        "frame_0002.png"]


def files_under(top):
    out = []
    for d, _dirs, names in os.walk(top):
        out += [os.path.join(d, n) for n in names]
    return sorted(out)


def main(argv):
    addon, scene, work = argv[1], argv[2], os.path.abspath(argv[3])
    only = argv[4:]
    passed = failed = 0

    def ok(msg):
        nonlocal passed
        passed += 1
        print("ok - " + msg, flush=True)

    def bad(msg):
        nonlocal failed
        failed += 1
        print("not ok - " + msg, flush=True)

    rec = Record()
    os.makedirs(os.path.join(work, "abs"), exist_ok=True)
    Elsewhere.rec = rec
    other = serve(Elsewhere)
    Hostile.rec = rec
    Hostile.other = other.server_address[1]
    Hostile.abs_root = os.path.join(work, "abs")
    hostile = serve(Hostile)
    port = hostile.server_address[1]
    print("# hostile server on 127.0.0.1:%d, elsewhere on 127.0.0.1:%d"
          % (port, Hostile.other), flush=True)
    ex = os.path.join(work, "exemplar.png")
    with open(ex, "wb") as f:
        f.write(png(32, 32))
    jobf = os.path.join(work, "job.json")
    with open(jobf, "w") as f:
        json.dump({"mode": "multilayer", "layers": ["final", "clusters"]}, f)
    badjobf = os.path.join(work, "badjob.json")
    with open(badjobf, "w") as f:
        json.dump({"layers": ["final", "../../mine"]}, f)
    base_rss = None
    try:
        for name, want, cap in SCENARIOS:
            if only and name not in only and name != "good":
                continue
            top = os.path.join(work, "runs", name)
            out = os.path.join(top, "a", "b", "out")
            os.makedirs(out)
            victim = os.path.join(top, "victim.txt")
            if name == "good":
                with open(victim, "w") as f:
                    f.write("not a frame\n")
                os.symlink(victim, os.path.join(out, "frame_0001.png"))
            log = os.path.join(work, name + ".log")
            n_else = len(rec.elsewhere)
            st, rss = run_blender(
                ["timeout", "-k", "10", str(TMO), "blender", "-b", "-t", "1",
                 "--factory-startup", scene, "--python", addon, "--",
                 "--exemplar", ex, "--out", out, "--samples", "1",
                 "--server", "http://127.0.0.1:%d/s/%s" % (port, name),
                 "--token", TOKEN, "--job",
                 jobf if name != "joblayer" else badjobf], log)
            with open(log, errors="replace") as f:
                text = f.read()
            errs = [ln for ln in text.splitlines()
                    if ln.startswith("litblit_blender: error: ")]
            msg = errs[0] if errs else ""
            tag = "%s: exit %d, %d MiB peak" % (name, st, rss >> 10)
            if name == "good":
                base_rss = rss
                have = sorted(os.listdir(out))
                same = all(open(os.path.join(out, f), "rb").read() == FRAME
                           for f in have if f in WANT)
                if st == 0 and have == WANT and same:
                    ok("%s, the 4 frames: %s" % (tag, " ".join(have)))
                else:
                    bad("%s, files %s, all the server's frame %s (want exit 0 "
                        "and %s): %s" % (tag, have, same, WANT,
                                         msg or text[-800:]))
                lk = os.path.join(out, "frame_0001.png")
                with open(victim) as f:
                    same = f.read() == "not a frame\n"
                if same and not os.path.islink(lk) and os.path.isfile(lk):
                    ok("good: the symlink frame_0001.png -> %s was replaced by "
                       "the frame, its target untouched" % victim)
                else:
                    bad("good: the symlink in the output folder: target "
                        "unchanged %s, still a link %s" % (same, os.path.islink(lk)))
                continue
            want = want.replace("OTHER", str(Hostile.other))
            if st == 1 and want in msg:
                ok("%s: %s" % (tag, msg))
                if name == "joblayer":
                    if "rendered Blender frame" in text:
                        bad("joblayer: frames were rendered before the "
                            "layers were checked")
                    else:
                        ok("joblayer: refused before rendering anything")
            elif st == 124 or st == -9 or st == 137:
                bad("%s: killed by the hang detector (%d s); %s"
                    % (tag, TMO, msg or "no error message"))
            else:
                bad("%s: message %r, want exit 1 and %r" % (tag, msg, want))
                if not msg:
                    print("#   " + "\n#   ".join(text.splitlines()[-12:]))
            # nothing outside the output folder, nothing but frames in it
            outside = [p for p in files_under(top) + files_under(
                os.path.join(work, "abs", name)) if not p.startswith(out + os.sep)]
            if outside:
                bad("%s: files written outside the output folder: %s"
                    % (name, " ".join(outside[:5])))
            else:
                ok("%s: nothing written outside the output folder" % name)
            inside = sorted(os.listdir(out))
            extra = [f for f in inside if f not in WANT]
            big = [f for f in inside
                   if os.path.getsize(os.path.join(out, f)) != len(FRAME)]
            if extra or big:
                bad("%s: the output folder holds %d files, %d not the job's "
                    "(%s), %d not the server's frame (%s)"
                    % (name, len(inside), len(extra), " ".join(extra[:4]),
                       len(big), " ".join(big[:4])))
            else:
                ok("%s: the output folder holds only frames of the job (%d)"
                   % (name, len(inside)))
            seen = rec.elsewhere[n_else:]
            leaked = [r for r in seen if r[2]]
            if leaked:
                bad("%s: the other port got Authorization %r on %s %s"
                    % (name, leaked[0][2], leaked[0][0], leaked[0][1]))
            elif name.startswith("redirect"):
                ok("%s: the other port got %d requests, none with "
                   "Authorization" % (name, len(seen)))
            if cap is not None:
                sent = rec.sent.get(name, 0)
                if sent <= cap:
                    ok("%s: the server sent %.1f MiB of its %d MiB answer "
                       "before the add-on hung up (at most %d MiB)"
                       % (name, sent / 2.0 ** 20, HUGE >> 20, cap >> 20))
                else:
                    bad("%s: the server sent %.1f MiB of its %d MiB answer(s)"
                        " (want at most %d MiB)" % (name, sent / 2.0 ** 20,
                                                    HUGE >> 20, cap >> 20))
            if base_rss is not None:
                if rss <= base_rss + (128 << 10):
                    ok("%s: Blender's peak RSS %d MiB, within 128 MiB of the "
                       "good run's %d MiB" % (name, rss >> 10, base_rss >> 10))
                else:
                    bad("%s: Blender's peak RSS %d MiB, over the good run's "
                        "%d MiB + 128 MiB" % (name, rss >> 10, base_rss >> 10))
    finally:
        hostile.shutdown()
        other.shutdown()
        hostile.server_close()
        other.server_close()
    print("%d passed, %d failed" % (passed, failed))
    return 0 if failed == 0 else 1


if __name__ == "__main__":
    socket.setdefaulttimeout(60)
    sys.exit(main(sys.argv))
