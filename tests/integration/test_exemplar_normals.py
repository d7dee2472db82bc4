#!/usr/bin/env python3
"""The exemplar's own normal map in litblitd (issue 25): `exemplar_normals`
is an asset like the others.

- A multipart job with the part "exemplar_normals" (and a JSON job naming
  the asset id) renders, in each mode, frames byte-identical to the CLI's
  render of the same job document; its spec names the asset.
- Refused at submit with 422 naming exemplar_normals: a map of another
  size than the exemplar's (both sizes in the message; the multipart one
  stores none of its parts), a gray PNG, an EXR without a normal layer;
  an unknown id is unknown_asset; two such parts are bad_multipart;
  exemplar_guide without exemplar_normals names exemplar_guide.
- A map whose header passes but whose pixels are no normals (the painting
  itself, a colour ramp) is decoded at submit as the render decodes it, on
  the verification pool, and refused with 422 invalid_job naming
  exemplar_normals and the CLI's finding, JSON and multipart, no job made,
  no part stored; the verdict is remembered per asset and exemplar_guide
  (a second submit decodes nothing: the pool's refused count stays); the
  preview answers it 422 too.
- A map that shows only the upper normals renders with the coverage
  warning in the job's `warnings` ("the exemplar shows N % of the normals
  frame 0 needs; ..."); the whole sphere's renders without it.
- The store's budget never evicts the asset while a job names it: an
  older unreferenced asset goes instead.
- max_job_cost counts its decode: a term of its own, named when it is
  most of the cost (JSON and multipart, nothing stored).
- GET /api/v1/assets/{id}/coverage.png: a 128x128 PNG whose opaque white
  pixels are the normals the map shows (the upper half of the sphere for
  the upper map; exemplar_guide's y = down mirrors it), with an entity
  tag (304 on If-None-Match) and the asset GET's Cache-Control; 404 for
  an unknown asset or another token's, 422 not_normal_map for a
  painting, 400 for a bad convention; with tokens it is private, and
  another token's exemplar_normals is an unknown asset to a job too.
- The live preview takes exemplar_normals (JSON and the multipart part):
  another picture than the sphere's, its own cache entry, the bytes
  `litblit preview` makes of the same job.

The inputs: `litblit sample` at 96 px, sphere normal maps written here
(16-bit RGBA PNGs, the inscribed disc of the exemplar), an EXR without a
normal layer written by OpenImageIO when python3-openimageio is there.
"""

import hashlib
import json
import math
import os
import re
import subprocess
import sys
import time

sys.dont_write_bytecode = True
HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(HERE, ".."))
sys.path.insert(0, os.path.join(HERE, "..", "cli"))
import lbtest as lt  # noqa: E402
import inputs_gen  # noqa: E402
import pngdiff  # noqa: E402
R = lt.Report()

SIZE = 96


def read(path):
    with open(path, "rb") as f:
        return f.read()


def sphere_map(path, size, ny_min=None):
    """The exemplar's lit sphere as a normal map: the inscribed disc, view
    space, y up, packed (n + 1) / 2, 16-bit RGBA, alpha 0 outside; with
    ny_min only the normals whose y is above it (the rest transparent)."""
    s, r = [], size / 2.0
    for y in range(size):
        for x in range(size):
            nx, ny = (x + 0.5 - r) / r, (r - y - 0.5) / r
            d2 = nx * nx + ny * ny
            if d2 > 1.0 or (ny_min is not None and ny < ny_min):
                s += [0, 0, 0, 0]
                continue
            nz = math.sqrt(1.0 - d2)
            s += [(nx + 1) / 2, (ny + 1) / 2, (nz + 1) / 2, 1.0]
    inputs_gen.write_png(path, size, size, 4, 16, s)
    return read(path)


