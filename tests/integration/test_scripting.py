#!/usr/bin/env python3
"""What a script writer expects of the API (issue 28), against the real
daemon:

- Pages. GET /api/v1/jobs?limit=N gives the newest N, a "next" URL and a
  Link: <...>; rel="next" header while others follow, none on the last
  page; following "next" walks every job once, newest first, even while
  jobs are added between the pages; a cursor that is no cursor is 400
  naming it; limit stays 1..1000.
- Query parameters. An unknown one is 400 bad_parameter naming it, on a
  route that takes others (saying which) and on one that takes none; the
  form's pages take any.
- Idempotency-Key on POST /api/v1/jobs. The same key and body give the
  first job again (202, same id, Idempotent-Replayed: true) and no second
  job; another body with the key is 422 idempotency_key_reused; the key is
  the client's (another token's same key makes its own job); concurrent
  requests with one key make one job, the others answered 409
  idempotency_key_in_use or with that job; a multipart submission too;
  keys survive a restart (same answer after it); a malformed key is 400.
- Waiting. GET /api/v1/jobs/{id} with Prefer: wait=N answers when the
  job ends (Preference-Applied: wait=N), or after N s with the job as it
  is then; ?wait=N alike; a malformed wait is 400. Eight waiting requests
  at once leave the daemon's two HTTP threads free (/healthz answers at
  once). GET .../animation.gif?wait=30 answers 200 with the GIF itself,
  not the 202 a plain GET gives while it is made.
"""

import json
import os
import sys
import threading
import time

sys.dont_write_bytecode = True
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import lbtest as lt  # noqa: E402
R = lt.Report()
T1 = "scripting-test-token-one-0123456789"
T2 = "scripting-test-token-two-0123456789"


def job_doc(ex, nm, name, frames=1):
    return {"name": name, "exemplar": ex, "normals": [nm], "frames": frames,
            "params": {"k": 4}}


def start(exe, tmp, name="d", tokens=True, extra=""):
    conf = os.path.join(tmp, name + ".conf")
    with open(conf, "w") as f:
        f.write(extra)
        if tokens:
            tf = os.path.join(tmp, name + ".tokens")
            with open(tf, "w") as t:
                t.write("%s\n%s\n" % (T1, T2))
            os.chmod(tf, 0o600)
            f.write("tokens_file = %s\n" % tf)
    d = lt.Daemon(exe, os.path.join(tmp, name + "-state"),
                  os.path.join(tmp, name + ".log"), workers=1, config=conf)
    d.token = T1 if tokens else None
    d.start()
    return d


def ids(doc):
    return [j["id"] for j in doc["jobs"]]


def pages(d, ex, nm):
    made = [d.submit(job_doc(ex, nm, "page-%d" % i)) for i in range(7)]
    r = d.request("GET", "/api/v1/jobs?limit=3")
    doc = r.json()
    R.check(r.status == 200 and ids(doc) == made[::-1][:3],
            "limit=3: the newest three, newest first", (r.status, ids(doc)))
    link = r.header("Link") or ""
    R.check(doc.get("next", "").startswith("/api/v1/jobs?limit=3&cursor=") and
            link == '<%s>; rel="next"' % doc.get("next"),
            "a page with more after it has next and a Link rel=next header",
            (doc.get("next"), link))
    # walk the pages while jobs are added between them
    seen, url, added = [], "/api/v1/jobs?limit=3", []
    while url:
        r = d.request("GET", url)
        doc = r.json()
        seen += ids(doc)
        url = doc.get("next")
        if url and len(added) < 2:
            added.append(d.submit(job_doc(ex, nm, "added-%d" % len(added))))
        if len(seen) > 50:
            break
    R.check(seen == made[::-1] and len(set(seen)) == len(seen),
            "following next walks every job once, newest first, while jobs "
            "are added between the pages", (seen, made[::-1]))
    R.check(r.header("Link") is None and "next" not in doc,
            "the last page has no next and no Link", (doc.keys(), r.header("Link")))
    top = ids(d.get_json("/api/v1/jobs?limit=2"))
    R.check(top == added[::-1], "the jobs added come first in a new walk",
            (top, added))
    st = d.get_json("/api/v1/jobs?status=succeeded&limit=1000")
    R.check(all(j["status"] == "succeeded" for j in st["jobs"]),
            "status filter with limit=1000", st["jobs"][:2])
    for q, what in (("cursor=nope", "cursor"), ("limit=0", "limit"),
                    ("limit=1001", "limit")):
        r = d.request("GET", "/api/v1/jobs?" + q)
        err = (r.try_json() or {}).get("error", {})
        R.check(r.status == 400 and err.get("code") == "bad_parameter" and
                err.get("field") == what,
                "?%s: 400 bad_parameter on %s" % (q, what), (r.status, err))
    # a cursor of another status filter's page still walks on
    r = d.request("GET", "/api/v1/jobs?status=queued&limit=1")
    R.check(r.status == 200, "status=queued&limit=1", r)


