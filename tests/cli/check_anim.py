#!/usr/bin/python3
"""Decode an animation litblit wrote with decoders that are not litblit's
and compare it with the PNG frames it was made from (tests/cli/test_anim.sh).

    check_anim.py FORMAT ANIM FRAMEDIR --frames N --fps F [--first K]
                  [--background RRGGBB] [--min-psnr DB] [--max-psnr DB]

FORMAT is webp, mp4, webm or gif; FRAMEDIR holds frame_NNNN.png from K on.
Every format: the frame count, the size (videos: padded to even), the
frame timing. webp (Pillow, webpmux -info): frames equal the PNGs in RGBA
pixel for pixel, lossless, loop forever, each duration the rounded
difference of the frames' start times. mp4 (ffprobe, ffmpeg): H.264,
yuv420p, the frames within --min-psnr of the PNGs composited on the
background (and, with --max-psnr, not within that of them on another
background: the test would notice a wrong one). webm: VP9 with the
AlphaMode flag, decoded by libvpx-vp9 to yuva420p, alpha within 16 levels
of the PNGs', colour within --min-psnr where opaque. gif (Pillow, ffprobe):
one palette, transparency where the PNGs' alpha is under 128, colour
within --min-psnr where opaque, delays in hundredths adding up, loop
forever. Prints one line per check; exits 1 on the first failure.
"""
import argparse
import glob
import json
import math
import os
import subprocess
import sys
import tempfile

from PIL import Image


def fail(msg):
    print("FAIL: " + msg)
    sys.exit(1)


def note(msg):
    print("# " + msg)


def run(cmd):
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        fail("%s: exit %d: %s" % (" ".join(cmd), p.returncode, p.stderr[-500:]))
    return p


def frames(a):
    out = []
    for i in range(a.frames):
        p = os.path.join(a.framedir, "frame_%04d.png" % (a.first + i))
        out.append(Image.open(p).convert("RGBA"))
    return out


def composite(im, rgb):
    bg = Image.new("RGBA", im.size, rgb + (255,))
    bg.alpha_composite(im)
    return bg.convert("RGB")


