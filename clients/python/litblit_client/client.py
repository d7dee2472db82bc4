"""A client for litblitd's HTTP API (doc/api.md), Python standard library only.

    from litblit_client import Client

    c = Client("http://127.0.0.1:8080", token=None)
    job = c.submit({"frames": 8}, exemplar="exemplar.png",
                   normals=["normals.png"])
    final = job.wait(on_progress=lambda done, total: print(done, total))
    if final["status"] == "succeeded":
        job.download_frames("out")
        job.download_animation("out/sweep.webp")

Uploads are content-addressed: an asset's id is "sha256:" and the hex SHA-256
of the file's bytes, so submit() asks the server (HEAD) for each file and
uploads only those it lacks. Every request retries the answers 429 and 503
after their Retry-After; other error answers raise ApiError with the API's
error code, message and field. The event stream of a job is followed with
reconnects (Last-Event-ID) when the connection drops.

This file is one module with no imports of its own package, so that it can
be copied as it is (scripts/vendor_client.py copies it into the Blender
add-on).
"""

import email.utils
import hashlib
import http.client
import json
import os
import re
import tempfile
import time
import urllib.error
import urllib.parse
import urllib.request
import uuid

__version__ = "0.1.0"

#: What a program can check before relying on a feature of this module
#: (the Blender add-on uses an installed copy only when it is this level or
#: above).
API_LEVEL = 1

ASSET_ID_RE = re.compile(r"sha256:[0-9a-f]{64}")
JOB_ID_RE = re.compile(r"[A-Za-z0-9_-]{1,128}")
END_STATES = ("succeeded", "failed", "canceled")
ANIMATION_FORMATS = ("webp", "mp4", "webm", "gif")
LAYERS = ("final", "base", "detail", "clusters", "labels", "guidance")
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
EXR_MAGIC = b"\x76\x2f\x31\x01"


class LitblitError(Exception):
    """Every error of this module: the server could not be reached, an
    answer was not what the API says, or (ApiError) an error answer."""


class ApiError(LitblitError):
    """An error answer of the API: `status` (the HTTP status), `code` (the
    API's stable error code, e.g. "invalid_job"; None when the body held
    none), `message`, `field` (the job field or parameter, or None),
    `method` and `path` of the request, and `retry_after` (seconds, or
    None)."""

    def __init__(self, status, code, message, field=None, method=None,
                 path=None, retry_after=None):
        self.status = status
        self.code = code
        self.message = message
        self.field = field
        self.method = method
        self.path = path
        self.retry_after = retry_after
        super().__init__(self.__str__())

    def __str__(self):
        s = "HTTP %d" % self.status
        if self.method:
            s = "%s %s: %s" % (self.method, self.path, s)
        if self.code:
            s += " %s" % self.code
        if self.message:
            s += ": %s" % self.message
        if self.field:
            s += " (field %s)" % self.field
        return s


class Event:
    """One event of a job's stream: `id` (a str, or None), `event`
    ("progress", "frame", "done", ...) and `data` (parsed JSON, or the
    text when it is not JSON)."""

    __slots__ = ("id", "event", "data")

    def __init__(self, id, event, data):
        self.id = id
        self.event = event
        self.data = data

    def __repr__(self):
        return "Event(%r, %r, %r)" % (self.id, self.event, self.data)


def text(value, cap=500):
    """A server's string made safe to show: printable characters only, cut
    to cap characters."""
    s = value if isinstance(value, str) else json.dumps(value)
    s = "".join(c if c.isprintable() else "?" for c in s)
    return s if len(s) <= cap else s[:cap] + "..."


def show(value, cap=200):
    """A value from elsewhere (a server's answer, a file) fit to print in
    a message: repr() escapes control characters, and it is cut short."""
    s = repr(value)
    return s if len(s) <= cap else s[:cap] + "..."


def asset_id(source):
    """The asset id a file would get: "sha256:" and the hex SHA-256 of its
    bytes. `source` is a path or the bytes themselves."""
    h = hashlib.sha256()
    if isinstance(source, (bytes, bytearray, memoryview)):
        h.update(source)
    else:
        with open(source, "rb") as f:
            for chunk in iter(lambda: f.read(1 << 20), b""):
                h.update(chunk)
    return "sha256:" + h.hexdigest()


