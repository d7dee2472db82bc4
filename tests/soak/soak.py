#!/usr/bin/env python3
"""The soak of litblitd (issue 6, "Hardening"): the real daemon on a
loopback port, driven for --seconds by concurrent clients that submit jobs
(JSON with assets uploaded first, multipart with the PNGs as parts, and a
few invalid ones), poll their status, follow their event streams (to the
end, reconnecting with Last-Event-ID, or hanging up early), download frames,
layers and frames.zip (some downloads aborted mid-way), cancel and delete
jobs. Then it checks that every job ended in the state its history calls
for, that every frame and zip entry downloaded is byte-identical to the
CLI's render of the same job, that the daemon's memory (RSS) stayed flat,
that its file descriptors and threads went back to their idle counts, that
it is still healthy and that SIGTERM stops it with exit 0.

Usage: soak.py [--seconds N] [--seed N] [--clients N] [--daemon PATH]
               [--cli PATH] [--json] [--keep]

Run by `make check` through tests/soak/run.sh for 60 s; by hand it runs
10 minutes. Prints "ok - ..." / "not ok - ..." lines, a block of figures
(comment lines) and "N passed, M failed"; exits 1 on any failure, 77 when
there is no daemon to test. Python 3 standard library only.
"""

import argparse
import hashlib
import http.client
import io
import json
import os
import random
import re
import shutil
import signal
import socket
import struct
import subprocess
import sys
import tempfile
import threading
import time
import traceback
import zipfile

sys.dont_write_bytecode = True  # nothing written into the source tree
_here = os.path.dirname(os.path.abspath(__file__))
_integ = os.path.join(os.environ.get("top_srcdir") or
                      os.path.join(_here, "..", ".."), "tests", "integration")
sys.path.insert(0, _integ)
import lbtest as lt  # noqa: E402

R = lt.Report()
FINAL = ("succeeded", "failed", "canceled")
RANK = {"queued": 0, "running": 1, "succeeded": 2, "failed": 2,
        "canceled": 2}

# Daemon limits: small, fast jobs (at most 128x128 inputs, 24 frames).
CONFIG = """\
max_upload_bytes = 1M
max_pixels = 16384
max_frames = 24
max_k = 64
max_queued_jobs = 64
"""
MAX_UNFINISHED = 10     # the submitters keep at most this many in flight
RETAIN = 40             # finished jobs kept; older ones are deleted
REQ_TIMEOUT = 30.0      # one request (generous: a busy 2-core machine)
SSE_TIMEOUT = 60.0      # silence on an event stream (heartbeats are 15 s)
SETTLE_FDS_S = 45.0     # a hung-up stream is noticed at a heartbeat
# What the live heap may keep after the run beyond its idle level: the
# RETAIN finished jobs' records and the caches' warm state (measured: about
# 420 KiB). A leak of 100 bytes on every status poll (about a fifth of a
# 60-s run's 45,000 requests) grew it by 4.4 MiB.
HEAP_GROWTH = 2 << 20

# The distinct jobs. Each is rendered once by the CLI as the reference;
# "in" names the input folder (64/96/128 px), "seq" uses its sequence of
# three normal maps. "long" jobs are the likely targets of cancels.
TEMPLATES = [
    {"in": 64, "doc": {"frames": 4, "params": {"k": 16}}},
    {"in": 96, "doc": {"frames": 6, "params": {"k": 32},
                       "layers": ["final", "base", "detail"]}},
    {"in": 128, "doc": {"frames": 4, "params": {"k": 48, "seed": 7},
                        "layers": ["final", "clusters", "labels"]}},
    {"in": 64, "seq": True, "doc": {"frames": 3, "params": {"k": 24},
                                    "layers": ["final", "guidance"]}},
    {"in": 96, "doc": {"mode": "litsphere", "frames": 8,
                       "params": {"k": 8},
                       "lighting": {"theta": [-10, 10], "phi": [-40, 40]},
                       "layers": ["final", "guidance"]}},
    {"in": 96, "doc": {"mode": "styleblit", "frames": 4,
                       "params": {"k": 8},
                       "layers": ["final", "clusters", "labels"]}},
    {"in": 64, "seq": True, "doc": {"mode": "styleblit", "frames": 3,
                                    "params": {"k": 8, "seed": 3}}},
    {"in": 96, "doc": {"frames": 6, "params": {"k": 32},
                       "lighting": {"keyframes": [
                           {"frame": 0, "theta": 0, "phi": -30},
                           {"frame": 3, "theta": 15, "phi": 0},
                           {"frame": 5, "theta": 0, "phi": 30}],
                           "interpolation": "linear"}}},
    {"in": 96, "doc": {"frames": 5, "params": {"k": 32},
                       "edits": {"local": [{"x": 0.4, "y": 0.6,
                                            "radius": 0.15,
                                            "strength": 1.5}],
                                 "smooth": 0.5},
                       "layers": ["final", "guidance"]}},
    {"in": 96, "doc": {"frames": 4, "params": {"k": 32},
                       "edits": {"posterize": 8}}},
    {"in": 64, "doc": {"frames": 3, "params": {"k": 16,
                                               "sampling": "bilinear"},
                       "output": {"bit_depth": 16, "compression": 6}}},
    {"in": 64, "seq": True, "doc": {"mode": "litsphere", "frames": 3,
                                    "params": {"k": 8}, "flip_y": True}},
    {"in": 128, "long": True,
     "doc": {"frames": 24, "params": {"k": 64},
             "edits": {"posterize": 64,
                       "local": [{"x": 0.3, "y": 0.3, "radius": 0.2,
                                  "strength": 1.2}]}}},
    {"in": 128, "long": True,
     "doc": {"mode": "styleblit", "frames": 20, "params": {"k": 8},
             "layers": ["final", "labels"]}},
]


def sha(data):
    return hashlib.sha256(data).hexdigest()


def parse_layer_file(name):
    m = re.fullmatch(r"([a-z]+)_(\d{4})\.png", name)
    if not m:
        return None
    return ("final" if m.group(1) == "frame" else m.group(1),
            int(m.group(2)))


def pct(sorted_list, q):
    if not sorted_list:
        return 0.0
    return sorted_list[min(len(sorted_list) - 1, int(len(sorted_list) * q))]


def proc_figures(pid):
    """(VmRSS kB, threads, open fds) of a process, or None once gone."""
    try:
        with open("/proc/%d/status" % pid) as f:
            text = f.read()
        fds = len(os.listdir("/proc/%d/fd" % pid))
    except OSError:
        return None
    rss = re.search(r"^VmRSS:\s+(\d+)", text, re.M)
    thr = re.search(r"^Threads:\s+(\d+)", text, re.M)
    return (int(rss.group(1)) if rss else 0,
            int(thr.group(1)) if thr else 0, fds)


class Stats:
    """Requests by kind (count, latencies) and errors, shared by the
    client threads."""

    def __init__(self):
        self.lock = threading.Lock()
        self.lat = {}
        self.errors = []
        self.nerrors = 0
        self.by_kind = {}
        self.counters = {}

    def took(self, kind, secs):
        with self.lock:
            self.lat.setdefault(kind, []).append(secs)

    def count(self, what, n=1):
        with self.lock:
            self.counters[what] = self.counters.get(what, 0) + n

    def error(self, kind, msg):
        with self.lock:
            self.nerrors += 1
            self.by_kind[kind] = self.by_kind.get(kind, 0) + 1
            if len(self.errors) < 40:
                self.errors.append("%s: %s" % (kind, msg))


