# litblit for Blender: render the scene's normals, stylise them with litblit.
#
# One file, two uses (Blender 3.4 and up, Python standard library only):
#
# - an add-on (Edit > Preferences > Add-ons > Install..., pick this file):
#   a "litblit" panel in Properties > Render with the server or the local
#   litblit program, the exemplar, the method's settings and a Render
#   button; progress shows in the status bar, Esc cancels;
#
# - a script, for farms and tests:
#
#     blender -b SCENE.blend --python litblit_blender.py -- \
#         --exemplar STYLE.png --out DIR [--server URL [--token T]] \
#         [--litblit PATH] [--job PARTIAL.json] [--frames A-B] \
#         [--samples N] [--cache DIR] [--view-layer NAME]
#         [--exemplar-normals FILE | --paint-frame F]
#         [--save] [--load-into vse|compositor|none] [--animation FILE]
#         [--engine cycles|eevee|scene]
#
#   (without --out: the scene's output path; the frames become an image
#   sequence datablock, --load-into also a strip or an Image node, --save
#   saves the .blend, --animation also makes FILE.webp|.mp4|.webm|.gif)
#
#   blender -b SCENE.blend --python litblit_blender.py -- --paint-frame F \
#         --out DIR [--samples N] [--view-layer NAME] [--engine E]
#
#   writes frame F's beauty and view-space normals (DIR/paint_FFFF.png,
#   paint_FFFF_normals.png) to paint over; with --exemplar PAINTED.png the
#   painting of frame F, with that normal map, is the exemplar of the shot
#   (--exemplar-normals FILE: any painting's own normal map);
#
#   exit status 0 on success, 1 on a failure (render, server unreachable,
#   job failed), 2 on a usage error, with the reason on stderr.
#
# What a run does: render every frame of the range (Cycles, or Eevee with
# --engine, at --samples or the scene's own count but at least 16,
# denoising off, transparent film) into one multilayer OpenEXR per frame
# with the Normal and (Cycles only) Position passes of one view layer;
# record the camera's matrix_world and projection per frame; write the job
# document (guide.space "world", guide.camera one matrix per frame) and
# hand it to `litblit render` (local) or upload the EXRs and the exemplar to
# litblitd and submit it there (server); copy or download the frames into
# DIR as frame_%04d.png (and <layer>_%04d.png) numbered by *Blender* frame.
# Every render setting it changes is put back afterwards, also on errors
# and on cancel.
#
# A server's answers are not trusted (doc/blender.md, "A server it
# does not trust"): file names come from the known layers and the Blender
# frame only, redirects are refused, the token goes to the configured
# origin only, every answer is read with a cap and a deadline, and frame
# counts and numbers are checked against the job submitted.

bl_info = {
    "name": "litblit",
    "author": "litblit",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),
    "location": "Properties > Render > litblit",
    "description": "Stylise renders with a painted lit sphere (litblit: "
                   "local program or litblitd render service)",
    "doc_url": "https://github.com/litblit/litblit/blob/main/doc/blender.md",
    "category": "Render",
}

import argparse
import array
import copy
import json
import math
import os
import re
import shutil
import struct
import subprocess
import sys
import tempfile
import threading
import time
import traceback
import zlib

try:
    import bpy
except ImportError:         # imported outside Blender (the pure parts)
    bpy = None


# ---------------------------------------------------------------------------
# litblitd's client: the litblit_client package (clients/python) when it is
# installed, else the copy of its client module below

# >>> vendored litblit_client: scripts/vendor_client.py writes this
# (a copy of clients/python/litblit_client/client.py, run by _load_client() when the package is not
# installed; edit that file, then run the script)
_VENDORED_CLIENT = r'''"""A client for litblitd's HTTP API (doc/api.md), Python standard library only.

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
'''
# <<< vendored litblit_client


def _load_client():
    """litblit_client's client module: the installed package's when it is
    there (at API_LEVEL 1 or later), else the vendored copy, run as a
    module of its own."""
    try:
        from litblit_client import client as mod
        if getattr(mod, "API_LEVEL", 0) >= 1:
            return mod
    except ImportError:
        pass
    import types
    mod = types.ModuleType("litblit_client_vendored")
    mod.__file__ = __file__
    exec(compile(_VENDORED_CLIENT, "%s (vendored litblit_client)" % __file__,
                 "exec"), mod.__dict__)
    return mod


lbc = _load_client()

PROG = "litblit_blender"
MODES = ("multilayer", "litsphere", "styleblit")
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
EXR_MAGIC = b"\x76\x2f\x31\x01"


# What the last interactive (modal) run showed and how it ended, for
# scripts and tests that drive the UI: status texts, (kind, message).
UI_LOG = {"status": [], "result": None}


# A failure to report to the user as it is (no traceback): the client's
# error class, so that its errors (ApiError among them) are the add-on's.
LitblitError = lbc.LitblitError


class Canceled(LitblitError):
    pass


# ---------------------------------------------------------------------------
# Render settings: change, and put everything back


class SettingsGuard:
    """Remembers the first value of every (struct, attribute) it changes and
    puts them back in the order they were first saved, so that a setting
    another one depends on (file_format before color_depth) comes first.
    save() records values before anything changes them: switching
    file_format changes color_depth by itself."""

    def __init__(self):
        self._saved = []
        self._keys = set()

    def save(self, obj, *attrs):
        for a in attrs:
            key = (obj.as_pointer(), a)
            if key not in self._keys:
                self._keys.add(key)
                self._saved.append((obj, a, getattr(obj, a)))

    def set(self, obj, attr, value):
        self.save(obj, attr)
        if getattr(obj, attr) != value:
            setattr(obj, attr, value)

    def restore(self):
        """Put every saved value back; a value refused at first (an enum
        item that depends on another setting) is tried again after the
        others. Returns the list of settings that could not be restored."""
        todo = list(self._saved)
        for _ in range(3):
            failed = []
            for obj, a, v in todo:
                try:
                    if getattr(obj, a) != v:
                        setattr(obj, a, v)
                except Exception as e:           # noqa: BLE001
                    failed.append((obj, a, v, e))
            if not failed:
                break
            todo = [f[:3] for f in failed]
        else:
            return ["%s.%s (%s)" % (type(o).__name__, a, e)
                    for o, a, _v, e in failed]
        self._saved = []
        self._keys = set()
        return []


# ---------------------------------------------------------------------------
# Rendering the passes (main thread only: this is the only part using bpy)


def frame_list(scene, frames=None):
    """The Blender frames to render: 'A-B' or 'A' (inclusive), else the
    scene's range; frame_step as Render Animation uses it."""
    step = max(1, scene.frame_step)
    if frames:
        m = re.fullmatch(r"\s*(-?\d+)\s*(?:-\s*(-?\d+)\s*)?", str(frames))
        if not m:
            raise LitblitError("--frames %r: expected A-B or A" % frames)
        a = int(m.group(1))
        b = int(m.group(2)) if m.group(2) is not None else a
    else:
        a, b = scene.frame_start, scene.frame_end
    if b < a:
        raise LitblitError("frame range %d-%d is empty" % (a, b))
    return list(range(a, b + 1, step))


def shot_place(scene, frames):
    """Where the Blender frames `frames` lie in the shot, the scene's frame
    range: (first, length), first the shot frame (0-based) of frames[0];
    None when they are the whole shot. A chunk's job says so (the job's
    "shot" object), so that its light sweep and keyframes are the shot's
    and its frames are byte-identical to the same frames of the whole
    shot. Frames outside the range, or off its frame step, are refused."""
    shot = frame_list(scene)
    if frames == shot:
        return None
    where = {f: i for i, f in enumerate(shot)}
    for f in (frames[0], frames[-1]):
        if f not in where:
            if shot[0] <= f <= shot[-1]:
                why = "not on the scene's frame step %d" % scene.frame_step
            else:
                why = "outside the scene's frame range %d-%d" % (
                    shot[0], shot[-1])
            raise LitblitError(
                "Blender frame %d is %s: --frames renders a chunk of the "
                "shot, whose light sweep and keyframes span the scene's "
                "range (set the range to cover the frames)" % (f, why))
    return where[frames[0]], len(shot)


def camera_at(scene, depsgraph):
    """(matrix_world rows, projection, horizontal fov in degrees or None,
    notes) of the scene's camera at the current frame."""
    cam = scene.camera
    if cam is None:
        raise LitblitError("scene %r has no camera" % scene.name)
    ob = cam.evaluated_get(depsgraph)
    if ob.type != "CAMERA":
        raise LitblitError("the scene camera %r is a %s, not a camera"
                           % (cam.name, ob.type.lower()))
    m = [[float(v) for v in row] for row in ob.matrix_world]
    notes = []
    data = ob.data
    if data.type == "PANO":
        raise LitblitError("camera %r is panoramic: litblit needs an "
                           "orthographic or perspective camera" % cam.name)
    r = scene.render
    pct = r.resolution_percentage / 100.0
    w = max(1, int(r.resolution_x * pct))
    h = max(1, int(r.resolution_y * pct))
    if data.type == "ORTHO":
        return m, "orthographic", None, notes
    # the projection Blender renders with, sensor fit and pixel aspect
    # included: horizontal fov = 2 atan(1 / P[0][0])
    p = ob.calc_matrix_camera(depsgraph, x=w, y=h,
                              scale_x=r.pixel_aspect_x,
                              scale_y=r.pixel_aspect_y)
    fov = math.degrees(2.0 * math.atan(1.0 / p[0][0]))
    if abs(data.shift_x) > 1e-6 or abs(data.shift_y) > 1e-6:
        notes.append("camera %r has a lens shift (%.3g, %.3g): the job's "
                     "perspective has no principal point, litblit assumes "
                     "the image centre" % (cam.name, data.shift_x,
                                           data.shift_y))
    return m, "perspective", fov, notes


def _view_layer(scene, name=None):
    if name:
        vl = scene.view_layers.get(name)
        if vl is None:
            raise LitblitError("scene %r has no view layer %r (it has: %s)"
                               % (scene.name, name, ", ".join(
                                   v.name for v in scene.view_layers)))
        return vl
    ctx = getattr(bpy.context, "view_layer", None)
    if ctx is not None and scene.view_layers.get(ctx.name) == ctx:
        return ctx
    return scene.view_layers[0]


# The engine of the passes (--engine, issue 26): Cycles (today's), Eevee, or
# the scene's own engine when it is one of those two.
ENGINES = ("cycles", "eevee", "scene")
ENGINE_IDS = {"cycles": "CYCLES", "eevee": "BLENDER_EEVEE"}
ENGINE_NAMES = {"CYCLES": "Cycles", "BLENDER_EEVEE": "Eevee"}
# The fewest samples for clean normals at silhouettes (a pixel half on the
# surface averages its normal with fewer sub-pixel positions): a scene's
# own sample count below it gives way to it; --samples N is used as given.
MIN_SAMPLES = 16


def pass_engine(scene, choice=None, samples=None, log=print):
    """The render engine of the passes ("CYCLES" or "BLENDER_EEVEE") and
    their sample count, from --engine (cycles, eevee or scene; None is
    cycles) and --samples (None: the scene's own count for that engine,
    Cycles' samples or Eevee's taa_render_samples, at least MIN_SAMPLES).
    Reads the scene as the user left it (before prepare_render()); logs
    which engine and count are used. Changes nothing."""
    choice = choice or "cycles"
    if choice not in ENGINES:
        raise UsageError("--engine %r: expected one of %s"
                         % (choice, ", ".join(ENGINES)))
    if choice == "scene":
        engine = scene.render.engine
        if engine not in ENGINE_NAMES:
            log("note: the scene's engine %s is neither Cycles nor Eevee: "
                "the passes are rendered with Cycles" % engine)
            engine = "CYCLES"
    else:
        engine = ENGINE_IDS[choice]
    name = ENGINE_NAMES[engine]
    if samples is not None:
        log("passes: %s, %d samples (--samples)" % (name, samples))
        return engine, int(samples)
    if engine == "CYCLES":
        cy = getattr(scene, "cycles", None)
        own = int(getattr(cy, "samples", 0) or 0)
    else:
        own = int(scene.eevee.taa_render_samples)
    if own >= MIN_SAMPLES:
        log("passes: %s, %d samples (the scene's)" % (name, own))
        return engine, own
    log("passes: %s, %d samples (the scene's %d is below %d, the minimum "
        "for clean normals at silhouettes)" % (name, MIN_SAMPLES, own,
                                               MIN_SAMPLES))
    return engine, MIN_SAMPLES


def check_engine_job(engine, partial, surface=None):
    """Eevee (Blender 3.4) has no Position pass: a partial job asking for
    positions of its own (guide.position), or --surface world (Blender's
    Position pass), cannot be rendered with it; rest and uv come through
    an AOV, which Eevee writes."""
    guide = partial.get("guide") if isinstance(partial, dict) else None
    if engine != "BLENDER_EEVEE":
        return
    if isinstance(guide, dict) and "position" in guide:
        raise UsageError("--engine eevee: Eevee has no Position pass, which "
                         "the job's guide.position asks for: use --engine "
                         "cycles, or a job without guide.position")
    if surface == "world":
        raise UsageError("--engine eevee: Eevee has no Position pass, which "
                         "--surface world reads: use --surface rest (the "
                         "default) or uv, or --engine cycles")


