#!/usr/bin/env python3
"""The Python client, clients/python (package litblit_client, issue 28),
end to end against the real daemon and against stubs on loopback:

- submit uploads the files (their ids are the SHA-256 of their bytes),
  wait() follows the event stream calling the progress callback up to
  done == total, and download_frames saves every frame, PNGs of the
  maps' size under litblit render's names;
- a second submit of the same files uploads nothing (HEAD says the
  server has them; the daemon's upload checks do not move);
- cancel: a long job canceled at once ends canceled, and wait() says so;
- download_animation: WebP and GIF, asked for until the 202s end, the
  waits those of Retry-After;
- errors: a bad job field is ApiError 422 invalid_job with its field, a
  job that does not exist 404 no_such_job; the CLI prints them, exit 1;
- retries: 429 and 503 with Retry-After (seconds or an HTTP date) are
  retried after that wait, a POST with its body again; the event stream
  dropped mid-way is followed on with Last-Event-ID (stubs);
- the command line renders a job, printing progress;
- the package installs into a venv (offline, no build isolation) and
  `python -m litblit_client --help` runs from there.
"""

import email.utils
import hashlib
import http.server
import json
import os
import shutil
import subprocess
import sys
import threading
import time

sys.dont_write_bytecode = True
HERE = os.path.dirname(os.path.abspath(__file__))
SRCDIR = os.environ.get("top_srcdir") or os.path.join(HERE, "..", "..")
PKG = os.path.join(SRCDIR, "clients", "python")
sys.path.insert(0, HERE)
sys.path.insert(0, PKG)
import lbtest as lt  # noqa: E402
import litblit_client as lc  # noqa: E402
R = lt.Report()


def sha(data):
    return "sha256:" + hashlib.sha256(data).hexdigest()


def checks_total(d):
    """Uploads the daemon took in: checked or answered from the store."""
    return sum(d.metric("litblit_upload_checks_total",
                        '{result="%s"}' % r) or 0
               for r in ("accepted", "refused", "stored"))


def end_to_end(d, c, inp, out, ex, nm):
    before = checks_total(d)
    job = c.submit({"frames": 5, "params": {"k": 16},
                    "layers": ["final", "clusters"], "name": "py"},
                   exemplar=os.path.join(inp, "exemplar.png"),
                   normals=os.path.join(inp, "normals.png"))
    R.check(isinstance(job, lc.Job) and len(job.id) == 32,
            "submit returns a Job", job)
    R.check(sorted(job.uploaded) == sorted([sha(ex), sha(nm)]),
            "the exemplar and the map were uploaded, ids their SHA-256",
            job.uploaded)
    R.check(job.doc.get("spec", {}).get("exemplar") == sha(ex) and
            job.doc["spec"].get("normals") == sha(nm),
            "the job names them by id", job.doc.get("spec"))
    calls = []
    final = job.wait(on_progress=lambda done, total: calls.append(
        (done, total)))
    R.check(final.get("status") == "succeeded", "wait: succeeded",
            final.get("status"))
    R.check(calls and calls[-1] == (5, 5) and
            all(t == 5 for _, t in calls) and
            [x for x, _ in calls] == sorted(x for x, _ in calls),
            "the progress callback counted up to 5 of 5", calls)
    files = job.download_frames(out)
    names = [os.path.basename(f) for f in files]
    R.check(names == ["frame_%04d.png" % i for i in range(5)],
            "download_frames: 5 files, litblit render's names", names)
    infos = []
    for f in files:
        with open(f, "rb") as fh:
            infos.append(lt.png_info(fh.read()))
    R.check(all(i is not None and i[:2] == (64, 64) for i in infos),
            "each a PNG of 64x64", infos)
    cl = job.download_frames(out, layer="clusters")
    R.check([os.path.basename(f) for f in cl] ==
            ["clusters_%04d.png" % i for i in range(5)],
            "layer clusters: clusters_0000.png ...", cl)
    R.check(checks_total(d) - before == 2,
            "the daemon took two uploads", checks_total(d) - before)

    # the same files again: HEAD says the server has them
    before = checks_total(d)
    n_up = len(c.uploads)
    again = c.submit({"frames": 2, "params": {"k": 16}},
                     exemplar=os.path.join(inp, "exemplar.png"),
                     normals=[os.path.join(inp, "normals.png")])
    R.check(again.uploaded == [] and len(c.uploads) == n_up,
            "a second submit of the same files uploads nothing",
            again.uploaded)
    R.check(checks_total(d) == before,
            "the daemon's upload checks did not move", checks_total(d))
    R.check(again.doc["spec"].get("normals") in (sha(nm), [sha(nm)]),
            "a list of one map: its id", again.doc["spec"].get("normals"))
    R.check(again.wait()["status"] == "succeeded", "and it renders")
    return job


