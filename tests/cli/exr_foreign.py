#!/usr/bin/python3
"""EXR normal maps from writers that are not litblit's, each rendered by
`litblit render` against the 16-bit PNG of the same normals.

    exr_foreign.py oiio WORKDIR      files written by OpenImageIO
    exr_foreign.py blender WORKDIR   files written by Blender (blender -b,
                                     tests/cli/exr_blender_scene.py)

Needs $LITBLIT, Debian's python3 with python3-openimageio and python3-numpy,
and for `blender` the blender command ($BLENDER, default blender).

Each EXR is read back with OpenImageIO (subimage 0, MIP level 0), and its
normals n and alpha written as a 16-bit RGBA PNG, (n + 1) / 2, with alpha
where litblit reads one (a half or float alpha channel; without one, the
pixels where |n| > 0.5, which is how litblit finds the foreground of an EXR
without alpha). The PNG thus holds the same normals the EXR holds, decoded
by another library: lossy codecs (pxr24, b44, b44a, dwaa, dwab) change the
values, and both files carry the same change. For the lossless ones the
read-back is also checked against the normals as written (within half
precision); for the lossy ones the change is printed, not bounded.

Both maps are rendered (2 frames, final and guidance layers) and the EXR's
frames must match the PNG's: mean |diff| <= 1/255 over the RGBA samples of
each frame and of each guidance frame (the decoded normals). Prints TAP,
one line per file with its figures; exits 1 when any file fails.
"""

import os
import subprocess
import sys

import numpy as np
import OpenImageIO as oiio

LITBLIT = os.environ.get("LITBLIT", "litblit")
BOUND = 1.0  # mean |diff| in 1/255
# hang detectors, not speed limits: a render takes ~0.1 s, Blender ~2 s
SLOW = float(os.environ.get("LB_TEST_SLOW", "1") or 1)
RENDER_TIMEOUT = 120 * SLOW
BLENDER_TIMEOUT = 600 * SLOW
W, H = 64, 48

results = []


def say(msg):
    print("# " + msg, flush=True)


# ---- the normals -------------------------------------------------------

def normals():
    """A sphere with ripples and a smaller sphere over it: signed view-space
    normals (h, w, 3) and the coverage (h, w), not square, so that a swap
    of x and y or of channels shows."""
    y, x = np.mgrid[0:H, 0:W].astype(np.float64)
    u = (x + 0.5) / W * 2 - 1
    v = 1 - (y + 0.5) / H * 2
    u = u * W / H
    n = np.zeros((H, W, 3))
    a = np.zeros((H, W))
    for cx, cy, r in ((-0.2, 0.0, 0.95), (0.75, 0.45, 0.4)):
        du, dv = (u - cx) / r, (v - cy) / r
        d = du * du + dv * dv
        inside = d < 1
        nz = np.sqrt(np.clip(1 - d, 0, 1))
        nn = np.stack([du, dv, nz], -1)
        nn[..., 0] += 0.15 * np.sin(9 * u)
        nn[..., 1] += 0.15 * np.cos(7 * v)
        nn /= np.linalg.norm(nn, axis=-1, keepdims=True)
        n[inside] = nn[inside]
        a[inside] = 1
    return n.astype(np.float32), a.astype(np.float32)


# ---- files -------------------------------------------------------------

def write_oiio(path, names, formats, data, compression="zip", tile=None,
               extra=None):
    spec = oiio.ImageSpec(W, H, len(names), formats[0])
    spec.channelnames = tuple(names)
    if len(set(formats)) > 1:
        spec.channelformats = tuple(formats)
    spec.attribute("compression", compression)
    if tile:
        spec.tile_width, spec.tile_height = tile
    for k, val in (extra or {}).items():
        spec.attribute(k, val)
    out = oiio.ImageOutput.create(path)
    if out is None or not out.open(path, spec):
        raise RuntimeError("OpenImageIO cannot write %s: %s" % (path, oiio.geterror()))
    if not out.write_image(np.ascontiguousarray(data, dtype=np.float32)):
        raise RuntimeError("OpenImageIO: %s: %s" % (path, out.geterror()))
    out.close()


