"""Checks of tests/blender/test_blender.sh on what Blender and litblit wrote.
Plain Python 3 (standard library; run by python3 or Blender's Python).

  check.py exr CACHE
      the add-on's EXRs: one per frame, float channels
      <ViewLayer>.Normal.X/Y/Z, .Position.X/Y/Z, .Combined.A, ZIP; and the
      job's camera matrices agree with Blender's own camera space: Rᵀn of
      the world-space Normal pass equals the AOV ViewN (Vector Transform
      World -> Camera, z negated) to 1e-4 on covered pixels.

  check.py guidance CACHE DIR TOL
      DIR/guidance_NNNN.png (litblit's 16-bit guidance layer of
      CACHE/job.json, lighting 0) against Blender's camera-space normals
      (the AOV, normalised, z negated) on fully covered pixels: max error
      <= TOL per component; and against Rᵀn computed here. A perspective
      job's guidance is in litblit's per-pixel view basis (three.js
      matcap: v toward the eye, x = norm(v.z, 0, -v.x), y = v × x), so
      the camera-space truth is expressed in that basis first.

  check.py fov CACHE
      a perspective job's guide.fov and camera matrices reproject Blender's
      Position pass onto the pixels it was rendered in.

  check.py same DIR LAYER TOL MINSAME
      every DIR/LAYER_NNNN.png is the same image: per component at most TOL
      (in units of the sample's full scale) apart from the first, on pixels
      both cover fully, with at least MINSAME of the pixels identical.

  check.py chunk WHOLE CHUNK WHAT
      every frame file in CHUNK (a chunk of a shot, numbered by Blender
      frame) is byte-identical to the file of the same name in WHOLE (the
      whole shot); for those that are not, their mean |difference|.

Prints "ok - ..." / "not ok - ..." lines and "# ..." notes; exit status 1
when a check failed.
"""

import json
import math
import os
import re
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import lbimg  # noqa: E402

failed = 0


def ok(msg):
    print("ok - " + msg, flush=True)


def bad(msg):
    global failed
    failed += 1
    print("not ok - " + msg, flush=True)


def note(msg):
    print("# " + msg, flush=True)


def load_job(cache):
    with open(os.path.join(cache, "job.json")) as f:
        job = json.load(f)
    normals = job["normals"]
    cams = job["guide"]["camera"]
    if isinstance(normals, str):
        normals, cams = [normals], [cams]
    return job, [os.path.join(cache, n) for n in normals], cams


def norm(v):
    n = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    return (v[0] / n, v[1] / n, v[2] / n) if n > 0 else (0.0, 0.0, 0.0)


def rotation(m):
    """The camera-to-world rotation with unit columns (scale removed)."""
    cols = [norm([m[0][j], m[1][j], m[2][j]]) for j in range(3)]
    return [[cols[j][i] for j in range(3)] for i in range(3)]


def truth(path, m, layer):
    """Per pixel: (alpha, AOV camera-space normal in litblit's convention,
    Rᵀn of the Normal pass), both normalised; None where alpha is 0."""
    w, h, px = lbimg.read_exr(path)
    R = rotation(m)
    a = px[layer + ".Combined.A"]
    nx, ny, nz = (px["%s.Normal.%s" % (layer, c)] for c in "XYZ")
    vr, vg, vb = (px["%s.ViewN.%s" % (layer, c)] for c in "RGB")
    out = []
    for i in range(w * h):
        if a[i] <= 0.0:
            out.append(None)
            continue
        n = (nx[i], ny[i], nz[i])
        rtn = norm([R[0][j] * n[0] + R[1][j] * n[1] + R[2][j] * n[2]
                    for j in range(3)])
        aov = norm((vr[i], vg[i], -vb[i]))
        out.append((a[i], aov, rtn))
    return w, h, out