def eevee_surface(scene, opts, log=print):
    """--surface as the passes' engine allows it: with Eevee, whose AOVs'
    alpha at the silhouette differs from its Combined alpha (by 8 % of
    the covered pixels on a sphere, which litblit's check of a position
    pass refuses) and which has no Position pass, no surface positions:
    the default (rest) becomes screen clusters with a note, and one asked
    for is a usage error."""
    asked = opts.get("surface")
    choice = opts.get("engine") or "cycles"
    eevee = choice == "eevee" or (choice == "scene" and
                                  scene.render.engine == "BLENDER_EEVEE")
    if not eevee or asked == "screen":
        return asked or "rest"
    if asked is not None:
        raise UsageError("--surface %s with --engine %s: the passes of Eevee "
                         "carry no surface positions litblit takes (no "
                         "Position pass; its AOVs' edge is not its alpha's): "
                         "use --engine cycles, or --surface screen"
                         % (asked, choice))
    log("note: Eevee's passes carry no surface positions: screen clusters "
        "(--engine cycles for rest coordinates)")
    return "screen"


def _prepare_eevee(scene, samples, guard):
    """The Eevee side of prepare_render(): its sample count and its own
    motion blur off; every change through guard."""
    ee = getattr(scene, "eevee", None)
    if scene.render.engine != "BLENDER_EEVEE" or ee is None:
        raise LitblitError("the Eevee render engine is not available in "
                           "this Blender")
    guard.set(ee, "taa_render_samples", int(samples))
    if hasattr(ee, "use_motion_blur"):
        guard.set(ee, "use_motion_blur", False)  # one normal per surface


def prepare_render(scene, view_layer, samples, guard, engine="CYCLES"):
    """Switch the scene to what the passes need, rendered with engine
    ("CYCLES" or "BLENDER_EEVEE", see pass_engine()); every change
    through guard. Returns nothing; guard.restore() undoes it."""
    r = scene.render
    im = r.image_settings
    # before anything changes them (file_format resets color_depth)
    guard.save(im, "file_format", "color_mode", "color_depth", "exr_codec")
    guard.save(r, "engine", "filepath", "use_file_extension",
               "film_transparent", "use_compositing", "use_sequencer",
               "use_motion_blur", "use_border", "use_multiview",
               "use_stamp", "use_overwrite", "use_placeholder")
    guard.save(scene, "frame_current")
    try:
        guard.set(r, "engine", engine)
    except TypeError:
        pass
    if engine == "BLENDER_EEVEE":
        _prepare_eevee(scene, samples, guard)
    else:
        cy = getattr(scene, "cycles", None)
        if r.engine != "CYCLES" or cy is None:
            raise LitblitError("the Cycles render engine is not available "
                               "(enable the Cycles add-on)")
        guard.set(cy, "samples", int(samples))
        guard.set(cy, "use_denoising", False)   # Debian's build has no OIDN
        if hasattr(cy, "use_preview_denoising"):
            guard.set(cy, "use_preview_denoising", False)
    guard.set(r, "film_transparent", True)     # coverage in Combined.A
    guard.set(r, "use_compositing", False)     # passes as rendered
    guard.set(r, "use_sequencer", False)
    guard.set(r, "use_motion_blur", False)     # one normal per surface
    guard.set(r, "use_border", False)          # the whole image
    guard.set(r, "use_multiview", False)       # one view, no stereo names
    guard.set(r, "use_stamp", False)
    guard.set(r, "use_file_extension", False)  # the exact file names below
    guard.set(r, "use_overwrite", True)
    guard.set(r, "use_placeholder", False)
    guard.set(im, "file_format", "OPEN_EXR_MULTILAYER")
    guard.set(im, "color_mode", "RGBA")
    guard.set(im, "color_depth", "32")         # float: half is 1e-3 coarse
    guard.set(im, "exr_codec", "ZIP")
    for vl in scene.view_layers:               # only this layer in the file
        guard.set(vl, "use", vl == view_layer)
    guard.set(view_layer, "use_pass_combined", True)
    guard.set(view_layer, "use_pass_normal", True)
    if engine != "BLENDER_EEVEE":              # Eevee 3.4 has no Position
        guard.set(view_layer, "use_pass_position", True)


# ---------------------------------------------------------------------------
# Surface coordinates (--surface): rest (undeformed) or UV coordinates as
# the job's position passes, through an AOV that every material writes

SURFACES = ("rest", "uv", "world", "screen")
SURFACE_AOV = "Position"    # the EXR layer litblit reads as guide.position
SURFACE_SPREAD = 8.0        # per-object offset: Object Info Random, scaled
SURFACE_TAG = "litblit_surface"   # the label of every node the add-on adds


def surface_objects(scene, view_layer):
    """The objects the view layer renders that have geometry: (meshes
    whose materials can carry the AOV, the others by name). A mesh with
    no material, a material without nodes, or (for uv) a mesh without
    a UV map is one of the others (patching it would change its look),
    named with the reason."""
    meshes, others = [], []
    skip = ("EMPTY", "LIGHT", "LIGHT_PROBE", "CAMERA", "SPEAKER", "ARMATURE",
            "LATTICE")
    for ob in scene.objects:
        if ob.type in skip or ob.hide_render:
            continue
        try:
            if not ob.visible_get(view_layer=view_layer):
                continue
        except (TypeError, RuntimeError):
            continue
        if ob.type != "MESH":
            others.append("%s (a %s, not a mesh)" % (ob.name, ob.type.lower()))
            continue
        mats = [sl.material for sl in ob.material_slots]
        if not mats or any(m is None for m in mats):
            others.append("%s (a material slot without a material)" % ob.name)
        elif any(not m.use_nodes or m.node_tree is None for m in mats):
            others.append("%s (a material without nodes)" % ob.name)
        else:
            meshes.append(ob)
    return meshes, others


def surface_mode(scene, view_layer, surface, log, chunk=False):
    """The surface the job gets: `surface` (SURFACES), or "screen" with a
    warning when positions cannot be used: in a chunk of the shot
    (`chunk`: litblit measures positions in the box of the shot's frame
    0, which a chunk's job does not have, and every chunk must cluster
    alike; a farm's --passes-only chunks are not: they render the passes
    of the shot's job, which litblit renders with --range),
    or when rest or uv coordinates cannot cover what is rendered (an
    object without a mesh, curves, text, volumes, ..., would have none,
    so the passes would not match the normals' coverage)."""
    if surface not in SURFACES:
        raise LitblitError("--surface %s: expected one of %s"
                           % (_show(surface), ", ".join(SURFACES)))
    if surface == "screen":
        return surface
    msg = None
    if chunk:
        msg = ("--surface %s: the frames are a chunk of the shot, and "
               "litblit measures surface positions in the box of the "
               "shot's frame 0, which a chunk does not have; screen "
               "clusters instead (render the scene's whole frame range for "
               "surface clusters)" % surface)
        log("warning: " + msg)
        print("%s: warning: %s" % (PROG, msg), file=sys.stderr, flush=True)
        return "screen"
    if surface == "world":
        return surface
    meshes, others = surface_objects(scene, view_layer)
    if surface == "uv":
        for ob in meshes:
            if not ob.data.uv_layers:
                others.append("%s (no UV map)" % ob.name)
        meshes = [ob for ob in meshes if ob.data.uv_layers]
    if others:
        msg = ("--surface %s: %s; screen clusters instead (no surface "
               "coordinates)" % (surface, "; ".join(others)))
    elif not meshes:
        msg = ("--surface %s: nothing to render has a mesh; screen clusters "
               "instead" % surface)
    if msg is None:
        return surface
    log("warning: " + msg)
    print("%s: warning: %s" % (PROG, msg), file=sys.stderr, flush=True)
    return "screen"


class SurfacePatch:
    """The AOV SURFACE_AOV in `view_layer` and, in every material of the
    meshes, an AOV Output fed with Generated (rest) or UV coordinates plus
    a per-object offset: (r, fract(37 r), fract(101 r)) * SURFACE_SPREAD,
    r the object's Object Info Random, so that two objects' boxes do not
    overlap. An AOV Output adds nothing to the shading. undo() removes
    every node (their links go with them) and the AOV; the Position pass
    (off while the AOV has its name) goes back through the guard."""

    def __init__(self, scene, view_layer, surface, guard):
        self.scene = scene
        self.view_layer = view_layer
        self.added = []             # (node tree, node)
        self.aov = None
        if any(a.name == SURFACE_AOV for a in view_layer.aovs):
            raise LitblitError("view layer %r already has an AOV named %r, "
                               "which --surface %s needs (rename it, or use "
                               "--surface world or screen)"
                               % (view_layer.name, SURFACE_AOV, surface))
        guard.save(view_layer, "active_aov_index")
        guard.set(view_layer, "use_pass_position", False)
        try:
            self.aov = view_layer.aovs.add()
            self.aov.name = SURFACE_AOV
            self.aov.type = "COLOR"
            done = set()
            meshes, _ = surface_objects(scene, view_layer)
            for ob in meshes:
                for sl in ob.material_slots:
                    m = sl.material
                    if m.as_pointer() not in done:
                        done.add(m.as_pointer())
                        self._patch(m.node_tree, surface)
        except BaseException:
            self.undo()
            raise

    def _new(self, nt, kind):
        n = nt.nodes.new(kind)
        self.added.append((nt, n))
        n.label = SURFACE_TAG
        return n

    def _patch(self, nt, surface):
        tc = self._new(nt, "ShaderNodeTexCoord")
        info = self._new(nt, "ShaderNodeObjectInfo")
        comp = self._new(nt, "ShaderNodeCombineXYZ")
        for i, mul in enumerate((1.0, 37.0, 101.0)):
            m = self._new(nt, "ShaderNodeMath")
            m.operation = "MULTIPLY"
            m.inputs[1].default_value = mul
            nt.links.new(info.outputs["Random"], m.inputs[0])
            f = self._new(nt, "ShaderNodeMath")
            f.operation = "FRACT"
            nt.links.new(m.outputs[0], f.inputs[0])
            sc = self._new(nt, "ShaderNodeMath")
            sc.operation = "MULTIPLY"
            sc.inputs[1].default_value = SURFACE_SPREAD
            nt.links.new(f.outputs[0], sc.inputs[0])
            nt.links.new(sc.outputs[0], comp.inputs[i])
        add = self._new(nt, "ShaderNodeVectorMath")
        add.operation = "ADD"
        nt.links.new(tc.outputs["Generated" if surface == "rest" else "UV"],
                     add.inputs[0])
        nt.links.new(comp.outputs[0], add.inputs[1])
        out = self._new(nt, "ShaderNodeOutputAOV")
        out.name = SURFACE_AOV      # Blender 3.4: the AOV's name
        if hasattr(out, "aov_name"):
            out.aov_name = SURFACE_AOV
        nt.links.new(add.outputs[0], out.inputs["Color"])

    def undo(self):
        """Remove what __init__ added; a list of what could not be."""
        bad = []
        for nt, n in reversed(self.added):
            try:
                nt.nodes.remove(n)
            except Exception as e:               # noqa: BLE001
                bad.append("a node of %s (%s)" % (nt.name, e))
        self.added = []
        if self.aov is not None:
            vl = self.view_layer
            try:
                vl.active_aov_index = list(vl.aovs).index(self.aov)
                with bpy.context.temp_override(scene=self.scene,
                                               view_layer=vl):
                    bpy.ops.scene.view_layer_remove_aov()
            except Exception as e:               # noqa: BLE001
                bad.append("the AOV %s (%s)" % (SURFACE_AOV, e))
            self.aov = None
        return bad


class _StdoutToStderr:
    """Blender's own "Saved: 'x.exr'" lines to stderr while it renders the
    passes, so that stdout's Saved: lines (the marker farm tooling reads)
    name the stylised frames only. C stdio is flushed around the switch."""

    def __init__(self, on):
        self.on = on
        self.fd = None

    def _flush(self):
        sys.stdout.flush()
        try:
            import ctypes
            ctypes.CDLL(None).fflush(None)
        except Exception:                        # noqa: BLE001
            pass

    def __enter__(self):
        if self.on:
            try:
                self._flush()
                self.fd = os.dup(1)
                os.dup2(2, 1)
            except OSError:
                self.fd = None
        return self

    def __exit__(self, *exc):
        if self.fd is not None:
            self._flush()
            os.dup2(self.fd, 1)
            os.close(self.fd)
            self.fd = None
        return False


def render_frame(scene, frame, path, quiet=False):
    """Render Blender frame `frame` into the multilayer EXR `path`; returns
    (matrix, projection, fov, notes) of the camera it was rendered with."""
    scene.frame_set(frame)
    depsgraph = bpy.context.evaluated_depsgraph_get()
    info = camera_at(scene, depsgraph)
    scene.render.filepath = path
    try:
        with _StdoutToStderr(quiet):
            res = bpy.ops.render.render(write_still=True, scene=scene.name)
    except RuntimeError as e:
        raise LitblitError("rendering Blender frame %d failed: %s"
                           % (frame, str(e).strip()))
    if "FINISHED" not in res or not os.path.isfile(path):
        raise LitblitError("rendering frame %d did not write %s" % (frame, path))
    return info


# ---------------------------------------------------------------------------
# A frame for painting over: its beauty and its view-space normals as PNGs


def paint_paths(out_dir, frame):
    """(beauty, normals) of Blender frame `frame` in out_dir, numbered as
    the add-on's other files are."""
    return (os.path.join(out_dir, "paint_%04d.png" % frame),
            os.path.join(out_dir, "paint_%04d_normals.png" % frame))


# How the add-on writes paint_F_normals.png, as an exemplar_guide says it
# (the job's exemplar_guide keys, doc/inputs.md): litblit's view space
# (+x right, +y up, +z toward the viewer), n*0.5+0.5, alpha the coverage,
# the colour not multiplied by it.
PAINT_GUIDE = {"space": "view", "y": "up", "z": "toward",
               "encoding": "packed", "alpha": "straight"}