def cancel(d, c, inp):
    job = c.submit({"frames": 1500, "params": {"k": 16}},
                   exemplar=os.path.join(inp, "exemplar.png"),
                   normals=os.path.join(inp, "normals.png"))
    doc = job.cancel()
    R.check(doc.get("status") in ("canceled", "running", "queued"),
            "cancel answers the status document", doc.get("status"))
    final = job.wait()
    R.check(final["status"] == "canceled" and
            final["progress"]["done"] < 1500,
            "wait after cancel: canceled, not all frames rendered",
            (final["status"], final["progress"]))
    job.delete()
    try:
        job.status()
        R.fail("delete: the job is gone", "still there")
    except lc.ApiError as e:
        R.check(e.status == 404 and e.code == "no_such_job",
                "delete: the job is gone (404 no_such_job)", e)


def animation(c, job, out):
    waits = []

    def sleep(s):
        waits.append(s)
        time.sleep(s)
    c.sleep = sleep
    try:
        t0 = time.monotonic()
        p = job.download_animation(os.path.join(out, "py.webp"))
        with open(p, "rb") as f:
            data = f.read()
        R.check(data[:4] == b"RIFF" and data[8:12] == b"WEBP",
                "download_animation .webp: a WebP", data[:16])
        R.check(not waits,
                "the server held the answer until the file was made "
                "(?wait=): no 202 to poll again (%.1f s)"
                % (time.monotonic() - t0), waits)
        p = job.download_animation(os.path.join(out, "py.gif"))
        with open(p, "rb") as f:
            R.check(f.read(6) == b"GIF89a", "and .gif: a GIF")
    finally:
        c.sleep = time.sleep
    try:
        job.download_animation(os.path.join(out, "py.avi"))
        R.fail("an unknown extension is refused", "no error")
    except ValueError as e:
        R.check("avi" in str(e), "an unknown extension is refused", e)


def errors(c, inp, tmp, url):
    try:
        c.submit({"frames": 2, "params": {"k": 0}},
                 exemplar=os.path.join(inp, "exemplar.png"),
                 normals=os.path.join(inp, "normals.png"))
        R.fail("a bad job field raises ApiError", "no error")
    except lc.ApiError as e:
        R.check(e.status == 422 and e.code == "invalid_job" and
                e.field == "params.k" and "1..4096" in e.message,
                "a bad job field: ApiError 422 invalid_job, field params.k",
                (e.status, e.code, e.field, e.message))
        R.check("invalid_job" in str(e) and "params.k" in str(e),
                "its text names the code and the field", str(e))
    try:
        c.job("0" * 32).status()
        R.fail("no such job", "no error")
    except lc.ApiError as e:
        R.check(e.status == 404 and e.code == "no_such_job",
                "a job that is not there: 404 no_such_job", e)
    try:
        lc.Client("http://127.0.0.1:1", retries=0).info()
        R.fail("no server: LitblitError", "no error")
    except lc.ApiError as e:
        R.fail("no server: LitblitError, not ApiError", e)
    except lc.LitblitError as e:
        R.check("cannot reach" in str(e), "no server: LitblitError", e)
    r = run_cli(["render", "--server", url, "-e",
                 os.path.join(inp, "exemplar.png"), "-n",
                 os.path.join(inp, "normals.png"), "-o",
                 os.path.join(tmp, "cli-bad"), "--set", "params.k=0"])
    R.check(r.returncode == 1 and "invalid_job" in r.stderr and
            "params.k" in r.stderr,
            "the CLI prints the error's code and field, exit 1",
            (r.returncode, r.stderr))


