#!/usr/bin/env python3
"""OpenEXR uploads that cost far more than they weigh (issue 23, findings 1
and 10), against a real litblitd:

- A 1 MB file whose one 2048x2048 tile of 64 float channels inflates to
  1 GiB of zeros, and an 8 MB one whose 4096x4096 tile of 128 channels
  inflates to 8 GiB: both refused (4xx) with a message naming the tile,
  its channels and the 64 MiB cap, before anything is allocated; a tile
  of 64 MiB itself (4 float channels) is stored.
- A file OpenImageIO wrote with 5 MB after its last chunk, and one with a
  20 MB "comments" attribute: refused, naming the trailing bytes and the
  attribute; the same file without them is stored.
- 1025 channels: refused naming the count and the limit.

Meanwhile GET /healthz answers every time (a hang detector: each within 10
s x LB_TEST_SLOW), and the daemon's peak resident size (VmHWM) stays under
300 MB; before the limits per chunk it reached ~2.1 GB on the first bomb
and tried to allocate 16 GiB on the second. The daemon runs under an
address-space limit of 6 GiB (not under a wrapper such as valgrind) so
that code without the limits fails the test instead of swapping the
machine. The bombs are written here byte by byte (ZIP chunks of zeros:
deflate blocks repeated, made in well under a second); the honest file by
OpenImageIO (python3-openimageio; those checks are skipped without it).
"""

import os
import resource
import struct
import sys
import threading
import time
import zlib

sys.dont_write_bytecode = True
HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import lbtest as lt  # noqa: E402
R = lt.Report()

RSS_BOUND = 300 << 20
AS_LIMIT = 6 << 30


def attr(name, typ, value):
    return name.encode() + b"\0" + typ.encode() + b"\0" + \
        struct.pack("<i", len(value)) + value


