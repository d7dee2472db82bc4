#!/usr/bin/python3
"""Coherence row of the benchmark: how much a view transition flickers, and
what it costs in detail, for every mode, rendered by the CLI.

usage: coherence.py LITBLIT DATA_DIR [--frames N] [--keep DIR] [--blender]
                      [-- FLAGS...]
  LITBLIT   the litblit binary
  DATA_DIR  ../shared/data/styleblit-matlab (golem/golem.%03d.png, styles/01.png)
  --frames  golem frames 1..N (default 16)
  --keep    render into DIR (kept) instead of a temporary folder
  --blender also render Blender scenes (tests/blender/scene.py: a camera
            orbit and a moving figure, 16 frames of 512 x 512, through the
            add-on's EXRs) and measure them with and without their
            Position pass (guide.position), by optical flow and by the true
            motion that the Position pass gives
  FLAGS     extra render flags for every mode (e.g. --anchor-grid 0)

Prints, per mode, beside litsphere mode's figures:
  flicker  on golem 1..N, lighting fixed (phi 0): the motion-compensated
           mean absolute difference of consecutive frames, 8-bit units, over
           pixels covered (alpha > 0.99) in both; frame t-1 is warped onto t
           by the Farneback optical flow between the normal maps (each of
           R, G, B times alpha, the median of the three flows), and the
           mean and 95th percentile over the pairs are printed
  hf       high-frequency energy, mean |frame - Gaussian(frame, 3 px)| over
           covered pixels, averaged over the frames: the detail that flicker
           must not be bought with
  eq       golem.030 at phi = 60 degrees: the rate of exactly equal
           neighbouring pixels (4-neighbours, RGB) among back-facing pixels
           (rotated n_z < 0) over the rate among front-facing ones; streaks
           and smeared bands push it up
  true     (--blender) the same mean absolute difference, but between the
           pixels that show the same surface point in consecutive frames,
           found by their position (nearest within 0.01 units), rather than
           by optical flow on the normal maps, which on an orbit sees a
           fraction of the motion (a texture fixed on the surface scores
           about 6 true and 24 by flow)
Needs python3 with numpy, opencv, pillow and (--blender) scipy and blender
(Debian python3-numpy python3-opencv python3-pil python3-scipy blender).
"""
import os
import subprocess
import sys
import tempfile

import cv2
import numpy as np
from PIL import Image

HERE = os.path.dirname(os.path.abspath(__file__))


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


def flow_flicker(maps, outs, first, last):
    """Motion-compensated flicker of frames outs % (i - first) rendered from
    maps % i, i = first..last: per consecutive pair, frame t-1 warped onto
    t by map_flow, the mean |difference| of RGB over pixels covered in both.
    (mean, p95) over the pairs."""
    errs = []
    for i in range(first + 1, last + 1):
        fl = map_flow(load(maps % i), load(maps % (i - 1)))
        h, w = fl.shape[:2]
        gx, gy = np.meshgrid(np.arange(w, dtype=np.float32),
                             np.arange(h, dtype=np.float32))
        cur = load(outs % (i - first))
        prev = cv2.remap(load(outs % (i - 1 - first)), gx + fl[..., 0],
                         gy + fl[..., 1], cv2.INTER_LINEAR,
                         borderMode=cv2.BORDER_CONSTANT, borderValue=0)
        both = (cur[..., 3] > 0.99 * 255) & (prev[..., 3] > 0.99 * 255)
        errs.append(float(np.abs(cur[..., :3] - prev[..., :3])[both].mean()))
    return float(np.mean(errs)), float(np.percentile(errs, 95))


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


def true_flicker(exrs, frames, n):
    """Mean absolute difference between the pixels of consecutive frames
    that show the same surface point (covered in both, positions within
    0.01 units)."""
    sys.path.insert(0, os.path.join(HERE, '..', 'blender'))
    import lbimg
    from scipy.spatial import cKDTree

    def pos(i):
        w, h, ch = lbimg.read_exr(exrs[i])
        lay = [k[:-len('.Position.X')] for k in ch if k.endswith('.Position.X')][0]
        p = np.stack([np.array(ch[lay + '.Position.' + c], np.float32).reshape(h, w)
                      for c in 'XYZ'], -1)
        a = np.array(ch[lay + '.Combined.A'], np.float32).reshape(h, w)
        return p, a > 0.99
    P = [pos(i) for i in range(n)]
    out = {f: [] for f in frames}
    for t in range(1, n):
        (pc, mc), (pp, mp) = P[t], P[t - 1]
        ys, xs = np.nonzero(mp)
        yc, xc = np.nonzero(mc)
        d, idx = cKDTree(pp[mp]).query(pc[mc])
        ok = d < 0.01
        for f in frames:
            cur = load(frames[f] % t)[..., :3]
            prv = load(frames[f] % (t - 1))[..., :3]
            out[f].append(float(np.abs(cur[yc[ok], xc[ok]] -
                                       prv[ys[idx[ok]], xs[idx[ok]]]).mean()))
    return {f: float(np.mean(v)) for f, v in out.items()}