def read_exr_none(path, wanted):
    """(width, height, {channel: floats, top row first}) of the channels
    `wanted` of a scanline, single-part, uncompressed OpenEXR with HALF or
    FLOAT channels: what Blender writes with the exr_codec NONE the export
    sets. FLOAT channels come as array('f') (4 bytes a sample)."""
    with open(path, "rb") as f:
        data = f.read()
    if data[:4] != EXR_MAGIC:
        raise LitblitError("%s: not an OpenEXR file" % path)
    if struct.unpack_from("<I", data, 4)[0] & 0x1200:
        raise LitblitError("%s: a tiled or multi-part EXR" % path)
    i, attrs = 8, {}
    while data[i] != 0:
        j = data.index(b"\0", i)
        name = data[i:j].decode("latin-1")
        k = data.index(b"\0", j + 1)
        size = struct.unpack_from("<i", data, k + 1)[0]
        attrs[name] = data[k + 5:k + 5 + size]
        i = k + 5 + size
    i += 1
    if attrs.get("compression", b"\xff")[:1] != b"\0":
        raise LitblitError("%s: compressed, the export writes it "
                           "uncompressed" % path)
    chans, raw, c = [], attrs["channels"], 0
    while raw[c] != 0:
        j = raw.index(b"\0", c)
        ptype = struct.unpack_from("<i", raw, j + 1)[0]
        if ptype not in (1, 2):
            raise LitblitError("%s: channel %s is not half or float"
                               % (path, raw[c:j].decode("latin-1")))
        chans.append((raw[c:j].decode("latin-1"), ptype))
        c = j + 17
    x0, y0, x1, y1 = struct.unpack("<iiii", attrs["dataWindow"])
    w, h = x1 - x0 + 1, y1 - y0 + 1
    offsets = struct.unpack_from("<%dQ" % h, data, i)
    missing = [c for c in wanted if c not in dict(chans)]
    if missing:
        raise LitblitError("%s has no channel %s (it has %s)" % (
            path, ", ".join(missing), ", ".join(c for c, _t in chans)))
    px = {name: (array.array("f", bytes(4 * w * h)) if ptype == 2
                 else [0.0] * (w * h))
          for name, ptype in chans if name in wanted}
    for off in offsets:
        y = struct.unpack_from("<i", data, off)[0] - y0
        if not 0 <= y < h:
            raise LitblitError("%s: a scanline at y=%d" % (path, y + y0))
        p = off + 8
        for name, ptype in chans:
            n = 2 * w if ptype == 1 else 4 * w
            if name in px:
                if ptype == 1:
                    v = struct.unpack_from("<%de" % w, data, p)
                else:
                    v = array.array("f", data[p:p + n])
                    if sys.byteorder == "big":
                        v.byteswap()
                px[name][y * w:(y + 1) * w] = v
            p += n
    return w, h, px


def write_png(path, width, height, rows, depth=16):
    """An RGBA PNG of width x height; rows: one bytes object a row (big
    endian samples, 4 a pixel), top row first."""
    def chunk(kind, body):
        return (struct.pack(">I", len(body)) + kind + body
                + struct.pack(">I", zlib.crc32(kind + body) & 0xFFFFFFFF))
    ihdr = struct.pack(">IIBBBBB", width, height, depth, 6, 0, 0, 0)
    idat = zlib.compress(b"".join(b"\0" + r for r in rows), 6)
    _write_atomic(path, PNG_MAGIC + chunk(b"IHDR", ihdr) + chunk(b"IDAT", idat)
                  + chunk(b"IEND", b""))


def png_size(path):
    """(width, height) of a PNG, or None when path is not one."""
    try:
        with open(path, "rb") as f:
            head = f.read(24)
    except OSError:
        return None
    if head[:8] != PNG_MAGIC or head[12:16] != b"IHDR":
        return None
    return struct.unpack(">II", head[16:24])


def paint_channels(layer):
    """The EXR channels view_normals() reads."""
    return [layer + ".Combined.A"] + ["%s.Normal.%s" % (layer, c)
                                      for c in "XYZ"]


def view_normals(w, h, px, layer, m, fov):
    """The rows of paint_F_normals.png (16-bit RGBA) from a frame's EXR:
    the Normal pass (world space, averaged over the samples) turned into
    litblit's view space with the camera's rotation (n_view = R^T n), in
    each pixel's view basis for a perspective camera (fov, degrees: the
    basis litblit gives a frame of guide.projection perspective, so that
    the painting's normals are the ones the shot's frames have), unit
    length, packed n*0.5+0.5; alpha is the coverage (Combined.A), 0 with
    colour 0 where no surface is."""
    cols = []
    for j in range(3):
        c = [m[0][j], m[1][j], m[2][j]]
        ln = math.sqrt(sum(v * v for v in c)) or 1.0
        cols.append([v / ln for v in c])
    a = px[layer + ".Combined.A"]
    nx, ny, nz = (px["%s.Normal.%s" % (layer, c)] for c in "XYZ")
    t = math.tan(math.radians(fov) / 2.0) if fov else None
    rows = []
    for y in range(h):
        row = []
        for x in range(w):
            k = y * w + x
            al = min(1.0, max(0.0, a[k]))
            wn = (nx[k], ny[k], nz[k])
            n = [sum(cols[j][i] * wn[i] for i in range(3)) for j in range(3)]
            ln = math.sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2])
            if al <= 0.0 or ln < 1e-6:
                row += (0, 0, 0, 0)
                continue
            n = [v / ln for v in n]
            if t is not None:
                sx = ((x + 0.5) / w * 2.0 - 1.0) * t
                sy = (1.0 - (y + 0.5) / h * 2.0) * t * h / w
                vl = math.sqrt(sx * sx + sy * sy + 1.0)
                v = (-sx / vl, -sy / vl, 1.0 / vl)
                xl = math.sqrt(v[2] * v[2] + v[0] * v[0])
                bx = (v[2] / xl, 0.0, -v[0] / xl)
                by = (v[1] * bx[2] - v[2] * bx[1], v[2] * bx[0] - v[0] * bx[2],
                      v[0] * bx[1] - v[1] * bx[0])
                n = [sum(b[i] * n[i] for i in range(3)) for b in (bx, by, v)]
            row += [int(round((c * 0.5 + 0.5) * 65535.0)) for c in n]
            row.append(int(round(al * 65535.0)))
        rows.append(struct.pack(">%dH" % (4 * w), *row))
    return rows


def export_paint_frame(scene, frame, out_dir, samples=16, view_layer=None,
                       beauty=True, log=print, engine="CYCLES"):
    """Render Blender frame `frame` once (engine, see pass_engine(); the
    add-on's settings) and
    write paint_FFFF.png (the beauty, Combined through the scene's colour
    management, RGBA 8-bit; unless beauty is False) and
    paint_FFFF_normals.png (view space, 16-bit RGBA, see view_normals())
    into out_dir. Every setting it changes is put back. Returns the paths
    written."""
    beauty_path, normals_path = paint_paths(out_dir, frame)
    guard = SettingsGuard()
    frame_was = scene.frame_current
    tmp = tempfile.mkdtemp(prefix="litblit-paint-")
    written = []
    try:
        try:
            os.makedirs(out_dir, exist_ok=True)
        except OSError as e:
            raise LitblitError("cannot create %s: %s" % (out_dir, e.strerror))
        vl = _view_layer(scene, view_layer)
        prepare_render(scene, vl, samples, guard, engine=engine)
        im = scene.render.image_settings
        guard.set(im, "exr_codec", "NONE")      # read back below, as it is
        guard.set(vl, "use_pass_position", False)   # not needed here
        exr = os.path.join(tmp, "paint_%04d.exr" % frame)
        m, proj, fov, notes = render_frame(scene, frame, exr, quiet=True)
        for n in notes:
            log("warning: " + n)
        if beauty:
            guard.set(im, "file_format", "PNG")
            guard.set(im, "color_mode", "RGBA")
            guard.set(im, "color_depth", "8")
            res = bpy.data.images.get("Render Result")
            if res is None:
                raise LitblitError("Blender kept no Render Result of frame %d"
                                   % frame)
            try:
                with _StdoutToStderr(True):
                    res.save_render(beauty_path, scene=scene)
            except RuntimeError as e:
                raise LitblitError("saving %s failed: %s"
                                   % (beauty_path, str(e).strip()))
            if png_size(beauty_path) is None:
                raise LitblitError("Blender did not write %s" % beauty_path)
            written.append(beauty_path)
        w, h, px = read_exr_none(exr, paint_channels(vl.name))
        rows = view_normals(w, h, px, vl.name, m,
                            fov if proj == "perspective" else None)
        write_png(normals_path, w, h, rows)
        written.append(normals_path)
        for p in written:
            log("wrote %s (%dx%d)" % (p, w, h))
        return written
    finally:
        bad = guard.restore()
        try:
            scene.frame_set(frame_was)
        except Exception as e:                   # noqa: BLE001
            bad.append("frame_current (%s)" % e)
        if bad:
            log("warning: could not restore " + ", ".join(bad))
        shutil.rmtree(tmp, ignore_errors=True)


# ---------------------------------------------------------------------------
# The job document (pure Python)


def deep_merge(base, over):
    """base updated by over, recursively for objects."""
    out = copy.deepcopy(base)
    for k, v in over.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = deep_merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def build_job(partial, frames, cams, projection, fov, layer, fps,
              exemplar, normals, shot=None, exemplar_normals=None):
    """The job document: the partial one (mode, params, lighting, edits,
    layers, output, ...) plus what the add-on knows. frames: the Blender
    frames; cams: one matrix per frame; exemplar, normals: paths or asset
    ids; shot: (first, length) of a chunk of the shot (shot_place), or
    None for the whole shot. One Blender frame with a partial "frames" > 1
    is a rotation job on that one map (the light sweeps over a still), not
    a chunk. exemplar_normals: the painting's own normal map (a path or an
    asset id), or None for a painted lit sphere; its exemplar_guide is how
    the add-on writes paint_F_normals.png (PAINT_GUIDE), the partial
    job's exemplar_guide keys over it (a map made elsewhere)."""
    job = copy.deepcopy(partial or {})
    for k in ("exemplar", "normals", "shot", "exemplar_normals"):
        job.pop(k, None)
    job["exemplar"] = exemplar
    if exemplar_normals is not None:
        job["exemplar_normals"] = exemplar_normals
        eg = job.get("exemplar_guide")
        job["exemplar_guide"] = deep_merge(
            PAINT_GUIDE, eg if isinstance(eg, dict) else {})
    guide = job.get("guide") if isinstance(job.get("guide"), dict) else {}
    guide = dict(guide)
    guide["space"] = "world"
    guide.setdefault("layer", layer)
    guide["projection"] = projection
    if projection == "perspective":
        guide["fov"] = fov
    else:
        guide.pop("fov", None)
    if len(frames) == 1:
        job["normals"] = normals[0]
        guide["camera"] = cams[0]
        job.setdefault("frames", 1)
    else:
        job["normals"] = list(normals)
        guide["camera"] = list(cams)
        job["frames"] = len(frames)
    job["guide"] = guide
    if shot is not None and not (len(frames) == 1 and job["frames"] > 1):
        job["shot"] = {"first": shot[0], "frames": shot[1]}
    job.setdefault("fps", min(240.0, max(0.1, round(fps, 6))))
    return job


def job_surface(job, surface):
    """The job's position passes for --surface (SURFACES): the frames' own
    EXRs (their Position layer: the Position pass for world, the AOV of
    SurfacePatch for rest and uv) with guide.position_space; screen leaves
    the job as it was (no positions, screen clusters)."""
    if surface == "screen":
        return job
    guide = job["guide"]
    guide["position"] = copy.deepcopy(job["normals"])
    if surface == "world":
        guide.pop("position_space", None)
    else:
        guide["position_space"] = surface
    return job


SAMPLINGS = ("linear", "closest")    # Blender's Image Texture words


def job_sampling(job, sampling, surface):
    """params.sampling for --sampling (SAMPLINGS: linear is litblit's
    bilinear, closest its nearest): as asked; by default linear when the
    patches follow the mesh (surface rest or uv: strokes that ride on a
    moving surface shimmer by a pixel under nearest lookups, 0.54x against
    0.44x litsphere's flicker by true motion on the coherence benchmark's
    deforming figure), else what the partial job says (litblit's nearest
    when nothing)."""
    params = job.setdefault("params", {})
    if sampling is None:
        if surface not in ("rest", "uv") or "sampling" in params:
            return job
        sampling = "linear"
    if sampling not in SAMPLINGS:
        raise LitblitError("--sampling %s: expected one of %s"
                           % (_show(sampling), ", ".join(SAMPLINGS)))
    params["sampling"] = "bilinear" if sampling == "linear" else "nearest"
    return job


def server_surface(doc, job):
    """A server's job: the position passes that job_surface made the maps
    themselves become the maps' asset ids too."""
    guide = doc.get("guide")
    if isinstance(guide, dict) and guide.get("position") == job["normals"]:
        guide["position"] = copy.deepcopy(doc["normals"])


def dump_json(doc):
    """JSON with one line per matrix row (innermost lists of numbers)."""
    text = json.dumps(doc, indent=1)
    return re.sub(r"\[\s*([-+0-9.eE]+(?:,\s*[-+0-9.eE]+)*)\s*\]",
                  lambda m: "[" + ", ".join(
                      x.strip() for x in m.group(1).split(",")) + "]",
                  text) + "\n"


