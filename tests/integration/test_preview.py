#!/usr/bin/env python3
"""POST /api/v1/preview (issue 16, part 2): one frame of a job document
at a reduced size, answered with the PNG itself.

- A preview is a PNG of the asked size (its longer side), byte for byte
  what `litblit preview` makes of the same job; another frame or another
  light is another picture.
- The preparation is cached: the second preview of the same inputs with
  another alpha, light or frame is a cache hit (X-Litblit-Preview-Cache,
  /metrics), and with preview_cache_bytes = 0
  nothing is kept.
- The multipart form (the request as the "job" part, the images as
  parts) gives the same picture, and stores nothing for an invalid job.
- Bad requests get the 4xx that names the field: size, frame, an unknown
  field, an unknown asset, no JSON, another content type.
- At most max_previews render at once: with max_previews = 1, of a burst
  of simultaneous previews some get 429 too_many_previews with
  Retry-After, the others 200, and /metrics counts the refusals.
- A job rendering beside does not hold previews up: they answer while it
  runs (its frames do not go first).
"""

import json
import os
import re
import subprocess
import sys
import threading
import time

sys.dont_write_bytecode = True
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import lbtest as lt  # noqa: E402
R = lt.Report()


def preview(d, doc, ctype="application/json"):
    body = doc if isinstance(doc, bytes) else json.dumps(doc).encode()
    return d.request("POST", "/api/v1/preview", body=body,
                     headers={"Content-Type": ctype}, timeout=60)


def basics(d, cli, tmp, ex_png, nm_png):
    ex = d.upload_id(ex_png)
    nm = d.upload_id(nm_png)
    job = {"exemplar": ex, "normals": nm, "frames": 16,
           "lighting": {"phi": [0, 60]}}
    r = preview(d, {"job": job, "frame": 8, "size": 96})
    R.check(r.status == 200 and r.header("Content-Type") == "image/png",
            "a preview: 200 image/png", r)
    info = lt.png_info(r.body) if r.status == 200 else None
    R.check(info is not None and info[:2] == (96, 96),
            "of the asked size (96 on the longer side of a square map)", info)
    R.check(r.header("X-Litblit-Preview-Cache") == "miss" and
            "prepare;dur=" in (r.header("Server-Timing") or ""),
            "the first is prepared (cache miss, Server-Timing)",
            (r.header("X-Litblit-Preview-Cache"), r.header("Server-Timing")))
    R.check(r.header("Cache-Control") == "no-store",
            "previews are not cached by the client", r.header("Cache-Control"))
    first = r.body
    # the CLI makes the same bytes of the same job
    with open(os.path.join(tmp, "in", "exemplar.png"), "wb") as f:
        f.write(ex_png)
    with open(os.path.join(tmp, "in", "normals.png"), "wb") as f:
        f.write(nm_png)
    with open(os.path.join(tmp, "in", "pv.json"), "w") as f:
        json.dump(dict(job, exemplar="exemplar.png", normals="normals.png"), f)
    out = os.path.join(tmp, "pv_cli.png")
    p = subprocess.run([cli, "preview", os.path.join(tmp, "in", "pv.json"),
                        "--frame", "8", "--size", "96", "-o", out],
                       capture_output=True, timeout=120)
    with open(out, "rb") as f:
        R.check(p.returncode == 0 and f.read() == first,
                "litblit preview writes the same bytes", p.stderr)
    # another alpha: the same preparation, another picture
    r = preview(d, {"job": dict(job, params={"alpha": 3.0}), "frame": 8,
                    "size": 96})
    R.check(r.status == 200 and r.header("X-Litblit-Preview-Cache") == "hit",
            "another alpha: from the cache", r.header("X-Litblit-Preview-Cache"))
    R.check(r.body != first, "and another picture", "")
    r = preview(d, {"job": job, "frame": 15, "size": 96})
    R.check(r.status == 200 and r.header("X-Litblit-Preview-Cache") == "hit"
            and r.body != first,
            "another frame (the light turned): from the cache, another picture",
            r.header("X-Litblit-Preview-Cache"))
    r = preview(d, {"job": dict(job, params={"k": 50}), "frame": 8,
                    "size": 96})
    R.check(r.status == 200 and r.header("X-Litblit-Preview-Cache") == "miss",
            "another k: prepared again (the clustering changes)",
            r.header("X-Litblit-Preview-Cache"))
    r = preview(d, {"job": job})
    R.check(r.status == 200 and lt.png_info(r.body)[:2] == (256, 256),
            "without frame and size: frame 0 at 256", r)
    R.check(d.metric("litblit_preview_cache_lookups_total",
                   '{result="hit"}') == 2 and
            d.metric("litblit_previews_total", '{result="rendered"}') == 5,
            "/metrics counts the previews and the cache hits",
            (d.metric("litblit_preview_cache_lookups_total", '{result="hit"}'),
             d.metric("litblit_previews_total", '{result="rendered"}')))

    # multipart: the request as the "job" part, the images as parts
    ctype, body = lt.multipart([
        ("job", None, "application/json", json.dumps(
            {"job": {"frames": 16, "lighting": {"phi": [0, 60]}},
             "frame": 8, "size": 96}).encode()),
        ("exemplar", "ex.png", "image/png", ex_png),
        ("normal", "nm.png", "image/png", nm_png)])
    r = d.request("POST", "/api/v1/preview", body=body,
                  headers={"Content-Type": ctype}, timeout=60)
    R.check(r.status == 200 and r.body == first and
            r.header("X-Litblit-Preview-Cache") == "hit",
            "multipart (the files as parts): the same picture, from the same cache entry",
            r)
    before = lt.stored_assets(d)
    ctype, body = lt.multipart([
        ("job", None, "application/json",
         json.dumps({"job": {"frames": 0}}).encode()),
        ("exemplar", "ex.png", "image/png", lt.png_variant(ex_png, "pv")),
        ("normal", "nm.png", "image/png", nm_png)])
    r = d.request("POST", "/api/v1/preview", body=body,
                  headers={"Content-Type": ctype}, timeout=60)
    R.check(r.status == 422 and lt.stored_assets(d) == before,
            "a multipart preview of an invalid job: 422, and its files are not stored",
            r)

    # bad requests
    for name, doc, field in (
            ("size 1000", {"job": job, "size": 1000}, "size"),
            ("size 8", {"job": job, "size": 8}, "size"),
            ("frame 16 of 16", {"job": job, "frame": 16}, "frame"),
            ("frame -1", {"job": job, "frame": -1}, "frame"),
            ("an unknown field", {"job": job, "colour": 1}, "colour"),
            ("no job", {"frame": 1}, "job"),
            ("a bad job field", {"job": dict(job, params={"k": 0})},
             "params.k")):
        r = preview(d, doc)
        err = (r.try_json() or {}).get("error", {})
        R.check(r.status == 422 and err.get("field") == field,
                "%s: 422 naming %s" % (name, field), r)
    r = preview(d, {"job": dict(job, normals="sha256:" + "0" * 64)})
    R.check(r.status == 422 and lt.error_code(r) == "unknown_asset",
            "an unknown asset: 422 unknown_asset", r)
    r = preview(d, b"{not json")
    R.check(r.status == 400 and lt.error_code(r) == "bad_json",
            "not JSON: 400 bad_json", r)
    r = preview(d, b"x", ctype="text/plain")
    R.check(r.status == 415, "another content type: 415", r)

    # a job renders beside: previews answer while it runs
    jid = d.submit({"exemplar": ex, "normals": nm, "frames": 2000,
                    "layers": ["final", "base", "detail"]})
    d.wait_job(jid, until=("running",), timeout=30)
    ok = 0
    for i in range(10):
        r = preview(d, {"job": dict(job, lighting={"phi": [i * 6, 60]}),
                        "frame": i, "size": 128})
        ok += r.status == 200
    doc = d.job(jid)
    R.check(ok == 10 and doc["status"] == "running",
            "10 previews answered while a 2000-frame job renders", (ok, doc["status"]))
    d.request("DELETE", "/api/v1/jobs/" + jid)


