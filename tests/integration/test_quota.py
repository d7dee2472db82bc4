#!/usr/bin/env python3
"""Fair on a farm (issue 15, part 2): what one client may take of the
daemon, and what one frame may take of a worker.

- Clients are told apart by their token (two tokens here). Each may have
  at most max_client_frames frames queued or rendering: the job that
  would go past it gets 429 quota_exceeded naming frames, with
  Retry-After, and a multipart one stores nothing; the other client can
  still submit. /metrics shows the quotas and each client's jobs and
  frames, by token digest, never the token.
- The scheduler is fair between clients: with one worker, a client that
  floods four jobs does not keep a later client's job waiting behind
  them. The later job starts at once, beside the flood's two running
  ones, and the workers take frames from the two clients in turn, so it
  is done while most of the flood is still to render.
- max_client_running_jobs = 1: a client's second job stays queued while
  its first runs, and another client's job runs beside it.
- frame_timeout: a frame that takes longer fails its job with a message
  naming the frame and the limit, and so does a job's preparation (the
  clustering of a one-map job), at its next k-means iteration.
- A canceled job's frame in progress stops where it is: it is not
  finished and written after the cancel.
- max_store_bytes: an upload that does not fit evicts the assets no job
  refers to, oldest first (never one younger than a minute: the test
  ages files by their mtime, as an hour would), and past that gets 507
  insufficient_storage naming the budget; a referenced asset is never
  evicted; a job whose frames do not fit fails naming the budget; the
  count survives a restart (litblit_store_bytes in /metrics).

Every check is on what a client sees: status codes, error codes,
headers, job states and progress, /metrics and the state dir.
"""

import hashlib
import os
import re
import sys
import time

sys.dont_write_bytecode = True
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import lbtest as lt  # noqa: E402
R = lt.Report()

TOK_A = "token-of-client-a-0123456789"
TOK_B = "token-of-client-b-9876543210"


def digest(tok):
    return "token:" + hashlib.sha256(tok.encode()).hexdigest()[:12]


def submit(d, tok, doc):
    return d.request("POST", "/api/v1/jobs", body=doc, token=tok)


def job(d, tok, jid):
    r = d.request("GET", "/api/v1/jobs/" + jid, token=tok)
    if r.status != 200:
        raise lt.DaemonError("GET job %s: %r" % (jid, r))
    return r.json()


def wait(d, tok, jid, states, timeout=60):
    deadline = time.monotonic() + timeout * lt.SLOW
    while True:
        doc = job(d, tok, jid)
        if doc["status"] in states:
            return doc
        if time.monotonic() > deadline:
            raise lt.DaemonError("job %s still %s after %d s"
                                 % (jid, doc["status"], timeout))
        time.sleep(0.01)


# Frames slow enough to watch (zlib level 9, four layers): tenths of a
# second each at 256^2.
SLOW_FRAMES = {"layers": ["final", "base", "detail", "guidance"],
               "output": {"compression": 9}}


def slow_job(ex, nm, frames, **more):
    doc = {"exemplar": ex, "normals": nm, "frames": frames,
           "lighting": {"phi": [0, 40]}}
    doc.update(SLOW_FRAMES)
    doc.update(more)
    return doc


def upload_as(d, tok, *datas):
    """Upload the same bytes as client tok too: a token may use only
    assets it uploaded (issue 23), and the same bytes are stored once."""
    for data in datas:
        r = d.request("POST", "/api/v1/assets", body=data, token=tok,
                      headers={"Content-Type": "image/png"})
        if r.status not in (200, 201):
            raise lt.DaemonError("POST /api/v1/assets as %s: %r" % (tok, r))