# The layers litblit writes (src/core/spec.c), the only names that become
# file names; "final" is frame_FFFF.png, the others LAYER_FFFF.png.
LAYERS = ("final", "base", "detail", "clusters", "labels", "guidance")


def job_layers(job):
    """The job's layers, each one of LAYERS (else a LitblitError)."""
    layers = job.get("layers") or ["final"]
    if isinstance(layers, str):
        layers = [s for s in layers.split(",") if s]
    if not isinstance(layers, list):
        raise LitblitError("layers: expected a list of layer names (%s)"
                           % ", ".join(LAYERS))
    out = []
    for name in layers:
        if name not in LAYERS:
            raise LitblitError("layers: %s is not a layer litblit writes "
                               "(expected %s)" % (_show(name), ", ".join(LAYERS)))
        if name not in out:
            out.append(name)
    return out


def out_name(layer, frame):
    """The output file of a layer (one of LAYERS) at a Blender frame: a
    name the add-on makes, never one from a server."""
    if layer not in LAYERS:
        raise LitblitError("no such layer %s" % _show(layer))
    return ("frame_%04d.png" if layer == "final" else layer + "_%04d.png") % frame


def _show(value, cap=200):
    """A value from elsewhere (a server's answer, a file), fit to print in
    a message: repr() escapes control characters, and it is cut short."""
    text = repr(value)
    return text if len(text) <= cap else text[:cap] + "..."


def blender_frame(frames, i):
    """The Blender frame number of job frame i."""
    return frames[i] if i < len(frames) else frames[0] + i


def _sniff(path):
    with open(path, "rb") as f:
        head = f.read(8)
    if head == PNG_MAGIC:
        return "image/png"
    if head[:4] == EXR_MAGIC:
        return "image/x-exr"
    return None


def _write_atomic(path, data):
    """data into path through a new temporary file beside it (created
    O_EXCL, so never an existing file or symlink); os.replace() then
    replaces what was at path, a symlink included, and never follows it."""
    fd, tmp = tempfile.mkstemp(prefix=".%s." % os.path.basename(path),
                               suffix=".part", dir=os.path.dirname(path))
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def _umask():
    mask = os.umask(0o22)
    os.umask(mask)
    return mask


# ---------------------------------------------------------------------------
# Local: run the litblit program


def find_litblit(path=None):
    cand = path or os.environ.get("LITBLIT") or "litblit"
    if os.sep in cand:
        if os.path.isfile(cand) and os.access(cand, os.X_OK):
            return os.path.abspath(cand)
        raise LitblitError("litblit program %s is not there or not "
                           "executable" % cand)
    found = shutil.which(cand)
    if found is None:
        raise LitblitError("no litblit program on PATH: install it or give "
                           "its path (--litblit PATH, or the panel's "
                           "litblit program)")
    return found


def run_local(litblit, job_path, work_out, total, progress, cancel, log):
    """litblit render JOB -o WORK_OUT; progress(done, total) per frame.
    Returns the warnings litblit printed."""
    cmd = [litblit, "render", job_path, "-o", work_out, "--progress", "plain",
           "--overwrite"]
    log("running " + " ".join(cmd))
    try:
        p = subprocess.Popen(cmd, stdin=subprocess.DEVNULL,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             universal_newlines=True)
    except OSError as e:
        raise LitblitError("cannot run %s: %s" % (litblit, e))
    cancel.proc = p
    err_lines = []
    t = threading.Thread(target=lambda: err_lines.extend(p.stderr), daemon=True)
    t.start()
    done = 0
    for line in p.stdout:
        if line.startswith("Saved: "):
            done += 1
            progress(min(done, total), total)
    rc = p.wait()
    t.join()
    cancel.proc = None
    if cancel.is_set():
        raise Canceled("canceled")
    warnings = [re.sub(r"^litblit:\s*warning:\s*", "", ln.strip())
                for ln in err_lines if "warning" in ln.lower()]
    if rc != 0:
        msg = "".join(err_lines).strip() or "(no message)"
        raise LitblitError("litblit render exited with status %d: %s"
                           % (rc, msg))
    return warnings


# ---------------------------------------------------------------------------
# Server: litblitd's HTTP API (doc/api.md)


# What the add-on reads from a server at most: a server is not trusted to
# be litblitd (a wrong URL, a proxy, a hostile host), so every answer is
# read with a cap and a deadline, redirects are refused, and nothing in an
# answer becomes a file name. The client (lbc.Client) bounds JSON answers
# (16 MiB), error bodies (64 KiB), event-stream lines (64 KiB) and an
# event's data (1 MiB); these are the add-on's own.
MAX_JSON = lbc.Client.max_json_bytes    # a JSON answer
FRAME_DEADLINE = 600.0          # seconds for a whole frame
JOB_ID_RE = lbc.JOB_ID_RE
ASSET_ID_RE = lbc.ASSET_ID_RE
Client = lbc.Client


def max_png_bytes(width, height):
    """The most bytes a litblit PNG of width x height can take: 16-bit
    RGBA (8 bytes a pixel and a filter byte a row), twice over for
    zlib's stored blocks and the chunks, plus 1 MiB."""
    return 2 * height * (1 + 8 * width) + (1 << 20)


def check_png(data, width, height, what):
    """data is a whole PNG of width x height (signature, IHDR, IEND)."""
    if data[:8] != PNG_MAGIC or data[12:16] != b"IHDR" or len(data) < 45:
        raise LitblitError("%s: the answer is not a PNG (%d bytes, starting "
                           "%s)" % (what, len(data), _show(data[:16])))
    w = int.from_bytes(data[16:20], "big")
    h = int.from_bytes(data[20:24], "big")
    if (w, h) != (width, height):
        raise LitblitError("%s: the PNG is %dx%d, the job's frames are %dx%d"
                           % (what, w, h, width, height))
    if data[-8:-4] != b"IEND":
        raise LitblitError("%s: the PNG is cut short (no IEND chunk at its "
                           "end, %d bytes)" % (what, len(data)))


def get_png(client, path, what, width, height):
    """A frame: a PNG of width x height, at most max_png_bytes()."""
    _, _, data = client.request("GET", path, max_bytes=max_png_bytes(
        width, height), deadline=FRAME_DEADLINE, what=what)
    check_png(data, width, height, what)
    return data


def server_events(client, job_id, cancel, max_events):
    """Yield (event, data) of the job's SSE stream until "done",
    reconnecting with Last-Event-ID when the stream breaks (no more once
    cancel is set and a connection fails); at most max_events events."""
    for ev in client.events(job_id, max_events=max_events,
                            stop=cancel.is_set):
        yield ev.event, ev.data


_text = lbc.text


def _whole(value):
    return isinstance(value, int) and not isinstance(value, bool)


def run_server(client, job, exemplar, exrs, frames, out_dir, progress, cancel,
               log, cache=None, size=None, exemplar_normals=None):
    """Upload, submit, follow, download. Returns (warnings, files). size:
    (width, height) of the frames (the EXRs'). The answers are checked
    against the job submitted: its layers (the only file names), its
    frame count (the only frame numbers, the only loop bound)."""
    layers = job_layers(job)
    n = int(job.get("frames") or len(frames))
    width, height = size
    ex_id = client.upload(exemplar)
    log("exemplar %s -> %s" % (exemplar, ex_id))
    exn_id = None
    if exemplar_normals is not None:
        exn_id = client.upload(exemplar_normals, purpose="normals")
        log("exemplar normals %s -> %s" % (exemplar_normals, exn_id))
    ids = []
    for i, p in enumerate(exrs):
        if cancel.is_set():
            raise Canceled("canceled")
        ids.append(client.upload(p))
        progress(0, n, "uploading %d/%d" % (i + 1, len(exrs)))
    doc = copy.deepcopy(job)
    doc["exemplar"] = ex_id
    if exn_id is not None:
        doc["exemplar_normals"] = exn_id
    doc["normals"] = ids[0] if isinstance(job["normals"], str) else ids
    server_surface(doc, job)
    if cache:
        with open(os.path.join(cache, "job.server.json"), "w") as f:
            f.write(dump_json(doc))
    st = client.call("POST", "/api/v1/jobs", doc)
    jid = st.get("id")
    if not isinstance(jid, str) or not JOB_ID_RE.fullmatch(jid):
        raise LitblitError("POST /api/v1/jobs: the answer's job id is %s"
                           % _show(jid))
    cancel.job = (client, jid)

    def check_total(total, where):
        if total is not None and total != n:
            raise LitblitError("job %s: %s says %s frames, the job submitted "
                               "has %d" % (jid, where, _show(total), n))

    check_total((st.get("progress") or {}).get("total")
                if isinstance(st.get("progress"), dict) else None,
                "the answer to POST /api/v1/jobs")
    spec = st.get("spec")
    if isinstance(spec, dict) and isinstance(spec.get("layers"), list):
        for name in spec["layers"]:
            if name not in LAYERS:
                raise LitblitError(
                    "job %s: the server's answer names the layer %s, not one "
                    "litblit writes (%s)" % (jid, _show(name), ", ".join(LAYERS)))
    log("job %s submitted (%d frames, layers %s)" % (jid, n, ",".join(layers)))
    if cancel.is_set():
        request_cancel(cancel)
    files = []
    got = set()

    def fetch(i):
        if i in got:
            return
        bf = blender_frame(frames, i)
        for layer in layers:
            q = "" if layer == "final" else "?layer=" + layer
            data = get_png(client, "/api/v1/jobs/%s/frames/%d.png%s"
                           % (jid, i, q), "frame %d (%s)" % (i, layer),
                           width, height)
            dst = os.path.join(out_dir, out_name(layer, bf))
            _write_atomic(dst, data)
            files.append(dst)
        got.add(i)

    result = None
    try:
        # a job of n frames sends about 2n + 2 events: 16 n + 256 is plenty
        for ev, d in server_events(client, jid, cancel, 16 * n + 256):
            if ev == "progress" and isinstance(d, dict):
                check_total(d.get("total"), "its event stream")
                done = d.get("done")
                progress(min(max(done, 0), n) if _whole(done) else 0, n)
            elif ev == "frame" and isinstance(d, dict) and "index" in d:
                i = d["index"]
                if not _whole(i) or not 0 <= i < n:
                    raise LitblitError(
                        "job %s: the event stream announces frame %s, the job "
                        "submitted has frames 0-%d" % (jid, _show(i), n - 1))
                fetch(i)
            elif ev == "done":
                result = d if isinstance(d, dict) else {}
    except KeyboardInterrupt:       # Ctrl-C headless: the server job too
        try:
            client.call("POST", "/api/v1/jobs/%s/cancel" % jid, timeout=10)
        except LitblitError:
            pass
        raise
    st = client.call("GET", "/api/v1/jobs/%s" % jid)
    status = st.get("status") or (result or {}).get("status")
    warnings = st.get("warnings") or (result or {}).get("warnings") or []
    warnings = [_text(w) for w in warnings[:50]] \
        if isinstance(warnings, list) else [_text(warnings)]
    if status == "canceled":
        raise Canceled("job %s canceled" % jid)
    if status != "succeeded":
        raise LitblitError("job %s %s: %s" % (
            jid, _text(status), _text(st.get("error")
                                      or (result or {}).get("error"))))
    for i in range(n):
        fetch(i)
    progress(n, n)
    return warnings, files


def request_cancel(cancel):
    cancel.set()
    p = getattr(cancel, "proc", None)
    if p is not None and p.poll() is None:
        p.terminate()
    job = getattr(cancel, "job", None)
    if job is not None:
        client, jid = job

        def post():
            try:
                client.call("POST", "/api/v1/jobs/%s/cancel" % jid, timeout=15)
            except LitblitError:
                pass
        # never block the caller (the UI): the event stream's "done" ends
        # the run once the server has cancelled the job
        threading.Thread(target=post, daemon=True).start()


class CancelFlag(threading.Event):
    proc = None
    job = None


# ---------------------------------------------------------------------------
# A whole run: render the passes, then submit (both headless and the UI)


def check_exemplar_normals(path, exemplar):
    """The absolute path of the painting's normal map, checked: there, a
    PNG or an OpenEXR file, and (a PNG) the painting's size."""
    path = os.path.abspath(path)
    if not os.path.isfile(path):
        raise LitblitError("exemplar normals %s: no such file" % path)
    kind = _sniff(path)
    if kind is None:
        raise LitblitError("exemplar normals %s is neither a PNG nor an "
                           "OpenEXR file" % path)
    if kind == "image/png":
        a, b = png_size(exemplar), png_size(path)
        if a is not None and b is not None and a != b:
            raise LitblitError(
                "exemplar normals %s is %dx%d, the exemplar %s is %dx%d: the "
                "painting and its normal map must be the same size"
                % (path, b[0], b[1], exemplar, a[0], a[1]))
    return path


