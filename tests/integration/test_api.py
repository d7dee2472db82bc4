#!/usr/bin/env python3
"""Integration test of litblitd: the real daemon on a loopback port with a
temporary state dir, driven over HTTP (issue 3, "Tests"). Run by `make check`
with $LITBLITD (the daemon), $LITBLIT (the CLI, which makes the test data and
the reference renders) and $top_srcdir. Exit 0 when every check passed, 1
when one failed, 77 (skip) only when there is no daemon binary to test.

Each check prints "ok - WHAT" or "not ok - WHAT: DETAIL"; the last line is
"N passed, M failed". Python 3 standard library only.
"""

import hashlib
import io
import json
import math
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
import traceback
import zipfile

sys.dont_write_bytecode = True  # nothing written into the source tree
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import lbtest as lt  # noqa: E402

R = lt.Report()
JOB_ID = re.compile(r"[0-9a-f]{32}")
RFC3339 = re.compile(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d(\.\d+)?"
                     r"(Z|[+-]\d\d:\d\d)")
FINAL = ("succeeded", "failed", "canceled")

# Per-frame work that makes a 96-128 px frame take tens of milliseconds
# (posterize runs a k-means per frame), so jobs can be caught mid-way.
SLOW = {"edits": {"posterize": 256,
                  "local": [{"x": 0.4, "y": 0.6, "radius": 0.1,
                             "strength": 1.5}]}}


def sha(data):
    return "sha256:" + hashlib.sha256(data).hexdigest()


def layer_file(layer, i):
    """The CLI's (and the state dir's) name of frame i's layer."""
    return "%s_%04d.png" % ("frame" if layer == "final" else layer, i)


def frame_path(jid, i, layer=None):
    p = "/api/v1/jobs/%s/frames/%d.png" % (jid, i)
    return p + ("?layer=" + layer if layer else "")


def merged(*docs):
    out = {}
    for d in docs:
        out.update(d)
    return out


def expect_error(r, status, code, what, field=None, msg_re=None):
    """Check that r is a JSON error with exactly `status` and error.code
    `code` (what the daemon answers, one of doc/openapi.yaml's
    ErrorCode), an error.message, error.field == field when given, and a
    message matching msg_re when given."""
    problems = []
    if r.status != status:
        problems.append("status %d, wanted %d" % (r.status, status))
    e = r.error()
    if e is None:
        problems.append("no JSON {\"error\": {...}} body")
    else:
        if e.get("code") != code:
            problems.append("error.code %r, wanted %r" % (e.get("code"),
                                                         code))
        if not isinstance(e.get("message"), str) or not e.get("message"):
            problems.append("error.message missing")
        if field is not None and e.get("field") != field:
            problems.append("error.field %r, wanted %r" % (e.get("field"),
                                                          field))
        if msg_re and not re.search(msg_re, e.get("message") or "", re.I):
            problems.append("message %r does not match /%s/"
                            % (e.get("message"), msg_re))
    ct = r.header("Content-Type", "")
    if e is not None and not ct.startswith("application/json"):
        problems.append("Content-Type %r" % ct)
    R.check(not problems, what, "; ".join(problems) + " -- %r" % r)
    return not problems


def find_default(info, key):
    """Find the default of parameter `key` ("params.k") in /api/v1/info,
    whether defaults are flat ({"params.k": 200}), nested ({"params":
    {"k": 200}}) or a table ([{"key": "params.k", "default": 200}])."""
    head, _, leaf = key.rpartition(".")

    def walk(o):
        if isinstance(o, dict):
            if key in o:
                v = o[key]
                return v.get("default") if isinstance(v, dict) else v
            if o.get("key") == key and "default" in o:
                return o["default"]
            if head and isinstance(o.get(head), dict) and leaf in o[head]:
                v = o[head][leaf]
                return v.get("default") if isinstance(v, dict) else v
            for v in o.values():
                got = walk(v)
                if got is not None:
                    return got
        elif isinstance(o, list):
            for v in o:
                got = walk(v)
                if got is not None:
                    return got
        return None

    return walk(info.get("defaults", info))