def quotas(d, EX, NM):
    """max_client_frames = 20."""
    ex = d.upload_id(EX)
    nm = d.upload_id(NM)
    upload_as(d, TOK_B, EX, NM)
    ids = []
    for n in (8, 8):
        r = submit(d, TOK_A, slow_job(ex, nm, n))
        R.check(r.status == 202, "client A: a job of %d frames: 202" % n, r)
        ids.append(r.json()["id"])
    r = submit(d, TOK_A, slow_job(ex, nm, 8))
    err = (r.try_json() or {}).get("error", {})
    R.check(r.status == 429 and err.get("code") == "quota_exceeded" and
            err.get("field") == "frames" and
            "max_client_frames" in err.get("message", ""),
            "client A's third job (24 > 20 frames): 429 quota_exceeded naming frames and max_client_frames",
            r)
    R.check(r.header("Retry-After") is not None,
            "the quota's 429 carries Retry-After", r.header("Retry-After"))
    r = submit(d, TOK_A, slow_job(ex, nm, 4))
    R.check(r.status == 202,
            "client A: a job that still fits (16 + 4 = 20): 202", r)
    ids.append(r.json()["id"])
    # multipart over the quota stores nothing
    before = lt.stored_assets(d)
    ctype, body = lt.multipart([
        ("job", None, "application/json", b'{"frames": 2}'),
        ("exemplar", "ex.png", "image/png", EX + b""),
        ("normal", "nm.png", "image/png", lt.png_variant(NM, "quota"))])
    r = d.request("POST", "/api/v1/jobs", body=body,
                  headers={"Content-Type": ctype}, token=TOK_A)
    R.check(r.status == 429 and lt.error_code(r) == "quota_exceeded",
            "client A: a multipart job over the quota: 429 quota_exceeded", r)
    R.check(lt.stored_assets(d) == before, "and its parts were not stored",
            "%d assets before, %d after" % (len(before), len(lt.stored_assets(d))))
    r = submit(d, TOK_B, slow_job(ex, nm, 8))
    R.check(r.status == 202,
            "client B is not held to client A's quota: 202", r)
    bid = r.json()["id"] if r.status == 202 else None
    text = d.request("GET", "/metrics").body.decode()
    R.check(lt.metric(text, "litblit_client_quota_frames") == 20,
            "/metrics: litblit_client_quota_frames 20",
            lt.metric(text, "litblit_client_quota_frames"))
    fa = lt.metric(text, "litblit_client_frames",
                '{client="%s"}' % digest(TOK_A))
    fb = lt.metric(text, "litblit_client_frames",
                '{client="%s"}' % digest(TOK_B))
    R.check(fa is not None and 0 < fa <= 20 and fb is not None and
            0 < fb <= 8,
            "/metrics: each client's frames to render, by token digest",
            "A %r, B %r" % (fa, fb))
    R.check(TOK_A not in text and TOK_B not in text,
            "/metrics never shows a token", "")
    running = sum(lt.metric(text, "litblit_client_jobs",
                         '{client="%s",status="%s"}' % (digest(TOK_A), s)) or 0
                  for s in ("queued", "running"))
    R.check(running == 3, "/metrics: client A has 3 unfinished jobs",
            running)
    for jid in ids + ([bid] if bid else []):
        d.request("POST", "/api/v1/jobs/%s/cancel" % jid, token=TOK_A)
    # once they are canceled, their frames no longer count
    r = submit(d, TOK_A, slow_job(ex, nm, 20))
    R.check(r.status == 202,
            "after its jobs were canceled, client A may queue 20 frames again",
            r)
    if r.status == 202:
        d.request("POST", "/api/v1/jobs/%s/cancel" % r.json()["id"],
                  token=TOK_A)