class Run:
    """One litblit run of a scene. step() renders one Blender frame (main
    thread); submit() runs the job (any thread, no bpy); restore() puts the
    scene back (main thread, idempotent)."""

    def __init__(self, scene, opts, log=print):
        self.scene = scene
        self.opts = opts              # dict, see options_from_args()
        self.log = log
        self.guard = SettingsGuard()
        self.cancel = CancelFlag()
        self.frames = frame_list(scene, opts.get("frames"))
        self.stages = opts.get("stages") or "all"   # all, passes, job
        pf = (opts.get("job") or {}).get("frames")
        if len(self.frames) == 1 and isinstance(pf, int) and pf > 1:
            self.shot = None        # a rotation job on one still
        else:
            self.shot = shot_place(scene, self.frames)
        self.index = 0
        self.cams = []
        self.proj = None
        self.fov = None
        self.notes = []
        self.exrs = []
        self.warnings = []
        self.files = []
        self.tmp_cache = None
        self.restored = False
        self.done = 0
        self.total = len(self.frames)
        self.stage = "render"
        self.message = ""

        self.exemplar = os.path.abspath(opts.get("exemplar") or "")
        if self.stages == "passes":
            pass                    # the passes need no exemplar
        elif not opts.get("exemplar"):
            raise LitblitError("no exemplar (--exemplar STYLE.png)")
        elif not os.path.isfile(self.exemplar):
            raise LitblitError("exemplar %s: no such file" % self.exemplar)
        elif _sniff(self.exemplar) != "image/png":
            raise LitblitError("exemplar %s is not a PNG" % self.exemplar)
        self.exemplar_normals = None
        if opts.get("exemplar_normals") and self.stages != "passes":
            self.exemplar_normals = check_exemplar_normals(
                opts["exemplar_normals"], self.exemplar)
        self.out = os.path.abspath(opts["out"]) if opts.get("out") else None
        self.partial = opts.get("job") or {}
        if not isinstance(self.partial, dict):
            raise LitblitError("the partial job must be a JSON object")
        job_layers(self.partial)      # known layers only, before rendering
        r = scene.render              # the frames' size, as camera_at() has it
        self.size = (max(1, int(r.resolution_x * r.resolution_percentage / 100.0)),
                     max(1, int(r.resolution_y * r.resolution_percentage / 100.0)))
        if self.stages != "all":
            # a farm's stages write into the shared cache: no litblit here
            if not opts.get("cache"):
                raise LitblitError("--%s-only needs --cache DIR, the "
                                   "shot's shared folder" % self.stages)
            self.client = None
            self.litblit = None
        elif self.out is None:
            raise LitblitError("no output folder (--out DIR)")
        elif opts.get("server"):
            self.client = Client(opts["server"], opts.get("token"))
            self.litblit = None
            # before any rendering: is it there, does it take our token
            self.info = self.client.call("GET", "/api/v1/info", timeout=15)
        else:
            self.client = None
            self.litblit = find_litblit(opts.get("litblit"))
        self.view_layer = _view_layer(scene, opts.get("view_layer"))
        self.light, self.light_target = light_setup(
            scene, opts, self.view_layer, len(self.frames))
        self.light_keys = []
        self.frame_was = scene.frame_current
        self.surface = surface_mode(scene, self.view_layer,
                                    eevee_surface(scene, opts, log), log,
                                    chunk=self.shot is not None and
                                    self.stages != "passes")
        self.surface_patch = None
        self.sampling = opts.get("sampling")
        try:
            if opts.get("cache"):
                self.cache = os.path.abspath(opts["cache"])
            else:
                self.cache = self.tmp_cache = tempfile.mkdtemp(prefix="litblit-")
            if "#" in self.cache:
                raise LitblitError("cache folder %s: '#' in a path is a frame "
                                   "number to Blender" % self.cache)
            try:
                os.makedirs(self.cache, exist_ok=True)
                if self.out is not None:
                    os.makedirs(self.out, exist_ok=True)
            except OSError as e:
                raise LitblitError("cannot create %s: %s" % (e.filename, e.strerror))
            if self.stages != "job":      # the job alone renders nothing
                engine, samples = pass_engine(scene, opts.get("engine"),
                                              opts.get("samples"), log)
                check_engine_job(engine, self.partial, self.surface)
                prepare_render(scene, self.view_layer, samples, self.guard,
                               engine=engine)
                if self.surface in ("rest", "uv"):
                    self.surface_patch = SurfacePatch(
                        scene, self.view_layer, self.surface, self.guard)
        except BaseException:
            self.restore()
            self.cleanup()
            raise

    # main thread ---------------------------------------------------------
    def step(self):
        """Render the next frame; False when every frame is rendered."""
        if self.index >= len(self.frames):
            return False
        if self.cancel.is_set():
            raise Canceled("canceled")
        f = self.frames[self.index]
        path = os.path.join(self.cache, "normals_%04d.exr" % f)
        if self.stages == "job":    # the camera only: the passes come later
            self.scene.frame_set(f)
            m, proj, fov, notes = camera_at(
                self.scene, bpy.context.evaluated_depsgraph_get())
        else:
            m, proj, fov, notes = render_frame(self.scene, f, path,
                                               self.opts.get("saved_lines"))
        if self.proj is None:
            self.proj, self.fov = proj, fov
        elif proj != self.proj:
            raise LitblitError("frame %d: the camera is %s, frame %d's was %s;"
                               " a job has one projection" % (
                                   f, proj, self.frames[0], self.proj))
        elif fov is not None and abs(fov - self.fov) > 1e-4:
            raise LitblitError("frame %d: field of view %.4f deg, frame %d's "
                               "was %.4f; a job has one fov (no zooms)"
                               % (f, fov, self.frames[0], self.fov))
        for n in notes:
            if n not in self.notes:
                self.notes.append(n)
                self.log("warning: " + n)
        self.cams.append(m)
        if self.light is not None:
            key, d = light_keyframe(self.scene, self.light, self.light_target,
                                    m, (self.shot[0] if self.shot else 0)
                                    + self.index)
            self.light_keys.append(key)
            self.log("--light %s: Blender frame %d: toward the lamp "
                     "(%.4f, %.4f, %.4f) in camera space: theta %.3f, phi "
                     "%.3f" % (self.light.name, f, d[0], d[1], d[2],
                               key["theta"], key["phi"]))
        self.exrs.append(path)
        self.index += 1
        self.done = self.index
        self.message = "%s Blender frame %d (%d/%d)" % (
            "camera of" if self.stages == "job" else "rendered", f,
            self.index, len(self.frames))
        self.log(self.message)
        return self.index < len(self.frames)

    def restore(self):
        if self.restored:
            return
        self.restored = True
        bad = self.surface_patch.undo() if self.surface_patch else []
        self.surface_patch = None
        bad += self.guard.restore()
        try:
            self.scene.frame_set(self.frame_was)
        except Exception as e:                   # noqa: BLE001
            bad.append("frame_current (%s)" % e)
        if bad:
            self.log("warning: could not restore " + ", ".join(bad))

    def make_job(self):
        pf = self.partial.get("frames")
        if len(self.frames) > 1 and pf is not None and pf != len(self.frames):
            self.log("warning: the partial job's frames (%s) is replaced by "
                     "the %d Blender frames rendered" % (pf, len(self.frames)))
        if "shot" in self.partial:
            self.log("warning: the partial job's shot is replaced by the "
                     "add-on's (the scene's frame range is the shot)")
        fps = self.scene.render.fps / (self.scene.render.fps_base or 1.0)
        layer = self.view_layer.name + ".Normal"
        names = [os.path.basename(p) for p in self.exrs]
        partial = (with_light(self.partial, self.light_keys, self.log)
                   if self.light is not None else self.partial)
        job = build_job(partial, self.frames, self.cams, self.proj,
                        self.fov, layer, fps, self.exemplar, names, self.shot,
                        self.exemplar_normals)
        job_surface(job, self.surface)
        job_sampling(job, self.sampling, self.surface)
        self.job = job
        self.job_path = os.path.join(self.cache, "job.json")
        _write_atomic(self.job_path, dump_json(job).encode("utf-8"))
        # the Blender frame of each job frame, for farm scripts
        _write_atomic(os.path.join(self.cache, "frames.txt"), "".join(
            "%d\n" % blender_frame(self.frames, i)
            for i in range(int(job["frames"]))).encode("ascii"))
        if "shot" in job:
            self.log("frames %d-%d are shot frames %d-%d of %d" % (
                self.frames[0], self.frames[-1], job["shot"]["first"],
                job["shot"]["first"] + len(self.frames) - 1,
                job["shot"]["frames"]))
        self.log("job document %s" % self.job_path)
        return job

    # any thread ------------------------------------------------------------
    def progress(self, done, total, msg=None):
        self.done, self.total = done, total
        self.message = msg or "%d/%d frames stylised" % (done, total)
        if self.opts.get("print_progress", True):
            self.log(self.message)

    def submit(self):
        self.stage = "submit"
        total = int(self.job.get("frames") or len(self.frames))
        self.done, self.total = 0, total
        if self.client is not None:
            self.warnings, self.files = run_server(
                self.client, self.job, self.exemplar, self.exrs, self.frames,
                self.out, self.progress, self.cancel, self.log, self.cache,
                self.size, self.exemplar_normals)
        else:
            work = tempfile.mkdtemp(prefix="frames-", dir=self.cache)
            try:
                self.warnings = run_local(self.litblit, self.job_path, work,
                                          total, self.progress, self.cancel,
                                          self.log)
                self.files = copy_frames(work, self.out, self.frames)
            finally:
                shutil.rmtree(work, ignore_errors=True)
        for w in self.warnings:
            self.log("warning: %s" % w)
        if self.opts.get("saved_lines"):
            for f in self.files:
                print("Saved: '%s'" % f, flush=True)
        if self.opts.get("animation"):
            self.stage = "animation"
            self.animation = make_animation(self)
        self.stage = "done"
        self.log("%d files in %s" % (len(self.files), self.out))

    def cleanup(self):
        if self.tmp_cache:
            shutil.rmtree(self.tmp_cache, ignore_errors=True)
            self.tmp_cache = None


def copy_frames(src, dst, frames):
    """src/<name>_NNNN.png (job frame) -> dst/<name>_FFFF.png (Blender
    frame); returns the destination paths."""
    out = []
    for fn in sorted(os.listdir(src)):
        m = re.fullmatch(r"([a-z]+)_(\d+)\.png", fn)
        layer = m and ("final" if m.group(1) == "frame" else m.group(1))
        if not m or layer not in LAYERS:
            continue
        d = os.path.join(dst, out_name(layer, blender_frame(
            frames, int(m.group(2)))))
        with open(os.path.join(src, fn), "rb") as f:
            _write_atomic(d, f.read())
        out.append(d)
    if not out:
        raise LitblitError("litblit render wrote no frames")
    return out


def run_sync(scene, opts, log=print):
    """The whole run in this thread (headless, or the operator's execute)."""
    run = Run(scene, opts, log)
    try:
        try:
            while run.step():
                pass
        finally:
            run.restore()
        if run.stages == "passes":
            log("%d EXRs in %s" % (len(run.exrs), run.cache))
            return run
        run.make_job()
        if run.stages == "all":
            run.submit()
        return run
    finally:
        run.restore()
        run.cleanup()


# ---------------------------------------------------------------------------
# --light NAME: a Blender lamp's direction as the job's lighting keyframes


class UsageError(LitblitError):
    """A wrong option found once the scene is open: exit status 2."""
    status = 2


# A job holds at most this many lighting keyframes (LB_MAX_KEYFRAMES,
# src/core/spec.h); --light writes one per frame.
MAX_LIGHT_KEYS = 1024


def find_light(scene, name):
    """The lamp `name` of the scene; a UsageError naming --light and the
    scene's lamps when there is no such object or it is not a lamp."""
    ob = scene.objects.get(name)
    if ob is not None and ob.type == "LIGHT":
        return ob
    lamps = sorted(o.name for o in scene.objects if o.type == "LIGHT")
    why = ("no object of that name" if ob is None
           else "a %s, not a lamp" % ob.type.lower())
    raise UsageError("--light %r: %s in scene %r (%s)" % (
        name, why, scene.name,
        "its lamps: " + ", ".join(repr(n) for n in lamps) if lamps
        else "it has no lamps"))


def light_setup(scene, opts, view_layer, nframes):
    """(lamp, target) for opts["light"], or (None, None) without it. The
    target, for a point, spot or area lamp, is the object whose origin the
    light comes to: the view layer's active object, unless it is the lamp
    or the camera or there is none (then None: the world origin)."""
    name = opts.get("light")
    if not name:
        return None, None
    if opts.get("stages") == "passes":
        raise UsageError("--light: --passes-only writes no job")
    lamp = find_light(scene, name)
    if nframes > MAX_LIGHT_KEYS:
        raise UsageError("--light: %d frames, and a job holds at most %d "
                         "lighting keyframes (one per frame): render the "
                         "shot in chunks (--frames A-B)"
                         % (nframes, MAX_LIGHT_KEYS))
    target = None
    if lamp.data.type != "SUN":
        act = view_layer.objects.active
        if act is not None and act != lamp and act != scene.camera:
            target = act
    return lamp, target


def _columns_normalised(m):
    """The 3x3 rotation of a 4x4 matrix (rows), each column normalised:
    how litblit takes guide.camera's rotation (src/core/guide.h)."""
    r = [[float(m[i][j]) for j in range(3)] for i in range(3)]
    for j in range(3):
        n = math.sqrt(sum(r[i][j] ** 2 for i in range(3)))
        if n > 0.0:
            for i in range(3):
                r[i][j] /= n
    return r


def light_direction(lamp_m, kind, target_pos, cam_m):
    """The unit direction toward the lamp in the camera's space (x right,
    y up, z toward the viewer: Blender's camera space, litblit's view
    space). lamp_m, cam_m: 4x4 matrix_world rows of the lamp and camera.
    A sun (kind "SUN") shines along its -Z axis, so the direction toward
    it is its +Z axis; any other lamp is at its origin, seen from
    target_pos (a world point). None when the lamp sits on the target."""
    if kind == "SUN":
        d = [float(lamp_m[i][2]) for i in range(3)]
    else:
        d = [float(lamp_m[i][3]) - target_pos[i] for i in range(3)]
    r = _columns_normalised(cam_m)
    # world -> camera: R^T d
    c = [sum(r[i][j] * d[i] for i in range(3)) for j in range(3)]
    n = math.sqrt(sum(v * v for v in c))
    if n < 1e-9:
        return None
    return [v / n for v in c]