def write_window(path, data, fmt, x0, y0, w, h):
    """Only the pixels [x0, x0 + w) x [y0, y0 + h) as the data window of a
    W x H display window."""
    spec = oiio.ImageSpec(w, h, 4, fmt)
    spec.x, spec.y = x0, y0
    spec.full_x, spec.full_y, spec.full_width, spec.full_height = 0, 0, W, H
    spec.attribute("compression", "zip")
    out = oiio.ImageOutput.create(path)
    if out is None or not out.open(path, spec) or \
            not out.write_image(np.ascontiguousarray(data[y0:y0 + h, x0:x0 + w])):
        raise RuntimeError("OpenImageIO cannot write %s: %s" % (path, oiio.geterror()))
    out.close()


def write_two_parts(path, beauty, normals):
    """Part 0 "beauty" (R, G, B, A half), part 1 "normals" (N.X, N.Y, N.Z,
    N.A float); scanline both (OpenImageIO 2.4 appends no tiled part after
    a scanline one)."""
    s0 = oiio.ImageSpec(W, H, 4, oiio.HALF)
    s0.attribute("name", "beauty")
    s0.attribute("compression", "piz")
    s1 = oiio.ImageSpec(W, H, 4, oiio.FLOAT)
    s1.channelnames = ("N.X", "N.Y", "N.Z", "N.A")
    s1.attribute("name", "normals")
    s1.attribute("compression", "zip")
    out = oiio.ImageOutput.create(path)
    if out is None or not out.open(path, (s0, s1)) or \
            not out.write_image(np.ascontiguousarray(beauty)) or \
            not out.open(path, s1, "AppendSubimage") or \
            not out.write_image(np.ascontiguousarray(normals)):
        raise RuntimeError("OpenImageIO cannot write %s: %s" % (path, oiio.geterror()))
    out.close()


def write_mipmap(path, data, fmt):
    src = oiio.ImageBuf(oiio.ImageSpec(W, H, 4, fmt))
    src.set_pixels(oiio.ROI(), np.ascontiguousarray(data, dtype=np.float32))
    cfg = oiio.ImageSpec()
    cfg.tile_width = cfg.tile_height = 16
    cfg.format = fmt
    cfg.attribute("compression", "zip")
    cfg.attribute("maketx:fileformatname", "openexr")
    if not oiio.ImageBufAlgo.make_texture(oiio.MakeTxTexture, src, path, cfg):
        raise RuntimeError("make_texture %s: %s" % (path, oiio.geterror()))


def read_back(path, xyz, alpha, subimage=0):
    """The normals and alpha (or None) of a subimage (part), MIP level 0 of
    path, as OpenImageIO reads them, on the display window."""
    inp = oiio.ImageInput.open(path)
    if inp is None:
        raise RuntimeError("OpenImageIO cannot read %s: %s" % (path, oiio.geterror()))
    if not inp.seek_subimage(subimage, 0):
        raise RuntimeError("%s has no part %d" % (path, subimage))
    spec = inp.spec()
    px = inp.read_image(subimage, 0, 0, spec.nchannels, oiio.FLOAT)
    inp.close()
    names = list(spec.channelnames)
    full = np.zeros((spec.full_height, spec.full_width, spec.nchannels), np.float32)
    x0, y0 = spec.x - spec.full_x, spec.y - spec.full_y
    full[y0:y0 + spec.height, x0:x0 + spec.width] = px
    n = full[..., [names.index(c) for c in xyz]]
    a = full[..., names.index(alpha)] if alpha else None
    return n, a


def write_ref_png(path, n, a):
    if a is None:
        a = (np.linalg.norm(n, axis=-1) > 0.5).astype(np.float32)
    a = np.clip(a, 0, 1)
    rgb = np.clip((n + 1) / 2, 0, 1)
    px = np.concatenate([rgb, a[..., None]], -1)
    px = np.ascontiguousarray(np.round(px * 65535).astype(np.uint16))
    spec = oiio.ImageSpec(n.shape[1], n.shape[0], 4, oiio.UINT16)
    out = oiio.ImageOutput.create(path)
    if out is None or not out.open(path, spec) or not out.write_image(px):
        raise RuntimeError("cannot write %s: %s" % (path, oiio.geterror()))
    out.close()