def fairness(d, EX, NM):
    """One worker; client A floods four 6-frame jobs, then client B
    submits one of 3 frames."""
    ex = d.upload_id(EX)
    nm = d.upload_id(NM)
    upload_as(d, TOK_B, EX, NM)
    flood = []
    for _ in range(4):
        r = submit(d, TOK_A, slow_job(ex, nm, 6))
        if r.status != 202:
            raise lt.DaemonError("client A's job: %r" % r)
        flood.append(r.json()["id"])
    r = submit(d, TOK_B, slow_job(ex, nm, 3))
    if r.status != 202:
        raise lt.DaemonError("client B's job: %r" % r)
    bid = r.json()["id"]
    doc = job(d, TOK_B, bid)
    states = [job(d, TOK_A, j)["status"] for j in flood]
    R.check(states.count("running") <= 2,
            "the flood runs at most max_running (2) jobs", states)
    wait(d, TOK_B, bid, ("running", "succeeded"), timeout=30)
    states = [job(d, TOK_A, j)["status"] for j in flood]
    R.check(states.count("queued") >= 1,
            "client B's job started while client A's jobs still queued "
            "(a client with nothing running starts first)", states)
    wait(d, TOK_B, bid, ("succeeded",), timeout=120)
    done = sum(job(d, TOK_A, j)["progress"]["done"] for j in flood)
    R.check(done < 12,
            "client B's 3 frames were done while client A had rendered "
            "fewer than half of its 24 (frames in turn across clients)",
            "client A: %d of 24 done" % done)
    lt.note("client A had rendered %d of its 24 frames when client B's 3 "
            "were done" % done)
    for jid in flood:
        d.request("DELETE", "/api/v1/jobs/" + jid, token=TOK_A)


def running_cap(d, EX, NM):
    """max_client_running_jobs = 1."""
    ex = d.upload_id(EX)
    nm = d.upload_id(NM)
    upload_as(d, TOK_B, EX, NM)
    a1 = submit(d, TOK_A, slow_job(ex, nm, 4)).json()["id"]
    a2 = submit(d, TOK_A, slow_job(ex, nm, 2)).json()["id"]
    b1 = submit(d, TOK_B, slow_job(ex, nm, 2)).json()["id"]
    wait(d, TOK_A, a1, ("running",), timeout=30)
    wait(d, TOK_B, b1, ("running", "succeeded"), timeout=30)
    s2 = job(d, TOK_A, a2)["status"]
    s1 = job(d, TOK_A, a1)["status"]
    R.check(s2 == "queued" and s1 == "running",
            "client A's second job waits while its first runs", (s1, s2))
    wait(d, TOK_A, a2, ("succeeded",), timeout=120)
    R.check(job(d, TOK_A, a1)["status"] == "succeeded",
            "it ran once the first had ended", job(d, TOK_A, a1)["status"])


def timeout(d, tok, EXB, NMB):
    """frame_timeout = 1: a frame of seconds."""
    ex = d.upload_id(EXB)
    nm = d.upload_id(NMB)
    jid = submit(d, tok, slow_job(ex, nm, 2)).json()["id"]
    doc = wait(d, tok, jid, ("failed", "succeeded"), timeout=120)
    R.check(doc["status"] == "failed",
            "a job whose frame runs past frame_timeout fails", doc["status"])
    msg = doc.get("error") or ""
    # the exemplar's preparation is under the same limit (issue 23): on a
    # loaded machine it may be what runs past it
    R.check(re.match(r"frame [01]: |the preparation stopped after ", msg) and
            "frame_timeout (1 s)" in msg,
            "its error names the frame (or the preparation) and the limit",
            msg)
    R.check(doc["progress"]["done"] == 0,
            "and no frame of it was written", doc["progress"])
    # the preparation counts too: clustering this map at k = 4096 with a
    # position term too small to prune the search (wp = 0.01; wp = 0 has
    # its own index since issue 30 and takes well under a second) takes
    # about 4 s on one core, past the limit; it stops at its next k-means
    # iteration (one can take seconds on a loaded machine, so how soon is
    # not timed here)
    jid = submit(d, tok, {"exemplar": ex, "normals": nm, "frames": 1,
                          "params": {"k": 4096, "wp": 0.01}}).json()["id"]
    doc = wait(d, tok, jid, ("failed", "succeeded"), timeout=120)
    msg = doc.get("error") or ""
    R.check(doc["status"] == "failed" and
            msg.startswith("the preparation stopped after") and
            "frame_timeout (1 s)" in msg,
            "a preparation past frame_timeout fails its job, saying so",
            (doc["status"], msg))