def psnr(a, b, mask=None):
    """PSNR of two same-size RGB images (over the pixels where mask)."""
    pa, pb = a.tobytes(), b.tobytes()
    se, n = 0, 0
    for i in range(0, len(pa), 3):
        if mask is not None and not mask[i // 3]:
            continue
        for k in range(3):
            d = pa[i + k] - pb[i + k]
            se += d * d
        n += 3
    if n == 0:
        return 99.0
    return 99.0 if se == 0 else 10 * math.log10(255 * 255 * n / se)


def rnd(x):
    """Round half away from zero, as llround and av_rescale_q do."""
    return math.floor(x + 0.5)


def starts_ms(n, fps):
    return [rnd(i * 1000 / fps) for i in range(n + 1)]


def ffprobe(path):
    p = run(["ffprobe", "-v", "error", "-count_frames", "-show_streams",
             "-show_format", "-of", "json", path])
    info = json.loads(p.stdout)
    streams = [s for s in info["streams"] if s["codec_type"] == "video"]
    if len(streams) != 1:
        fail("%s: %d video streams" % (path, len(streams)))
    return streams[0], info["format"]


def check_probe(a, st, fmt, codec, size):
    if st["codec_name"] != codec:
        fail("codec %s, expected %s" % (st["codec_name"], codec))
    if (st["width"], st["height"]) != size:
        fail("size %dx%d, expected %dx%d" % (st["width"], st["height"], *size))
    if int(st["nb_read_frames"]) != a.frames:
        fail("%s frames, expected %d" % (st["nb_read_frames"], a.frames))
    num, den = (int(x) for x in st["avg_frame_rate"].split("/"))
    if abs(num / den - a.fps) > 1e-3:
        fail("avg_frame_rate %s, expected %g" % (st["avg_frame_rate"], a.fps))
    dur = float(fmt["duration"])
    want = a.frames / a.fps
    # the containers round to ms (webm) or to the edit list (mp4)
    if abs(dur - want) > 0.0105:
        fail("duration %.4f s, expected %.4f s" % (dur, want))
    note("%s %dx%d, %d frames at %s fps, %.3f s" % (
        codec, st["width"], st["height"], a.frames, st["avg_frame_rate"], dur))


def decode_ffmpeg(path, tmp, extra_in=(), pix="rgba"):
    run(["ffmpeg", "-v", "error", "-y", *extra_in, "-i", path,
         "-pix_fmt", pix, os.path.join(tmp, "d_%04d.png")])
    out = sorted(glob.glob(os.path.join(tmp, "d_*.png")))
    return [Image.open(p).convert("RGBA") for p in out]


def check_webp(a, src):
    info = run(["webpmux", "-info", a.anim]).stdout
    lines = info.splitlines()
    n = [l for l in lines if l.startswith("Number of frames:")]
    if not n or int(n[0].split(":")[1]) != a.frames:
        fail("webpmux: %s, expected %d frames" % (n, a.frames))
    if "Loop Count : 0" not in info:
        fail("webpmux: no 'Loop Count : 0' (loop forever)")
    # the rows: No.: width height alpha x y duration dispose blend size compression
    rows = [l.split() for l in lines if l.strip()[:1].isdigit() and ":" in l.split()[0]]
    durs = [int(r[6]) for r in rows]
    s = starts_ms(a.frames, a.fps)
    want = [s[i + 1] - s[i] for i in range(a.frames)]
    if durs != want:
        fail("webpmux durations %s, expected %s" % (durs, want))
    if any(r[-1] != "lossless" for r in rows):
        fail("webpmux: frames not lossless: %s" % [r[-1] for r in rows])
    note("webpmux: %d frames, loop 0, durations %s ms (sum %d)" % (
        a.frames, durs, sum(durs)))
    im = Image.open(a.anim)
    if getattr(im, "n_frames", 1) != a.frames:
        fail("Pillow: %d frames" % im.n_frames)
    if im.size != src[0].size:
        fail("Pillow: size %s, expected %s" % (im.size, src[0].size))
    for i in range(a.frames):
        im.seek(i)
        got = im.convert("RGBA")
        if got.tobytes() != src[i].tobytes():
            diff = sum(1 for x, y in zip(got.getdata(), src[i].getdata()) if x != y)
            fail("Pillow: frame %d differs from its PNG in %d pixels" % (i, diff))
    note("Pillow: every frame equals its PNG in RGBA, pixel for pixel")


def padded(size):
    return (size[0] + size[0] % 2, size[1] + size[1] % 2)


def check_mp4(a, src, tmp):
    st, fmt = ffprobe(a.anim)
    check_probe(a, st, fmt, "h264", padded(src[0].size))
    if st["pix_fmt"] != "yuv420p":
        fail("pix_fmt %s, expected yuv420p" % st["pix_fmt"])
    dec = decode_ffmpeg(a.anim, tmp)
    if len(dec) != a.frames:
        fail("ffmpeg decoded %d frames" % len(dec))
    bg = tuple(bytes.fromhex(a.background))
    other = tuple(255 - c for c in bg)
    worst, best_other = 99.0, 0.0
    for i in range(a.frames):
        got = dec[i].crop((0, 0) + src[i].size).convert("RGB")
        if dec[i].size != padded(src[i].size):
            fail("frame %d decoded at %s" % (i, dec[i].size))
        worst = min(worst, psnr(got, composite(src[i], bg)))
        best_other = max(best_other, psnr(got, composite(src[i], other)))
    note("mp4: PSNR vs the PNGs on #%s: min %.2f dB; on #%s: max %.2f dB" % (
        a.background, worst, "%02x%02x%02x" % other, best_other))
    if worst < a.min_psnr:
        fail("mp4: PSNR %.2f dB under %.1f" % (worst, a.min_psnr))
    if a.max_psnr is not None and best_other >= a.max_psnr:
        fail("mp4: as close to the PNGs on the other background (%.2f dB): "
             "is the background used?" % best_other)


def check_webm(a, src, tmp):
    st, fmt = ffprobe(a.anim)
    check_probe(a, st, fmt, "vp9", padded(src[0].size))
    if st.get("tags", {}).get("alpha_mode") != "1":
        fail("webm: no alpha_mode=1 tag (tags %s)" % st.get("tags"))
    p = subprocess.run(["ffmpeg", "-v", "info", "-c:v", "libvpx-vp9", "-i",
                        a.anim, "-f", "null", "-"], capture_output=True, text=True)
    head = [l for l in p.stderr.splitlines() if "Stream #0:0" in l and "vp9" in l]
    if not head or "yuva420p" not in head[0]:
        fail("webm: libvpx-vp9 does not decode yuva420p: %s" % head)
    note("webm: alpha_mode=1, libvpx-vp9 decodes %s" % head[0].strip())
    dec = decode_ffmpeg(a.anim, tmp, ("-c:v", "libvpx-vp9"))
    if len(dec) != a.frames:
        fail("libvpx-vp9 decoded %d frames" % len(dec))
    worst_a, worst_c = 0, 99.0
    for i in range(a.frames):
        got = dec[i].crop((0, 0) + src[i].size)
        ga, sa = got.getchannel("A").tobytes(), src[i].getchannel("A").tobytes()
        worst_a = max(worst_a, max(abs(x - y) for x, y in zip(ga, sa)))
        opaque = [x == 255 for x in sa]
        worst_c = min(worst_c, psnr(got.convert("RGB"), src[i].convert("RGB"), opaque))
    note("webm: alpha within %d levels, colour where opaque min %.2f dB" % (
        worst_a, worst_c))
    if worst_a > 16:
        fail("webm: alpha off by %d levels" % worst_a)
    if worst_c < a.min_psnr:
        fail("webm: PSNR %.2f dB under %.1f" % (worst_c, a.min_psnr))


def check_gif(a, src, tmp):
    st, fmt = ffprobe(a.anim)
    if st["codec_name"] != "gif" or int(st["nb_read_frames"]) != a.frames:
        fail("ffprobe: %s, %s frames" % (st["codec_name"], st["nb_read_frames"]))
    if (st["width"], st["height"]) != src[0].size:
        fail("ffprobe: size %dx%d" % (st["width"], st["height"]))
    im = Image.open(a.anim)
    if im.n_frames != a.frames:
        fail("Pillow: %d frames" % im.n_frames)
    if im.info.get("loop") != 0:
        fail("Pillow: loop %s, expected 0 (forever)" % im.info.get("loop"))
    cs = [rnd(i * 100 / a.fps) for i in range(a.frames + 1)]
    want = [(cs[i + 1] - cs[i]) * 10 for i in range(a.frames)]
    durs, worst, wrong_alpha = [], 99.0, 0
    for i in range(a.frames):
        im.seek(i)
        durs.append(im.info.get("duration"))
        got = im.convert("RGBA")
        ga = got.getchannel("A").tobytes()
        sa = src[i].getchannel("A").tobytes()
        wrong_alpha += sum(1 for x, y in zip(ga, sa) if (x >= 128) != (y >= 128))
        opaque = [x >= 128 for x in sa]
        worst = min(worst, psnr(got.convert("RGB"), src[i].convert("RGB"), opaque))
    if durs != want:
        fail("gif: durations %s ms, expected %s" % (durs, want))
    if wrong_alpha:
        fail("gif: %d pixels transparent where the PNG is not, or opaque where "
             "it is transparent" % wrong_alpha)
    note("gif: loop 0, durations %s ms, transparency matches, colour min %.2f dB"
         % (durs, worst))
    if worst < a.min_psnr:
        fail("gif: PSNR %.2f dB under %.1f" % (worst, a.min_psnr))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("format", choices=["webp", "mp4", "webm", "gif"])
    ap.add_argument("anim")
    ap.add_argument("framedir")
    ap.add_argument("--frames", type=int, required=True)
    ap.add_argument("--fps", type=float, required=True)
    ap.add_argument("--first", type=int, default=0)
    ap.add_argument("--background", default="ffffff")
    ap.add_argument("--min-psnr", type=float, default=30.0)
    ap.add_argument("--max-psnr", type=float, default=None)
    a = ap.parse_args()
    src = frames(a)
    with tempfile.TemporaryDirectory() as tmp:
        {"webp": lambda: check_webp(a, src),
         "mp4": lambda: check_mp4(a, src, tmp),
         "webm": lambda: check_webm(a, src, tmp),
         "gif": lambda: check_gif(a, src, tmp)}[a.format]()
    print("OK")


main()
