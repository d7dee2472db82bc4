// The light gizmo of the Lighting card: a small lit sphere (the exemplar
// itself, clipped to its disc, or a plain shaded disc) that shows where the
// painting's highlight sits on the character's normals: at the sweep's
// start (S), its end (E), the frame on the live preview's scrub bar and
// along the whole sweep (an arc through the frames), or at each keyframe.
//
// The math is the renderer's (src/core/lighting.c): a frame rotates each
// normal n of the character by R = Ry(φ)·Rx(θ) and reads the exemplar at
// R·n, where a lit sphere shows normal (x, y, sqrt(1 - x² - y²)) at pixel
// ((x + 1) W / 2, (1 - y) H / 2) (lb_litsphere_uv). The painting's
// highlight, at exemplar normal h (the brightest spot of its blurred
// luminance), lands on the character where R·n = h: n = Rᵀ·h, drawn at
// disc position (n.x, -n.y); behind the sphere (n.z < 0) hollow, on the
// rim. Dragging a dot solves θ and φ so that Rᵀ·h is under the pointer.

const $ = (id) => document.getElementById(id);
const RAD = Math.PI / 180;
const DEG = 180 / Math.PI;
const SIZE = 160; // CSS px
const PAD = 14; // room for the labels and the rim dots
const HIT = 13; // CSS px: how near a dot a pointer grabs it
const MAX_ARC = 240; // samples of the arc at most

const COLORS = {
  start: '#23804a',
  end: '#c0332b',
  current: '#ffd666',
  key: '#3554d1',
  arc: 'rgba(255, 214, 102, 0.95)',
  arcShadow: 'rgba(27, 33, 48, 0.55)',
};

// R = Ry(φ)·Rx(θ), row-major (lb_rotation)
export function rotation(thetaDeg, phiDeg) {
  const t = thetaDeg * RAD, p = phiDeg * RAD;
  const ct = Math.cos(t), st = Math.sin(t), cp = Math.cos(p), sp = Math.sin(p);
  return [cp, sp * st, sp * ct, 0, ct, -st, -sp, cp * st, cp * ct];
}

// Rᵀ·h: the character's normal the highlight h lands on.
export function highlightNormal(thetaDeg, phiDeg, h) {
  const R = rotation(thetaDeg, phiDeg);
  return [
    R[0] * h[0] + R[3] * h[1] + R[6] * h[2],
    R[1] * h[0] + R[4] * h[1] + R[7] * h[2],
    R[2] * h[0] + R[5] * h[1] + R[8] * h[2],
  ];
}

// lb_interpolate: keyframe times t, values v, at x; how 'linear' or
// 'spline' (Catmull-Rom, zero tangents at the ends).
export function interpolate(t, v, x, how) {
  const n = t.length;
  if (n <= 0) return 0;
  if (n === 1 || x <= t[0]) return v[0];
  if (x >= t[n - 1]) return v[n - 1];
  let i = 0;
  while (i + 1 < n && !(x < t[i + 1])) i++;
  const h = t[i + 1] - t[i];
  const s = (x - t[i]) / h;
  if (how === 'linear') return v[i] + s * (v[i + 1] - v[i]);
  const m0 = i > 0 ? (v[i + 1] - v[i - 1]) / (t[i + 1] - t[i - 1]) : 0;
  const m1 = i + 2 < n ? (v[i + 2] - v[i]) / (t[i + 2] - t[i]) : 0;
  const s2 = s * s, s3 = s2 * s;
  return (2 * s3 - 3 * s2 + 1) * v[i] + (s3 - 2 * s2 + s) * h * m0 +
    (-2 * s3 + 3 * s2) * v[i + 1] + (s3 - s2) * h * m1;
}