def media_type(data):
    """The Content-Type of an upload, from its first bytes: image/png,
    image/x-exr, or None for anything else."""
    if data[:8] == PNG_MAGIC:
        return "image/png"
    if data[:4] == EXR_MAGIC:
        return "image/x-exr"
    return None


def retry_after(value, default=1.0):
    """Seconds to wait from a Retry-After header (delta seconds or an HTTP
    date); `default` when it is absent or unreadable."""
    if value is None:
        return default
    value = value.strip()
    if value.isdigit():
        return float(value)
    try:
        when = email.utils.parsedate_to_datetime(value)
    except (TypeError, ValueError, IndexError):
        return default
    if when is None:
        return default
    return max(0.0, when.timestamp() - time.time())


def frame_name(layer, index):
    """The file name litblit render writes for frame `index` of `layer`:
    frame_0007.png for the final layer, clusters_0007.png for the others."""
    return "%s_%04d.png" % ("frame" if layer == "final" else layer, index)


def _origin(u):
    return (u.scheme, (u.hostname or "").lower(),
            u.port or (443 if u.scheme == "https" else 80))


class _NoRedirect(urllib.request.HTTPRedirectHandler):
    """Redirects are refused: litblitd sends none, and following one would
    take the request (and its Authorization) elsewhere."""

    def http_error_302(self, req, fp, code, msg, headers):
        where = headers.get("Location") or headers.get("URI") or "nowhere"
        fp.close()
        raise LitblitError(
            "%s %s: the server answered %d, a redirect to %s; litblit_client "
            "follows no redirects (litblitd sends none): give the server's "
            "own URL" % (req.get_method(), urllib.parse.urlsplit(
                req.full_url).path, code, show(where)))

    http_error_301 = http_error_303 = http_error_307 = http_error_302
    http_error_308 = http_error_302


def write_atomic(path, data):
    """Write data (bytes, or a callable writing into the file object it is
    given) into path through a new temporary file beside it (created
    O_EXCL, so never an existing file or symlink); os.replace() then
    replaces what was at path, a symlink included, never following it."""
    fd, tmp = tempfile.mkstemp(prefix=".%s." % os.path.basename(path),
                               suffix=".part",
                               dir=os.path.dirname(os.path.abspath(path)))
    try:
        with os.fdopen(fd, "wb") as f:
            if callable(data):
                data(f)
            else:
                f.write(data)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def read_capped(resp, cap, what, deadline):
    """The whole body of resp, at most cap bytes and until deadline
    (time.monotonic()), else a LitblitError naming what."""
    n = resp.headers.get("Content-Length")
    if n is not None and n.strip().isdigit() and int(n) > cap:
        raise LitblitError("%s: the answer is %s bytes, over the %d this "
                           "client reads" % (what, n.strip(), cap))
    chunks, size = [], 0
    while True:
        if time.monotonic() > deadline:
            raise LitblitError("%s: the answer took too long (%d bytes so "
                               "far)" % (what, size))
        b = resp.read(min(65536, cap + 1 - size))
        if not b:
            return b"".join(chunks)
        size += len(b)
        chunks.append(b)
        if size > cap:
            raise LitblitError("%s: the answer is over %d bytes, the most "
                               "this client reads" % (what, cap))