def query_params(d, ex_id):
    for path, name, takes in (
            ("/api/v1/jobs?limt=5", "limt", "status, limit, cursor"),
            ("/api/v1/info?verbose=1", "verbose", None),
            ("/api/v1/assets/%s?x=1" % ex_id, "x", None)):
        r = d.request("GET", path)
        err = (r.try_json() or {}).get("error", {})
        msg = err.get("message", "")
        R.check(r.status == 400 and err.get("code") == "bad_parameter" and
                err.get("field") == name and name in msg and
                ("takes none" in msg if takes is None else
                 "takes " + takes in msg),
                "GET %s: 400 bad_parameter naming %s" % (path, name),
                (r.status, err))
    r = d.request("GET", "/?job=abc", token="")
    R.check(r.status == 200, "the form's page takes any query (/?job=...)",
            r.status)
    r = d.request("GET", "/api/v1/jobs?limit=2")
    R.check(r.status == 200, "a known parameter still works", r.status)


def post(d, doc, key, token=None):
    h = {"Idempotency-Key": key} if key is not None else {}
    return d.request("POST", "/api/v1/jobs", body=doc, headers=h, token=token)


def count_jobs(d, token=None):
    r = d.request("GET", "/api/v1/jobs?limit=1000", token=token)
    return len(r.json()["jobs"])


def idempotency(d, ex, nm, ex_png, nm_png):
    doc = job_doc(ex, nm, "idem")
    n0 = count_jobs(d)
    a = post(d, doc, '"key-1"')
    b = post(d, doc, '"key-1"')
    R.check(a.status == 202 and b.status == 202 and
            a.json()["id"] == b.json()["id"] and
            b.header("Idempotent-Replayed") == "true" and
            a.header("Idempotent-Replayed") is None and
            b.header("Location") == "/api/v1/jobs/" + a.json()["id"],
            "the same key and body: 202 with the first job's id and "
            "Location, Idempotent-Replayed: true",
            (a.status, b.status, a.try_json(), b.try_json()))
    R.check(count_jobs(d) == n0 + 1, "and one job, not two",
            (n0, count_jobs(d)))
    c = post(d, dict(doc, name="other"), '"key-1"')
    R.check(c.status == 422 and lt.error_code(c) == "idempotency_key_reused",
            "the key with another body: 422 idempotency_key_reused", c)
    ex2 = d.request("POST", "/api/v1/assets", body=ex_png, token=T2,
                    headers={"Content-Type": "image/png"}).json()["id"]
    nm2 = d.request("POST", "/api/v1/assets", body=nm_png, token=T2,
                    headers={"Content-Type": "image/png"}).json()["id"]
    e = post(d, dict(doc, exemplar=ex2, normals=[nm2]), '"key-1"', token=T2)
    R.check(e.status == 202 and e.json()["id"] != a.json()["id"],
            "another client's same key makes its own job", e)
    bare = post(d, doc, "bare-token-key")
    again = post(d, doc, "bare-token-key")
    R.check(bare.status == 202 and again.json()["id"] == bare.json()["id"],
            "a bare (unquoted) key works alike", (bare, again))
    for bad in ('""', "x" * 256, 'a"b'):
        r = post(d, doc, bad)
        R.check(r.status == 400 and "Idempotency-Key" in r.body.decode(),
                "a malformed key (%r...) is 400 naming the header" % bad[:8], r)
    # concurrent: one job, the rest 409 or that job
    answers = []

    def send():
        answers.append(post(d, dict(doc, name="race"), '"key-race"'))
    ts = [threading.Thread(target=send) for _ in range(8)]
    for t in ts:
        t.start()
    for t in ts:
        t.join()
    made = {r.json()["id"] for r in answers if r.status == 202}
    others = [r for r in answers if r.status != 202]
    R.check(len(made) == 1 and all(
            r.status == 409 and lt.error_code(r) == "idempotency_key_in_use"
            and r.header("Retry-After") for r in others),
            "8 concurrent requests with one key: one job (%d answered 409 "
            "idempotency_key_in_use with Retry-After)" % len(others),
            [(r.status, r.body[:80]) for r in answers])
    # multipart: the same parts again are the same job
    ctype, body = lt.multipart([
        ("job", None, "application/json",
         json.dumps({"name": "idem-mp", "frames": 1,
                     "params": {"k": 4}}).encode()),
        ("exemplar", "exemplar.png", "image/png", ex_png),
        ("normal", "normals.png", "image/png", nm_png)])
    m1 = d.request("POST", "/api/v1/jobs", body=body,
                   headers={"Content-Type": ctype, "Idempotency-Key": '"mp"'})
    m2 = d.request("POST", "/api/v1/jobs", body=body,
                   headers={"Content-Type": ctype, "Idempotency-Key": '"mp"'})
    R.check(m1.status == 202 and m2.status == 202 and
            m1.json()["id"] == m2.json()["id"],
            "a multipart submission with a key, twice: one job", (m1, m2))
    return a.json()["id"]