class Suite:
    def __init__(self, exe, cli, tmp):
        self.exe = exe
        self.cli = cli
        self.tmp = tmp
        self.logs = []
        self.main = None

    # --- helpers ---------------------------------------------------------

    def path(self, *p):
        return os.path.join(self.tmp, *p)

    def daemon(self, name, workers=2, config=None, extra=()):
        d = lt.Daemon(self.exe, self.path("state-" + name),
                      self.path(name + ".log"), workers=workers,
                      config=config, extra=extra)
        self.logs.append(d)
        return d

    def write(self, name, text):
        p = self.path(name)
        with open(p, "w") as f:
            f.write(text)
        return p

    def run_cli(self, *args, timeout=60):
        p = subprocess.run([self.cli] + list(args), capture_output=True,
                           timeout=timeout * lt.SLOW)
        if p.returncode != 0:
            raise lt.DaemonError("litblit %s: exit %d\n%s" % (
                " ".join(args), p.returncode,
                p.stderr.decode("utf-8", "replace")))
        return p

    def cli_render(self, doc, name, layers=("final",)):
        """Render `doc` (a job document with file paths relative to the
        96 px input folder, or absolute) with the CLI; returns
        {(layer, i): bytes}."""
        job = os.path.join(self.in96, name + ".json")
        with open(job, "w") as f:
            json.dump(doc, f)
        out = self.path("cli-" + name)
        self.run_cli("render", job, "-o", out, "--layers", ",".join(layers),
                     "--progress", "none")
        frames = {}
        for fn in os.listdir(out):
            m = re.fullmatch(r"([a-z]+)_(\d{4})\.png", fn)
            if m:
                layer = "final" if m.group(1) == "frame" else m.group(1)
                with open(os.path.join(out, fn), "rb") as f:
                    frames[(layer, int(m.group(2)))] = f.read()
        return frames

    def fetch_frames(self, d, jid, n, layers=("final",)):
        """GET every frame's layers; returns ({(layer, i): bytes},
        problems)."""
        got, problems = {}, []
        for i in range(n):
            for layer in layers:
                r = d.request("GET", frame_path(jid, i,
                                                None if layer == "final"
                                                else layer))
                if r.status != 200:
                    problems.append("%s %d: %r" % (layer, i, r))
                else:
                    got[(layer, i)] = r.body
        return got, problems

    def compare(self, what, got, want):
        diff = [k for k in sorted(want) if got.get(k) != want[k]]
        extra = [k for k in got if k not in want]
        R.check(want and not diff and not extra, what,
                "%d of %d differ (first %r), %d unexpected, %d reference"
                % (len(diff), len(want), diff[:3], len(extra), len(want)))

    def section(self, name, fn):
        """Run one group of checks; an exception is one failed check. The
        main daemon is restarted when a section left it dead."""
        t0 = time.monotonic()
        try:
            fn()
        except Exception as e:  # noqa: BLE001 - report and go on
            R.fail(name, "%s: %s\n%s" % (type(e).__name__, e,
                                         traceback.format_exc(limit=3)))
        lt.note("%s: %.1f s" % (name, time.monotonic() - t0))
        if self.main is not None and not self.main.alive():
            R.fail("daemon still running after " + name,
                   "exit %s\n%s" % (self.main.proc.returncode,
                                    self.main.log_tail()))
            try:
                self.main.start()
            except lt.DaemonError as e:
                R.fail("restart of the daemon", e)

    # --- the run ---------------------------------------------------------

    def run(self):
        self.in96 = self.path("in96")
        self.in128 = self.path("in128")
        self.run_cli("sample", "-o", self.in96, "--size", "96",
                     "--frames", "2")
        self.run_cli("sample", "-o", self.in128, "--size", "128")

        def rd(folder, name):
            with open(os.path.join(folder, name), "rb") as f:
                return f.read()

        self.ex = rd(self.in96, "exemplar.png")
        self.nm = rd(self.in96, "normals.png")
        self.seq = [rd(self.in96, "normals_000.png"),
                    rd(self.in96, "normals_001.png")]
        self.ex128 = rd(self.in128, "exemplar.png")
        self.nm128 = rd(self.in128, "normals.png")

        # the long job (2000 frames of posterize 256 with a local edit,
        # minutes of CPU) is over the default max_job_cost (issue 23.5)
        # stop_timeout: a stage of a frame under valgrind can take over
        # the default's 8 s
        self.main = self.daemon("main", workers=2, config=self.write(
            "main.conf", "max_job_cost = 20000\nstop_timeout = %d\n"
            % max(10, int(10 * lt.SLOW))))
        secs = self.main.start()
        lt.note("main daemon on 127.0.0.1:%d, ready in %.2f s"
                % (self.main.port, secs))

        self.section("readyz", self.t_readyz)
        self.section("API round trip", self.t_roundtrip)
        self.section("SSE events", self.t_sse)
        self.section("multipart submit", self.t_multipart)
        self.section("OpenEXR inputs", self.t_exr)
        self.section("metrics and info", self.t_metrics_info)
        self.section("bad inputs", self.t_bad_inputs)
        self.section("more edge cases", self.t_edges)
        self.section("upload limit", self.t_upload_limit)
        self.section("auth", self.t_auth)
        self.section("listen beyond loopback", self.t_refuse_open)
        self.section("long job", self.t_long_start)
        self.section("load test", self.t_load)
        self.section("while a job runs", self.t_while_running)
        self.section("cancel and delete", self.t_cancel_delete)
        self.section("kill -9 and restart", self.t_kill9)
        self.section("SIGTERM and restart", self.t_sigterm)

    # --- 0. readiness ----------------------------------------------------

    def t_readyz(self):
        r = self.main.request("GET", "/readyz")
        R.check(r.status == 200, "GET /readyz 200", r)

    # --- 1./2. the round trip, and frames identical to the CLI's ---------

    def t_roundtrip(self):
        d = self.main
        ex_id = sha(self.ex)
        r = d.upload(self.ex)
        R.check(r.status == 201, "POST /api/v1/assets of a new PNG: 201", r)
        doc = r.try_json() or {}
        R.check(doc.get("id") == ex_id,
                "asset id is sha256:<hex> of the bytes",
                "got %r, want %s" % (doc.get("id"), ex_id))
        want = {"width": 96, "height": 96, "channels": 4, "bit_depth": 8,
                "bytes": len(self.ex)}
        got = {k: doc.get(k) for k in want}
        R.check(got == want, "asset width/height/channels/bit_depth/bytes",
                "got %r, want %r" % (got, want))
        r = d.upload(self.ex)
        R.check(r.status == 200 and (r.try_json() or {}).get("id") == ex_id,
                "POST of the same bytes again: 200, same id", r)
        r = d.upload(self.nm)
        nm_id = sha(self.nm)
        doc = r.try_json() or {}
        R.check(r.status in (200, 201) and doc.get("id") == nm_id and
                (doc.get("width"), doc.get("height"), doc.get("channels"),
                 doc.get("bit_depth")) == (96, 96, 4, 16),
                "upload of the 16-bit RGBA normal map", r)

        r = d.request("HEAD", "/api/v1/assets/" + ex_id)
        R.check(r.status == 200 and r.body == b"",
                "HEAD /api/v1/assets/{id} of a stored asset: 200", r)
        cl = r.header("Content-Length")
        if cl is not None:
            R.check(cl == str(len(self.ex)),
                    "HEAD Content-Length is the asset's size", cl)
        missing = "sha256:" + "0" * 64
        r = d.request("HEAD", "/api/v1/assets/" + missing)
        R.check(r.status == 404, "HEAD of an absent asset: 404", r)
        r = d.request("GET", "/api/v1/assets/" + ex_id)
        R.check(r.status == 200 and r.body == self.ex and
                r.header("Content-Type", "").startswith("image/png"),
                "GET /api/v1/assets/{id}: image/png, the bytes uploaded",
                "%d, %d bytes, %s" % (r.status, len(r.body),
                                      r.header("Content-Type")))
        expect_error(d.request("GET", "/api/v1/assets/" + missing), 404,
                     "no_such_asset", "GET of an absent asset: 404 JSON error")

        # the job
        layers = ["final", "base", "clusters", "labels"]
        job = {"name": "roundtrip", "exemplar": ex_id, "normals": nm_id,
               "frames": 4, "lighting": {"phi": [-20, 20]},
               "params": {"k": 64}, "layers": layers}
        r = d.request("POST", "/api/v1/jobs", body=job)
        if not R.check(r.status == 202, "POST /api/v1/jobs (JSON): 202", r):
            return
        st = r.json()
        jid = st.get("id", "")
        self.rt_id = jid
        R.check(JOB_ID.fullmatch(jid), "job id is 32 lowercase hex", jid)
        loc = r.header("Location", "")
        R.check(loc == "/api/v1/jobs/" + jid or
                loc.endswith("/api/v1/jobs/" + jid),
                "Location: /api/v1/jobs/{id}", loc)
        fields = ["id", "name", "status", "progress", "created_at",
                  "started_at", "finished_at", "error", "spec", "frames"]
        R.check(all(f in st for f in fields) and st["name"] == "roundtrip"
                and st["status"] in ("queued", "running", "succeeded")
                and st["progress"].get("total") == 4,
                "202 body is the status document",
                "missing %r; %r" % ([f for f in fields if f not in st], st))

        st = d.wait_job(jid, timeout=30)
        p = st["progress"]
        R.check(p.get("done") == p.get("total") == 4,
                "succeeded with progress done == total", p)
        want_frames = [{"index": i, "url": frame_path(jid, i)}
                       for i in range(4)]
        got_frames = [{"index": f.get("index"), "url": f.get("url")}
                      for f in st.get("frames", [])]
        R.check(got_frames == want_frames, "frames list: index and url",
                got_frames)
        times = [st.get(k) for k in ("created_at", "started_at",
                                     "finished_at")]
        R.check(all(isinstance(t, str) and RFC3339.fullmatch(t)
                    for t in times) and times == sorted(times)
                and st.get("error") is None,
                "created_at <= started_at <= finished_at (RFC 3339), "
                "error null", "%r, error %r" % (times, st.get("error")))
        spec = st.get("spec") or {}
        sp = spec.get("params") or {}
        norms = spec.get("normals")
        R.check(spec.get("exemplar") == ex_id and
                norms in (nm_id, [nm_id]) and sp.get("k") == 64 and
                sp.get("wp") == 4 and abs(sp.get("sigma", 0) - 0.03) < 1e-9
                and sorted(spec.get("layers", [])) == sorted(layers)
                and spec.get("frames") == 4,
                "spec has the asset ids and the defaults applied", spec)

        # frames: ETag, 304, layers
        frames, problems = {}, []
        for i in range(4):
            r = d.request("GET", frame_path(jid, i))
            info = lt.png_info(r.body)
            if r.status != 200 or not info or info[:2] != (96, 96):
                problems.append("frame %d: %r" % (i, r))
                continue
            if not r.header("Content-Type", "").startswith("image/png"):
                problems.append("frame %d Content-Type %r"
                                % (i, r.header("Content-Type")))
            if not r.header("Cache-Control"):
                problems.append("frame %d: no Cache-Control" % i)
            frames[("final", i)] = r.body
            etag = r.header("ETag")
            if not etag:
                problems.append("frame %d: no ETag" % i)
                continue
            r2 = d.request("GET", frame_path(jid, i),
                           headers={"If-None-Match": etag})
            if r2.status != 304 or r2.body:
                problems.append("frame %d If-None-Match: %r" % (i, r2))
        R.check(not problems, "GET each frame: PNG, ETag, Cache-Control; "
                "If-None-Match -> 304", "; ".join(problems))

        more, problems = self.fetch_frames(d, jid, 4, layers[1:])
        frames.update(more)
        R.check(not problems and all(
            more[(l, i)] != frames[("final", i)]
            for l in layers[1:] for i in range(4)),
            "?layer= of each requested layer: its own PNG", problems)
        r = d.request("GET", frame_path(jid, 0, "final"))
        R.check(r.status == 200 and r.body == frames[("final", 0)],
                "?layer=final is the frame", r)
        expect_error(d.request("GET", frame_path(jid, 0, "guidance")), 404,
                     "layer_not_rendered",
                     "?layer= of a layer the job did not request: 404")
        expect_error(d.request("GET", frame_path(jid, 0, "bogus")),
                     400, "bad_parameter", "?layer= of an unknown layer: 400")
        self.rt_frames = frames

        # the same job through the CLI
        cli_doc = dict(job, exemplar="exemplar.png", normals="normals.png")
        ref = self.cli_render(cli_doc, "roundtrip", layers)
        self.compare("frames and layers identical to `litblit render` of "
                     "the same job", frames, ref)

        # the list
        jid2 = d.submit({"name": "second", "exemplar": ex_id,
                         "normals": nm_id, "frames": 1})
        d.wait_job(jid2)
        lst = d.get_json("/api/v1/jobs").get("jobs", [])
        ids = [j.get("id") for j in lst]
        R.check(jid in ids and jid2 in ids and
                ids.index(jid2) < ids.index(jid) and
                all("spec" not in j for j in lst),
                "GET /api/v1/jobs lists both, newest first, without spec",
                ids)
        lst = d.get_json("/api/v1/jobs?status=succeeded").get("jobs", [])
        R.check(lst and all(j.get("status") == "succeeded" for j in lst) and
                {jid, jid2} <= {j.get("id") for j in lst},
                "?status=succeeded", [(j.get("id"), j.get("status"))
                                      for j in lst])
        lst = d.get_json("/api/v1/jobs?status=running").get("jobs", [])
        R.check(not ({jid, jid2} & {j.get("id") for j in lst}),
                "?status=running leaves out succeeded jobs", lst)
        lst = d.get_json("/api/v1/jobs?limit=1").get("jobs", [])
        R.check(len(lst) == 1 and lst[0].get("id") == jid2,
                "?limit=1: the newest job only", lst)
        expect_error(d.request("GET", "/api/v1/jobs?status=bogus"),
                     400, "bad_parameter",
                     "?status= of an unknown status: 400")

        # frames.zip
        r = d.request("GET", "/api/v1/jobs/%s/frames.zip" % jid)
        R.check(r.status == 200 and "zip" in r.header("Content-Type", ""),
                "GET frames.zip: 200 application/zip",
                "%r %s" % (r, r.header("Content-Type")))
        try:
            z = zipfile.ZipFile(io.BytesIO(r.body))
            bad = z.testzip()
            entries = {os.path.basename(n): z.read(n) for n in z.namelist()
                       if not n.endswith("/")}
        except zipfile.BadZipFile as e:
            R.fail("frames.zip opens with zipfile", e)
            return
        R.check(bad is None, "frames.zip CRCs", bad)
        want = {layer_file(l, i): b for (l, i), b in frames.items()}
        self.compare("frames.zip entries equal the frames byte for byte",
                     entries, want)
        jdir = os.path.join(d.state_dir, "jobs", jid)
        on_disk = {}
        for fn in os.listdir(jdir):
            if fn.endswith(".png"):
                with open(os.path.join(jdir, fn), "rb") as f:
                    on_disk[fn] = f.read()
        self.compare("state dir holds the same frame files", on_disk, want)

    # --- 3. Server-Sent Events ---------------------------------------------

    def t_sse(self):
        d = self.main
        n = 8
        jid = d.submit(merged({"name": "sse", "exemplar": sha(self.ex),
                               "normals": sha(self.nm), "frames": n}, SLOW))
        path = "/api/v1/jobs/%s/events" % jid
        r, events, comments = lt.sse_read(d, path, timeout=30)
        R.check(r.status == 200 and
                r.header("Content-Type", "").startswith("text/event-stream"),
                "GET .../events: 200 text/event-stream",
                "%r %s" % (r, r.header("Content-Type")))
        if not events:
            R.fail("event stream has events", "none")
            return
        lt.note("%d events, %d comments" % (len(events), comments))
        try:
            ids = [int(e["id"]) for e in events]
        except (TypeError, ValueError):
            R.fail("every event has a numeric id",
                   [e.get("id") for e in events])
            return
        R.check(ids[0] == 1 and all(a < b for a, b in zip(ids, ids[1:])),
                "event ids increase from 1", ids)
        kinds = [e["event"] for e in events]
        R.check(set(kinds) <= {"progress", "frame", "done"},
                "events are progress/frame/done", sorted(set(kinds)))
        prog = [e["data"] for e in events if e["event"] == "progress"]
        dones = [p.get("done") for p in prog if isinstance(p, dict)]
        R.check(prog and len(dones) == len(prog) and
                all(isinstance(x, int) for x in dones) and
                dones == sorted(dones) and dones[-1] == n and
                all(p.get("total") == n for p in prog),
                "progress done non-decreasing up to total", prog)
        fr = [e["data"] for e in events if e["event"] == "frame"]
        idx = sorted(f.get("index") for f in fr if isinstance(f, dict))
        R.check(idx == list(range(n)) and all(
            f.get("url") == frame_path(jid, f.get("index")) for f in fr),
            "one frame event per frame, with its url", fr)
        last = events[-1]
        R.check(last["event"] == "done" and kinds.count("done") == 1 and
                isinstance(last["data"], dict) and
                last["data"].get("status") == "succeeded",
                "last event is done with status succeeded", last)
        st = d.job(jid)
        R.check(st["status"] == "succeeded", "job succeeded after done",
                st["status"])

        k = ids[len(ids) // 2]
        r, ev2, _ = lt.sse_read(d, path, headers={"Last-Event-ID": str(k)},
                                timeout=15)
        want = [e for e in events if int(e["id"]) > k]
        R.check(r.status == 200 and ev2 == want,
                "Last-Event-ID: %d replays only the events after it" % k,
                "got ids %r, want %r" % ([e["id"] for e in ev2],
                                         [e["id"] for e in want]))
        r, _, _ = lt.sse_read(d, "/api/v1/jobs/%s/events" % ("0" * 32),
                                timeout=5)
        R.check(r.status == 404, "events of an unknown job: 404", r)

    # --- 4. multipart -------------------------------------------------------

    def t_multipart(self):
        d = self.main
        jobdoc = {"name": "multipart", "frames": 2}
        ctype, body = lt.multipart([
            ("job", None, "application/json", json.dumps(jobdoc).encode()),
            ("exemplar", "exemplar.png", "image/png", self.ex),
            ("normal", "normals_000.png", "image/png", self.seq[0]),
            ("normal", "normals_001.png", "image/png", self.seq[1]),
        ])
        r = d.request("POST", "/api/v1/jobs", body=body,
                      headers={"Content-Type": ctype})
        if not R.check(r.status == 202, "multipart/form-data submit: 202",
                       r):
            return
        jid = r.json()["id"]
        R.check(r.header("Location", "").endswith("/api/v1/jobs/" + jid),
                "multipart submit: Location", r.header("Location"))
        st = d.wait_job(jid, timeout=30)
        spec = st.get("spec") or {}
        R.check(spec.get("exemplar") == sha(self.ex) and
                spec.get("normals") == [sha(s) for s in self.seq] and
                st["progress"] == {"done": 2, "total": 2},
                "multipart job succeeded; its parts became assets in order",
                st)
        got, problems = self.fetch_frames(d, jid, 2)
        ref = self.cli_render({"exemplar": "exemplar.png",
                               "normals": ["normals_000.png",
                                           "normals_001.png"],
                               "frames": 2}, "multipart")
        R.check(not problems, "multipart job frames served", problems)
        self.compare("multipart sequence frames identical to the CLI's",
                     got, ref)

    # --- OpenEXR normal passes, world space, position passes ------------------

    def exrgen(self, src, out, *args):
        exe = os.environ.get("EXRGEN", "")
        p = subprocess.run([exe, os.path.join(self.in96, src),
                            os.path.join(self.in96, out)] + list(args),
                           capture_output=True, timeout=60)
        if p.returncode != 0:
            raise lt.DaemonError("exrgen %s: %s" % (out, p.stderr.decode()))
        with open(os.path.join(self.in96, out), "rb") as f:
            return f.read()

    def t_exr(self):
        d = self.main
        info = d.get_json("/api/v1/info")
        ch = info.get("choices", {})
        R.check(ch.get("guide.y", {}).get("values") == ["up", "down"] and
                ch.get("guide.space", {}).get("default") == "view" and
                ch.get("guide.projection", {}).get("flag") == "projection" and
                "guide.fov" in info.get("defaults", {}) and
                "image/x-exr" in info.get("input_types", []),
                "info: the guide's choices, guide.fov and the input types",
                {k: v for k, v in info.items() if k in ("choices",
                                                        "input_types")})
        # a camera turned 30 degrees about y and -20 about x, scaled 1.5x
        a, b = math.radians(30), math.radians(-20)
        ry = [[math.cos(a), 0, math.sin(a)], [0, 1, 0],
              [-math.sin(a), 0, math.cos(a)]]
        rx = [[1, 0, 0], [0, math.cos(b), -math.sin(b)],
              [0, math.sin(b), math.cos(b)]]
        rot = [[sum(ry[i][k] * rx[k][j] for k in range(3)) for j in range(3)]
               for i in range(3)]
        cam = [[1.5 * rot[i][0], 1.5 * rot[i][1], 1.5 * rot[i][2],
                (4, -2, 7)[i]] for i in range(3)] + [[0, 0, 0, 1]]
        with open(os.path.join(self.in96, "cam.json"), "w") as f:
            json.dump(cam, f)
        camf = os.path.join(self.in96, "cam.json")
        world = self.exrgen("normals.png", "world.exr", "--camera", camf,
                            "--half")
        seq = [self.exrgen("normals_%03d.png" % i, "world_%d.exr" % i,
                           "--camera", camf, "--position", "--tiled")
               for i in range(2)]
        dx = self.exrgen("normals.png", "dx.exr", "--flip-y")

        r = d.request("POST", "/api/v1/assets", body=world,
                      headers={"Content-Type": "image/x-exr"})
        doc = r.try_json() or {}
        R.check(r.status == 201 and doc.get("id") == sha(world) and
                doc.get("type") == "image/x-exr" and doc.get("width") == 96
                and doc.get("channels") == 8 and doc.get("bit_depth") == 32,
                "upload of a multilayer EXR (image/x-exr): 201, its size, "
                "type, channels and widest channel (Depth.Z: 32-bit float)",
                r)
        r = d.request("POST", "/api/v1/assets", body=world,
                      headers={"Content-Type": "application/octet-stream"})
        R.check(r.status == 200 and (r.try_json() or {}).get("id") ==
                sha(world), "the same EXR as application/octet-stream: "
                "sniffed, 200 (already stored)", r)
        r = d.request("GET", "/api/v1/assets/" + sha(world))
        R.check(r.status == 200 and r.body == world and
                r.header("Content-Type") == "image/x-exr",
                "GET of an EXR asset: its bytes, Content-Type image/x-exr",
                "%d %s" % (r.status, r.header("Content-Type")))
        expect_error(d.request("POST", "/api/v1/assets", body=world,
                               headers={"Content-Type": "image/png"}),
                     400, "bad_png",
                     "an EXR sent as image/png: 400 naming both",
                     msg_re="OpenEXR file.*image/png")
        expect_error(d.request("POST", "/api/v1/assets", body=world[:-300],
                               headers={"Content-Type": "image/x-exr"}),
                     400, "bad_exr", "a truncated EXR: 400", msg_re="OpenEXR")

        guide = {"space": "world", "camera": cam}
        jid = d.submit({"exemplar": d.upload_id(self.ex),
                        "normals": sha(world), "frames": 3, "guide": guide,
                        "layers": ["final", "guidance"]})
        st = d.wait_job(jid, timeout=60)
        R.check(st.get("warnings") == [] and
                st["spec"]["guide"]["space"] == "world",
                "a world-space EXR job with its camera succeeded, no "
                "warnings", st)
        got, problems = self.fetch_frames(d, jid, 3, ("final", "guidance"))
        ref = self.cli_render({"exemplar": "exemplar.png",
                               "normals": "world.exr", "frames": 3,
                               "guide": guide}, "exr-world",
                              ("final", "guidance"))
        R.check(not problems, "EXR job frames served", problems)
        self.compare("EXR job frames identical to the CLI's", got, ref)

        # multipart: EXR normal parts and their position passes, sniffed
        ctype, body = lt.multipart([
            ("job", None, "application/json", json.dumps(
                {"name": "exr parts", "guide": guide}).encode()),
            ("exemplar", "exemplar.png", "image/png", self.ex),
            ("normal", "world_0.exr", "application/octet-stream", seq[0]),
            ("normal", "world_1.exr", "application/octet-stream", seq[1]),
            ("position", "world_0.exr", "application/octet-stream", seq[0]),
            ("position", "world_1.exr", "application/octet-stream", seq[1]),
        ])
        r = d.request("POST", "/api/v1/jobs", body=body,
                      headers={"Content-Type": ctype})
        if R.check(r.status == 202, "multipart with EXR normal and position "
                   "parts: 202", r):
            pid = r.json()["id"]
            st = d.wait_job(pid, timeout=60)
            R.check(st["spec"]["guide"].get("position") ==
                    [sha(x) for x in seq] and st["progress"]["done"] == 2,
                    "its position passes are checked and carried "
                    "(guide.position)", st)
            # the clusters on the surface, in frame 0's cubes, as the CLI
            # makes them
            got, problems = self.fetch_frames(d, pid, 2)
            names = ["world_0.exr", "world_1.exr"]
            ref = self.cli_render({"exemplar": "exemplar.png", "normals": names,
                                   "guide": dict(guide, position=names)},
                                  "exr-position")
            R.check(not problems, "position job frames served", problems)
            self.compare("position job frames identical to the CLI's", got, ref)
        # a position pass that does not fit its map fails the job by name
        jid = d.submit({"exemplar": sha(self.ex), "normals": sha(world),
                        "frames": 1, "guide": dict(guide, position=sha(
                            self.ex))})
        st = d.wait_job(jid, until=("failed",), timeout=60)
        R.check("guide.position" in (st.get("error") or ""),
                "a position pass unlike its map: the job fails naming "
                "guide.position", st.get("error"))

        # a DirectX-style map: rendered, with a warning naming guide.y
        jid = d.submit({"exemplar": sha(self.ex), "normals": d.upload_id(dx),
                        "frames": 2})
        r, evs, _ = lt.sse_read(d, "/api/v1/jobs/%s/events" % jid)
        st = d.wait_job(jid, timeout=60)
        done = [e["data"] for e in evs if e["event"] == "done"]
        w = st.get("warnings") or []
        R.check(len(w) == 1 and "guide.y" in w[0] and
                done and done[-1].get("warnings") == w,
                "a map that looks DirectX-style renders with a warning "
                "naming guide.y, in the status and the done event",
                (w, done))

    # --- /metrics and /api/v1/info -------------------------------------------

    def t_metrics_info(self):
        d = self.main
        r = d.request("GET", "/metrics")
        text = r.body.decode("utf-8", "replace")
        R.check(r.status == 200 and
                r.header("Content-Type", "").startswith("text/plain"),
                "GET /metrics: 200 text/plain",
                "%d %s" % (r.status, r.header("Content-Type")))
        m = re.search(r"^litblit_frames_rendered_total(?:\{[^}]*\})?\s+"
                      r"([0-9.e+]+)\s*$", text, re.M)
        R.check(m and float(m.group(1)) >= 15,
                "metrics: litblit_frames_rendered_total counts the frames "
                "rendered so far (>= 15)", m.group(0) if m else text[:500])
        m = re.search(r'^litblit_jobs\{[^}]*status="succeeded"[^}]*\}\s+'
                      r"([0-9.e+]+)\s*$", text, re.M)
        R.check(m and float(m.group(1)) >= 4,
                'metrics: litblit_jobs{status="succeeded"} >= 4',
                m.group(0) if m else text[:500])

        m = re.search(r'^litblit_frame_render_seconds_bucket\{le="\+Inf"\}'
                      r"\s+(\S+)\s*$", text, re.M)
        c = re.search(r"^litblit_frame_render_seconds_count\s+(\S+)\s*$",
                      text, re.M)
        R.check(m and c and float(m.group(1)) == float(c.group(1)) >= 15,
                "metrics: frame render seconds histogram (+Inf == count)",
                "%s / %s" % (m and m.group(0), c and c.group(0)))
        R.check(re.search(r'^litblit_http_requests_total\{[^}]*code="200"'
                          r"[^}]*\}\s+[1-9]", text, re.M) and
                re.search(r"^litblit_queue_depth\s+\d", text, re.M) and
                re.search(r"^litblit_workers_busy\s+\d", text, re.M),
                "metrics: HTTP requests by code, queue depth, busy workers",
                text[-800:])

        r = d.request("GET", "/api/v1/info")
        info = r.try_json() if r.status == 200 else None
        if not R.check(isinstance(info, dict), "GET /api/v1/info: JSON", r):
            return
        R.check(isinstance(info.get("version"), str) and info["version"],
                "info: version", info.get("version"))
        limits = info.get("limits")
        flat = json.dumps(limits)
        R.check(isinstance(limits, dict) and limits and
                "67108864" in flat and "16777216" in flat and
                "2000" in flat,
                "info: limits (64 MiB upload, 16777216 pixels, 2000 frames)",
                limits)
        R.check(find_default(info, "params.k") == 200,
                "info: defaults with params.k = 200",
                json.dumps(info.get("defaults"))[:400])
        # every choice in one place: info.choices (no second list)
        ch = info.get("choices", {})
        want = {
            "mode": (["multilayer", "litsphere", "styleblit"], "multilayer",
                     False, "mode"),
            "params.sampling": (["nearest", "bilinear"], "nearest", False,
                                "sampling"),
            "lighting.interpolation": (["spline", "linear"], "spline", False,
                                       "interpolation"),
            "layers": (["final", "base", "detail", "clusters", "labels",
                        "guidance"], ["final"], True, "layers"),
        }
        got = {k: (ch.get(k, {}).get("values"), ch.get(k, {}).get("default"),
                   ch.get(k, {}).get("set"), ch.get(k, {}).get("flag"))
               for k in want}
        R.check(got == {k: tuple(v) for k, v in want.items()},
                "info.choices: mode, params.sampling, lighting.interpolation "
                "and layers (a set) with their values, defaults and flags",
                got)
        R.check(not {"modes", "samplings", "interpolations",
                     "layers"} & set(info),
                "info: no lists of names beside info.choices",
                sorted({"modes", "samplings", "interpolations",
                        "layers"} & set(info)))

    # --- 5. bad inputs -------------------------------------------------------

    def t_bad_inputs(self):
        d = self.main
        ex_id, nm_id = sha(self.ex), sha(self.nm)
        good = {"exemplar": ex_id, "normals": nm_id, "frames": 1}

        def post_job(doc):
            return d.request("POST", "/api/v1/jobs", body=doc,
                             headers={"Content-Type": "application/json"})

        expect_error(post_job('{\n  "exemplar": "%s",\n  "frames": \n}'
                              % ex_id), 400, "bad_json",
                     "malformed JSON: 400 naming line and column",
                     msg_re=r"line|column")
        expect_error(post_job('{"exemplar": "%s", "norm' % ex_id), 400,
                     "bad_json", "truncated JSON: 400")
        expect_error(post_job(""), 400, "bad_json", "empty job body: 400")
        expect_error(post_job("[1, 2]"), 422, "invalid_job",
                     "a JSON array as the job: 422")
        expect_error(post_job(merged(good, {"params": {"k": "x"}})), 422,
                     "invalid_job",
                     "wrong type (params.k \"x\"): 422 naming params.k",
                     field="params.k")
        expect_error(post_job(merged(good, {"bogus": 1})), 422, "invalid_job",
                     "unknown field: 422 naming it", msg_re="bogus")
        expect_error(post_job(merged(good, {"params": {"k": 0}})), 422,
                     "invalid_job",
                     "out of range (params.k 0): 422 naming params.k",
                     field="params.k")
        expect_error(post_job(merged(good, {"frames": 5000})), 422,
                     "invalid_job",
                     "frames over the daemon's limit (2000): 422",
                     msg_re="frames")
        absent = "sha256:" + "ab" * 32
        r = post_job(merged(good, {"exemplar": absent}))
        expect_error(r, 422, "unknown_asset",
                     "unknown asset id: 422 naming it",
                     msg_re=re.escape(absent) + "|exemplar")
        expect_error(post_job(merged(good, {"normals": ["../../etc/passwd"]})),
                     422, "unknown_asset",
                     "a path instead of an asset id: 422")
        expect_error(post_job(merged(good, {"exemplar": None})), 422,
                     "invalid_job", "exemplar null: 422", msg_re="exemplar")

        # uploads
        expect_error(d.upload(self.ex[:len(self.ex) // 2]), 400, "bad_png",
                     "truncated PNG upload: 400")
        expect_error(d.upload(self.ex[:20]), 400, "bad_png",
                     "PNG cut inside its header: 400")
        expect_error(d.upload(b"GIF89a" + b"\0" * 200), 400, "bad_png",
                     "non-PNG bytes sent as image/png: 400")
        r = d.request("POST", "/api/v1/assets", body=b"hello, world\n",
                      headers={"Content-Type": "text/plain"})
        expect_error(r, 415, "unsupported_media_type",
                     "non-PNG upload as text/plain: 415")
        expect_error(d.upload(b""), 400, "bad_png", "empty upload: 400")
        corrupt = bytearray(self.ex)
        corrupt[len(corrupt) // 2] ^= 0xff
        expect_error(d.upload(bytes(corrupt)), 400, "bad_png",
                     "PNG with a corrupt IDAT (bad CRC): 400")
        t0 = time.monotonic()
        bomb = lt.png_bomb()
        r = d.upload(bomb)
        secs = time.monotonic() - t0
        # 413 comes only from the header check: a decode would have been
        # refused for its allocation or its size, never with this code
        expect_error(r, 413, "too_many_pixels",
                     "decompression bomb (100000x100000 header, "
                     "%d bytes): 413" % len(bomb))
        lt.note("bomb refused after %.2f s" % secs)
        R.check(d.request("GET", "/healthz").status == 200,
                "daemon alive after the bomb")
        r = d.request("HEAD", "/api/v1/assets/" + sha(bomb))
        R.check(r.status == 404, "the bomb was not stored", r)

        # routing
        r = d.request("PUT", "/api/v1/jobs", body=b"{}",
                      headers={"Content-Type": "application/json"})
        allow = {m.strip() for m in r.header("Allow", "").split(",")}
        expect_error(r, 405, "method_not_allowed",
                     "PUT /api/v1/jobs: 405 JSON error")
        R.check({"GET", "POST"} <= allow, "405 has Allow: GET, POST",
                r.header("Allow"))
        r = d.request("DELETE", "/api/v1/assets/" + ex_id)
        expect_error(r, 405, "method_not_allowed",
                     "DELETE /api/v1/assets/{id}: 405")
        R.check("GET" in r.header("Allow", ""), "405 Allow lists GET",
                r.header("Allow"))
        expect_error(d.request("GET", "/api/v1/nothing-here"), 404,
                     "not_found", "unknown path: 404 JSON error")
        expect_error(d.request("GET", "/api/v2/jobs"), 404, "not_found",
                     "unknown API version: 404")
        expect_error(d.request("GET", "/api/v1/jobs/" + "0" * 32), 404,
                     "no_such_job", "unknown job id: 404")
        expect_error(d.request("GET", "/api/v1/jobs/not-a-job-id"), 404,
                     "no_such_job", "malformed job id: 404")
        expect_error(d.request("GET", "/api/v1/jobs/%s/frames/0.png"
                               % ("0" * 32)), 404, "no_such_job",
                     "frame of an unknown job: 404")
        expect_error(d.request("POST", "/api/v1/jobs/%s/cancel"
                               % ("0" * 32)), 404, "no_such_job",
                     "cancel of an unknown job: 404")
        expect_error(d.request("DELETE", "/api/v1/jobs/" + "0" * 32), 404,
                     "no_such_job", "DELETE of an unknown job: 404")
        rt = getattr(self, "rt_id", None)
        if rt:
            expect_error(d.request("GET", frame_path(rt, 4)), 404,
                         "no_such_frame", "frame index == frames: 404")
            expect_error(d.request("GET", frame_path(rt, 99999)), 404,
                         "no_such_frame", "frame index far out of range: 404")
            r = d.request("GET", "/api/v1/jobs/%s/frames/-1.png" % rt)
            expect_error(r, 404, "no_such_frame",
                         "negative frame index: 404")
            r = d.request("GET", "/api/v1/jobs/%s/frames/x.png" % rt)
            expect_error(r, 404, "no_such_frame",
                         "non-numeric frame index: 404")
        r = d.request("GET", "/healthz")
        R.check(r.status == 200, "GET /healthz 200 after every bad input", r)
        r = d.request("GET", "/api/v1/jobs")
        R.check(r.status == 200, "API still serving after every bad input",
                r)

    def t_edges(self):
        d = self.main
        ex_id, nm_id = sha(self.ex), sha(self.nm)
        good = {"exemplar": ex_id, "normals": nm_id, "frames": 1}

        def post_job(body, ctype="application/json"):
            return d.request("POST", "/api/v1/jobs", body=body,
                             headers={"Content-Type": ctype})

        expect_error(post_job(json.dumps(good) + " trailing"), 400, "bad_json",
                     "JSON with trailing garbage: 400")
        expect_error(post_job("[" * 100000 + "]" * 100000), 400, "bad_json",
                     "JSON nested 100000 deep: 400")
        big = json.dumps(merged(good, {"name": "x"})) + " " * (2 << 20)
        expect_error(post_job(big), 413, "too_large",
                     "a 2 MiB job document: 413")
        expect_error(post_job(json.dumps(good), "text/plain"), 415,
                     "unsupported_media_type", "job as text/plain: 415")
        expect_error(post_job(merged(good, {"normals": []})), 422,
                     "invalid_job", "normals []: 422", msg_re="normals")
        expect_error(post_job(merged(good, {"normals": [nm_id, nm_id],
                                            "frames": 3})), 422, "invalid_job",
                     "a 2-map sequence with frames 3: 422",
                     msg_re="frames|normals")
        expect_error(post_job(merged(good, {"layers": ["bogus"]})), 422,
                     "invalid_job", "unknown layer name: 422", msg_re="layers")
        expect_error(post_job(merged(good, {"mode": "cubism"})), 422,
                     "invalid_job", "unknown mode: 422", msg_re="mode")
        r = d.request("GET", "/api/v1/jobs?limit=abc")
        expect_error(r, 400, "bad_parameter", "?limit=abc: 400")

        # a name that needs escaping survives the round trip
        name = "t\u00ebst \u2713 <b>\"q\"</b>"
        jid = d.submit(merged(good, {"name": name}))
        st = d.wait_job(jid, timeout=20)
        listed = [j for j in d.get_json("/api/v1/jobs")["jobs"]
                  if j["id"] == jid]
        R.check(st["name"] == name and listed and
                listed[0]["name"] == name,
                "a non-ASCII name with quotes and markup round-trips",
                "%r / %r" % (st["name"], listed))
        expect_error(d.request("GET", "/api/v1/jobs/%s/frames.zip"
                               % ("0" * 32)), 404, "no_such_job",
                     "frames.zip of an unknown job: 404")

        # bad multipart submissions
        job = ("job", None, "application/json", b'{"frames": 1}')
        exm = ("exemplar", "exemplar.png", "image/png", self.ex)
        nrm = ("normal", "normals.png", "image/png", self.nm)
        for parts, status, code, what in (
                ([exm, nrm], 400, "bad_multipart",
                 "multipart without a job part: 400 bad_multipart"),
                ([job, nrm], 422, "invalid_job",
                 "multipart without an exemplar: 422 invalid_job"),
                ([job, exm], 422, "invalid_job",
                 "multipart without a normal: 422 invalid_job"),
                ([job, exm, ("normal", "n.png", "image/png",
                             self.nm[:len(self.nm) // 2])], 400, "bad_png",
                 "multipart with a truncated normal map: 400 bad_png"),
                ([("job", None, "application/json", b'{"frames": }'), exm,
                  nrm], 400, "bad_json",
                 "multipart with malformed job JSON: 400 bad_json"),
                ([job, exm, nrm, ("extra", "x.png", "image/png", self.ex)],
                 400, "bad_multipart",
                 "multipart with an unknown part: 400 bad_multipart")):
            ctype, body = lt.multipart(parts)
            expect_error(post_job(body, ctype), status, code, what)
        ctype, body = lt.multipart([job, exm, nrm])
        expect_error(post_job(body[:len(body) // 2], ctype), 400,
                     "bad_request", "multipart body cut in half: 400")

        # a chunked upload (no Content-Length), as `curl -T -` sends it
        c = d.connect(10)
        try:
            chunks = [self.nm[i:i + 4000] for i in range(0, len(self.nm),
                                                          4000)]
            c.request("POST", "/api/v1/assets", body=iter(chunks),
                      headers={"Content-Type": "image/png"},
                      encode_chunked=True)
            r = c.getresponse()
            body = r.read()
            R.check(r.status in (200, 201) and
                    json.loads(body).get("id") == nm_id,
                    "chunked upload (Transfer-Encoding: chunked)",
                    "%d %r" % (r.status, body[:200]))
        finally:
            c.close()

        # traversal attempts
        for p in ("/../../../../etc/passwd", "/%2e%2e/%2e%2e/etc/passwd",
                  "/api/v1/assets/..%2f..%2f..%2fetc%2fpasswd",
                  "/api/v1/jobs/..%2f..%2fassets/frames/0.png"):
            r = d.request("GET", p)
            expect_error(r, 404, "not_found",
                         "GET %s: 404 not_found, nothing served" % p)
            R.check(b"root:" not in r.body, "GET %s: no file's bytes" % p, r)
        R.check(d.request("GET", "/healthz").status == 200,
                "daemon alive after the edge cases")

    def t_upload_limit(self):
        conf = self.write("limit.conf", "max_upload_bytes = 100000\n"
                          "max_queued_jobs = 2\nmax_frames = 10\n"
                          # one client fills the whole queue here
                          "client_share = 100\n"
                          "max_k = 300\nmax_pixels = 10000\n")
        d = self.daemon("limit", workers=1, config=conf)
        d.start()
        try:
            self.limits(d)
            r = d.upload(self.ex)
            R.check(r.status in (200, 201), "limit daemon (-c, "
                    "max_upload_bytes = 100000) accepts a %d-byte PNG"
                    % len(self.ex), r)
            body = lt.PNG_SIG + os.urandom(200000 - 8)
            head = ("POST /api/v1/assets HTTP/1.1\r\nHost: 127.0.0.1\r\n"
                    "Content-Type: image/png\r\nContent-Length: %d"
                    % len(body))
            t0 = time.monotonic()
            status, _, rbody = lt.raw_request(d.port, head, body)
            secs = time.monotonic() - t0
            R.check(status == 413, "200 KB body over a 100000-byte limit: "
                    "413", "%d %r" % (status, rbody[:200]))
            try:
                e = json.loads(rbody.decode()).get("error", {})
            except ValueError:
                e = None
            R.check(isinstance(e, dict) and e.get("code"),
                    "413 has a JSON error", rbody[:200])
            lt.note("413 after %.2f s" % secs)
            # the same through multipart
            ctype, mp = lt.multipart([
                ("job", None, "application/json", b'{"frames": 1}'),
                ("exemplar", "e.png", "image/png", body),
                ("normal", "n.png", "image/png", self.nm)])
            head = ("POST /api/v1/jobs HTTP/1.1\r\nHost: 127.0.0.1\r\n"
                    "Content-Type: %s\r\nContent-Length: %d" % (ctype,
                                                                len(mp)))
            status, _, rbody = lt.raw_request(d.port, head, mp)
            R.check(status == 413, "multipart body over the limit: 413",
                    "%d %r" % (status, rbody[:200]))
            chunked = b"".join(b"%x\r\n%s\r\n" % (len(body[i:i + 8192]),
                                                     body[i:i + 8192])
                               for i in range(0, len(body), 8192))
            head = ("POST /api/v1/assets HTTP/1.1\r\nHost: 127.0.0.1\r\n"
                    "Content-Type: image/png\r\n"
                    "Transfer-Encoding: chunked")
            status, _, rbody = lt.raw_request(d.port, head,
                                              chunked + b"0\r\n\r\n")
            R.check(status == 413, "chunked body (no Content-Length) over "
                    "the limit: 413", "%d %r" % (status, rbody[:200]))
            R.check(d.request("GET", "/healthz").status == 200,
                    "limit daemon alive after oversize bodies")
        finally:
            rc, secs, killed = d.stop()
            R.check(rc == 0 and not killed, "limit daemon: SIGTERM, exit 0",
                    "exit %s after %.1f s%s" % (rc, secs,
                                                 " (killed)" if killed
                                                 else ""))

    def limits(self, d):
        """The configurable limits other than the body size, on a daemon
        started with max_queued_jobs 2, max_frames 10, max_k 300,
        max_pixels 10000."""
        expect_error(d.upload(self.ex128), 413, "too_many_pixels",
                     "128x128 PNG over max_pixels = 10000: 413")
        ex, nm = d.upload_id(self.ex), d.upload_id(self.nm)
        base = {"exemplar": ex, "normals": nm, "frames": 10}
        expect_error(d.request("POST", "/api/v1/jobs",
                               body=merged(base, {"frames": 11})), 422,
                     "invalid_job", "frames 11 over max_frames = 10: 422",
                     msg_re="frames")
        expect_error(d.request("POST", "/api/v1/jobs",
                               body=merged(base, {"params": {"k": 301}})),
                     422, "invalid_job", "params.k 301 over max_k = 300: 422",
                     field="params.k")
        expect_error(d.request("POST", "/api/v1/jobs",
                               body=merged(base, {"edits": {"posterize": 301}})),
                     422, "invalid_job",
                     "edits.posterize 301 over max_k = 300: 422",
                     field="edits.posterize")
        # /api/v1/info's ranges hold the limits of the keys conf.c links to
        # a parameter (max_k -> params.k, max_frames -> frames)
        defs = d.get_json("/api/v1/info").get("defaults", {})
        for key, hi in (("params.k", 300), ("frames", 10)):
            got = defs.get(key, {}).get("max")
            R.check(got == hi, "info: %s max = %d on this daemon" % (key, hi),
                    got)
        ids, r = [], None
        for _ in range(4):
            r = d.request("POST", "/api/v1/jobs", body=merged(base, SLOW))
            if r.status != 202:
                break
            ids.append(r.json()["id"])
        R.check(len(ids) == 2 and r.status == 429 and
                r.header("Retry-After", "").isdigit() and r.error(),
                "third unfinished job over max_queued_jobs = 2: 429 with "
                "Retry-After and a JSON error",
                "%d accepted, then %r (Retry-After %r)"
                % (len(ids), r, r.header("Retry-After")))
        for jid in ids:
            d.request("POST", "/api/v1/jobs/%s/cancel" % jid)
        for jid in ids:
            d.wait_job(jid, until=("canceled", "succeeded"), timeout=10)
        r = d.request("POST", "/api/v1/jobs", body=merged(base, {"frames": 1}))
        R.check(r.status == 202, "after cancelling them a job is accepted "
                "again", r)
        if r.status == 202:
            d.wait_job(r.json()["id"], timeout=10)

    # --- 6. auth ----------------------------------------------------------

    def t_auth(self):
        token = "it-token-3f9a0c71e2b84d56"
        tokens = self.write("tokens", token + "\n")
        conf = self.write("auth.conf", "tokens_file = %s\n" % tokens)
        d = self.daemon("auth", workers=1, config=conf)
        d.start()
        try:
            r = d.request("GET", "/api/v1/info")
            R.check(r.status == 401 and r.header(
                "WWW-Authenticate", "").startswith("Bearer"),
                "no token: 401 with WWW-Authenticate: Bearer",
                "%r %s" % (r, r.header("WWW-Authenticate")))
            expect_error(r, 401, "unauthorized", "401 has a JSON error")
            r = d.request("GET", "/api/v1/info", token="wrong-" + token)
            R.check(r.status == 401, "wrong token: 401", r)
            r = d.request("GET", "/api/v1/info",
                          headers={"Authorization": "Basic " + token})
            R.check(r.status == 401, "the token under another scheme: 401",
                    r)
            r = d.request("GET", "/api/v1/info", token=token)
            R.check(r.status == 200, "right token: 200", r)
            for p in ("/healthz", "/readyz"):
                r = d.request("GET", p)
                R.check(r.status == 200, "%s without a token: 200" % p, r)
            for m, p in (("GET", "/api/v1/jobs"), ("POST", "/api/v1/assets"),
                         ("GET", "/metrics"),
                         ("GET", "/api/v1/jobs/%s/events" % ("0" * 32))):
                r = d.request(m, p, body=self.ex if m == "POST" else None,
                              headers={"Content-Type": "image/png"}
                              if m == "POST" else None)
                R.check(r.status == 401, "%s %s without a token: 401"
                        % (m, p), r)
            r = d.request("POST", "/api/v1/assets", body=self.ex,
                          headers={"Content-Type": "image/png"}, token=token)
            R.check(r.status == 201, "upload with the token: 201", r)
        finally:
            d.stop()

    def t_refuse_open(self):
        port = lt.free_port()
        argv = [self.exe, "--listen", "0.0.0.0:%d" % port, "--state-dir",
                self.path("state-open"), "--workers", "1"]
        p = subprocess.Popen(argv, stdin=subprocess.DEVNULL,
                             stdout=subprocess.PIPE,
                             stderr=subprocess.STDOUT)
        try:
            out, _ = p.communicate(timeout=5 * lt.SLOW)
        except subprocess.TimeoutExpired:
            p.kill()
            out, _ = p.communicate()
            R.fail("--listen 0.0.0.0 without tokens refused at start",
                   "still running after 5 s (killed)")
            return
        out = out.decode("utf-8", "replace")
        R.check(p.returncode != 0 and "allow_unauthenticated" in out,
                "--listen 0.0.0.0 without tokens refused at start, naming "
                "allow_unauthenticated", "exit %d: %s" % (p.returncode,
                                                          out[-400:]))

    # --- 8./9. a long job: frame not ready, load test, cancel, delete ------

    LONG_FRAMES = 2000

    def t_long_start(self):
        d = self.main
        total = self.LONG_FRAMES
        jid = d.submit(merged({"name": "long", "exemplar": sha(self.ex),
                               "normals": sha(self.nm), "frames": total},
                              SLOW))
        self.long_id = jid
        st = d.wait_done(jid, 1, timeout=20)
        R.check(st["status"] == "running", "long job running", st["status"])
        expect_error(d.request("GET", frame_path(jid, total - 1)), 404,
                     "frame_not_ready",
                     "frame not rendered yet: 404 with an error")
        expect_error(d.request("GET", frame_path(jid, total)), 404,
                     "no_such_frame",
                     "frame out of range of a running job: 404")

    def t_load(self):
        d, jid = self.main, self.long_id
        nthreads = 50
        before = d.job(jid)["progress"]["done"]
        res = lt.load_test(d, "/api/v1/jobs/" + jid, nthreads, 5.0)
        after = d.job(jid)
        lat, fails = res["latencies"], res["failures"]
        n = len(lat)
        R.check(not res["stuck"], "load: pollers finished")
        R.check(n > 0 and not fails, "load: %d status polls by %d keep-alive "
                "clients, zero failed" % (n + len(fails), nthreads),
                "%d failed: %r" % (len(fails), fails[:5]))
        if n:
            p50 = lat[n // 2] * 1000
            p99 = lat[min(n - 1, int(n * 0.99))] * 1000
            done = after["progress"]["done"]
            fps = (done - before) / res["seconds"]
            self.load_figures = (n, nthreads, p50, p99, fps)
            lt.note("LOAD: %d polls in %.1f s (%.0f/s) by %d clients; "
                    "latency p50 %.1f ms, p99 %.1f ms, max %.1f ms; job "
                    "rendered %d frames (%.1f frames/s) on %d workers"
                    % (n, res["seconds"], n / res["seconds"], nthreads,
                       p50, p99, lat[-1] * 1000, done - before, fps,
                       d.workers))
            # latency is reported, not asserted: it measures the machine
            # (valgrind runs every thread on one core) as much as the daemon
            R.check(done > before, "load: the job kept rendering under the "
                    "pollers", "%d -> %d" % (before, done))
        R.check(after["status"] == "running",
                "long job still running after the load test",
                after["status"])

    def t_while_running(self):
        d, jid = self.main, self.long_id
        text = d.request("GET", "/metrics").body.decode("utf-8", "replace")
        busy = re.search(r"^litblit_workers_busy\s+(\d+)", text, re.M)
        depth = re.search(r"^litblit_queue_depth\s+(\d+)", text, re.M)
        R.check(busy and 0 <= int(busy.group(1)) <= d.workers and depth and
                int(depth.group(1)) > 0,
                "metrics while rendering: busy workers <= %d, queue depth > 0"
                % d.workers, "%s %s" % (busy and busy.group(0),
                                        depth and depth.group(0)))

        # a short job behind the long one is not starved
        t0 = time.monotonic()
        short = d.submit(merged({"name": "short", "exemplar": sha(self.ex),
                                 "normals": sha(self.nm), "frames": 2},
                                SLOW))
        sst = d.wait_job(short, timeout=60)
        secs = time.monotonic() - t0
        st = d.job(jid)
        R.check(sst["status"] == "succeeded" and st["status"] == "running",
                "a 2-frame job submitted behind the long one finishes first "
                "(%.2f s)" % secs, "short job %s; long job %s %r" % (
                    sst["status"], st["status"], st["progress"]))

        # frames.zip of a running job: the frames rendered so far
        done0 = d.job(jid)["progress"]["done"]
        r = d.request("GET", "/api/v1/jobs/%s/frames.zip" % jid)
        try:
            names = [n for n in zipfile.ZipFile(io.BytesIO(r.body)).namelist()
                     if n.endswith(".png")]
        except zipfile.BadZipFile:
            names = None
        R.check(r.status == 200 and names is not None and
                done0 <= len(names) < self.LONG_FRAMES,
                "frames.zip of a running job holds the frames rendered so "
                "far", "%r, %s entries, %d done" % (r, names and len(names),
                                                     done0))

        # 40 waiting event streams cost no thread: status polls are still
        # answered (were a stream to hold a thread, they would queue until
        # the streams end; 10 and 30 s x LB_TEST_SLOW are hang detectors,
        # the time is reported: under valgrind a head took over 10 s)
        socks = []
        try:
            for _ in range(40):
                sk = socket.create_connection(("127.0.0.1", d.port),
                                                 timeout=10 * lt.SLOW)
                sk.sendall(("GET /api/v1/jobs/%s/events HTTP/1.1\r\n"
                            "Host: 127.0.0.1\r\nAccept: text/event-stream"
                            "\r\n\r\n" % jid).encode())
                socks.append(sk)
            heads = [sk.recv(4096) for sk in socks]
            bad, worst = [], 0.0
            for _ in range(20):
                try:
                    r = d.request("GET", "/api/v1/jobs/" + jid,
                                  timeout=30 * lt.SLOW)
                except OSError as e:
                    bad.append(str(e))
                    continue
                worst = max(worst, r.elapsed)
                if r.status != 200:
                    bad.append(r.status)
            n200 = sum(h.startswith(b"HTTP/1.1 200") for h in heads)
            R.check(n200 == len(socks) and not bad,
                    "40 open event streams: 20 status polls still answered "
                    "(slowest %.0f ms)" % (worst * 1e3),
                    "%r; %d streams answered 200" % (bad, n200))
        finally:
            for sk in socks:
                sk.close()

    def t_cancel_delete(self):
        d, jid = self.main, self.long_id
        total = self.LONG_FRAMES

        # an event stream open across the cancel ends with done: canceled
        sse_out = {}

        def watch():
            try:
                sse_out["r"] = lt.sse_read(d, "/api/v1/jobs/%s/events" % jid,
                                           timeout=20)
            except Exception as e:  # noqa: BLE001 - reported below
                sse_out["e"] = e

        watcher = threading.Thread(target=watch, daemon=True)
        watcher.start()
        time.sleep(0.3)

        r = d.request("POST", "/api/v1/jobs/%s/cancel" % jid)
        R.check(r.status in (200, 202), "POST .../cancel: 200/202", r)
        st = d.wait_job(jid, until=("canceled",), timeout=10)
        # frames in flight at the cancel may still land: at most one per
        # worker, however slow the build
        d1 = st["progress"]["done"]
        time.sleep(0.5 * lt.SLOW)
        d2 = d.job(jid)["progress"]["done"]
        time.sleep(0.5 * lt.SLOW)
        st3 = d.job(jid)
        d3 = st3["progress"]["done"]
        R.check(st3["status"] == "canceled" and d3 - d1 <= d.workers and
                d3 < total,
                "canceled: frames stop growing",
                "done %d, %d, %d of %d; %s" % (d1, d2, d3, total,
                                               st3["status"]))
        R.check(st3.get("finished_at") is not None,
                "canceled job has finished_at", st3.get("finished_at"))
        watcher.join(15)
        evs = sse_out.get("r", (None, [], 0))[1]
        R.check(evs and evs[-1]["event"] == "done" and
                evs[-1]["data"].get("status") == "canceled",
                "an open event stream ends with done: canceled",
                sse_out.get("e") or (evs[-1] if evs else "no events"))
        r = d.request("POST", "/api/v1/jobs/%s/cancel" % jid)
        R.check(r.status < 500 and d.job(jid)["status"] == "canceled",
                "cancel of a canceled job: no 5xx, stays canceled", r)

        jdir = os.path.join(d.state_dir, "jobs", jid)
        R.check(os.path.isdir(jdir), "job folder in the state dir", jdir)
        r = d.request("DELETE", "/api/v1/jobs/" + jid)
        R.check(r.status == 204 and not r.body, "DELETE: 204", r)
        expect_error(d.request("GET", "/api/v1/jobs/" + jid), 404,
                     "no_such_job", "GET after DELETE: 404")
        expect_error(d.request("GET", frame_path(jid, 0)), 404, "no_such_job",
                     "frame after DELETE: 404")
        R.check(not os.path.exists(jdir), "job folder gone from the state "
                "dir", os.listdir(jdir) if os.path.isdir(jdir) else "")
        ids = [j["id"] for j in d.get_json("/api/v1/jobs")["jobs"]]
        R.check(jid not in ids, "deleted job not listed", ids)
        r = d.request("HEAD", "/api/v1/assets/" + sha(self.ex))
        R.check(r.status == 200, "an asset other jobs use survives DELETE",
                r)

        # DELETE of a running job cancels it and removes it
        jid = d.submit(merged({"name": "delete-running",
                               "exemplar": sha(self.ex),
                               "normals": sha(self.nm), "frames": 200},
                              SLOW))
        d.wait_done(jid, 1, timeout=20)
        t0 = time.monotonic()
        r = d.request("DELETE", "/api/v1/jobs/" + jid)
        R.check(r.status == 204, "DELETE of a running job: 204 (%.2f s)"
                % (time.monotonic() - t0), r)
        jdir = os.path.join(d.state_dir, "jobs", jid)
        # answered at once: until its frames in progress end the job
        # reads "deleting", then it is gone (issue 15)
        r = d.request("GET", "/api/v1/jobs/" + jid)
        R.check(r.status == 404 or (r.status == 200 and
                                    r.json()["status"] == "deleting"),
                "right after DELETE the running job reads deleting (or is "
                "gone)", r)
        gone = lambda: (d.request("GET", "/api/v1/jobs/" + jid).status ==  # noqa: E731
                        404 and not os.path.exists(jdir))
        deadline = time.monotonic() + 20 * lt.SLOW
        while not gone() and time.monotonic() < deadline:
            time.sleep(0.02)
        R.check(gone(), "running job deleted: 404 and its folder gone",
                os.listdir(jdir) if os.path.isdir(jdir) else "")
        r = d.request("GET", "/metrics")
        m = re.search(r'^litblit_jobs\{[^}]*status="canceled"[^}]*\}\s+(\S+)',
                      r.body.decode("utf-8", "replace"), re.M)
        R.check(m is not None, 'metrics: litblit_jobs{status="canceled"} '
                'present', r.body[:300])

    # --- 7. kill -9 mid-job ------------------------------------------------

    def t_kill9(self):
        d = self.daemon("kill", workers=1)
        d.start()
        n = 16
        job = merged({"name": "kill9", "frames": n}, SLOW)
        jid = d.submit(merged(job, {"exemplar": d.upload_id(self.ex128),
                                    "normals": d.upload_id(self.nm128)}))
        st = d.wait_done(jid, 2, timeout=30, interval=0.005)
        d.kill9()
        at_kill = st["progress"]["done"]
        jdir = os.path.join(d.state_dir, "jobs", jid)
        on_disk = len([f for f in os.listdir(jdir)
                       if re.fullmatch(r"frame_\d{4}\.png", f)])
        lt.note("SIGKILL with %d of %d frames done, %d frame files on disk"
                % (at_kill, n, on_disk))
        R.check(2 <= at_kill < n and st["status"] == "running",
                "SIGKILL mid-job (%d of %d frames done)" % (at_kill, n),
                "%d done, %s" % (at_kill, st["status"]))
        # what a kill -9 mid-write leaves behind: gone after the restart
        stale = os.path.join(jdir, ".frame_0015.png.Zq3xYw")
        with open(stale, "wb") as f:
            f.write(b"half a frame")
        secs = d.start()
        R.check(not os.path.exists(stale),
                "restart removes the temporary files of writes cut by the kill",
                sorted(os.listdir(jdir)))
        st = d.job(jid)
        R.check(st["status"] in ("queued", "running", "succeeded") and
                st["progress"]["total"] == n and
                st["progress"]["done"] >= at_kill,
                "restarted daemon (ready in %.2f s) finds the job and the "
                "frames done before the kill" % secs,
                "%s %r (had %d)" % (st["status"], st["progress"], at_kill))
        st = d.wait_job(jid, timeout=40)
        R.check(st["progress"]["done"] == n and
                len(st.get("frames", [])) == n,
                "job succeeded after the restart", st["progress"])
        got, problems = self.fetch_frames(d, jid, n)
        R.check(not problems, "all frames served after the restart",
                problems)
        ref = self.cli_render(merged(job, {
            "exemplar": os.path.join(self.in128, "exemplar.png"),
            "normals": os.path.join(self.in128, "normals.png")}), "kill9")
        self.compare("frames after kill -9 + restart identical to an "
                     "uninterrupted run (the CLI's)", got, ref)
        rc, secs, killed = d.stop()
        R.check(rc == 0 and not killed, "idle daemon: SIGTERM, exit 0",
                "exit %s after %.1f s" % (rc, secs))

    # --- 10. SIGTERM while a job runs ---------------------------------------

    def t_sigterm(self):
        d = self.main
        n = 40
        job = merged({"name": "sigterm", "frames": n}, SLOW)
        jid = d.submit(merged(job, {"exemplar": sha(self.ex),
                                    "normals": sha(self.nm)}))
        st = d.wait_done(jid, 2, timeout=20)
        R.check(st["status"] == "running", "job running before SIGTERM",
                "%s %r" % (st["status"], st["progress"]))
        # 60 s (x LB_TEST_SLOW) is a hang detector: the daemon stops the
        # frames in flight within a stage and renders them after the restart
        rc, secs, killed = d.stop(60.0)
        R.check(rc == 0 and not killed,
                "SIGTERM during a job: exit 0 (after %.2f s)" % secs,
                "exit %s after %.2f s%s\n%s" % (
                    rc, secs, " (needed SIGKILL)" if killed else "",
                    d.log_tail(10)))
        lt.note("SIGTERM: exit %s after %.2f s" % (rc, secs))
        secs = d.start()
        st = d.job(jid)
        R.check(st["status"] in ("queued", "running", "succeeded"),
                "after restart the job is resumed",
                "%s %r" % (st["status"], st["progress"]))
        st = d.wait_job(jid, timeout=40)
        R.check(st["progress"]["done"] == n, "job completes after restart",
                st["progress"])
        got, problems = self.fetch_frames(d, jid, n)
        ref = self.cli_render(merged(job, {"exemplar": "exemplar.png",
                                           "normals": "normals.png"}),
                              "sigterm")
        self.compare("frames after SIGTERM + restart identical to the CLI's",
                     got, ref)
        rt = getattr(self, "rt_id", None)
        if rt:
            r, evs, _ = lt.sse_read(d, "/api/v1/jobs/%s/events" % rt,
                                    timeout=10)
            R.check(r.status == 200 and evs and evs[-1]["event"] == "done"
                    and evs[-1]["data"].get("status") == "succeeded",
                    "events of a job finished before the restart end with "
                    "done: succeeded", evs[-3:])
            st = d.job(rt)
            got, problems = self.fetch_frames(d, rt, 4)
            R.check(st["status"] == "succeeded" and not problems and
                    all(got[k] == self.rt_frames[k] for k in got),
                    "finished jobs served as before after a restart",
                    "%s %r" % (st["status"], problems))


def main():
    exe = os.environ.get("LITBLITD", "")
    if not exe or not os.path.isfile(exe) or not os.access(exe, os.X_OK):
        print("skip: $LITBLITD is not set to an executable litblitd (%r)"
              % exe)
        return 77
    cli = os.environ.get("LITBLIT", "")
    if not cli or not os.access(cli, os.X_OK):
        print("not ok - $LITBLIT names the litblit CLI: %r" % cli)
        print("0 passed, 1 failed")
        return 1

    def on_alarm(signum, frame):
        raise TimeoutError("the whole test took longer than %d s"
                           % int(240 * lt.SLOW))

    signal.signal(signal.SIGALRM, on_alarm)
    signal.alarm(int(240 * lt.SLOW))
    tmp = tempfile.mkdtemp(prefix="litblitd-it.")
    t0 = time.monotonic()
    suite = Suite(os.path.abspath(exe), os.path.abspath(cli), tmp)
    try:
        suite.run()
    except BaseException as e:  # noqa: BLE001 - a failure, then clean up
        R.fail("test harness", "%s: %s\n%s" % (type(e).__name__, e,
                                               traceback.format_exc()))
    finally:
        signal.alarm(0)
        lt.stop_all()
        if R.failed:
            for d in suite.logs:
                lt.note("log of the daemon on %s:\n%s"
                        % (d.state_dir, d.log_tail(40)))
        shutil.rmtree(tmp, ignore_errors=True)
    if getattr(suite, "load_figures", None):
        n, c, p50, p99, fps = suite.load_figures
        lt.note("load figures: p50 %.1f ms, p99 %.1f ms (%d polls, %d "
                "clients), %.1f frames/s" % (p50, p99, n, c, fps))
    lt.note("total %.1f s" % (time.monotonic() - t0))
    return R.summary()


if __name__ == "__main__":
    sys.exit(main())