// lb_frame_angles: [θ, φ] of frame f. light: {keys: [{frame, theta, phi}]
// in increasing frame order (the daemon takes no other), how, theta: [a,
// b], phi: [a, b]}; frames: the job's (the form sets no shot).
export function frameAngles(light, frames, f) {
  const k = light.keys;
  if (k.length) {
    const t = k.map((q) => q.frame);
    return [interpolate(t, k.map((q) => q.theta), f, light.how),
      interpolate(t, k.map((q) => q.phi), f, light.how)];
  }
  if (frames <= 1) return [light.theta[0], light.phi[0]];
  const s = f / (frames - 1);
  return [light.theta[0] + s * (light.theta[1] - light.theta[0]),
    light.phi[0] + s * (light.phi[1] - light.phi[0])];
}

// θ, φ (degrees) with Rᵀ·h = n, nearest (θ0, φ0). Where no rotation
// reaches n (|n.x| > sqrt(1 - h.y²)), the nearest that does.
export function solveAngles(n, h, theta0, phi0) {
  // the y row of R·n = h: ct·n.y - st·n.z = A cos(θ + δ) = h.y
  const A = Math.hypot(n[1], n[2]);
  const d = Math.atan2(n[2], n[1]);
  const c = A > 1e-9 ? Math.max(-1, Math.min(1, h[1] / A)) : 1;
  const a = Math.acos(c);
  const near = (x, ref) => x + 360 * Math.round((ref - x) / 360);
  let theta = theta0;
  if (A > 1e-9) {
    const t1 = near((a - d) * DEG, theta0), t2 = near((-a - d) * DEG, theta0);
    theta = Math.abs(t1 - theta0) <= Math.abs(t2 - theta0) ? t1 : t2;
  }
  // Rx(θ)·n, then Ry(φ) turns (x', z') onto (h.x, h.z)
  const t = theta * RAD;
  const x1 = n[0], z1 = Math.sin(t) * n[1] + Math.cos(t) * n[2];
  const phi = near((Math.atan2(h[0], h[2]) - Math.atan2(x1, z1)) * DEG, phi0);
  return [theta, phi];
}

const round1 = (v) => Math.round(v * 10) / 10;
const fmt = (v) => String(round1(v) + 0); // no "-0"

export class LightGizmo {
  // form: the page's JobForm; inputs: its Inputs; onChange(): after the
  // gizmo wrote a field (an input event is dispatched as well)
  constructor(form, inputs) {
    this.form = form;
    this.inputs = inputs;
    this.canvas = $('gizmo');
    this.legend = $('gizmo-legend');
    this.scrub = $('live-frame');
    this.h = [0, 0, 1];
    this.picture = null; // ImageBitmap of the exemplar
    this.exemplar = undefined; // the File the picture and h are of
    this.loading = null;
    this.selected = 'start'; // the dot the arrow keys move
    this.drag = null;
    this.shown = []; // the dots as drawn: {name, label, x, y, theta, phi, front, index}
    this.ctx = this.canvas.getContext('2d');
    this.bind();
    this.update();
  }

  // ---- what the form says --------------------------------------------

  angle(id) {
    try {
      const v = this.form.number(id);
      return Number.isFinite(v) ? v : 0;
    } catch (_) {
      return 0;
    }
  }

  frames() {
    try {
      const f = this.form.number('frames');
      return Number.isInteger(f) && f > 0 ? f : 1;
    } catch (_) {
      return 1;
    }
  }

  // The light as the form stands; keys: [] when there are none (or when
  // they do not read: then the sweep, and the keyframes' error is the
  // form's to show).
  light() {
    let keys = [];
    try {
      keys = this.form.keyframes().map((k, line) => ({ ...k, line }));
    } catch (_) {
      keys = [];
    }
    // by frame (lines out of order are the daemon's to refuse; meanwhile
    // the dots and the arc show them in order)
    const sorted = keys.map((k, i) => ({ ...k, index: i })).sort((a, b) => a.frame - b.frame || a.index - b.index);
    return {
      keys: sorted,
      how: $('interpolation').value === 'linear' ? 'linear' : 'spline',
      theta: [this.angle('theta-start'), this.angle('theta-end')],
      phi: [this.angle('phi-start'), this.angle('phi-end')],
    };
  }

