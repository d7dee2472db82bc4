#!/usr/bin/env python3
"""Safe beside a browser and on a network (issue 15). Where requests come
from: a token-less loopback daemon must not be driven by a web page the
user visits.

- DNS rebinding: a request naming another host (Host: evil.example:PORT)
  gets 421 misdirected_request, for reads and deletes alike; addresses,
  localhost and allowed_hosts names are served.
- CSRF: a POST or DELETE with a foreign Origin, or Sec-Fetch-Site:
  cross-site, gets 403 cross_origin; same-origin ones are served.
- A multipart submission stores nothing unless its job is accepted.
- CORS, with cors_origins set: the listed origin's preflight is answered
  (Access-Control-Allow-*, Authorization allowed) and its requests carry
  Access-Control-Allow-Origin; another origin's preflight gets 403.

Bytes that are no UTF-8 in a path, a query or a file name, or UTF-8 cut
mid-character, get the error they call for, in valid JSON: not a 503
out_of_memory that clients retry for ever.

A PNG upload with data after IEND (an HTML payload) or with ancillary
chunks over 1 MiB (a private chunk of 2 MiB) is refused with 400 bad_png
and stored nowhere.

A job over max_job_cost gets 422 naming its cost and the budget, and a
multipart one stores nothing.

A gray or gray+alpha normal map is refused when the job is submitted
(422 naming normals), not when it renders.

A DELETE of a running job answers at once (the job reads "deleting"
until the frames in progress end), so it never holds an HTTP thread.

And with tokens: a tokens file of short tokens, or one that is not a
regular file (/dev/zero), stops the daemon with an error naming it; a
request without a token learns nothing of the routes under /api/ (401,
not 404 or 405); ten wrong tokens from one address within a minute put
it in a backoff (429 with Retry-After for wrong tokens; the right token
is still served); assets are served Cache-Control: private.

Every check asserts what a client sees: status codes, error codes,
headers, and the assets the state dir holds.
"""

import os
import re
import sys
import time

sys.dont_write_bytecode = True
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import lbtest as lt  # noqa: E402
R = lt.Report()

APP = "https://studio.example"


def parts(ex, nm, job=b'{"frames": 1}'):
    return lt.multipart([("job", None, "application/json", job),
                         ("exemplar", "ex.png", "image/png", ex),
                         ("normal", "nm.png", "image/png", nm)])


def hosts(d):
    port = d.port
    jid = d.submit({"exemplar": d.upload_id(EX), "normals": d.upload_id(NM),
                    "frames": 1})
    for host in ("evil.example:%d" % port, "evil.example",
                 "127.0.0.1.evil.example:%d" % port, "127.0.0.1:1"):
        r = d.request("GET", "/api/v1/jobs", headers={"Host": host})
        R.check(r.status == 421 and lt.error_code(r) == "misdirected_request",
                "GET with Host %s: 421 misdirected_request" % host, r)
    r = d.request("DELETE", "/api/v1/jobs/" + jid,
                  headers={"Host": "evil.example:%d" % port,
                           "Origin": "http://evil.example:%d" % port})
    R.check(r.status == 421, "DELETE with a rebound Host: 421", r)
    R.check(d.request("GET", "/api/v1/jobs/" + jid).status == 200,
            "the job is still there after the rebound DELETE", "")
    for host in ("127.0.0.1:%d" % port, "localhost:%d" % port,
                 "LOCALHOST:%d" % port, "127.0.0.1", "[::1]:%d" % port):
        r = d.request("GET", "/api/v1/jobs", headers={"Host": host})
        R.check(r.status == 200, "GET with Host %s: 200" % host, r)
    r = d.request("GET", "/healthz", headers={"Host": "evil.example"})
    R.check(r.status == 421, "even /healthz answers only its own hosts", r)


