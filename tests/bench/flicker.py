#!/usr/bin/python3
"""Flicker of a rendered sequence: how much consecutive frames differ where
they show the same thing, in 8-bit units (0..255), two ways.

usage: flicker.py --frames PATTERN [--maps PATTERN] [--position PATTERN]
                  [--first-frame N] [--first-map N] [--first-position N]
                  [--count N] [--radius R]
  --frames     the rendered frames, a printf pattern ('out/frame_%04d.png')
  --maps       the normal maps they were rendered from ('maps/%03d.png'):
               prints the motion-compensated (flow) measure
  --position   a Position or rest-coordinate pass per frame, EXR or PNG
               ('pos/%04d.exr'): prints the true-motion measure
  --first-*    the number of each sequence's first file (default: 0, or 1
               when there is no file 0)
  --count      frames to measure (default: as many consecutive frames as
               exist from the first)
  --radius     the largest distance between two positions that count as
               the same surface point, in the pass's units (PNG: 0..1;
               default 0.01)

flow    frame t-1 is warped onto t by the optical flow between the normal
        maps (Farneback, from map t to map t-1, on each of R, G, B times
        alpha; the median of the three flows); the mean absolute RGB
        difference over the pixels covered (alpha > 0.99) in both; the mean
        and the 95th percentile over the pairs. Optical flow on normal maps
        sees only part of a turn (shading moves less than the surface), so
        on an orbit a texture fixed on the surface still scores well above
        0 (about 24 where the true measure gives 6).
true    the same difference, between the pixels of t-1 and t that show the
        same surface point: covered in both (the pass's alpha > 0.99) and
        with positions within --radius of each other (nearest neighbour).
        The pass is read from an EXR's '<layer>.Position.XYZ' (Blender's
        Position pass, alpha from '<layer>.Combined.A') or another
        'Position', 'P' or 'rest' pass, else its R, G, B; from a PNG's
        R, G, B scaled to 0..1, alpha = coverage.

coherence.py imports map_flow, flow_flicker, true_flicker and load from
here. Needs python3 with numpy, opencv and pillow; --position also scipy
(Debian python3-numpy python3-opencv python3-pil python3-scipy).
"""
import argparse
import os
import struct
import sys

import cv2
import numpy as np
from PIL import Image

HERE = os.path.dirname(os.path.abspath(__file__))


def load(p):
    return np.asarray(Image.open(p).convert('RGBA')).astype(np.float32)


def map_flow(cur, prev):
    """Where each pixel of map cur was in map prev: the median over R, G, B
    (each times alpha, 8-bit) of Farneback's dense flow from cur to prev."""
    per_channel = []
    for c in range(3):
        a = np.uint8(cur[..., c] * cur[..., 3] / 255)
        b = np.uint8(prev[..., c] * prev[..., 3] / 255)
        per_channel.append(cv2.calcOpticalFlowFarneback(
            a, b, None, pyr_scale=0.5, levels=5, winsize=21, iterations=5,
            poly_n=7, poly_sigma=1.5, flags=cv2.OPTFLOW_FARNEBACK_GAUSSIAN))
    return np.median(np.stack(per_channel), axis=0)


def flow_errors(maps, outs, first, last, frame_first=0):
    """Per consecutive pair of frames outs % (i - first + frame_first)
    rendered from maps % i, i = first..last: frame t-1 warped onto t by
    map_flow, the mean |difference| of RGB over pixels covered in both."""
    errs = []
    for i in range(first + 1, last + 1):
        fl = map_flow(load(maps % i), load(maps % (i - 1)))
        h, w = fl.shape[:2]
        gx, gy = np.meshgrid(np.arange(w, dtype=np.float32),
                             np.arange(h, dtype=np.float32))
        cur = load(outs % (i - first + frame_first))
        prev = cv2.remap(load(outs % (i - 1 - first + frame_first)),
                         gx + fl[..., 0], gy + fl[..., 1], cv2.INTER_LINEAR,
                         borderMode=cv2.BORDER_CONSTANT, borderValue=0)
        both = (cur[..., 3] > 0.99 * 255) & (prev[..., 3] > 0.99 * 255)
        errs.append(float(np.abs(cur[..., :3] - prev[..., :3])[both].mean()))
    return errs


def flow_flicker(maps, outs, first, last, frame_first=0):
    """Motion-compensated flicker of frames outs % (i - first + frame_first)
    rendered from maps % i, i = first..last: (mean, p95) over the pairs of
    flow_errors."""
    errs = flow_errors(maps, outs, first, last, frame_first)
    return float(np.mean(errs)), float(np.percentile(errs, 95))


