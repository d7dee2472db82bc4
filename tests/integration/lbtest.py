"""Harness of litblitd's integration tests: start and stop the real daemon on
a loopback port with a temporary state dir, talk HTTP to it, report checks.

Python 3 standard library only. Every daemon started here is registered and
stopped by stop_all() (SIGTERM, then SIGKILL), which the test calls in a
finally block, so a failing or interrupted test leaves nothing running.
"""

import http.client
import json
import os
import re
import shlex
import signal
import socket
import struct
import subprocess
import threading
import time
import zlib


# A command the daemon runs under (LITBLITD_WRAPPER="valgrind ..." for the
# leak check of scripts/run valgrind), and a factor for every timeout here
# (LB_TEST_SLOW, e.g. 20 under valgrind).
WRAPPER = shlex.split(os.environ.get("LITBLITD_WRAPPER", ""))
SLOW = float(os.environ.get("LB_TEST_SLOW", "1") or 1)


class Report:
    """Counts checks and prints one "ok - ..." / "not ok - ..." line each."""

    def __init__(self):
        self.passed = 0
        self.failed = 0

    def ok(self, what):
        self.passed += 1
        print("ok - %s" % what, flush=True)

    def fail(self, what, detail=""):
        self.failed += 1
        detail = str(detail).replace("\n", "\n#   ")
        print("not ok - %s: %s" % (what, detail), flush=True)

    def check(self, cond, what, detail=""):
        """ok when cond is true, otherwise not ok with detail; returns cond."""
        if cond:
            self.ok(what)
        else:
            self.fail(what, detail)
        return bool(cond)

    def summary(self):
        print("%d passed, %d failed" % (self.passed, self.failed), flush=True)
        return 1 if self.failed else 0


def read_text(path):
    """A file's text (a log being written: bytes that are not UTF-8 yet are
    replaced), or "" while it does not exist."""
    try:
        with open(path, "rb") as f:
            return f.read().decode("utf-8", "replace")
    except FileNotFoundError:
        return ""


def note(msg):
    """A diagnostic line (TAP-style comment)."""
    print("# " + str(msg).replace("\n", "\n# "), flush=True)


def free_port():
    """A port number that was free a moment ago on 127.0.0.1."""
    s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    try:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]
    finally:
        s.close()


class Resp:
    """One HTTP answer: status, headers (case-insensitive get), body bytes."""

    def __init__(self, status, headers, body, elapsed):
        self.status = status
        self.headers = headers      # http.client.HTTPMessage
        self.body = body
        self.elapsed = elapsed
        self._json = None

    def header(self, name, default=None):
        return self.headers.get(name, default)

    def json(self):
        if self._json is None:
            self._json = json.loads(self.body.decode("utf-8"))
        return self._json

    def try_json(self):
        try:
            return self.json()
        except (ValueError, UnicodeDecodeError):
            return None

    def error(self):
        """The error object of a JSON error answer, or None."""
        doc = self.try_json()
        if isinstance(doc, dict) and isinstance(doc.get("error"), dict):
            return doc["error"]
        return None

    def __repr__(self):
        body = self.body[:300]
        try:
            body = body.decode("utf-8")
        except UnicodeDecodeError:
            body = repr(body)
        return "HTTP %d %s" % (self.status, body)


class DaemonError(Exception):
    pass


_daemons = []


