#!/usr/bin/env python3
"""Write the seed inputs of the fuzz targets (Python stdlib only).

    python3 tests/fuzz/seed.py [OUTDIR]

writes OUTDIR/<target>/seed-*.{png,json,txt,http} for the targets png, job,
multipart and http (OUTDIR defaults to tests/fuzz/corpus beside this
script). Everything is deterministic: the same files on every run. The
committed corpus holds these seeds plus what libFuzzer added (-merge=1) and
every crash or timeout it found; see tests/fuzz/README.md.

  png        PNGs of every colour type and depth (palette, gray 1..16,
             16-bit, tRNS, Adam7 interlace, every filter, ancillary chunks,
             split IDATs), normal maps, and near-valid ones (bad CRCs,
             truncation, bad headers, zlib errors, odd chunk orders).
  job        job documents: every field of the job format (doc/api.md,
             src/core/spec.c's table) for the CLI (paths) and the daemon
             (the asset ids fuzz_job's store holds), and broken ones.
  multipart  bodies of POST /api/v1/jobs (boundary "lbfuzz", or the
             "boundary=..." first line fuzz_multipart reads).
  http       whole requests for every route of src/server/routes.c, with
             and without the token, conditional, chunked, pipelined and
             malformed ones.
"""

import hashlib
import json
import math
import os
import re
import struct
import sys
import zlib

HERE = os.path.dirname(os.path.abspath(__file__))
TOKEN = "fuzz-token-6d3c0a1e"          # tests/fuzz/fuzz_daemon.h FZ_TOKEN
JOB, EX, NM = "@JOB@", "@EXEMPLAR@", "@NORMAL@"   # its marks
# fuzz_job's store: sha256 of these bytes (tests/fuzz/fuzz_job.c)
JOB_EX = "sha256:" + hashlib.sha256(b"fuzz_job exemplar\n").hexdigest()
JOB_NM = "sha256:" + hashlib.sha256(b"fuzz_job normal map\n").hexdigest()


# ---- PNG writing -----------------------------------------------------------

SIG = b"\x89PNG\r\n\x1a\n"
CHANNELS = {0: 1, 2: 3, 3: 1, 4: 2, 6: 4}
ADAM7 = [(0, 0, 8, 8), (4, 0, 8, 8), (0, 4, 4, 8), (2, 0, 4, 4),
         (0, 2, 2, 4), (1, 0, 2, 2), (0, 1, 1, 2)]


def chunk(kind, data, crc=None):
    if crc is None:
        crc = zlib.crc32(kind + data) & 0xffffffff
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", crc)


def ihdr(w, h, depth, ct, interlace=0, comp=0, filt=0):
    return chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, depth, ct, comp,
                                      filt, interlace))


def pack_row(samples, depth):
    """One row of samples (ints) at `depth` bits, MSB first, padded."""
    if depth == 16:
        return b"".join(struct.pack(">H", s) for s in samples)
    if depth == 8:
        return bytes(samples)
    out, acc, nbits = bytearray(), 0, 0
    for s in samples:
        acc = (acc << depth) | s
        nbits += depth
        if nbits == 8:
            out.append(acc)
            acc, nbits = 0, 0
    if nbits:
        out.append(acc << (8 - nbits))
    return bytes(out)


def paeth(a, b, c):
    p = a + b - c
    pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
    if pa <= pb and pa <= pc:
        return a
    return b if pb <= pc else c