def light_angles(d):
    """(theta, phi) in degrees that put the painting's highlight at the
    camera-space direction d (unit).

    litblit looks each pixel's normal n up as L(R n), R = Ry(phi) Rx(theta)
    (src/core/lighting.c), so the painting's point for normal h lands on
    the pixels whose normal is n = R^T h. The add-on takes the painted
    light to be at the sphere's front, h = (0, 0, 1), toward the viewer
    (theta = phi = 0 keeps the painting as painted: a lamp behind the
    camera). The highlight lands at d when R^T (0, 0, 1) = d:
      Ry(phi)^T (0,0,1) = (-sin phi, 0, cos phi),
      Rx(theta)^T of it = (-sin phi, sin theta cos phi, cos theta cos phi),
    so phi = -asin(dx) and theta = atan2(dy, dz) (cos phi >= 0)."""
    x = max(-1.0, min(1.0, d[0]))
    phi = -math.degrees(math.asin(x))
    theta = math.degrees(math.atan2(d[1], d[2])) if abs(x) < 1.0 else 0.0
    return theta, phi


def light_keyframe(scene, lamp, target, cam_m, shot_frame):
    """The lighting keyframe of the current frame: the evaluated lamp's
    direction in the camera cam_m's space as theta/phi, at shot frame
    shot_frame (the job's keyframes count shot frames)."""
    dg = bpy.context.evaluated_depsgraph_get()
    lo = lamp.evaluated_get(dg)
    pos = ([float(v) for v in target.evaluated_get(dg).matrix_world.translation]
           if target is not None else [0.0, 0.0, 0.0])
    d = light_direction([list(r) for r in lo.matrix_world], lo.data.type,
                        pos, cam_m)
    if d is None:
        raise LitblitError("--light %r: Blender frame %d: the lamp is at "
                           "the origin of %s, so it has no direction" % (
                               lamp.name, scene.frame_current,
                               repr(target.name) if target is not None
                               else "the world"))
    theta, phi = light_angles(d)
    return {"frame": shot_frame, "theta": round(theta, 6),
            "phi": round(phi, 6)}, d


def with_light(partial, keys, log):
    """The partial job with its lighting replaced by --light's keyframes."""
    job = copy.deepcopy(partial)
    if "lighting" in job:
        log("warning: the partial job's lighting is replaced by --light's "
            "keyframes")
    job["lighting"] = {"keyframes": keys}
    return job


# ---------------------------------------------------------------------------
# The result back in Blender: the frames as an image sequence datablock
# (into the VSE or the compositor on request), an animation of them, and
# the scene's output path as the output folder


ANIMATION_FORMATS = ("webp", "mp4", "webm", "gif")
LOAD_INTO = ("vse", "compositor", "none")
ANIMATION_DEADLINE = 1800.0     # seconds for a server to make an animation
ENCODE_TIMEOUT = 1800.0         # seconds for litblit encode (a hang detector)


def animation_format(path, what="--animation"):
    """The format of an animation file, its extension (webp, mp4, webm,
    gif), else a LitblitError naming what (the flag or the setting)."""
    ext = os.path.splitext(str(path))[1].lower().lstrip(".")
    if ext not in ANIMATION_FORMATS:
        raise LitblitError("%s %s: expected a file ending in .webp, .mp4, "
                           ".webm or .gif" % (what, _show(str(path))))
    return ext


def _animation_arg(value):
    """argparse's type of --animation: refused before anything renders."""
    try:
        animation_format(value, "")
    except LitblitError as e:
        raise argparse.ArgumentTypeError(str(e).strip())
    return value


def scene_out_dir(scene):
    """The folder of the scene's output path (render.filepath through
    bpy.path.abspath, '//' relative to the .blend): the path itself when
    it ends in a separator, else its folder. None when it has none that
    can be used: empty, or relative to a .blend never saved."""
    raw = scene.render.filepath or ""
    if not raw.strip():
        return None
    if raw.startswith("//") and not bpy.data.filepath:
        return None
    p = bpy.path.abspath(raw)
    d = p if p.endswith(("/", os.sep)) else os.path.dirname(p)
    if not d.strip():
        return None
    return os.path.normpath(os.path.abspath(d))


def result_layer(job):
    """The layer brought back: final, else the job's first layer."""
    layers = job_layers(job)
    return "final" if "final" in layers else layers[0]


def result_frames(run):
    """(first Blender frame, count, [paths]) of the files of
    result_layer() a run wrote, in frame order."""
    n = int(run.job.get("frames") or len(run.frames))
    layer = result_layer(run.job)
    paths = [os.path.join(run.out, out_name(layer, blender_frame(run.frames, i)))
             for i in range(n)]
    return blender_frame(run.frames, 0), n, paths


# Blender's names: an ID's 63 bytes, a strip's 61 (after its "SQ")
NAME_BYTES = 61


def result_name(run):
    """The datablock's (and strip's, node's) name: the job's name, else the
    output folder's, cut to what Blender keeps of a strip's name so that
    the next run finds it again."""
    name = run.job.get("name") if isinstance(run.job.get("name"), str) else ""
    name = name.strip() or os.path.basename(os.path.normpath(run.out)) or "litblit"
    return name.encode("utf-8")[:NAME_BYTES].decode("utf-8", "ignore")


def make_animation(run):
    """run.opts["animation"] from the frames just rendered: `litblit encode`
    of them (local), or the server's animation of the job. Any thread, no
    bpy. Returns the file's path."""
    dst = os.path.abspath(run.opts["animation"])
    fmt = animation_format(dst)
    try:
        os.makedirs(os.path.dirname(dst), exist_ok=True)
    except OSError as e:
        raise LitblitError("--animation: cannot create %s: %s"
                           % (e.filename, e.strerror))
    if run.client is not None:
        jid = getattr(run.cancel, "job", (None, None))[1]
        data = server_animation(run.client, jid, fmt, run.size,
                                int(run.job.get("frames") or 1), run.cancel,
                                result_layer(run.job))
        _write_atomic(dst, data)
    else:
        encode_local(run.litblit, run, dst)
    run.log("animation %s" % dst)
    return dst


def encode_local(litblit, run, dst):
    """litblit encode over this run's final frames only (the output folder
    may hold others: older frames, another range), staged in the cache as
    frame_0000.png, ... at the job's fps."""
    _first, _n, paths = result_frames(run)
    stage = tempfile.mkdtemp(prefix="encode-", dir=run.cache)
    try:
        for i, p in enumerate(paths):
            s = os.path.join(stage, "frame_%04d.png" % i)
            try:
                os.link(p, s)
            except OSError:
                shutil.copyfile(p, s)
        cmd = [litblit, "encode", stage, "-o", dst,
               "--fps", repr(float(run.job.get("fps") or 24))]
        run.log("running " + " ".join(cmd))
        try:
            p = subprocess.Popen(cmd, stdin=subprocess.DEVNULL,
                                 stdout=subprocess.PIPE,
                                 stderr=subprocess.STDOUT,
                                 universal_newlines=True)
        except OSError as e:
            raise LitblitError("cannot run %s: %s" % (litblit, e))
        run.cancel.proc = p
        try:
            out, _ = p.communicate(timeout=ENCODE_TIMEOUT)
        except subprocess.TimeoutExpired:
            p.kill()
            p.communicate()
            raise LitblitError("litblit encode took over %d s: killed"
                               % ENCODE_TIMEOUT)
        finally:
            run.cancel.proc = None
        if run.cancel.is_set():
            raise Canceled("canceled")
        if p.returncode != 0:
            raise LitblitError("litblit encode exited with status %d: %s" % (
                p.returncode, out.strip() or "(no message)"))
    finally:
        shutil.rmtree(stage, ignore_errors=True)


def server_animation(client, jid, fmt, size, frames, cancel, layer="final"):
    """GET /api/v1/jobs/JID/animation.FMT until it is made (202 while
    queued or encoding, Retry-After honoured up to 5 s); the file's bytes,
    read with a cap (the frames' most bytes as PNGs) and a deadline."""
    if not isinstance(jid, str) or not JOB_ID_RE.fullmatch(jid):
        raise LitblitError("--animation: no job id of the server's job")
    path = "/api/v1/jobs/%s/animation.%s%s" % (
        jid, fmt, "" if layer == "final" else "?layer=" + layer)
    cap = frames * max_png_bytes(*size) + (16 << 20)
    deadline = time.monotonic() + ANIMATION_DEADLINE
    while True:
        if cancel.is_set():
            raise Canceled("canceled")
        try:
            with client.open("GET", path, headers={"Accept": "*/*"}) as r:
                status = r.status
                wait = r.headers.get("Retry-After") or "1"
                data = lbc.read_capped(
                    r, cap if status == 200 else MAX_JSON, "GET " + path,
                    deadline)
        except OSError as e:
            raise LitblitError("GET %s: %s" % (path, e))
        if status == 200:
            magic = {"webp": data[8:12] == b"WEBP", "gif": data[:3] == b"GIF",
                     "mp4": data[4:8] == b"ftyp",
                     "webm": data[:4] == b"\x1a\x45\xdf\xa3"}[fmt]
            if not magic:
                raise LitblitError("GET %s: the answer is not a %s file (%d "
                                   "bytes, starting %s)" % (
                                       path, fmt, len(data), _show(data[:16])))
            return data
        if status != 202:
            raise LitblitError("GET %s: the server answered %d" % (path, status))
        if time.monotonic() > deadline:
            raise LitblitError("GET %s: the animation was not made in %d s"
                               % (path, ANIMATION_DEADLINE))
        try:
            wait = min(5.0, max(0.2, float(wait)))
        except ValueError:
            wait = 1.0
        time.sleep(wait)


def _first_free_channel(sed, start, end):
    """The lowest VSE channel with no strip over frames [start, end)."""
    used = {s.channel for s in sed.sequences_all
            if s.frame_final_start < end and s.frame_final_end > start}
    ch = 1
    while ch in used:
        ch += 1
    return ch


def load_results(scene, run, load_into=(), log=print):
    """Main thread. The frames a run wrote as the image sequence datablock
    named after the job (created, or the one of that name reused), and,
    for load_into "vse" and/or "compositor", a sequencer image strip and a
    compositor Image node of that name (reused too). Returns the image."""
    first, n, paths = result_frames(run)
    missing = [p for p in paths if not os.path.isfile(p)]
    if missing:
        raise LitblitError("the image sequence: %s is not there" % missing[0])
    name = result_name(run)
    img = bpy.data.images.get(name)
    if img is None:
        img = bpy.data.images.load(paths[0], check_existing=False)
        img.name = name
    img.source = "SEQUENCE"
    img.filepath = paths[0]
    img.reload()
    # an Image's own frame_duration is 1 for a sequence: the range is here
    # and in each user (the strip, the node)
    img["litblit_frame_start"] = first
    img["litblit_frame_duration"] = n
    log("image sequence %r: %s, frames %d-%d" % (img.name, paths[0], first,
                                                  first + n - 1))
    if "vse" in load_into:
        sed = scene.sequence_editor or scene.sequence_editor_create()
        strip = sed.sequences_all.get(name)
        if strip is not None and strip.type != "IMAGE":
            raise LitblitError("the sequencer has a %s strip named %r: rename "
                               "it to load the frames" % (strip.type, name))
        if strip is None:
            strip = sed.sequences.new_image(
                name, paths[0], _first_free_channel(sed, first, first + n),
                first)
        else:
            strip.directory = os.path.dirname(paths[0]) + os.sep
            while len(strip.elements) > 1:
                strip.elements.pop(len(strip.elements) - 1)
            strip.elements[0].filename = os.path.basename(paths[0])
            strip.frame_start = first
        for p in paths[1:]:
            strip.elements.append(os.path.basename(p))
        log("sequencer: strip %r, channel %d, frames %d-%d" % (
            strip.name, strip.channel, strip.frame_final_start,
            strip.frame_final_end - 1))
    if "compositor" in load_into:
        scene.use_nodes = True
        tree = scene.node_tree
        node = tree.nodes.get(name)
        if node is not None and node.bl_idname != "CompositorNodeImage":
            raise LitblitError("the compositor has a %s node named %r: rename "
                               "it to load the frames" % (node.bl_idname, name))
        if node is None:
            others = list(tree.nodes)
            node = tree.nodes.new("CompositorNodeImage")
            node.name = node.label = name
            if others:          # to the left of them, level with the top
                node.location = (
                    min(o.location.x for o in others) - node.width - 80.0,
                    max(o.location.y for o in others))
        node.image = img
        node.frame_start = first
        node.frame_duration = n
        node.frame_offset = first - 1   # frame F shows frame_FFFF.png
        log("compositor: Image node %r" % node.name)
    return img


def save_blend(log=print):
    """--save: the .blend, with what the run loaded into it."""
    if not bpy.data.filepath:
        raise LitblitError("--save: the scene is not from a .blend file "
                           "(open one: blender -b SCENE.blend ...)")
    try:
        bpy.ops.wm.save_mainfile()
    except RuntimeError as e:
        raise LitblitError("--save: %s: %s" % (bpy.data.filepath,
                                               str(e).strip()))
    log("saved %s" % bpy.data.filepath)