# ---- rendering and comparing ------------------------------------------

def render(exemplar, nmap, outdir, extra):
    cmd = [LITBLIT, "render", "-e", exemplar, "-n", nmap, "-o", outdir,
           "--frames", "2", "--layers", "final,guidance", "--progress", "none"]
    cmd += extra
    try:
        p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                           universal_newlines=True, timeout=RENDER_TIMEOUT)
    except subprocess.TimeoutExpired:
        raise RuntimeError("litblit render %s: no end after %d s" %
                           (os.path.basename(nmap), RENDER_TIMEOUT))
    if p.returncode != 0:
        raise RuntimeError("litblit render %s: exit %d: %s" %
                           (os.path.basename(nmap), p.returncode, p.stderr.strip()))


def load_png(path):
    inp = oiio.ImageInput.open(path)
    if inp is None:
        raise RuntimeError("cannot read %s: %s" % (path, oiio.geterror()))
    px = inp.read_image(oiio.UINT8).astype(np.float64)
    inp.close()
    return px


def frame_diffs(dir_a, dir_b):
    """The worst mean |diff| (in 1/255) of the final frames and of the
    guidance frames, and the largest single difference."""
    worst = {"frame": 0.0, "guidance": 0.0}
    peak = 0
    for layer in worst:
        for k in range(2):
            name = "%s_%04d.png" % (layer, k)
            a = load_png(os.path.join(dir_a, name))
            b = load_png(os.path.join(dir_b, name))
            if a.shape != b.shape:
                raise RuntimeError("%s: %s against %s" % (name, a.shape, b.shape))
            d = np.abs(a - b)
            worst[layer] = max(worst[layer], d.mean())
            peak = max(peak, int(d.max()))
    return worst["frame"], worst["guidance"], peak


class Refused(RuntimeError):
    pass


def check(work, label, exr, xyz, alpha, exemplar, args=(), truth=None, lossy=False,
          codec=None, subimage=0):
    """Render exr and the PNG of its read-back; record pass/fail. A DWA
    file (codec "DWAA"/"DWAB") may instead be refused, by a message that
    names its compression: OpenEXRCore decodes DWA from 3.1.10 on only."""
    base = os.path.join(work, label)
    try:
        n, a = read_back(exr, xyz, alpha, subimage)
        note = ""
        if truth is not None:
            tn, ta = truth
            m = (ta if a is None else a) > 0
            err = float(np.abs(n[m] - tn[m]).max()) if m.any() else 0.0
            note = ", read back %s %.2g from the normals written" % (
                "differs by up to" if lossy else "within", err)
            if not lossy and err > 2e-3:
                raise RuntimeError("OpenImageIO reads back normals %.3g away from those written" % err)
        png = base + ".png"
        write_ref_png(png, n, a)
        render(exemplar, png, base + ".png.out", list(args))
        try:
            render(exemplar, exr, base + ".exr.out", list(args))
        except RuntimeError as e:
            if codec and "exit 2:" in str(e) and \
                    ("is compressed with %s, which this OpenEXR library" % codec) in str(e):
                raise Refused(str(e))
            raise
        fm, gm, peak = frame_diffs(base + ".png.out", base + ".exr.out")
        ok = fm <= BOUND and gm <= BOUND
        results.append((label, ok))
        print("%s %d - %s: mean |diff| frames %.3f/255, guidance %.3f/255 (max %d)%s" %
              ("ok" if ok else "not ok", len(results), label, fm, gm, peak, note),
              flush=True)
    except Refused as e:
        results.append((label, True))
        print("ok %d - %s: refused, as it should be by this OpenEXR: %s" %
              (len(results), label, str(e).split(": ", 1)[-1]), flush=True)
    except (RuntimeError, ValueError, OSError) as e:
        results.append((label, False))
        print("not ok %d - %s: %s" % (len(results), label, e), flush=True)


# ---- the writers -------------------------------------------------------

HALF, FLOAT, UINT = oiio.HALF, oiio.FLOAT, oiio.UINT32
LOSSY = ("pxr24", "b44", "b44a", "dwaa", "dwab")