def run_cli(args, python=None, cwd=None):
    env = dict(os.environ, PYTHONDONTWRITEBYTECODE="1")
    if python is None:
        env["PYTHONPATH"] = PKG
    env.pop("LITBLIT_TOKEN", None)
    return subprocess.run([python or sys.executable, "-m", "litblit_client"]
                          + args, capture_output=True, text=True, env=env,
                          timeout=120 * lt.SLOW, cwd=cwd)


def cli(url, inp, tmp):
    out = os.path.join(tmp, "cli-out")
    r = run_cli(["render", "--server", url, "-e",
                 os.path.join(inp, "exemplar.png"), "-n",
                 os.path.join(inp, "normals.png"), "-o", out, "--frames",
                 "3", "-k", "16", "--phi", "-10", "10"])
    R.check(r.returncode == 0, "CLI render: exit 0", (r.returncode, r.stderr))
    R.check("3/3 frames" in r.stderr and "submitted" in r.stderr,
            "it printed the progress", r.stderr)
    got = sorted(os.listdir(out)) if os.path.isdir(out) else []
    R.check(got == ["frame_0000.png", "frame_0001.png", "frame_0002.png"],
            "and wrote the 3 frames", got)


# --- stubs -----------------------------------------------------------------

class Stub(http.server.ThreadingHTTPServer):
    daemon_threads = True


def start_stub(handler):
    s = Stub(("127.0.0.1", 0), handler)
    threading.Thread(target=s.serve_forever, daemon=True).start()
    return s, "http://127.0.0.1:%d" % s.server_address[1]


def retries():
    seen, auth, keys = [], [], []
    plan = {"/api/v1/info": [(429, "1"), (503, "0"), (200, None)],
            "/api/v1/jobs": [(503, email.utils.formatdate(
                time.time() + 1, usegmt=True)), (202, None)],
            "/api/v1/jobs/" + "a" * 32: [(429, "0")] * 10}

    class H(http.server.BaseHTTPRequestHandler):
        protocol_version = "HTTP/1.1"

        def log_message(self, *a):
            pass

        def answer(self):
            n = int(self.headers.get("Content-Length") or 0)
            body = self.rfile.read(n) if n else b""
            seen.append((self.command, self.path, body))
            auth.append(self.headers.get("Authorization"))
            if self.command == "POST":
                keys.append(self.headers.get("Idempotency-Key"))
            steps = plan.get(self.path) or [(404, None)]
            status, ra = steps.pop(0) if len(steps) > 1 else steps[0]
            if status in (429, 503, 404):
                code = {429: "queue_full", 503: "shutting_down",
                        404: "not_found"}[status]
                out = json.dumps({"error": {"code": code,
                                            "message": "stub"}}).encode()
            elif self.path == "/api/v1/jobs":
                out = json.dumps({"id": "b" * 32, "status": "queued"}).encode()
            else:
                out = b'{"version": "stub"}'
            self.send_response(status)
            if ra is not None:
                self.send_header("Retry-After", ra)
            self.send_header("Content-Type", "application/json")
            self.send_header("Content-Length", str(len(out)))
            self.end_headers()
            self.wfile.write(out)

        do_GET = do_POST = answer

    s, url = start_stub(H)
    try:
        c = lc.Client(url, token="s3cret")
        waits = []
        c.sleep = lambda w: (waits.append(w), time.sleep(min(w, 2)))
        info = c.info()
        R.check(info == {"version": "stub"} and
                [p for _, p, _ in seen].count("/api/v1/info") == 3,
                "429 then 503, then 200: three requests, the answer of the "
                "last", seen)
        R.check(waits == [1.0, 0.0], "the waits were the Retry-Afters "
                "(1 s, 0 s)", waits)
        R.check(auth and all(a == "Bearer s3cret" for a in auth),
                "each request carried the bearer token", auth)
        waits.clear()
        job = c.submit({"exemplar": "sha256:" + "0" * 64,
                        "normals": "sha256:" + "1" * 64})
        posts = [b for m, p, b in seen if m == "POST"]
        R.check(job.id == "b" * 32 and len(posts) == 2 and
                posts[0] == posts[1] and b'"exemplar"' in posts[0],
                "a POST answered 503 is sent again, body and all", posts)
        R.check(len(waits) == 1 and 0 <= waits[0] <= 1.5,
                "after a Retry-After given as an HTTP date", waits)
        R.check(len(keys) == 2 and keys[0] and keys[0] == keys[1] and
                keys[0].startswith('"') and len(keys[0]) == 38,
                "the resent POST carries the same Idempotency-Key (so the "
                "daemon makes one job of the two)", keys)
        waits.clear()
        c.retries = 3
        try:
            c.job("a" * 32).status()
            R.fail("429 past the retries raises ApiError", "no error")
        except lc.ApiError as e:
            R.check(e.status == 429 and e.code == "queue_full" and
                    len(waits) == 3,
                    "429 past the retries: ApiError queue_full after 3 "
                    "retries", (e, waits))
    finally:
        s.shutdown()
        s.server_close()