def resolve_out(scene, opts, log=print):
    """Headless, before anything renders: --save, --load-into and
    --animation need frames; without --out, the scene's output folder,
    said on stdout. Returns the message of a usage error, else None."""
    asked = [f for f, k in (("--save", "save"), ("--load-into", "load_into"),
                            ("--animation", "animation")) if opts.get(k)]
    if asked and opts.get("stages") != "all":
        return "%s: --%s-only brings no frames back" % (
            ", ".join(asked), opts["stages"])
    if asked and opts.get("paint_frame") is not None \
            and not opts.get("exemplar"):
        return ("%s: --paint-frame F without --exemplar renders no frames "
                "(only the frame to paint over)" % ", ".join(asked))
    if opts.get("out") or opts.get("stages") != "all" \
            or opts.get("paint_frame") is not None:
        return None
    d = scene_out_dir(scene)
    if d is None:
        return ("the following arguments are required: --out (the scene's "
                "output path %s is not a folder: %s)" % (
                    _show(scene.render.filepath),
                    "it is empty" if not scene.render.filepath.strip()
                    else "relative to a .blend never saved"))
    opts["out"] = d
    log("no --out: the frames go to the scene's output folder %s (its output "
        "path %s)" % (d, _show(scene.render.filepath)))
    return None


def after_render(scene, run, opts, log=print):
    """Headless, after run_sync: the datablock (always), --load-into,
    --save. A datablock nobody asked for that cannot be made is a
    warning, not a failure of the render."""
    if run.stages != "all":
        return
    into = [x for x in (opts.get("load_into") or []) if x != "none"]
    try:
        load_results(scene, run, into, log)
    except (LitblitError, RuntimeError) as e:
        if into or opts.get("save"):
            raise LitblitError("loading the frames into Blender: %s" % e)
        log("warning: the frames' image sequence: %s" % e)
        return
    if opts.get("save"):
        save_blend(log)


# ---------------------------------------------------------------------------
# Headless: blender -b SCENE.blend --python litblit_blender.py -- ARGS


def parse_args(argv):
    p = argparse.ArgumentParser(
        prog="blender -b SCENE.blend --python litblit_blender.py --",
        description="Render the scene's normals and stylise them with "
                    "litblit; frames go to OUT/frame_%%04d.png numbered by "
                    "Blender frame.")
    p.add_argument("--exemplar", help="the painted lit sphere, or a "
                   "painting over a frame with --exemplar-normals or "
                   "--paint-frame (PNG; required unless --passes-only or "
                   "--paint-frame)")
    p.add_argument("--out", help="output folder (required unless "
                   "--passes-only or --job-only)")
    p.add_argument("--server", help="litblitd URL (default: run litblit here)")
    p.add_argument("--token", help="bearer token of the server (default: "
                   "$LITBLIT_TOKEN)")
    p.add_argument("--litblit", help="the litblit program (default: $LITBLIT, "
                   "else litblit on PATH)")
    p.add_argument("--job", help="partial job document (JSON): mode, params, "
                   "lighting, edits, layers, output, ...")
    p.add_argument("--frames", help="Blender frames A-B (default: the scene's range)")
    p.add_argument("--samples", type=int,
                   help="samples of the passes (default: the scene's own "
                   "count for the engine, at least %d)" % MIN_SAMPLES)
    p.add_argument("--cache", help="keep the EXRs and job.json here (default: "
                   "a temporary folder, removed afterwards)")
    p.add_argument("--view-layer", help="view layer to render (default: the "
                   "active one)")
    p.add_argument("--exemplar-normals", metavar="FILE",
                   help="the exemplar's own normal map (PNG or EXR): the "
                   "exemplar is a painting over a frame, not a lit sphere")
    p.add_argument("--paint-frame", type=int, metavar="F",
                   help="write Blender frame F's beauty and view-space "
                   "normals to OUT/paint_FFFF.png and paint_FFFF_normals.png "
                   "for painting over; with --exemplar PAINTED.png, render "
                   "the shot with that painting of frame F instead")
    p.add_argument("--light", metavar="NAME",
                   help="the lighting follows the lamp NAME: one keyframe "
                   "per frame, the theta/phi that put the painting's "
                   "highlight (painted at the sphere's front) toward the "
                   "lamp in the frame's camera space (replaces the job's "
                   "lighting)")
    # the result back in Blender (issue 26)
    p.add_argument("--save", action="store_true",
                   help="save the .blend after loading the frames into it "
                   "(the image sequence, --load-into's strip or node)")
    p.add_argument("--load-into", action="append", choices=LOAD_INTO,
                   metavar="vse|compositor|none",
                   help="also load the frames' image sequence into the "
                   "sequencer (an image strip) or the compositor (an Image "
                   "node); may be given twice (default: none)")
    p.add_argument("--animation", type=_animation_arg, metavar="FILE",
                   help="make FILE.webp|.mp4|.webm|.gif of the frames too "
                   "(litblit encode, or the server's animation)")
    p.add_argument("--surface", choices=SURFACES, default=None,
                   help="the clusters' surface coordinates: rest (default: "
                   "each mesh's undeformed Generated coordinates, through an "
                   "AOV), uv (the active UV map), world (the Position pass) "
                   "or screen (none); objects without a mesh fall back to "
                   "screen with a warning")
    p.add_argument("--sampling", choices=SAMPLINGS, default=None,
                   help="the exemplar lookups: linear (bilinear; the "
                   "default with --surface rest or uv, whose strokes ride "
                   "on a moving surface) or closest (nearest: the crispest "
                   "strokes; the default otherwise, and litblit's); a "
                   "partial job's params.sampling counts when not given")
    # the passes rendered with Eevee (issue 26)
    p.add_argument("--engine", choices=ENGINES, default="cycles",
                   help="render engine of the passes: cycles (default), "
                   "eevee (fast on a GPU; no Position pass), or scene (the "
                   "scene's engine if it is Cycles or Eevee, else Cycles)")
    st = p.add_mutually_exclusive_group()
    st.add_argument("--passes-only", action="store_true",
                    help="a farm's first stage: render the frames' EXRs into "
                    "--cache, nothing else")
    st.add_argument("--job-only", action="store_true",
                    help="write --cache/job.json (and frames.txt) for the "
                    "frames without rendering: the cameras only")
    a = p.parse_args(argv)
    if a.paint_frame is not None and (a.passes_only or a.job_only):
        p.error("--paint-frame renders frame F: not with --passes-only or "
                "--job-only")
    if a.paint_frame is not None and a.exemplar_normals:
        p.error("--paint-frame F with --exemplar takes OUT/paint_FFFF_normals"
                ".png as the exemplar normals: not with --exemplar-normals")
    if a.exemplar_normals and a.passes_only:
        p.error("--exemplar-normals: --passes-only writes no job")
    need = [] if a.passes_only else ["--exemplar"] if a.job_only else \
        ["--out"] if a.paint_frame is not None else ["--exemplar"]
    need = [n for n in need if getattr(a, n[2:]) is None]
    if need:
        p.error("the following arguments are required: " + ", ".join(need))
    return a


def options_from_args(a):
    partial = {}
    if a.job:
        try:
            with open(a.job) as f:
                partial = json.load(f)
        except (OSError, ValueError) as e:
            raise LitblitError("--job %s: %s" % (a.job, e))
        if not isinstance(partial, dict):
            raise LitblitError("--job %s: not a JSON object" % a.job)
    if a.samples is not None and a.samples < 1:
        raise LitblitError("--samples must be at least 1")
    return {"exemplar": a.exemplar, "out": a.out, "server": a.server,
            "token": a.token or os.environ.get("LITBLIT_TOKEN"),
            "litblit": a.litblit, "job": partial, "frames": a.frames,
            "samples": a.samples, "cache": a.cache,
            "view_layer": a.view_layer, "saved_lines": True,
            "exemplar_normals": a.exemplar_normals,
            "paint_frame": a.paint_frame,
            "light": a.light,
            "save": a.save, "load_into": a.load_into or [],
            "animation": a.animation,
            "surface": a.surface,
            "sampling": a.sampling,
            "engine": a.engine,
            "stages": ("passes" if a.passes_only else
                       "job" if a.job_only else "all")}


def paint_frame(scene, opts, log):
    """--paint-frame F. Without an exemplar: write frame F's paint_FFFF.png
    and paint_FFFF_normals.png into the output folder (a Saved: line each)
    and return False (nothing more to do). With one (the painting over
    frame F): its normal map is paint_FFFF_normals.png, rendered first
    when it is not there (the beauty is not written again: the painting
    may be it); opts gets it as exemplar_normals and True is returned."""
    f = opts["paint_frame"]
    out = os.path.abspath(opts["out"])
    beauty, normals = paint_paths(out, f)
    ex = opts.get("exemplar")
    if ex and (not os.path.isfile(ex) or _sniff(ex) != "image/png"):
        raise LitblitError("exemplar %s: %s" % (os.path.abspath(ex), (
            "no such file" if not os.path.isfile(ex) else "not a PNG")))
    if ex and os.path.isfile(normals):
        log("frame %d's normals: %s" % (f, normals))
    else:
        engine, samples = pass_engine(scene, opts.get("engine"),
                                      opts.get("samples"), log)
        files = export_paint_frame(scene, f, out, samples,
                                   opts.get("view_layer"),
                                   beauty=not opts.get("exemplar"), log=log,
                                   engine=engine)
        for p in files:
            print("Saved: '%s'" % p, flush=True)
    if not opts.get("exemplar"):
        return False
    opts["exemplar_normals"] = normals
    return True


def main(argv):
    def log(msg):
        print("%s: %s" % (PROG, msg), flush=True)
    try:
        a = parse_args(argv)
    except SystemExit as e:
        return e.code if isinstance(e.code, int) else 2
    try:
        opts = options_from_args(a)
        m = resolve_out(bpy.context.scene, opts, log)
        if m is not None:
            print("%s: error: %s" % (PROG, m), file=sys.stderr, flush=True)
            return 2
        if opts["paint_frame"] is not None and not paint_frame(
                bpy.context.scene, opts, log):
            return 0
        run = run_sync(bpy.context.scene, opts, log)
        after_render(bpy.context.scene, run, opts, log)
        return 0
    except LitblitError as e:
        print("%s: error: %s" % (PROG, e), file=sys.stderr, flush=True)
        # 2 for a usage error, else 1 (an ApiError's status is HTTP's)
        return e.status if isinstance(e, UsageError) else 1
    except KeyboardInterrupt:
        print("%s: interrupted" % PROG, file=sys.stderr, flush=True)
        return 130
    except Exception:                            # noqa: BLE001
        traceback.print_exc()
        print("%s: error: unexpected failure (above)" % PROG,
              file=sys.stderr, flush=True)
        return 1


# ---------------------------------------------------------------------------
# The add-on: settings, operator, panel