def csrf(d):
    port = d.port
    before = lt.stored_assets(d)
    ctype, body = parts(EX, NM)
    for name, hdrs in (
            ("a foreign Origin", {"Origin": "https://evil.example"}),
            ("Sec-Fetch-Site: cross-site", {"Sec-Fetch-Site": "cross-site"}),
            ("Origin null (a sandboxed page)", {"Origin": "null"}),
            ("a foreign Origin on the right port",
             {"Origin": "http://evil.example:%d" % port})):
        h = dict(hdrs, **{"Content-Type": ctype})
        r = d.request("POST", "/api/v1/jobs", body=body, headers=h)
        R.check(r.status == 403 and lt.error_code(r) == "cross_origin",
                "multipart POST with %s: 403 cross_origin" % name, r)
    R.check(lt.stored_assets(d) == before, "the refused uploads stored nothing",
            "%d assets before, %d after" % (len(before), len(lt.stored_assets(d))))
    jid = d.submit({"exemplar": d.upload_id(EX), "normals": d.upload_id(NM),
                    "frames": 1})
    r = d.request("DELETE", "/api/v1/jobs/" + jid,
                  headers={"Origin": "https://evil.example"})
    R.check(r.status == 403, "DELETE with a foreign Origin: 403", r)
    R.check(d.request("GET", "/api/v1/jobs/" + jid).status == 200,
            "the job is still there after the cross-site DELETE", "")
    # the form's own requests: same origin, Sec-Fetch-Site same-origin
    h = {"Content-Type": ctype, "Origin": "http://127.0.0.1:%d" % port,
         "Sec-Fetch-Site": "same-origin"}
    r = d.request("POST", "/api/v1/jobs", body=body, headers=h)
    R.check(r.status == 202, "a same-origin multipart POST: 202", r)
    r = d.request("DELETE", "/api/v1/jobs/" + jid,
                  headers={"Origin": "http://localhost:%d" % port,
                           "Host": "localhost:%d" % port})
    R.check(r.status == 204, "a same-origin DELETE: 204", r)
    r = d.request("GET", "/api/v1/jobs",
                  headers={"Origin": "https://evil.example",
                           "Sec-Fetch-Site": "cross-site"})
    R.check(r.status == 200 and r.header("Access-Control-Allow-Origin") is None,
            "a cross-site GET is answered without CORS headers (the page "
            "cannot read it)", r)


def refused_job(d):
    before = lt.stored_assets(d)
    fresh_ex = lt.png_variant(EX, "refused")  # other bytes, another asset id
    ctype, body = parts(fresh_ex, NM, job=b'{"bogus": 1}')
    r = d.request("POST", "/api/v1/jobs", body=body,
                  headers={"Content-Type": ctype})
    R.check(r.status == 422, "a multipart job with an unknown field: 422", r)
    ctype, body = parts(fresh_ex, NM, job=b'{"frames": 100000}')
    r = d.request("POST", "/api/v1/jobs", body=body,
                  headers={"Content-Type": ctype})
    R.check(r.status == 422, "a multipart job over the frame limit: 422", r)
    R.check(lt.stored_assets(d) == before, "a refused multipart job stored nothing",
            "%d assets before, %d after" % (len(before), len(lt.stored_assets(d))))
    ctype, body = parts(fresh_ex, NM)
    r = d.request("POST", "/api/v1/jobs", body=body,
                  headers={"Content-Type": ctype})
    R.check(r.status == 202 and len(lt.stored_assets(d)) == len(before) + 1,
            "an accepted one stores its new exemplar", r)


def allowed(d):
    port = d.port
    for host in ("litblit.example.org", "litblit.example.org:%d" % port,
                 "render.lan"):
        r = d.request("GET", "/api/v1/jobs", headers={"Host": host})
        R.check(r.status == 200, "allowed_hosts: Host %s is served" % host, r)
    r = d.request("GET", "/api/v1/jobs", headers={"Host": "other.example"})
    R.check(r.status == 421, "allowed_hosts: another name still gets 421", r)


def server_header(plain, quiet):
    a = plain.request("GET", "/healthz").header("Server") or ""
    b = quiet.request("GET", "/healthz").header("Server") or ""
    R.check(a.startswith("litblitd/"), "Server names the version by default", a)
    R.check(b == "litblitd", "server_tokens = off: Server is litblitd alone", b)


