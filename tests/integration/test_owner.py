#!/usr/bin/env python3
"""Tokens own their data, the auth backoff, two small leaks (issue 23,
findings 7, 9, 10d, 10e):

- Ownership. With a tokens file of A, B and "admin C", a job belongs to
  the token that submitted it: for B, A's job is 404 no_such_job on every
  route that takes a job id (status, cancel, delete, frames, zip, export,
  events), exactly as an unknown id, and B's list does not show it; the
  admin sees it and can delete it. Assets stay content-addressed: B
  uploading A's bytes gets the same id and may then read them; otherwise
  A's asset is 404 no_such_asset for B, and a job or preview of B naming
  it is 422 unknown_asset, as for an asset that does not exist. Owners
  survive a restart.
- The backoff. Ten wrong tokens from 127.0.0.1, then the right token
  from 127.0.0.1 is still served (200); guesses spread over 51 addresses
  of one /24 (source-address binding on 127.0.0.0/8) get 429; a flood of
  300 fresh /24 networks does not evict the blocked one.
- A FIFO as tokens_file (or as the config file) stops the daemon at once
  with a message naming it, instead of hanging.
- Under server_tokens = off, /api/v1/openapi.json's info.version is "0",
  not the daemon's version.
"""

import http.client
import json
import os
import subprocess
import sys
import time

sys.dont_write_bytecode = True
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import lbtest as lt  # noqa: E402
R = lt.Report()
SLOW = lt.SLOW
TA = "owner-test-token-a-0123456789abcdef"
TB = "owner-test-token-b-0123456789abcdef"
TC = "owner-test-token-admin-0123456789ab"
UNKNOWN_JOB = "0123456789abcdef0123456789abcdef"


def write_tokens(tmp, name, lines):
    path = os.path.join(tmp, name)
    with open(path, "w") as f:
        f.write("".join(line + "\n" for line in lines))
    os.chmod(path, 0o600)
    return path


def daemon(exe, tmp, name, conf_text, workers=1):
    conf = os.path.join(tmp, name + ".conf")
    with open(conf, "w") as f:
        f.write(conf_text)
    return lt.Daemon(exe, os.path.join(tmp, "state-" + name),
                     os.path.join(tmp, name + ".log"), workers=workers,
                     config=conf)


def head_status(d, method, path, token, body=None, source=None):
    """Status and JSON error code of a request, reading only the head (an
    event stream stays open): (status, code)."""
    c = http.client.HTTPConnection("127.0.0.1", d.port, timeout=10 * SLOW,
                                   source_address=(source, 0) if source
                                   else None)
    h = {"Authorization": "Bearer " + token} if token else {}
    if body is not None:
        body = json.dumps(body).encode()
        h["Content-Type"] = "application/json"
    try:
        c.request(method, path, body=body, headers=h)
        r = c.getresponse()
        if r.getheader("Content-Type", "").startswith("text/event-stream"):
            return r.status, None, None
        data = r.read()
        try:
            doc = json.loads(data)
            err = doc.get("error") if isinstance(doc, dict) else None
            err = err if isinstance(err, dict) else {}
            return r.status, err.get("code"), err.get("message")
        except ValueError:
            return r.status, None, None
    finally:
        c.close()


def job_routes(jid):
    base = "/api/v1/jobs/" + jid
    return [("GET", base), ("GET", base + "/frames/0.png"),
            ("GET", base + "/frames/0.png?layer=final"),
            ("GET", base + "/frames.zip"), ("GET", base + "/animation.gif"),
            ("GET", base + "/events"), ("POST", base + "/cancel"),
            ("DELETE", base)]