def cmd_exr(cache):
    job, exrs, cams = load_job(cache)
    layer = job["guide"]["layer"][:-len(".Normal")]
    need = ["%s.%s" % (layer, c) for c in
            ("Normal.X", "Normal.Y", "Normal.Z", "Position.X", "Position.Y",
             "Position.Z", "Combined.A")]
    worst = 0.0
    covered = 0
    for path, m in zip(exrs, cams):
        with open(path, "rb") as f:
            attrs, _ = lbimg.exr_header(f.read())
        chans = {c[0]: c[1] for c in lbimg.exr_channels(attrs["channels"][1])}
        missing = [c for c in need if c not in chans]
        comp = attrs["compression"][1][0]
        if missing or any(chans[c] != 2 for c in need) or comp != 3:
            bad("%s: channels %s (missing %s), compression %d"
                % (os.path.basename(path), sorted(chans), missing, comp))
            return
        w, h, t = truth(path, m, layer)
        for p in t:
            if p is None or p[0] < 0.999:
                continue
            covered += 1
            worst = max(worst, max(abs(x - y) for x, y in zip(p[1], p[2])))
    ok("%d EXRs with float %s, ZIP" % (len(exrs), ", ".join(need)))
    note("channels of %s: %s" % (os.path.basename(exrs[0]), ", ".join(
        sorted(chans))))
    if covered and worst <= 1e-4:
        ok("R^T n of the world Normal pass with the job's camera matrices = "
           "Blender's Vector Transform World->Camera (z negated): max %.2g "
           "over %d covered pixels of %d frames" % (worst, covered, len(exrs)))
    else:
        bad("R^T n against Blender's camera-space AOV: max %.3g over %d "
            "pixels" % (worst, covered))


def decode_rgba16(path):
    w, h, ch, depth, rows = lbimg.read_png(path)
    if ch != 4 or depth != 16:
        raise ValueError("%s: %d channels, %d bits (want RGBA 16)"
                         % (path, ch, depth))
    flat = [v for row in rows for v in row]
    return w, h, flat


def matcap_basis(w, h, fov, k):
    """litblit's perspective view basis at pixel k (three.js
    MeshMatcapMaterial): v toward the eye through the pixel centre,
    x = normalize(v.z, 0, -v.x), y = v cross x."""
    t = math.tan(math.radians(fov) / 2.0)
    px, py = k % w + 0.5, k // w + 0.5
    v = norm((-(px - w / 2.0) / (w / 2.0) * t, (py - h / 2.0) / (w / 2.0) * t,
              1.0))
    x = norm((v[2], 0.0, -v[0]))
    y = (v[1] * x[2] - v[2] * x[1], v[2] * x[0] - v[0] * x[2],
         v[0] * x[1] - v[1] * x[0])
    return x, y, v


def in_basis(b, n):
    return tuple(sum(a * c for a, c in zip(e, n)) for e in b)