  currentFrame(frames) {
    return Math.max(0, Math.min(Number(this.scrub.value) || 0, frames - 1));
  }

  // ---- the exemplar's highlight -----------------------------------------

  // Redraw, first reading a newly chosen exemplar.
  update() {
    const file = this.inputs.exemplar || null;
    const own = !!(this.inputs.exemplarNormalsId && this.inputs.exemplarNormalsId());
    const key = file && !own ? file : null;
    if (key !== this.exemplar) {
      this.exemplar = key;
      this.picture = null;
      this.h = [0, 0, 1];
      if (key) {
        const p = this.loading = this.readExemplar(key).then((r) => {
          if (this.loading !== p) return;
          this.loading = null;
          this.picture = r.picture;
          this.h = r.h;
          this.draw();
        }, () => {
          if (this.loading === p) this.loading = null;
        });
      } else {
        this.loading = null;
      }
    }
    this.draw();
  }

  // The picture and h of an exemplar file: h the normal of the brightest
  // spot of its luminance, blurred, inside the disc.
  async readExemplar(file) {
    const picture = await createImageBitmap(file);
    const N = 96;
    const c = document.createElement('canvas');
    c.width = N;
    c.height = N;
    const g = c.getContext('2d', { willReadFrequently: true });
    g.drawImage(picture, 0, 0, N, N);
    const px = g.getImageData(0, 0, N, N).data;
    const lum = new Float32Array(N * N);
    for (let i = 0; i < N * N; i++) {
      const a = px[i * 4 + 3] / 255;
      lum[i] = a * (0.2126 * px[i * 4] + 0.7152 * px[i * 4 + 1] + 0.0722 * px[i * 4 + 2]);
    }
    // a box blur of radius 3, twice (about a Gaussian of 3.5 px in 96)
    // one pass along x (dx 1) or y (dy 1), the edges averaging what is in
    const pass = (src, dx, dy) => {
      const R = 3, out = new Float32Array(N * N);
      for (let y = 0; y < N; y++)
        for (let x = 0; x < N; x++) {
          let s = 0, n = 0;
          for (let k = -R; k <= R; k++) {
            const xx = x + k * dx, yy = y + k * dy;
            if (xx >= 0 && xx < N && yy >= 0 && yy < N) { s += src[yy * N + xx]; n++; }
          }
          out[y * N + x] = s / n;
        }
      return out;
    };
    const blur = (src) => pass(pass(src, 1, 0), 0, 1);
    const b = blur(blur(lum));
    let best = -1, bx = 0, by = 0;
    for (let j = 0; j < N; j++)
      for (let i = 0; i < N; i++) {
        // lb_guide_sphere's normal of the pixel: x right, y up
        const x = ((i + 0.5) / N) * 2 - 1, y = 1 - ((j + 0.5) / N) * 2;
        if (x * x + y * y >= 0.96) continue; // the rim's fill is not the painting
        if (b[j * N + i] > best) {
          best = b[j * N + i];
          bx = x;
          by = y;
        }
      }
    const h = best > 0 ? [bx, by, Math.sqrt(Math.max(0, 1 - bx * bx - by * by))] : [0, 0, 1];
    return { picture, h };
  }

  // ---- geometry ----------------------------------------------------------

  get radius() {
    return SIZE / 2 - PAD;
  }

  // CSS px of a normal on the canvas: {x, y, front}; behind the sphere on
  // the rim
  place(n) {
    const r = this.radius, c = SIZE / 2;
    let x = n[0], y = n[1];
    const front = n[2] >= 0;
    if (!front) {
      const l = Math.hypot(x, y);
      if (l > 1e-9) {
        x /= l;
        y /= l;
      } else {
        x = 0; y = 1;
      }
    }
    return { x: c + x * r, y: c - y * r, front };
  }

  // The normal under a CSS-px point: in the disc facing the viewer, outside
  // it on the rim.
  normalAt(px, py) {
    const r = this.radius, c = SIZE / 2;
    let x = (px - c) / r, y = (c - py) / r;
    const l = Math.hypot(x, y);
    if (l >= 1) {
      x /= l;
      y /= l;
      return [x, y, 0];
    }
    return [x, y, Math.sqrt(1 - l * l)];
  }