def gray_png(path, size):
    """An 8-bit gray PNG: no normals in it."""
    import struct
    import zlib
    rows = b"".join(b"\0" + bytes((x * 255 // size) for x in range(size))
                    for _ in range(size))
    data = (lt.PNG_SIG +
            lt.png_chunk(b"IHDR", struct.pack(">IIBBBBB", size, size, 8, 0,
                                              0, 0, 0)) +
            lt.png_chunk(b"IDAT", zlib.compress(rows)) +
            lt.png_chunk(b"IEND", b""))
    with open(path, "wb") as f:
        f.write(data)
    return data


DEPTH_EXR = """
import sys
import numpy as np
import OpenImageIO as oiio
path, size = sys.argv[1], int(sys.argv[2])
spec = oiio.ImageSpec(size, size, 1, oiio.HALF)
spec.channelnames = ("Z",)
out = oiio.ImageOutput.create(path)
if out is None or not out.open(path, spec) or \\
        not out.write_image(np.ones((size, size, 1), np.float32)) or \\
        not out.close():
    sys.exit(1)
"""


def depth_exr(path, size):
    """An EXR of one channel Z (a depth pass) written by OpenImageIO: no
    normal layer. Debian's python3 (python3-openimageio, python3-numpy),
    not another python3 on PATH; None when it lacks them."""
    py = "/usr/bin/python3" if os.access("/usr/bin/python3", os.X_OK) \
        else sys.executable
    p = subprocess.run([py, "-c", DEPTH_EXR, path, str(size)],
                       capture_output=True, timeout=120)
    if p.returncode != 0 or not os.path.exists(path):
        lt.note("no EXR from OpenImageIO (%s): %s" % (
            py, p.stderr.decode("utf-8", "replace")[-200:]))
        return None
    return read(path)


def message(r):
    return (r.error() or {}).get("message") or ""


def field(r):
    return (r.error() or {}).get("field")


def multipart_job(d, job, parts):
    ctype, body = lt.multipart(
        [("job", None, "application/json", json.dumps(job).encode())] +
        parts)
    return d.request("POST", "/api/v1/jobs", body=body,
                     headers={"Content-Type": ctype}, timeout=60)


def cli_frames(cli, tmp, spec, files, name):
    """The CLI's render of the daemon's job document `spec` with the asset
    ids swapped for the files (id -> path): {frame index: bytes}."""
    doc = dict(spec)
    for key in ("exemplar", "exemplar_normals", "normals"):
        if isinstance(doc.get(key), str):
            doc[key] = files[doc[key]]
    job = os.path.join(tmp, name + ".json")
    with open(job, "w") as f:
        json.dump(doc, f)
    out = os.path.join(tmp, "cli-" + name)
    p = subprocess.run([cli, "render", job, "-o", out, "--progress", "none"],
                       capture_output=True, timeout=300 * lt.SLOW)
    if p.returncode != 0:
        raise lt.DaemonError("litblit render %s: exit %d\n%s" % (
            job, p.returncode, p.stderr.decode("utf-8", "replace")))
    frames = {}
    for fn in os.listdir(out):
        m = re.fullmatch(r"frame_(\d{4})\.png", fn)
        if m:
            frames[int(m.group(1))] = read(os.path.join(out, fn))
    return frames


def daemon_frames(d, jid, n):
    got = {}
    for i in range(n):
        r = d.request("GET", "/api/v1/jobs/%s/frames/%d.png" % (jid, i))
        if r.status == 200:
            got[i] = r.body
    return got


class Inputs:
    def __init__(self, cli, tmp):
        self.dir = os.path.join(tmp, "in")
        self.ex, self.nm = lt.sample_pngs(cli, self.dir, SIZE)
        p = lambda n: os.path.join(self.dir, n)  # noqa: E731
        self.paths = {"ex": p("exemplar.png"), "nm": p("normals.png")}
        self.full = sphere_map(p("exn_full.png"), SIZE)
        self.upper = sphere_map(p("exn_upper.png"), SIZE, ny_min=0.25)
        self.small = sphere_map(p("exn_small.png"), 64)
        self.gray = gray_png(p("gray.png"), SIZE)
        self.exr = depth_exr(p("depth.exr"), SIZE)
        for k in ("full", "upper", "small"):
            self.paths[k] = p("exn_%s.png" % k)


def jobs(d, cli, tmp, inp):
    """A multipart job with the part, and JSON jobs by asset id, in each
    mode: the CLI's frames, byte for byte."""
    r = multipart_job(d, {"frames": 2}, [
        ("exemplar", "exemplar.png", "image/png", inp.ex),
        ("exemplar_normals", "exn.png", "image/png", inp.full),
        ("normal", "normals.png", "image/png", inp.nm)])
    R.check(r.status == 202, "a multipart job with an exemplar_normals "
            "part: 202", r)
    if r.status != 202:
        return
    jid = r.json()["id"]
    st = d.wait_job(jid, timeout=120)
    spec = st.get("spec") or d.job(jid).get("spec") or {}
    exn_id = "sha256:" + hashlib.sha256(inp.full).hexdigest()
    R.check(spec.get("exemplar_normals") == exn_id and
            isinstance(spec.get("exemplar_guide"), dict),
            "its spec names the part's asset, with its exemplar_guide",
            {k: spec.get(k) for k in ("exemplar_normals", "exemplar_guide")})
    ids = {spec.get("exemplar"): inp.paths["ex"],
           spec.get("normals"): inp.paths["nm"], exn_id: inp.paths["full"]}
    want = cli_frames(cli, tmp, spec, ids, "multipart")
    got = daemon_frames(d, jid, 2)
    R.check(len(want) == 2 and got == want,
            "its frames are the CLI's render of the same job, byte for byte",
            "%d CLI frames, %d daemon frames, equal: %s"
            % (len(want), len(got), got == want))
    ex, nm = d.upload_id(inp.ex), d.upload_id(inp.nm)
    for mode in ("multilayer", "litsphere", "styleblit"):
        jid = d.submit({"exemplar": ex, "normals": nm, "exemplar_normals":
                        exn_id, "frames": 2, "mode": mode})
        st = d.wait_job(jid, timeout=120)
        want = cli_frames(cli, tmp, st["spec"], ids, mode)
        got = daemon_frames(d, jid, 2)
        R.check(len(want) == 2 and got == want,
                "%s, a JSON job naming the asset: the CLI's frames, byte "
                "for byte" % mode, "%d CLI frames, %d daemon frames"
                % (len(want), len(got)))
    # without it: the sphere, as before (not the same frames)
    jid = d.submit({"exemplar": ex, "normals": nm, "frames": 2,
                    "mode": "styleblit"})
    st = d.wait_job(jid, timeout=120)
    R.check("exemplar_normals" not in st["spec"] and
            "exemplar_guide" not in st["spec"],
            "a job without it: no exemplar_normals nor exemplar_guide in "
            "its spec", sorted(st["spec"]))


def refusals(d, cli, tmp, inp):
    ex, nm = d.upload_id(inp.ex), d.upload_id(inp.nm)
    small = d.upload_id(inp.small)
    r = d.request("POST", "/api/v1/jobs", body={
        "exemplar": ex, "normals": nm, "exemplar_normals": small})
    R.check(r.status == 422 and lt.error_code(r) == "invalid_job" and
            field(r) == "exemplar_normals" and
            "asset %s is 64x64" % small in message(r) and
            "the exemplar (asset %s) is 96x96" % ex in message(r),
            "a 64 px map for a 96 px exemplar: 422 invalid_job naming "
            "exemplar_normals, the asset and both sizes", r)
    before = lt.stored_assets(d)
    r = multipart_job(d, {}, [
        ("exemplar", "ex.png", "image/png", lt.png_variant(inp.ex, "mp")),
        ("exemplar_normals", "small.png", "image/png",
         lt.png_variant(inp.small, "mp")),
        ("normal", "nm.png", "image/png", lt.png_variant(inp.nm, "mp"))])
    R.check(r.status == 422 and field(r) == "exemplar_normals" and
            "is 64x64" in message(r) and "is 96x96" in message(r),
            "the same as a multipart form: 422 naming exemplar_normals and "
            "both sizes", r)
    R.check(lt.stored_assets(d) == before, "... and none of its parts is "
            "stored", "")
    gray = d.upload_id(inp.gray)
    r = d.request("POST", "/api/v1/jobs", body={
        "exemplar": ex, "normals": nm, "exemplar_normals": gray})
    R.check(r.status == 422 and field(r) == "exemplar_normals" and
            "gray PNG, which holds no normals" in message(r),
            "a gray PNG: 422 naming exemplar_normals: it holds no normals", r)
    r = multipart_job(d, {}, [
        ("exemplar", "ex.png", "image/png", inp.ex),
        ("exemplar_normals", "gray.png", "image/png", inp.gray),
        ("normal", "nm.png", "image/png", inp.nm)])
    R.check(r.status == 422 and field(r) == "exemplar_normals",
            "... as a part too", r)
    if inp.exr is not None:
        depth = d.upload_id(inp.exr)
        r = d.request("POST", "/api/v1/jobs", body={
            "exemplar": ex, "normals": nm, "exemplar_normals": depth})
        R.check(r.status == 422 and field(r) == "exemplar_normals" and
                "no normal layer" in message(r) and "layers: Z" in message(r)
                and message(r).endswith("name one in exemplar_guide.layer"),
                "an EXR of a depth pass (OpenImageIO's): 422 naming "
                "exemplar_normals: no normal layer, its layers, and the key "
                "to name one (exemplar_guide.layer)", r)
        r = multipart_job(d, {}, [
            ("exemplar", "ex.png", "image/png", inp.ex),
            ("exemplar_normals", "depth.exr", "image/x-exr", inp.exr),
            ("normal", "nm.png", "image/png", inp.nm)])
        R.check(r.status == 422 and lt.error_code(r) == "no_normal_layer"
                and field(r) == "exemplar_normals" and
                message(r).endswith("name one in exemplar_guide.layer"),
                "... as a part: 422 no_normal_layer naming exemplar_normals "
                "(and exemplar_guide.layer)", r)
    else:
        lt.note("python3-openimageio missing: the EXR refusals not checked")
    # a painting: its header is a normal map's, its pixels are not (the
    # decode at submit says so; section "content" has the rest)
    r = d.request("POST", "/api/v1/jobs", body={
        "exemplar": ex, "normals": nm, "exemplar_normals": ex, "frames": 1})
    R.check(r.status == 422 and field(r) == "exemplar_normals" and
            message(r).startswith("exemplar_normals: asset %s: " % ex) and
            "not a normal map" in message(r),
            "the painting as its own normal map: 422 at submit, naming "
            "exemplar_normals and the asset: not a normal map", r)
    r = d.request("POST", "/api/v1/jobs", body={
        "exemplar": ex, "normals": nm,
        "exemplar_normals": "sha256:" + "1" * 64})
    R.check(r.status == 422 and lt.error_code(r) == "unknown_asset" and
            field(r) == "exemplar_normals",
            "an unknown asset id: 422 unknown_asset naming exemplar_normals",
            r)
    r = d.request("POST", "/api/v1/jobs", body={
        "exemplar": ex, "normals": nm, "exemplar_guide": {"y": "down"}})
    R.check(r.status == 422 and field(r) == "exemplar_guide",
            "exemplar_guide without exemplar_normals: 422 naming "
            "exemplar_guide", r)
    r = multipart_job(d, {}, [
        ("exemplar", "ex.png", "image/png", inp.ex),
        ("exemplar_normals", "a.png", "image/png", inp.full),
        ("exemplar_normals", "b.png", "image/png", inp.upper),
        ("normal", "nm.png", "image/png", inp.nm)])
    R.check(r.status == 400 and lt.error_code(r) == "bad_multipart" and
            field(r) == "exemplar_normals",
            "two exemplar_normals parts: 400 bad_multipart", r)
    R.check(d.request("GET", "/healthz").status == 200,
            "the daemon keeps serving", "")


def ramp_png(path, size):
    """A colour ramp (the CLI test's ramp.png): RGB, the exemplar's size, a
    picture whose vectors are no normals."""
    s = []
    for y in range(size):
        for x in range(size):
            s += [0.15 + x / 200.0, 0.25 + y / 190.0, 0.35]
    inputs_gen.write_png(path, size, size, 3, 8, s)
    return read(path)


def cli_finding(cli, tmp, inp, ramp_path):
    """What `litblit render` says of the ramp as the exemplar's normal
    map: the text after "exemplar_normals: ramp.png: " (exit 2)."""
    p = subprocess.run([cli, "render", "--exemplar", inp.paths["ex"],
                        "--normal", inp.paths["nm"], "--exemplar-normals",
                        ramp_path, "-o", os.path.join(tmp, "o_ramp"),
                        "--progress", "none"],
                       capture_output=True, timeout=120 * lt.SLOW)
    err = p.stderr.decode("utf-8", "replace")
    m = re.search(r"exemplar_normals: %s: (.+)" % re.escape(ramp_path), err)
    R.check(p.returncode == 2 and m is not None,
            "the CLI refuses the ramp as exemplar_normals (exit 2)", err)
    return m.group(1).strip() if m else None


def job_count(d):
    return len(d.get_json("/api/v1/jobs?limit=1000").get("jobs") or [])


def content(d, cli, tmp, inp):
    """A picture uploaded as exemplar_normals (RGB, the right size: its
    header passes) is decoded at submit as the render decodes it, on the
    verification pool, and refused with 422 naming the field and the CLI's
    finding: no job. The verdict is remembered: a second submit of the
    asset decodes nothing (the pool's check count does not move)."""
    ramp_path = os.path.join(inp.dir, "ramp.png")
    ramp = ramp_png(ramp_path, SIZE)
    finding = cli_finding(cli, tmp, inp, ramp_path)
    if finding is None:
        return
    ex, nm = d.upload_id(inp.ex), d.upload_id(inp.nm)
    rid = d.upload_id(ramp)
    jobs0 = job_count(d)

    def checks(result):
        return d.metric("litblit_upload_checks_total",
                        '{result="%s"}' % result) or 0
    refused0 = checks("refused")
    doc = {"exemplar": ex, "normals": nm, "exemplar_normals": rid}
    r = d.request("POST", "/api/v1/jobs", body=doc, timeout=60)
    R.check(r.status == 422 and lt.error_code(r) == "invalid_job" and
            field(r) == "exemplar_normals" and
            message(r) == "exemplar_normals: asset %s: %s" % (rid, finding),
            "JSON, a ramp picture as exemplar_normals: 422 invalid_job "
            "naming exemplar_normals, the asset and the CLI's finding (%s)"
            % finding, r)
    refused1 = checks("refused")
    R.check(refused1 == refused0 + 1, "... decoded once on the verification "
            "pool (a refused check)", "%s -> %s" % (refused0, refused1))
    r = d.request("POST", "/api/v1/jobs", body=doc, timeout=60)
    R.check(r.status == 422 and field(r) == "exemplar_normals" and
            finding in message(r),
            "a second submit of the same asset: 422 again", r)
    R.check(checks("refused") == refused1,
            "... without a second decode (the verdict remembered)",
            "%s -> %s" % (refused1, checks("refused")))
    # another exemplar_guide reads the same bytes otherwise: decoded again
    r = d.request("POST", "/api/v1/jobs", body=dict(
        doc, exemplar_guide={"y": "down"}), timeout=60)
    R.check(r.status == 422 and field(r) == "exemplar_normals" and
            checks("refused") == refused1 + 1,
            "another exemplar_guide: decoded again, 422 again", r)
    before = lt.stored_assets(d)
    r = multipart_job(d, {}, [
        ("exemplar", "ex.png", "image/png", lt.png_variant(inp.ex, "rp")),
        ("exemplar_normals", "ramp.png", "image/png",
         lt.png_variant(ramp, "rp")),
        ("normal", "nm.png", "image/png", lt.png_variant(inp.nm, "rp"))])
    R.check(r.status == 422 and lt.error_code(r) == "invalid_job" and
            field(r) == "exemplar_normals" and
            message(r) == 'exemplar_normals part ("ramp.png"): %s' % finding,
            "multipart, the ramp as the exemplar_normals part: 422 naming "
            "exemplar_normals, the part's file and the CLI's finding", r)
    R.check(lt.stored_assets(d) == before, "... and none of its parts is "
            "stored", "")
    # the ramp's bytes stored already (the asset): the part is decoded on
    # the pool, or answered from the verdict the JSON submit left
    r = multipart_job(d, {}, [
        ("exemplar", "ex.png", "image/png", inp.ex),
        ("exemplar_normals", "ramp.png", "image/png", ramp),
        ("normal", "nm.png", "image/png", inp.nm)])
    R.check(r.status == 422 and field(r) == "exemplar_normals" and
            finding in message(r),
            "multipart, the stored ramp's bytes as the part: 422 too", r)
    # a multipart job whose document names the stored asset (the form
    # does so for a map the daemon holds): its content checked with the
    # parts, the verdict remembered (no decode)
    refused2 = checks("refused")
    r = multipart_job(d, {"exemplar_normals": rid}, [
        ("exemplar", "ex.png", "image/png", inp.ex),
        ("normal", "nm.png", "image/png", inp.nm)])
    R.check(r.status == 422 and lt.error_code(r) == "invalid_job" and
            field(r) == "exemplar_normals" and
            message(r) == "exemplar_normals: asset %s: %s" % (rid, finding),
            "multipart, the document naming the stored ramp by id: 422 "
            "naming exemplar_normals, the asset and the finding", r)
    R.check(checks("refused") == refused2, "... from the remembered "
            "verdict (no decode)", "%s -> %s" % (refused2, checks("refused")))
    r = multipart_job(d, {"exemplar_normals": rid,
                          "exemplar_guide": {"z": "away"}}, [
        ("exemplar", "ex.png", "image/png", inp.ex),
        ("normal", "nm.png", "image/png", inp.nm)])
    R.check(r.status == 422 and field(r) == "exemplar_normals" and
            finding in message(r) and checks("refused") == refused2 + 1,
            "... with another exemplar_guide: read from the store and "
            "decoded on the pool, 422", r)
    R.check(job_count(d) == jobs0, "GET /api/v1/jobs lists no job from "
            "these", "%d -> %d jobs" % (jobs0, job_count(d)))
    R.check(d.request("GET", "/healthz").status == 200,
            "the daemon keeps serving", "")
    # a good map still goes through, by id and as a part, and renders
    full = d.upload_id(inp.full)
    jid = d.submit({"exemplar": ex, "normals": nm, "exemplar_normals": full,
                    "frames": 1})
    st = d.wait_job(jid, timeout=120)
    R.check(st.get("status") == "succeeded",
            "the sphere's normal map by id: 202, and it renders", st)
    r = multipart_job(d, {"frames": 1}, [
        ("exemplar", "ex.png", "image/png", lt.png_variant(inp.ex, "ok")),
        ("exemplar_normals", "exn.png", "image/png",
         lt.png_variant(inp.full, "ok")),
        ("normal", "nm.png", "image/png", inp.nm)])
    R.check(r.status == 202, "... and as a part: 202", r)
    if r.status == 202:
        st = d.wait_job(r.json()["id"], timeout=120)
        R.check(st.get("status") == "succeeded", "... and it renders", st)
    r = multipart_job(d, {"frames": 1, "exemplar_normals": full}, [
        ("exemplar", "ex.png", "image/png", inp.ex),
        ("normal", "nm.png", "image/png", inp.nm)])
    R.check(r.status == 202, "... and named by id in a multipart job: 202",
            r)
    if r.status == 202:
        st = d.wait_job(r.json()["id"], timeout=120)
        R.check(st.get("status") == "succeeded", "... and it renders", st)
    # the preview: the same finding, 422 naming the field
    r = d.request("POST", "/api/v1/preview", body={
        "job": {"exemplar": ex, "normals": nm, "exemplar_normals": rid},
        "size": 64}, timeout=60)
    R.check(r.status == 422 and field(r) == "exemplar_normals" and
            finding in message(r),
            "a preview with the ramp as exemplar_normals: 422 naming "
            "exemplar_normals and the finding", r)
    ctype, body = lt.multipart([
        ("job", None, "application/json", json.dumps(
            {"job": {"frames": 1}, "size": 64}).encode()),
        ("exemplar", "ex.png", "image/png", inp.ex),
        ("exemplar_normals", "ramp2.png", "image/png",
         lt.png_variant(ramp, "pv")),
        ("normal", "nm.png", "image/png", inp.nm)])
    r = d.request("POST", "/api/v1/preview", body=body,
                  headers={"Content-Type": ctype}, timeout=60)
    R.check(r.status == 422 and field(r) == "exemplar_normals" and
            finding in message(r),
            "... as the preview's multipart part: 422 naming "
            "exemplar_normals", r)
    R.check(d.request("GET", "/healthz").status == 200,
            "the daemon still serves", "")


def coverage_warning(d, cli, tmp, inp):
    ex, nm = d.upload_id(inp.ex), d.upload_id(inp.nm)
    upper, full = d.upload_id(inp.upper), d.upload_id(inp.full)
    jid = d.submit({"exemplar": ex, "normals": nm, "exemplar_normals": upper,
                    "frames": 1})
    st = d.wait_job(jid, timeout=120)
    w = st.get("warnings") or []
    cov = [x for x in w if re.fullmatch(
        r"the exemplar shows \d+ % of the normals frame 0 needs; the rest "
        r"is filled from the nearest painted normals", x)]
    R.check(len(cov) == 1, "a map of the upper normals only: the coverage "
            "warning in the job's warnings", w)
    pct = int(re.search(r"shows (\d+) %", cov[0]).group(1)) if cov else -1
    R.check(0 < pct < 95, "... naming a share under 95 %", pct)
    jid = d.submit({"exemplar": ex, "normals": nm, "exemplar_normals": full,
                    "frames": 1})
    st = d.wait_job(jid, timeout=120)
    w = st.get("warnings") or []
    R.check(not any("the exemplar shows" in x for x in w),
            "the whole sphere's map: no coverage warning", w)
    r, evs, _ = lt.sse_read(d, "/api/v1/jobs/%s/events" % jid)
    R.check(st["progress"]["done"] == 1, "... and it renders", st)


def budget(exe, cli, tmp, inp):
    """max_store_bytes: the oldest asset is the exemplar's normal map a
    job names; an upload past the budget evicts an unreferenced one."""
    conf = os.path.join(tmp, "budget.conf")
    with open(conf, "w") as f:
        f.write("max_store_bytes = 2500000\n")
    d = lt.Daemon(exe, os.path.join(tmp, "state-budget"),
                  os.path.join(tmp, "budget.log"), config=conf)
    d.start()
    ex, nm = d.upload_id(inp.ex), d.upload_id(inp.nm)
    exn = d.upload_id(inp.full)
    jid = d.submit({"exemplar": ex, "normals": nm, "exemplar_normals": exn,
                    "frames": 1})
    d.wait_job(jid, timeout=120)
    noise = [noise_png(400, 400, i) for i in range(4)]
    ids = [d.upload_id(p) for p in noise[:3]]

    def age(aid, seconds):
        path = os.path.join(d.state_dir, "assets", aid.split(":")[1] + ".png")
        t = time.time() - seconds
        os.utime(path, (t, t))
    age(exn, 7200)
    for i, aid in enumerate(ids):
        age(aid, 3600 - 600 * i)
    r = d.upload(noise[3])
    R.check(r.status == 201, "an upload past the budget: 201 (something "
            "was evicted)", r)
    st = [d.request("GET", "/api/v1/assets/" + a).status for a in [exn] + ids]
    R.check(st[0] == 200, "the exemplar_normals a job names is kept, though "
            "the oldest", st)
    R.check(st[1] == 404, "the oldest unreferenced asset went instead", st)
    d.request("DELETE", "/api/v1/jobs/" + jid)
    d.stop()


def flat_png(w, h, rgb):
    """An opaque RGB PNG of one colour (compresses to little; what the
    cost reads is its header)."""
    import struct
    import zlib
    row = b"\0" + bytes(rgb) * w
    return (lt.PNG_SIG +
            lt.png_chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0,
                                              0)) +
            lt.png_chunk(b"IDAT", zlib.compress(row * h, 9)) +
            lt.png_chunk(b"IEND", b""))