class Client:
    """A connection to one litblitd: `url` such as http://127.0.0.1:8080
    (http:// is assumed without a scheme; a path, e.g. behind a reverse
    proxy, prefixes every request's), `token` the bearer token when the
    daemon has tokens, `timeout` the seconds a socket may wait.

    Every request retries 429 and 503 answers up to `retries` times, each
    after its Retry-After (at most `max_retry_wait` seconds; 1 s when the
    header is absent). Redirects are refused. Proxies from the environment
    are used except for a loopback server.

    The attributes max_json_bytes, max_error_bytes, max_event_line,
    max_event_data, json_deadline and download_deadline bound what is read
    from a server that misbehaves."""

    max_json_bytes = 16 << 20
    max_error_bytes = 64 << 10
    max_event_line = 64 << 10
    max_event_data = 1 << 20
    json_deadline = 300.0
    download_deadline = 600.0
    stream_timeout = 90.0

    def __init__(self, url, token=None, timeout=60.0, retries=8,
                 max_retry_wait=120.0):
        url = (url or "").strip()
        if "://" not in url:
            url = "http://" + url
        self.base = url.rstrip("/")
        u = urllib.parse.urlsplit(self.base)
        try:
            u.port
        except ValueError:
            u = None
        if u is None or u.scheme not in ("http", "https") or not u.hostname:
            raise LitblitError("server URL %r: expected http://HOST:PORT"
                               % url)
        self.origin = _origin(u)
        self.token = token or None
        self.timeout = timeout
        self.retries = retries
        self.max_retry_wait = max_retry_wait
        self.sleep = time.sleep
        #: asset ids this client has uploaded (POST /api/v1/assets), in order
        self.uploads = []
        handlers = [_NoRedirect()]
        if u.hostname in ("127.0.0.1", "localhost", "::1"):
            handlers.append(urllib.request.ProxyHandler({}))
        self.opener = urllib.request.build_opener(*handlers)

    # --- requests ----------------------------------------------------------

    def _request(self, method, path, body, ctype, headers):
        url = self.base + path
        if _origin(urllib.parse.urlsplit(url)) != self.origin:
            raise LitblitError("%s: not on the server %s" % (show(path),
                                                             self.base))
        h = {"Accept": "application/json"}
        if ctype:
            h["Content-Type"] = ctype
        h.update(headers or {})
        req = urllib.request.Request(url, data=body, headers=h,
                                     method=method)
        if self.token:
            # never copied onto a redirected request (none is followed)
            req.add_unredirected_header("Authorization",
                                        "Bearer " + self.token)
        return req

    def _api_error(self, e, method, path):
        try:
            body = e.read(self.max_error_bytes)
        except (OSError, http.client.HTTPException):
            body = b""
        code = message = field = None
        try:
            err = json.loads(body.decode("utf-8")).get("error")
            if isinstance(err, dict):
                code = text(err["code"]) if "code" in err else None
                message = text(err.get("message", "")) or None
                field = text(err["field"]) if err.get("field") else None
        except (ValueError, AttributeError, UnicodeDecodeError):
            pass
        if message is None and code is None:
            message = text(e.reason if isinstance(e.reason, str) else "")
        ra = e.headers.get("Retry-After") if e.headers else None
        return ApiError(e.code, code, message, field, method, path,
                        retry_after(ra, None) if ra else None)

    def open(self, method, path, body=None, ctype=None, headers=None,
             timeout=None):
        """Send one request (path from the server's root, e.g.
        "/api/v1/info") and return the open response (an
        http.client.HTTPResponse-like object to read and close) when its
        status is 2xx. 429 and 503 are retried after their Retry-After;
        another error answer raises ApiError; a connection that fails
        raises LitblitError."""
        tries = 0
        while True:
            req = self._request(method, path, body, ctype, headers)
            try:
                return self.opener.open(req, timeout=timeout or self.timeout)
            except urllib.error.HTTPError as e:
                err = self._api_error(e, method, path)
                e.close()
                if err.status in (429, 503) and tries < self.retries:
                    tries += 1
                    wait = err.retry_after if err.retry_after is not None \
                        else 1.0
                    self.sleep(min(max(wait, 0.0), self.max_retry_wait))
                    continue
                raise err from None
            except urllib.error.URLError as e:
                raise LitblitError("cannot reach litblitd at %s: %s"
                                   % (self.base, getattr(e, "reason", e))) \
                    from None
            except (OSError, http.client.HTTPException) as e:
                raise LitblitError("cannot reach litblitd at %s: %s"
                                   % (self.base, e)) from None

    def request(self, method, path, body=None, ctype=None, headers=None,
                timeout=None, max_bytes=None, deadline=None, what=None):
        """One request, its answer read whole: at most `max_bytes` (default
        max_json_bytes) within `deadline` seconds (default json_deadline),
        else a LitblitError starting with `what` (default "METHOD path").
        Returns (status, headers, body bytes)."""
        what = what or "%s %s" % (method, path)
        try:
            with self.open(method, path, body, ctype, headers, timeout) as r:
                data = b"" if method == "HEAD" else read_capped(
                    r, max_bytes or self.max_json_bytes, what,
                    time.monotonic() + (deadline or self.json_deadline))
                return r.status, r.headers, data
        except (OSError, http.client.HTTPException) as e:
            raise LitblitError("%s: %s" % (what, e)) from None

    def call(self, method, path, doc=None, body=None, ctype=None,
             timeout=None, headers=None):
        """A request whose answer is a JSON object, returned as a dict.
        `doc` is sent as a JSON body; or `body` bytes with `ctype`."""
        if doc is not None:
            body = json.dumps(doc).encode("utf-8")
            ctype = "application/json"
        _, _, data = self.request(method, path, body, ctype, headers=headers,
                                  timeout=timeout)
        try:
            out = json.loads(data.decode("utf-8")) if data else {}
        except (ValueError, UnicodeDecodeError):
            raise LitblitError("%s %s: the answer is not JSON"
                               % (method, path)) from None
        if not isinstance(out, dict):
            raise LitblitError("%s %s: the answer is not a JSON object"
                               % (method, path))
        return out

    def download(self, path, dest, max_bytes=None, deadline=None):
        """GET path into the file dest (written under a temporary name,
        then renamed); at most max_bytes (default: no cap) within deadline
        seconds (default download_deadline). Returns the bytes written."""
        what = "GET %s" % path
        end = time.monotonic() + (deadline or self.download_deadline)
        size = [0]
        try:
            with self.open("GET", path) as r:
                write_atomic(dest, lambda f: _copy(r, f, what, end, max_bytes,
                                                   size))
            return size[0]
        except (OSError, http.client.HTTPException) as e:
            raise LitblitError("%s: %s" % (what, e)) from None

    # --- the API -----------------------------------------------------------

    def info(self):
        """GET /api/v1/info: the daemon's version, limits and defaults."""
        return self.call("GET", "/api/v1/info")

    def has_asset(self, aid):
        """Whether the server holds asset `aid` (for this token): HEAD
        /api/v1/assets/{id}."""
        if not ASSET_ID_RE.fullmatch(aid):
            raise ValueError("%r is not an asset id (sha256:<64 hex>)" % aid)
        try:
            self.request("HEAD", "/api/v1/assets/" + aid)
            return True
        except ApiError as e:
            if e.status == 404:
                return False
            raise

    def upload(self, source, purpose=None, layer=None):
        """POST /api/v1/assets: upload a PNG or OpenEXR file (a path, or
        its bytes). `purpose` "normals" has the server check it as a normal
        map (with `layer`, an EXR layer). Returns the asset's id, checked
        against the bytes' own hash."""
        if isinstance(source, (bytes, bytearray, memoryview)):
            data, what = bytes(source), "the upload"
        else:
            with open(source, "rb") as f:
                data = f.read()
            what = str(source)
        ctype = media_type(data)
        if ctype is None:
            raise LitblitError("%s is neither a PNG nor an OpenEXR file"
                               % what)
        q = {}
        if purpose:
            q["purpose"] = purpose
        if layer:
            q["layer"] = layer
        path = "/api/v1/assets" + ("?" + urllib.parse.urlencode(q)
                                   if q else "")
        doc = self.call("POST", path, body=data, ctype=ctype)
        aid = doc.get("id")
        if aid != asset_id(data):
            raise LitblitError("upload of %s: the answer's id is %s, not the "
                               "file's %s" % (what, text(aid),
                                              asset_id(data)))
        self.uploads.append(aid)
        return aid

    def ensure_asset(self, path, purpose=None, layer=None):
        """The asset id of the file at `path`, uploading it only when the
        server lacks it. Returns (id, uploaded)."""
        aid = asset_id(path)
        if self.has_asset(aid):
            return aid, False
        return self.upload(path, purpose, layer), True

    def submit(self, job, exemplar=None, normals=None, exemplar_normals=None,
               position=None):
        """Submit a job: `job` is a job document (doc/api.md, "The job
        document"; not changed), whose asset fields are filled from the
        files given: `exemplar` (a path), `normals` (one path: a rotation
        job; a list of paths: a sequence, one map per frame),
        `exemplar_normals` (a path) and `position` (a list of paths, one
        position pass per map: guide.position). Files the server already
        holds are not uploaded again. Returns a Job; its `uploaded` lists
        the asset ids this call uploaded."""
        doc = json.loads(json.dumps(job or {}))
        uploaded = []

        def put(p, purpose=None, layer=None):
            aid, up = self.ensure_asset(p, purpose, layer)
            if up:
                uploaded.append(aid)
            return aid

        if exemplar is not None:
            doc["exemplar"] = put(exemplar)
        if exemplar_normals is not None:
            layer = (doc.get("exemplar_guide") or {}).get("layer") \
                if isinstance(doc.get("exemplar_guide"), dict) else None
            doc["exemplar_normals"] = put(exemplar_normals, "normals", layer)
        if normals is not None:
            if isinstance(normals, (str, os.PathLike)):
                doc["normals"] = put(normals)
            else:
                doc["normals"] = [put(p) for p in normals]
        if position is not None:
            if isinstance(position, (str, os.PathLike)):
                position = [position]
            guide = doc.get("guide")
            if not isinstance(guide, dict):
                guide = doc["guide"] = {}
            guide["position"] = [put(p) for p in position]
        # one key for this submission, the same on each retry: a POST
        # resent after a 503 or a lost answer finds its job (the server's
        # Idempotency-Key) instead of making a second one
        key = '"%s"' % uuid.uuid4()
        st = self.call("POST", "/api/v1/jobs", doc,
                       headers={"Idempotency-Key": key})
        return Job(self, st.get("id"), st, uploaded)

    def job(self, job_id):
        """The Job of an id (nothing is asked of the server)."""
        return Job(self, job_id)

    def jobs(self, status=None, limit=None):
        """GET /api/v1/jobs: the status documents of the jobs, newest
        first (`status` one of queued, running, succeeded, failed,
        canceled; `limit` 1..1000)."""
        q = {}
        if status:
            q["status"] = status
        if limit:
            q["limit"] = str(limit)
        doc = self.call("GET", "/api/v1/jobs" +
                        ("?" + urllib.parse.urlencode(q) if q else ""))
        return doc.get("jobs") or []

    def events(self, job_id, last_event_id=None, max_events=None,
               reconnects=10, stop=None):
        """Yield the Events of a job's stream (GET /api/v1/jobs/{id}/events)
        until its "done" event, from the start or after `last_event_id`.
        When the connection drops, it reconnects with Last-Event-ID, so no
        event is seen twice; after `reconnects` failures in a row without
        an event in between it raises LitblitError, as it does at once when
        a connection cannot be made and `stop()` (a callable) is true. At
        most `max_events` events (None: no cap)."""
        path = "/api/v1/jobs/%s/events" % _job_path(job_id)
        last = last_event_id
        failures = 0
        count = 0
        wait = 0.5
        while True:
            hdr = {"Accept": "text/event-stream"}
            if last is not None:
                hdr["Last-Event-ID"] = str(last)
            try:
                resp = self.open("GET", path, headers=hdr,
                                 timeout=self.stream_timeout)
            except ApiError:
                raise
            except LitblitError:
                failures += 1
                if failures > reconnects or (stop is not None and stop()):
                    raise
                self.sleep(min(5.0, wait * failures))
                continue
            ev, data, size, eid = "message", [], 0, None
            try:
                with resp:
                    while True:
                        raw = resp.readline(self.max_event_line + 1)
                        if not raw:
                            break
                        if len(raw) > self.max_event_line:
                            raise LitblitError(
                                "GET %s: a line of the event stream is over "
                                "%d bytes" % (path, self.max_event_line))
                        line = raw.decode("utf-8").rstrip("\r\n")
                        if line == "":
                            if data:
                                count += 1
                                if max_events is not None \
                                        and count > max_events:
                                    raise LitblitError(
                                        "GET %s: over %d events, more than "
                                        "the job sends" % (path, max_events))
                                if eid is not None:
                                    last = eid
                                failures = 0
                                s = "\n".join(data)
                                try:
                                    d = json.loads(s)
                                except ValueError:
                                    d = s
                                yield Event(eid, ev, d)
                                if ev == "done":
                                    return
                            ev, data, size, eid = "message", [], 0, None
                        elif line.startswith(":"):
                            continue
                        else:
                            k, _, v = line.partition(":")
                            v = v[1:] if v.startswith(" ") else v
                            if k == "event":
                                ev = v
                            elif k == "data":
                                size += len(v) + 1
                                if size > self.max_event_data:
                                    raise LitblitError(
                                        "GET %s: an event's data is over %d "
                                        "bytes" % (path, self.max_event_data))
                                data.append(v)
                            elif k == "id":
                                eid = v[:64]
                            elif k == "retry" and v.isdigit():
                                wait = min(5.0, int(v) / 1000.0)
            except (OSError, http.client.HTTPException, ValueError):
                pass        # the connection dropped: reconnect after `last`
            failures += 1
            if failures > reconnects:
                raise LitblitError("the event stream of job %s keeps "
                                   "breaking" % job_id)
            self.sleep(min(5.0, wait * failures))