def settled(d, method, path, times=1):
    """The answer to the request once `times` in a row were answered (a
    connection over max_connections_per_client is reset until the daemon
    has seen the earlier ones close), or None after 10 s."""
    deadline = time.monotonic() + 10 * lt.SLOW
    got, r = 0, None
    while got < times and time.monotonic() < deadline:
        try:
            r = d.request(method, path)
            got += 1
        except OSError:
            got = 0
            time.sleep(0.1)
    return r if got >= times else None


def caps(d):
    import socket
    # a job that runs for seconds (two 1024^2 frames of three layers at
    # zlib level 9, k = 100: a cost of 197, within max_job_cost = 300), so
    # that its streams stay open: a stream of a job that is done ends at
    # once
    jid = d.submit({"exemplar": d.upload_id(EX), "normals": d.upload_id(BIG),
                    "frames": 2, "layers": ["final", "base", "detail"],
                    "params": {"k": 100}, "output": {"compression": 9}})
    held = []
    for _ in range(2):
        c = d.connect()
        c.request("GET", "/api/v1/jobs/%s/events" % jid)
        held.append(c)
        R.check(c.getresponse().status == 200, "an event stream opens", "")
    r = d.request("GET", "/api/v1/jobs/%s/events" % jid)
    R.check(r.status == 429 and lt.error_code(r) == "too_many_streams" and
            r.header("Retry-After") is not None,
            "max_event_streams = 2: a third stream gets 429 too_many_streams "
            "with Retry-After", r)
    # the job goes, so its streams end (the daemon sees a stream's
    # client leave only when it next writes to it)
    # the 429's connection may still count against the cap until the
    # daemon sees it close: over the cap, a connection is reset at once
    settled(d, "DELETE", "/api/v1/jobs/" + jid)
    for c in held:
        c.close()
    deadline = time.monotonic() + 60 * lt.SLOW
    while time.monotonic() < deadline:
        try:
            if d.request("GET", "/api/v1/jobs/" + jid).status == 404:
                break
        except OSError:
            pass  # over max_connections_per_client while they close
        time.sleep(0.05)
    socks = []
    for _ in range(6):
        s = socket.create_connection(("127.0.0.1", d.port), timeout=5)
        socks.append(s)
    closed = 0
    for s in socks:
        s.settimeout(1.0)
        try:
            closed += s.recv(1) == b""
        except socket.timeout:
            pass
        except OSError:
            closed += 1
    R.check(closed >= 2, "max_connections_per_client = 4: connections past "
            "the cap are closed at once (%d of 6)" % closed, closed)
    for s in socks:
        s.close()
    ok = settled(d, "GET", "/healthz", times=4) is not None
    R.check(ok, "once they are closed the peer is served again", "")


def budget(d):
    ex, nm = d.upload_id(EX), d.upload_id(BIG)
    # 1024 x 1024 = 1.05 megapixels: 2000 frames x (1 layer + 200/100) = 6291
    r = d.request("POST", "/api/v1/jobs",
                  body={"exemplar": ex, "normals": nm, "frames": 2000})
    msg = ((r.try_json() or {}).get("error") or {}).get("message", "")
    R.check(r.status == 422 and "max_job_cost of 300" in msg and
            "costs 6291" in msg,
            "max_job_cost = 300: a 2000-frame job (cost 6291) gets 422 naming "
            "both", r)
    before = lt.stored_assets(d)
    ctype, body = parts(lt.png_variant(EX, "budget"), BIG, job=b'{"frames": 2000}')
    r = d.request("POST", "/api/v1/jobs", body=body,
                  headers={"Content-Type": ctype})
    R.check(r.status == 422 and lt.stored_assets(d) == before,
            "the same job as multipart: 422, its files not stored", r)
    r = d.request("POST", "/api/v1/jobs",
                  body={"exemplar": ex, "normals": d.upload_id(NM),
                        "frames": 100})
    R.check(r.status == 202, "a 100-frame job of 48^2 (cost 0.7) is taken", r)


