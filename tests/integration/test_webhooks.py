#!/usr/bin/env python3
"""Webhooks (issue 28), against the real daemon and a receiver on loopback:

- Refusals: a job with a webhook on a daemon without webhook_hosts is 422
  saying so; a host not in webhook_hosts is 422 naming it; bad
  webhook_events are 422; webhook_hosts without webhook_secret does not
  start (exit 2).
- Delivery: the job's end is POSTed with webhook-id, webhook-timestamp
  and webhook-signature (v1, base64 HMAC-SHA256 of "id.timestamp.body"
  with the secret's bytes, Standard Webhooks), the body the job's status
  document. A 500 is tried again after about 5 s with the same id; the
  status document then says attempts 2, last_status 200, delivered; the
  metrics count it. A 302 is not followed.
- Events: canceled is delivered, and failed (a job over frame_timeout)
  with its error; a hook asking only for failed hears nothing of a job
  that succeeded; progress is delivered when asked for.
- A receiver that is down does not hold the job up, and the delivery
  survives a restart of the daemon (it arrives once the receiver is up).
"""

import base64
import hashlib
import hmac
import http.server
import json
import os
import socket
import sys
import threading
import time

sys.dont_write_bytecode = True
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import lbtest as lt  # noqa: E402
R = lt.Report()
SLOW = lt.SLOW
KEY = bytes(range(32))
SECRET = "whsec_" + base64.b64encode(KEY).decode()


class Receiver:
    """An HTTP server on 127.0.0.1 recording each POST; `answers` is the
    list of statuses to give in turn (then 200)."""

    def __init__(self, port=0):
        self.got = []
        self.answers = []
        self.cond = threading.Condition()
        rec = self

        class H(http.server.BaseHTTPRequestHandler):
            def do_POST(self):
                n = int(self.headers.get("Content-Length", "0"))
                body = self.rfile.read(n)
                with rec.cond:
                    st = rec.answers.pop(0) if rec.answers else 200
                    rec.got.append((self.path, dict(self.headers), body,
                                    time.monotonic()))
                    rec.cond.notify_all()
                self.send_response(st)
                if st == 302:
                    self.send_header("Location", "/elsewhere")
                self.send_header("Content-Length", "0")
                self.end_headers()

            def log_message(self, *a):
                pass
        self.srv = http.server.ThreadingHTTPServer(("127.0.0.1", port), H)
        self.port = self.srv.server_address[1]
        threading.Thread(target=self.srv.serve_forever, daemon=True).start()

    def url(self, path="/hook"):
        return "http://127.0.0.1:%d%s" % (self.port, path)

    def wait(self, n, timeout):
        deadline = time.monotonic() + timeout * SLOW
        with self.cond:
            while len(self.got) < n and time.monotonic() < deadline:
                self.cond.wait(0.1)
            return list(self.got)

    def close(self):
        self.srv.shutdown()
        self.srv.server_close()


def signature_ok(headers, body):
    mid, ts = headers.get("webhook-id", ""), headers.get("webhook-timestamp", "")
    want = base64.b64encode(hmac.new(KEY, ("%s.%s." % (mid, ts)).encode() +
                                     body, hashlib.sha256).digest()).decode()
    sigs = [s.split(",", 1)[1] for s in headers.get("webhook-signature", "").split()
            if s.startswith("v1,")]
    return mid.startswith("msg_") and abs(time.time() - int(ts or 0)) < 120 \
        and want in sigs


def start(exe, tmp, name, hosts="127.0.0.1", secret=SECRET, extra=""):
    conf = os.path.join(tmp, name + ".conf")
    with open(conf, "w") as f:
        f.write(extra)
        if hosts:
            f.write("webhook_hosts = %s\n" % hosts)
        if secret:
            f.write("webhook_secret = %s\n" % secret)
    d = lt.Daemon(exe, os.path.join(tmp, name + "-state"),
                  os.path.join(tmp, name + ".log"), workers=1, config=conf)
    d.start()
    return d


def job(ex, nm, name, frames=2, **kw):
    doc = {"name": name, "exemplar": ex, "normals": [nm], "frames": frames,
           "params": {"k": 4}}
    doc.update(kw)
    return doc