def zeros_zlib(n):
    """A zlib stream that inflates to n zero bytes (n a multiple of 64
    MiB): one segment deflated up to a full flush (which resets the
    dictionary, so every segment's output is the same bytes), repeated."""
    seg = 64 << 20
    assert n % seg == 0
    c = zlib.compressobj(9, zlib.DEFLATED, -15)
    block = c.compress(bytes(seg)) + c.flush(zlib.Z_FULL_FLUSH)
    tail = c.flush(zlib.Z_FINISH)
    adler = ((n % 65521) << 16) | 1     # adler32 of n zero bytes
    return b"\x78\x9c" + block * (n // seg) + tail + struct.pack(">I", adler)


def exr(w, h, names, ptype, chunks, tile=None, comp=0, extra=b""):
    """An OpenEXR file: one part, w x h, channels `names` (sorted) of
    pixel type ptype (1 half, 2 float), compression comp (0 none, 3 ZIP),
    tiled (tile = (tw, th)) or scanline (one line a chunk when comp is 0),
    its chunks' payloads as given, in order."""
    chl = b"".join(n.encode() + b"\0" + struct.pack("<iB3xii", ptype, 0, 1, 1)
                   for n in sorted(names)) + b"\0"
    box = struct.pack("<iiii", 0, 0, w - 1, h - 1)
    head = attr("channels", "chlist", chl) + \
        attr("compression", "compression", bytes([comp])) + \
        attr("dataWindow", "box2i", box) + \
        attr("displayWindow", "box2i", box) + \
        attr("lineOrder", "lineOrder", b"\0") + \
        attr("pixelAspectRatio", "float", struct.pack("<f", 1)) + \
        attr("screenWindowCenter", "v2f", struct.pack("<ff", 0, 0)) + \
        attr("screenWindowWidth", "float", struct.pack("<f", 1)) + extra
    version = 2 | (0x200 if tile else 0)
    if tile:
        head += attr("tiles", "tiledesc", struct.pack("<IIB", tile[0],
                                                         tile[1], 0))
    out = b"\x76\x2f\x31\x01" + struct.pack("<I", version) + head + b"\0"
    off = len(out) + 8 * len(chunks)
    table, body = b"", b""
    for i, data in enumerate(chunks):
        if tile:
            tx = i % ((w + tile[0] - 1) // tile[0])
            ty = i // ((w + tile[0] - 1) // tile[0])
            ch = struct.pack("<iiiii", tx, ty, 0, 0, len(data)) + data
        else:
            ch = struct.pack("<ii", i, len(data)) + data
        table += struct.pack("<Q", off + len(body))
        body += ch
    return out + table + body


def channel_names(n):
    return ["B", "G", "R"] + ["c%04d" % i for i in range(3, n)]


def tile_bomb(side, nch):
    """One side x side tile of nch float channels, ZIP, all zeros."""
    return exr(side, side, channel_names(nch), 2,
               [zeros_zlib(side * side * nch * 4)], tile=(side, side), comp=3)


class Health:
    """GET /healthz in a loop on its own thread while uploads run."""

    def __init__(self, d):
        self.d = d
        self.stop = threading.Event()
        self.polls = 0
        self.bad = []
        self.slowest = 0.0
        self.t = threading.Thread(target=self.run, daemon=True)
        self.t.start()

    def run(self):
        while not self.stop.is_set():
            t0 = time.monotonic()
            try:
                r = self.d.request("GET", "/healthz", timeout=10)
                if r.status != 200:
                    self.bad.append(r.status)
            except OSError as e:
                self.bad.append(str(e))
            self.slowest = max(self.slowest, time.monotonic() - t0)
            self.polls += 1
            self.stop.wait(0.05)

    def finish(self):
        self.stop.set()
        self.t.join(30 * lt.SLOW)


def vm_hwm(pid):
    with open("/proc/%d/status" % pid) as f:
        for line in f:
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) * 1024
    return None


def refused(d, what, data, want, code=None):
    """Upload data; a 4xx whose message holds every string of want (and
    whose error code is `code`, when given)."""
    t0 = time.monotonic()
    r = d.upload(data)
    e = r.error() or {}
    msg = e.get("message", "")
    lt.note("%s (%d bytes): HTTP %d %s %s in %.1f s" % (
        what, len(data), r.status, e.get("code"), msg, time.monotonic() - t0))
    R.check(400 <= r.status < 500 and all(w in msg for w in want) and
            (code is None or e.get("code") == code),
            "%s: refused (4xx%s) naming %s" % (
                what, " " + code if code else "", ", ".join(want)), r)


def bombs(d):
    t0 = time.monotonic()
    b1 = tile_bomb(2048, 64)
    lt.note("1 GiB bomb: %d bytes, made in %.2f s" % (len(b1),
                                                      time.monotonic() - t0))
    R.check(len(b1) < 1200000, "the 1 GiB bomb is about 1 MB", len(b1))
    refused(d, "a 2048^2 tile of 64 float channels (1 GiB)", b1,
            ["tile of 2048x2048 pixels and 64 channels",
             "1073741824 bytes", "64 MiB"])
    del b1
    # at the cap: a 2048^2 tile of 4 float channels, 64 MiB, is stored
    # (its check holds ~130 MB at its peak: the chunk and the library's
    # scratch buffer, which the RSS bound below includes)
    r = d.upload(tile_bomb(2048, 4))
    R.check(r.status in (200, 201), "a 2048^2 tile of 4 float channels "
            "(64 MiB, the cap) is stored", r)
    b2 = tile_bomb(4096, 128)
    R.check(len(b2) < 9000000, "the 8 GiB bomb is about 8 MB", len(b2))
    refused(d, "a 4096^2 tile of 128 float channels (8 GiB)", b2,
            ["tile of 4096x4096 pixels and 128 channels", "64 MiB"])


def channels(d):
    n, w, h = 1025, 4, 4
    # uncompressed scanlines: per line, each channel's w halves
    lines = [bytes(n * w * 2) for _ in range(h)]
    refused(d, "1025 channels", exr(w, h, channel_names(n), 1, lines),
            ["1025 channels", "1024"], code="exr_too_large")


# Debian's python3 has python3-openimageio, another one on PATH may not
DEBIAN_PY = "/usr/bin/python3"
OIIO_WRITE = """
import sys
import numpy
import OpenImageIO as oiio
path, comments = sys.argv[1], int(sys.argv[2])
spec = oiio.ImageSpec(64, 64, 4, "half")
spec.attribute("compression", "zip")
if comments:
    spec.attribute("comments", "c" * comments)
out = oiio.ImageOutput.create(path)
px = numpy.zeros((64, 64, 4), dtype=numpy.float32)
px[:, :, 2] = px[:, :, 3] = 1       # normals facing the camera
if not out.open(path, spec) or not out.write_image(px) or not out.close():
    sys.exit("OpenImageIO: " + out.geterror())
"""


def oiio_file(path, comments=0):
    """A 64x64 half RGBA file written by OpenImageIO, with a comments
    attribute of that many bytes (0: none)."""
    lt.subprocess.run([DEBIAN_PY, "-c", OIIO_WRITE, path, str(comments)],
                      check=True, capture_output=True, timeout=120 * lt.SLOW)
    with open(path, "rb") as f:
        return f.read()


def hidden(d, tmp):
    if lt.subprocess.run([DEBIAN_PY, "-c", "import OpenImageIO, numpy"],
                         capture_output=True).returncode != 0:
        lt.note("skip: %s lacks OpenImageIO or numpy (python3-openimageio, "
                "python3-numpy): the trailing data and attribute checks"
                % DEBIAN_PY)
        return
    good = oiio_file(os.path.join(tmp, "good.exr"))
    r = d.upload(good)
    R.check(r.status in (200, 201), "OpenImageIO's 64x64 file is stored", r)
    refused(d, "OpenImageIO's file with 5 MB after its last chunk",
            good + b"x" * (5 << 20), ["5242880 bytes follow the last chunk"])
    big = oiio_file(os.path.join(tmp, "comments.exr"), 20 << 20)
    refused(d, "OpenImageIO's file with a 20 MB comments attribute", big,
            ['"comments"', "1048576"])


def body(exe, cli, tmp):
    d = lt.Daemon(exe, os.path.join(tmp, "state"), os.path.join(tmp, "d.log"))
    if not lt.WRAPPER:
        # inherited by the daemon: code without the caps fails malloc
        # (503) rather than taking 16 GiB of a shared machine
        resource.setrlimit(resource.RLIMIT_AS, (AS_LIMIT, AS_LIMIT))
    d.start()
    base = vm_hwm(d.proc.pid)
    lt.note("daemon VmHWM after start: %d KiB" % (base // 1024))
    h = Health(d)
    try:
        lt.section(R, "bombs", bombs, d)
        lt.section(R, "channels", channels, d)
        lt.section(R, "hidden data", hidden, d, tmp)
    finally:
        h.finish()
    R.check(d.alive(), "the daemon is still running")
    hwm = vm_hwm(d.proc.pid) if d.alive() else None
    lt.note("daemon VmHWM after the uploads: %s KiB" %
            (hwm // 1024 if hwm else "?"))
    R.check(hwm is not None and hwm < RSS_BOUND,
            "the daemon's peak RSS stays under %d MB" % (RSS_BOUND >> 20),
            "VmHWM %s bytes" % hwm)
    lt.note("/healthz: %d polls, slowest %.2f s" % (h.polls, h.slowest))
    R.check(h.polls > 0 and not h.bad,
            "GET /healthz answered 200 every time meanwhile", h.bad[:5])


if __name__ == "__main__":
    sys.exit(lt.run_test(R, "exrbombs", body))