def run_oiio(work, exemplar):
    n, a = normals()
    truth = (n, a)
    idx = (np.arange(W * H).reshape(H, W) % 7).astype(np.float32)
    rgba = np.concatenate([n, a[..., None]], -1)
    rgb_names, rgba_names = ["R", "G", "B"], ["R", "G", "B", "A"]
    named = ["N.X", "N.Y", "N.Z"]

    def case(label, names, formats, data, xyz, alpha, **kw):
        path = os.path.join(work, label + ".exr")
        args = kw.pop("args", ())
        lossy = kw.get("compression", "zip") in LOSSY
        try:
            write_oiio(path, names, formats, data, **kw)
        except RuntimeError as e:
            results.append((label, False))
            print("not ok %d - %s: %s" % (len(results), label, e), flush=True)
            return
        comp = kw.get("compression", "zip")
        check(work, label, path, xyz, alpha, exemplar, args, truth, lossy,
              comp.upper() if comp.startswith("dwa") else None)

    # the file of the report, in every compression, half and float,
    # scanline and tiled
    for comp in ("none", "rle", "zip", "zips", "piz", "pxr24", "b44", "b44a",
                 "dwaa", "dwab"):
        case("rgba-half-%s" % comp, rgba_names, [HALF] * 4, rgba, rgb_names, "A",
             compression=comp)
        case("rgba-float-%s" % comp, rgba_names, [FLOAT] * 4, rgba, rgb_names, "A",
             compression=comp)
        case("rgba-half-tiled-%s" % comp, rgba_names, [HALF] * 4, rgba, rgb_names,
             "A", compression=comp, tile=(16, 16))
    # the other layouts, half and float, scanline and tiled
    for fmt, fname in ((HALF, "half"), (FLOAT, "float")):
        for tile, tname in ((None, ""), ((16, 16), "-tiled")):
            sfx = "%s%s" % (fname, tname)
            case("rgb-" + sfx, rgb_names, [fmt] * 3, n, rgb_names, None, tile=tile)
            case("rgba-" + sfx, rgba_names, [fmt] * 4, rgba, rgb_names, "A", tile=tile)
            case("named-" + sfx, named + ["A"], [fmt] * 4, rgba, named, "A", tile=tile)
            case("named-noalpha-" + sfx, named, [fmt] * 3, n, named, None, tile=tile)
            case("rgba-uint-id-" + sfx, rgba_names + ["id"], [fmt] * 4 + [UINT],
                 np.concatenate([rgba, idx[..., None]], -1), rgb_names, "A",
                 tile=tile)
    # mixed types; an integer alpha (not read: the normals alone)
    case("rgb-half-a-float", rgba_names, [HALF, HALF, HALF, FLOAT], rgba,
         rgb_names, "A")
    case("rgb-float-a-half", rgba_names, [FLOAT, FLOAT, FLOAT, HALF], rgba,
         rgb_names, "A")
    case("rgb-half-a-uint", rgba_names, [HALF, HALF, HALF, UINT], rgba,
         rgb_names, None)
    # a named layer chosen by --exr-layer, beside an RGBA beauty
    case("beauty-and-normals", ["R", "G", "B", "A", "nrm.x", "nrm.y", "nrm.z"],
         [HALF] * 7, np.concatenate([np.zeros_like(n), a[..., None], n], -1),
         ["nrm.x", "nrm.y", "nrm.z"], "A", args=("--exr-layer", "nrm"))
    # line orders, a tiled MIP map (level 0 is read), a tile wider than the
    # image
    case("rgba-half-decreasing-y", rgba_names, [HALF] * 4, rgba, rgb_names, "A",
         extra={"openexr:lineOrder": "decreasingY"})
    case("rgba-half-tiled-random-y", rgba_names, [HALF] * 4, rgba, rgb_names, "A",
         tile=(16, 16), extra={"openexr:lineOrder": "randomY"})
    case("rgba-half-tile-128", rgba_names, [HALF] * 4, rgba, rgb_names, "A",
         tile=(128, 128))
    # a data window inside the display window, offset; two parts
    for label, write, sub, xyz, alpha in (
            ("rgba-half-data-window",
             lambda p: write_window(p, rgba, HALF, 9, 5, 40, 37), 0, rgb_names, "A"),
            ("two-parts-normals-second",
             lambda p: write_two_parts(p, np.concatenate([np.zeros_like(n), a[..., None]], -1),
                                       rgba), 1, named, "N.A")):
        path = os.path.join(work, label + ".exr")
        try:
            write(path)
        except RuntimeError as e:
            results.append((label, False))
            print("not ok %d - %s: %s" % (len(results), label, e), flush=True)
            continue
        check(work, label, path, xyz, alpha, exemplar, (), None, subimage=sub)
    for fmt, fname in ((HALF, "half"), (FLOAT, "float")):
        label = "rgba-%s-mipmap" % fname
        path = os.path.join(work, label + ".exr")
        try:
            write_mipmap(path, rgba, fmt)
        except RuntimeError as e:
            results.append((label, False))
            print("not ok %d - %s: %s" % (len(results), label, e), flush=True)
            continue
        check(work, label, path, rgb_names, "A", exemplar, (), truth)