def refusals(exe, tmp, ex_png, nm_png):
    d = start(exe, tmp, "plain", hosts="", secret="")
    ex, nm = d.upload_id(ex_png), d.upload_id(nm_png)
    r = d.request("POST", "/api/v1/jobs",
                  body=job(ex, nm, "x", webhook="http://127.0.0.1:9/h"))
    err = (r.try_json() or {}).get("error", {})
    R.check(r.status == 422 and err.get("field") == "webhook" and
            "webhook_hosts is empty" in err.get("message", ""),
            "no webhook_hosts: a job with a webhook is 422 saying so", r)
    d.stop()
    d = start(exe, tmp, "hooks")
    ex, nm = d.upload_id(ex_png), d.upload_id(nm_png)
    for doc, what in (
            (job(ex, nm, "x", webhook="http://127.0.0.2:9/h"), "127.0.0.2"),
            (job(ex, nm, "x", webhook="http://localhost:9/h"), "localhost"),
            (job(ex, nm, "x", webhook="ftp://127.0.0.1/h"), "http://"),
            (job(ex, nm, "x", webhook="http://127.0.0.1:9/h",
                 webhook_events=["finished"]), "webhook_events[0]"),
            (job(ex, nm, "x", webhook_events=["failed"]), "only with")):
        r = d.request("POST", "/api/v1/jobs", body=doc)
        R.check(r.status == 422 and what in r.body.decode(),
                "refused, 422 naming %s" % what, r)
    conf = os.path.join(tmp, "nosecret.conf")
    with open(conf, "w") as f:
        f.write("webhook_hosts = 127.0.0.1\n")
    import subprocess
    p = subprocess.run(lt.WRAPPER + [exe, "-c", conf, "--listen",
                                     "127.0.0.1:%d" % lt.free_port(),
                                     "--state-dir", os.path.join(tmp, "ns")],
                       capture_output=True, timeout=20 * SLOW)
    R.check(p.returncode == 2 and b"webhook_secret" in p.stderr,
            "webhook_hosts without webhook_secret: exit 2 naming it",
            (p.returncode, p.stderr[-300:]))
    return d, ex, nm


def delivery(d, ex, nm, rec):
    rec.answers = [500]
    jid = d.submit(job(ex, nm, "hooked", webhook=rec.url()))
    got = rec.wait(1, 30)
    R.check(len(got) >= 1 and got[0][0] == "/hook",
            "the end is POSTed to the hook", [g[0] for g in got])
    if not got:
        return
    path, h, body, t1 = got[0]
    doc = json.loads(body)
    R.check(doc.get("id") == jid and doc.get("status") == "succeeded" and
            h.get("Content-Type") == "application/json",
            "the body is the job's status document (succeeded)",
            (doc.get("id"), doc.get("status")))
    R.check(signature_ok(h, body), "the Standard Webhooks signature checks "
            "out with the secret", {k: v for k, v in h.items()
                                    if k.startswith("webhook")})
    got = rec.wait(2, 30)
    R.check(len(got) >= 2 and got[1][1].get("webhook-id") == h.get("webhook-id")
            and 3.5 <= got[1][3] - t1 <= 30 and signature_ok(got[1][1], got[1][2]),
            "after the 500, tried again about 5 s later with the same id",
            [(g[1].get("webhook-id"), round(g[3] - t1, 2)) for g in got])
    time.sleep(0.3)
    st = d.job(jid).get("webhook", {})
    R.check(st.get("attempts") == 2 and st.get("last_status") == 200 and
            st.get("delivered") is True and st.get("url") == rec.url() and
            st.get("events") == ["succeeded", "failed", "canceled"],
            "the status document's webhook: attempts 2, last_status 200, "
            "delivered", st)
    R.check(d.metric("litblit_webhooks_total", '{result="delivered"}') == 1 and
            d.metric("litblit_webhook_attempts_total") == 2,
            "the metrics count the delivery and both tries",
            (d.metric("litblit_webhooks_total", '{result="delivered"}'),
             d.metric("litblit_webhook_attempts_total")))
    # a redirect is not followed
    n0 = len(rec.got)
    rec.answers = [302, 200]
    jid = d.submit(job(ex, nm, "redirected", webhook=rec.url("/moved")))
    got = rec.wait(n0 + 2, 30)
    R.check(all(g[0] != "/elsewhere" for g in got[n0:]) and
            len(got) >= n0 + 2 and got[n0 + 1][0] == "/moved",
            "a 302 is not followed: tried again at the same URL",
            [g[0] for g in got[n0:]])