def _copy(resp, f, what, end, max_bytes, size):
    """resp's body into f, until the deadline end, at most max_bytes (None:
    no cap); size[0] counts the bytes."""
    while True:
        if time.monotonic() > end:
            raise LitblitError("%s: the answer took too long (%d bytes so "
                               "far)" % (what, size[0]))
        b = resp.read(1 << 20)
        if not b:
            return
        size[0] += len(b)
        if max_bytes is not None and size[0] > max_bytes:
            raise LitblitError("%s: the answer is over %d bytes"
                               % (what, max_bytes))
        f.write(b)


def _job_path(job_id):
    if not isinstance(job_id, str) or not JOB_ID_RE.fullmatch(job_id):
        raise LitblitError("%s is not a job id" % text(job_id))
    return job_id


class Job:
    """A job on the server: `id`, `client`, `doc` (the last status document
    seen, or None), `uploaded` (the asset ids its submit() uploaded)."""

    def __init__(self, client, job_id, doc=None, uploaded=()):
        self.client = client
        self.id = _job_path(job_id)
        self.doc = doc
        self.uploaded = list(uploaded)

    def __repr__(self):
        return "Job(%r)" % self.id

    @property
    def path(self):
        """The job's path on the server, /api/v1/jobs/{id}."""
        return "/api/v1/jobs/" + self.id

    def status(self):
        """GET /api/v1/jobs/{id}: the status document (a dict with
        "status", "progress", "error", "warnings", "spec", "frames")."""
        self.doc = self.client.call("GET", self.path)
        return self.doc

    def cancel(self):
        """POST /api/v1/jobs/{id}/cancel: no new frame starts; the frames
        rendered stay. Returns the status document (cancelling a job that
        has ended is no error)."""
        self.doc = self.client.call("POST", self.path + "/cancel")
        return self.doc

    def delete(self):
        """DELETE /api/v1/jobs/{id}: cancel the job and remove its files."""
        self.client.request("DELETE", self.path)

    def events(self, last_event_id=None, max_events=None):
        """The job's Events until "done" (see Client.events)."""
        return self.client.events(self.id, last_event_id, max_events)

    def wait(self, on_progress=None, on_event=None, timeout=None):
        """Follow the job's event stream until it ends (reconnecting with
        Last-Event-ID when the connection drops). `on_progress(done, total)`
        is called for every progress event, `on_event(event)` for every
        Event. Returns the final status document (its "status" is
        succeeded, failed or canceled); a `timeout` in seconds raises
        LitblitError when the job has not ended by then (checked as events
        arrive; the server sends one at least every 15 s)."""
        end = None if timeout is None else time.monotonic() + timeout
        for ev in self.events():
            if on_event is not None:
                on_event(ev)
            if ev.event == "progress" and isinstance(ev.data, dict) \
                    and on_progress is not None:
                on_progress(ev.data.get("done"), ev.data.get("total"))
            if ev.event == "done":
                break
            if end is not None and time.monotonic() > end:
                raise LitblitError("job %s has not ended after %.0f s"
                                   % (self.id, timeout))
        st = self.status()
        if st.get("status") not in END_STATES:
            raise LitblitError("job %s: its stream ended but its status is "
                               "%s" % (self.id, text(st.get("status"))))
        return st

    def frame(self, index, layer="final", max_bytes=1 << 30):
        """Frame `index` (0-based) of `layer` as PNG bytes."""
        q = "" if layer == "final" else "?" + urllib.parse.urlencode(
            {"layer": layer})
        path = "%s/frames/%d.png%s" % (self.path, int(index), q)
        _, _, data = self.client.request("GET", path, max_bytes=max_bytes)
        if data[:8] != PNG_MAGIC:
            raise LitblitError("GET %s: the answer is not a PNG" % path)
        return data

    def download_frames(self, directory, layer="final"):
        """Save every rendered frame of `layer` into `directory` (made when
        missing) under the names litblit render writes (frame_0000.png,
        clusters_0000.png, ...). Returns the paths, in frame order."""
        os.makedirs(directory, exist_ok=True)
        st = self.status()
        n = int((st.get("progress") or {}).get("total") or 0)
        out = []
        for fr in st.get("frames") or []:
            i = fr.get("index") if isinstance(fr, dict) else None
            if not isinstance(i, int) or isinstance(i, bool) \
                    or not 0 <= i < max(n, 1) or i > 10 ** 7:
                raise LitblitError("job %s: the status lists frame %s"
                                   % (self.id, text(i)))
            data = self.frame(i, layer)
            dest = os.path.join(directory, frame_name(layer, i))
            write_atomic(dest, data)
            out.append(dest)
        return out

    def download_zip(self, path):
        """Save frames.zip (every rendered frame, all layers) to `path`."""
        self.client.download(self.path + "/frames.zip", path)
        return path

    def download_animation(self, path, layer="final", quality=None,
                           background=None, timeout=1800.0):
        """Save the job's frames of `layer` as one animation file at
        `path`, its format from the extension (.webp, .mp4, .webm, .gif).
        The job must have succeeded. While the server makes the file it
        answers 202 with Retry-After: this asks again after that many
        seconds until the file comes (200), at most `timeout` seconds.
        `quality` 0..100, `background` "RRGGBB" (MP4) as in doc/api.md.
        Returns path."""
        fmt = os.path.splitext(str(path))[1].lstrip(".").lower()
        if fmt not in ANIMATION_FORMATS:
            raise ValueError("%s: the extension names no animation format "
                             "(%s)" % (path, ", ".join(ANIMATION_FORMATS)))
        q = {}
        if layer != "final":
            q["layer"] = layer
        if quality is not None:
            q["quality"] = str(int(quality))
        if background is not None:
            q["background"] = background.lstrip("#")
        # the server holds each answer until the file is made (at most
        # 30 s, within the socket's timeout), so this asks seldom
        q["wait"] = str(int(max(0, min(30, self.client.timeout - 5))))
        url = "%s/animation.%s%s" % (self.path, fmt, "?" +
                                     urllib.parse.urlencode(q) if q else "")
        end = time.monotonic() + timeout
        os.makedirs(os.path.dirname(os.path.abspath(str(path))),
                    exist_ok=True)
        what = "GET " + url
        try:
            while True:
                with self.client.open("GET", url) as r:
                    if r.status == 202:
                        wait = retry_after(r.headers.get("Retry-After"), 1.0)
                        r.read(self.client.max_error_bytes)
                        if time.monotonic() + wait > end:
                            raise LitblitError(
                                "%s: the animation was not made within %.0f "
                                "s" % (what, timeout))
                        self.client.sleep(min(max(wait, 0.1), 60.0))
                        continue
                    write_atomic(str(path), lambda f: _copy(
                        r, f, what, end, None, [0]))
                return path
        except (OSError, http.client.HTTPException) as e:
            raise LitblitError("%s: %s" % (what, e)) from None
