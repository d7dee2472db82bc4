"""Checks of the add-on's paint-over files (tests/blender/test_paint.sh),
in plain Python (lbimg reads the PNGs): prints "ok - ..." / "not ok - ..."
lines, exits 1 when one failed.

    paint_check.py export OUT F W H     paint_FFFF.png is W x H RGBA 8-bit,
                                        paint_FFFF_normals.png W x H RGBA
                                        16-bit; the centre pixel (facing
                                        the camera: a sphere at the centre)
                                        packs to about (0.5, 0.5, 1.0), the
                                        corners have alpha 0 in both, every
                                        covered normal is unit length
    paint_check.py psnr PAINTING FRAME NORMALS MIN
                                        PSNR (RGB, 8-bit) of FRAME against
                                        PAINTING over the pixels NORMALS
                                        covers fully, at least MIN dB
    paint_check.py half NORMALS OUT     OUT: NORMALS with its right half
                                        transparent (a painting that shows
                                        only some of the normals)
    paint_check.py job JOB.json NORMALS the job names NORMALS as its
                                        exemplar_normals, with the add-on's
                                        exemplar_guide
"""

import json
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import lbimg  # noqa: E402

failed = 0


def ok(msg):
    print("ok - " + msg)


def bad(msg):
    global failed
    failed += 1
    print("not ok - " + msg)


def pixel(img, x, y):
    w, h, ch, depth, rows = img
    return rows[y][x * ch:(x + 1) * ch]


