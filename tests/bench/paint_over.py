#!/usr/bin/python3
"""The README's paint-over example (issue 25): doc/paint-over.png, a
painted keyframe and three frames propagated from it, side by side.

The data is generated (litblit sample --frames: the sample's character
turning from -30 to +30 degrees, its lit-sphere exemplar): frame KEY is
rendered from the lit sphere and then painted over here, as an artist
would in Krita, with marks no lit sphere can hold: red stripes across the
chest and a blue patch on the left arm, placed by where the figure is in
the picture. That painting, with frame KEY's normal map as its
--exemplar-normals, renders frames KEY+2, KEY+4 and KEY+8 (the view
turned by 2, 4 and 8 degrees) at alpha 1 (the keyframe's strokes at their
own scale); the marks follow the character: each patch reads the
keyframe where it shows the patch's normals nearest the patch, or, where
those are painted only far away, nearby within a few degrees (the reach,
src/core/exmap.h).

usage: paint_over.py LITBLIT [OUT.png] [--keep DIR]
  OUT.png   default: doc/paint-over.png beside this script's tests/
Needs python3 with numpy and pillow (Debian python3-numpy python3-pil).
"""
import os
import subprocess
import sys
import tempfile

import numpy as np
from PIL import Image

HERE = os.path.dirname(os.path.abspath(__file__))
SIZE = 384       # the maps' side
FRAMES = 60      # 1 degree a frame
KEY = 20
LATER = (22, 24, 28)
TILE = 256       # each picture's side in the strip


def run(args):
    r = subprocess.run(args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                       text=True)
    if r.returncode != 0:
        sys.exit('paint_over: %s failed: %s' % (' '.join(args), r.stderr.strip()))
    return r.stderr


def paint_over(src, dst):
    """Paint position-dependent marks over the keyframe's figure."""
    a = np.asarray(Image.open(src).convert('RGBA')).astype(np.float64)
    cover = a[..., 3] > 0
    ys, xs = np.nonzero(cover)
    x0, x1, y0, y1 = xs.min(), xs.max(), ys.min(), ys.max()
    h, w = cover.shape
    yy, xx = np.mgrid[0:h, 0:w]
    u = (xx - x0) / max(x1 - x0, 1)
    v = (yy - y0) / max(y1 - y0, 1)
    # stripes across the chest, slanted, with a painterly wobble
    band = np.sin(2 * np.pi * (v * 9 + u * 2.5 + 0.15 * np.sin(u * 17)))
    stripes = (band > 0.35) & (v > 0.36) & (v < 0.58) & (u > 0.3) & (u < 0.7)
    # a patch on the figure's left arm (the picture's right)
    patch = ((u - 0.82) ** 2 / 0.006 + (v - 0.5) ** 2 / 0.02) < 1
    for mask, rgb, k in ((stripes, (200, 40, 30), 0.85), (patch, (40, 70, 210), 0.8)):
        m = mask & cover
        for c in range(3):
            a[..., c][m] = (1 - k) * a[..., c][m] + k * rgb[c]
    Image.fromarray(np.clip(a, 0, 255).astype(np.uint8), 'RGBA').save(dst)


def tile(path):
    im = Image.open(path).convert('RGBA').resize((TILE, TILE), Image.LANCZOS)
    bg = Image.new('RGBA', im.size, (255, 255, 255, 255))
    return Image.alpha_composite(bg, im).convert('RGB')


def main():
    argv = sys.argv[1:]
    keep = None
    if '--keep' in argv:
        i = argv.index('--keep')
        keep = argv[i + 1]
        argv = argv[:i] + argv[i + 2:]
    if not argv:
        sys.exit(__doc__)
    litblit = argv[0]
    out = argv[1] if len(argv) > 1 else os.path.join(HERE, '..', '..', 'doc',
                                                      'paint-over.png')
    work = keep or tempfile.mkdtemp(prefix='litblit-paint-over-')
    data = os.path.join(work, 'sample')
    run([litblit, 'sample', '-o', data, '--size', str(SIZE), '--frames', str(FRAMES)])
    maps = os.path.join(data, 'normals_%03d.png')
    ex = os.path.join(data, 'exemplar.png')
    key = os.path.join(work, 'key')
    run([litblit, 'render', '-e', ex, '-n', maps, '--range', '%d' % KEY,
         '--phi', '0', '-o', key, '--overwrite'])
    painted = os.path.join(work, 'painted.png')
    paint_over(os.path.join(key, 'frame_%04d.png' % KEY), painted)
    prop = os.path.join(work, 'propagated')
    said = run([litblit, 'render', '-e', painted, '--exemplar-normals', maps % KEY,
                '-n', maps, '--range', '%d-%d' % (LATER[0], LATER[-1]),
                '--phi', '0', '--alpha', '1', '-o', prop, '--overwrite'])
    for line in said.splitlines():
        if 'warning' in line:
            print(line)
    tiles = [tile(painted)] + [tile(os.path.join(prop, 'frame_%04d.png' % f))
                               for f in LATER]
    strip = Image.new('RGB', (TILE * len(tiles), TILE), (255, 255, 255))
    for i, t in enumerate(tiles):
        strip.paste(t, (i * TILE, 0))
    strip.save(out, optimize=True)
    print('%s: the painted keyframe (frame %d) and frames %s propagated from it '
          '(%d bytes)' % (out, KEY, ', '.join(str(f) for f in LATER),
                          os.path.getsize(out)))


if __name__ == '__main__':
    main()
