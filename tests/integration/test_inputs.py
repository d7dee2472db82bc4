#!/usr/bin/env python3
"""What litblitd says about inputs that are not what they claim (issue 22):

- A sequence whose maps differ in size is refused at submission, JSON or
  multipart: 422 invalid_job naming the first map that differs (its field,
  asset id and both sizes); the daemon keeps serving and a right job
  submitted after it renders.
- An exemplar and a normal map swapped render, with warnings in the status
  document (and its done event) naming each input and saying what it looks
  like; the built-in sample renders with none.
- A non-square exemplar and one painted to its corners render with the
  warning that says what a lit sphere is.
- A premultiplied normal map renders as its straight version (within
  1/255 on average), as the CLI does; guide.alpha is in the job's spec.

The inputs come from `litblit sample` and tests/cli/inputs_gen.py.
"""

import json
import os
import sys

sys.dont_write_bytecode = True
HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(HERE, "..", "cli"))
import lbtest as lt  # noqa: E402
import inputs_gen  # noqa: E402
R = lt.Report()


def read(path):
    with open(path, "rb") as f:
        return f.read()


def warnings_of(d, jid):
    """The status document's warnings once the job succeeded, and those of
    its done event."""
    r, evs, _ = lt.sse_read(d, "/api/v1/jobs/%s/events" % jid)
    st = d.wait_job(jid, timeout=120)
    done = [e["data"] for e in evs if e["event"] == "done"]
    return st, st.get("warnings") or [], done[-1].get("warnings") if done \
        else None


def sizes(d, cli, tmp):
    big = os.path.join(tmp, "big")
    small = os.path.join(tmp, "small")
    for out, size in ((big, 96), (small, 64)):
        lt.subprocess.run([cli, "sample", "-o", out, "--size", str(size),
                           "--frames", "3"], check=True,
                          capture_output=True, timeout=120)
    ex = d.upload_id(read(os.path.join(big, "exemplar.png")))
    m0 = d.upload_id(read(os.path.join(big, "normals_000.png")))
    m1 = d.upload_id(read(os.path.join(small, "normals_001.png")))
    m2 = d.upload_id(read(os.path.join(big, "normals_002.png")))
    jobs_before = len(d.get_json("/api/v1/jobs").get("jobs", []))
    r = d.request("POST", "/api/v1/jobs",
                  body={"exemplar": ex, "normals": [m0, m1, m2]})
    e = r.error() or {}
    msg = e.get("message") or ""
    R.check(r.status == 422 and e.get("code") == "invalid_job" and
            e.get("field") == "normals[1]" and
            ("normals[1]: asset %s is 64x64, but normals[0] (asset %s) is "
             "96x96: the maps of a sequence must share one size" % (m1, m0))
            == msg,
            "a sequence of 96, 64, 96 px maps: 422 invalid_job at submit, "
            "naming normals[1], its asset and both sizes", (r.status, e))
    R.check(len(d.get_json("/api/v1/jobs").get("jobs", [])) == jobs_before,
            "... and no job was made", d.get_json("/api/v1/jobs"))
    ctype, body = lt.multipart([
        ("job", None, "application/json", json.dumps({}).encode()),
        ("exemplar", "exemplar.png", "image/png",
         read(os.path.join(big, "exemplar.png"))),
        ("normal", "a.png", "image/png",
         read(os.path.join(big, "normals_000.png"))),
        ("normal", "b.png", "image/png",
         read(os.path.join(big, "normals_001.png"))),
        ("normal", "c.png", "image/png",
         read(os.path.join(small, "normals_002.png"))),
    ])
    r = d.request("POST", "/api/v1/jobs", body=body,
                  headers={"Content-Type": ctype})
    e = r.error() or {}
    R.check(r.status == 422 and e.get("field") == "normals[2]" and
            "is 64x64, but normals[0]" in (e.get("message") or ""),
            "the same as a multipart form: 422 naming normals[2]",
            (r.status, e))
    R.check(d.request("GET", "/healthz").status == 200,
            "the daemon keeps serving")
    m1 = d.upload_id(read(os.path.join(big, "normals_001.png")))
    jid = d.submit({"exemplar": ex, "normals": [m0, m1, m2]})
    st = d.wait_job(jid, timeout=120)
    R.check(st["progress"]["done"] == 3 and st.get("warnings") == [],
            "a sequence of one size submitted after it renders, no warnings",
            st)


