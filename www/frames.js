// One way of counting frames everywhere on the page: from 0, as the
// daemon's files (frame_0000.png), its URLs (frames/0.png), the keyframes
// and the API do. The live preview, the player, the thumbnails and the
// downloads' names all come from here.

export const FIRST_FRAME = 0;

const pad4 = (n) => String(n).padStart(4, '0');

// "frame 3 of 0–31": the frame shown and the job's range.
export function frameLabel(n, total) {
  const last = FIRST_FRAME + Math.max(1, total) - 1;
  return `frame ${FIRST_FRAME + n} of ${FIRST_FRAME}–${last}`;
}

// "frame 3": a frame on its own (alt texts, buttons).
export function frameName(n) {
  return `frame ${FIRST_FRAME + n}`;
}

// A frame's download name: frame_0003.png, base_0003.png; the names the
// daemon's zip gives its entries.
export function frameFile(layer, n) {
  return `${layer === 'final' ? 'frame' : layer}_${pad4(FIRST_FRAME + n)}.png`;
}