def cors(d):
    r = d.request("OPTIONS", "/api/v1/jobs",
                  headers={"Origin": APP,
                           "Access-Control-Request-Method": "POST",
                           "Access-Control-Request-Headers":
                           "authorization, content-type"})
    allow_h = (r.header("Access-Control-Allow-Headers") or "").lower()
    R.check(r.status == 204 and
            r.header("Access-Control-Allow-Origin") == APP and
            "authorization" in allow_h and
            "POST" in (r.header("Access-Control-Allow-Methods") or ""),
            "a listed origin's preflight: 204 with Access-Control-Allow-*",
            r)
    r = d.request("OPTIONS", "/api/v1/jobs",
                  headers={"Origin": "https://evil.example",
                           "Access-Control-Request-Method": "POST"})
    R.check(r.status == 403 and r.header("Access-Control-Allow-Origin") is None,
            "another origin's preflight: 403, no CORS headers", r)
    ctype, body = parts(EX, NM)
    r = d.request("POST", "/api/v1/jobs", body=body,
                  headers={"Content-Type": ctype, "Origin": APP,
                           "Sec-Fetch-Site": "cross-site"})
    R.check(r.status == 202 and r.header("Access-Control-Allow-Origin") == APP
            and "Location" in (r.header("Access-Control-Expose-Headers") or ""),
            "a listed origin's cross-site POST: 202 with "
            "Access-Control-Allow-Origin", r)
    r = d.request("GET", "/api/v1/info", headers={"Origin": APP})
    R.check(r.status == 200 and r.header("Access-Control-Allow-Origin") == APP
            and "Origin" in (r.header("Vary") or ""),
            "its GETs carry Access-Control-Allow-Origin and Vary: Origin", r)


def start_fails(exe, tmp, name, conf_text, want):
    conf = os.path.join(tmp, name + ".conf")
    with open(conf, "w") as f:
        f.write(conf_text)
    d = lt.Daemon(exe, os.path.join(tmp, "state-" + name),
                  os.path.join(tmp, name + ".log"), config=conf)
    try:
        d.start()
    except lt.DaemonError as e:
        return want in str(e), str(e)[-300:]
    d.stop()
    return False, "it started"


def tokens(exe, tmp):
    short = os.path.join(tmp, "short.tokens")
    with open(short, "w") as f:
        f.write("abcde\n")
    os.chmod(short, 0o600)
    ok, detail = start_fails(exe, tmp, "short", "tokens_file = %s\n" % short,
                             "a token of 5 characters is too easy to guess")
    R.check(ok, "a 5-character token stops the daemon, naming the line", detail)
    ok, detail = start_fails(exe, tmp, "zero", "tokens_file = /dev/zero\n",
                             "/dev/zero is not a regular file")
    R.check(ok, "tokens_file = /dev/zero stops the daemon at once", detail)
    good = os.path.join(tmp, "good.tokens")
    token = "sec-test-token-0123456789abcdef"
    with open(good, "w") as f:
        f.write(token + "\n")
    os.chmod(good, 0o600)
    conf = os.path.join(tmp, "good.conf")
    with open(conf, "w") as f:
        f.write("tokens_file = %s\n" % good)
    d = lt.Daemon(exe, os.path.join(tmp, "state-good"),
                  os.path.join(tmp, "good.log"), config=conf)
    d.start()
    for method, path in (("GET", "/api/v1/nothing-here"),
                         ("PUT", "/api/v1/jobs"),
                         ("GET", "/api/v1/jobs/0123/frames/0.png")):
        r = d.request(method, path)
        R.check(r.status == 401, "without a token, %s %s: 401 (the routes "
                "stay unknown)" % (method, path), r)
    d.token = token
    R.check(d.request("GET", "/api/v1/nothing-here").status == 404,
            "with the token the same path is 404", "")
    # a backoff after wrong tokens: ten within a minute, then 429
    got = [d.request("GET", "/api/v1/jobs", token="wrong-token-%02d-xxxxxxxx" % i).status
           for i in range(10)]
    R.check(got == [401] * 10, "ten wrong tokens: 401 each", got)
    r = d.request("GET", "/api/v1/jobs", token="wrong-token-10-xxxxxxxx")
    wait = r.header("Retry-After")
    R.check(r.status == 429 and lt.error_code(r) == "too_many_failures" and wait,
            "the eleventh: 429 too_many_failures with Retry-After", r)
    r = d.request("GET", "/api/v1/jobs")
    R.check(r.status == 200, "meanwhile the right token is served", r)
    time.sleep(int(wait or 1) + 0.2)
    r = d.request("GET", "/api/v1/jobs")
    R.check(r.status == 200, "after Retry-After the right token is served", r)
    aid = d.upload_id(EX)
    r = d.request("GET", "/api/v1/assets/" + aid)
    cc = r.header("Cache-Control") or ""
    R.check(r.status == 200 and cc.startswith("private"),
            "behind a token an asset is Cache-Control: private", cc)
    d.stop()