def swapped(d, cli, tmp):
    s = os.path.join(tmp, "big")
    ex = d.upload_id(read(os.path.join(s, "exemplar.png")))
    nm = d.upload_id(read(os.path.join(s, "normals.png")))
    jid = d.submit({"exemplar": nm, "normals": ex, "frames": 1})
    st, w, done = warnings_of(d, jid)
    R.check(any(x.startswith("exemplar: asset %s: it looks like a normal "
                             "map" % nm) for x in w),
            "a normal map as the exemplar: a warning naming the exemplar "
            "and its asset", w)
    R.check(any(x.startswith("normals: asset %s: " % ex) and
                "not a normal map" in x for x in w),
            "an exemplar as the normal map: a warning naming normals and its "
            "asset", w)
    R.check(done == w, "the done event carries the same warnings", done)
    R.check(st["progress"]["done"] == 1, "... and the job renders", st)
    jid = d.submit({"exemplar": ex, "normals": nm, "frames": 1})
    st, w, _ = warnings_of(d, jid)
    R.check(w == [] and st["spec"]["guide"].get("alpha") == "auto",
            "the sample the right way round: no warnings; guide.alpha auto "
            "in its spec", (w, st["spec"]["guide"]))


def exemplars(d, cli, tmp):
    nm = d.upload_id(read(os.path.join(tmp, "big", "normals.png")))
    for name, make, want in (
            ("wide", lambda p: inputs_gen.painted(p, 128, 96, True),
             "it is 128x96: a lit sphere is square"),
            ("square", lambda p: inputs_gen.painted(p, 96, 96, False),
             "is not the inscribed disc: 100 % of the disc and 100 % of "
             "the pixels outside it are painted")):
        path = os.path.join(tmp, name + ".png")
        make(path)
        ex = d.upload_id(read(path))
        jid = d.submit({"exemplar": ex, "normals": nm, "frames": 1})
        st, w, _ = warnings_of(d, jid)
        R.check(any(x.startswith("exemplar: asset %s: " % ex) and want in x
                    for x in w), "a %s exemplar renders with the warning "
                "'%s'" % (name, want), w)


def premultiplied(d, cli, tmp):
    ex = d.upload_id(read(os.path.join(tmp, "big", "exemplar.png")))
    frames = {}
    for how in ("straight", "premultiplied"):
        path = os.path.join(tmp, how + ".png")
        inputs_gen.sphere(path, 96, how)
        jid = d.submit({"exemplar": ex, "normals": d.upload_id(read(path)),
                        "frames": 1})
        st, w, _ = warnings_of(d, jid)
        r = d.request("GET", "/api/v1/jobs/%s/frames/0.png" % jid)
        out = os.path.join(tmp, "frame-%s.png" % how)
        with open(out, "wb") as f:
            f.write(r.body)
        frames[how] = out
        R.check(r.status == 200 and w == [], "a %s map renders, no warnings"
                % how, (r.status, w))
    rc = inputs_gen.meandiff(frames["straight"], frames["premultiplied"])
    R.check(rc == 0, "the premultiplied map's frame is the straight one's "
            "within 1/255 on average (guide.alpha auto)")


def body(exe, cli, tmp):
    d = lt.Daemon(exe, os.path.join(tmp, "state"), os.path.join(tmp, "d.log"))
    d.start()
    lt.section(R, "sizes", sizes, d, cli, tmp)
    lt.section(R, "swapped", swapped, d, cli, tmp)
    lt.section(R, "exemplars", exemplars, d, cli, tmp)
    lt.section(R, "premultiplied", premultiplied, d, cli, tmp)


if __name__ == "__main__":
    sys.exit(lt.run_test(R, "inputs", body))
