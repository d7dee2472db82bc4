#!/usr/bin/python3
"""Self-test of tests/bench/flicker.py on generated sequences whose answer
is known: a static texture moved by a known shift per frame (its normal
maps and its position passes move with it) scores about 0 by true motion
and little by flow, while the frames themselves differ by far more; the
same with per-frame noise of amplitude A (+A or -A per pixel and channel,
at random) scores about A by true motion and by flow; the pixels that
come into view are left out of the true measure. Through the functions coherence.py imports and through
the command line, with PNG passes and with Blender-style EXR passes
written by OpenImageIO. Exits 77 when numpy, opencv, pillow, scipy or
OpenImageIO is missing."""
import os
import shutil
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
NEEDS = (('numpy', 'python3-numpy'), ('cv2', 'python3-opencv'),
         ('PIL', 'python3-pil'), ('scipy', 'python3-scipy'),
         ('OpenImageIO', 'python3-openimageio'))


def missing():
    out = []
    for mod, deb in NEEDS:
        try:
            __import__(mod)
        except ImportError:
            out.append('%s (Debian %s)' % (mod, deb))
    return out


if missing():
    # make check runs `python3` from PATH; Debian's has the modules
    if (os.path.exists('/usr/bin/python3') and
            os.path.realpath(sys.executable) !=
            os.path.realpath('/usr/bin/python3') and
            not os.environ.get('LB_FLICKER_REEXEC')):
        os.environ['LB_FLICKER_REEXEC'] = '1'
        os.execv('/usr/bin/python3', ['/usr/bin/python3'] + sys.argv)
    print('SKIP: test_flicker needs ' + ', '.join(missing()))
    sys.exit(77)

import cv2  # noqa: E402
import numpy as np  # noqa: E402
import OpenImageIO as oiio  # noqa: E402

sys.dont_write_bytecode = True
sys.path.insert(0, HERE)
import flicker  # noqa: E402

W = H = 128
N = 6                   # frames
DX, DY = 3, 2           # the texture's shift per frame, pixels
PAD = 48                # canvas margin beyond the frame
SPACING = 0.02          # EXR position units per texture pixel (> radius)
AMP = 8                 # the noise's amplitude, 8-bit units
failures = []


def check(ok, what):
    print('%s: %s' % ('ok' if ok else 'FAIL', what))
    if not ok:
        failures.append(what)