def blender_rows(litblit, style, work, extra):
    """The orbit and the moving figure, each with and without positions."""
    import json
    top = os.path.join(HERE, '..', '..')
    n = 16
    for kind in ('orbit', 'moving'):
        d = os.path.join(work, 'blender-' + kind)
        os.makedirs(d, exist_ok=True)
        blend = os.path.join(d, 'scene.blend')
        subprocess.run(['blender', '-b', '--factory-startup', '--python',
                        os.path.join(top, 'tests', 'blender', 'scene.py'), '--',
                        '--kind', kind, '--camera', 'persp', '--out', blend,
                        '--size', '512', '--frames', str(n), '--samples', '4'],
                       check=True, capture_output=True)
        part = os.path.join(d, 'partial.json')
        with open(part, 'w') as f:
            json.dump({'mode': 'litsphere', 'lighting': {'phi': [0, 0]}}, f)
        cache = os.path.join(d, 'cache')
        subprocess.run(['blender', '-b', '--factory-startup', blend, '--python',
                        os.path.join(top, 'etc', 'blender', 'litblit_blender.py'), '--',
                        '--exemplar', style, '--out', os.path.join(d, 'addon'),
                        '--litblit', litblit, '--cache', cache, '--job', part,
                        '--samples', '4'], check=True, capture_output=True)
        with open(os.path.join(cache, 'job.json')) as f:
            job = json.load(f)
        job['guide']['position'] = list(job['normals'])
        with open(os.path.join(cache, 'job_pos.json'), 'w') as f:
            json.dump(job, f)
        exrs = [os.path.join(cache, x) for x in job['normals']]
        runs = {'litsphere': ('job.json', ['--mode', 'litsphere', '--layers', 'final,guidance']),
                'multilayer, screen clusters': ('job.json', ['--mode', 'multilayer']),
                'multilayer, --anchor-grid 0': ('job.json', ['--mode', 'multilayer',
                                                             '--anchor-grid', '0']),
                'multilayer, guide.position': ('job_pos.json', ['--mode', 'multilayer'])}
        frames = {}
        for name, (jf, flags) in runs.items():
            out = os.path.join(d, name.replace(' ', '').replace(',', '_').replace('.', ''))
            render(litblit, [os.path.join(cache, jf), *flags, *extra], out)
            frames[name] = os.path.join(out, 'frame_%04d.png')
        maps = os.path.join(d, 'litsphere', 'guidance_%04d.png')
        flow = {}
        for name in frames:
            flow[name] = flow_flicker(maps, frames[name], 0, n - 1)[0]
        true = true_flicker(exrs, frames, n)
        print('blender %s (16 frames, 512 x 512, style 01)%s' %
              ('camera orbit, 2 degrees per frame' if kind == 'orbit' else
               'moving figure, still camera (world-space Position pass)',
               ' with ' + ' '.join(extra) if extra else ''))
        print('%-30s | %8s %8s | %8s %8s' % ('render', 'flow', 'vs lit', 'true', 'vs lit'))
        for name in frames:
            print('%-30s | %8.2f %7.2fx | %8.2f %7.2fx' %
                  (name, flow[name], flow[name] / flow['litsphere'], true[name],
                   true[name] / true['litsphere']))


def main():
    argv = sys.argv[1:]
    extra = []
    if '--' in argv:
        i = argv.index('--')
        argv, extra = argv[:i], argv[i + 1:]
    if len(argv) < 2:
        sys.exit(__doc__)
    litblit, data = argv[0], argv[1]
    frames, keep, blender = 16, None, False
    rest = argv[2:]
    while rest:
        if rest[0] == '--blender':
            blender, rest = True, rest[1:]
        elif rest[0] == '--frames' and len(rest) > 1:
            frames, rest = int(rest[1]), rest[2:]
        elif rest[0] == '--keep' and len(rest) > 1:
            keep, rest = rest[1], rest[2:]
        else:
            sys.exit(__doc__)
    maps = os.path.join(data, 'golem', 'golem.%03d.png')
    style = os.path.join(data, 'styles', '01.png')
    work = keep or tempfile.mkdtemp(prefix='litblit-coherence-')
    rows = {}
    for mode in ('multilayer', 'litsphere', 'styleblit'):
        out = os.path.join(work, mode)
        render(litblit, ['-e', style, '-n', maps, '--range', '0-%d' % (frames - 1),
                         '--phi', '0', '--mode', mode, *extra], out)
        fl = flow_flicker(maps, os.path.join(out, 'frame_%04d.png'), 1, frames)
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
        rows[mode] = (fl[0], fl[1], hf, rb / rf if rf > 0 else float('inf'),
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
    if blender:
        blender_rows(litblit, style, work, extra)


if __name__ == '__main__':
    main()