# passes that hold a position or rest coordinate, in the order tried
_PASSES = ('Position', 'P', 'rest', 'Rest')


def _exr_position(path):
    """(h x w x 3 positions, h x w coverage) of an EXR: a layer's Position
    (or P, rest) pass or colour AOV with that layer's Combined.A, else the
    file's R, G, B and A."""
    sys.path.insert(0, os.path.join(HERE, '..', 'blender'))
    import lbimg
    w, h, ch = lbimg.read_exr(path)

    def plane(name):
        return np.array(ch[name], np.float32).reshape(h, w)
    for ps in _PASSES:
        # a pass (X, Y, Z) or a colour AOV (R, G, B: the add-on's rest
        # coordinates)
        for cs in ('XYZ', 'RGB'):
            xs = [k for k in ch if k == ps + '.' + cs[0] or
                  k.endswith('.' + ps + '.' + cs[0])]
            if xs:
                break
        if xs:
            base = xs[0][:-1]
            lay = base[:-len(ps + '.')]
            p = np.stack([plane(base + c) for c in cs], -1)
            for a in (lay + 'Combined.A', lay + 'A', base + 'A'):
                if a in ch:
                    return p, plane(a) > 0.99
            return p, np.ones((h, w), bool)
    if all(c in ch for c in 'RGB'):
        p = np.stack([plane(c) for c in 'RGB'], -1)
        return p, (plane('A') > 0.99 if 'A' in ch else np.ones((h, w), bool))
    raise SystemExit('flicker: %s: no position pass (a Position, P or rest '
                     'pass, or R, G, B) among its channels %s'
                     % (path, ', '.join(sorted(ch))))


def _png_position(path):
    """(positions 0..1, coverage) of an RGB(A) PNG of 8 or 16 bits."""
    img = cv2.imread(path, cv2.IMREAD_UNCHANGED)
    if img is None or img.ndim != 3 or img.shape[2] not in (3, 4):
        raise SystemExit('flicker: %s: not an RGB or RGBA PNG' % path)
    scale = 65535.0 if img.dtype == np.uint16 else 255.0
    p = img[..., 2::-1].astype(np.float32) / scale
    if img.shape[2] == 4:
        return p, img[..., 3] / scale > 0.99
    return p, np.ones(img.shape[:2], bool)


def read_position(path):
    """(h x w x 3 float32 positions, h x w bool coverage) of a pass."""
    if not os.path.exists(path):
        raise SystemExit('flicker: %s: no such file' % path)
    with open(path, 'rb') as f:
        magic = f.read(4)
    if magic == b'\x76\x2f\x31\x01':
        try:
            return _exr_position(path)
        except (ValueError, IndexError, KeyError) as e:
            raise SystemExit('flicker: %s: not a readable OpenEXR file (%s)'
                             % (path, e))
    return _png_position(path)


def true_errors(positions, frames, n, frame_first=0, radius=0.01):
    """Per pair t-1, t (t = 1..n-1) and per name of frames (a dict of
    patterns, frame t = pattern % (t + frame_first)): the mean absolute RGB
    difference between the pixels that show the same surface point, those
    covered in both passes positions[t-1], positions[t] whose positions are
    within radius (the nearest in t-1 of each in t). Returns ({name:
    [errors]}, [matched fraction of t's covered pixels])."""
    from scipy.spatial import cKDTree

    P = [read_position(p) for p in positions[:n]]
    out = {f: [] for f in frames}
    matched = []
    for t in range(1, n):
        (pc, mc), (pp, mp) = P[t], P[t - 1]
        ys, xs = np.nonzero(mp)
        yc, xc = np.nonzero(mc)
        d, idx = cKDTree(pp[mp]).query(pc[mc])
        ok = d < radius
        matched.append(float(ok.mean()) if ok.size else 0.0)
        for f in frames:
            cur = load(frames[f] % (t + frame_first))[..., :3]
            prv = load(frames[f] % (t - 1 + frame_first))[..., :3]
            out[f].append(float(np.abs(cur[yc[ok], xc[ok]] -
                                       prv[ys[idx[ok]], xs[idx[ok]]]).mean()))
    return out, matched


def true_flicker(positions, frames, n, frame_first=0, radius=0.01):
    """Mean absolute difference between the pixels of consecutive frames
    that show the same surface point (covered in both, positions within
    radius, 0.01 units by default): {name: mean over the pairs}."""
    out, _ = true_errors(positions, frames, n, frame_first, radius)
    return {f: float(np.mean(v)) for f, v in out.items()}