def cost(exe, cli, tmp, inp):
    """max_job_cost = 20: a 2048^2 exemplar at sigma 1 costs 1.4, its
    normal map 21 more (5 a megapixel): refused naming that term, JSON
    and multipart (storing none of its parts); the job without it is
    taken."""
    conf = os.path.join(tmp, "cost.conf")
    with open(conf, "w") as f:
        f.write("max_job_cost = 20\n")
    d = lt.Daemon(exe, os.path.join(tmp, "state-cost"),
                  os.path.join(tmp, "cost.log"), config=conf)
    d.start()
    ex_png = flat_png(2048, 2048, (200, 120, 80))
    exn_png = flat_png(2048, 2048, (128, 128, 255))
    ex, exn, nm = d.upload_id(ex_png), d.upload_id(exn_png), \
        d.upload_id(lt.sample_pngs(cli, os.path.join(tmp, "in16"), 16)[1])
    job = {"exemplar": ex, "normals": nm, "frames": 1,
           "params": {"sigma": 1}}
    r = d.request("POST", "/api/v1/jobs", body=job)
    R.check(r.status == 202, "a 2048^2 exemplar at sigma 1 on a 16 px map: "
            "taken under max_job_cost 20", r)
    if r.status == 202:
        d.request("DELETE", "/api/v1/jobs/" + r.json()["id"])
    r = d.request("POST", "/api/v1/jobs", body=dict(job, exemplar_normals=exn))
    msg = message(r)
    if r.status == 202:
        d.request("DELETE", "/api/v1/jobs/" + r.json()["id"])
    R.check(r.status == 422 and lt.error_code(r) == "invalid_job" and
            "exemplar_normals 21)" in msg and
            "most of it is the exemplar_normals term" in msg,
            "with its 2048^2 normal map: 422 naming the exemplar_normals "
            "term (21)", (r.status, msg))
    before = lt.stored_assets(d)
    ctype, body = lt.multipart([
        ("job", None, "application/json", json.dumps(
            {"frames": 1, "params": {"sigma": 1}}).encode()),
        ("exemplar", "ex.png", "image/png", lt.png_variant(ex_png, "c")),
        ("exemplar_normals", "exn.png", "image/png",
         lt.png_variant(exn_png, "c")),
        ("normal", "nm.png", "image/png",
         lt.sample_pngs(cli, os.path.join(tmp, "in16"), 16)[1])])
    r = d.request("POST", "/api/v1/jobs", body=body,
                  headers={"Content-Type": ctype}, timeout=60)
    if r.status == 202:
        d.request("DELETE", "/api/v1/jobs/" + r.json()["id"])
    R.check(r.status == 422 and "exemplar_normals term" in message(r) and
            lt.stored_assets(d) == before,
            "the same as a multipart form: 422, none of its parts stored",
            (r.status, message(r)))
    d.stop()