def cancel_inflight(d, tok, EXB, NMB):
    ex = d.upload_id(EXB)
    nm = d.upload_id(NMB)
    before = d.metric("litblit_frames_rendered_total")
    jid = submit(d, tok, slow_job(ex, nm, 2)).json()["id"]
    deadline = time.monotonic() + 60 * lt.SLOW
    # the preparation, then frame 0 on the one worker
    while time.monotonic() < deadline:
        doc = job(d, tok, jid)
        if doc["status"] == "running" and \
                d.metric("litblit_workers_busy") == 1:
            break
        time.sleep(0.02)
    # past the preparation (a fraction of a second), into frame 0 (of
    # seconds)
    time.sleep(0.8 * lt.SLOW)
    r = d.request("POST", "/api/v1/jobs/%s/cancel" % jid, token=tok)
    R.check(r.status in (200, 202), "cancel while a frame renders", r)
    while time.monotonic() < deadline and \
            d.metric("litblit_workers_busy") != 0:
        time.sleep(0.02)
    after = d.metric("litblit_frames_rendered_total")
    doc = job(d, tok, jid)
    R.check(after == before and doc["progress"]["done"] == 0,
            "the frame in progress stopped: not finished after the cancel",
            "frames rendered %r -> %r, done %r" % (before, after,
                                                   doc["progress"]))
    R.check(d.request("GET", "/api/v1/jobs/%s/frames/0.png" % jid,
                      token=tok).status != 200,
            "and not written", "")


def noise_png(w, h, seed):
    """An RGBA PNG of noise, stored uncompressed: about 4 w h bytes."""
    import random
    import struct
    import zlib
    rnd = random.Random(seed)
    rows = b"".join(b"\0" + rnd.randbytes(w * 4) for _ in range(h))
    return (b"\x89PNG\r\n\x1a\n" +
            lt.png_chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 6, 0, 0, 0))
            + lt.png_chunk(b"IDAT", zlib.compress(rows, 0)) +
            lt.png_chunk(b"IEND", b""))


def asset_file(d, aid):
    return os.path.join(d.state_dir, "assets", aid.split(":")[1] + ".png")


def age(d, aid, seconds):
    t = time.time() - seconds
    os.utime(asset_file(d, aid), (t, t))