def events(d, ex, nm, rec):
    n0 = len(rec.got)
    jid = d.submit(job(ex, nm, "only-failed", webhook=rec.url("/failed"),
                       webhook_events=["failed"]))
    d.wait_job(jid)
    big = d.submit(job(ex, nm, "to-cancel", frames=2000,
                       webhook=rec.url("/canceled")))
    time.sleep(0.3)
    d.request("POST", "/api/v1/jobs/%s/cancel" % big)
    got = rec.wait(n0 + 1, 30)
    new = got[n0:]
    R.check(len(new) >= 1 and new[0][0] == "/canceled" and
            json.loads(new[0][2]).get("status") == "canceled",
            "canceled is delivered", [g[0] for g in new])
    R.check(all(g[0] != "/failed" for g in new),
            "a hook for failed only hears nothing of a job that succeeded",
            [g[0] for g in new])
    n0 = len(rec.got)
    jid = d.submit(job(ex, nm, "progress", frames=600,
                       webhook=rec.url("/progress"),
                       webhook_events=["progress", "succeeded"]))
    d.wait_job(jid, timeout=60)
    # the end comes after the progress messages: wait for it
    deadline = time.monotonic() + 30 * SLOW
    kinds = []
    while time.monotonic() < deadline and "succeeded" not in kinds:
        got = rec.wait(len(rec.got) + 1, 1)
        kinds = [json.loads(g[2]).get("status") for g in got[n0:]
                 if g[0] == "/progress"]
    R.check("succeeded" in kinds and kinds.index("succeeded") >= 1 and
            all(k in ("queued", "running") for k in
                kinds[:kinds.index("succeeded")]),
            "progress (the job queued or running) and then the end are "
            "delivered when asked for", kinds)


def failed(exe, cli, tmp, rec):
    """A job that fails (its preparation over frame_timeout = 1: a 2048 px
    exemplar blurred at sigma 0.1) is delivered as failed."""
    d = start(exe, tmp, "failing", extra="frame_timeout = 1\n")
    ex_png, nm_png = lt.sample_pngs(cli, os.path.join(tmp, "big"), 2048)
    ex, nm = d.upload_id(ex_png), d.upload_id(nm_png)
    n0 = len(rec.got)
    jid = d.submit(job(ex, nm, "fails", frames=1, params={"sigma": 0.1},
                       webhook=rec.url("/failed-job")))
    got = rec.wait(n0 + 1, 60)
    new = [json.loads(g[2]) for g in got[n0:] if g[0] == "/failed-job"]
    R.check(len(new) == 1 and new[0].get("id") == jid and
            new[0].get("status") == "failed" and
            "frame_timeout" in (new[0].get("error") or ""),
            "a job that fails is delivered as failed, with its error",
            [(n.get("status"), (n.get("error") or "")[:80]) for n in new])
    d.stop()


def restart(d, ex, nm, tmp):
    # a port with nobody listening
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    url = "http://127.0.0.1:%d/late" % port
    t0 = time.monotonic()
    jid = d.submit(job(ex, nm, "down", frames=3, webhook=url))
    d.wait_job(jid)
    R.check(time.monotonic() - t0 < 10 * SLOW,
            "a receiver that is down does not hold the job up", time.monotonic() - t0)
    deadline = time.monotonic() + 10 * SLOW
    while time.monotonic() < deadline and \
            not d.job(jid).get("webhook", {}).get("attempts"):
        time.sleep(0.1)
    R.check(d.job(jid)["webhook"]["attempts"] >= 1 and
            d.job(jid)["webhook"]["last_status"] == 0 and
            not d.job(jid)["webhook"]["delivered"],
            "the first try found nobody (last_status 0)", d.job(jid)["webhook"])
    R.check(len(os.listdir(os.path.join(d.state_dir, "webhooks"))) == 1,
            "the delivery waits in STATE/webhooks", os.listdir(
                os.path.join(d.state_dir, "webhooks")))
    d.stop()
    late = Receiver(port)
    d.start()
    got = late.wait(1, 30)
    R.check(len(got) == 1 and json.loads(got[0][2]).get("id") == jid and
            signature_ok(got[0][1], got[0][2]),
            "after a restart the delivery arrives once the receiver is up",
            [g[0] for g in got])
    time.sleep(0.3)
    R.check(d.job(jid)["webhook"]["delivered"] is True and
            os.listdir(os.path.join(d.state_dir, "webhooks")) == [],
            "and it is delivered, nothing left in STATE/webhooks",
            d.job(jid)["webhook"])
    late.close()


def body(exe, cli, tmp):
    ex_png, nm_png = lt.sample_pngs(cli, os.path.join(tmp, "in"), 48)
    got = lt.section(R, "refusals", refusals, exe, tmp, ex_png, nm_png)
    if got is None:
        return
    d, ex, nm = got
    rec = Receiver()
    try:
        lt.section(R, "delivery", delivery, d, ex, nm, rec)
        lt.section(R, "events", events, d, ex, nm, rec)
        lt.section(R, "failed", failed, exe, cli, tmp, rec)
        lt.section(R, "restart", restart, d, ex, nm, tmp)
    finally:
        rec.close()


if __name__ == "__main__":
    sys.exit(lt.run_test(R, "webhooks", body))