def reconnect():
    """An event stream cut after its second event: the client comes back
    with Last-Event-ID: 2 and gets the rest."""
    jid = "c" * 32
    seen = []
    events = [(1, "progress", {"done": 0, "total": 2}),
              (2, "progress", {"done": 1, "total": 2}),
              (3, "progress", {"done": 2, "total": 2}),
              (4, "done", {"status": "succeeded", "error": None,
                           "warnings": []})]

    class H(http.server.BaseHTTPRequestHandler):
        protocol_version = "HTTP/1.1"

        def log_message(self, *a):
            pass

        def do_GET(self):
            if self.path.endswith("/events"):
                last = self.headers.get("Last-Event-ID")
                seen.append(last)
                self.send_response(200)
                self.send_header("Content-Type", "text/event-stream")
                self.send_header("Connection", "close")
                self.end_headers()
                self.wfile.write(b"retry: 100\n\n")
                after = int(last or 0)
                for i, (n, name, data) in enumerate(
                        e for e in events if e[0] > after):
                    self.wfile.write(("id: %d\nevent: %s\ndata: %s\n\n"
                                      % (n, name, json.dumps(data))).encode())
                    self.wfile.flush()
                    if last is None and i == 1:
                        # cut mid-way: half an event, then the connection
                        self.wfile.write(b"id: 3\nevent: prog")
                        self.wfile.flush()
                        self.close_connection = True
                        return
                return
            out = json.dumps({"id": jid, "status": "succeeded",
                              "progress": {"done": 2, "total": 2},
                              "frames": []}).encode()
            self.send_response(200)
            self.send_header("Content-Type", "application/json")
            self.send_header("Content-Length", str(len(out)))
            self.end_headers()
            self.wfile.write(out)

    s, url = start_stub(H)
    try:
        c = lc.Client(url)
        calls = []
        final = c.job(jid).wait(on_progress=lambda d, t: calls.append(d))
        R.check(seen == [None, "2"], "the stream cut after event 2: "
                "reconnected with Last-Event-ID: 2", seen)
        R.check(calls == [0, 1, 2] and final["status"] == "succeeded",
                "every progress event once, then the final status",
                (calls, final))
    finally:
        s.shutdown()
        s.server_close()


def unit():
    R.check(lc.asset_id(b"abc") == sha(b"abc"), "asset_id of bytes")
    R.check(lc.frame_name("final", 7) == "frame_0007.png" and
            lc.frame_name("labels", 12) == "labels_0012.png",
            "frame_name: litblit render's names")
    from litblit_client.client import retry_after
    R.check(retry_after("5") == 5.0 and retry_after(None, 1.0) == 1.0 and
            retry_after("junk", 2.0) == 2.0 and
            3 <= retry_after(email.utils.formatdate(time.time() + 4,
                                                    usegmt=True)) <= 4.5,
            "Retry-After: seconds, an HTTP date, absent, unreadable")
    c = lc.Client("127.0.0.1:8080/litblit/")
    R.check(c.base == "http://127.0.0.1:8080/litblit",
            "a URL without a scheme is http; a path prefixes the requests",
            c.base)
    for bad in ("ftp://x", "http://", "http://h:99999"):
        try:
            lc.Client(bad)
            R.fail("URL %s refused" % bad, "accepted")
        except lc.LitblitError:
            R.ok("URL %s refused" % bad)


