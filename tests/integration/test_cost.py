#!/usr/bin/env python3
"""The cost counts the whole job (issue 23, finding 5; the exemplar of
finding 4): the red team's ways around max_job_cost, each refused with
422 invalid_job whose message names the job's cost, the term that is
most of it and the budget, while the honest job beside it (the same job
without the expensive setting) is still taken.

On a daemon with max_job_cost = 100 (about 3 s of one core), with maps
from `litblit sample`:
- a sequence whose map 0 is 16x16 and whose other maps are 1024^2: the
  cost counts every map (maps term);
- posterize 256 over a sequence of 1024^2 maps (edits term);
- smooth 1 on a 1024^2 map (edits term);
- bit_depth 16 with compression 9 (output term);
- wp = 0.01 at k = 4096 (clustering term: the tile search cannot prune;
  wp = 0 itself searches a grid over normal space and is taken);
- a 3072^2 exemplar at sigma 0.1, the widest exact blur (exemplar term;
  above 0.1 the blur is on cells and cheap whatever sigma is), JSON and
  multipart (the multipart one stores none of its parts).
Each was taken (202) by the daemon that counted map 0's megapixels x
frames x (layers + k / 100) only. A job taken here is deleted at once.
"""

import os
import sys

sys.dont_write_bytecode = True
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import lbtest as lt  # noqa: E402
R = lt.Report()

BUDGET = 100


def message(r):
    return ((r.try_json() or {}).get("error") or {}).get("message", "")


def taken(d, what, doc):
    """The honest job: 202, then deleted."""
    r = d.request("POST", "/api/v1/jobs", body=doc)
    R.check(r.status == 202, "%s: taken (202)" % what, r)
    if r.status == 202:
        d.request("DELETE", "/api/v1/jobs/" + r.json()["id"])


def refused(d, what, doc, term, body=None, headers=None):
    """422 invalid_job naming the cost, its biggest term and the budget
    (a job taken by mistake is deleted at once)."""
    r = d.request("POST", "/api/v1/jobs", body=body if body else doc,
                  headers=headers)
    msg = message(r)
    if r.status == 202:
        d.request("DELETE", "/api/v1/jobs/" + r.json()["id"])
    R.check(r.status == 422 and lt.error_code(r) == "invalid_job" and
            "the job costs " in msg and
            "max_job_cost of %d" % BUDGET in msg and
            "most of it is the %s term" % term in msg,
            "%s: 422 invalid_job naming the cost, the %s term and the "
            "budget" % (what, term), (r.status, msg or r))
    return msg