def utf8(d):
    import json
    jid = d.submit({"exemplar": d.upload_id(EX), "normals": d.upload_id(NM),
                    "frames": 1})
    d.wait_job(jid, timeout=30)
    for path, want in (("/api/v1/jobs/%ff", 404),
                       ("/api/v1/jobs/abc%e2%82", 404),
                       ("/api/v1/jobs/%s/frames/0.png?layer=%%ff" % jid, 400)):
        r = d.request("GET", path)
        try:
            doc = json.loads(r.body.decode("utf-8"))
        except ValueError:
            doc = None
        R.check(r.status == want and doc is not None and
                r.header("Retry-After") is None,
                "GET %s: %d with a JSON error, no Retry-After" % (path, want),
                r)
    bad = EX[:100]  # not a whole PNG: the reply quotes the file name
    ctype, body = lt.multipart([("job", None, "application/json", b"{}"),
                                ("exemplar", "caf\xe9.png", "image/png", bad),
                                ("normal", "nm.png", "image/png", NM)])
    body = body.replace("caf\xe9.png".encode("utf-8"), b"caf\xe9.png")
    r = d.request("POST", "/api/v1/jobs", body=body,
                  headers={"Content-Type": ctype})
    try:
        doc = json.loads(r.body.decode("utf-8"))
    except ValueError:
        doc = None
    R.check(r.status == 400 and doc is not None and
            "caf\\xe9.png" in doc["error"]["message"],
            "a part named caf\\xe9.png (Latin-1): 400 naming it as caf\\xe9",
            r)


def gray_png(w, h, alpha):
    """A w x h 8-bit gray (or gray+alpha) PNG, by hand: zlib and crc32."""
    import struct
    import zlib

    def chunk(t, data):
        c = struct.pack(">I", len(data)) + t + data
        return c + struct.pack(">I", zlib.crc32(t + data) & 0xffffffff)
    px = 2 if alpha else 1
    raw = b"".join(b"\0" + bytes([128, 255][:px]) * w for _ in range(h))
    ihdr = struct.pack(">IIBBBBB", w, h, 8, 4 if alpha else 0, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) +
            chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))


def png_payloads(d):
    import struct
    import zlib
    before = lt.stored_assets(d)
    html = EX + b"<html><script>alert(1)</script></html>"
    big = b"\0" * (2 << 20)
    chunk = struct.pack(">I", len(big)) + b"prIv" + big + \
        struct.pack(">I", zlib.crc32(b"prIv" + big) & 0xffffffff)
    private = EX[:-12] + chunk + EX[-12:]  # before IEND
    for name, data, words in (("an HTML payload after IEND", html, "after"),
                              ("a 2 MiB private chunk", private, "ancillary")):
        r = d.request("POST", "/api/v1/assets", body=data,
                      headers={"Content-Type": "image/png"})
        err = (r.try_json() or {}).get("error", {})
        R.check(r.status == 400 and err.get("code") == "bad_png" and
                words in err.get("message", ""),
                "a PNG with %s: 400 bad_png saying so" % name, r)
    R.check(lt.stored_assets(d) == before, "neither was stored", "")