def ownership(exe, cli, tmp):
    ex, nm = lt.sample_pngs(cli, os.path.join(tmp, "in"), 48)
    toks = write_tokens(tmp, "own.tokens", [TA, TB, "admin " + TC])
    d = daemon(exe, tmp, "own", "tokens_file = %s\n" % toks)
    d.start()
    d.token = TA
    ea, na = d.upload_id(ex), d.upload_id(nm)
    jid = d.submit({"name": "a-secret-shot", "exemplar": ea, "normals": na,
                    "frames": 2})
    d.wait_job(jid, timeout=120)
    R.check(head_status(d, "GET", "/api/v1/jobs/" + jid, TA)[0] == 200,
            "A sees its own job", "")
    # every route with A's job id: B gets what an unknown id gets
    for method, path in job_routes(jid):
        got = head_status(d, method, path, TB)
        want = head_status(d, method, path.replace(jid, UNKNOWN_JOB), TB)
        R.check(got[0] == 404 and got[1] == "no_such_job" and
                got[2] == (want[2] or "").replace(UNKNOWN_JOB, jid),
                "B: %s %s is 404 no_such_job, as an unknown id" % (
                    method, path.replace(jid, "{A's job}")), (got, want))
    doc = d.request("GET", "/api/v1/jobs/" + jid, token=TA).try_json() or {}
    la = d.request("GET", "/api/v1/jobs", token=TA).json()["jobs"]
    R.check(doc.get("status") == "succeeded" and
            [j["id"] for j in la] == [jid],
            "A's job is still there, succeeded, after B's DELETE and "
            "cancel", (doc.get("status"), la))
    lb = d.request("GET", "/api/v1/jobs", token=TB).json()["jobs"]
    la = d.request("GET", "/api/v1/jobs", token=TA).json()["jobs"]
    R.check(lb == [] and [j["id"] for j in la] == [jid],
            "B's list is empty, A's has its job", (lb, la))
    # A's assets: 404 for B, and unusable by id
    for aid in (ea, na):
        st, code, _ = head_status(d, "GET", "/api/v1/assets/" + aid, TB)
        R.check(st == 404 and code == "no_such_asset",
                "B: GET of A's asset is 404 no_such_asset", (st, code))
    r = d.request("GET", "/api/v1/assets/" + ea, token=TA)
    R.check(r.status == 200 and r.body == ex, "A reads its exemplar", r)
    fake = "sha256:" + "0" * 64
    st, code, msg = head_status(d, "POST", "/api/v1/jobs", TB,
                                {"exemplar": ea, "normals": na})
    _, _, msg_unknown = head_status(d, "POST", "/api/v1/jobs", TB,
                                    {"exemplar": fake, "normals": na})
    R.check(st == 422 and code == "unknown_asset" and
            msg == (msg_unknown or "").replace(fake, ea),
            "B: a job naming A's assets is 422 unknown_asset, the answer "
            "for an asset that does not exist", (st, code, msg, msg_unknown))
    st, code, _ = head_status(d, "POST", "/api/v1/preview", TB,
                              {"job": {"exemplar": ea, "normals": na}})
    R.check(st == 422 and code == "unknown_asset",
            "B: a preview naming A's assets is 422 unknown_asset",
            (st, code))
    # the same bytes: the same id, free, and then B's too
    r = d.request("POST", "/api/v1/assets", body=ex, token=TB,
                  headers={"Content-Type": "image/png"})
    R.check(r.status == 200 and r.json()["id"] == ea,
            "B uploading A's exemplar bytes: 200 with the same id", r)
    r = d.request("GET", "/api/v1/assets/" + ea, token=TB)
    R.check(r.status == 200 and r.body == ex,
            "then B reads the exemplar", r)
    st, _, _ = head_status(d, "GET", "/api/v1/assets/" + na, TB)
    R.check(st == 404, "but still not A's normal map", st)
    # B's own job, with a multipart upload of the normal map
    ctype, body = lt.multipart([
        ("job", None, "application/json",
         json.dumps({"exemplar": ea, "frames": 1}).encode()),
        ("normal", "n.png", "image/png", nm)])
    r = d.request("POST", "/api/v1/jobs", body=body, token=TB,
                  headers={"Content-Type": ctype})
    R.check(r.status == 202, "B submits a job of its own (multipart)", r)
    jb = r.json()["id"] if r.status == 202 else None
    if jb:
        d.token = TB
        d.wait_job(jb, timeout=120)
        st, _, _ = head_status(d, "GET", "/api/v1/assets/" + na, TB)
        R.check(st == 200, "B uploaded the normal map as a part: it reads "
                "it now", st)
        R.check(head_status(d, "GET", "/api/v1/jobs/%s/frames/0.png" % jb,
                            TA)[0] == 404, "A: B's frame is 404", "")
    # the admin sees everything
    lc = d.request("GET", "/api/v1/jobs", token=TC).json()["jobs"]
    R.check(sorted(j["id"] for j in lc) == sorted(x for x in (jid, jb) if x),
            "the admin's list has both jobs", lc)
    R.check(head_status(d, "GET", "/api/v1/jobs/%s/frames/0.png" % jid,
                        TC)[0] == 200, "the admin reads A's frame", "")
    R.check(head_status(d, "GET", "/api/v1/assets/" + na, TC)[0] == 200,
            "the admin reads A's asset", "")
    # a restart keeps the owners
    d.stop()
    d.start()
    R.check(head_status(d, "GET", "/api/v1/jobs/" + jid, TB)[0] == 404 and
            head_status(d, "GET", "/api/v1/jobs/" + jid, TA)[0] == 200,
            "after a restart, A's job is still A's only", "")
    R.check(head_status(d, "GET", "/api/v1/assets/" + ea, TB)[0] == 200,
            "after a restart, B still reads the bytes it uploaded", "")
    R.check(head_status(d, "DELETE", "/api/v1/jobs/" + jid, TC)[0] == 204,
            "the admin deletes A's job: 204", "")
    R.check(head_status(d, "GET", "/api/v1/jobs/" + jid, TA)[0] == 404,
            "then it is gone for A", "")
    d.stop()


