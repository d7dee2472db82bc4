#!/usr/bin/python3
"""Cost row of the benchmark: the factors of litblitd's max_job_cost
(src/server/sched/sched_check.c, litblitd(8)), measured with the real
`litblit render` on generated data (a 1024^2 exemplar from `litblit sample`, maps whose
normals cover every pixel), one thread.

usage: cost.py LITBLIT [--size S] [--quick]
(scripts/run cost-bench runs it on the build)
  LITBLIT  the litblit binary
  --size   the maps' side (default 1024)
  --quick  fewer points (k and exemplar scans cut short)

Times are CPU seconds of the child (user + system, from rusage), not wall
time, so other work on the machine moves them little. A frame's time is
(T(sequence of n maps) - T(1 map)) / (n - 1), n = 6 (2 when a
frame takes over 2 s): the setup (reading, the exemplar's
preparation) cancels out. Prints one line per point, in seconds per
megapixel-frame and as a multiple of the plain multilayer frame (default
k = 200, wp = 4, the final layer), then the exemplar's preparation in
seconds per (exemplar megapixel x blur radius in pixels) (multilayer:
litsphere does not separate the exemplar).
"""

import argparse
import json
import os
import resource
import shutil
import subprocess
import sys
import struct
import tempfile
import zlib

import numpy as np


def cpu_of(argv):
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run(argv, check=True, stdout=subprocess.DEVNULL)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + \
        (after.ru_stime - before.ru_stime)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("litblit")
    ap.add_argument("--size", type=int, default=1024)
    ap.add_argument("--quick", action="store_true")
    a = ap.parse_args()
    tmp = tempfile.mkdtemp(prefix="litblit-cost-")
    try:
        run(a, tmp)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def sample(cli, out, size):
    subprocess.run([cli, "sample", "-o", out, "--size", str(size)],
                   check=True, stdout=subprocess.DEVNULL)
    return os.path.join(out, "exemplar.png"), os.path.join(out, "normals.png")


def full_map(path, side, period=96):
    """A normal map that covers every pixel (bumps of `period` pixels in
    x and y, 8-bit RGB PNG): the worst case of a map of this size, where
    `litblit sample`'s sphere leaves the corners empty."""
    t = np.arange(side) * (2 * np.pi / period)
    nx = 0.6 * np.sin(t)[None, :].repeat(side, 0)
    ny = 0.6 * np.sin(t * 0.77)[:, None].repeat(side, 1)
    nz = np.sqrt(np.clip(1 - nx * nx - ny * ny, 0, 1))
    rgb = np.stack([nx, ny, nz], -1) * 0.5 + 0.5
    px = np.clip(np.round(rgb * 255), 0, 255).astype(np.uint8)
    raw = b"".join(b"\0" + px[y].tobytes() for y in range(side))

    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(
            ">I", zlib.crc32(kind + data) & 0xffffffff)
    with open(path, "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n" +
                chunk(b"IHDR", struct.pack(">IIBBBBB", side, side, 8, 2, 0, 0, 0)) +
                chunk(b"IDAT", zlib.compress(raw, 6)) + chunk(b"IEND", b""))


