#!/usr/bin/python3
"""The authors' MATLAB code under GNU Octave against litblit, on the same
1024^2 golem sequence frames, in turns, in one run (issue 30's last row).

usage: octave.py LITBLIT CODE_DIR DATA_DIR [--frames N] [--rounds R]
                 [--threads T] [--keep DIR]
  LITBLIT   the litblit binary
  CODE_DIR  a checkout of the authors' code, github.com/tody411/styleblit-matlab
            (MIT; not shipped with litblit: its core/styleblit_cluster.m and
            what it calls)
  DATA_DIR  golem/golem.%03d.png and styles/01.png, styles/normal.png (the
            same repository's data, e.g. ../shared/data/styleblit-matlab)
  --frames  golem frames 1..N a round (default 6)
  --rounds  rounds, each an Octave run then a litblit run (default 3)
  --threads litblit's threads (default 2)
  --keep    work in DIR and keep both programs' frames of the last round

Octave runs the authors' per-frame loop as their styleblit_video_demo does
it, with their parameters (k = 200, sigma = 15 px, density 1.5): read the
frame, styleblit_cluster, multiply by alpha, and (instead of their video)
write a PNG, timed per frame with tic/toc after the style's one-off
separation. litblit renders the same frames as one sequence job in
multilayer mode at the same k, sigma (15 px as a fraction of the
exemplar's width) and density (its --alpha); its time per frame is what a
frame adds to the job's wall time (the job less a one-frame job, over the
frames beyond the first; the whole job's time a frame is printed too). The ratio is Octave's
median per frame over litblit's.

Octave 7 (Debian 12) lacks two functions the code calls: the image
package has no imgaussfilt and the statistics package no knnsearch. Where
they are missing, stand-ins are put on the path: imgaussfilt as MATLAB
defines it (a Gaussian of size 2 ceil(2 sigma) + 1, replicated border)
and knnsearch as an exhaustive nearest-centre search in blocks of rows
(MATLAB's own uses a k-d tree in five dimensions). So this measures the
code under Octave, not under MATLAB; the MATLAB figure the data's README
quotes (about 5.3 s a frame) is printed beside it.

Needs octave, octave-image and octave-statistics
(apt-get install octave-cli octave-image octave-statistics).
"""
import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

MATLAB_S = 5.3

IMGAUSSFILT = """function B = imgaussfilt(I, sigma)
  % MATLAB's default: filter size 2*ceil(2*sigma)+1, replicated border
  n = 2 * ceil(2 * sigma) + 1;
  B = imfilter(I, fspecial('gaussian', n, sigma), 'replicate');
end
"""

KNNSEARCH = """function idx = knnsearch(C, X)
  % the nearest row of C for every row of X, exhaustively, in blocks
  idx = zeros(size(X, 1), 1);
  cc = sum(C .^ 2, 2)';
  for a = 1:65536:size(X, 1)
    b = min(a + 65535, size(X, 1));
    [~, idx(a:b)] = min(cc - 2 * X(a:b, :) * C', [], 2);
  end
end
"""

DRIVER = """pkg load image
pkg load statistics
addpath(fullfile('{code}', 'core'));
if exist('imgaussfilt') == 0 || exist('knnsearch') == 0
  addpath('{shim}');
end
rand('seed', 1);
t0 = tic;
G_S = im2double(imread(fullfile('{data}', 'styles', 'normal.png')));
[C_S, ~, A_S] = imread(fullfile('{data}', 'styles', '01.png'));
C_S = im2double(C_S);
[h, w, ~] = size(C_S);
G_S = imresize(G_S, [h w]);
[B_S, D_S] = separate_base_detail(C_S, 15);
printf('setup %.4f\\n', toc(t0));
for frame = 1:{frames}
  t0 = tic;
  [G_T, ~, A_T] = imread(sprintf('%s/golem/golem.%03d.png', '{data}', frame));
  G_T = im2double(G_T);
  A_T = im2double(A_T);
  [C_T, B_T, D_T, idx] = styleblit_cluster(B_S, D_S, G_S, G_T, A_T, 200, 1.5);
  for ci = 1:3
    C_T(:, :, ci) = C_T(:, :, ci) .* A_T;
  end
  imwrite(C_T, sprintf('%s/frame_%04d.png', '{out}', frame - 1));
  printf('frame %d %.4f\\n', frame, toc(t0));
end
"""