def cases(d, cli, tmp):
    ex, nm = lt.sample_pngs(cli, os.path.join(tmp, "in1024"), 1024)
    ex_big = lt.sample_pngs(cli, os.path.join(tmp, "in3072"), 3072)[0]
    nm16 = lt.sample_pngs(cli, os.path.join(tmp, "in16"), 16)[1]
    nm64 = lt.sample_pngs(cli, os.path.join(tmp, "in64"), 64)[1]
    ex_id, nm_id = d.upload_id(ex), d.upload_id(nm)
    big_id = d.upload_id(ex_big)
    n16_id, n64_id = d.upload_id(nm16), d.upload_id(nm64)

    # every map counts: 20 maps of 1024^2 behind a 16x16 map 0 cost 20 x
    # 1.05 x 3 = 63 counted from map 0's size, 60 + what map 0 adds; 40 of
    # them 123 (map 0 alone: 0.03)
    seq = [n16_id] + [nm_id] * 40
    msg = refused(d, "a 16x16 map 0 before 40 maps of 1024^2",
                  {"exemplar": ex_id, "normals": seq, "frames": len(seq)},
                  "maps")
    R.check("42 megapixel-frames" in msg,
            "its message counts the 42 megapixel-frames of the 41 maps", msg)
    taken(d, "20 maps of 1024^2 (cost 63)",
          {"exemplar": ex_id, "normals": [nm_id] * 20, "frames": 20})

    # posterize: a k-means per frame of a sequence, about 8 s a 1024^2
    # map at 256 levels; counted as nothing before
    refused(d, "posterize 256 over 20 maps of 1024^2",
            {"exemplar": ex_id, "normals": [nm_id] * 20, "frames": 20,
             "edits": {"posterize": 256}}, "edits")

    # smooth 1: a Gaussian of radius 3 x the map's width on every frame
    # (a local edit: no frame reuses another's guidance)
    local = [{"x": 0.4, "y": 0.6, "radius": 0.1, "strength": 1.5}]
    refused(d, "smooth 1 on 20 frames of a 1024^2 map",
            {"exemplar": ex_id, "normals": nm_id, "frames": 20,
             "edits": {"smooth": 1, "local": local}}, "edits")
    taken(d, "smooth 0.001 on the same",
          {"exemplar": ex_id, "normals": nm_id, "frames": 20,
           "edits": {"smooth": 0.001, "local": local}})

    # the encode: 16-bit samples at zlib level 9
    refused(d, "bit_depth 16, compression 9 on 10 frames of 1024^2",
            {"exemplar": ex_id, "normals": nm_id, "frames": 10,
             "output": {"bit_depth": 16, "compression": 9}}, "output")
    taken(d, "bit_depth 16 at compression 1",
          {"exemplar": ex_id, "normals": nm_id, "frames": 10,
           "output": {"bit_depth": 16, "compression": 1}})

    # wp = 0.01 at k = 4096: cost 44 before, seconds of clustering; wp = 0
    # itself (the normal-space grid) costs 44 + 32
    refused(d, "wp 0.01 at k 4096 on a 1024^2 map",
            {"exemplar": ex_id, "normals": nm_id, "frames": 1,
             "params": {"k": 4096, "wp": 0.01}}, "clustering")
    taken(d, "k 4096 at wp 0",
          {"exemplar": ex_id, "normals": nm_id, "frames": 1,
           "params": {"k": 4096, "wp": 0}})
    taken(d, "k 4096 at wp 4",
          {"exemplar": ex_id, "normals": nm_id, "frames": 1,
           "params": {"k": 4096, "wp": 4}})

    # the exemplar's blur: radius 3 x sigma x its width on 9.4
    # megapixels (cost 261; at sigma 0.03, 79)
    refused(d, "a 3072^2 exemplar at sigma 0.1",
            {"exemplar": big_id, "normals": n64_id, "frames": 1,
             "params": {"sigma": 0.1}}, "exemplar")
    taken(d, "the same exemplar at sigma 0.03",
          {"exemplar": big_id, "normals": n64_id, "frames": 1,
           "params": {"sigma": 0.03}})

    # multipart: checked before its parts are stored
    before = lt.stored_assets(d)
    ctype, body = lt.multipart([
        ("job", None, "application/json", b'{"frames": 1, "params": '
                                          b'{"sigma": 0.1}}'),
        ("exemplar", "ex.png", "image/png",
         lt.png_variant(ex_big, "multipart")),
        ("normal", "nm.png", "image/png", nm64)])
    refused(d, "multipart: a 3072^2 exemplar at sigma 0.1", None, "exemplar",
            body=body, headers={"Content-Type": ctype})
    R.check(lt.stored_assets(d) == before,
            "and none of its parts is stored", lt.stored_assets(d))
    R.check(d.request("GET", "/healthz").status == 200,
            "the daemon still serves", "")


def body(exe, cli, tmp):
    conf = os.path.join(tmp, "litblitd.conf")
    with open(conf, "w") as f:
        f.write("max_job_cost = %d\n" % BUDGET)
    d = lt.Daemon(exe, os.path.join(tmp, "state"), os.path.join(tmp, "d.log"),
                  config=conf)
    d.start()
    lt.section(R, "cost", cases, d, cli, tmp)


if __name__ == "__main__":
    sys.exit(lt.run_test(R, "cost", body))