def run(a, tmp):
    cli = a.litblit
    ex = sample(cli, os.path.join(tmp, "s"), 1024)[0]
    maps = []
    for i in range(6):
        maps.append(os.path.join(tmp, "map_%d.png" % i))
        full_map(maps[-1], a.size, 96 + i)
    mp = a.size * a.size / 1e6
    out = os.path.join(tmp, "o")

    def frame(*opts):
        base = [cli, "render", "-e", ex, "--threads", "1", "--progress",
                "none", "-o", out, "--overwrite"] + list(opts)
        t1 = cpu_of(base + ["-n", maps[0], "--frames", "1"])
        n = 2 if t1 > 2 else len(maps)
        tn = cpu_of(base + sum((["-n", m] for m in maps[:n]), []))
        return max(tn - t1, 0.0) / (n - 1) / mp

    L3 = "final,base,detail"
    points = [
        ("multilayer", []),
        ("litsphere", ["--mode", "litsphere"]),
        ("styleblit", ["--mode", "styleblit"]),
        ("multilayer, 6 layers",
         ["--layers", "final,base,detail,clusters,labels,guidance"]),
        ("litsphere, 2 layers", ["--mode", "litsphere", "--layers",
                                 "final,guidance"]),
        ("multilayer k 50", ["--k", "50"]),
        ("multilayer k 1000", ["--k", "1000"]),
        ("multilayer k 4096", ["--k", "4096"]),
        ("multilayer k 200 wp 0", ["--wp", "0"]),
        ("multilayer k 1000 wp 0", ["--wp", "0", "--k", "1000"]),
        ("multilayer k 1000 wp 0.01", ["--wp", "0.01", "--k", "1000"]),
        ("multilayer k 4096 wp 0", ["--wp", "0", "--k", "4096"]),
        ("litsphere posterize 16", ["--mode", "litsphere", "--posterize", "16"]),
        ("litsphere posterize 64", ["--mode", "litsphere", "--posterize", "64"]),
        ("litsphere posterize 256", ["--mode", "litsphere", "--posterize", "256"]),
        ("litsphere smooth 0.01", ["--mode", "litsphere", "--smooth", "0.01"]),
        ("litsphere smooth 0.1", ["--mode", "litsphere", "--smooth", "0.1"]),
        ("litsphere smooth 0.3", ["--mode", "litsphere", "--smooth", "0.3"]),
        ("litsphere smooth 1", ["--mode", "litsphere", "--smooth", "1"]),
        ("multilayer posterize 64", ["--posterize", "64"]),
        ("multilayer, 3 layers", ["--layers", L3]),
        ("multilayer, 3 layers, compression 9",
         ["--layers", L3, "--compression", "9"]),
        ("multilayer, 3 layers, bit_depth 16",
         ["--layers", L3, "--bit-depth", "16"]),
        ("multilayer, 3 layers, bit_depth 16 compression 9",
         ["--layers", L3, "--bit-depth", "16", "--compression", "9"]),
    ]
    if a.quick:
        points = [p for p in points if "4096" not in p[0]]
    base = None
    for name, opts in points:
        s = frame(*opts)
        if base is None:
            base = s
        print(json.dumps({"point": name, "s_per_mpix_frame": round(s, 4),
                          "x_multilayer": round(s / base, 2)}), flush=True)

    # the PNG encode by zlib level and bit depth, per layer, on the
    # sample's map (its flat background compresses as a real frame's
    # does): the final layer of litsphere, and three of multilayer
    sm = sample(cli, os.path.join(tmp, "enc"), a.size)[1]
    for layers, mode in (("final", "litsphere"),
                         ("final,base,detail", "multilayer")):
        nl = len(layers.split(","))
        t_ref = None
        for depth in (8, 16):
            for level in (1, 3, 6, 9) if a.quick else range(10):
                argv = [cli, "render", "-e", ex, "--threads", "1",
                        "--progress", "none", "-o", out, "--overwrite",
                        "--mode", mode, "--layers", layers,
                        "--bit-depth", str(depth), "--compression",
                        str(level)]
                t1 = cpu_of(argv + ["-n", sm, "--frames", "1"])
                t4 = cpu_of(argv + ["-n", sm, "--frames", "4"])
                per = (t4 - t1) / 3 / mp
                if t_ref is None:
                    t_ref = per if level == 1 else None
                print(json.dumps({"point": "%s (%s) bit_depth %d compression %d"
                                  % (layers, mode, depth, level),
                                  "s_per_mpix_frame": round(per, 4),
                                  "extra_s_per_mpix_layer_over_8bit_level1":
                                  round((per - t_ref) / nl, 4)
                                  if t_ref is not None else None}),
                      flush=True)

    # the exemplar's preparation: one frame of a 64^2 map, the exemplar's
    # side and sigma varied; T(sigma) - T(sigma 0) over pixels x radius
    small = os.path.join(tmp, "small.png")
    full_map(small, 64)
    sides = [512, 1024] if a.quick else [512, 1024, 2048]
    for side in sides:
        exs = sample(cli, os.path.join(tmp, "e%d" % side), side)[0]
        base_argv = [cli, "render", "-e", exs, "-n", small, "--frames", "1",
                     "--threads", "1", "--progress", "none", "-o", out,
                     "--overwrite"]
        t0 = cpu_of(base_argv + ["--sigma", "0"])
        for sigma in (0.03, 0.1, 0.3, 1.0):
            if side * sigma * 3 > (2000 if a.quick else 4000):
                continue
            t = cpu_of(base_argv + ["--sigma", str(sigma)])
            r = -(-3 * sigma * side // 1)
            emp = side * side / 1e6
            print(json.dumps({"point": "exemplar %d^2 sigma %g" % (side, sigma),
                              "s": round(t - t0, 3),
                              "s_setup_sigma0": round(t0, 3),
                              "s_per_empix_x_radius":
                                  round((t - t0) / (emp * r), 6)}), flush=True)


if __name__ == "__main__":
    main()
