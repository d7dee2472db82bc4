#!/usr/bin/env python3
"""Compare two PNGs sample by sample (the standard library only: zlib and
the five PNG filters; gray, RGB, gray+alpha and RGBA at 8 or 16 bits, not
interlaced, which is what litblit writes).

    pngdiff.py A.png B.png [--max-diff N] [--max-frac F]

Prints "WxHxC, max diff D, differing samples K of N (P %)" and exits 0 when
the sizes match, no sample differs by more than N (default 0) levels and
at most F (default 0) of them differ at all; 1 otherwise, 2 on bad input.
"""

import struct
import sys
import zlib

CHANNELS = {0: 1, 2: 3, 4: 2, 6: 4}


def decode(path):
    with open(path, "rb") as f:
        data = f.read()
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        raise ValueError("%s: not a PNG" % path)
    pos, idat, hdr = 8, [], None
    while pos < len(data):
        n, kind = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + n]
        if kind == b"IHDR":
            hdr = struct.unpack(">IIBBBBB", body)
        elif kind == b"IDAT":
            idat.append(body)
        pos += 12 + n
    w, h, depth, ctype, _, _, interlace = hdr
    if ctype not in CHANNELS or interlace or depth not in (8, 16):
        raise ValueError("%s: unsupported PNG (type %d, depth %d)"
                         % (path, ctype, depth))
    c = CHANNELS[ctype]
    bpp = c * depth // 8
    stride = w * bpp
    raw = zlib.decompress(b"".join(idat))
    out = bytearray()
    prev = bytearray(stride)
    for y in range(h):
        ft = raw[y * (stride + 1)]
        line = bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - bpp] if i >= bpp else 0
            b = prev[i]
            cc = prev[i - bpp] if i >= bpp else 0
            if ft == 1:
                line[i] = (line[i] + a) & 255
            elif ft == 2:
                line[i] = (line[i] + b) & 255
            elif ft == 3:
                line[i] = (line[i] + (a + b) // 2) & 255
            elif ft == 4:
                p = a + b - cc
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - cc)
                pr = a if pa <= pb and pa <= pc else b if pb <= pc else cc
                line[i] = (line[i] + pr) & 255
        out += line
        prev = line
    if depth == 16:
        samples = struct.unpack(">%dH" % (len(out) // 2), bytes(out))
    else:
        samples = tuple(out)
    return w, h, c, samples


def main(argv):
    args = argv[1:]
    max_diff, max_frac = 0, 0.0
    files = []
    i = 0
    while i < len(args):
        if args[i] == "--max-diff":
            max_diff = int(args[i + 1])
            i += 2
        elif args[i] == "--max-frac":
            max_frac = float(args[i + 1])
            i += 2
        else:
            files.append(args[i])
            i += 1
    if len(files) != 2:
        print(__doc__.strip().splitlines()[2].strip())
        return 2
    try:
        a, b = decode(files[0]), decode(files[1])
    except (OSError, ValueError, zlib.error, struct.error) as e:
        print("pngdiff: %s" % e)
        return 2
    if a[:3] != b[:3]:
        print("sizes differ: %dx%dx%d and %dx%dx%d" % (a[:3] + b[:3]))
        return 1
    diffs = [abs(x - y) for x, y in zip(a[3], b[3])]
    worst = max(diffs) if diffs else 0
    k = sum(1 for d in diffs if d)
    n = len(diffs)
    print("%dx%dx%d, max diff %d, differing samples %d of %d (%.3f %%)"
          % (a[0], a[1], a[2], worst, k, n, 100.0 * k / max(n, 1)))
    return 0 if worst <= max_diff and k <= max_frac * n else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv))