def octave_round(code, data, frames, tmp):
    shim = os.path.join(tmp, "shim")
    out = os.path.join(tmp, "octave-out")
    os.makedirs(shim, exist_ok=True)
    os.makedirs(out, exist_ok=True)
    for name, text in (("imgaussfilt.m", IMGAUSSFILT), ("knnsearch.m", KNNSEARCH)):
        with open(os.path.join(shim, name), "w") as f:
            f.write(text)
    driver = os.path.join(tmp, "driver.m")
    with open(driver, "w") as f:
        f.write(DRIVER.format(code=os.path.abspath(code), shim=shim,
                              data=os.path.abspath(data), frames=frames, out=out))
    r = subprocess.run(["octave-cli", "--no-gui", "--quiet", driver],
                       capture_output=True, text=True)
    times = [float(ln.split()[2]) for ln in r.stdout.splitlines()
             if ln.startswith("frame ")]
    if r.returncode != 0 or len(times) != frames:
        sys.exit("octave.py: octave failed (exit %d):\n%s%s" %
                 (r.returncode, r.stdout[-2000:], r.stderr[-2000:]))
    setup = [float(ln.split()[1]) for ln in r.stdout.splitlines()
             if ln.startswith("setup ")][0]
    return setup, times


def png_width(path):
    with open(path, "rb") as f:
        head = f.read(24)
    return int.from_bytes(head[16:20], "big")


def litblit_job(litblit, data, frames, threads, tmp):
    """Wall seconds of one sequence job of golem frames 1..frames."""
    out = os.path.join(tmp, "litblit-out")
    shutil.rmtree(out, ignore_errors=True)
    # litblit's sigma is a fraction of the exemplar's width: 15 px
    sigma = 15.0 / png_width(os.path.join(data, "styles", "01.png"))
    cmd = [litblit, "render", "-e", os.path.join(data, "styles", "01.png"),
           "-n", os.path.join(data, "golem", "golem.%03d.png"),
           "--range", "0-%d" % (frames - 1), "--k", "200", "--sigma", "%.6f" % sigma,
           "--alpha", "1.5", "--threads", str(threads), "-o", out]
    t0 = time.monotonic()
    r = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.monotonic() - t0
    if r.returncode != 0:
        sys.exit("octave.py: litblit failed: %s\n%s" % (" ".join(cmd), r.stderr))
    return wall


def litblit_round(litblit, data, frames, threads, tmp):
    """Seconds a frame costs litblit beyond the job's setup (the exemplar's
    preparation and the process's start, as Octave's times leave out its
    one-off separation): the frames' job less a one-frame job, over the
    frames beyond the first; and the whole job's wall time a frame."""
    one = litblit_job(litblit, data, 1, threads, tmp)
    whole = litblit_job(litblit, data, frames, threads, tmp)
    return max(whole - one, 1e-6) / (frames - 1), whole / frames


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("litblit")
    ap.add_argument("code")
    ap.add_argument("data")
    ap.add_argument("--frames", type=int, default=6)  # >= 2
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--keep", help="work in this folder (kept: both "
                    "programs' last frames) instead of a temporary one")
    a = ap.parse_args()
    if a.frames < 2 or a.frames > 60 or a.rounds < 1:
        sys.exit("octave.py: --frames 2..60 and --rounds >= 1")
    if shutil.which("octave-cli") is None:
        sys.exit("octave.py: needs octave-cli (apt-get install octave-cli "
                 "octave-image octave-statistics)")
    if not os.path.isfile(os.path.join(a.code, "core", "styleblit_cluster.m")):
        sys.exit("octave.py: %s has no core/styleblit_cluster.m (the authors' "
                 "code, github.com/tody411/styleblit-matlab)" % a.code)
    if not os.path.isfile(os.path.join(a.data, "golem", "golem.001.png")):
        sys.exit("octave.py: %s has no golem/golem.001.png" % a.data)
    oct_frames, lb_frames, ratios = [], [], []
    with tempfile.TemporaryDirectory() as scratch:
        tmp = a.keep or scratch
        os.makedirs(tmp, exist_ok=True)
        for rnd in range(a.rounds):
            setup, times = octave_round(a.code, a.data, a.frames, tmp)
            lb, lb_whole = litblit_round(a.litblit, a.data, a.frames, a.threads, tmp)
            om = statistics.median(times)
            oct_frames += times
            lb_frames.append(lb)
            ratios.append(om / lb)
            print("round %d: octave %.3f s a frame (median of %d; setup %.2f s), "
                  "litblit %.1f ms a frame (%d threads; %.1f with its setup): %.0fx"
                  % (rnd + 1, om, a.frames, setup, lb * 1e3, a.threads,
                     lb_whole * 1e3, om / lb), flush=True)
    om, lm = statistics.median(oct_frames), statistics.median(lb_frames)
    print("octave: %.3f s a frame (median of %d frames, %.3f..%.3f)"
          % (om, len(oct_frames), min(oct_frames), max(oct_frames)))
    print("litblit: %.1f ms a frame (median of %d rounds, %.1f..%.1f), %d threads"
          % (lm * 1e3, len(lb_frames), min(lb_frames) * 1e3, max(lb_frames) * 1e3,
             a.threads))
    print("octave / litblit: %.0fx (rounds %.0f..%.0f); the MATLAB figure "
          "(%.1f s) / litblit: %.0fx" % (statistics.median(ratios), min(ratios),
                                        max(ratios), MATLAB_S, MATLAB_S / lm))


if __name__ == "__main__":
    main()