class JobRec:
    """What the soak did to one job and what it saw of it."""

    def __init__(self, jid, t, form, fate, total, layers, name):
        self.id = jid
        self.t = t
        self.form = form
        self.fate = fate
        self.total = total
        self.layers = layers
        self.name = name
        self.submitted = time.monotonic()
        self.act_at = 0.0
        self.rank = 0                   # highest status rank seen
        self.last_status = "queued"
        self.terminal = None            # the terminal status seen
        self.cancel_sent = False
        self.cancel_status = None       # status in the cancel's answer
        self.cancel_was = None          # last status seen before it
        self.delete_claimed = False
        self.delete_sent = False
        self.deleted = False            # 204 received
        self.delete_why = None
        self.verified = None            # status checked before a delete
        self.sse_done = []              # statuses of "done" events

    def expected(self):
        return self.cancel_status or "succeeded"


class Soak:
    def __init__(self, args, tmp):
        self.args = args
        self.tmp = tmp
        self.stats = Stats()
        self.lock = threading.Lock()
        self.jobs = {}
        self.order = []
        self.stop = threading.Event()
        self.sampling = threading.Event()
        self.samples = []       # (t, rss kB, threads, fds, requests so far)
        self.nsubmitted = 0
        self.t_start = 0.0
        self.t_template_done = {}       # template -> first success time
        self.verified_frames = 0
        self.verified_zip_entries = 0
        self.refs = {}

    # --- inputs and references -----------------------------------------------

    def path(self, *p):
        return os.path.join(self.tmp, *p)

    def run_cli(self, *a, timeout=120):
        p = subprocess.run([self.args.cli] + list(a), capture_output=True,
                           timeout=timeout)
        if p.returncode != 0:
            raise lt.DaemonError("litblit %s: exit %d\n%s" % (
                " ".join(a), p.returncode,
                p.stderr.decode("utf-8", "replace")))
        return p

    def make_inputs(self):
        self.inputs = {}
        for size in (64, 96, 128):
            d = self.path("in%d" % size)
            self.run_cli("sample", "-o", d, "--size", str(size), "--frames",
                         "3")
            files = {}
            for fn in ("exemplar.png", "normals.png", "normals_000.png",
                       "normals_001.png", "normals_002.png"):
                with open(os.path.join(d, fn), "rb") as f:
                    files[fn] = f.read()
            self.inputs[size] = (d, files)
        # a PNG whose data is cut short: the bad submits' part
        self.bad_png = self.inputs[64][1]["exemplar.png"][:300]

    def template_doc(self, t):
        """(job document without inputs, exemplar file, normals files)."""
        tp = TEMPLATES[t]
        doc = json.loads(json.dumps(tp["doc"]))
        doc["name"] = "soak-t%02d" % t
        normals = (["normals_%03d.png" % i for i in range(3)]
                   if tp.get("seq") else ["normals.png"])
        doc.setdefault("layers", ["final"])
        return doc, "exemplar.png", normals

    def render_references(self):
        """Every distinct job once through `litblit render`: {template:
        {(layer, i): sha256}}."""
        t0 = time.monotonic()
        for t, tp in enumerate(TEMPLATES):
            doc, ex, normals = self.template_doc(t)
            folder = self.inputs[tp["in"]][0]
            doc["exemplar"] = os.path.join(folder, ex)
            doc["normals"] = ([os.path.join(folder, n) for n in normals]
                              if tp.get("seq") else
                              os.path.join(folder, normals[0]))
            job = self.path("ref-t%02d.json" % t)
            with open(job, "w") as f:
                json.dump(doc, f)
            out = self.path("ref-t%02d" % t)
            self.run_cli("render", job, "-o", out, "--progress", "none")
            ref = {}
            for fn in os.listdir(out):
                k = parse_layer_file(fn)
                if k:
                    with open(os.path.join(out, fn), "rb") as f:
                        ref[k] = sha(f.read())
            want = len(doc["layers"]) * doc["frames"]
            if len(ref) != want:
                raise lt.DaemonError("reference t%02d: %d files, want %d"
                                     % (t, len(ref), want))
            self.refs[t] = ref
            shutil.rmtree(out, ignore_errors=True)
        secs = time.monotonic() - t0
        R.ok("%d distinct jobs rendered once by the CLI as references "
             "(%.1f s)" % (len(TEMPLATES), secs))
        self.ref_seconds = secs

    # --- HTTP ----------------------------------------------------------------

    def request(self, kind, method, path, body=None, headers=None,
                conn=None, timeout=REQ_TIMEOUT, cut_ok=None):
        """One request; returns (Resp, conn) or (None, conn) after a
        connection error, which is counted as an error of `kind` unless
        cut_ok (a JobRec) has had its DELETE sent: a download of a job
        being deleted may be cut short. With `conn` (a keep-alive
        connection, or None) the request goes on it and a fresh one
        replaces it after a failure."""
        h = dict(headers or {})
        if isinstance(body, (dict, list)):
            body = json.dumps(body).encode()
            h.setdefault("Content-Type", "application/json")
        own = conn is None
        c = conn or self.d.connect(timeout)
        t0 = time.monotonic()
        try:
            c.request(method, path, body=body, headers=h)
            r = c.getresponse()
            data = r.read()
        except (OSError, http.client.HTTPException) as e:
            c.close()
            if cut_ok is not None and cut_ok.delete_sent and isinstance(
                    e, http.client.IncompleteRead):
                self.stats.count("downloads cut short by a delete")
            else:
                self.stats.error(kind, "%s %s: %s: %s" % (
                    method, path, type(e).__name__, e))
            return None, (None if own else self.d.connect(timeout))
        dt = time.monotonic() - t0
        self.stats.took(kind, dt)
        resp = lt.Resp(r.status, r.headers, data, dt)
        if own:
            c.close()
        elif r.will_close:
            c.close()
            c = self.d.connect(timeout)
        if resp.status >= 500:
            self.stats.error(kind, "%s %s: %r" % (method, path, resp))
        return resp, (None if own else c)

    def gone_ok(self, rec, resp):
        """A 404 of a job is fine once its DELETE has been sent."""
        return resp.status == 404 and rec is not None and rec.delete_sent

    # --- bookkeeping ---------------------------------------------------------

    def pick(self, rng, unfinished_bias=0.7, include_deleted=0.03):
        with self.lock:
            if not self.order:
                return None
            if rng.random() < include_deleted:
                return self.jobs[rng.choice(self.order)]
            live = [self.jobs[j] for j in self.order[-(RETAIN + 20):]
                    if not self.jobs[j].delete_sent]
        if not live:
            return None
        if rng.random() < unfinished_bias:
            unf = [r for r in live if r.rank < 2]
            if unf:
                return rng.choice(unf)
        return rng.choice(live)

    def observe(self, rec, doc, seen, kind):
        """Check one status document of rec against what was seen before
        by this thread (`seen`: id -> (rank, done)) and note it."""
        problems = []
        st = doc.get("status")
        prog = doc.get("progress") or {}
        done, total = prog.get("done"), prog.get("total")
        frames = doc.get("frames")
        if doc.get("id") != rec.id:
            problems.append("id %r" % doc.get("id"))
        if st not in RANK:
            problems.append("status %r" % st)
        if total != rec.total or not isinstance(done, int) or \
                not 0 <= done <= rec.total:
            problems.append("progress %r (total %d)" % (prog, rec.total))
        if not isinstance(frames, list):
            problems.append("frames %r" % frames)
            frames = []
        idx = [f.get("index") for f in frames if isinstance(f, dict)]
        if len(idx) != done or len(set(idx)) != len(idx) or any(
                not isinstance(i, int) or not 0 <= i < rec.total
                for i in idx):
            problems.append("frames list %r does not match done %r"
                            % (idx, done))
        if st == "succeeded" and done != rec.total:
            problems.append("succeeded with %r of %d" % (done, rec.total))
        if st == "failed":
            problems.append("failed: %r" % doc.get("error"))
        if problems:
            self.stats.error(kind, "job %s t%02d: %s" % (
                rec.id, rec.t, "; ".join(problems)))
            return
        rank = RANK[st]
        prev = seen.get(rec.id)
        if prev is not None and (rank < prev[0] or done < prev[1]):
            self.stats.error(kind, "job %s went back from %r to %s %d"
                             % (rec.id, prev, st, done))
        seen[rec.id] = (rank, done)
        with self.lock:
            if rank > rec.rank:
                rec.rank = rank
            rec.last_status = st
            if rank == 2:
                if rec.terminal is None:
                    rec.terminal = st
                    if st == "succeeded" and \
                            rec.t not in self.t_template_done:
                        self.t_template_done[rec.t] = time.monotonic()
                elif rec.terminal != st:
                    self.stats.error(kind, "job %s: terminal status %s "
                                     "then %s" % (rec.id, rec.terminal, st))

    def check_bytes(self, rec, layer, i, data, kind):
        want = self.refs[rec.t].get((layer, i))
        if want is None:
            self.stats.error(kind, "job %s: unexpected frame %s %d"
                             % (rec.id, layer, i))
            return False
        if sha(data) != want:
            self.stats.error(kind, "job %s t%02d %s %d: %d bytes differ "
                             "from the CLI's render" % (
                                 rec.id, rec.t, layer, i, len(data)))
            return False
        return True

    # --- submitters ----------------------------------------------------------

    def unfinished(self):
        with self.lock:
            return sum(1 for j in self.order[-(MAX_UNFINISHED * 4 + 40):]
                       if self.jobs[j].rank < 2 and
                       not self.jobs[j].deleted)

    def submitter(self, k):
        rng = random.Random(self.args.seed * 1000 + 100 + k)
        while not self.stop.is_set():
            if self.unfinished() >= MAX_UNFINISHED:
                time.sleep(0.02)
                continue
            with self.lock:
                n = self.nsubmitted
                self.nsubmitted += 1
            if n >= len(TEMPLATES) and rng.random() < 0.06:
                self.submit_bad(rng)
                continue
            # the first pass renders every distinct job once (warm-up)
            t = n if n < len(TEMPLATES) else rng.randrange(len(TEMPLATES))
            fate = "run"
            if n >= len(TEMPLATES):
                x = rng.random()
                long_ = TEMPLATES[t].get("long")
                if x < (0.35 if long_ else 0.10):
                    fate = "cancel"
                elif x < (0.50 if long_ else 0.15):
                    fate = "delete-active"
                elif x < (0.60 if long_ else 0.25):
                    fate = "delete-finished"
            form = rng.choice(("json", "json", "multipart",
                               "multipart-names"))
            self.submit(rng, t, form, fate)
            time.sleep(rng.uniform(0, 0.03))

    def upload(self, data):
        r, _ = self.request("upload", "POST", "/api/v1/assets", body=data,
                            headers={"Content-Type": "image/png"})
        if r is None:
            return None
        if r.status not in (200, 201) or (r.try_json() or {}).get(
                "id") != "sha256:" + sha(data):
            self.stats.error("upload", "POST /api/v1/assets: %r" % r)
            return None
        return r.json()["id"]

    def submit(self, rng, t, form, fate):
        doc, ex, normals = self.template_doc(t)
        files = self.inputs[TEMPLATES[t]["in"]][1]
        seq = TEMPLATES[t].get("seq")
        if form == "json":
            ex_id = self.upload(files[ex])
            nm_ids = [self.upload(files[n]) for n in normals]
            if ex_id is None or None in nm_ids:
                return
            doc["exemplar"] = ex_id
            doc["normals"] = nm_ids if seq else nm_ids[0]
            kind = "submit-json"
            r, _ = self.request(kind, "POST", "/api/v1/jobs", body=doc)
        else:
            parts = [("normal", n, "image/png", files[n]) for n in normals]
            if form == "multipart-names":
                # the job names the files: parts in any order
                doc["exemplar"] = ex
                doc["normals"] = normals if seq else normals[0]
                rng.shuffle(parts)
            parts.insert(rng.randrange(len(parts) + 1),
                         ("exemplar", ex, "image/png", files[ex]))
            parts.insert(0, ("job", None, "application/json",
                             json.dumps(doc).encode()))
            ctype, body = lt.multipart(parts)
            kind = "submit-multipart"
            r, _ = self.request(kind, "POST", "/api/v1/jobs", body=body,
                                headers={"Content-Type": ctype})
        if r is None:
            return
        st = r.try_json() or {}
        if r.status != 202 or not re.fullmatch(r"[0-9a-f]{32}",
                                               str(st.get("id"))):
            self.stats.error(kind, "POST /api/v1/jobs (t%02d): %r" % (t, r))
            return
        rec = JobRec(st["id"], t, form, fate, doc["frames"], doc["layers"],
                     doc["name"])
        if fate == "cancel":
            rec.act_at = rec.submitted + rng.uniform(0, 0.4)
        elif fate == "delete-active":
            rec.act_at = rec.submitted + rng.uniform(0, 0.3)
        with self.lock:
            self.jobs[rec.id] = rec
            self.order.append(rec.id)
        self.stats.count("jobs submitted")
        self.stats.count("submitted " + form)

    def submit_bad(self, rng):
        """An invalid submission: a 4xx with a JSON error, never 5xx."""
        files = self.inputs[64][1]
        ex = "sha256:" + sha(files["exemplar.png"])
        nm = "sha256:" + sha(files["normals.png"])
        x = rng.randrange(5)
        if x == 0:
            body, ctype, want = b'{"exemplar": ', "application/json", \
                (400, "bad_json")
        elif x == 1:
            body, ctype, want = json.dumps(
                {"exemplar": "sha256:" + "0" * 64, "normals": nm}).encode(), \
                "application/json", (422, "unknown_asset")
        elif x == 2:
            body, ctype, want = json.dumps(
                {"exemplar": ex, "normals": nm, "params": {"k": 65}}
            ).encode(), "application/json", (422, "invalid_job")
        elif x == 3:
            body, ctype, want = json.dumps(
                {"exemplar": ex, "normals": nm, "frames": 25}).encode(), \
                "application/json", (422, "invalid_job")
        else:
            ctype, body = lt.multipart([
                ("job", None, "application/json", b'{"frames": 2}'),
                ("exemplar", "exemplar.png", "image/png", self.bad_png),
                ("normal", "normals.png", "image/png",
                 files["normals.png"])])
            want = (400, "bad_png")
        r, _ = self.request("submit-bad", "POST", "/api/v1/jobs", body=body,
                            headers={"Content-Type": ctype})
        if r is None:
            return
        e = r.error() or {}
        if (r.status, e.get("code")) != want:
            self.stats.error("submit-bad", "wanted %r, got %r" % (want, r))
        self.stats.count("invalid submits refused")

    # --- pollers -------------------------------------------------------------

    def poller(self, k):
        rng = random.Random(self.args.seed * 1000 + 200 + k)
        seen = {}
        conn = self.d.connect(REQ_TIMEOUT)
        while not self.stop.is_set():
            x = rng.random()
            if x < 0.04:
                r, conn = self.request("list", "GET", "/api/v1/jobs?limit=%d"
                                       % rng.choice((1, 20, 100)), conn=conn)
                if r is not None and (r.status != 200 or not isinstance(
                        (r.try_json() or {}).get("jobs"), list)):
                    self.stats.error("list", repr(r))
            elif x < 0.06:
                path = rng.choice(("/healthz", "/readyz", "/metrics",
                                   "/api/v1/info"))
                r, conn = self.request("system", "GET", path, conn=conn)
                if r is not None and r.status != 200:
                    self.stats.error("system", "%s: %r" % (path, r))
            else:
                rec = self.pick(rng)
                if rec is None:
                    time.sleep(0.05)
                    continue
                _, conn = self.poll(rec, seen, conn=conn)
            time.sleep(rng.uniform(0.002, 0.03))
        if conn is not None:
            conn.close()

    def poll(self, rec, seen, conn=None, kind="status"):
        """GET rec's status and check it; (document or None, conn)."""
        deleted = rec.deleted
        r, conn = self.request(kind, "GET", "/api/v1/jobs/" + rec.id,
                               conn=conn)
        if r is None:
            return None, conn
        if r.status == 200:
            doc = r.try_json()
            if not isinstance(doc, dict):
                self.stats.error(kind, "job %s: not JSON: %r" % (rec.id, r))
                return None, conn
            # a DELETE answers at once; until the frames in progress end
            # the job reads "deleting" (issue 15)
            if doc.get("status") == "deleting":
                if not rec.delete_sent:
                    self.stats.error(kind, "job %s reads deleting with no "
                                     "DELETE sent" % rec.id)
                return None, conn
            if deleted:
                self.stats.error(kind, "job %s served after its DELETE "
                                 "answered 204" % rec.id)
            self.observe(rec, doc, seen, kind)
            return doc, conn
        if not self.gone_ok(rec, r):
            self.stats.error(kind, "job %s: %r" % (rec.id, r))
        return None, conn

    # --- event streams -------------------------------------------------------

    def sse_listener(self, k):
        rng = random.Random(self.args.seed * 1000 + 300 + k)
        while not self.stop.is_set():
            rec = self.pick(rng, unfinished_bias=0.8)
            if rec is None:
                time.sleep(0.05)
                continue
            x = rng.random()
            mode = "full" if x < 0.55 else "reconnect" if x < 0.8 else \
                "hangup"
            self.follow(rec, mode, rng)
            time.sleep(rng.uniform(0, 0.05))

    def open_stream(self, rec, last, rng):
        """GET the events (after `last`, by header or query); (conn,
        response) or None when it was refused or failed."""
        c = self.d.connect(SSE_TIMEOUT)
        path = "/api/v1/jobs/%s/events" % rec.id
        h = {"Accept": "text/event-stream"}
        if last:
            if rng.random() < 0.7:
                h["Last-Event-ID"] = str(last)
            else:
                path += "?last_event_id=%d" % last
        t0 = time.monotonic()
        try:
            c.request("GET", path, headers=h)
            r = c.getresponse()
        except (OSError, http.client.HTTPException) as e:
            c.close()
            self.stats.error("events", "%s: %s: %s" % (path,
                                                        type(e).__name__, e))
            return None
        self.stats.took("events", time.monotonic() - t0)
        if r.status != 200:
            resp = lt.Resp(r.status, r.headers, r.read(), 0)
            c.close()
            if not self.gone_ok(rec, resp):
                self.stats.error("events", "%s: %r" % (path, resp))
            return None
        if not r.getheader("Content-Type", "").startswith(
                "text/event-stream"):
            self.stats.error("events", "%s: Content-Type %r" % (
                path, r.getheader("Content-Type")))
        return c, r

    def read_event(self, r):
        """The next event of a stream as (id, event, data) or None at its
        end; comments and blocks without data are skipped."""
        while True:
            got = lt.sse_next(r)
            if got != ":":
                return got

    def follow(self, rec, mode, rng):
        """Follow rec's events: to the end ("full"), hanging up after a
        few and reconnecting with the last id ("reconnect"), or hanging up
        for good ("hangup")."""
        last, frames, dones, prog = 0, set(), [], -1
        stop_after = rng.randint(1, 4) if mode != "full" else None
        reconnects = 0
        kind = "events"
        while True:
            opened = self.open_stream(rec, last, rng)
            if opened is None:
                return
            c, r = opened
            n_here, first, ended = 0, True, False
            try:
                while True:
                    try:
                        ev = self.read_event(r)
                    except (OSError, http.client.HTTPException,
                            UnicodeDecodeError) as e:
                        if not rec.delete_sent:
                            self.stats.error(kind, "job %s: %s: %s" % (
                                rec.id, type(e).__name__, e))
                        return
                    if ev is None:
                        ended = True
                        break
                    eid, name, data = ev
                    try:
                        eid = int(eid)
                        data = json.loads(data)
                    except (TypeError, ValueError):
                        self.stats.error(kind, "job %s: bad event %r"
                                         % (rec.id, ev))
                        return
                    if eid != last + 1:
                        self.stats.error(kind, "job %s: event id %d after "
                                         "%d%s" % (rec.id, eid, last,
                                                   " (first after "
                                                   "reconnect)" if first and
                                                   last else ""))
                    first = False
                    last = eid
                    n_here += 1
                    if name == "progress":
                        d = data.get("done")
                        if data.get("total") != rec.total or \
                                not isinstance(d, int) or d < prog:
                            self.stats.error(kind, "job %s: progress %r "
                                             "after %d" % (rec.id, data,
                                                           prog))
                        prog = d if isinstance(d, int) else prog
                    elif name == "frame":
                        i = data.get("index")
                        if not isinstance(i, int) or not 0 <= i < \
                                rec.total or i in frames or data.get(
                                "url") != "/api/v1/jobs/%s/frames/%d.png" % (
                                rec.id, i):
                            self.stats.error(kind, "job %s: frame event %r"
                                             % (rec.id, data))
                        frames.add(i)
                    elif name == "done":
                        dones.append(data.get("status"))
                    else:
                        self.stats.error(kind, "job %s: event %r"
                                         % (rec.id, name))
                    if name == "done":
                        # the server ends the stream after it
                        try:
                            more = self.read_event(r)
                        except (OSError, http.client.HTTPException) as e:
                            more = "%s: %s" % (type(e).__name__, e)
                        if more is not None:
                            self.stats.error(kind, "job %s: %r after done"
                                             % (rec.id, more))
                        break
                    if stop_after is not None and n_here >= stop_after:
                        break
            finally:
                if stop_after is not None and not dones and \
                        rng.random() < 0.5:
                    try:   # hang up with a reset rather than a FIN
                        c.sock.setsockopt(socket.SOL_SOCKET,
                                          socket.SO_LINGER,
                                          struct.pack("ii", 1, 0))
                    except (OSError, AttributeError):
                        pass
                c.close()
            if ended and not dones:
                self.stats.error(kind, "job %s: the stream ended after "
                                 "event %d without a done event"
                                 % (rec.id, last))
            if dones or ended or mode == "hangup":
                break
            if mode == "reconnect" and reconnects < 3:
                reconnects += 1
                self.stats.count("event stream reconnects")
                stop_after = rng.randint(1, 6)
                time.sleep(rng.uniform(0, 0.1))
                continue
            break
        if mode == "hangup" and not dones:
            self.stats.count("event streams hung up early")
        if not dones:
            return
        self.stats.count("event streams followed to done")
        st = dones[-1]
        with self.lock:
            rec.sse_done.append(st)
        if st not in FINAL or st == "failed":
            self.stats.error(kind, "job %s: done %r" % (rec.id, st))
        # a stream read from the first event on saw every frame
        if mode == "full" and reconnects == 0 and st == "succeeded" and \
                frames != set(range(rec.total)):
            self.stats.error(kind, "job %s succeeded, stream had frames %r"
                             % (rec.id, sorted(frames)))

    # --- downloaders ---------------------------------------------------------

    def downloader(self, k):
        rng = random.Random(self.args.seed * 1000 + 400 + k)
        seen = {}
        while not self.stop.is_set():
            rec = self.pick(rng, unfinished_bias=0.4)
            if rec is None:
                time.sleep(0.05)
                continue
            doc, _ = self.poll(rec, seen, kind="status")
            ready = sorted(f["index"] for f in (doc or {}).get("frames", []))
            if not ready:
                time.sleep(0.01)
                continue
            x = rng.random()
            if x < 0.55:
                self.get_frame(rec, rng.choice(ready),
                               rng.choice(rec.layers), rng)
            elif x < 0.75:
                self.get_zip(rec, len(ready))
            elif x < 0.85:
                self.aborted(rec, "/api/v1/jobs/%s/frames.zip" % rec.id,
                             rng)
            elif x < 0.95:
                self.aborted(rec, "/api/v1/jobs/%s/frames/%d.png%s" % (
                    rec.id, rng.choice(ready), rng.choice(
                        ("", "?layer=" + rng.choice(rec.layers)))), rng)
            else:
                self.get_asset(rec, rng)
            time.sleep(rng.uniform(0, 0.02))

    def get_frame(self, rec, i, layer, rng):
        path = "/api/v1/jobs/%s/frames/%d.png" % (rec.id, i)
        if layer != "final" or rng.random() < 0.3:
            path += "?layer=" + layer
        r, _ = self.request("frame", "GET", path, cut_ok=rec)
        if r is None:
            return
        if r.status != 200:
            if not self.gone_ok(rec, r):
                self.stats.error("frame", "%s: %r" % (path, r))
            return
        if not r.header("Content-Type", "").startswith("image/png"):
            self.stats.error("frame", "%s: Content-Type %r" % (
                path, r.header("Content-Type")))
        if self.check_bytes(rec, layer, i, r.body, "frame"):
            with self.lock:
                self.verified_frames += 1
        etag = r.header("ETag")
        if etag and rng.random() < 0.2:
            r2, _ = self.request("frame-304", "GET", path,
                                 headers={"If-None-Match": etag})
            if r2 is not None and (r2.status != 304 or r2.body) and \
                    not self.gone_ok(rec, r2):
                self.stats.error("frame-304", "%s: %r" % (path, r2))

    def get_zip(self, rec, min_frames, kind="zip"):
        """Download frames.zip and check every entry; the number of
        entries checked, or None."""
        path = "/api/v1/jobs/%s/frames.zip" % rec.id
        r, _ = self.request(kind, "GET", path, cut_ok=rec)
        if r is None:
            return None
        if r.status != 200:
            if not self.gone_ok(rec, r):
                self.stats.error(kind, "%s: %r" % (path, r))
            return None
        try:
            z = zipfile.ZipFile(io.BytesIO(r.body))
            bad = z.testzip()
            names = [n for n in z.namelist() if not n.endswith("/")]
            entries = {n: z.read(n) for n in names}
        except (zipfile.BadZipFile, EOFError, OSError) as e:
            if not rec.delete_sent:   # cut short by a DELETE is fine
                self.stats.error(kind, "%s: %d bytes: %s" % (
                    path, len(r.body), e))
            return None
        problems = []
        if bad is not None:
            problems.append("CRC of %s" % bad)
        got = {}
        for n, data in entries.items():
            head, _, base = n.rpartition("/")
            key = parse_layer_file(base)
            if head != rec.name or key is None:
                problems.append("entry %r" % n)
                continue
            got[key] = data
        frames = {i for (_, i) in got}
        if len(frames) < min_frames or any(
                (l, i) not in got for i in frames for l in rec.layers):
            problems.append("%d entries for frames %r, layers %r (at "
                            "least %d frames were rendered)" % (
                                len(got), sorted(frames), rec.layers,
                                min_frames))
        if problems:
            self.stats.error(kind, "%s: %s" % (path, "; ".join(problems)))
        ok = 0
        for (l, i), data in got.items():
            ok += self.check_bytes(rec, l, i, data, kind)
        with self.lock:
            self.verified_zip_entries += ok
        return ok

    @staticmethod
    def complete(got):
        """1 when `got` holds a whole HTTP answer (the connection stays
        open after it: nothing more would come)."""
        head, sep, body = got.partition(b"\r\n\r\n")
        if not sep:
            return False
        m = re.search(rb"(?im)^content-length:\s*(\d+)", head)
        if m:
            return len(body) >= int(m.group(1))
        return body.endswith(b"0\r\n\r\n")

    def aborted(self, rec, path, rng):
        """GET and hang up after a few bytes (FIN or RST)."""
        want = rng.randint(1, 40000)
        t0 = time.monotonic()
        try:
            s = socket.create_connection(("127.0.0.1", self.d.port),
                                         timeout=REQ_TIMEOUT)
        except OSError as e:
            self.stats.error("aborted", "%s: connect: %s" % (path, e))
            return
        try:
            s.sendall(("GET %s HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n"
                       % path).encode())
            got = b""
            while len(got) < want and not self.complete(got):
                chunk = s.recv(min(65536, want - len(got)))
                if not chunk:
                    break
                got += chunk
            if rng.random() < 0.5:
                s.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER,
                             struct.pack("ii", 1, 0))
        except OSError as e:
            self.stats.error("aborted", "%s: %s" % (path, e))
            return
        finally:
            s.close()
        self.stats.took("aborted", time.monotonic() - t0)
        m = re.match(rb"HTTP/1\.1 (\d{3})", got)
        if len(got) >= 12 and (m is None or (
                m.group(1) != b"200" and not (m.group(1) == b"404" and
                                              rec.delete_sent))):
            self.stats.error("aborted", "%s: %r" % (path, got[:200]))
        self.stats.count("downloads aborted" if not self.complete(got)
                         else "downloads to abort that were complete")

    def get_asset(self, rec, rng):
        files = self.inputs[TEMPLATES[rec.t]["in"]][1]
        data = files["exemplar.png"]
        method = rng.choice(("GET", "HEAD"))
        r, _ = self.request("asset", method, "/api/v1/assets/sha256:"
                            + sha(data))
        if r is not None and (r.status != 200 or (
                method == "GET" and r.body != data)):
            self.stats.error("asset", "%s: %r" % (method, r))

    # --- cancels and deletes -------------------------------------------------

    def canceller(self, k):
        rng = random.Random(self.args.seed * 1000 + 500 + k)
        seen = {}
        while not self.stop.is_set():
            now = time.monotonic()
            acted = False
            with self.lock:
                recent = [self.jobs[j] for j in self.order[-(RETAIN * 2 +
                                                           40):]]
            for rec in recent:
                if rec.fate == "cancel" and not rec.cancel_sent and \
                        now >= rec.act_at and self.claim(rec, "cancel"):
                    self.cancel(rec, rng)
                    acted = True
                elif rec.fate == "delete-active" and now >= rec.act_at and \
                        self.claim(rec, "delete"):
                    self.delete(rec, "delete-active", None)
                    acted = True
            # finished jobs: the fate's deletes, then beyond RETAIN
            with self.lock:
                done = [r for r in recent if r.rank == 2 and
                        not r.delete_claimed and r.fate != "delete-active"
                        and (r.fate != "cancel" or r.cancel_status)]
            keep = len(done)
            for rec in done:
                why = None
                if rec.fate == "delete-finished":
                    why = "delete-finished"
                elif keep > RETAIN:
                    why = "retention"
                if why and self.claim(rec, "delete"):
                    keep -= 1
                    doc, _ = self.poll(rec, seen, kind="status")
                    st = (doc or {}).get("status")
                    if st != rec.expected():
                        self.stats.error("status", "job %s t%02d (%s) is "
                                         "%r before its delete, wanted %s"
                                         % (rec.id, rec.t, rec.fate, st,
                                            rec.expected()))
                    if st == "succeeded" and len(doc["frames"]) != \
                            rec.total:
                        self.stats.error("status", "job %s succeeded with "
                                         "%d frames" % (rec.id,
                                                        len(doc["frames"])))
                    self.delete(rec, why, st)
                    acted = True
            if not acted:
                time.sleep(0.01)

    def claim(self, rec, what):
        with self.lock:
            if what == "cancel":
                if rec.cancel_sent or rec.delete_claimed:
                    return False
                rec.cancel_sent = True
                return True
            if rec.delete_claimed:
                return False
            rec.delete_claimed = True
            return True

    def cancel(self, rec, rng):
        rec.cancel_was = rec.last_status
        r, _ = self.request("cancel", "POST", "/api/v1/jobs/%s/cancel"
                            % rec.id)
        if r is None:
            return
        st = (r.try_json() or {}).get("status")
        if r.status != 200 or st not in ("canceled", "succeeded"):
            self.stats.error("cancel", "job %s: %r" % (rec.id, r))
            return
        rec.cancel_status = st
        self.stats.count("cancels of %s jobs" % rec.cancel_was)
        if rng.random() < 0.1:   # a second cancel changes nothing
            r, _ = self.request("cancel", "POST", "/api/v1/jobs/%s/cancel"
                                % rec.id)
            if r is not None and (r.status != 200 or (r.try_json() or {})
                                  .get("status") != st):
                self.stats.error("cancel", "second cancel of %s (%s): %r"
                                 % (rec.id, st, r))

    def delete(self, rec, why, verified):
        rec.delete_sent = True
        rec.delete_why = why
        rec.verified = verified
        was = rec.last_status
        r, _ = self.request("delete", "DELETE", "/api/v1/jobs/" + rec.id)
        if r is None:
            return
        if r.status != 204 or r.body:
            self.stats.error("delete", "job %s: %r" % (rec.id, r))
            return
        rec.deleted = True
        self.stats.count("deletes (%s) of %s jobs" % (why, was))

    # --- the sampler ---------------------------------------------------------

    def sampler(self):
        pid = self.d.proc.pid
        while not self.sampling.is_set():
            f = proc_figures(pid)
            if f is None:
                return
            self.samples.append((time.monotonic() - self.t_start,) + f +
                                (self.total_requests(),))
            self.sampling.wait(1.0)

    # --- the run -------------------------------------------------------------

    def roles(self):
        n = max(5, self.args.clients)
        subm = max(1, n // 8)
        canc = max(1, n // 16)
        rest = n - subm - canc
        polls = rest - 2 * (rest // 3)
        return [("submitter", self.submitter, subm),
                ("poller", self.poller, polls),
                ("sse", self.sse_listener, rest // 3),
                ("downloader", self.downloader, rest // 3),
                ("canceller", self.canceller, canc)]

    def run(self):
        a = self.args
        self.make_inputs()
        self.render_references()
        conf = self.path("litblitd.conf")
        with open(conf, "w") as f:
            f.write(CONFIG)
        self.d = lt.Daemon(a.daemon, self.path("state"),
                           self.path("litblitd.log"), workers=2,
                           config=conf)
        secs = self.d.start()
        lt.note("litblitd on 127.0.0.1:%d (pid %d), ready in %.2f s"
                % (self.d.port, self.d.proc.pid, secs))
        time.sleep(0.5)
        idle = proc_figures(self.d.proc.pid)
        self.idle = idle
        lt.note("idle: RSS %d kB, %d threads, %d fds" % idle)
        self.heap_idle = self.heap_bytes()

        self.t_start = time.monotonic()
        sampler = threading.Thread(target=self.sampler, daemon=True)
        sampler.start()
        threads = []
        for name, fn, count in self.roles():
            for k in range(count):
                def body(fn=fn, k=k, name=name):
                    try:
                        fn(k)
                    except Exception as e:  # noqa: BLE001 - a failure
                        self.stats.error(name, "thread crashed: %s: %s\n%s"
                                         % (type(e).__name__, e,
                                            traceback.format_exc(limit=4)))
                t = threading.Thread(target=body, name="%s-%d" % (name, k),
                                     daemon=True)
                threads.append(t)
        lt.note("%d clients: %s" % (len(threads), ", ".join(
            "%d %s" % (c, n) for n, _, c in self.roles())))
        for t in threads:
            t.start()
        deadline = self.t_start + a.seconds
        while time.monotonic() < deadline:
            time.sleep(min(5.0, max(0.0, deadline - time.monotonic())))
            if not self.d.alive():
                break
        self.t_load = time.monotonic() - self.t_start
        self.stop.set()
        for t in threads:
            t.join(REQ_TIMEOUT + SSE_TIMEOUT)
        stuck = [t.name for t in threads if t.is_alive()]
        R.check(not stuck, "every client thread finished", stuck)
        R.check(self.d.alive(), "daemon alive after %.0f s of load"
                % self.t_load, "exit %s\n%s" % (
                    self.d.proc.returncode, self.d.log_tail(30)))
        if not self.d.alive():
            return
        self.load_end = self.samples[-1] if self.samples else None
        self.settle()
        self.final_checks()
        self.sampling.set()
        sampler.join(5)
        with open(self.path("samples.tsv"), "w") as f:
            f.write("seconds\trss_kb\tthreads\tfds\trequests\n")
            for x in self.samples:
                f.write("%.1f\t%d\t%d\t%d\t%d\n" % x)
        self.resource_checks()
        self.stop_daemon()

    # --- the checks ----------------------------------------------------------

    def settle(self):
        """Wait until every job not deleted has ended."""
        t0 = time.monotonic()
        seen, conn = {}, self.d.connect(REQ_TIMEOUT)
        left = []
        while time.monotonic() - t0 < 120:
            with self.lock:
                left = [r for r in self.jobs.values()
                        if not r.delete_sent and r.rank < 2]
            if not left:
                break
            for rec in left:
                _, conn = self.poll(rec, seen, conn=conn, kind="settle")
            time.sleep(0.1)
        if conn is not None:
            conn.close()
        R.check(not left, "every job ended after the load (%.1f s)"
                % (time.monotonic() - t0),
                "%d still unfinished: %s" % (len(left), [
                    (r.id, r.last_status) for r in left[:5]]))

    def final_checks(self):
        recs = list(self.jobs.values())
        deleted = [r for r in recs if r.deleted]
        kept = [r for r in recs if not r.delete_sent]
        failed_deletes = [r for r in recs if r.delete_sent and not r.deleted]
        R.check(not failed_deletes, "every DELETE answered 204",
                [r.id for r in failed_deletes[:5]])

        conn, bad = self.d.connect(REQ_TIMEOUT), []
        for rec in deleted:
            # a job deleted while its last frames rendered reads
            # "deleting" until they end: a few seconds at most here
            deadline = time.monotonic() + 30 * lt.SLOW
            while True:
                r, conn = self.request("final", "GET",
                                       "/api/v1/jobs/" + rec.id, conn=conn)
                if r is None or r.status != 200 or \
                        (r.try_json() or {}).get("status") != "deleting" or \
                        time.monotonic() > deadline:
                    break
                time.sleep(0.05)
            if r is None or r.status != 404:
                bad.append((rec.id, r))
        rng = random.Random(self.args.seed)
        for rec in rng.sample(deleted, min(30, len(deleted))):
            for path in ("/api/v1/jobs/%s/events" % rec.id,
                         "/api/v1/jobs/%s/frames/0.png" % rec.id,
                         "/api/v1/jobs/%s/frames.zip" % rec.id):
                r, conn = self.request("final", "GET", path, conn=conn)
                if r is None or r.status != 404:
                    bad.append((path, r))
        conn.close()
        R.check(deleted and not bad, "%d deleted jobs: 404 (status of "
                "each; events, frame and zip of %d)" % (
                    len(deleted), min(30, len(deleted))), bad[:5])
        on_disk = set(os.listdir(os.path.join(self.d.state_dir, "jobs")))
        R.check(on_disk == {r.id for r in kept},
                "state dir holds the %d kept jobs' folders and no other"
                % len(kept), "%d extra, %d missing" % (
                    len(on_disk - {r.id for r in kept}),
                    len({r.id for r in kept} - on_disk)))
        r = self.request("final", "GET", "/api/v1/jobs?limit=1000")[0]
        listed = {j.get("id") for j in (r.try_json() or {}).get("jobs", [])} \
            if r is not None else set()
        R.check(listed == {r.id for r in kept},
                "GET /api/v1/jobs lists exactly the kept jobs",
                "%d listed, %d kept" % (len(listed), len(kept)))

        # every job's end against what was done to it
        wrong, seen = [], {}
        by = {}
        for rec in recs:
            if rec.delete_sent:
                if rec.verified is not None and \
                        rec.verified != rec.expected():
                    wrong.append((rec.id, rec.fate, rec.verified))
                continue
            doc = self.poll(rec, seen, kind="final")[0] or {}
            st = doc.get("status")
            by[st] = by.get(st, 0) + 1
            if st != rec.expected():
                wrong.append((rec.id, rec.fate, rec.cancel_status, st))
            elif st == "succeeded" and [f.get("index") for f in
                                        doc.get("frames", [])] != list(
                                            range(rec.total)):
                wrong.append((rec.id, "frames", doc.get("frames")))
            for s in rec.sse_done:
                if s != st:
                    wrong.append((rec.id, "event stream ended", s, st))
        R.check(not wrong, "every job ended as its history says: %s kept "
                "(%s), %d deleted" % (len(kept), ", ".join(
                    "%d %s" % (n, s) for s, n in sorted(by.items(),
                                                        key=str)),
                    len(deleted)), wrong[:8])

        # every frame of every kept job, once more, against the reference
        problems, entries = [], 0
        for rec in kept:
            if rec.expected() != "succeeded":
                continue
            n = self.get_zip(rec, rec.total, kind="final-zip")
            if n != rec.total * len(rec.layers):
                problems.append((rec.id, rec.t, n))
            else:
                entries += n
        R.check(not problems, "frames.zip of each of the %d succeeded kept "
                "jobs: every frame and layer, identical to the CLI's (%d "
                "entries)" % (sum(1 for r in kept if r.expected() ==
                                  "succeeded"), entries), problems[:5])

        with self.stats.lock:
            nerr, errs = self.stats.nerrors, list(self.stats.errors)
            errs.insert(0, "by kind: %r" % self.stats.by_kind)
        R.check(self.verified_frames > 0 and self.verified_zip_entries > 0,
                "downloads checked against the CLI's render: %d frames, %d "
                "zip entries" % (self.verified_frames,
                                 self.verified_zip_entries))
        R.check(nerr == 0, "no unexpected answer, 5xx, connection error or "
                "byte difference in %d requests" % self.total_requests(),
                "%d errors:\n%s" % (nerr, "\n".join(errs)))
        for p in ("/healthz", "/readyz"):
            r = self.request("final", "GET", p)[0]
            R.check(r is not None and r.status == 200,
                    "GET %s 200 after the soak" % p, r)
        r = self.request("final", "GET", "/metrics")[0]
        m = re.search(r"^litblit_frames_rendered_total\s+(\d+)",
                      r.body.decode() if r else "", re.M)
        self.frames_rendered = int(m.group(1)) if m else None

    def resource_checks(self):
        # Memory. What is asserted is the live heap (litblit_heap_bytes:
        # allocated and not freed), read while the daemon is idle before
        # the load and again once every job has ended and every client has
        # gone. A leak grows it with the work done; fragmentation, the load
        # on the machine and the arenas' high-water marks do not, and those
        # are what move the RSS. The RSS is reported: its baseline is taken
        # at the end of the warm-up, counted in work done, not in seconds
        # (the first quarter of the run's requests, and at least until
        # every distinct job has succeeded once, at most half of them), and
        # its peak over the second half of the requests.
        s = self.samples
        load = [x for x in s if x[0] <= self.t_load]
        if len(load) < 4:
            R.fail("RSS sampled every second", "%d samples" % len(s))
            return
        t_all = max(self.t_template_done.values()) - self.t_start \
            if len(self.t_template_done) == len(TEMPLATES) else None
        nreq = load[-1][4]
        warm_i = next(i for i, x in enumerate(load)
                      if x[4] >= 0.25 * nreq and x[0] >= (t_all or 0.0)
                      or x[4] >= 0.5 * nreq)
        base = load[warm_i]
        warm = base[0]
        second = [x for x in load[warm_i:] if x[4] >= 0.5 * nreq]
        peak = max(second, key=lambda x: x[1])
        self.mem = (warm, base[1], max(x[1] for x in load), peak[1],
                    load[-1][1])
        if t_all is None:
            lt.note("not every distinct job succeeded in the warm-up "
                    "(%d of %d)" % (len(self.t_template_done),
                                    len(TEMPLATES)))
        # File descriptors and threads back to their idle counts once the
        # clients are gone (a stream whose client hung up while it waited
        # is noticed at the next 15 s heartbeat).
        t0 = time.monotonic()
        now = proc_figures(self.d.proc.pid)
        while now is not None and (now[2] != self.idle[2] or
                                   now[1] != self.idle[1]) and \
                time.monotonic() - t0 < SETTLE_FDS_S:
            time.sleep(0.5)
            now = proc_figures(self.d.proc.pid)
        self.after = now
        self.fd_peak = max(x[3] for x in s)
        self.thr_peak = max(x[2] for x in s)
        if now is None:
            R.fail("daemon alive for the fd count")
            return
        R.check(now[2] == self.idle[2], "open fds back to the idle count "
                "(%d; peak %d) %.1f s after the last client" % (
                    self.idle[2], self.fd_peak, time.monotonic() - t0),
                "%d now: %s" % (now[2], self.fd_list()))
        R.check(now[1] == self.idle[1], "threads back to the idle count "
                "(%d; peak %d)" % (self.idle[1], self.thr_peak),
                "%d now" % now[1])
        self.heap = (self.heap_idle, self.heap_bytes())
        if None in self.heap:
            R.fail("litblit_heap_bytes in /metrics", self.heap)
            return
        grew = self.heap[1] - self.heap[0]
        R.check(grew <= HEAP_GROWTH,
                "live heap back near its idle level once every job ended: "
                "%+d KiB (%d -> %d KiB) after %d requests; at most %d KiB"
                % (grew >> 10, self.heap[0] >> 10, self.heap[1] >> 10,
                   self.total_requests(), HEAP_GROWTH >> 10),
                "%+d KiB" % (grew >> 10))

    def fd_list(self):
        out = []
        d = "/proc/%d/fd" % self.d.proc.pid
        try:
            for fd in sorted(os.listdir(d), key=int):
                try:
                    out.append("%s->%s" % (fd, os.readlink(os.path.join(
                        d, fd))))
                except OSError:
                    pass
        except OSError:
            pass
        return ", ".join(out)

    def stop_daemon(self):
        rc, secs, killed = self.d.stop(15.0)
        R.check(rc == 0 and not killed, "SIGTERM: exit 0 (%.2f s)" % secs,
                "exit %s after %.1f s%s" % (rc, secs,
                                            " (killed)" if killed else ""))
        log = ""
        try:
            with open(self.d.log_path, "rb") as f:
                log = f.read().decode("utf-8", "replace")
        except OSError:
            pass
        # a zip download fails only when its job is deleted under it
        deleted = {r.id for r in self.jobs.values() if r.delete_sent}
        bad = [l for l in log.splitlines()
               if re.search(r" 5\d\d \d+\.\dms|panic|assert|abort|"
                            r"Z job [0-9a-f]{32} failed", l, re.I) or (
                   re.search(r"frames\.zip of job ([0-9a-f]{32})", l) and
                   re.search(r"frames\.zip of job ([0-9a-f]{32})",
                             l).group(1) not in deleted)]
        R.check(not bad, "daemon log: no 5xx answer, panic, failed job or "
                "failed download (but of jobs deleted meanwhile)",
                "\n".join(bad[:10]))

    # --- figures -------------------------------------------------------------

    def heap_bytes(self):
        r = self.request("final", "GET", "/metrics")[0]
        m = re.search(r"^litblit_heap_bytes\s+(\d+)",
                      r.body.decode() if r else "", re.M)
        return int(m.group(1)) if m else None

    def total_requests(self):
        with self.stats.lock:
            return sum(len(v) for v in self.stats.lat.values())

    def figures(self):
        st = self.stats
        with st.lock:
            lat = {k: sorted(v) for k, v in st.lat.items()}
            counters = dict(st.counters)
        load_kinds = {k: v for k, v in lat.items()
                      if k not in ("final", "final-zip", "settle")}
        nreq = sum(len(v) for v in load_kinds.values())
        recs = list(self.jobs.values())
        fig = {
            "seconds": round(self.t_load, 1),
            "seed": self.args.seed,
            "clients": sum(c for _, _, c in self.roles()),
            "reference_render_s": round(self.ref_seconds, 1),
            "jobs_submitted": len(recs),
            "jobs_succeeded": sum(1 for r in recs if (
                r.verified or r.terminal) == "succeeded" and
                not (r.delete_sent and r.verified is None)),
            "jobs_canceled": sum(1 for r in recs
                                 if r.cancel_status == "canceled"),
            "jobs_deleted": sum(1 for r in recs if r.deleted),
            "invalid_submits": counters.get("invalid submits refused", 0),
            "frames_rendered": getattr(self, "frames_rendered", None),
            "frames_verified": self.verified_frames,
            "zip_entries_verified": self.verified_zip_entries,
            "requests": nreq,
            "requests_per_s": round(nreq / self.t_load, 1)
            if self.t_load else 0,
            "errors": st.nerrors,
            "latency_ms": {k: {"n": len(v),
                               "p50": round(pct(v, 0.5) * 1e3, 2),
                               "p99": round(pct(v, 0.99) * 1e3, 2)}
                           for k, v in sorted(lat.items())},
            "counters": counters,
        }
        load = [x for x in self.samples if x[0] <= self.t_load]
        if load:
            fig["rss_curve_kb"] = [
                load[min(len(load) - 1, int(len(load) * q / 10))][1]
                for q in range(11)]
        if getattr(self, "mem", None):
            warm, base, mx, peak2, end = self.mem
            fig.update({"warmup_s": round(warm, 1), "rss_warmup_kb": base,
                        "rss_max_kb": mx, "rss_max_second_half_kb": peak2,
                        "rss_end_kb": end,
                        "rss_growth_pct": round(100.0 * (peak2 - base) /
                                                base, 1)})
        if None not in getattr(self, "heap", (None,)):
            fig.update({"heap_idle_kb": self.heap[0] >> 10,
                        "heap_end_kb": self.heap[1] >> 10})
        if getattr(self, "after", None):
            fig.update({"fds_idle": self.idle[2], "fds_peak": self.fd_peak,
                        "fds_end": self.after[2],
                        "threads_idle": self.idle[1],
                        "threads_peak": self.thr_peak,
                        "threads_end": self.after[1]})
        return fig

    def print_figures(self):
        f = self.figures()
        lt.note("--- soak figures: %.0f s, seed %d, %d clients, 2 workers ---"
                % (f["seconds"], f["seed"], f["clients"]))
        lt.note("jobs: %d submitted, %d succeeded, %d canceled, %d deleted; "
                "%d invalid submits refused" % (
                    f["jobs_submitted"], f["jobs_succeeded"],
                    f["jobs_canceled"], f["jobs_deleted"],
                    f["invalid_submits"]))
        lt.note("frames rendered %s; checked against the CLI: %d frames, "
                "%d zip entries" % (f["frames_rendered"],
                                    f["frames_verified"],
                                    f["zip_entries_verified"]))
        lt.note("requests: %d in %.0f s (%.1f/s), %d errors" % (
            f["requests"], f["seconds"], f["requests_per_s"], f["errors"]))
        for k, v in f["latency_ms"].items():
            lt.note("  %-17s %7d   p50 %8.2f ms   p99 %8.2f ms"
                    % (k, v["n"], v["p50"], v["p99"]))
        for k, v in sorted(f["counters"].items()):
            lt.note("  %s: %d" % (k, v))
        if "rss_warmup_kb" in f:
            lt.note("RSS: %d kB at the end of the warm-up (%.0f s), max %d "
                    "kB (second half %d kB, %+.1f %%), %d kB at the end"
                    % (f["rss_warmup_kb"], f["warmup_s"], f["rss_max_kb"],
                       f["rss_max_second_half_kb"], f["rss_growth_pct"],
                       f["rss_end_kb"]))
            lt.note("RSS at every tenth of the run (kB): %s" % " ".join(
                str(x) for x in f.get("rss_curve_kb", [])))
        if "heap_idle_kb" in f:
            lt.note("live heap (litblit_heap_bytes): %d KiB idle, %d KiB "
                    "once every job ended" % (f["heap_idle_kb"],
                                              f["heap_end_kb"]))
        if "fds_idle" in f:
            lt.note("fds: %d idle, %d peak, %d at the end; threads: %d "
                    "idle, %d peak, %d at the end" % (
                        f["fds_idle"], f["fds_peak"], f["fds_end"],
                        f["threads_idle"], f["threads_peak"],
                        f["threads_end"]))
        if self.args.json:
            print("# figures-json: " + json.dumps(f, sort_keys=True),
                  flush=True)


def main():
    ap = argparse.ArgumentParser(description="Soak litblitd with "
                                 "concurrent clients, then check states, "
                                 "bytes, memory and descriptors.")
    ap.add_argument("--seconds", type=float, default=600.0,
                    help="how long the clients run (default 600)")
    ap.add_argument("--seed", type=int, default=1,
                    help="seed of the clients' choices (default 1)")
    ap.add_argument("--clients", type=int, default=16,
                    help="client threads, split between submitters, "
                    "pollers, event listeners, downloaders and cancellers "
                    "(default 16, at least 5)")
    ap.add_argument("--daemon", default=os.environ.get("LITBLITD", ""),
                    help="litblitd to test (default $LITBLITD)")
    ap.add_argument("--cli", default=os.environ.get("LITBLIT", ""),
                    help="litblit for the inputs and the reference renders "
                    "(default $LITBLIT)")
    ap.add_argument("--json", action="store_true",
                    help="also print the figures as one JSON line")
    ap.add_argument("--keep", action="store_true",
                    help="keep the temporary folder (state dir, log)")
    args = ap.parse_args()
    if not args.daemon or not os.access(args.daemon, os.X_OK):
        print("skip: no litblitd to test (--daemon or $LITBLITD: %r)"
              % args.daemon)
        return 77
    if not args.cli or not os.access(args.cli, os.X_OK):
        print("not ok - litblit CLI (--cli or $LITBLIT): %r" % args.cli)
        print("0 passed, 1 failed")
        return 1
    args.daemon = os.path.abspath(args.daemon)
    args.cli = os.path.abspath(args.cli)

    limit = int(args.seconds) + 420

    def on_alarm(signum, frame):
        raise TimeoutError("the soak took longer than %d s" % limit)

    signal.signal(signal.SIGALRM, on_alarm)
    signal.alarm(limit)
    tmp = tempfile.mkdtemp(prefix="litblitd-soak.")
    t0 = time.monotonic()
    soak = Soak(args, tmp)
    try:
        soak.run()
    except BaseException as e:  # noqa: BLE001 - a failure, then clean up
        R.fail("soak harness", "%s: %s\n%s" % (type(e).__name__, e,
                                               traceback.format_exc()))
    finally:
        signal.alarm(0)
        soak.stop.set()
        soak.sampling.set()
        lt.stop_all()
        if R.failed and getattr(soak, "d", None):
            lt.note("log of the daemon:\n%s" % soak.d.log_tail(40))
    try:
        if getattr(soak, "t_load", 0):
            soak.print_figures()
    except Exception as e:  # noqa: BLE001 - figures are best effort
        R.fail("figures", "%s: %s" % (type(e).__name__, e))
    if args.keep:
        lt.note("kept %s" % tmp)
    else:
        shutil.rmtree(tmp, ignore_errors=True)
    lt.note("total %.1f s" % (time.monotonic() - t0))
    return R.summary()


if __name__ == "__main__":
    sys.exit(main())