class Daemon:
    """One litblitd process. start() may be called again after stop() or
    kill9(): it restarts on the same state dir with a new port."""

    def __init__(self, exe, state_dir, log_path, workers=2, config=None,
                 extra=()):
        self.exe = exe
        self.state_dir = state_dir
        self.log_path = log_path
        self.workers = workers
        self.config = config
        self.extra = list(extra)
        self.proc = None
        self.port = None
        self.token = None
        _daemons.append(self)

    def argv(self):
        a = WRAPPER + [self.exe]
        if self.config:
            a += ["-c", self.config]
        a += ["--listen", "127.0.0.1:%d" % self.port,
              "--state-dir", self.state_dir,
              "--workers", str(self.workers)]
        return a + self.extra

    def start(self, ready_timeout=5.0):
        """Start and wait until GET /healthz answers 200 (at most
        ready_timeout seconds). Returns the seconds it took."""
        if self.alive():
            raise DaemonError("already running")
        self.port = free_port()
        log = open(self.log_path, "ab")
        log.write(("--- start %s\n" % " ".join(self.argv())).encode())
        log.flush()
        t0 = time.monotonic()
        self.proc = subprocess.Popen(self.argv(), stdin=subprocess.DEVNULL,
                                     stdout=log, stderr=log)
        log.close()
        deadline = t0 + ready_timeout * SLOW
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise DaemonError("exited with %d before it was ready:\n%s"
                                  % (self.proc.returncode, self.log_tail()))
            try:
                r = self.request("GET", "/healthz", timeout=1)
                if r.status == 200:
                    return time.monotonic() - t0
            except OSError:
                pass
            time.sleep(0.05)
        self.kill9()
        raise DaemonError("GET /healthz did not answer 200 within %.0f s:\n%s"
                          % (ready_timeout, self.log_tail()))

    def alive(self):
        return self.proc is not None and self.proc.poll() is None

    def stop(self, timeout=10.0):
        """SIGTERM, wait at most timeout seconds, SIGKILL as a last resort.
        Returns (exit status, seconds, killed)."""
        if self.proc is None:
            return (None, 0.0, False)
        t0 = time.monotonic()
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
        try:
            rc = self.proc.wait(timeout * SLOW)
            return (rc, time.monotonic() - t0, False)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            rc = self.proc.wait()
            return (rc, time.monotonic() - t0, True)

    def kill9(self):
        if self.proc is not None and self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()

    def log_tail(self, n=25):
        try:
            with open(self.log_path, "rb") as f:
                lines = f.read().decode("utf-8", "replace").splitlines()
        except OSError:
            return "(no log)"
        return "\n".join("  | " + l for l in lines[-n:])

    def connect(self, timeout=10):
        return http.client.HTTPConnection("127.0.0.1", self.port,
                                          timeout=timeout * SLOW)

    def request(self, method, path, body=None, headers=None, timeout=10,
                token=None):
        """One request on a fresh connection; raises OSError when the
        connection fails. `token` (or self.token) adds a bearer header."""
        h = dict(headers or {})
        tok = token if token is not None else self.token
        if tok:
            h.setdefault("Authorization", "Bearer " + tok)
        if isinstance(body, (dict, list)):
            body = json.dumps(body).encode()
            h.setdefault("Content-Type", "application/json")
        elif isinstance(body, str):
            body = body.encode()
        c = self.connect(timeout)
        try:
            t0 = time.monotonic()
            c.request(method, path, body=body, headers=h)
            r = c.getresponse()
            data = r.read()
            return Resp(r.status, r.headers, data, time.monotonic() - t0)
        finally:
            c.close()

    def get_json(self, path):
        r = self.request("GET", path)
        if r.status != 200:
            raise DaemonError("GET %s: %r" % (path, r))
        return r.json()

    def metric(self, name, labels="", token=None):
        """The value of one /metrics sample (`labels` as written, e.g.
        '{result="hit"}'), or None when it is absent."""
        r = self.request("GET", "/metrics", token=token)
        if r.status != 200:
            raise DaemonError("GET /metrics: %r" % r)
        return metric(r.body.decode(), name, labels)

    def upload(self, data):
        """POST a PNG, or an OpenEXR file (told by its magic number);
        returns the answer."""
        ctype = "image/x-exr" if data[:4] == b"\x76\x2f\x31\x01" \
            else "image/png"
        return self.request("POST", "/api/v1/assets", body=data,
                            headers={"Content-Type": ctype})

    def upload_id(self, data):
        r = self.upload(data)
        if r.status not in (200, 201):
            raise DaemonError("POST /api/v1/assets: %r" % r)
        return r.json()["id"]

    def submit(self, doc):
        """POST a JSON job; returns its id (raises unless 202)."""
        r = self.request("POST", "/api/v1/jobs", body=doc)
        if r.status != 202:
            raise DaemonError("POST /api/v1/jobs: %r" % r)
        return r.json()["id"]

    def job(self, jid):
        return self.get_json("/api/v1/jobs/" + jid)

    def wait_job(self, jid, until=("succeeded",), timeout=30.0,
                 interval=0.05):
        """Poll the job until its status is in `until`; returns the status
        document. Raises on timeout or on an unexpected final status."""
        final = ("succeeded", "failed", "canceled")
        deadline = time.monotonic() + timeout * SLOW
        while True:
            doc = self.job(jid)
            if doc.get("status") in until:
                return doc
            if doc.get("status") in final:
                raise DaemonError("job %s ended %s (error %r), wanted %s"
                                  % (jid, doc.get("status"), doc.get("error"),
                                     "/".join(until)))
            if time.monotonic() > deadline:
                raise DaemonError("job %s still %s (%r) after %.0f s"
                                  % (jid, doc.get("status"),
                                     doc.get("progress"), timeout))
            time.sleep(interval)

    def wait_done(self, jid, n, timeout=30.0, interval=0.01):
        """Poll until progress.done >= n; returns the status document."""
        deadline = time.monotonic() + timeout * SLOW
        while True:
            doc = self.job(jid)
            if doc["progress"]["done"] >= n or doc["status"] in (
                    "succeeded", "failed", "canceled"):
                return doc
            if time.monotonic() > deadline:
                raise DaemonError("job %s: %r after %.0f s"
                                  % (jid, doc.get("progress"), timeout))
            time.sleep(interval)


