"""The add-on's --surface passes (tests/blender/test_rest.sh), outside
Blender (python3, the standard library and lbimg.py only):

    python3 rest_check.py CACHE SURFACE

CACHE holds the add-on's job.json and normals_FFFF.exr (a --cache of a
run on the bend scene, tests/blender/scene.py --kind bend); SURFACE is
the --surface it ran with:

  rest, uv: the job has guide.position_space SURFACE and one position
      pass per normal map, the maps themselves (their Position layer);
      every EXR has ViewLayer.Position.R/G/B/A (the add-on's AOV) and no
      second Position; a fixed surface point (a fully covered pixel near
      the cylinder's end in the first frame) is found again in every
      later frame: a pixel whose coordinates differ from it by under 0.6
      of the pixel step (the median difference of two diagonally
      neighbouring pixels' coordinates; a point between pixel centres
      is within about half of it of one), at a screen position at least
      3 pixels away (the figure bent);
  world: the job has guide.position (today's Position pass) and no
      guide.position_space; in the last frame no pixel is within 0.6 of
      the step of the point's frame-0 position (world positions slide as
      the figure bends): the check above can fail;
  screen: neither key (today's job).

Prints "ok - ..." / "not ok - ..." lines; exits 1 when one failed.
"""

import json
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import lbimg  # noqa: E402

cache, surface = sys.argv[1], sys.argv[2]
failed = 0


def ok(cond, msg):
    global failed
    print(("ok - " if cond else "not ok - ") + msg)
    if not cond:
        failed += 1


with open(os.path.join(cache, "job.json")) as f:
    job = json.load(f)
guide = job.get("guide", {})
normals = job["normals"] if isinstance(job["normals"], list) else [job["normals"]]
if surface == "screen":
    ok("position" not in guide and "position_space" not in guide,
       "--surface screen: no guide.position, no guide.position_space (%s)"
       % sorted(guide))
    sys.exit(1 if failed else 0)
pos = guide.get("position")
pos = pos if isinstance(pos, list) else [pos]
ok(pos == normals, "guide.position is the %d maps themselves (%s)"
   % (len(normals), pos))
want = None if surface == "world" else surface
ok(guide.get("position_space") == want,
   "guide.position_space is %s (%r)" % (want or "absent (world)",
                                        guide.get("position_space")))

frames = []
for name in normals:
    w, h, ch = lbimg.read_exr(os.path.join(cache, name))
    layer = sorted(c for c in ch if c.split(".")[-2:-1] == ["Position"])
    ok(layer == ["ViewLayer.Position.%s" % c for c in
                 (("A", "B", "G", "R") if want else ("X", "Y", "Z"))],
       "%s: its Position layer is %s" % (name, ", ".join(layer)))
    if want:
        a = ch["ViewLayer.Position.A"]
        comp = [ch["ViewLayer.Position." + c] for c in "RGB"]
    else:
        a = ch["ViewLayer.Combined.A"]
        comp = [ch["ViewLayer.Position." + c] for c in "XYZ"]
    full = [i for i in range(w * h) if a[i] >= 0.999 and
            ch["ViewLayer.Combined.A"][i] >= 0.999]
    frames.append((w, h, full, [(comp[0][i], comp[1][i], comp[2][i])
                                for i in range(w * h)]))


def dist(p, q):
    return math.sqrt(sum((x - y) ** 2 for x, y in zip(p, q)))


w, h, full0, val0 = frames[0]
# the point: the covered pixel furthest right on the middle rows
rows = sorted({i // w for i in full0})
mid = rows[len(rows) // 2]
cand = [i for i in full0 if abs(i // w - mid) <= 1]
p = max(cand, key=lambda i: i % w)
p = next(i for i in sorted(cand, key=lambda i: -(i % w)) if i % w <= p % w - 3)
R = val0[p]
# the pixel step of the coordinates: the median distance between
# diagonally neighbouring covered pixels' values (a point between pixel
# centres is nearer than that to one of them)
fs = set(full0)
steps = sorted(dist(val0[i], val0[i + w + 1]) for i in full0 if i + w + 1 in fs)
step = steps[len(steps) // 2]
print("# frame 0: point at pixel (%d, %d), value (%.4f, %.4f, %.4f), pixel "
      "step %.4f" % (p % w, p // w, R[0], R[1], R[2], step))
for n, (w, h, full, val) in enumerate(frames[1:], 2):
    j = min(full, key=lambda i: dist(val[i], R))
    d = dist(val[j], R)
    moved = math.hypot(j % w - p % w, j // w - p // w)
    print("# frame %d: nearest value at pixel (%d, %d), %.4f away (%.2f "
          "pixel steps), the pixel moved %.1f px" % (n, j % w, j // w, d,
                                                    d / step, moved))
    if want:
        ok(d < 0.6 * step, "frame %d: the surface point keeps its %s "
           "coordinates (nearest %.4f < 0.6 step %.4f)" % (n, surface, d, step))
        ok(moved >= 3, "frame %d: its screen position moved %.1f px" % (n, moved))
    elif n == len(frames):
        ok(d >= 0.6 * step, "frame %d: world positions slide as the figure "
           "bends (nearest %.4f >= 0.6 step %.4f)" % (n, d, step))
sys.exit(1 if failed else 0)