def store_budget(d, EX, NM):
    """max_store_bytes = 2500000: the sample's 330 kB, then uploads of
    640 kB."""
    ex = d.upload_id(EX)
    nm = d.upload_id(NM)
    pngs = [noise_png(400, 400, i) for i in range(5)]
    ids = []
    for i in range(3):
        r = d.upload(pngs[i])
        R.check(r.status == 201, "upload %d of 640 kB within the budget: 201"
                % (i + 1), r)
        ids.append(r.json()["id"])
    used = d.metric("litblit_store_bytes")
    R.check(used is not None and 3 * len(pngs[0]) <= used <= 2500000 and
            d.metric("litblit_store_budget_bytes") == 2.5e6,
            "/metrics: litblit_store_bytes counts them, within litblit_store_budget_bytes",
            used)
    r = d.upload(pngs[3])
    err = (r.try_json() or {}).get("error", {})
    R.check(r.status == 507 and err.get("code") == "insufficient_storage" and
            "max_store_bytes" in err.get("message", ""),
            "a fourth while the others are all under a minute old: 507 naming max_store_bytes",
            r)
    R.check(not os.path.exists(asset_file(d, "sha256:" + hashlib.sha256(
        pngs[3]).hexdigest())), "and it was not stored", "")
    age(d, ids[0], 3600)
    age(d, ids[1], 1800)
    age(d, ids[2], 900)
    r = d.upload(pngs[3])
    R.check(r.status == 201, "once the others are older: 201", r)
    ids.append(r.json()["id"] if r.status == 201 else "")
    gone = [d.request("GET", "/api/v1/assets/" + a).status for a in ids[:3]]
    R.check(gone == [404, 200, 200],
            "the oldest unreferenced asset was evicted, and only it", gone)
    # a job refers to ids[1] (the oldest left): it is never evicted
    r = submit(d, TOK_A, {"exemplar": ids[1], "normals": nm, "frames": 1})
    R.check(r.status == 202, "a job using the oldest asset: 202", r)
    jid = r.json()["id"]
    wait(d, TOK_A, jid, ("succeeded",), timeout=60)
    age(d, ids[3], 60)
    r = d.upload(pngs[4])
    R.check(r.status == 201, "another upload: 201", r)
    gone = [d.request("GET", "/api/v1/assets/" + a).status for a in ids[1:4]]
    R.check(gone == [200, 404, 200],
            "it evicted the oldest unreferenced one, not the older one a job uses",
            gone)
    # a job whose frames cannot fit: uncompressed layers of 256^2, 1 MB a
    # frame (the young asset and those jobs use cannot be evicted)
    r = submit(d, TOK_A, {"exemplar": ex, "normals": nm,
                          "frames": 4, "output": {"compression": 0},
                          "layers": ["final", "base", "detail", "guidance"]})
    if r.status == 202:
        doc = wait(d, TOK_A, r.json()["id"], ("failed", "succeeded"),
                   timeout=60)
        R.check(doc["status"] == "failed" and
                "max_store_bytes" in (doc.get("error") or ""),
                "a job whose frames do not fit fails naming max_store_bytes",
                (doc["status"], doc.get("error")))
    else:
        R.check(r.status == 507, "a job that does not fit: 507", r)
    used = d.metric("litblit_store_bytes")
    R.check(used is not None and used <= 2500000,
            "the state dir stayed within its budget", used)
    d.stop()
    d.start()
    again = d.metric("litblit_store_bytes")
    R.check(again is not None and abs(again - used) <= 16384,
            "after a restart the count is measured again: the same within 16 kB",
            "%r before, %r after" % (used, again))


def body(exe, cli, tmp):
    EX, NM = lt.sample_pngs(cli, os.path.join(tmp, "in256"), 256)
    EXB, NMB = lt.sample_pngs(cli, os.path.join(tmp, "in1024"), 1024)
    toks = os.path.join(tmp, "tokens")
    with open(toks, "w") as f:
        f.write("%s\n%s\n" % (TOK_A, TOK_B))
    os.chmod(toks, 0o600)
    runs = (
        ("quotas", "max_client_frames = 20\n", 2,
         lambda d: quotas(d, EX, NM)),
        ("fairness", "", 1, lambda d: fairness(d, EX, NM)),
        ("running cap", "max_client_running_jobs = 1\n", 1,
         lambda d: running_cap(d, EX, NM)),
        ("frame timeout", "frame_timeout = 1\n", 1,
         lambda d: timeout(d, TOK_A, EXB, NMB)),
        ("cancel in flight", "", 1,
         lambda d: cancel_inflight(d, TOK_A, EXB, NMB)),
        ("store budget", "max_store_bytes = 2500000\n", 1,
         lambda d: store_budget(d, EX, NM)),
    )
    for i, (name, conf, workers, fn) in enumerate(runs):
        path = os.path.join(tmp, "c%d.conf" % i)
        with open(path, "w") as f:
            f.write("tokens_file = %s\n%s" % (toks, conf))
        d = lt.Daemon(exe, os.path.join(tmp, "state%d" % i),
                      os.path.join(tmp, "d%d.log" % i), workers=workers,
                      config=path)
        d.token = TOK_A
        lt.section(R, name, lambda: (d.start(), fn(d)))
        d.stop()


if __name__ == "__main__":
    sys.exit(lt.run_test(R, "quota", body))