def metric(text, name, labels=""):
    """One sample of a Prometheus text, or None."""
    m = re.search(r"^%s%s (\S+)$" % (re.escape(name), re.escape(labels)),
                  text, re.M)
    return float(m.group(1)) if m else None


def section(report, name, fn, *args):
    """Run one group of checks; an exception in it is one failed check
    named after the group. Returns what fn returned, None on failure."""
    note("--- " + name)
    try:
        return fn(*args)
    except Exception as e:  # noqa: BLE001 - one failed check
        import traceback
        tb = traceback.extract_tb(e.__traceback__)
        where = ", ".join("%s:%d" % (os.path.basename(f.filename), f.lineno)
                          for f in tb[1:])
        report.fail(name, "%s: %s (at %s)" % (type(e).__name__, e, where))
        return None


def run_test(report, prefix, body):
    """An integration test's main: skip (77) unless $LITBLITD and $LITBLIT
    name executables, else body(exe, cli, tmp) with a temporary folder; on
    failure the log tails of the daemons started, and however it ends every
    daemon stopped and the folder removed. Returns the exit status."""
    import shutil
    import tempfile
    exe = os.environ.get("LITBLITD", "")
    cli = os.environ.get("LITBLIT", "")
    for var, path in (("LITBLITD", exe), ("LITBLIT", cli)):
        if not path or not os.access(path, os.X_OK):
            print("skip: $%s is not set to an executable" % var)
            return 77
    tmp = tempfile.mkdtemp(prefix="litblit-%s." % prefix)
    try:
        body(exe, cli, tmp)
        if report.failed:
            for d in _daemons:
                note("log of %s:\n%s" % (d.log_path, d.log_tail(30)))
    finally:
        stop_all()
        shutil.rmtree(tmp, ignore_errors=True)
    return report.summary()


def stop_all():
    """Stop every daemon this harness started (called from finally)."""
    for d in _daemons:
        if d.alive():
            _, _, killed = d.stop(10.0)
            if killed:
                note("daemon on port %s needed SIGKILL" % d.port)