def _size(path):
    """(width, height) of an image file, from its header."""
    with open(path, 'rb') as f:
        head = f.read(4)
    if head == b'\x76\x2f\x31\x01':
        sys.path.insert(0, os.path.join(HERE, '..', 'blender'))
        import lbimg
        with open(path, 'rb') as f:
            data = f.read()
        try:
            attrs, _ = lbimg.exr_header(data)
            x0, y0, x1, y1 = struct.unpack('<iiii', attrs['dataWindow'][1])
        except (ValueError, IndexError, KeyError, struct.error) as e:
            raise SystemExit('flicker: %s: not a readable OpenEXR file (%s)'
                             % (path, e))
        return x1 - x0 + 1, y1 - y0 + 1
    try:
        with Image.open(path) as im:
            return im.size
    except OSError as e:
        raise SystemExit('flicker: %s: not an image (%s)' % (path, e))


def _first(pattern, given):
    if given is not None:
        return given
    return 0 if os.path.exists(pattern % 0) else 1


def main(argv=None):
    ap = argparse.ArgumentParser(
        prog='flicker.py', description='Flicker of a rendered sequence, '
        'motion-compensated (--maps) and by true motion (--position).',
        epilog='Figures are mean absolute differences in 8-bit units.')
    ap.add_argument('--frames', required=True,
                    help="the frames, e.g. 'out/frame_%%04d.png'")
    ap.add_argument('--maps', help="their normal maps, e.g. 'maps/%%03d.png'")
    ap.add_argument('--position', help="a Position or rest pass per frame, "
                    "EXR or PNG, e.g. 'pos/%%04d.exr'")
    ap.add_argument('--first-frame', type=int)
    ap.add_argument('--first-map', type=int)
    ap.add_argument('--first-position', type=int)
    ap.add_argument('--count', type=int)
    ap.add_argument('--radius', type=float, default=0.01)
    a = ap.parse_args(argv)
    if a.maps is None and a.position is None:
        ap.error('give --maps (flow measure), --position (true measure) or both')
    if not a.radius > 0:
        ap.error('--radius %g: expected a distance above 0' % a.radius)
    for name in ('frames', 'maps', 'position'):
        pat = getattr(a, name)
        if pat is None:
            continue
        try:
            pat % 0
        except (TypeError, ValueError):
            ap.error("--%s '%s': expected a pattern with one %%d, e.g. "
                     "'frame_%%04d.png'" % (name, pat))
    ff = _first(a.frames, a.first_frame)
    n = a.count
    if n is None:
        n = 0
        while os.path.exists(a.frames % (ff + n)):
            n += 1
    if n < 2:
        ap.error("--frames '%s': found %d frame(s) from %d, need at least 2"
                 % (a.frames, n, ff))
    for k in range(n):
        if not os.path.exists(a.frames % (ff + k)):
            ap.error("--frames: %s: no such file" % (a.frames % (ff + k)))
    size = _size(a.frames % ff)

    def same_size(path, what):
        got = _size(path)
        if got != size:
            ap.error('%s %s is %d x %d, the frames (%s) %d x %d'
                     % (what, path, got[0], got[1], a.frames % ff,
                        size[0], size[1]))
    for k in range(1, n):
        same_size(a.frames % (ff + k), 'frame')

    def inputs(pattern, first, what):
        paths = [pattern % (first + k) for k in range(n)]
        for k, p in enumerate(paths):
            if not os.path.exists(p):
                ap.error('%s %s: no such file (frame %d)' % (what, p, ff + k))
            same_size(p, what)
        return paths
    if a.maps is not None:
        fm = _first(a.maps, a.first_map)
        inputs(a.maps, fm, 'map')
    if a.position is not None:
        fp = _first(a.position, a.first_position)
        pos = inputs(a.position, fp, 'position pass')
    print('frames: %s, %d..%d (%d pairs)' % (a.frames, ff, ff + n - 1, n - 1))
    if a.maps is not None:
        errs = flow_errors(a.maps, a.frames, fm, fm + n - 1, ff)
        print('flow flicker: mean %.2f p95 %.2f (maps %s from %d)'
              % (float(np.mean(errs)), float(np.percentile(errs, 95)),
                 a.maps, fm))
    if a.position is not None:
        out, matched = true_errors(pos, {'f': a.frames}, n, ff, a.radius)
        errs = out['f']
        print('true flicker: mean %.2f p95 %.2f (positions %s from %d, '
              'within %g; %.1f %% of covered pixels matched)'
              % (float(np.mean(errs)), float(np.percentile(errs, 95)),
                 a.position, fp, a.radius, 100.0 * float(np.mean(matched))))
    return 0


if __name__ == '__main__':
    sys.exit(main())