  // ---- the dots ----------------------------------------------------------

  // What the gizmo shows: [{name: 'start'|'end'|'current'|'key', x, y (CSS
  // px from the canvas's top left), theta, phi, front, frame, line (a
  // keyframe's line of #keyframes, counting lines that say something)}].
  dots() {
    return this.shown.map((d) => ({ ...d }));
  }

  compute() {
    const light = this.light();
    const frames = this.frames();
    const dots = [];
    const add = (name, label, theta, phi, extra) => {
      const p = this.place(highlightNormal(theta, phi, this.h));
      dots.push({ name, label, x: p.x, y: p.y, theta, phi, front: p.front, ...extra });
    };
    if (light.keys.length) {
      for (const k of light.keys) add('key', String(k.frame), k.theta, k.phi, { frame: k.frame, line: k.index });
    } else {
      add('start', 'S', light.theta[0], light.phi[0], { frame: 0 });
      add('end', 'E', light.theta[1], light.phi[1], { frame: frames - 1 });
    }
    const f = this.currentFrame(frames);
    const [ct, cp] = frameAngles(light, frames, f);
    add('current', '', ct, cp, { frame: f });
    // the arc: every frame, or evenly spread samples of them
    const arc = [];
    const n = Math.min(frames, MAX_ARC);
    for (let i = 0; i < n; i++) {
      const fr = n > 1 ? Math.round((i * (frames - 1)) / (n - 1)) : 0;
      const [t, p] = frameAngles(light, frames, fr);
      arc.push(this.place(highlightNormal(t, p, this.h)));
    }
    return { light, frames, dots, arc, current: f };
  }

  // ---- drawing -----------------------------------------------------------

  draw() {
    const cv = this.canvas;
    const dpr = window.devicePixelRatio || 1;
    const w = Math.round(SIZE * dpr);
    if (cv.width !== w || cv.height !== w) {
      cv.width = w;
      cv.height = w;
    }
    const g = this.ctx;
    g.setTransform(dpr, 0, 0, dpr, 0, 0);
    g.clearRect(0, 0, SIZE, SIZE);
    const c = SIZE / 2, r = this.radius;
    const state = this.compute();

    // the sphere
    g.save();
    g.beginPath();
    g.arc(c, c, r, 0, 2 * Math.PI);
    g.closePath();
    g.fillStyle = '#20273a';
    g.fill();
    g.clip();
    if (this.picture) {
      g.drawImage(this.picture, c - r, c - r, 2 * r, 2 * r);
      // dimmed a little so that the dots and the arc stand out
      g.fillStyle = 'rgba(16, 20, 32, 0.28)';
      g.fillRect(c - r, c - r, 2 * r, 2 * r);
    } else {
      // lit from the front: the highlight h = (0, 0, 1) at the centre
      const grad = g.createRadialGradient(c - r * 0.05, c - r * 0.05, r * 0.05, c, c, r);
      grad.addColorStop(0, '#9aa6c4');
      grad.addColorStop(0.7, '#5a6583');
      grad.addColorStop(1, '#2b3348');
      g.fillStyle = grad;
      g.fillRect(c - r, c - r, 2 * r, 2 * r);
    }
    // a faint grid: the equator and the meridian
    g.strokeStyle = 'rgba(255, 255, 255, 0.18)';
    g.lineWidth = 1;
    g.beginPath();
    g.moveTo(c - r, c); g.lineTo(c + r, c);
    g.moveTo(c, c - r); g.lineTo(c, c + r);
    g.stroke();
    g.restore();
    g.strokeStyle = 'rgba(27, 33, 48, 0.55)';
    g.lineWidth = 1;
    g.beginPath();
    g.arc(c, c, r, 0, 2 * Math.PI);
    g.stroke();

    // the arc: solid in front, dashed where it runs behind (on the rim)
    const arc = state.arc;
    for (const pass of ['shadow', 'line']) {
      g.lineCap = 'round';
      g.lineJoin = 'round';
      for (let i = 1; i < arc.length; i++) {
        const a = arc[i - 1], b = arc[i];
        g.beginPath();
        g.moveTo(a.x, a.y);
        g.lineTo(b.x, b.y);
        g.setLineDash(a.front && b.front ? [] : [3, 3]);
        g.strokeStyle = pass === 'shadow' ? COLORS.arcShadow : COLORS.arc;
        g.lineWidth = pass === 'shadow' ? 4.5 : 2.2;
        g.stroke();
      }
    }
    g.setLineDash([]);

    // the dots, the current frame's first: its ring shows around an end
    // or a keyframe it sits on
    const order = [...state.dots].sort((a, b) => (b.name === 'current') - (a.name === 'current'));
    for (const d of order) this.drawDot(d);
    this.shown = state.dots;
    this.describe(state);
  }