def owners(exe, cli, tmp, inp):
    """With tokens: another token's exemplar_normals is as no asset (the
    job, coverage.png), the owner's coverage.png is private."""
    ta, tb = "exn-test-token-a-0123456789abcdef", "exn-test-token-b-0123456789abcdef"
    toks = os.path.join(tmp, "exn.tokens")
    with open(toks, "w") as f:
        f.write(ta + "\n" + tb + "\n")
    os.chmod(toks, 0o600)
    conf = os.path.join(tmp, "owners.conf")
    with open(conf, "w") as f:
        f.write("tokens_file = %s\n" % toks)
    d = lt.Daemon(exe, os.path.join(tmp, "state-owners"),
                  os.path.join(tmp, "owners.log"), config=conf)
    d.start()
    d.token = ta
    exn = d.upload_id(inp.full)
    r = d.request("GET", "/api/v1/assets/%s/coverage.png" % exn)
    R.check(r.status == 200 and r.header("Cache-Control") ==
            "private, max-age=31536000, immutable",
            "the owner's coverage.png: 200, Cache-Control private", r)
    d.token = tb
    ex, nm = d.upload_id(inp.ex), d.upload_id(inp.nm)
    r = d.request("GET", "/api/v1/assets/%s/coverage.png" % exn)
    R.check(r.status == 404 and lt.error_code(r) == "no_such_asset",
            "another token's asset: coverage.png 404 no_such_asset", r)
    r = d.request("POST", "/api/v1/jobs", body={
        "exemplar": ex, "normals": nm, "exemplar_normals": exn})
    R.check(r.status == 422 and lt.error_code(r) == "unknown_asset" and
            field(r) == "exemplar_normals",
            "... and a job naming it: 422 unknown_asset", r)
    # another token's picture: its content is not checked for this one
    # (the answer would tell what it holds), it is an unknown asset
    d.token = ta
    ramp = d.upload_id(ramp_png(os.path.join(tmp, "ramp_a.png"), SIZE))
    d.token = tb
    for how, r in (
            ("JSON", d.request("POST", "/api/v1/jobs", body={
                "exemplar": ex, "normals": nm, "exemplar_normals": ramp})),
            ("multipart", multipart_job(d, {"exemplar_normals": ramp}, [
                ("exemplar", "ex.png", "image/png", inp.ex),
                ("normal", "nm.png", "image/png", inp.nm)]))):
        R.check(r.status == 422 and lt.error_code(r) == "unknown_asset" and
                field(r) == "exemplar_normals" and
                "covered pixels" not in message(r),
                "%s naming another token's ramp: 422 unknown_asset, no "
                "finding" % how, r)
    r = d.request("GET", "/api/v1/assets/%s/coverage.png" % exn, token="")
    R.check(r.status == 401, "no token: 401", r)
    d.stop()