def load_test(daemon, path, nthreads, duration):
    """`nthreads` clients, each on its own keep-alive connection, GET
    `path` as fast as they can for `duration` seconds. Returns {"latencies":
    sorted seconds of the 200 answers that parsed as JSON, "failures":
    descriptions of the others, "seconds": wall time, "stuck": threads
    that did not finish}."""
    lat = [[] for _ in range(nthreads)]
    fails = [[] for _ in range(nthreads)]
    barrier = threading.Barrier(nthreads + 1)
    stop_at = [0.0]

    def poller(k):
        c = daemon.connect(10)
        barrier.wait()
        while time.monotonic() < stop_at[0]:
            t0 = time.monotonic()
            try:
                c.request("GET", path)
                r = c.getresponse()
                body = r.read()
                dt = time.monotonic() - t0
                if r.status != 200:
                    fails[k].append("HTTP %d" % r.status)
                    continue
                json.loads(body)
                lat[k].append(dt)
            except Exception as e:  # noqa: BLE001 - every failure counts
                fails[k].append("%s: %s" % (type(e).__name__, e))
                c.close()
                c = daemon.connect(10)
        c.close()

    threads = [threading.Thread(target=poller, args=(k,), daemon=True)
               for k in range(nthreads)]
    for t in threads:
        t.start()
    stop_at[0] = time.monotonic() + duration
    t0 = time.monotonic()
    barrier.wait()
    for t in threads:
        t.join(duration + 30 * SLOW)    # a hang detector
    return {"latencies": sorted(x for l in lat for x in l),
            "failures": [f for fl in fails for f in fl],
            "seconds": time.monotonic() - t0,
            "stuck": sum(t.is_alive() for t in threads)}


def raw_request(port, head, body, timeout=10):
    """Send a request by hand (head: str without the final CRLF CRLF) and
    read the answer even when the server answers before taking the whole
    body and closes. Returns (status, headers dict lowercased, body) or
    raises OSError when nothing came back."""
    s = socket.create_connection(("127.0.0.1", port), timeout=timeout * SLOW)
    try:
        try:
            s.sendall(head.encode() + b"\r\n\r\n")
            for i in range(0, len(body), 16384):
                s.sendall(body[i:i + 16384])
        except (BrokenPipeError, ConnectionResetError):
            pass
        data = b""
        try:
            while True:
                chunk = s.recv(65536)
                if not chunk:
                    break
                data += chunk
                if b"\r\n\r\n" in data:
                    h, _, rest = data.partition(b"\r\n\r\n")
                    m = re.search(rb"(?im)^content-length:\s*(\d+)", h)
                    if m and len(rest) >= int(m.group(1)):
                        break
        except (ConnectionResetError, socket.timeout):
            pass
    finally:
        s.close()
    if not data:
        raise OSError("no answer")
    h, _, rest = data.partition(b"\r\n\r\n")
    lines = h.decode("latin-1").split("\r\n")
    status = int(lines[0].split()[1])
    headers = {}
    for l in lines[1:]:
        k, _, v = l.partition(":")
        headers[k.strip().lower()] = v.strip()
    return status, headers, rest


# --- PNG -----------------------------------------------------------------

PNG_SIG = b"\x89PNG\r\n\x1a\n"
_CHANNELS = {0: 1, 2: 3, 3: 3, 4: 2, 6: 4}


def png_info(data):
    """(width, height, channels, bit_depth) from a PNG's IHDR, or None."""
    if len(data) < 33 or data[:8] != PNG_SIG or data[12:16] != b"IHDR":
        return None
    w, h, depth, ctype = struct.unpack(">IIBB", data[16:26])
    return (w, h, _CHANNELS.get(ctype), depth)


def png_chunk(ctype, payload):
    return (struct.pack(">I", len(payload)) + ctype + payload +
            struct.pack(">I", zlib.crc32(ctype + payload) & 0xffffffff))


def png_variant(png, tag):
    """The same image, other bytes (another asset id): a tEXt chunk before
    IEND."""
    return png[:-12] + png_chunk(b"tEXt", b"litblit-test\0" + tag.encode()) \
        + png[-12:]