if bpy is not None:
    from bpy.props import (EnumProperty, FloatProperty, IntProperty,
                           PointerProperty, StringProperty)

    class LITBLIT_PG_settings(bpy.types.PropertyGroup):
        backend: EnumProperty(
            name="Run on", default="LOCAL",
            items=[("LOCAL", "Local", "run the litblit program on this machine"),
                   ("SERVER", "Server", "send the job to a litblitd server")])
        server_url: StringProperty(name="Server", default="http://127.0.0.1:8080")
        litblit_path: StringProperty(
            name="litblit program", subtype="FILE_PATH", default="",
            description="the litblit executable (empty: litblit on PATH)")
        exemplar: StringProperty(name="Exemplar", subtype="FILE_PATH",
                                 description="the painted lit sphere (PNG), "
                                 "or a painting over a frame (with its "
                                 "normal map below)")
        exemplar_normals: StringProperty(
            name="Exemplar normals", subtype="FILE_PATH", default="",
            description="the exemplar's own normal map (e.g. "
                        "paint_0012_normals.png from Export frame for "
                        "painting); empty: the exemplar is a lit sphere")
        mode: EnumProperty(
            name="Mode", default="multilayer",
            items=[("multilayer", "Multi-layer", "base + detail patches (the paper)"),
                   ("litsphere", "Lit-Sphere", "the exemplar at L(n)"),
                   ("styleblit", "StyleBlit", "chunks copied 1:1")])
        k: IntProperty(name="k", default=200, min=1, max=4096,
                       description="k-means clusters of the detail transfer")
        alpha: FloatProperty(name="α", default=1.5, min=0.0, max=64.0,
                             description="patch scale of the detail transfer")
        sigma: FloatProperty(name="σ", default=0.03, min=0.0, max=1.0,
                             precision=3,
                             description="base/detail blur, fraction of exemplar width")
        theta_start: FloatProperty(name="θ start", default=0.0, min=-180, max=180)
        theta_end: FloatProperty(name="θ end", default=0.0, min=-180, max=180)
        phi_start: FloatProperty(name="φ start", default=-30.0, min=-180, max=180)
        phi_end: FloatProperty(name="φ end", default=30.0, min=-180, max=180)
        samples: IntProperty(name="Samples", default=16, min=1, max=4096,
                             description="samples of the normal pass")
        engine: EnumProperty(
            name="Passes with", default="cycles",
            items=[("cycles", "Cycles", "render the passes with Cycles"),
                   ("eevee", "Eevee", "render the passes with Eevee "
                    "(fast on a GPU; no Position pass)"),
                   ("scene", "Scene's engine", "the scene's engine if it "
                    "is Cycles or Eevee, else Cycles")],
            description="render engine of the passes litblit reads")
        surface: EnumProperty(
            name="Surface", default="rest",
            items=[("rest", "Rest", "each mesh's undeformed (Generated) "
                    "coordinates: patches stay on the skin while it bends "
                    "(with Eevee: screen clusters)"),
                   ("uv", "UV", "the active UV map"),
                   ("world", "World", "Blender's Position pass (Cycles)"),
                   ("screen", "Screen", "no surface coordinates: clusters "
                    "of the frame's normals and pixels")],
            description="the surface coordinates the detail patches follow "
                        "(objects without a mesh: screen, with a warning)")
        sampling: EnumProperty(
            name="Sampling", default="AUTO",
            items=[("AUTO", "Auto", "Linear when the patches follow the "
                    "mesh (Rest, UV), else Closest"),
                   ("linear", "Linear", "bilinear exemplar lookups: "
                    "strokes on a moving surface do not shimmer"),
                   ("closest", "Closest", "nearest exemplar lookups: the "
                    "crispest strokes")],
            description="how the exemplar is looked up")
        out_dir: StringProperty(
            name="Output", subtype="DIR_PATH", default="",
            description="folder of the frames (empty: the scene's output folder)")
        light: PointerProperty(
            name="Light from", type=bpy.types.Object,
            poll=lambda self, ob: ob.type == "LIGHT",
            description="a lamp whose direction, frame by frame, sets the "
                        "lighting (one keyframe per frame, replacing the "
                        "θ/φ sweep); empty: the sweep")
        job_file: StringProperty(
            name="Extra job", subtype="FILE_PATH", default="",
            description="optional partial job document (JSON) whose keys "
                        "override the settings above")
        # the result back in Blender (issue 26)
        load_into: EnumProperty(
            name="Load into", options={"ENUM_FLAG"}, default=set(),
            items=[("VSE", "Sequencer", "an image strip of the frames in the "
                    "scene's sequencer, at the rendered frames"),
                   ("COMPOSITOR", "Compositor", "an Image node of the frames "
                    "in the scene's compositor")],
            description="where the frames' image sequence goes besides the "
                        "image datablock (none selected: the datablock only)")
        animation: StringProperty(
            name="Animation", subtype="FILE_PATH", default="",
            description="also make this .webp, .mp4, .webm or .gif of the "
                        "frames (empty: none)")

    def _ui_out(context):
        """The panel's output folder, absolute."""
        st = context.scene.litblit
        out = st.out_dir or os.path.dirname(context.scene.render.filepath) or "//"
        out = bpy.path.abspath(out)
        if not out or out.startswith("//"):
            raise LitblitError("save the .blend first or choose an output "
                               "folder (a relative path needs a saved file)")
        return out

    def _ui_options(context):
        st = context.scene.litblit
        partial = {"mode": st.mode,
                   "params": {"sigma": round(st.sigma, 6)},
                   "lighting": {"theta": [st.theta_start, st.theta_end],
                                "phi": [st.phi_start, st.phi_end]}}
        if st.light is not None:
            del partial["lighting"]      # --light's keyframes instead
        if st.mode == "multilayer":
            partial["params"]["k"] = st.k
            partial["params"]["alpha"] = round(st.alpha, 6)
        if st.job_file:
            path = bpy.path.abspath(st.job_file)
            try:
                with open(path) as f:
                    extra = json.load(f)
            except (OSError, ValueError) as e:
                raise LitblitError("extra job %s: %s" % (path, e))
            if not isinstance(extra, dict):
                raise LitblitError("extra job %s: not a JSON object" % path)
            partial = deep_merge(partial, extra)
        if not st.exemplar:
            raise LitblitError("choose an exemplar (a PNG of a painted lit sphere)")
        out = _ui_out(context)
        server = st.server_url if st.backend == "SERVER" else None
        token = (getattr(context.window_manager, "litblit_token", "")
                 or os.environ.get("LITBLIT_TOKEN"))
        return {"exemplar": bpy.path.abspath(st.exemplar), "out": out,
                "exemplar_normals": (bpy.path.abspath(st.exemplar_normals)
                                     if st.exemplar_normals else None),
                "server": server, "token": token,
                "litblit": bpy.path.abspath(st.litblit_path) if st.litblit_path else None,
                "job": partial, "samples": st.samples, "engine": st.engine,
                # rest is the default, which Eevee turns into screen
                "surface": None if st.surface == "rest" else st.surface,
                "sampling": None if st.sampling == "AUTO" else st.sampling,
                "light": st.light.name if st.light is not None else None,
                "view_layer": context.view_layer.name,
                "animation": _ui_animation(st)}

    def _ui_animation(st):
        """The panel's Animation file, absolute, its extension checked."""
        if not st.animation:
            return None
        path = bpy.path.abspath(st.animation)
        animation_format(path, "Animation")
        if path.startswith("//") or not os.path.isabs(path):
            raise LitblitError("Animation %s: save the .blend first or give "
                               "an absolute path" % path)
        return path

    def _ui_load(context, run):
        """After the panel's render: the datablock, the strip, the node."""
        try:
            load_results(context.scene, run,
                         [x.lower() for x in context.scene.litblit.load_into],
                         log=lambda m: print("litblit:", m))
        except RuntimeError as e:
            raise LitblitError("loading the frames into Blender: %s" % e)

    class LITBLIT_OT_render(bpy.types.Operator):
        """Render the frame range's normals and stylise them with litblit"""
        bl_idname = "render.litblit"
        bl_label = "Render with litblit"
        bl_options = {"REGISTER"}

        _timer = None
        _run = None
        _thread = None
        _error = None

        def execute(self, context):
            # scripts and background mode: the whole run, blocking
            msgs = []
            try:
                run = run_sync(context.scene, _ui_options(context),
                               log=lambda m: (msgs.append(m), print("litblit:", m)))
                _ui_load(context, run)
            except LitblitError as e:
                self.report({"ERROR"}, "litblit: %s" % e)
                return {"CANCELLED"}
            for w in run.warnings:
                self.report({"WARNING"}, "litblit: %s" % w)
            self.report({"INFO"}, "litblit: %d files in %s"
                        % (len(run.files), run.out))
            return {"FINISHED"}

        def invoke(self, context, event):
            if bpy.app.background:
                return self.execute(context)
            try:
                opts = _ui_options(context)
                opts["print_progress"] = False
                self._run = Run(context.scene, opts,
                                log=lambda m: print("litblit:", m))
            except LitblitError as e:
                if self._run is not None:
                    self._run.restore()
                self.report({"ERROR"}, "litblit: %s" % e)
                return {"CANCELLED"}
            UI_LOG["status"], UI_LOG["result"] = [], None
            wm = context.window_manager
            wm.progress_begin(0, 100)
            self._timer = wm.event_timer_add(0.1, window=context.window)
            wm.modal_handler_add(self)
            self._status(context, "litblit: rendering the passes (Esc cancels)")
            return {"RUNNING_MODAL"}

        def _status(self, context, text):
            if not UI_LOG["status"] or UI_LOG["status"][-1] != text:
                UI_LOG["status"].append(text)
            if context.workspace is not None:
                context.workspace.status_text_set(text)
            if context.area is not None:
                context.area.tag_redraw()

        def _finish(self, context, kind, text):
            run = self._run
            run.restore()
            wm = context.window_manager
            if self._timer is not None:
                wm.event_timer_remove(self._timer)
                self._timer = None
            wm.progress_end()
            if context.workspace is not None:
                context.workspace.status_text_set(None)
            if kind != "ERROR":
                for w in run.warnings:
                    self.report({"WARNING"}, "litblit: %s" % w)
            self.report({kind}, text)
            UI_LOG["result"] = (kind, text)
            run.cleanup()
            return {"FINISHED"} if kind == "INFO" else {"CANCELLED"}

        def _work(self):
            try:
                self._run.submit()
            except Canceled as e:
                self._error = ("WARNING", "litblit: %s" % e)
            except LitblitError as e:
                self._error = ("ERROR", "litblit: %s" % e)
            except Exception as e:               # noqa: BLE001
                traceback.print_exc()
                self._error = ("ERROR", "litblit: unexpected failure: %s" % e)

        def modal(self, context, event):
            run = self._run
            if event.type == "ESC":
                request_cancel(run.cancel)
                if self._thread is None:
                    return self._finish(context, "WARNING", "litblit: canceled")
                self._status(context, "litblit: canceling...")
                return {"RUNNING_MODAL"}
            if event.type != "TIMER":
                return {"PASS_THROUGH"}
            wm = context.window_manager
            if self._thread is None:
                try:
                    more = run.step()
                except LitblitError as e:
                    return self._finish(context, "ERROR", "litblit: %s" % e)
                except Exception as e:           # noqa: BLE001
                    traceback.print_exc()
                    return self._finish(context, "ERROR", "litblit: %s" % e)
                n = len(run.frames)
                wm.progress_update(int(50 * run.index / max(1, n)))
                self._status(context, "litblit: %s" % run.message)
                if not more:
                    run.restore()
                    try:
                        run.make_job()
                    except LitblitError as e:
                        return self._finish(context, "ERROR", "litblit: %s" % e)
                    self._thread = threading.Thread(target=self._work, daemon=True)
                    self._thread.start()
                    self._status(context, "litblit: submitting the job to %s"
                                 % (run.opts.get("server") or "local litblit"))
                return {"RUNNING_MODAL"}
            if self._thread.is_alive():
                frac = run.done / max(1, run.total)
                wm.progress_update(50 + int(50 * frac))
                where = run.opts.get("server") or "local litblit"
                self._status(context, "litblit (%s): %d/%d frames%s" % (
                    where, run.done, run.total,
                    "" if not run.message.startswith("uploading")
                    else " - " + run.message))
                return {"RUNNING_MODAL"}
            if self._error is not None:
                return self._finish(context, *self._error)
            try:
                _ui_load(context, run)
            except LitblitError as e:
                return self._finish(context, "ERROR", "litblit: %s" % e)
            return self._finish(context, "INFO", "litblit: %d files in %s"
                                % (len(run.files), run.out))

        def cancel(self, context):
            if self._run is not None:
                request_cancel(self._run.cancel)
                self._run.restore()

    class LITBLIT_OT_paint_export(bpy.types.Operator):
        """Render the current frame's beauty and view-space normals into the
        output folder (paint_FFFF.png, paint_FFFF_normals.png), to paint
        over; the painting and that normal map are then the exemplar"""
        bl_idname = "render.litblit_paint_export"
        bl_label = "Export frame for painting"
        bl_options = {"REGISTER"}

        def execute(self, context):
            sc = context.scene
            log = lambda m: print("litblit:", m)     # noqa: E731
            try:
                engine, samples = pass_engine(sc, sc.litblit.engine,
                                              sc.litblit.samples, log)
                files = export_paint_frame(
                    sc, sc.frame_current, _ui_out(context),
                    samples, context.view_layer.name,
                    log=log, engine=engine)
            except LitblitError as e:
                self.report({"ERROR"}, "litblit: %s" % e)
                return {"CANCELLED"}
            UI_LOG["result"] = ("INFO", files)
            self.report({"INFO"}, "litblit: wrote %s" % ", ".join(files))
            return {"FINISHED"}

    class LITBLIT_PT_render(bpy.types.Panel):
        bl_label = "litblit"
        bl_space_type = "PROPERTIES"
        bl_region_type = "WINDOW"
        bl_context = "render"

        def draw(self, context):
            st = context.scene.litblit
            lay = self.layout
            lay.use_property_split = True
            lay.use_property_decorate = False
            lay.prop(st, "backend", expand=True)
            if st.backend == "SERVER":
                lay.prop(st, "server_url")
                lay.prop(context.window_manager, "litblit_token")
            else:
                lay.prop(st, "litblit_path")
            lay.prop(st, "exemplar")
            lay.prop(st, "exemplar_normals")
            col = lay.column(align=True)
            col.prop(st, "mode")
            if st.mode == "multilayer":
                col.prop(st, "k")
                col.prop(st, "alpha")
            col.prop(st, "sigma")
            lay.prop(st, "light")
            col = lay.column(align=True)
            col.active = st.light is None
            col.prop(st, "theta_start")
            col.prop(st, "theta_end")
            col.prop(st, "phi_start")
            col.prop(st, "phi_end")
            lay.prop(st, "samples")
            lay.prop(st, "engine")
            lay.prop(st, "surface")
            lay.prop(st, "sampling")
            lay.prop(st, "out_dir")
            lay.prop(st, "job_file")
            lay.prop(st, "load_into")
            lay.prop(st, "animation")
            lay.operator(LITBLIT_OT_paint_export.bl_idname, icon="BRUSH_DATA")
            lay.operator(LITBLIT_OT_render.bl_idname, icon="RENDER_ANIMATION")

    CLASSES = (LITBLIT_PG_settings, LITBLIT_OT_render,
               LITBLIT_OT_paint_export, LITBLIT_PT_render)


def register():
    for c in CLASSES:
        bpy.utils.register_class(c)
    bpy.types.Scene.litblit = PointerProperty(type=LITBLIT_PG_settings)
    # the token lives on the window manager: never saved in the .blend
    bpy.types.WindowManager.litblit_token = StringProperty(
        name="Token", subtype="PASSWORD", default="",
        description="bearer token of the server (not saved in the .blend; "
                    "default: $LITBLIT_TOKEN)")


def unregister():
    del bpy.types.WindowManager.litblit_token
    del bpy.types.Scene.litblit
    for c in reversed(CLASSES):
        bpy.utils.unregister_class(c)


if __name__ == "__main__" and bpy is not None:
    _argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    if _argv or bpy.app.background:
        sys.exit(main(_argv))
    register()      # blender SCENE.blend --python litblit_blender.py: the UI