  drawDot(d) {
    const g = this.ctx;
    const sel = this.focused && this.isSelected(d);
    const color = COLORS[d.name];
    const rad = d.name === 'current' ? 4.5 : 7;
    if (d.name === 'current') {
      // a halo: visible around an end or a keyframe dot drawn over it
      g.beginPath();
      g.arc(d.x, d.y, 10.5, 0, 2 * Math.PI);
      g.lineWidth = 3.5;
      g.strokeStyle = 'rgba(27, 33, 48, 0.6)';
      g.stroke();
      g.lineWidth = 2;
      g.strokeStyle = COLORS.current;
      g.setLineDash(d.front ? [] : [3, 2]);
      g.stroke();
      g.setLineDash([]);
    }
    g.beginPath();
    g.arc(d.x, d.y, rad, 0, 2 * Math.PI);
    if (d.front) {
      g.fillStyle = color;
      g.fill();
      g.lineWidth = 1.5;
      g.strokeStyle = d.name === 'current' ? '#1b2130' : '#ffffff';
      g.stroke();
    } else {
      // behind the sphere: hollow (a dashed ring), on the rim
      g.fillStyle = 'rgba(255, 255, 255, 0.85)';
      g.fill();
      g.lineWidth = 2;
      g.strokeStyle = d.name === 'current' ? '#1b2130' : color;
      g.setLineDash([2.5, 1.8]);
      g.stroke();
      g.setLineDash([]);
    }
    if (sel) {
      g.beginPath();
      g.arc(d.x, d.y, rad + 3.5, 0, 2 * Math.PI);
      g.lineWidth = 2;
      g.strokeStyle = '#3554d1';
      g.stroke();
    }
    if (d.label) {
      g.font = `bold ${d.label.length > 2 ? 7 : 9}px system-ui, sans-serif`;
      g.textAlign = 'center';
      g.textBaseline = 'middle';
      g.fillStyle = d.front ? '#ffffff' : color;
      g.fillText(d.label, d.x, d.y + 0.5);
    }
  }

  // The legend and the canvas's label: the angles in words.
  describe(state) {
    const say = (d) => `θ ${fmt(d.theta)}°, φ ${fmt(d.phi)}°${d.front ? '' : ' (behind the sphere)'}`;
    const cur = state.dots.find((d) => d.name === 'current');
    const parts = [];
    if (state.light.keys.length) {
      parts.push(`${state.light.keys.length} keyframe${state.light.keys.length === 1 ? '' : 's'}, ${state.light.how}`);
    } else {
      const s = state.dots.find((d) => d.name === 'start'), e = state.dots.find((d) => d.name === 'end');
      parts.push(`start ${say(s)}`, `end ${say(e)}`);
    }
    parts.push(`frame ${state.current}: ${say(cur)}`);
    const keys = state.light.keys.length ? 'Arrow keys move the keyframe dragged last (at first the first one)'
      : 'Arrow keys move the start (Shift: the end)';
    this.canvas.setAttribute('aria-label', `Light gizmo: where the painting's highlight falls on the character. ${parts.join('; ')}. Drag a dot to move the light. ${keys}.`);
    if (this.legend) {
      const where = this.picture ? 'The sphere shows the exemplar.'
        : this.exemplar === null && this.inputs.exemplar ? 'A plain sphere: the exemplar has its own normal map.'
          : 'No exemplar yet: a plain sphere lit from the front.';
      this.legend.querySelector('.gizmo-now').textContent = `frame ${state.current}: ${say(cur)}`;
      this.legend.querySelector('.gizmo-src').textContent = where;
      const keyed = state.light.keys.length > 0;
      for (const li of this.legend.querySelectorAll('[data-when]')) li.hidden = (li.dataset.when === 'keys') !== keyed;
      this.legend.querySelector('.gizmo-keyhint').textContent = keyed ? 'Arrow keys: the keyframe dragged last (1°).'
        : 'Arrow keys: the start (or the dot dragged last), Shift: the end (1°).';
    }
  }