def smooth_noise(rng, h, w, cell, lo, hi, ch=3):
    """h x w x ch values in [lo, hi], varying over about `cell` pixels."""
    small = rng.random((h // cell + 2, w // cell + 2, ch)).astype(np.float32)
    big = cv2.resize(small, ((w // cell + 2) * cell, (h // cell + 2) * cell),
                     interpolation=cv2.INTER_CUBIC)[:h, :w]
    big = (big - big.min()) / (big.max() - big.min())
    return lo + (hi - lo) * big


def window(canvas, t):
    """Frame t's view of the canvas: the texture moved by (-DX, -DY) per
    frame on screen."""
    x0, y0 = PAD // 2 + t * DX, PAD // 2 + t * DY
    return canvas[y0:y0 + H, x0:x0 + W]


def coords(t):
    """Texture coordinates (x, y) of frame t's pixels."""
    ys, xs = np.mgrid[0:H, 0:W].astype(np.float32)
    return xs + PAD // 2 + t * DX, ys + PAD // 2 + t * DY


def rgba(rgb):
    a = np.full(rgb.shape[:2] + (1,), 255, np.float32)
    return np.concatenate([rgb, a], -1)


def save_png(path, img, depth=8):
    """Write an RGBA image (values 0..255 for 8 bits, 0..65535 for 16)."""
    img = np.clip(np.rint(img), 0, 255 if depth == 8 else 65535)
    img = img.astype(np.uint8 if depth == 8 else np.uint16)
    if not cv2.imwrite(path, img[..., [2, 1, 0, 3]]):
        raise SystemExit('cannot write ' + path)


def save_exr(path, pos, alpha):
    """A Blender-style multilayer EXR: ViewLayer.Combined.A and
    ViewLayer.Position.X/Y/Z, float, through OpenImageIO."""
    names = ['ViewLayer.Combined.A', 'ViewLayer.Position.X',
             'ViewLayer.Position.Y', 'ViewLayer.Position.Z']
    spec = oiio.ImageSpec(W, H, 4, oiio.FLOAT)
    spec.channelnames = tuple(names)
    spec.attribute('compression', 'zip')
    px = np.concatenate([alpha[..., None], pos], -1).astype(np.float32)
    out = oiio.ImageOutput.create(path)
    if out is None or not out.open(path, spec):
        raise SystemExit('cannot write %s: %s' % (path, oiio.geterror()))
    out.write_image(px)
    out.close()


def write_sequence(d, noise, rng):
    """frames/f_%04d.png, maps/m_%03d.png (from 1), pos/p_%04d.png and
    pos/p_%04d.exr in d."""
    for sub in ('frames', 'maps', 'pos'):
        os.makedirs(os.path.join(d, sub), exist_ok=True)
    tex = smooth_noise(rng, H + PAD + N * DY, W + PAD + N * DX, 6,
                       AMP + 2, 253 - AMP)
    nrm = smooth_noise(rng, H + PAD + N * DY, W + PAD + N * DX, 8, 20, 235)
    cw = float(W + PAD + N * DX)
    for t in range(N):
        f = window(tex, t).copy()
        if noise:
            f += AMP * np.where(rng.random(f.shape) < 0.5, -1.0, 1.0)
        save_png(os.path.join(d, 'frames', 'f_%04d.png' % t), rgba(f))
        save_png(os.path.join(d, 'maps', 'm_%03d.png' % (t + 1)),
                 rgba(window(nrm, t)))
        x, y = coords(t)
        z = np.full_like(x, 0.5)
        p = np.stack([x / cw, y / cw, z], -1) * 65535
        save_png(os.path.join(d, 'pos', 'p_%04d.png' % t),
                 np.concatenate([p, np.full_like(x, 65535)[..., None]], -1),
                 16)
        save_exr(os.path.join(d, 'pos', 'p_%04d.exr' % t),
                 np.stack([x * SPACING, y * SPACING, z], -1),
                 np.ones_like(x))


def raw_difference(frames):
    """Mean |frame t - frame t-1| without motion compensation."""
    e = [np.abs(flicker.load(frames % t)[..., :3] -
                flicker.load(frames % (t - 1))[..., :3]).mean()
         for t in range(1, N)]
    return float(np.mean(e))


def cli(*args):
    r = subprocess.run([sys.executable, os.path.join(HERE, 'flicker.py'),
                        *args], capture_output=True, text=True)
    return r.returncode, r.stdout, r.stderr


def figure(out, what):
    """The mean and p95 on the line that starts with `what`."""
    for line in out.splitlines():
        if line.startswith(what):
            w = line.split()
            return float(w[w.index('mean') + 1]), float(w[w.index('p95') + 1])
    return None


def case(d, noise):
    label = 'noise %d' % AMP if noise else 'static'
    want = AMP if noise else 0.0
    frames = os.path.join(d, 'frames', 'f_%04d.png')
    maps = os.path.join(d, 'maps', 'm_%03d.png')
    raw = raw_difference(frames)
    check(raw > 10, '%s: consecutive frames differ by %.2f without motion '
          'compensation (> 10: the sequence moves)' % (label, raw))
    pngs = [os.path.join(d, 'pos', 'p_%04d.png' % t) for t in range(N)]
    exrs = [os.path.join(d, 'pos', 'p_%04d.exr' % t) for t in range(N)]
    # the functions coherence.py uses
    fm, fp = flicker.flow_flicker(maps, frames, 1, N)
    lo, hi = (0.0, 1.0) if not noise else (0.6 * AMP, 1.15 * AMP)
    check(lo <= fm <= hi and fp >= fm, '%s: flow flicker mean %.2f p95 %.2f '
          '(expected %.1f..%.1f)' % (label, fm, fp, lo, hi))
    tol = 0.05 if not noise else 0.25
    for kind, pos, radius in (('EXR', exrs, 0.01), ('PNG', pngs, 0.002)):
        tm = flicker.true_flicker(pos, {'x': frames}, N, radius=radius)['x']
        check(abs(tm - want) <= tol, '%s: true flicker by the %s position '
              'pass %.3f (expected %.1f +- %.2f)' % (label, kind, tm, want,
                                                    tol))
    # the command line prints the same figures
    rc, out, err = cli('--frames', frames, '--maps', maps, '--position',
                       os.path.join(d, 'pos', 'p_%04d.exr'))
    print(out.rstrip())
    check(rc == 0, '%s: flicker.py exits 0 (got %d: %s)' % (label, rc,
                                                           err.strip()))
    fl, tr = figure(out, 'flow flicker:'), figure(out, 'true flicker:')
    check(fl is not None and abs(fl[0] - fm) < 0.01,
          '%s: the command line prints flow flicker mean %s (the function: '
          '%.2f)' % (label, fl and fl[0], fm))
    check(tr is not None and abs(tr[0] - want) <= tol,
          '%s: the command line prints true flicker mean %s (expected %.1f)'
          % (label, tr and tr[0], want))
    seen = 100.0 * (W - DX) * (H - DY) / (W * H)
    check('within 0.01; %.1f %% of covered pixels matched' % seen in out,
          '%s: the command line matches the %.1f %% of the pixels that were '
          'in view before' % (label, seen))
    check('frames: %s, 0..%d (%d pairs)' % (frames, N - 1, N - 1) in out,
          '%s: the command line names the frames it measured' % label)
    rc, out, err = cli('--frames', frames, '--position',
                       os.path.join(d, 'pos', 'p_%04d.png'),
                       '--radius', '0.002')
    tr = figure(out, 'true flicker:')
    check(rc == 0 and tr is not None and abs(tr[0] - want) <= tol,
          '%s: flicker.py --position PNG --radius 0.002 prints true flicker '
          'mean %s (expected %.1f; exit %d)' % (label, tr and tr[0], want, rc))


def main():
    tmp = tempfile.mkdtemp(prefix='litblit-test-flicker.')
    try:
        rng = np.random.default_rng(24)
        for noise in (False, True):
            d = os.path.join(tmp, 'noise' if noise else 'static')
            write_sequence(d, noise, rng)
            case(d, noise)
        # bad input gets an error that names the file
        d = os.path.join(tmp, 'static')
        gone = os.path.join(d, 'maps', 'm_%03d.png' % 4)
        os.unlink(gone)
        rc, out, err = cli('--frames', os.path.join(d, 'frames', 'f_%04d.png'),
                           '--maps', os.path.join(d, 'maps', 'm_%03d.png'))
        check(rc == 2 and 'map %s: no such file (frame 3)' % gone in err,
              'a missing map: exit 2 naming it (got %d: %s)'
              % (rc, err.strip().splitlines()[-1:]))
        small = os.path.join(d, 'pos', 'p_%04d.png' % 2)
        save_png(small, np.zeros((H // 2, W, 4), np.float32), 16)
        rc, out, err = cli('--frames', os.path.join(d, 'frames', 'f_%04d.png'),
                           '--position', os.path.join(d, 'pos', 'p_%04d.png'))
        check(rc == 2 and 'position pass %s is %d x %d, the frames' %
              (small, W, H // 2) in err,
              'a position pass of another size: exit 2 naming it and both '
              'sizes (got %d: %s)' % (rc, err.strip().splitlines()[-1:]))
        rc, out, err = cli('--frames', os.path.join(d, 'nothing_%04d.png'),
                           '--maps', os.path.join(d, 'maps', 'm_%03d.png'))
        check(rc == 2 and 'found 0 frame(s)' in err,
              'no frames: exit 2 saying so (got %d: %s)'
              % (rc, err.strip().splitlines()[-1:]))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    if failures:
        print('%d check(s) failed' % len(failures))
        return 1
    print('all checks passed')
    return 0


if __name__ == '__main__':
    sys.exit(main())