def restart(d, ex, nm, first):
    rc, _, killed = d.stop()
    R.check(rc == 0 and not killed, "SIGTERM: exit 0", rc)
    d.start()
    r = post(d, job_doc(ex, nm, "idem"), '"key-1"')
    R.check(r.status == 202 and r.json()["id"] == first and
            r.header("Idempotent-Replayed") == "true",
            "after a restart the key gives the same job", r)
    r = post(d, job_doc(ex, nm, "idem2"), '"key-1"')
    R.check(r.status == 422, "and another body is still refused", r)
    log = os.path.join(d.state_dir, "idempotency.log")
    R.check(os.path.exists(log) and os.path.getsize(log) > 0,
            "the keys are in the state dir (idempotency.log)", log)


def brief(r):
    """A status document's status and progress, or the body's start."""
    doc = r.try_json()
    if isinstance(doc, dict) and "status" in doc:
        return (doc.get("status"), doc.get("progress"))
    return r.body[:200]


def waiting(d, ex, nm, big):
    SLOW = lt.SLOW
    # a job long enough to be waited for, on the daemon's one worker
    long_doc = dict(job_doc(ex, big, "long", frames=2000), params={"k": 64})
    jid = d.submit(long_doc)
    t0 = time.monotonic()
    r = d.request("GET", "/api/v1/jobs/" + jid, headers={"Prefer": "wait=1"})
    dt = time.monotonic() - t0
    R.check(r.status == 200 and r.json()["status"] in ("queued", "running")
            and 0.9 <= dt < 5 * SLOW and
            r.header("Preference-Applied") == "wait=1",
            "Prefer: wait=1 on a job that runs on: its status after about "
            "1 s (%.2f s)" % dt, (r.status, brief(r), dt))
    # eight waits at once hold no HTTP thread
    got = []

    def hold():
        got.append(d.request("GET", "/api/v1/jobs/%s?wait=3" % jid,
                             timeout=20))
    ts = [threading.Thread(target=hold) for _ in range(8)]
    for t in ts:
        t.start()
    time.sleep(0.5)
    t0 = time.monotonic()
    h = d.request("GET", "/healthz", token="")
    dt = time.monotonic() - t0
    for t in ts:
        t.join()
    R.check(h.status == 200 and dt < 1.0 * SLOW,
            "with 8 requests waiting, /healthz answers at once (%.3f s)" % dt,
            (h.status, dt))
    R.check(len(got) == 8 and all(g.status == 200 for g in got),
            "and each of the 8 waits is answered 200",
            [g.status for g in got])
    d.request("POST", "/api/v1/jobs/%s/cancel" % jid)
    # a job that ends while it is waited for
    jid = d.submit(job_doc(ex, big, "short", frames=300))
    t0 = time.monotonic()
    r = d.request("GET", "/api/v1/jobs/" + jid,
                  headers={"Prefer": "respond-async, wait=30"}, timeout=40)
    dt = time.monotonic() - t0
    R.check(r.status == 200 and r.json()["status"] == "succeeded" and
            r.json()["progress"]["done"] == 300 and 0.2 < dt < 20 * SLOW and
            r.header("Preference-Applied") == "wait=30",
            "Prefer: respond-async, wait=30: answered when the job "
            "succeeded (%.2f s)" % dt, (r.status, brief(r), dt))
    for hdrs, path, what in (({"Prefer": "wait=soon"}, "", "Prefer"),
                             ({}, "?wait=-1", "wait")):
        r = d.request("GET", "/api/v1/jobs/" + jid + path, headers=hdrs)
        err = (r.try_json() or {}).get("error", {})
        R.check(r.status == 400 and err.get("field") == what,
                "a malformed wait (%s) is 400 naming %s" % (hdrs or path, what),
                (r.status, err))
    r = d.request("GET", "/api/v1/jobs/%s/animation.gif" % jid)
    R.check(r.status == 202, "a plain GET of the animation: 202 while it "
            "is made", r.status)
    r = d.request("GET", "/api/v1/jobs/%s/animation.gif?wait=30" % jid,
                  timeout=40)
    R.check(r.status == 200 and r.body[:6] == b"GIF89a",
            "GET animation.gif?wait=30: 200 and the GIF itself",
            (r.status, r.body[:40]))
    jid = d.submit(job_doc(ex, nm, "webm", frames=4))
    d.wait_job(jid)
    r = d.request("GET", "/api/v1/jobs/%s/animation.webm" % jid,
                  headers={"Prefer": "wait=30"}, timeout=40)
    R.check(r.status == 200 and r.body[:4] == b"\x1a\x45\xdf\xa3",
            "GET animation.webm with Prefer: wait=30 (the first request): "
            "200 and the WebM", (r.status, r.body[:40]))


