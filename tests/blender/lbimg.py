"""Minimal readers for the images the Blender tests compare, in pure Python
(the standard library only: Debian's Blender has no numpy, and the tests
must not need pip packages).

read_exr(path) -> (width, height, {channel name: [floats, row-major, top row
first]}) for scanline OpenEXR files with NONE, RLE, ZIPS or ZIP compression
and HALF, FLOAT or UINT channels (what Blender writes with the codecs the
add-on picks); single part only.

read_png(path) -> (width, height, channels, bit_depth, [rows of ints]) for
non-interlaced 8/16-bit grey, grey+alpha, RGB and RGBA PNGs (what litblit
writes).
"""

import struct
import zlib

EXR_MAGIC = b"\x76\x2f\x31\x01"
_LINES = {0: 1, 1: 1, 2: 1, 3: 16}          # NONE, RLE, ZIPS, ZIP
_SIZE = {0: 4, 1: 2, 2: 4}                  # UINT, HALF, FLOAT
_FMT = {0: "I", 1: "e", 2: "f"}


def _cstr(b, i):
    j = b.index(b"\0", i)
    return b[i:j].decode("latin-1"), j + 1


def exr_header(data):
    """The header attributes of a single-part EXR as {name: (type, raw)},
    plus the offset just after the header."""
    if data[:4] != EXR_MAGIC:
        raise ValueError("not an OpenEXR file")
    ver = struct.unpack_from("<I", data, 4)[0]
    if ver & 0x200 or ver & 0x1000:
        raise ValueError("tiled or multi-part EXR: not supported here")
    i = 8
    attrs = {}
    while data[i] != 0:
        name, i = _cstr(data, i)
        typ, i = _cstr(data, i)
        size = struct.unpack_from("<i", data, i)[0]
        i += 4
        attrs[name] = (typ, data[i:i + size])
        i += size
    return attrs, i + 1


def exr_channels(raw):
    """[(name, pixel type, xs, ys)] of a chlist attribute."""
    out = []
    i = 0
    while raw[i] != 0:
        name, i = _cstr(raw, i)
        ptype, _lin, xs, ys = struct.unpack_from("<iB3xii", raw, i)
        i += 16
        out.append((name, ptype, xs, ys))
    return out


def _unpredict(buf):
    t = bytearray(buf)
    for k in range(1, len(t)):
        t[k] = (t[k - 1] + t[k] - 128) & 0xFF
    n = len(t)
    half = (n + 1) // 2
    out = bytearray(n)
    out[0::2] = t[:half]
    out[1::2] = t[half:]
    return bytes(out)


def _unrle(buf):
    out = bytearray()
    i = 0
    while i < len(buf):
        c = struct.unpack_from("b", buf, i)[0]
        i += 1
        if c < 0:
            out += buf[i:i - c]
            i -= c
        else:
            out += bytes([buf[i]]) * (c + 1)
            i += 1
    return bytes(out)


def read_exr(path):
    with open(path, "rb") as f:
        data = f.read()
    attrs, i = exr_header(data)
    chans = exr_channels(attrs["channels"][1])
    comp = attrs["compression"][1][0]
    if comp not in _LINES:
        raise ValueError("%s: compression %d not supported by this reader"
                         % (path, comp))
    x0, y0, x1, y1 = struct.unpack("<iiii", attrs["dataWindow"][1])
    w, h = x1 - x0 + 1, y1 - y0 + 1
    for c in chans:
        if c[2] != 1 or c[3] != 1:
            raise ValueError("%s: subsampled channel %s" % (path, c[0]))
    lines = _LINES[comp]
    nchunks = (h + lines - 1) // lines
    offsets = struct.unpack_from("<%dQ" % nchunks, data, i)
    px = {c[0]: [0.0] * (w * h) for c in chans}
    rowbytes = sum(_SIZE[c[1]] for c in chans) * w
    for off in offsets:
        y, size = struct.unpack_from("<ii", data, off)
        blk = data[off + 8:off + 8 + size]
        nl = min(lines, y1 - y + 1)
        want = rowbytes * nl
        if comp != 0 and len(blk) < want:
            if comp == 1:
                blk = _unpredict(_unrle(blk))
            else:
                blk = _unpredict(zlib.decompress(blk))
        if len(blk) != want:
            raise ValueError("%s: chunk at y=%d decodes to %d bytes, not %d"
                             % (path, y, len(blk), want))
        p = 0
        for ln in range(nl):
            row = (y - y0 + ln) * w
            for name, ptype, _xs, _ys in chans:
                n = _SIZE[ptype] * w
                vals = struct.unpack_from("<%d%s" % (w, _FMT[ptype]), blk, p)
                p += n
                px[name][row:row + w] = vals
    return w, h, px


def _paeth(a, b, c):
    p = a + b - c
    pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
    if pa <= pb and pa <= pc:
        return a
    return b if pb <= pc else c


def read_png(path):
    with open(path, "rb") as f:
        data = f.read()
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        raise ValueError("%s: not a PNG" % path)
    i = 8
    idat = bytearray()
    w = h = depth = ctype = None
    while i < len(data):
        n, typ = struct.unpack_from(">I4s", data, i)
        body = data[i + 8:i + 8 + n]
        i += 12 + n
        if typ == b"IHDR":
            w, h, depth, ctype, _c, _f, inter = struct.unpack(">IIBBBBB", body)
            if inter:
                raise ValueError("%s: interlaced PNG" % path)
        elif typ == b"IDAT":
            idat += body
        elif typ == b"IEND":
            break
    ch = {0: 1, 2: 3, 4: 2, 6: 4}.get(ctype)
    if ch is None or depth not in (8, 16):
        raise ValueError("%s: colour type %s depth %s not supported"
                         % (path, ctype, depth))
    bps = depth // 8
    bpp = ch * bps
    stride = w * bpp
    raw = zlib.decompress(bytes(idat))
    prev = bytearray(stride)
    rows = []
    p = 0
    for _y in range(h):
        ft = raw[p]
        line = bytearray(raw[p + 1:p + 1 + stride])
        p += 1 + stride
        if ft == 1:
            for k in range(bpp, stride):
                line[k] = (line[k] + line[k - bpp]) & 0xFF
        elif ft == 2:
            for k in range(stride):
                line[k] = (line[k] + prev[k]) & 0xFF
        elif ft == 3:
            for k in range(stride):
                a = line[k - bpp] if k >= bpp else 0
                line[k] = (line[k] + ((a + prev[k]) >> 1)) & 0xFF
        elif ft == 4:
            for k in range(stride):
                a = line[k - bpp] if k >= bpp else 0
                c = prev[k - bpp] if k >= bpp else 0
                line[k] = (line[k] + _paeth(a, prev[k], c)) & 0xFF
        elif ft != 0:
            raise ValueError("%s: bad filter %d" % (path, ft))
        if bps == 2:
            rows.append(list(struct.unpack(">%dH" % (w * ch), bytes(line))))
        else:
            rows.append(list(line))
        prev = line
    return w, h, ch, depth, rows
