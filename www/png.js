// The PNG checks the daemon makes before it stores an upload (src/io/png.c,
// check_header), made here first so a wrong file is refused at once with
// the daemon's own words. The daemon checks again (and decodes the whole
// image); this only reads the 33-byte signature + IHDR. OpenEXR files are
// only recognised here (sniff): the daemon checks them (POST
// /api/v1/assets) and its answer gives their size.

const SIG = [0x89, 0x50, 0x4e, 0x47, 0x0d, 0x0a, 0x1a, 0x0a];
const EXR_MAGIC = [0x76, 0x2f, 0x31, 0x01]; // 20000630, little-endian
const HEADER_BYTES = 33;
const MAX_SIDE = 65535;        // LB_IMAGE_MAX_SIDE
const PNG_MAX = 0x7fffffff;    // PNG_UINT_31_MAX

const COLOR_NAMES = { 0: 'gray', 2: 'RGB', 3: 'palette', 4: 'gray+alpha', 6: 'RGBA' };

function channels(depth, ct) {
  switch (ct) {
    case 0: return [1, 2, 4, 8, 16].includes(depth) ? 1 : 0;
    case 3: return [1, 2, 4, 8].includes(depth) ? 3 : 0;
    case 4: return depth === 8 || depth === 16 ? 2 : 0;
    case 2: return depth === 8 || depth === 16 ? 3 : 0;
    case 6: return depth === 8 || depth === 16 ? 4 : 0;
    default: return 0;
  }
}

function be32(b, o) {
  return ((b[o] << 24) >>> 0) + (b[o + 1] << 16) + (b[o + 2] << 8) + b[o + 3];
}

// {width, height, channels, bitDepth, colorName} of a PNG's header bytes,
// or throws Error with the daemon's message.
export function parseHeader(bytes, maxPixels) {
  const len = bytes.length;
  if (len === 0) throw new Error('no PNG data (empty buffer)');
  for (let i = 0; i < Math.min(len, 8); i++)
    if (bytes[i] !== SIG[i]) throw new Error('not a PNG file (bad signature)');
  if (len < HEADER_BYTES)
    throw new Error(`truncated PNG data: ${len} bytes, the header alone needs ${HEADER_BYTES}`);
  if (be32(bytes, 8) !== 13 || String.fromCharCode(...bytes.slice(12, 16)) !== 'IHDR')
    throw new Error('corrupt PNG data: the first chunk is not a 13-byte IHDR');
  const w = be32(bytes, 16), h = be32(bytes, 20);
  const depth = bytes[24], ct = bytes[25];
  if (w === 0 || h === 0)
    throw new Error(`PNG ${w === 0 ? 'width' : 'height'} is 0 (${w}x${h}): an image needs at least one pixel`);
  if (w > PNG_MAX || h > PNG_MAX)
    throw new Error(`corrupt PNG data: size ${w}x${h} is over the PNG maximum of 2^31-1 per side`);
  const pixels = w * h;
  if (maxPixels > 0 && pixels > maxPixels)
    throw new Error(`PNG is ${w}x${h} = ${pixels} pixels, over the limit of ${maxPixels}`);
  if (w > MAX_SIDE || h > MAX_SIDE)
    throw new Error(`PNG is ${w}x${h}, over the largest side of ${MAX_SIDE}`);
  const ch = channels(depth, ct);
  const cname = COLOR_NAMES[ct] || 'unknown';
  if (ch === 0)
    throw new Error(`unsupported PNG: bit depth ${depth} with colour type ${ct} (${cname})`);
  if (bytes[26] !== 0 || bytes[27] !== 0 || bytes[28] > 1)
    throw new Error(`unsupported PNG: compression ${bytes[26]}, filter ${bytes[27]}, interlace ${bytes[28]} (expected 0, 0, 0 or 1)`);
  return { width: w, height: h, channels: ch, bitDepth: depth, colorName: cname };
}

const starts = (bytes, sig) => bytes.length >= sig.length && sig.every((b, i) => bytes[i] === b);

// What a file is by its first bytes, as the daemon sniffs it: "png",
// "exr" or "" (neither).
export async function sniff(file) {
  const head = new Uint8Array(await file.slice(0, 8).arrayBuffer());
  if (starts(head, EXR_MAGIC)) return 'exr';
  if (starts(head, SIG)) return 'png';
  return '';
}

// Check one File as the multipart handler would: part is "exemplar" or
// "normal"; exr: an OpenEXR file would be accepted here (the message for a
// file that is neither says so). Resolves to the header info; rejects with
// an Error whose message is the daemon's ("normal part (\"x.png\"): not a
// PNG file (bad signature)").
export async function checkFile(file, part, limits, exr) {
  const prefix = `${part} part ("${file.name.slice(0, 80)}"): `;
  const maxBytes = limits && limits.max_upload_bytes;
  if (maxBytes && file.size > maxBytes)
    throw new Error(`body is larger than the limit of ${maxBytes} bytes (max_upload_bytes)`);
  const head = new Uint8Array(await file.slice(0, HEADER_BYTES).arrayBuffer());
  if (starts(head, EXR_MAGIC))
    throw new Error(prefix + 'an OpenEXR file; ' + (part === 'exemplar'
      ? 'the exemplar is a painted lit sphere, a PNG (OpenEXR is for normal maps)'
      : 'this daemon takes PNG only'));
  try {
    return parseHeader(head, limits ? limits.max_pixels : 0);
  } catch (err) {
    if (exr && !starts(head, SIG)) throw new Error(prefix + 'neither a PNG nor an OpenEXR file (bad signature)');
    throw new Error(prefix + err.message);
  }
}

export function formatBytes(n) {
  if (n < 1024) return `${n} B`;
  if (n < 1024 * 1024) return `${(n / 1024).toFixed(n < 10240 ? 1 : 0)} KB`;
  return `${(n / (1024 * 1024)).toFixed(1)} MB`;
}

// "W × H · ..." of a PNG header (parseHeader) or an OpenEXR asset
// document ({format: "exr", width, height, channels, bitDepth}).
export function describe(info) {
  if (info.format === 'exr') {
    const depth = info.bitDepth === 16 ? 'half' : 'float';
    return `${info.width} × ${info.height} · OpenEXR, ${info.channels} channel${info.channels === 1 ? '' : 's'} (${depth})`;
  }
  return `${info.width} × ${info.height} · ${info.colorName} ${info.bitDepth}-bit`;
}
