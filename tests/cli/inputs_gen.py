#!/usr/bin/env python3
"""Inputs for the input checks' tests (tests/cli/test_inputs.sh,
tests/integration/test_inputs.py), standard library only:

    inputs_gen.py sphere OUT.png SIZE [straight|premultiplied] [BITS]
        a sphere's normal map (RGBA, 16 bits unless BITS is 8) whose edge is
        antialiased over 3 pixels: colour (n + 1) / 2, or that times alpha
    inputs_gen.py noise OUT.png W H
        photograph-like: smooth random colour blobs plus grain, opaque RGB
    inputs_gen.py square OUT.png SIZE
        a "lit sphere" whose painted area is the whole square (RGBA, opaque)
    inputs_gen.py disc OUT.png W H
        a painted disc of the inscribed ellipse on transparency (RGBA)
    inputs_gen.py oiio-sphere OUT.png SIZE straight|premultiplied
        the same sphere written by OpenImageIO (python3-openimageio and
        numpy; 16 bits, the samples as given: oiio:UnassociatedAlpha)
    inputs_gen.py meandiff A.png B.png
        the mean absolute difference of two PNGs' samples, in 1/255 units
        (16-bit samples scaled), printed; exits 0 when at most 1, else 1
"""

import math
import os
import random
import struct
import sys
import zlib

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)),
                                ".."))
import pngdiff  # noqa: E402


def write_png(path, w, h, c, bits, samples):
    """samples: floats in [0, 1], row-major, c per pixel."""
    ctype = {3: 2, 4: 6}[c]
    top = (1 << bits) - 1
    rows = []
    for y in range(h):
        vals = [max(0, min(top, int(round(v * top))))
                for v in samples[y * w * c:(y + 1) * w * c]]
        fmt = ">%d%s" % (len(vals), "H" if bits == 16 else "B")
        rows.append(b"\0" + struct.pack(fmt, *vals))

    def chunk(kind, body):
        return (struct.pack(">I", len(body)) + kind + body +
                struct.pack(">I", zlib.crc32(kind + body) & 0xffffffff))

    with open(path, "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n")
        f.write(chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, bits, ctype,
                                           0, 0, 0)))
        f.write(chunk(b"IDAT", zlib.compress(b"".join(rows), 6)))
        f.write(chunk(b"IEND", b""))


def sphere(path, size, how="straight", bits=16):
    s, r, ramp = [], size * 0.42, 3.0
    cx = cy = size / 2.0
    for y in range(size):
        for x in range(size):
            dx, dy = (x + 0.5 - cx) / r, (cy - y - 0.5) / r
            d = math.hypot(dx, dy)
            a = max(0.0, min(1.0, (r - d * r) / ramp + 0.5))
            if a <= 0:
                s += [0, 0, 0, 0]
                continue
            if d > 0.999:       # the fringe outside the disc: the rim's
                dx, dy = dx / d * 0.999, dy / d * 0.999
            nz = math.sqrt(max(0.0, 1 - dx * dx - dy * dy))
            col = [(dx + 1) / 2, (dy + 1) / 2, (nz + 1) / 2]
            if how == "premultiplied":
                col = [v * a for v in col]
            s += col + [a]
    write_png(path, size, size, 4, bits, s)


def oiio_sphere(path, size, how):
    import numpy as np
    import OpenImageIO as oiio
    r, c = size * 0.42, size / 2.0
    y, x = np.mgrid[0:size, 0:size]
    dx, dy = (x + 0.5 - c) / r, (c - y - 0.5) / r
    d = np.hypot(dx, dy)
    a = np.clip((r - d * r) / 3.0 + 0.5, 0, 1)
    k = np.where(d > 0.999, 0.999 / np.maximum(d, 1e-9), 1.0)
    dx, dy = dx * k, dy * k
    nz = np.sqrt(np.clip(1 - dx * dx - dy * dy, 0, 1))
    px = np.stack([(dx + 1) / 2, (dy + 1) / 2, (nz + 1) / 2, a], -1)
    if how == "premultiplied":
        px[..., :3] *= a[..., None]
    px[a <= 0] = 0
    spec = oiio.ImageSpec(size, size, 4, oiio.UINT16)
    spec.attribute("oiio:UnassociatedAlpha", 1)
    out = oiio.ImageOutput.create(path)
    if out is None or not out.open(path, spec) or \
            not out.write_image(px.astype(np.float32)) or not out.close():
        raise SystemExit("OpenImageIO cannot write %s" % path)


def noise(path, w, h):
    rnd = random.Random(7)
    blobs = [(rnd.random() * w, rnd.random() * h, 0.1 * w + rnd.random() * w
              * 0.3, [rnd.random() for _ in range(3)]) for _ in range(12)]
    s = []
    for y in range(h):
        for x in range(w):
            col, tot = [0.0, 0.0, 0.0], 1e-6
            for bx, by, br, bc in blobs:
                k = math.exp(-((x - bx) ** 2 + (y - by) ** 2) / (br * br))
                tot += k
                col = [c + k * v for c, v in zip(col, bc)]
            s += [min(1.0, max(0.0, c / tot + rnd.uniform(-0.08, 0.08)))
                  for c in col]
    write_png(path, w, h, 3, 8, s)


def painted(path, w, h, disc):
    s = []
    for y in range(h):
        for x in range(w):
            u, v = (x + 0.5) / w * 2 - 1, (y + 0.5) / h * 2 - 1
            inside = u * u + v * v <= 1
            lit = max(0.0, min(1.0, 0.75 - 0.4 * u - 0.4 * v))
            col = [0.9 * lit + 0.05, 0.5 * lit + 0.1, 0.3 * lit + 0.15]
            s += col + [1.0 if inside or not disc else 0.0]
    write_png(path, w, h, 4, 8, s)


def meandiff(a, b):
    wa, ha, ca, sa = pngdiff.decode(a)
    wb, hb, cb, sb = pngdiff.decode(b)
    if (wa, ha, ca) != (wb, hb, cb):
        print("sizes differ: %dx%dx%d, %dx%dx%d" % (wa, ha, ca, wb, hb, cb))
        return 1
    scale = 255.0 / 65535 if max(max(sa), max(sb)) > 255 else 1.0
    d = sum(abs(x - y) for x, y in zip(sa, sb)) * scale / len(sa)
    print("mean difference %.3f / 255 over %d samples" % (d, len(sa)))
    return 0 if d <= 1.0 else 1


def main(argv):
    cmd = argv[1]
    if cmd == "sphere":
        sphere(argv[2], int(argv[3]), argv[4] if len(argv) > 4 else
               "straight", int(argv[5]) if len(argv) > 5 else 16)
    elif cmd == "noise":
        noise(argv[2], int(argv[3]), int(argv[4]))
    elif cmd == "square":
        painted(argv[2], int(argv[3]), int(argv[3]), False)
    elif cmd == "disc":
        painted(argv[2], int(argv[3]), int(argv[4]), True)
    elif cmd == "oiio-sphere":
        oiio_sphere(argv[2], int(argv[3]), argv[4])
    elif cmd == "meandiff":
        return meandiff(argv[2], argv[3])
    else:
        print("unknown command %s" % cmd, file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