  // ---- pointer and keys -----------------------------------------------------

  isSelected(d) {
    if (d.name === 'key') return this.selected === `key:${d.line}`;
    return d.name === this.selected;
  }

  point(ev) {
    const b = this.canvas.getBoundingClientRect();
    return [((ev.clientX - b.left) / Math.max(1, b.width)) * SIZE,
      ((ev.clientY - b.top) / Math.max(1, b.height)) * SIZE];
  }

  hit(x, y) {
    let best = null, bd = HIT;
    // the ends and keyframes before the current frame's dot, which often
    // sits on one of them (a drag places those 1:1)
    for (const d of this.shown) {
      const dist = Math.hypot(d.x - x, d.y - y) + (d.name === 'current' ? 4 : 0);
      if (dist < bd) {
        bd = dist;
        best = d;
      }
    }
    return best;
  }

  bind() {
    const cv = this.canvas;
    cv.addEventListener('pointerdown', (ev) => {
      if (ev.button !== 0) return;
      ev.preventDefault();
      cv.focus({ preventScroll: true });
      const [x, y] = this.point(ev);
      const d = this.hit(x, y);
      const light = this.light();
      const frames = this.frames();
      const f = this.currentFrame(frames);
      const [t0, p0] = frameAngles(light, frames, f);
      this.drag = {
        dot: d && d.name !== 'current' ? d : null,
        light, base: [t0, p0],
        // where the grab began: an offset drag moves the light by the
        // change of the solution under the pointer
        grab: this.solveAt(x, y, t0, p0),
      };
      if (this.drag.dot) this.selected = d.name === 'key' ? `key:${d.line}` : d.name;
      cv.setPointerCapture(ev.pointerId);
      cv.classList.add('dragging');
      this.draw();
    });
    cv.addEventListener('pointermove', (ev) => {
      if (!this.drag) return;
      const [x, y] = this.point(ev);
      this.dragTo(x, y);
    });
    const end = () => {
      if (!this.drag) return;
      this.drag = null;
      cv.classList.remove('dragging');
      this.draw();
    };
    cv.addEventListener('pointerup', end);
    cv.addEventListener('pointercancel', end);
    cv.addEventListener('lostpointercapture', end);
    cv.addEventListener('keydown', (ev) => this.key(ev));
    cv.addEventListener('focus', () => { this.focused = true; this.draw(); });
    cv.addEventListener('blur', () => { this.focused = false; this.draw(); });
  }

  solveAt(x, y, theta0, phi0) {
    return solveAngles(this.normalAt(x, y), this.h, theta0, phi0);
  }

  dragTo(x, y) {
    const dr = this.drag;
    if (dr.dot) {
      const d = dr.dot;
      const [t, p] = this.solveAt(x, y, d.theta, d.phi);
      if (d.name === 'key') this.setKey(d.line, t, p);
      else this.setEnd(d.name, t, p);
      // a later move solves near where this one ended
      dr.dot = { ...d, theta: t, phi: p };
    } else {
      // the current frame's dot, or the empty sphere: both ends (or every
      // keyframe) by the same offset, so the motion is kept
      const [t, p] = this.solveAt(x, y, dr.base[0], dr.base[1]);
      const dt = t - dr.grab[0], dp = p - dr.grab[1];
      this.shiftAll(dr.light, dt, dp);
    }
  }

