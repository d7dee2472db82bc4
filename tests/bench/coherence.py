#!/usr/bin/python3
"""Coherence row of the benchmark: how much a view transition flickers, and
what it costs in detail, for every mode, rendered by the CLI.

usage: coherence.py LITBLIT DATA_DIR [--frames N] [--keep DIR] [-- FLAGS...]
  LITBLIT   the litblit binary
  DATA_DIR  ../shared/data/styleblit-matlab (golem/golem.%03d.png, styles/01.png)
  --frames  golem frames 1..N (default 16)
  --keep    render into DIR (kept) instead of a temporary folder
  FLAGS     extra render flags for every mode (e.g. --anchor-grid 0)

Prints, per mode, beside litsphere mode's figures:
  flicker  ../shared/tools/flicker.py on golem 1..N, lighting fixed (phi 0):
           motion-compensated mean absolute difference of consecutive frames,
           8-bit units, over pixels covered in both
  hf       high-frequency energy, mean |frame - Gaussian(frame, 3 px)| over
           covered pixels, averaged over the frames: the detail that flicker
           must not be bought with
  eq       golem.030 at phi = 60 degrees: the rate of exactly equal
           neighbouring pixels (4-neighbours, RGB) among back-facing pixels
           (rotated n_z < 0) over the rate among front-facing ones; streaks
           and smeared bands push it up
Needs python3 with numpy, opencv and pillow (Debian python3-numpy
python3-opencv python3-pil).
"""
import os
import subprocess
import sys
import tempfile

import cv2
import numpy as np
from PIL import Image

HERE = os.path.dirname(os.path.abspath(__file__))


def flicker_tool(data):
    """../shared/tools/flicker.py next to the data folder's parent."""
    for cand in (os.path.join(data, '..', '..', 'tools', 'flicker.py'),
                 os.path.join(HERE, '..', '..', '..', 'shared', 'tools', 'flicker.py')):
        if os.path.exists(cand):
            return os.path.abspath(cand)
    sys.exit('coherence: ../shared/tools/flicker.py not found')


def render(litblit, args, out):
    r = subprocess.run([litblit, 'render', *args, '-o', out, '--overwrite'],
                       stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    if r.returncode != 0:
        sys.exit('coherence: litblit render failed: ' + r.stderr.strip())


def load(p):
    return np.asarray(Image.open(p).convert('RGBA')).astype(np.float32)


def hf_energy(frames):
    e = []
    for p in frames:
        a = load(p)
        m = a[..., 3] > 0.99 * 255
        blur = cv2.GaussianBlur(a[..., :3], (0, 0), 3)
        e.append(float(np.abs(a[..., :3] - blur)[m].mean()))
    return float(np.mean(e))


def equal_rate(img, mask):
    """Rate of exactly equal RGB 4-neighbour pairs with both pixels in mask."""
    a = img[..., :3]
    eqh = (a[:, 1:] == a[:, :-1]).all(-1)
    eqv = (a[1:] == a[:-1]).all(-1)
    mh = mask[:, 1:] & mask[:, :-1]
    mv = mask[1:] & mask[:-1]
    n = mh.sum() + mv.sum()
    return float((eqh[mh].sum() + eqv[mv].sum()) / max(n, 1))


def main():
    argv = sys.argv[1:]
    extra = []
    if '--' in argv:
        i = argv.index('--')
        argv, extra = argv[:i], argv[i + 1:]
    if len(argv) < 2:
        sys.exit(__doc__)
    litblit, data = argv[0], argv[1]
    frames, keep = 16, None
    rest = argv[2:]
    while rest:
        if rest[0] == '--frames' and len(rest) > 1:
            frames, rest = int(rest[1]), rest[2:]
        elif rest[0] == '--keep' and len(rest) > 1:
            keep, rest = rest[1], rest[2:]
        else:
            sys.exit(__doc__)
    maps = os.path.join(data, 'golem', 'golem.%03d.png')
    style = os.path.join(data, 'styles', '01.png')
    tool = flicker_tool(data)
    work = keep or tempfile.mkdtemp(prefix='litblit-coherence-')
    rows = {}
    for mode in ('multilayer', 'litsphere', 'styleblit'):
        out = os.path.join(work, mode)
        render(litblit, ['-e', style, '-n', maps, '--range', '0-%d' % (frames - 1),
                         '--phi', '0', '--mode', mode, *extra], out)
        fl = subprocess.run(['/usr/bin/python3', tool, maps,
                             os.path.join(out, 'frame_%04d.png'), '1', str(frames)],
                            capture_output=True, text=True, check=True).stdout.split()
        hf = hf_energy([os.path.join(out, 'frame_%04d.png' % f) for f in range(frames)])
        # phi = 60 on golem.030, with the guidance to tell back from front
        one = os.path.join(work, mode + '-phi60')
        render(litblit, ['-e', style, '-n', maps % 30, '--frames', '1', '--phi', '60',
                         '--mode', mode, '--layers', 'final,guidance', *extra], one)
        g = load(os.path.join(one, 'guidance_0000.png'))
        cov = g[..., 3] > 252
        back, front = cov & (g[..., 2] < 127), cov & (g[..., 2] > 128)
        img = load(os.path.join(one, 'frame_0000.png'))
        rb, rf = equal_rate(img, back), equal_rate(img, front)
        rows[mode] = (float(fl[2]), float(fl[4]), hf, rb / rf if rf > 0 else float('inf'),
                      100.0 * back.sum() / cov.sum())
    ls = rows['litsphere']
    print('coherence: golem 1-%d, style 01, phi 0 (flicker, hf); golem.030 at phi 60 (eq)%s'
          % (frames, ' with ' + ' '.join(extra) if extra else ''))
    print('%-11s | %8s %6s %9s | %6s %9s | %8s' % ('mode', 'flicker', 'p95', 'vs lit', 'hf',
                                                  'vs lit', 'eq b/f'))
    for mode, (f, p95, hf, eq, backpc) in rows.items():
        print('%-11s | %8.2f %6.2f %8.2fx | %6.2f %8.2fx | %7.2fx' %
              (mode, f, p95, f / ls[0], hf, hf / ls[2], eq))
    print('(back-facing at phi 60: %.1f %% of the covered pixels)' % rows['multilayer'][4])


if __name__ == '__main__':
    main()