def cmd_export(out, f, w, h):
    f, w, h = int(f), int(w), int(h)
    bp = os.path.join(out, "paint_%04d.png" % f)
    np_ = os.path.join(out, "paint_%04d_normals.png" % f)
    b = lbimg.read_png(bp)
    n = lbimg.read_png(np_)
    what = "%s: %dx%d, %d channels, %d-bit" % (os.path.basename(bp), b[0], b[1],
                                              b[2], b[3])
    (ok if b[:4] == (w, h, 4, 8) else bad)(what + " (want %dx%d RGBA 8-bit)"
                                             % (w, h))
    what = "%s: %dx%d, %d channels, %d-bit" % (os.path.basename(np_), n[0],
                                              n[1], n[2], n[3])
    (ok if n[:4] == (w, h, 4, 16) else bad)(what + " (want %dx%d RGBA 16-bit)"
                                             % (w, h))
    if n[:4] != (w, h, 4, 16) or b[:4] != (w, h, 4, 8):
        return
    # the pixels nearest the centre face the camera
    cx, cy = w // 2, h // 2
    c = [v / 65535.0 for v in pixel(n, cx, cy)]
    good = (abs(c[0] - 0.5) < 0.02 and abs(c[1] - 0.5) < 0.02
            and c[2] > 0.99 and c[3] > 0.999)
    (ok if good else bad)(
        "the normal facing the camera (pixel %d,%d) packs to (%.4f, %.4f, "
        "%.4f), alpha %.4f (want about 0.5, 0.5, 1.0, alpha 1)"
        % (cx, cy, c[0], c[1], c[2], c[3]))
    # +y up and +x right: above the centre y grows, right of it x grows
    up = [v / 65535.0 for v in pixel(n, cx, h // 8 + 2)]
    right = [v / 65535.0 for v in pixel(n, w - w // 8 - 3, cy)]
    (ok if up[1] > 0.8 and right[0] > 0.8 else bad)(
        "view space: y up (%.3f above the centre), x right (%.3f right of "
        "it), packed" % (up[1], right[0]))
    corners = [(0, 0), (w - 1, 0), (0, h - 1), (w - 1, h - 1)]
    ab = [pixel(n, x, y)[3] for x, y in corners]
    bb = [pixel(b, x, y)[3] for x, y in corners]
    (ok if not any(ab) and not any(bb) else bad)(
        "the background's alpha is 0 (normals %s, beauty %s at the corners)"
        % (ab, bb))
    worst, cov, full = 0.0, 0, 0
    for y in range(h):
        for x in range(w):
            p = pixel(n, x, y)
            if p[3] == 0:
                continue
            cov += 1
            full += p[3] == 65535
            v = [q / 65535.0 * 2.0 - 1.0 for q in p[:3]]
            worst = max(worst, abs(math.sqrt(sum(q * q for q in v)) - 1.0))
    (ok if cov > w * h // 3 and worst < 1e-3 else bad)(
        "%d covered pixels (%d fully), every normal unit length within %.1e"
        % (cov, full, worst))
    # beauty alpha and normal alpha agree (one render)
    diff = max(abs(pixel(b, x, y)[3] - pixel(n, x, y)[3] / 257.0)
               for y in range(h) for x in range(w))
    (ok if diff <= 1.0 else bad)(
        "the beauty's alpha is the normals' coverage (max |diff| %.2f of 255)"
        % diff)


def cmd_psnr(painting, frame, normals, want):
    want = float(want)
    p, f, n = (lbimg.read_png(x) for x in (painting, frame, normals))
    if p[:2] != f[:2] or p[:2] != n[:2]:
        bad("sizes differ: painting %dx%d, frame %dx%d, normals %dx%d"
            % (p[0], p[1], f[0], f[1], n[0], n[1]))
        return
    w, h = p[0], p[1]
    sq, cnt = 0.0, 0
    for y in range(h):
        for x in range(w):
            if pixel(n, x, y)[3] != 65535:
                continue
            a = pixel(p, x, y)[:3]
            b = pixel(f, x, y)[:3]
            if f[3] == 16:
                b = [v / 257.0 for v in b]
            sq += sum((i - j) ** 2 for i, j in zip(a, b))
            cnt += 3
    if cnt == 0:
        bad("no fully covered pixel in %s" % normals)
        return
    mse = sq / cnt
    db = 99.0 if mse == 0 else 10.0 * math.log10(255.0 ** 2 / mse)
    (ok if db >= want else bad)(
        "%s against the painting %s on its %d covered pixels: PSNR %.2f dB "
        "(want >= %g)" % (os.path.basename(frame), os.path.basename(painting),
                         cnt // 3, db, want))


def cmd_half(normals, out):
    import struct
    import zlib
    w, h, ch, depth, rows = lbimg.read_png(normals)
    if (ch, depth) != (4, 16):
        raise ValueError("%s is not 16-bit RGBA" % normals)
    raw = b""
    for r in rows:
        r = r[:4 * (w // 2)] + [0] * (4 * (w - w // 2))
        raw += b"\0" + struct.pack(">%dH" % (4 * w), *r)

    def chunk(kind, body):
        return (struct.pack(">I", len(body)) + kind + body
                + struct.pack(">I", zlib.crc32(kind + body) & 0xFFFFFFFF))
    with open(out, "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n"
                + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 16, 6, 0, 0, 0))
                + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))
    ok("%s: the left half of %s" % (os.path.basename(out),
                                    os.path.basename(normals)))


def cmd_job(job, normals):
    j = json.load(open(job))
    g = j.get("exemplar_guide")
    want = {"space": "view", "y": "up", "z": "toward", "encoding": "packed",
            "alpha": "straight"}
    good = (j.get("exemplar_normals") == os.path.abspath(normals) and g == want)
    (ok if good else bad)("%s: exemplar_normals %s, exemplar_guide %s"
                          % (os.path.basename(job), j.get("exemplar_normals"),
                             json.dumps(g, sort_keys=True)))


def main(argv):
    cmds = {"export": cmd_export, "psnr": cmd_psnr, "job": cmd_job,
            "half": cmd_half}
    if not argv or argv[0] not in cmds:
        print(__doc__)
        return 2
    try:
        cmds[argv[0]](*argv[1:])
    except (OSError, ValueError, KeyError, TypeError) as e:
        bad("%s: %s: %s" % (argv[0], type(e).__name__, e))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