  clampTo(id, v) {
    const input = $(id);
    const lo = input.min === '' ? -Infinity : Number(input.min);
    const hi = input.max === '' ? Infinity : Number(input.max);
    return round1(Math.min(hi, Math.max(lo, v)));
  }

  write(input) {
    input.dispatchEvent(new Event('input', { bubbles: true }));
  }

  setEnd(which, theta, phi) {
    const ti = $(`theta-${which}`), pi = $(`phi-${which}`);
    ti.value = fmt(this.clampTo(ti.id, theta));
    pi.value = fmt(this.clampTo(pi.id, phi));
    this.write(ti);
    this.write(pi);
  }

  // Rewrite the keyframe lines of #keyframes: each line that says
  // something, counted from 0, is given to angles(n), which returns
  // [frame, θ, φ] for it or null to leave it; the angles are clamped as
  // the fields' ranges, the comment is kept.
  rewriteKeys(angles) {
    const ta = $('keyframes');
    const lines = ta.value.split('\n');
    let seen = -1;
    for (let i = 0; i < lines.length; i++) {
      const body = lines[i].replace(/#.*/, '').trim();
      if (!body) continue;
      const a = angles(++seen, body);
      if (!a) continue;
      const comment = (lines[i].match(/\s*#.*$/) || [''])[0];
      lines[i] = `${a[0]} ${fmt(this.clampTo('theta-start', a[1]))} ${fmt(this.clampTo('phi-start', a[2]))}${comment}`;
    }
    ta.value = lines.join('\n');
    this.write(ta);
  }

  // The keyframe on the `line`-th line that says something, at (θ, φ).
  setKey(line, theta, phi) {
    this.rewriteKeys((n, body) => (n === line ? [body.split(/[\s,;]+/)[0], theta, phi] : null));
  }

  // Both ends, or every keyframe, of `light` (as it was when the drag
  // began) moved by (dt, dp).
  shiftAll(light, dt, dp) {
    if (light.keys.length) {
      const byLine = new Map(light.keys.map((k) => [k.index, k]));
      this.rewriteKeys((n) => {
        const k = byLine.get(n);
        return k ? [k.frame, k.theta + dt, k.phi + dp] : null;
      });
      return;
    }
    for (const [i, which] of [[0, 'start'], [1, 'end']]) {
      const ti = $(`theta-${which}`), pi = $(`phi-${which}`);
      ti.value = fmt(this.clampTo(ti.id, light.theta[i] + dt));
      pi.value = fmt(this.clampTo(pi.id, light.phi[i] + dp));
    }
    this.write($('theta-start'));
  }

  // Arrow keys nudge the selected dot (the start, or the dot dragged last)
  // by 1°, Shift+arrows the end; up and down turn θ, left and right φ,
  // each the way a highlight near the front moves on screen.
  key(ev) {
    const steps = { ArrowUp: [1, 0], ArrowDown: [-1, 0], ArrowLeft: [0, 1], ArrowRight: [0, -1] };
    const s = steps[ev.key];
    if (!s) return;
    ev.preventDefault();
    const light = this.light();
    if (light.keys.length) {
      let line = /^key:(\d+)$/.exec(this.selected);
      line = line ? Number(line[1]) : light.keys[0].index;
      const k = light.keys.find((q) => q.index === line) || light.keys[0];
      this.selected = `key:${k.index}`;
      this.setKey(k.index, k.theta + s[0], k.phi + s[1]);
      return;
    }
    const which = ev.shiftKey || this.selected === 'end' ? 'end' : 'start';
    const i = which === 'start' ? 0 : 1;
    this.setEnd(which, light.theta[i] + s[0], light.phi[i] + s[1]);
  }
}