def filter_rows(rows, bpp, filters):
    """Filter packed rows; filters[i % len] is the type of row i."""
    out, prev = bytearray(), None
    for i, row in enumerate(rows):
        ft = filters[i % len(filters)]
        up = prev if prev is not None else bytes(len(row))
        f = bytearray()
        for x, v in enumerate(row):
            a = row[x - bpp] if x >= bpp else 0
            b = up[x]
            c = up[x - bpp] if x >= bpp else 0
            pred = (0, a, b, (a + b) // 2, paeth(a, b, c))[ft]
            f.append((v - pred) & 0xff)
        out.append(ft)
        out += f
        prev = row
    return bytes(out)


def image_data(pixels, w, h, depth, ct, interlace, filters):
    """Raw (uncompressed) IDAT data of pixels[y][x] = tuple of samples."""
    nch = CHANNELS[ct]
    bpp = max(1, nch * depth // 8)

    def rows_of(xs, ys):
        return [pack_row([s for x in xs for s in pixels[y][x]], depth)
                for y in ys]

    if not interlace:
        return filter_rows(rows_of(range(w), range(h)), bpp, filters)
    out = b""
    for x0, y0, dx, dy in ADAM7:
        xs, ys = range(x0, w, dx), range(y0, h, dy)
        if len(xs) and len(ys):
            out += filter_rows(rows_of(xs, ys), bpp, filters)
    return out


def png(pixels, w, h, depth, ct, interlace=0, filters=(0,), pre=(), post=(),
        idat_split=0, level=9, plte=None):
    raw = image_data(pixels, w, h, depth, ct, interlace, filters)
    z = zlib.compress(raw, level)
    body = ihdr(w, h, depth, ct, interlace)
    if plte is not None:
        body += chunk(b"PLTE", plte)
    for c in pre:
        body += c
    if idat_split:
        for i in range(0, len(z), idat_split):
            body += chunk(b"IDAT", z[i:i + idat_split])
    else:
        body += chunk(b"IDAT", z)
    for c in post:
        body += c
    return SIG + body + chunk(b"IEND", b"")


def gradient(w, h, ct, depth, seed=0):
    """A deterministic picture with every sample value range used."""
    nch = CHANNELS[ct]
    top = (1 << depth) - 1
    px = []
    for y in range(h):
        row = []
        for x in range(w):
            s = []
            for c in range(nch):
                v = (x * 37 + y * 71 + c * 113 + seed * 13) % (top + 1)
                if ct == 3:
                    v = (x + y * w + seed) % (1 << depth)
                s.append(v)
            row.append(tuple(s))
        px.append(row)
    return px


def palette(n):
    return bytes(((i * 53) % 256, (i * 101) % 256, (i * 197) % 256)[k]
                 for i in range(n) for k in range(3))


def normal_pixels(n, depth, alpha, flat=False):
    """An n x n view-space normal map of a sphere (x right, y up)."""
    top = (1 << depth) - 1
    px = []
    for y in range(n):
        row = []
        for x in range(n):
            nx = (x + .5) / n * 2 - 1
            ny = 1 - (y + .5) / n * 2
            d2 = nx * nx + ny * ny
            if flat:
                nx, ny, d2 = 0.0, 0.0, 0.0
            if d2 < 1:
                nz = math.sqrt(1 - d2)
                s = [round((v * .5 + .5) * top) for v in (nx, ny, nz)]
                s += [top] if alpha else []
            else:
                s = [0, 0, 0] + ([0] if alpha else [])
            row.append(tuple(s))
        px.append(row)
    return px


def text_chunks():
    return [
        chunk(b"gAMA", struct.pack(">I", 45455)),
        chunk(b"cHRM", struct.pack(">8I", 31270, 32900, 64000, 33000,
                                   30000, 60000, 15000, 6000)),
        chunk(b"sRGB", b"\x00"),
        chunk(b"iCCP", b"fuzz profile\x00\x00" + zlib.compress(b"\x00" * 128)),
        chunk(b"sBIT", b"\x08\x08\x08"),
        chunk(b"pHYs", struct.pack(">IIB", 2835, 2835, 1)),
        chunk(b"tIME", struct.pack(">HBBBBB", 2026, 12, 13, 14, 5, 9)),
        chunk(b"tEXt", b"Comment\x00painted lit sphere"),
        chunk(b"zTXt", b"Author\x00\x00" + zlib.compress(b"litblit fuzz")),
        chunk(b"iTXt", b"Title\x00\x00\x00en\x00Titel\x00lit sphere"),
        chunk(b"eXIf", b"MM\x00\x2a\x00\x00\x00\x08\x00\x00"),
        chunk(b"prVt", b"a private ancillary chunk"),
        chunk(b"sPLT", b"six\x00\x08" + b"\x10\x20\x30\xff\x00\x01" * 2),
    ]


def png_seeds():
    s = {}
    w, h = 9, 7
    for ct, depths in ((0, (1, 2, 4, 8, 16)), (2, (8, 16)), (3, (1, 2, 4, 8)),
                       (4, (8, 16)), (6, (8, 16))):
        name = {0: "gray", 2: "rgb", 3: "pal", 4: "graya", 6: "rgba"}[ct]
        for depth in depths:
            plte = palette(1 << depth) if ct == 3 else None
            px = gradient(w, h, ct, depth)
            for il in (0, 1):
                tag = "%s%d%s" % (name, depth, "-adam7" if il else "")
                s[tag + ".png"] = png(px, w, h, depth, ct, il, plte=plte)
    # tRNS: palette alpha, gray and RGB colour keys
    px = gradient(w, h, 3, 8)
    s["pal8-trns.png"] = png(px, w, h, 8, 3, plte=palette(256),
                             pre=[chunk(b"tRNS", bytes(range(0, 256, 3)))])
    px = gradient(w, h, 3, 4)
    body = png(px, w, h, 4, 3, 1, plte=palette(16))
    idat = body.index(b"IDAT") - 4
    s["pal4-trns-adam7.png"] = body[:idat] + chunk(b"tRNS", b"\x00\x80\xff") \
        + body[idat:]
    s["gray8-trns.png"] = png(gradient(w, h, 0, 8), w, h, 8, 0,
                              pre=[chunk(b"tRNS", b"\x00\x25")])
    s["gray16-trns.png"] = png(gradient(w, h, 0, 16), w, h, 16, 0,
                               pre=[chunk(b"tRNS", b"\x00\x25")])
    s["gray2-trns.png"] = png(gradient(w, h, 0, 2), w, h, 2, 0,
                              pre=[chunk(b"tRNS", b"\x00\x01")])
    s["rgb8-trns.png"] = png(gradient(w, h, 2, 8), w, h, 8, 2,
                             pre=[chunk(b"tRNS", b"\x00\x25\x00\x4a\x00\x6f")])
    s["rgb16-trns-adam7.png"] = png(gradient(w, h, 2, 16), w, h, 16, 2, 1,
                                    pre=[chunk(b"tRNS", b"\x00\x25\x00\x4a\x00\x6f")])
    # every filter type, rows cycling through them
    for ct, depth, name in ((2, 8, "rgb8"), (0, 2, "gray2"), (6, 16, "rgba16"),
                            (4, 8, "graya8")):
        px = gradient(17, 11, ct, depth, seed=3)
        s["filters-%s.png" % name] = png(px, 17, 11, depth, ct,
                                         filters=(0, 1, 2, 3, 4))
        s["filters-%s-adam7.png" % name] = png(px, 17, 11, depth, ct, 1,
                                               filters=(4, 3, 2, 1, 0))
    # ancillary chunks before and after the data, split and empty IDATs
    px = gradient(w, h, 2, 8)
    s["ancillary.png"] = png(px, w, h, 8, 2, pre=text_chunks(),
                             post=[chunk(b"tEXt", b"After\x00the data")])
    px = gradient(w, h, 3, 8)
    b = png(px, w, h, 8, 3, plte=palette(64))
    i = b.index(b"IDAT") - 4
    s["pal8-bkgd-hist.png"] = b[:i] + chunk(b"bKGD", b"\x03") + \
        chunk(b"hIST", b"\x00\x01" * 64) + b[i:]
    px_rgb = gradient(w, h, 2, 8)
    s["rgb8-split-idat.png"] = png(px_rgb, w, h, 8, 2, idat_split=7)
    s["rgb8-1byte-idat.png"] = png(px_rgb, w, h, 8, 2, idat_split=1)
    b = png(px_rgb, w, h, 8, 2)
    i = b.index(b"IDAT") - 4
    s["rgb8-empty-idat.png"] = b[:i] + chunk(b"IDAT", b"") + b[i:]
    s["rgb8-stored.png"] = png(px_rgb, w, h, 8, 2, level=0)
    # sizes: 1x1 of each type, a long row, a tall column
    for ct, depth in ((0, 1), (0, 16), (2, 8), (3, 1), (4, 16), (6, 8)):
        plte = palette(2) if ct == 3 else None
        s["1x1-ct%d-d%d.png" % (ct, depth)] = png(
            gradient(1, 1, ct, depth), 1, 1, depth, ct, plte=plte)
    s["wide-300x1.png"] = png(gradient(300, 1, 0, 8), 300, 1, 8, 0)
    s["tall-1x300-adam7.png"] = png(gradient(1, 300, 0, 4), 1, 300, 4, 0, 1)
    # the pixel limit of fuzz_png (1 << 20): at it and one row over
    zero1 = b"".join(b"\x00" + bytes(128) for _ in range(1024))
    s["limit-1024x1024-gray1.png"] = SIG + ihdr(1024, 1024, 1, 0) + \
        chunk(b"IDAT", zlib.compress(zero1, 9)) + chunk(b"IEND", b"")
    s["over-limit-1024x1025.png"] = SIG + ihdr(1024, 1025, 1, 0) + \
        chunk(b"IDAT", zlib.compress(zero1 + b"\x00" + bytes(128), 9)) + \
        chunk(b"IEND", b"")
    # normal maps
    for depth in (8, 16):
        for alpha in (0, 1):
            for il in (0, 1):
                ct = 6 if alpha else 2
                tag = "normal-%s%d%s.png" % ("rgba" if alpha else "rgb", depth,
                                             "-adam7" if il else "")
                s[tag] = png(normal_pixels(24, depth, alpha), 24, 24, depth,
                             ct, il, filters=(4,))
    s["normal-flat-rgb8.png"] = png(normal_pixels(8, 8, 0, flat=True), 8, 8,
                                    8, 2)
    s["normal-black-rgb8.png"] = png([[(0, 0, 0)] * 8] * 8, 8, 8, 8, 2)
    s["normal-clear-rgba8.png"] = png([[(128, 128, 255, 0)] * 8] * 8, 8, 8,
                                      8, 6)
    s["normal-half-alpha-rgba16.png"] = png(
        [[(32768, 32768, 65535, 32768)] * 6] * 6, 6, 6, 16, 6)

    # ---- near-valid ----
    good = s["rgb8.png"]
    idat = good.index(b"IDAT") - 4
    iend = good.index(b"IEND") - 4
    s["bad-signature.png"] = b"\x89PNG\r\n\x1a\x0b" + good[8:]
    s["bad-empty.png"] = b""
    s["bad-sig-only.png"] = SIG
    s["bad-trunc-header.png"] = good[:20]
    s["bad-trunc-32.png"] = good[:32]
    s["bad-trunc-idat.png"] = good[:idat + 20]
    s["bad-no-iend.png"] = good[:iend]
    s["bad-trailing-garbage.png"] = good + b"garbage after IEND"
    s["bad-ihdr-crc.png"] = good[:29] + b"\x00\x00\x00\x00" + good[33:]
    b = bytearray(good)
    b[iend - 1] ^= 0xff
    s["bad-idat-crc.png"] = bytes(b)
    s["bad-ihdr-len12.png"] = SIG + chunk(b"IHDR", struct.pack(
        ">IIBBBB", w, h, 8, 2, 0, 0)) + good[33:]
    for tag, args in (("zero-width", (0, h, 8, 2)), ("zero-height", (w, 0, 8, 2)),
                      ("width-2e31", (1 << 31, 1, 8, 2)),
                      ("huge", (70000, 70000, 8, 2)),
                      ("side-65536", (65536, 1, 8, 0)),
                      ("depth3", (w, h, 3, 0)), ("rgb-depth4", (w, h, 4, 2)),
                      ("ct1", (w, h, 8, 1)), ("ct7", (w, h, 8, 7)),
                      ("pal16", (w, h, 16, 3))):
        s["bad-%s.png" % tag] = SIG + ihdr(*args) + good[idat:]
    s["bad-interlace2.png"] = SIG + ihdr(w, h, 8, 2, 2) + good[idat:]
    s["bad-compression1.png"] = SIG + ihdr(w, h, 8, 2, 0, 1) + good[idat:]
    s["bad-filter-method1.png"] = SIG + ihdr(w, h, 8, 2, 0, 0, 1) + good[idat:]
    raw = image_data(gradient(w, h, 2, 8), w, h, 8, 2, 0, (0,))
    raw5 = bytes([5]) + raw[1:]
    s["bad-filter-type5.png"] = SIG + ihdr(w, h, 8, 2) + chunk(
        b"IDAT", zlib.compress(raw5)) + chunk(b"IEND", b"")
    z = zlib.compress(raw)
    s["bad-zlib-truncated.png"] = SIG + ihdr(w, h, 8, 2) + chunk(
        b"IDAT", z[:len(z) // 2]) + chunk(b"IEND", b"")
    s["bad-zlib-adler.png"] = SIG + ihdr(w, h, 8, 2) + chunk(
        b"IDAT", z[:-4] + b"\x00\x00\x00\x00") + chunk(b"IEND", b"")
    s["bad-zlib-header.png"] = SIG + ihdr(w, h, 8, 2) + chunk(
        b"IDAT", b"\x78\x00" + z[2:]) + chunk(b"IEND", b"")
    s["bad-too-little-data.png"] = SIG + ihdr(w, h, 8, 2) + chunk(
        b"IDAT", zlib.compress(raw[:len(raw) // 2])) + chunk(b"IEND", b"")
    s["bad-too-much-data.png"] = SIG + ihdr(w, h, 8, 2) + chunk(
        b"IDAT", zlib.compress(raw + raw)) + chunk(b"IEND", b"")
    s["bad-chunk-len-huge.png"] = good[:idat] + b"\x7f\xff\xff\xff" + \
        good[idat + 4:]
    s["bad-chunk-len-over-file.png"] = good[:idat] + \
        struct.pack(">I", len(good)) + good[idat + 4:]
    s["bad-pal-no-plte.png"] = SIG + ihdr(w, h, 8, 3) + \
        s["pal8.png"][s["pal8.png"].index(b"IDAT") - 4:]
    s["bad-plte-too-big.png"] = png(gradient(w, h, 3, 4), w, h, 4, 3,
                                    plte=palette(20))
    s["bad-plte-not-x3.png"] = png(gradient(w, h, 3, 8), w, h, 8, 3,
                                   plte=palette(256)[:-1])
    s["bad-trns-too-long.png"] = png(gradient(w, h, 3, 2), w, h, 2, 3,
                                     plte=palette(4))
    b = s["bad-trns-too-long.png"]
    i = b.index(b"IDAT") - 4
    s["bad-trns-too-long.png"] = b[:i] + chunk(b"tRNS", bytes(40)) + b[i:]
    s["bad-trns-rgba.png"] = png(gradient(w, h, 6, 8), w, h, 8, 6,
                                 pre=[chunk(b"tRNS", b"\x00" * 6)])
    s["bad-idat-before-ihdr.png"] = SIG + good[idat:iend] + good[8:idat] + \
        good[iend:]
    s["bad-two-ihdr.png"] = good[:idat] + good[8:33] + good[idat:]
    s["bad-ancillary-crc.png"] = good[:idat] + chunk(
        b"tEXt", b"Bad\x00crc", crc=1) + good[idat:]
    s["bad-critical-unknown.png"] = good[:idat] + chunk(b"CRIT", b"x") + \
        good[idat:]
    s["bad-plte-after-idat.png"] = good[:iend] + chunk(b"PLTE", palette(4)) + \
        good[iend:]
    s["bad-iccp-bomb.png"] = good[:idat] + chunk(
        b"iCCP", b"big\x00\x00" + zlib.compress(bytes(4 << 20), 9)) + \
        good[idat:]
    s["apng.png"] = good[:idat] + chunk(b"acTL", struct.pack(">II", 2, 0)) + \
        chunk(b"fcTL", struct.pack(">IIIIIHHBB", 0, w, h, 0, 0, 1, 10, 0, 0)) + \
        good[idat:iend] + chunk(b"fcTL", struct.pack(
            ">IIIIIHHBB", 1, w, h, 0, 0, 1, 10, 0, 0)) + \
        chunk(b"fdAT", struct.pack(">I", 2) + z) + good[iend:]
    return s


# ---- job documents ---------------------------------------------------------

def full_doc(ex, nm):
    return {
        "name": "golem turn",
        "exemplar": ex,
        "normals": nm,
        "flip_y": True,
        "mode": "multilayer",
        "frames": 48,
        "fps": 23.976,
        "lighting": {"theta": [-10, 10], "phi": [0, 360],
                     "interpolation": "linear"},
        "params": {"sigma": 0.05, "k": 12, "wp": 2.5, "alpha": 1.25,
                   "seed": 4242, "sampling": "bilinear", "threshold": 30.5,
                   "blend_radius": 2},
        "edits": {"local": [{"x": 0.25, "y": 0.75, "radius": 0.2,
                             "strength": -1.5, "dir": [0, 1, 0.5]},
                            {"x": -1, "y": 2, "radius": 4, "strength": 16}],
                  "posterize": 8, "smooth": 0.01},
        "layers": ["final", "base", "detail", "clusters", "labels",
                   "guidance"],
        "output": {"bit_depth": 16, "compression": 9},
    }


def job_seeds():
    s = {}

    def put(name, doc):
        s[name + ".json"] = (json.dumps(doc, indent=1) + "\n").encode() \
            if not isinstance(doc, (bytes, str)) else \
            (doc.encode() if isinstance(doc, str) else doc)

    for tag, ex, nm, seq in (("cli", "sphere.png", "golem.png",
                              ["golem_%04d.png" % i for i in range(3)]),
                             ("daemon", JOB_EX, JOB_NM, [JOB_NM, JOB_NM, JOB_NM])):
        put(tag + "-minimal", {"exemplar": ex, "normals": nm})
        put(tag + "-full", full_doc(ex, nm))
        d = full_doc(ex, nm)
        del d["lighting"]["theta"], d["lighting"]["phi"]
        d["lighting"]["keyframes"] = [
            {"frame": 0, "theta": 0, "phi": 0},
            {"frame": 20, "theta": -30.5, "phi": 90},
            {"frame": 47, "theta": 360, "phi": -360}]
        d["lighting"]["interpolation"] = "spline"
        put(tag + "-keyframes", d)
        put(tag + "-sequence", {"exemplar": ex, "normals": seq})
        put(tag + "-sequence-frames", {"exemplar": ex, "normals": seq,
                                       "frames": 3, "fps": 12})
        put(tag + "-styleblit", {"exemplar": ex, "normals": nm,
                                 "mode": "styleblit",
                                 "params": {"threshold": 765,
                                            "blend_radius": 8, "seed": 0},
                                 "layers": ["final", "clusters", "labels"]})
        put(tag + "-litsphere", {"exemplar": ex, "normals": [nm],
                                 "mode": "litsphere", "frames": 1,
                                 "lighting": {"theta": 15, "phi": -15},
                                 "layers": ["final", "guidance"]})
        put(tag + "-limits", {"exemplar": ex, "normals": nm,
                              "frames": 100000, "fps": 240,
                              "params": {"sigma": 1, "k": 4096, "wp": 1000,
                                         "alpha": 64,
                                         "seed": 9007199254740992,
                                         "threshold": 0, "blend_radius": 0},
                              "edits": {"posterize": 256, "smooth": 1},
                              "output": {"bit_depth": 8, "compression": 0}})
        put(tag + "-empty-sections", {"exemplar": ex, "normals": nm,
                                      "lighting": {}, "params": {},
                                      "edits": {"local": []}, "output": {}})
    put("cli-no-inputs", {"params": {"k": 12}})
    put("cli-empty-object", {})
    put("cli-absolute-path", {"exemplar": "/srv/art/sphere.png",
                              "normals": "../maps/golem.png"})
    put("cli-unicode-name", {"name": "Gol\u00e9m \u2603 \U0001f600",
                             "exemplar": "s.png", "normals": "n.png"})
    # the complete dump a spec becomes (lb_job_to_json: every default)
    put("daemon-dump", {
        "name": "", "exemplar": JOB_EX, "normals": JOB_NM, "flip_y": False,
        "mode": "multilayer", "frames": 32, "fps": 24.0,
        "lighting": {"theta": [0.0, 0.0], "phi": [-60.0, 60.0],
                     "interpolation": "spline"},
        "params": {"sigma": 0.03, "k": 200, "wp": 4.0, "alpha": 1.5,
                   "seed": 1, "threshold": 24.0, "blend_radius": 1,
                   "sampling": "nearest"},
        "edits": {"local": [], "posterize": 0, "smooth": 0.0},
        "layers": ["final", "base", "detail", "clusters"],
        "output": {"bit_depth": 8, "compression": 1}})
    inputs = '"exemplar": "%s", "normals": "%s"' % (JOB_EX, JOB_NM)
    broken = {
        "not-json": "{\"exemplar\": ",
        "whitespace": " \t\r\n",
        "empty": "",
        "array": "[1, 2, 3]",
        "null": "null",
        "string": "\"job\"",
        "number": "42",
        "duplicate-key": '{%s, "frames": 2, "frames": 3}' % inputs,
        "trailing-garbage": '{%s} trailing' % inputs,
        "bom": '\ufeff{%s}' % inputs,
        "nested-deep": "[" * 3000 + "]" * 3000,
        "unknown-field": '{%s, "foo": 1}' % inputs,
        "unknown-nested": '{%s, "params": {"k": 3, "foo": 1}}' % inputs,
        "dotted-key": '{%s, "params.k": 3}' % inputs,
        "table-key-wrong-level": '{%s, "params": {"frames": 3}}' % inputs,
        "k-too-big": '{%s, "params": {"k": 5000}}' % inputs,
        "k-float": '{%s, "params": {"k": 200.5}}' % inputs,
        "k-string": '{%s, "params": {"k": "12"}}' % inputs,
        "k-exp": '{%s, "params": {"k": 1.2e2}}' % inputs,
        "seed-over-2e53": '{%s, "params": {"seed": 9007199254740993}}' % inputs,
        "seed-negative": '{%s, "params": {"seed": -1}}' % inputs,
        "seed-int64-max": '{%s, "params": {"seed": 9223372036854775807}}' % inputs,
        "sigma-negative-zero": '{%s, "params": {"sigma": -0.0}}' % inputs,
        "frames-zero": '{%s, "frames": 0}' % inputs,
        "bit-depth-12": '{%s, "output": {"bit_depth": 12}}' % inputs,
        "compression-10": '{%s, "output": {"compression": 10}}' % inputs,
        "posterize-1": '{%s, "edits": {"posterize": 1}}' % inputs,
        "phi-400": '{%s, "lighting": {"phi": [0, 400]}}' % inputs,
        "theta-three": '{%s, "lighting": {"theta": [1, 2, 3]}}' % inputs,
        "theta-and-keyframes": '{%s, "lighting": {"theta": [0, 0], "keyframes": [{"frame": 0, "theta": 0, "phi": 0}]}}' % inputs,
        "keyframes-order": '{%s, "frames": 30, "lighting": {"keyframes": [{"frame": 0, "theta": 0, "phi": 0}, {"frame": 20, "theta": 0, "phi": 10}, {"frame": 10, "theta": 0, "phi": 20}]}}' % inputs,
        "keyframes-missing-phi": '{%s, "lighting": {"keyframes": [{"frame": 0, "theta": 0}]}}' % inputs,
        "keyframes-extra": '{%s, "lighting": {"keyframes": [{"frame": 0, "theta": 0, "phi": 0, "x": 1}]}}' % inputs,
        "keyframe-beyond-frames": '{%s, "frames": 4, "lighting": {"keyframes": [{"frame": 9, "theta": 0, "phi": 0}]}}' % inputs,
        "local-no-radius": '{%s, "edits": {"local": [{"x": 0, "y": 0, "strength": 1}]}}' % inputs,
        "local-radius-zero": '{%s, "edits": {"local": [{"x": 0, "y": 0, "radius": 0, "strength": 1}]}}' % inputs,
        "local-dir-zero": '{%s, "edits": {"local": [{"x": 0, "y": 0, "radius": 1, "strength": 1, "dir": [0, 0, 0]}]}}' % inputs,
        "local-not-array": '{%s, "edits": {"local": {}}}' % inputs,
        "local-many": '{%s, "edits": {"local": [%s]}}' % (inputs, ", ".join(
            ['{"x": 0.5, "y": 0.5, "radius": 0.1, "strength": 1}'] * 80)),
        "mode-unknown": '{%s, "mode": "paper"}' % inputs,
        "mode-array": '{%s, "mode": ["multilayer"]}' % inputs,
        "mode-nul": '{%s, "mode": "styleblit\\u0000x"}' % inputs,
        "layers-twice": '{%s, "layers": ["base", "final", "base"]}' % inputs,
        "layers-empty": '{%s, "layers": []}' % inputs,
        "layers-string": '{%s, "layers": "final"}' % inputs,
        "layers-litsphere-clusters": '{%s, "mode": "litsphere", "layers": ["final", "clusters"]}' % inputs,
        "sampling-cubic": '{%s, "params": {"sampling": "cubic"}}' % inputs,
        "flip-y-int": '{%s, "flip_y": 1}' % inputs,
        "fps-string": '{%s, "fps": "24"}' % inputs,
        "params-number": '{%s, "params": 5}' % inputs,
        "lighting-array": '{%s, "lighting": []}' % inputs,
        "name-number": '{%s, "name": 5}' % inputs,
        "name-control": '{%s, "name": "a\\nb"}' % inputs,
        "name-nul": '{%s, "name": "a\\u0000b"}' % inputs,
        "name-long": '{%s, "name": "%s"}' % (inputs, "x" * 300),
        "name-invalid-utf8": b'{"exemplar": "s.png", "normals": "n.png", "name": "\xc3\x28"}',
        "exemplar-number": '{"exemplar": 7, "normals": "n.png"}',
        "exemplar-empty": '{"exemplar": "", "normals": "n.png"}',
        "exemplar-nul": '{"exemplar": "s\\u0000.png", "normals": "n.png"}',
        "normals-empty-array": '{"exemplar": "s.png", "normals": []}',
        "normals-mixed": '{"exemplar": "s.png", "normals": ["a", 3]}',
        "normals-many": '{"exemplar": "s.png", "normals": [%s]}' % ", ".join(
            ['"n.png"'] * 300),
        "sequence-frames-mismatch": '{"exemplar": "s.png", "normals": ["a", "b"], "frames": 4}',
        "daemon-unknown-asset": '{"exemplar": "sha256:%s", "normals": "%s"}' % ("0" * 64, JOB_NM),
        "daemon-uppercase-asset": '{"exemplar": "%s", "normals": "%s"}' % (JOB_EX.upper(), JOB_NM),
        "daemon-path-not-id": '{"exemplar": "../../etc/passwd", "normals": "%s"}' % JOB_NM,
    }
    for name, text in broken.items():
        put("bad-" + name, text)
    # as job errors (issue 23): a layer list cut inside a character, bytes
    # of no character, a message of 3-byte characters longer than its slot
    names = ", ".join("日本語の非常に長いレイヤーの名前その%02d" % i
                      for i in range(12)).encode()
    put("error-layers-cut", b"no layer (layers: N, " + names[:250] + b"...)")
    put("error-stray-bytes", b"\xff\xfe \xc3( \xed\xa0\x80 \xf4\x90\x80\x80 "
        b"\xc0\x80 \xe6\x97 ok \xe6\x97\xa5")
    put("error-long", "存在しないレイヤー".encode() * 40 + b"\xe3\x83")
    return s


# ---- multipart bodies ------------------------------------------------------

def small_pngs():
    ex = png(gradient(8, 8, 6, 8, seed=5), 8, 8, 8, 6)
    nm = png(normal_pixels(8, 8, 1), 8, 8, 8, 6)
    nm2 = png(normal_pixels(8, 16, 0), 8, 8, 16, 2)
    return ex, nm, nm2


def part(name, data, filename=None, ctype=None, b="lbfuzz", extra=b""):
    disp = b'Content-Disposition: form-data; name="' + name.encode() + b'"'
    if filename is not None:
        disp += b'; filename="' + filename.encode() + b'"'
    head = b"--" + b.encode() + b"\r\n" + disp + b"\r\n"
    if ctype:
        head += b"Content-Type: " + ctype.encode() + b"\r\n"
    return head + extra + b"\r\n" + data + b"\r\n"


def end(b="lbfuzz"):
    return b"--" + b.encode() + b"--\r\n"


def multipart_seeds():
    s = {}
    ex, nm, nm2 = small_pngs()
    job = json.dumps({"frames": 2, "params": {"k": 4},
                      "layers": ["final", "clusters"]}).encode()
    s["upload-all.txt"] = part("job", job, ctype="application/json") + \
        part("exemplar", ex, "sphere.png", "image/png") + \
        part("normal", nm, "golem.png", "image/png") + end()
    s["ids-only.txt"] = part("job", json.dumps(
        {"exemplar": EX, "normals": NM, "frames": 1,
         "mode": "litsphere", "params": {"k": 4}}).encode()) + end()
    s["ids-and-upload.txt"] = part("job", json.dumps(
        {"exemplar": EX, "frames": 1, "mode": "styleblit",
         "params": {"k": 4}}).encode()) + \
        part("normal", nm2, "n.png", "image/png") + end()
    s["sequence-by-name.txt"] = part("job", json.dumps(
        {"exemplar": "sphere.png", "normals": ["b.png", "a.png"],
         "params": {"k": 2}}).encode()) + \
        part("exemplar", ex, "sphere.png") + \
        part("normal", nm, "a.png") + part("normal", nm2, "b.png") + end()
    s["quoted-boundary.txt"] = b'boundary="lb fuzz:+/"\r\n' + \
        part("job", job, b="lb fuzz:+/") + \
        part("exemplar", ex, "e.png", b="lb fuzz:+/") + \
        part("normal", nm, "n.png", b="lb fuzz:+/") + end("lb fuzz:+/")
    s["custom-boundary.txt"] = b"boundary=" + b"x" * 70 + b"\n" + \
        part("job", job, b="x" * 70) + end("x" * 70)
    s["charset-param.txt"] = b"charset=utf-8; boundary=lbfuzz\n" + \
        part("job", job) + end()
    s["no-boundary-param.txt"] = b"boundary=\n" + part("job", job) + end()
    s["preamble-epilogue.txt"] = b"a preamble to ignore\r\n" + \
        part("job", job) + part("exemplar", ex, "e.png") + \
        part("normal", nm, "n.png") + end() + b"an epilogue\r\n"
    s["lf-only.txt"] = (part("job", job) + end()).replace(b"\r\n", b"\n")
    s["no-job.txt"] = part("exemplar", ex, "e.png") + \
        part("normal", nm, "n.png") + end()
    s["two-jobs.txt"] = part("job", job) + part("job", job) + end()
    s["two-exemplars.txt"] = part("job", job) + part("exemplar", ex, "a") + \
        part("exemplar", ex, "b") + end()
    s["unknown-part.txt"] = part("job", job) + part("sketch", b"x") + end()
    s["empty-name.txt"] = part("", b"x") + end()
    s["empty-body.txt"] = b""
    s["only-end.txt"] = end()
    s["truncated.txt"] = (part("job", job) + part("exemplar", ex, "e.png"))[:-40]
    s["no-disposition.txt"] = b"--lbfuzz\r\nContent-Type: text/plain\r\n\r\nx\r\n" + end()
    s["filename-star.txt"] = b"--lbfuzz\r\nContent-Disposition: form-data; name=\"exemplar\"; filename*=UTF-8''%e2%98%83.png\r\n\r\n" + ex + b"\r\n" + end()
    s["transfer-encoding.txt"] = part("job", job, extra=b"Content-Transfer-Encoding: base64\r\n") + end()
    s["not-png.txt"] = part("job", job) + part("exemplar", b"GIF89a....", "e.gif", "image/gif") + \
        part("normal", nm, "n.png") + end()
    s["truncated-png.txt"] = part("job", job) + part("exemplar", ex[:60], "e.png") + \
        part("normal", nm, "n.png") + end()
    big = png(gradient(65, 64, 0, 1), 65, 64, 1, 0)
    s["too-many-pixels.txt"] = part("job", job) + part("exemplar", big, "e.png") + \
        part("normal", nm, "n.png") + end()
    s["bad-json.txt"] = part("job", b"{\"frames\": ") + end()
    s["job-array.txt"] = part("job", b"[1]") + part("exemplar", ex) + end()
    s["job-empty.txt"] = part("job", b"") + end()
    s["invalid-field.txt"] = part("job", b'{"params": {"k": 17}}') + \
        part("exemplar", ex, "e.png") + part("normal", nm, "n.png") + end()
    s["frames-over-limit.txt"] = part("job", b'{"frames": 5}') + \
        part("exemplar", ex, "e.png") + part("normal", nm, "n.png") + end()
    s["unknown-asset.txt"] = part("job", json.dumps(
        {"exemplar": "sha256:" + "ab" * 32, "normals": "missing.png"}).encode()) + end()
    s["nested-mixed.txt"] = b"--lbfuzz\r\nContent-Disposition: form-data; name=\"normal\"\r\nContent-Type: multipart/mixed; boundary=inner\r\n\r\n--inner\r\nContent-Disposition: file; filename=\"a.png\"\r\n\r\n" + nm + b"\r\n--inner--\r\n\r\n" + end()
    s["many-parts.txt"] = b"".join(part("normal", b"", "n%d.png" % i) for i in range(60)) + end()
    return s


# ---- HTTP requests ---------------------------------------------------------

# what the marks become: a job id (32 hex) and asset ids (sha256:<64 hex>)
MARK_LEN = {JOB.encode(): 32, EX.encode(): 71, NM.encode(): 71}
MARK_RE = re.compile(b"(" + b"|".join(re.escape(m) for m in MARK_LEN) + b")")


def xlen(data):
    """Length of data once fuzz_daemon.c has expanded its marks."""
    return len(data) + sum(data.count(m) * (n - len(m))
                           for m, n in MARK_LEN.items())

def req(method, path, headers=(), body=b"", auth=True, length=True,
        version="HTTP/1.1", host=True):
    lines = ["%s %s %s" % (method, path, version)]
    if host:
        lines.append("Host: 127.0.0.1")
    if auth:
        lines.append("Authorization: Bearer " + TOKEN)
    lines += list(headers)
    if body and length:
        lines.append("Content-Length: %d" % xlen(body))
    return ("\r\n".join(lines) + "\r\n\r\n").encode() + body


def chunked(data, pieces=3, trailer=b""):
    """Chunked transfer coding in about `pieces` chunks, never cutting a
    mark, each size that of the expanded chunk."""
    step = max(1, len(data) // pieces)
    chunks, cur = [], b""
    for tok in MARK_RE.split(data):
        if tok in MARK_LEN:
            cur += tok
            continue
        while tok:
            room = step - len(cur)
            cur, tok = cur + tok[:max(room, 0)], tok[max(room, 0):]
            if len(cur) >= step:
                chunks.append(cur)
                cur = b""
    if cur:
        chunks.append(cur)
    out = b"".join(b"%x\r\n" % xlen(c) + c + b"\r\n" for c in chunks)
    return out + b"0\r\n" + trailer + b"\r\n"


def http_seeds():
    s = {}
    ex, nm, _ = small_pngs()
    jobdoc = json.dumps({"exemplar": EX, "normals": NM, "frames": 1,
                         "params": {"k": 3}}).encode()
    A = "/api/v1/assets"
    J = "/api/v1/jobs"
    s["assets-post.http"] = req("POST", A, ["Content-Type: image/png"], ex)
    s["assets-post-normal.http"] = req("POST", A, ["Content-Type: image/png"], nm)
    s["assets-post-noauth.http"] = req("POST", A, ["Content-Type: image/png"], ex, auth=False)
    s["assets-post-wrong-type.http"] = req("POST", A, ["Content-Type: image/gif"], ex)
    s["assets-post-no-type.http"] = req("POST", A, [], ex)
    s["assets-post-type-params.http"] = req("POST", A, ["Content-Type:  image/png ; q=1"], ex)
    s["assets-post-bad-png.http"] = req("POST", A, ["Content-Type: image/png"], b"not a png at all")
    s["assets-post-empty.http"] = req("POST", A, ["Content-Type: image/png", "Content-Length: 0"])
    s["assets-post-expect.http"] = req("POST", A, ["Content-Type: image/png", "Expect: 100-continue"], ex)
    s["assets-post-expect-noauth.http"] = req("POST", A, ["Content-Type: image/png", "Expect: 100-continue"], ex, auth=False)
    s["assets-post-too-large.http"] = req("POST", A, ["Content-Type: image/png", "Content-Length: 300000", "Expect: 100-continue"])
    s["assets-post-too-large-sent.http"] = req("POST", A, ["Content-Type: image/png", "Content-Length: 262145"]) + b"\x00" * 1024
    s["assets-post-huge-length.http"] = req("POST", A, ["Content-Type: image/png", "Content-Length: 99999999999999999999999"])
    s["assets-post-chunked.http"] = req("POST", A, ["Content-Type: image/png", "Transfer-Encoding: chunked"], chunked(ex), length=False)
    s["assets-post-chunked-trailer.http"] = req("POST", A, ["Content-Type: image/png", "Transfer-Encoding: chunked"], chunked(nm, 2, b"X-Trailer: 1\r\n"), length=False)
    s["assets-post-chunked-bad.http"] = req("POST", A, ["Content-Type: image/png", "Transfer-Encoding: chunked"], b"zz\r\nabc\r\n0\r\n\r\n", length=False)
    s["assets-post-too-many-pixels.http"] = req("POST", A, ["Content-Type: image/png"], png(gradient(65, 64, 0, 1), 65, 64, 1, 0))
    s["assets-get.http"] = req("GET", A + "/" + EX)
    s["assets-head.http"] = req("HEAD", A + "/" + NM)
    s["assets-get-inm.http"] = req("GET", A + "/" + EX, ['If-None-Match: W/"x", "%s"' % EX])
    s["assets-get-inm-star.http"] = req("GET", A + "/" + EX, ["If-None-Match: *"])
    s["assets-get-range.http"] = req("GET", A + "/" + EX, ["Range: bytes=0-15"])
    s["assets-get-unknown.http"] = req("GET", A + "/sha256:" + "0" * 64)
    s["assets-get-malformed.http"] = req("GET", A + "/sha256:XYZ")
    s["assets-get-noauth.http"] = req("GET", A + "/" + EX, auth=False)
    s["assets-delete.http"] = req("DELETE", A + "/" + EX)
    s["jobs-post-json.http"] = req("POST", J, ["Content-Type: application/json"], jobdoc)
    s["jobs-post-json-charset.http"] = req("POST", J, ["Content-Type: application/json; charset=utf-8"], jobdoc)
    s["jobs-post-chunked.http"] = req("POST", J, ["Content-Type: application/json", "Transfer-Encoding: chunked"], chunked(jobdoc, 4), length=False)
    s["jobs-post-bad-json.http"] = req("POST", J, ["Content-Type: application/json"], b"{\"frames\":")
    s["jobs-post-invalid.http"] = req("POST", J, ["Content-Type: application/json"], b'{"exemplar": "x", "normals": "y"}')
    s["jobs-post-over-limits.http"] = req("POST", J, ["Content-Type: application/json"], json.dumps({"exemplar": EX, "normals": NM, "frames": 5, "params": {"k": 17}}).encode())
    s["jobs-post-wrong-type.http"] = req("POST", J, ["Content-Type: text/plain"], jobdoc)
    s["jobs-post-noauth.http"] = req("POST", J, ["Content-Type: application/json"], jobdoc, auth=False)
    s["jobs-post-empty.http"] = req("POST", J, ["Content-Type: application/json", "Content-Length: 0"])
    mp = part("job", json.dumps({"frames": 1, "params": {"k": 2}}).encode()) + \
        part("exemplar", ex, "e.png") + part("normal", nm, "n.png") + end()
    s["jobs-post-multipart.http"] = req("POST", J, ["Content-Type: multipart/form-data; boundary=lbfuzz"], mp)
    s["jobs-post-multipart-no-boundary.http"] = req("POST", J, ["Content-Type: multipart/form-data"], mp)
    s["jobs-post-multipart-chunked.http"] = req("POST", J, ["Content-Type: multipart/form-data; boundary=lbfuzz", "Transfer-Encoding: chunked"], chunked(mp, 5), length=False)
    s["jobs-post-multipart-expect.http"] = req("POST", J, ["Content-Type: multipart/form-data; boundary=lbfuzz", "Expect: 100-continue"], mp)
    s["jobs-list.http"] = req("GET", J)
    s["jobs-list-query.http"] = req("GET", J + "?status=succeeded&limit=5")
    s["jobs-list-bad-status.http"] = req("GET", J + "?status=bogus")
    s["jobs-list-bad-limit.http"] = req("GET", J + "?limit=0")
    s["jobs-list-limit-leading-zero.http"] = req("GET", J + "?limit=010&status=queued")
    s["jobs-list-escaped.http"] = req("GET", J + "?st%61tus=runn%69ng&limit=1%30")
    s["jobs-put.http"] = req("PUT", J, ["Content-Type: application/json"], jobdoc)
    s["job-get.http"] = req("GET", J + "/" + JOB)
    s["job-head.http"] = req("HEAD", J + "/" + JOB)
    s["job-get-unknown.http"] = req("GET", J + "/" + "f" * 32)
    s["job-get-malformed.http"] = req("GET", J + "/..%2f..%2fetc")
    s["job-get-long-id.http"] = req("GET", J + "/" + "a" * 200)
    s["job-cancel.http"] = req("POST", J + "/" + JOB + "/cancel")
    s["job-cancel-unknown.http"] = req("POST", J + "/" + "0" * 32 + "/cancel")
    s["job-delete.http"] = req("DELETE", J + "/" + JOB)
    s["job-delete-unknown.http"] = req("DELETE", J + "/" + "1" * 32)
    s["job-delete-body.http"] = req("DELETE", J + "/" + "1" * 32, [], b"x" * 100)
    s["job-events.http"] = req("GET", J + "/" + JOB + "/events")
    s["job-events-last-id.http"] = req("GET", J + "/" + JOB + "/events", ["Last-Event-ID: 3"])
    s["job-events-query.http"] = req("GET", J + "/" + JOB + "/events?last_event_id=2")
    s["job-events-bad-id.http"] = req("GET", J + "/" + JOB + "/events", ["Last-Event-ID: 3x"])
    s["job-events-huge-id.http"] = req("GET", J + "/" + JOB + "/events?last_event_id=99999999999999999999")
    s["job-events-unknown.http"] = req("GET", J + "/" + "2" * 32 + "/events")
    s["frame-get.http"] = req("GET", J + "/" + JOB + "/frames/0.png")
    s["frame-get-layer.http"] = req("GET", J + "/" + JOB + "/frames/1.png?layer=clusters")
    s["frame-get-layers.http"] = b"".join(
        req("GET", J + "/" + JOB + "/frames/0.png?layer=" + l)
        for l in ("base", "detail", "labels", "guidance"))
    s["frame-get-bad-layer.http"] = req("GET", J + "/" + JOB + "/frames/0.png?layer=bogus")
    s["frame-get-no-such.http"] = req("GET", J + "/" + JOB + "/frames/2.png")
    s["frame-get-leading-zero.http"] = req("GET", J + "/" + JOB + "/frames/01.png")
    s["frame-get-negative.http"] = req("GET", J + "/" + JOB + "/frames/-1.png")
    s["frame-get-inm.http"] = req("GET", J + "/" + JOB + "/frames/0.png", ['If-None-Match: "%s-final-0"' % JOB])
    s["frame-get-range.http"] = req("GET", J + "/" + JOB + "/frames/0.png", ["Range: bytes=10-"])
    s["frame-head.http"] = req("HEAD", J + "/" + JOB + "/frames/1.png")
    s["frames-zip.http"] = req("GET", J + "/" + JOB + "/frames.zip")
    s["frames-zip-head.http"] = req("HEAD", J + "/" + JOB + "/frames.zip")
    s["frames-zip-unknown.http"] = req("GET", J + "/" + "3" * 32 + "/frames.zip")
    s["frames-zip-http10.http"] = req("GET", J + "/" + JOB + "/frames.zip", version="HTTP/1.0")
    # bytes that are no UTF-8, and UTF-8 cut mid-character, where the
    # error message quotes them (issue 15: they made the reply 503)
    s["utf8-bad-path.http"] = req("GET", J + "/%ff")
    s["utf8-cut-path.http"] = req("GET", J + "/abc%e2%82")
    s["utf8-bad-layer.http"] = req("GET", J + "/" + JOB + "/frames/0.png?layer=%ff")
    s["healthz.http"] = req("GET", "/healthz", auth=False)
    s["readyz.http"] = req("GET", "/readyz", auth=False)
    s["metrics.http"] = req("GET", "/metrics")
    s["metrics-noauth.http"] = req("GET", "/metrics", auth=False)
    s["metrics-wrong-token.http"] = req("GET", "/metrics", ["Authorization: Bearer nope"], auth=False)
    s["metrics-basic-auth.http"] = req("GET", "/metrics", ["Authorization: Basic Zm9vOmJhcg=="], auth=False)
    s["metrics-lowercase-bearer.http"] = req("GET", "/metrics", ["authorization: bearer " + TOKEN], auth=False)
    s["info.http"] = req("GET", "/api/v1/info")
    s["info-post.http"] = req("POST", "/api/v1/info", ["Content-Type: application/json"], b"{}")
    s["static-index.http"] = req("GET", "/", auth=False)
    s["static-file.http"] = req("GET", "/app.js", auth=False)
    s["static-png.http"] = req("GET", "/sample-exemplar.png", ["If-None-Match: *"], auth=False)
    s["static-head.http"] = req("HEAD", "/index.html", auth=False)
    s["static-traversal.http"] = req("GET", "/../configure.ac", auth=False)
    s["static-escaped-traversal.http"] = req("GET", "/%2e%2e%2fconfigure.ac", auth=False)
    s["static-nul.http"] = req("GET", "/index.html%00.png", auth=False)
    s["static-missing.http"] = req("GET", "/nothing-here.css", auth=False)
    s["static-dotfile.http"] = req("GET", "/.hidden", auth=False)
    s["unknown-path.http"] = req("GET", "/api/v2/jobs")
    s["options.http"] = req("OPTIONS", "*")
    s["patch.http"] = req("PATCH", J + "/" + JOB, ["Content-Type: application/json"], b"{}")
    s["trace.http"] = req("TRACE", "/healthz")
    s["lowercase-method.http"] = req("get", "/healthz")
    s["absolute-uri.http"] = req("GET", "http://127.0.0.1/healthz")
    s["http10.http"] = req("GET", "/api/v1/jobs", version="HTTP/1.0", host=False)
    s["http11-no-host.http"] = req("GET", "/healthz", host=False)
    s["http2-version.http"] = req("GET", "/healthz", version="HTTP/2.0")
    s["http09.http"] = b"GET /healthz\r\n\r\n"
    s["connection-close.http"] = req("GET", "/readyz", ["Connection: close"])
    s["keep-alive-pipelined.http"] = req("GET", "/healthz") + \
        req("GET", J + "/" + JOB) + req("GET", "/metrics")
    s["pipelined-post.http"] = req("POST", A, ["Content-Type: image/png"], ex) + \
        req("GET", A + "/" + EX)
    s["folded-header.http"] = b"GET /metrics HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer\r\n " + TOKEN.encode() + b"\r\n\r\n"
    s["long-header.http"] = req("GET", "/healthz", ["X-Long: " + "a" * 9000])
    s["many-headers.http"] = req("GET", "/healthz", ["X-H%d: %d" % (i, i) for i in range(200)])
    s["long-url.http"] = req("GET", "/" + "a" * 9000, auth=False)
    s["two-content-lengths.http"] = req("POST", A, ["Content-Type: image/png", "Content-Length: 4", "Content-Length: 5"], b"abcd", length=False)
    s["chunked-and-length.http"] = req("POST", J, ["Content-Type: application/json", "Content-Length: 5", "Transfer-Encoding: chunked"], chunked(jobdoc), length=False)
    s["expect-other.http"] = req("POST", A, ["Content-Type: image/png", "Expect: 200-ok"], ex)
    s["lf-only.http"] = b"GET /healthz HTTP/1.1\nHost: x\n\n"
    s["header-no-colon.http"] = b"GET /healthz HTTP/1.1\r\nHost x\r\n\r\n"
    s["bad-request-line.http"] = b"GARBAGE\r\n\r\n"
    s["empty.http"] = b""
    s["binary.http"] = bytes(range(256))
    return s


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else os.path.join(HERE, "corpus")
    for what, seeds in (("png", png_seeds()), ("job", job_seeds()),
                        ("multipart", multipart_seeds()),
                        ("http", http_seeds())):
        d = os.path.join(out, what)
        os.makedirs(d, exist_ok=True)
        for name, data in sorted(seeds.items()):
            with open(os.path.join(d, "seed-" + name), "wb") as f:
                f.write(data)
        print("%s: %d seeds in %s" % (what, len(seeds), d))


if __name__ == "__main__":
    main()