def noise_png(w, h, seed):
    """An RGBA PNG of noise, stored uncompressed: about 4 w h bytes."""
    import random
    import struct
    import zlib
    rnd = random.Random(seed)
    rows = b"".join(b"\0" + rnd.randbytes(w * 4) for _ in range(h))
    return (lt.PNG_SIG +
            lt.png_chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 6, 0, 0,
                                              0)) +
            lt.png_chunk(b"IDAT", zlib.compress(rows, 0)) +
            lt.png_chunk(b"IEND", b""))


def png_pixels(tmp, data, name):
    path = os.path.join(tmp, name)
    with open(path, "wb") as f:
        f.write(data)
    return pngdiff.decode(path)


def opaque_white(px, x, y):
    w, h, c, s = px
    i = (y * w + x) * c
    return c == 4 and s[i:i + 4] == (255, 255, 255, 255)


def coverage_png(d, cli, tmp, inp):
    upper, full = d.upload_id(inp.upper), d.upload_id(inp.full)
    path = "/api/v1/assets/%s/coverage.png" % upper
    r = d.request("GET", path)
    R.check(r.status == 200 and r.header("Content-Type") == "image/png" and
            lt.png_info(r.body) == (128, 128, 4, 8),
            "coverage.png of the upper map: 200, a 128x128 RGBA PNG", r)
    if r.status != 200:
        return
    px = png_pixels(tmp, r.body, "cov_upper.png")
    top = [opaque_white(px, x, 24) for x in range(56, 72)]
    bottom = [opaque_white(px, x, 104) for x in range(56, 72)]
    R.check(all(top) and not any(bottom),
            "its upper normals opaque white, its lower ones not",
            (top, bottom))
    full_px = png_pixels(tmp, d.request(
        "GET", "/api/v1/assets/%s/coverage.png" % full).body, "cov_full.png")
    n_full = sum(opaque_white(full_px, x, y) for y in range(128)
                 for x in range(128))
    n_upper = sum(opaque_white(px, x, y) for y in range(128)
                  for x in range(128))
    R.check(0 < n_upper < 0.7 * n_full,
            "the whole sphere's map shows more (%d opaque white pixels, the "
            "upper map %d)" % (n_full, n_upper), (n_full, n_upper))
    etag = r.header("ETag")
    R.check(etag is not None and etag.startswith('"') and
            r.header("Cache-Control") == "public, max-age=31536000, immutable",
            "an entity tag, and the asset GET's Cache-Control",
            (etag, r.header("Cache-Control")))
    r2 = d.request("GET", path, headers={"If-None-Match": etag})
    R.check(r2.status == 304 and r2.body == b"" and
            r2.header("ETag") == etag, "If-None-Match: 304", r2)
    r2 = d.request("HEAD", path)
    R.check(r2.status == 200 and r2.body == b"" and
            r2.header("ETag") == etag, "HEAD: 200, no body", r2)
    r2 = d.request("GET", path + "?y=down")
    R.check(r2.status == 200 and r2.header("ETag") != etag,
            "?y=down (exemplar_guide.y): 200, another entity tag", r2)
    if r2.status == 200:
        down = png_pixels(tmp, r2.body, "cov_down.png")
        R.check(all(opaque_white(down, x, 104) for x in range(56, 72)) and
                not any(opaque_white(down, x, 24) for x in range(56, 72)),
                "... and the picture upside down", "")
    r2 = d.request("GET", path + "?y=sideways")
    R.check(r2.status == 400 and lt.error_code(r2) == "bad_parameter" and
            field(r2) == "y", "?y=sideways: 400 bad_parameter naming y", r2)
    r2 = d.request("GET", "/api/v1/assets/sha256:%s/coverage.png" % ("2" * 64))
    R.check(r2.status == 404 and lt.error_code(r2) == "no_such_asset",
            "an unknown asset: 404 no_such_asset", r2)
    r2 = d.request("GET", "/api/v1/assets/nothing/coverage.png")
    R.check(r2.status == 404, "not an asset id: 404", r2)
    ex = d.upload_id(inp.ex)
    r2 = d.request("GET", "/api/v1/assets/%s/coverage.png" % ex)
    R.check(r2.status == 422 and lt.error_code(r2) == "not_normal_map" and
            "not a normal map" in message(r2),
            "the painting itself: 422 not_normal_map", r2)
    gray = d.upload_id(inp.gray)
    r2 = d.request("GET", "/api/v1/assets/%s/coverage.png" % gray)
    R.check(r2.status == 422 and field(r2) == "exemplar_normals",
            "a gray PNG: 422 naming exemplar_normals", r2)