def outputs(d, ex, nm, exe, tmp):
    doc = dict(job_doc(ex, nm, "outputs", frames=3), layers=["final", "base"])
    jid = d.submit(doc)
    st = d.get_json("/api/v1/jobs/%s?wait=30" % jid)
    out = st.get("outputs", {})
    base = "/api/v1/jobs/" + jid
    R.check(out.get("layers") == {
        "final": {"url": base + "/frames/{n}.png", "frames_done": 3},
        "base": {"url": base + "/frames/{n}.png?layer=base",
                 "frames_done": 3}},
        "outputs.layers: each layer's URL template and frames done",
        out.get("layers"))
    R.check(out.get("zip") == base + "/frames.zip", "outputs.zip", out.get("zip"))
    anims = {a["format"]: a for a in out.get("animations", [])}
    R.check(sorted(anims) == ["gif", "mp4", "webm", "webp"] and
            all(not a["made"] and a["url"] == base + "/animation." + f
                for f, a in anims.items()),
            "outputs.animations: the four formats, none made yet", anims)
    for f in ("final", "base"):
        url = out["layers"][f]["url"].replace("{n}", "2")
        r = d.request("GET", url)
        R.check(r.status == 200 and r.body[:8] == b"\x89PNG\r\n\x1a\n",
                "the %s template with n = 2 is a PNG" % f, r.status)
    r = d.request("GET", base + "/animation.gif?wait=30", timeout=40)
    anims = {a["format"]: a["made"] for a in
             d.get_json(base)["outputs"]["animations"]}
    R.check(r.status == 200 and anims == {"gif": True, "mp4": False,
                                          "webm": False, "webp": False},
            "once the GIF is made, it says made", anims)
    # public_url: absolute URLs
    p = start(exe, tmp, "pub", tokens=False,
              extra="public_url = https://litblit.example.org/render\n")
    pex = p.upload_id(open(os.path.join(tmp, "in", "exemplar.png"), "rb").read())
    pnm = p.upload_id(open(os.path.join(tmp, "in", "normals.png"), "rb").read())
    pid = p.submit(job_doc(pex, pnm, "pub", frames=2))
    p.submit(job_doc(pex, pnm, "pub2", frames=1))
    st = p.get_json("/api/v1/jobs/%s?wait=30" % pid)
    pre = "https://litblit.example.org/render/api/v1/jobs/" + pid
    R.check(st["frames"][0]["url"] == pre + "/frames/0.png" and
            st["outputs"]["zip"] == pre + "/frames.zip" and
            st["outputs"]["layers"]["final"]["url"] == pre + "/frames/{n}.png"
            and st["outputs"]["animations"][0]["url"].startswith(pre),
            "public_url: the frames' and outputs' URLs are absolute",
            (st["frames"][:1], st["outputs"]))
    lst = p.get_json("/api/v1/jobs?limit=1")
    R.check(lst.get("next", "").startswith(
        "https://litblit.example.org/render/api/v1/jobs?limit=1&cursor="),
        "public_url: so is the next page's", lst.get("next"))
    p.stop()


def body(exe, cli, tmp):
    d = start(exe, tmp)
    ex_png, nm_png = lt.sample_pngs(cli, os.path.join(tmp, "in"), 48)
    ex = d.upload_id(ex_png)
    nm = d.upload_id(nm_png)
    lt.section(R, "pages", pages, d, ex, nm)
    lt.section(R, "query parameters", query_params, d, ex)
    lt.section(R, "outputs", outputs, d, ex, nm, exe, tmp)
    _, big_png = lt.sample_pngs(cli, os.path.join(tmp, "big"), 256)
    lt.section(R, "waiting", waiting, d, ex, nm, d.upload_id(big_png))
    first = lt.section(R, "idempotency", idempotency, d, ex, nm, ex_png, nm_png)
    if first:
        lt.section(R, "restart", restart, d, ex, nm, first)


if __name__ == "__main__":
    sys.exit(lt.run_test(R, "scripting", body))