def backoff(exe, cli, tmp):
    toks = write_tokens(tmp, "bo.tokens", [TA])
    d = daemon(exe, tmp, "bo", "tokens_file = %s\n" % toks)
    d.start()
    got = [head_status(d, "GET", "/api/v1/jobs",
                       "wrong-token-%02d-xxxxxxxxxxxx" % i)[0]
           for i in range(12)]
    R.check(got[:10] == [401] * 10 and got[10:] == [429, 429],
            "ten wrong tokens from 127.0.0.1: 401 each, then 429", got)
    st = head_status(d, "GET", "/api/v1/jobs", TA)[0]
    R.check(st == 200, "meanwhile the right token from 127.0.0.1 is "
            "served: 200", st)
    # 459 guesses over 51 addresses of 127.0.2.0/24, 9 each: slowed
    seen = []
    for i in range(459):
        src = "127.0.2.%d" % (1 + i % 51)
        seen.append(head_status(d, "GET", "/api/v1/jobs",
                                "guess-%04d-xxxxxxxxxxxx" % i, source=src)[0])
        if seen[-1] == 429 and seen.count(429) >= 20:
            break
    first = seen.index(429) if 429 in seen else None
    R.check(first is not None and first <= 10 and
            set(seen[first:]) == {429},
            "guesses spread over 51 addresses of one /24: 429 from the "
            "eleventh on (%s guesses, first 429 at %s)" % (len(seen), first),
            seen[:30])
    st = head_status(d, "GET", "/api/v1/jobs", TA, source="127.0.2.7")[0]
    R.check(st == 200, "the right token from that network: 200", st)
    # 300 fresh networks, one wrong token each: the block stays
    for i in range(300):
        head_status(d, "GET", "/api/v1/jobs", "flood-%04d-xxxxxxxxxxxx" % i,
                    source="127.%d.%d.1" % (10 + i // 250, i % 250))
    st, code, _ = head_status(d, "GET", "/api/v1/jobs",
                              "after-flood-xxxxxxxxxxxx", source="127.0.2.9")
    R.check(st == 429 and code == "too_many_failures",
            "after 300 other networks failed once each, 127.0.2.0/24 is "
            "still refused (not evicted)", (st, code))
    st = head_status(d, "GET", "/api/v1/jobs", "other-net-xxxxxxxxxxxx",
                     source="127.0.3.1")[0]
    R.check(st == 401, "a wrong token from another network: 401", st)
    d.stop()


def fifo(exe, cli, tmp):
    for what in ("tokens_file", "config"):
        pipe = os.path.join(tmp, what + ".fifo")
        os.mkfifo(pipe, 0o600)
        if what == "config":
            conf = pipe
        else:
            conf = os.path.join(tmp, "fifo.conf")
            with open(conf, "w") as f:
                f.write("tokens_file = %s\n" % pipe)
        argv = lt.WRAPPER + [exe, "-c", conf, "--listen",
                             "127.0.0.1:%d" % lt.free_port(), "--state-dir",
                             os.path.join(tmp, "state-fifo")]
        t0 = time.monotonic()
        p = subprocess.Popen(argv, stdin=subprocess.DEVNULL,
                             stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
        try:
            out, _ = p.communicate(timeout=2 * SLOW)
            took = time.monotonic() - t0
            text = out.decode("utf-8", "replace")
            R.check(p.returncode == 2 and took < 1.0 * SLOW and
                    pipe in text and "not a regular file" in text,
                    "a FIFO as %s: exit 2 within a second (%.2f s), naming "
                    "it as not a regular file" % (what, took),
                    (p.returncode, text[-300:]))
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()
            R.fail("a FIFO as %s: exit 2 within a second" % what,
                   "still running after 2 s (killed)")


def version(exe, cli, tmp):
    d = daemon(exe, tmp, "ver", "server_tokens = on\n")
    d.start()
    shown = d.get_json("/api/v1/openapi.json")["info"]["version"]
    d.stop()
    d = daemon(exe, tmp, "nover", "server_tokens = off\n")
    d.start()
    r = d.request("GET", "/api/v1/openapi.json")
    v = r.json()["info"]["version"] if r.status == 200 else None
    R.check(shown not in ("", "0") and v == "0",
            "server_tokens = off: openapi.json's info.version is \"0\" "
            "(with it on: %s)" % shown, (shown, v))
    etag = r.header("ETag")
    r2 = d.request("GET", "/api/v1/openapi.json",
                   headers={"If-None-Match": etag or "x"})
    R.check(r2.status == 304, "its own ETag revalidates: 304", r2)
    d.stop()


def body(exe, cli, tmp):
    lt.section(R, "ownership", ownership, exe, cli, tmp)
    lt.section(R, "backoff", backoff, exe, cli, tmp)
    lt.section(R, "FIFO", fifo, exe, cli, tmp)
    lt.section(R, "openapi version", version, exe, cli, tmp)


if __name__ == "__main__":
    sys.exit(lt.run_test(R, "owner", body))