def burst(d, maps, ex_png):
    """max_previews = 1: simultaneous cold previews."""
    ex = d.upload_id(ex_png)
    ids = [d.upload_id(m) for m in maps]
    start = threading.Barrier(len(ids))
    got = [None] * len(ids)

    def one(i):
        start.wait()
        got[i] = preview(d, {"job": {"exemplar": ex, "normals": ids[i],
                                     "frames": 1}, "size": 512})

    ts = [threading.Thread(target=one, args=(i,)) for i in range(len(ids))]
    for t in ts:
        t.start()
    for t in ts:
        t.join(120 * lt.SLOW)
    codes = [g.status if g else None for g in got]
    refused = [g for g in got if g and g.status == 429]
    R.check(all(c in (200, 429) for c in codes) and len(refused) >= 1 and
            codes.count(200) >= 1,
            "a burst of %d previews with max_previews = 1: some 200, some 429"
            % len(ids), codes)
    R.check(all(lt.error_code(g) == "too_many_previews" and
                g.header("Retry-After") == "1" for g in refused),
            "the 429s are too_many_previews with Retry-After: 1",
            [lt.error_code(g) for g in refused])
    R.check(d.metric("litblit_previews_total", '{result="refused"}') ==
            len(refused), "/metrics counts the refusals",
            d.metric("litblit_previews_total", '{result="refused"}'))
    # with no cache nothing is kept
    doc = {"job": {"exemplar": ex, "normals": ids[0], "frames": 1},
           "size": 64}
    a = preview(d, doc)
    b = preview(d, doc)
    R.check(a.status == 200 and b.status == 200 and
            b.header("X-Litblit-Preview-Cache") == "miss" and
            d.metric("litblit_preview_cache_entries") == 0,
            "preview_cache_bytes = 0: nothing is kept (a miss again)",
            (b.header("X-Litblit-Preview-Cache"),
             d.metric("litblit_preview_cache_entries")))


def body(exe, cli, tmp):
    ex, nm = lt.sample_pngs(cli, os.path.join(tmp, "in"), 384)
    d = lt.Daemon(exe, os.path.join(tmp, "state"), os.path.join(tmp, "d.log"))
    d.start()
    lt.section(R, "basics", basics, d, cli, tmp, ex, nm)
    conf = os.path.join(tmp, "one.conf")
    with open(conf, "w") as f:
        f.write("max_previews = 1\npreview_cache_bytes = 0\n")
    one = lt.Daemon(exe, os.path.join(tmp, "state1"),
                    os.path.join(tmp, "one.log"), config=conf)
    one.start()
    big = lt.sample_pngs(cli, os.path.join(tmp, "big"), 1024)[1]
    lt.section(R, "burst", burst, one,
               [lt.png_variant(big, str(i)) for i in range(8)], ex)


if __name__ == "__main__":
    sys.exit(lt.run_test(R, "preview", body))