def venv(tmp):
    """pip install of the package into a venv, offline: an interpreter
    with setuptools and wheel (Debian's python3-setuptools, python3-wheel,
    python3-venv)."""
    probe = "import ensurepip, setuptools, wheel, venv"
    py = None
    for cand in (sys.executable, "/usr/bin/python3"):
        if cand and os.access(cand, os.X_OK) and subprocess.run(
                [cand, "-c", probe], capture_output=True).returncode == 0:
            py = cand
            break
    if py is None:
        lt.note("skip the venv install: no python3 with venv, setuptools "
                "and wheel")
        return
    # a copy: an in-tree build would leave build/ and *.egg-info in srcdir
    src = os.path.join(tmp, "pkg")
    shutil.copytree(PKG, src, ignore=shutil.ignore_patterns(
        "__pycache__", "build", "*.egg-info"))
    env_dir = os.path.join(tmp, "venv")
    r = subprocess.run([py, "-m", "venv", "--system-site-packages", env_dir],
                       capture_output=True, text=True, timeout=120)
    R.check(r.returncode == 0, "python3 -m venv --system-site-packages (%s)"
            % py, r.stderr)
    pip = os.path.join(env_dir, "bin", "pip")
    env = dict(os.environ, PIP_DISABLE_PIP_VERSION_CHECK="1")
    env.pop("PYTHONPATH", None)
    r = subprocess.run([pip, "install", "--no-index", "--no-build-isolation",
                        src], capture_output=True, text=True, timeout=300,
                       env=env, cwd=tmp)
    R.check(r.returncode == 0, "pip install --no-index --no-build-isolation "
            "./clients/python", (r.stdout[-1500:], r.stderr[-1500:]))
    vpy = os.path.join(env_dir, "bin", "python")
    r = run_cli(["--help"], python=vpy, cwd=tmp)
    R.check(r.returncode == 0 and "render" in r.stdout,
            "the venv's python -m litblit_client --help", (r.returncode,
                                                           r.stdout, r.stderr))
    r = subprocess.run([vpy, "-c", "import litblit_client as m; "
                        "print(m.__file__, m.__version__)"],
                       capture_output=True, text=True, cwd=tmp, env=env)
    R.check(r.returncode == 0 and r.stdout.startswith(env_dir),
            "it imports the copy installed in the venv", r.stdout)
    r = subprocess.run([os.path.join(env_dir, "bin", "litblit-client"),
                        "render", "--help"], capture_output=True, text=True,
                       cwd=tmp, env=env)
    R.check(r.returncode == 0 and "--server" in r.stdout,
            "and the litblit-client script", (r.returncode, r.stderr))


def body(exe, cli_exe, tmp):
    inp = os.path.join(tmp, "in")
    ex, nm = lt.sample_pngs(cli_exe, inp, 64)
    conf = os.path.join(tmp, "d.conf")
    with open(conf, "w") as f:
        f.write("litblit_cli = %s\n" % os.path.abspath(cli_exe))
    d = lt.Daemon(exe, os.path.join(tmp, "state"), os.path.join(tmp, "d.log"),
                  config=conf)
    d.start()
    url = "http://127.0.0.1:%d" % d.port
    c = lc.Client(url)
    out = os.path.join(tmp, "out")
    lt.section(R, "unit", unit)
    job = lt.section(R, "end to end", end_to_end, d, c, inp, out, ex, nm)
    lt.section(R, "cancel", cancel, d, c, inp)
    if job is not None:
        lt.section(R, "animation", animation, c, job, out)
    lt.section(R, "errors", errors, c, inp, tmp, url)
    lt.section(R, "cli", cli, url, inp, tmp)
    lt.section(R, "retries", retries)
    lt.section(R, "reconnect", reconnect)
    d.stop()
    lt.section(R, "venv", venv, tmp)


if __name__ == "__main__":
    sys.exit(lt.run_test(R, "client", body))