def run_blender(work, exemplar):
    blender = os.environ.get("BLENDER", "blender")
    here = os.path.dirname(os.path.abspath(__file__))
    out = os.path.join(work, "blender")
    try:
        p = subprocess.run([blender, "-b", "--factory-startup", "--python",
                            os.path.join(here, "exr_blender_scene.py"), "--", out],
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                           universal_newlines=True, timeout=BLENDER_TIMEOUT)
    except subprocess.TimeoutExpired:
        print("not ok 1 - blender -b exr_blender_scene.py: no end after %d s" %
              BLENDER_TIMEOUT)
        sys.exit(1)
    if p.returncode != 0 or not os.path.isdir(out):
        print("not ok 1 - blender -b exr_blender_scene.py: exit %d" % p.returncode)
        for line in p.stdout.splitlines()[-15:]:
            say(line)
        sys.exit(1)
    files = sorted(os.listdir(out))
    say("Blender wrote " + ", ".join(files))
    ml = ["ViewLayer.Normal.X", "ViewLayer.Normal.Y", "ViewLayer.Normal.Z"]
    for f in files:
        path = os.path.join(out, f)
        codec = f[:-4].split("_")[-1]
        codec = codec if codec.startswith("DWA") else None
        if f.startswith("sl_"):
            check(work, "blender-" + f[:-4], path, ["R", "G", "B"], "A", exemplar,
                  codec=codec)
        elif f.startswith("ml_"):
            check(work, "blender-" + f[:-4], path, ml, "ViewLayer.Combined.A",
                  exemplar, codec=codec)
        elif f.startswith("fo_ml"):
            check(work, "blender-file-output-multilayer", path,
                  ["Normal.X", "Normal.Y", "Normal.Z"], None, exemplar)
        elif f == "fo_rgb":
            check(work, "blender-file-output-rgb", os.path.join(path, "Normal0001.exr"),
                  ["R", "G", "B"], None, exemplar)
    if len(results) < 15:
        print("not ok %d - Blender wrote %d files, not 15" % (len(results) + 1, len(results)))
        results.append(("count", False))


def main():
    if len(sys.argv) != 3 or sys.argv[1] not in ("oiio", "blender"):
        sys.stderr.write(__doc__)
        return 2
    work = sys.argv[2]
    os.makedirs(work, exist_ok=True)
    sample = os.path.join(work, "sample")
    p = subprocess.run([LITBLIT, "sample", "-o", sample], stdout=subprocess.DEVNULL,
                       timeout=RENDER_TIMEOUT)
    if p.returncode != 0:
        print("Bail out! litblit sample failed")
        return 1
    exemplar = os.path.join(sample, "exemplar.png")
    if sys.argv[1] == "oiio":
        run_oiio(work, exemplar)
    else:
        run_blender(work, exemplar)
    print("1..%d" % len(results))
    bad = [label for label, ok in results if not ok]
    if bad:
        say("%d of %d failed: %s" % (len(bad), len(results), ", ".join(bad)))
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