def cmd_guidance(cache, ref, tol):
    """Orthographic: the guidance is the camera-space normal. Perspective:
    the camera-space normal in the per-pixel view basis (matcap_basis)."""
    job, exrs, cams = load_job(cache)
    layer = job["guide"]["layer"][:-len(".Normal")]
    persp = job["guide"].get("projection") == "perspective"
    worst = worst_rtn = 0.0
    covered = 0
    where = None
    for i, (path, m) in enumerate(zip(exrs, cams)):
        g = os.path.join(ref, "guidance_%04d.png" % i)
        if not os.path.isfile(g):
            bad("no %s" % g)
            return
        w, h, t = truth(path, m, layer)
        gw, gh, px = decode_rgba16(g)
        if (gw, gh) != (w, h):
            bad("%s is %dx%d, the EXR %dx%d" % (g, gw, gh, w, h))
            return
        for k, p in enumerate(t):
            ga = px[4 * k + 3] / 65535.0
            if p is None:
                if ga != 0.0:
                    bad("%s: pixel %d covered in the guidance (alpha %.3f), "
                        "not in the EXR" % (g, k, ga))
                    return
                continue
            if p[0] < 0.999:
                continue
            covered += 1
            v = [px[4 * k + c] / 65535.0 * 2.0 - 1.0 for c in range(3)]
            want, rtn = p[1], p[2]
            if persp:
                b = matcap_basis(w, h, job["guide"]["fov"], k)
                want, rtn = in_basis(b, want), in_basis(b, rtn)
            e = max(abs(x - y) for x, y in zip(v, want))
            if e > worst:
                worst, where = e, (i, k % w, k // w, v, want)
            worst_rtn = max(worst_rtn, max(abs(x - y) for x, y in zip(v, rtn)))
    pr = job["guide"]["projection"]
    if covered == 0:
        bad("no fully covered pixel to compare")
    elif worst <= tol:
        ok("%s: litblit's guidance = Blender's camera-space normals%s, "
           "max error %.2g <= %g over %d pixels of %d frames (vs R^T n "
           "here: %.2g)" % (pr, " in the per-pixel view basis" if persp
                            else "", worst, tol, covered, len(exrs),
                            worst_rtn))
    else:
        bad("%s: guidance vs Blender's camera-space normals: max error %.4g "
            "> %g (frame %d pixel %d,%d: litblit %s, Blender %s)"
            % ((pr, worst, tol) + where[:3]
               + (["%.4f" % x for x in where[3]],
                  ["%.4f" % x for x in where[4]])))


def cmd_same(d, layer, tol, minsame):
    files = sorted(f for f in os.listdir(d)
                   if re.fullmatch(re.escape(layer) + r"_\d+\.png", f))
    if len(files) < 2:
        bad("%s: %d %s files, need 2 or more" % (d, len(files), layer))
        return
    imgs = []
    for f in files:
        w, h, ch, depth, rows = lbimg.read_png(os.path.join(d, f))
        imgs.append((f, w, h, ch, depth, [v for r in rows for v in r]))
    f0, w, h, ch, depth, p0 = imgs[0]
    full = (1 << depth) - 1
    worst_all = 0.0
    least = 1.0
    for f, w1, h1, ch1, d1, p in imgs[1:]:
        if (w1, h1, ch1, d1) != (w, h, ch, depth):
            bad("%s and %s differ in size or format" % (f0, f))
            return
        same = diff = 0
        worst = 0.0
        for k in range(w * h):
            a0 = p0[k * ch:(k + 1) * ch]
            a1 = p[k * ch:(k + 1) * ch]
            if a0 == a1:
                same += 1
                continue
            diff += 1
            if ch == 4 and (a0[3] < full or a1[3] < full):
                continue        # a silhouette pixel: coverage may differ
            worst = max(worst, max(abs(x - y) for x, y in zip(a0, a1)) / full)
        frac = same / float(w * h)
        worst_all = max(worst_all, worst)
        least = min(least, frac)
        note("%s vs %s: %d of %d pixels identical, max difference %.4g of "
             "full scale on covered ones" % (f, f0, same, w * h, worst))
    msg = ("%d %s images (%d bit) of %s/: each one's pixels >= %.2f%% "
           "identical to the first's (want >= %.1f%%), covered ones within "
           "%.3g of full scale (want <= %g)"
           % (len(imgs), layer, depth, os.path.basename(d), 100 * least,
              100 * minsame, worst_all, tol))
    if worst_all <= tol and least >= minsame:
        ok(msg)
    else:
        bad(msg)


def cmd_chunk(whole, chunk, what):
    """Every frame file of the folder `chunk` is byte-identical to the file
    of the same name (the same Blender frame) in `whole`; for those that
    are not, the mean |difference| of their samples (0..255 or 0..65535)
    over the pixels either covers."""
    files = sorted(f for f in os.listdir(chunk)
                   if re.fullmatch(r"[a-z]+_\d+\.png", f))
    if not files:
        bad("%s: no frames in %s" % (what, chunk))
        return
    same, diffs = [], []
    for f in files:
        a_path, b_path = os.path.join(whole, f), os.path.join(chunk, f)
        if not os.path.isfile(a_path):
            diffs.append("%s (not in the whole shot)" % f)
            continue
        with open(a_path, "rb") as fa, open(b_path, "rb") as fb:
            if fa.read() == fb.read():
                same.append(f)
                continue
        w, h, ch, _d, ra = lbimg.read_png(a_path)
        w1, h1, ch1, _d1, rb = lbimg.read_png(b_path)
        if (w, h, ch) != (w1, h1, ch1):
            diffs.append("%s (another size or format)" % f)
            continue
        pa = [v for r in ra for v in r]
        pb = [v for r in rb for v in r]
        tot = n = 0
        for k in range(w * h):
            x, y = pa[k * ch:(k + 1) * ch], pb[k * ch:(k + 1) * ch]
            if ch == 4 and x[3] == 0 and y[3] == 0:
                continue
            tot += sum(abs(i - j) for i, j in zip(x, y))
            n += ch
        diffs.append("%s (mean |diff| %.2f)" % (f, tot / max(1, n)))
    msg = ("%s: %d of %d frames byte-identical to the same frames of the "
           "whole shot" % (what, len(same), len(files)))
    if diffs:
        bad(msg + "; differ: " + ", ".join(diffs))
    else:
        ok(msg + " (%s)" % " ".join(files))


def cmd_fov(cache):
    """Perspective jobs: the Position pass, taken to camera space with the
    job's matrix and projected with its horizontal fov (square pixels, the
    principal point at the image centre), lands on the pixel it was
    rendered in (within the pixel filter's reach)."""
    job, exrs, cams = load_job(cache)
    g = job["guide"]
    layer = g["layer"][:-len(".Normal")]
    if g.get("projection") != "perspective":
        bad("job projection %s, not perspective" % g.get("projection"))
        return
    t = math.tan(math.radians(g["fov"]) / 2.0)
    errs = []
    for path, m in zip(exrs, cams):
        w, h, px = lbimg.read_exr(path)
        R = rotation(m)
        a = px[layer + ".Combined.A"]
        P = [px["%s.Position.%s" % (layer, c)] for c in "XYZ"]
        for k in range(w * h):
            if a[k] < 0.999:
                continue
            d = [P[c][k] - m[c][3] for c in range(3)]
            q = [R[0][j] * d[0] + R[1][j] * d[1] + R[2][j] * d[2]
                 for j in range(3)]
            if q[2] >= 0:
                errs.append(1e9)
                continue
            x = w / 2.0 + (q[0] / -q[2]) / t * (w / 2.0)
            y = h / 2.0 - (q[1] / -q[2]) / t * (w / 2.0)
            errs.append(max(abs(x - (k % w + 0.5)), abs(y - (k // w + 0.5))))
    if not errs:
        bad("no covered pixel")
        return
    errs.sort()
    med = errs[len(errs) // 2]
    p95 = errs[int(len(errs) * 0.95)]
    msg = ("fov %.4f deg (%dx%d): covered pixels project back onto "
           "themselves, median %.2f px, 95%% within %.2f px"
           % (g["fov"], w, h, med, p95))
    if med <= 0.05 and p95 <= 0.1:
        ok(msg)
    else:
        bad(msg + " (want <= 0.05 and <= 0.1)")


def main(argv):
    if not argv:
        print(__doc__)
        return 2
    c, a = argv[0], argv[1:]
    try:
        if c == "exr":
            cmd_exr(a[0])
        elif c == "guidance":
            cmd_guidance(a[0], a[1], float(a[2]))
        elif c == "fov":
            cmd_fov(a[0])
        elif c == "chunk":
            cmd_chunk(a[0], a[1], a[2])
        elif c == "same":
            cmd_same(a[0], a[1], float(a[2]), float(a[3]))
        else:
            print("unknown check %s" % c)
            return 2
    except (OSError, ValueError, KeyError) as e:
        bad("%s: %s: %s" % (c, type(e).__name__, e))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