def sample_pngs(cli, out, size):
    """`litblit sample` of `size` into folder out: (exemplar, normals),
    the PNGs' bytes."""
    subprocess.run([cli, "sample", "-o", out, "--size", str(size)],
                   check=True, capture_output=True, timeout=120)
    with open(os.path.join(out, "exemplar.png"), "rb") as f:
        ex = f.read()
    with open(os.path.join(out, "normals.png"), "rb") as f:
        nm = f.read()
    return ex, nm


def stored_assets(daemon):
    """The asset files in the daemon's state dir, sorted."""
    folder = os.path.join(daemon.state_dir, "assets")
    return sorted(f for f in os.listdir(folder) if not f.startswith("."))


def error_code(r):
    """The API error code of a reply ("error": {"code": ...}), or None."""
    doc = r.try_json()
    return (doc or {}).get("error", {}).get("code") \
        if isinstance(doc, dict) else None


def png_bomb(w=100000, h=100000):
    """A well-formed PNG (correct CRCs) whose header claims w x h RGBA
    8-bit pixels, with a tiny IDAT: what a decompression bomb looks like
    before any pixel is inflated."""
    ihdr = struct.pack(">IIBBBBB", w, h, 8, 6, 0, 0, 0)
    idat = zlib.compress(b"\x00" * 4096, 9)
    return (PNG_SIG + png_chunk(b"IHDR", ihdr) + png_chunk(b"IDAT", idat) +
            png_chunk(b"IEND", b""))


# --- multipart/form-data --------------------------------------------------

def multipart(parts, boundary="----litblit-it-7d3f0c9a5b1e"):
    """parts: (name, filename or None, content_type or None, bytes).
    Returns (content_type_header, body)."""
    out = []
    for name, filename, ctype, data in parts:
        disp = 'form-data; name="%s"' % name
        if filename is not None:
            disp += '; filename="%s"' % filename
        head = "--%s\r\nContent-Disposition: %s\r\n" % (boundary, disp)
        if ctype:
            head += "Content-Type: %s\r\n" % ctype
        out.append(head.encode() + b"\r\n" + data + b"\r\n")
    out.append(("--%s--\r\n" % boundary).encode())
    return "multipart/form-data; boundary=" + boundary, b"".join(out)


# --- Server-Sent Events ---------------------------------------------------

def sse_next(r):
    """The next item of an event stream being read from r (anything with
    readline()): an event (id, event, data as text), ":" for a comment
    line, or None at the end of the stream. A block without data (e.g.
    only "retry:") is no event."""
    cur, data = {}, []
    while True:
        line = r.readline()
        if not line:
            return None
        line = line.decode("utf-8").rstrip("\r\n")
        if line == "":
            if data:
                return (cur.get("id"), cur.get("event", "message"),
                        "\n".join(data))
            cur, data = {}, []
            continue
        if line.startswith(":"):
            if not data and not cur:
                return ":"
            continue
        field, _, value = line.partition(":")
        if value.startswith(" "):
            value = value[1:]
        if field == "data":
            data.append(value)
        else:
            cur[field] = value


def sse_read(daemon, path, headers=None, timeout=30.0, until_done=True):
    """Read an event stream; returns (response, events, comments) where
    events are dicts {"id", "event", "data"} in arrival order (data parsed
    as JSON when it is JSON). Stops after a "done" event when until_done,
    or when the server closes."""
    c = daemon.connect(timeout)
    h = {"Accept": "text/event-stream"}
    if daemon.token:
        h["Authorization"] = "Bearer " + daemon.token
    h.update(headers or {})
    events, comments = [], 0
    try:
        c.request("GET", path, headers=h)
        r = c.getresponse()
        if r.status != 200:
            return Resp(r.status, r.headers, r.read(), 0), events, comments
        deadline = time.monotonic() + timeout * SLOW
        while time.monotonic() < deadline:
            got = sse_next(r)
            if got is None:
                break
            if got == ":":
                comments += 1
                continue
            ev_id, name, data = got
            try:
                data = json.loads(data)
            except ValueError:
                pass
            events.append({"id": ev_id, "event": name, "data": data})
            if until_done and name == "done":
                break
        return Resp(r.status, r.headers, b"", 0), events, comments
    finally:
        c.close()