def gray(d):
    ex = d.upload_id(EX)
    for alpha in (False, True):
        nm = d.upload_id(gray_png(32, 32, alpha))
        r = d.request("POST", "/api/v1/jobs",
                      body={"exemplar": ex, "normals": nm, "frames": 1})
        err = (r.try_json() or {}).get("error", {})
        R.check(r.status == 422 and err.get("field") == "normals" and
                "gray" in err.get("message", ""),
                "a gray%s normal map: 422 at submit, naming normals"
                % ("+alpha" if alpha else ""), r)


def delete_running(d, tmp, cli):
    ex_png, nm_png = lt.sample_pngs(cli, os.path.join(tmp, "big"), 768)
    ex = d.upload_id(ex_png)
    nm = d.upload_id(nm_png)
    # k = 4096 on 768 x 768: a preparation of seconds
    jid = d.submit({"exemplar": ex, "normals": nm, "frames": 40,
                    "params": {"k": 4096}})
    d.wait_job(jid, until=("running",), timeout=30)
    # "running" comes a moment before a worker takes up the preparation
    deadline = time.monotonic() + 30 * lt.SLOW
    while time.monotonic() < deadline and not re.search(
            r"^litblit_workers_busy [1-9]",
            d.request("GET", "/metrics").body.decode(), re.M):
        time.sleep(0.01)
    r = d.request("DELETE", "/api/v1/jobs/" + jid)
    R.check(r.status == 204, "DELETE of a job whose preparation runs: 204",
            r)
    # the preparation polls the cancel, so it may have ended before the
    # next request: "deleting" while it ends, or already gone, never the
    # job as it was
    r = d.request("GET", "/api/v1/jobs/" + jid)
    R.check((r.status == 200 and r.json()["status"] == "deleting") or
            (r.status == 404 and
             (r.try_json() or {}).get("error", {}).get("code") ==
             "no_such_job"),
            "it reads deleting while its work in progress ends (or is "
            "gone already)", r)
    R.check(d.request("GET", "/healthz").status == 200,
            "the daemon answers meanwhile", "")
    jdir = os.path.join(d.state_dir, "jobs", jid)
    deadline = time.monotonic() + 120 * lt.SLOW
    while time.monotonic() < deadline and (
            d.request("GET", "/api/v1/jobs/" + jid).status != 404 or
            os.path.exists(jdir)):
        time.sleep(0.1)
    R.check(not os.path.exists(jdir) and
            d.request("GET", "/api/v1/jobs/" + jid).status == 404,
            "then it is gone: 404, its folder removed", "")


def body(exe, cli, tmp):
    global EX, NM, BIG
    EX, NM = lt.sample_pngs(cli, os.path.join(tmp, "in"), 48)
    BIG = lt.sample_pngs(cli, os.path.join(tmp, "big1024"), 1024)[1]
    plain = lt.Daemon(exe, os.path.join(tmp, "state"),
                      os.path.join(tmp, "plain.log"))
    plain.start()
    for name, fn in (("hosts", hosts), ("csrf", csrf),
                     ("refused job", refused_job), ("utf-8", utf8),
                     ("gray maps", gray), ("png payloads", png_payloads),
                     ("delete", lambda d: delete_running(d, tmp, cli))):
        lt.section(R, name, fn, plain)
    conf = os.path.join(tmp, "litblitd.conf")
    with open(conf, "w") as f:
        f.write("allowed_hosts = litblit.example.org, render.lan\n"
                "cors_origins = %s\nserver_tokens = off\n"
                "max_event_streams = 2\nmax_connections_per_client = 4\n"
                "client_share = 100\n"
                "max_job_cost = 300\n"
                % APP)
    listed = lt.Daemon(exe, os.path.join(tmp, "state2"),
                       os.path.join(tmp, "listed.log"), config=conf)
    listed.start()
    for name, fn in (("allowed_hosts", allowed), ("cors", cors),
                     ("caps", caps), ("budget", budget)):
        lt.section(R, name, fn, listed)
    lt.section(R, "tokens", tokens, exe, tmp)
    server_header(plain, listed)


if __name__ == "__main__":
    sys.exit(lt.run_test(R, "security", body))