def preview(d, cli, tmp, inp):
    ex, nm = d.upload_id(inp.ex), d.upload_id(inp.nm)
    exn = d.upload_id(inp.upper)
    job = {"exemplar": ex, "normals": nm, "frames": 4}

    def pv(doc):
        return d.request("POST", "/api/v1/preview", body=doc, timeout=60)
    plain = pv({"job": job, "size": 64})
    r = pv({"job": dict(job, exemplar_normals=exn), "size": 64})
    R.check(r.status == 200 and lt.png_info(r.body)[:2] == (64, 64) and
            r.header("X-Litblit-Preview-Cache") == "miss",
            "a preview with exemplar_normals: 200, prepared (its own cache "
            "entry)", r)
    R.check(plain.status == 200 and r.body != plain.body,
            "another picture than the sphere's", plain)
    with_exn = r.body
    r = pv({"job": dict(job, exemplar_normals=exn,
                        params={"alpha": 2.5}), "size": 64})
    R.check(r.status == 200 and r.header("X-Litblit-Preview-Cache") == "hit",
            "another alpha with the same map: from the cache", r)
    r = pv({"job": dict(job, exemplar_normals=exn,
                        exemplar_guide={"y": "down"}), "size": 64})
    R.check(r.status == 200 and r.header("X-Litblit-Preview-Cache") == "miss"
            and r.body != with_exn,
            "another exemplar_guide: prepared again, another picture", r)
    r = pv({"job": dict(job, exemplar_normals=d.upload_id(inp.small)),
            "size": 64})
    R.check(r.status == 422 and field(r) == "exemplar_normals" and
            "64x64" in message(r) and "96x96" in message(r),
            "a 64 px map for the 96 px exemplar: 422 naming exemplar_normals "
            "and both sizes", r)
    ctype, body = lt.multipart([
        ("job", None, "application/json", json.dumps(
            {"job": {"frames": 4}, "size": 64}).encode()),
        ("exemplar", "ex.png", "image/png", inp.ex),
        ("exemplar_normals", "exn.png", "image/png", inp.upper),
        ("normal", "nm.png", "image/png", inp.nm)])
    r = d.request("POST", "/api/v1/preview", body=body,
                  headers={"Content-Type": ctype}, timeout=60)
    R.check(r.status == 200 and r.body == with_exn,
            "multipart, the map as the exemplar_normals part: the same "
            "picture", r)
    doc = dict(job, exemplar=inp.paths["ex"], normals=inp.paths["nm"],
               exemplar_normals=inp.paths["upper"])
    path = os.path.join(tmp, "pv.json")
    with open(path, "w") as f:
        json.dump(doc, f)
    out = os.path.join(tmp, "pv_cli.png")
    p = subprocess.run([cli, "preview", path, "--size", "64", "-o", out],
                       capture_output=True, timeout=120 * lt.SLOW)
    R.check(p.returncode == 0 and os.path.exists(out) and
            read(out) == with_exn,
            "litblit preview of the same job writes the same bytes",
            p.stderr.decode("utf-8", "replace")[-300:])


def body(exe, cli, tmp):
    inp = Inputs(cli, tmp)
    d = lt.Daemon(exe, os.path.join(tmp, "state"), os.path.join(tmp, "d.log"))
    d.start()
    lt.section(R, "jobs", jobs, d, cli, tmp, inp)
    lt.section(R, "refusals", refusals, d, cli, tmp, inp)
    lt.section(R, "content", content, d, cli, tmp, inp)
    lt.section(R, "coverage warning", coverage_warning, d, cli, tmp, inp)
    lt.section(R, "coverage.png", coverage_png, d, cli, tmp, inp)
    lt.section(R, "preview", preview, d, cli, tmp, inp)
    d.stop()
    lt.section(R, "budget", budget, exe, cli, tmp, inp)
    lt.section(R, "cost", cost, exe, cli, tmp, inp)
    lt.section(R, "owners", owners, exe, cli, tmp, inp)


if __name__ == "__main__":
    sys.exit(lt.run_test(R, "exn", body))
