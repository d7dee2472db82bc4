// End-to-end test of the light gizmo of the browser form (www/gizmo.js):
// Debian's chromium driven by playwright-core against a real litblitd on
// loopback, as form.test.mjs.
//
//   node gizmo.test.mjs URL OUTDIR INDIR
//
// URL is the daemon's base (http://127.0.0.1:PORT), OUTDIR receives the
// screenshot gizmo.png and the rendered frame the lighting check reads
// (gizmo-frame-0.png). INDIR (form.test.mjs's: `litblit sample -o INDIR`)
// is taken for the same command line; the page's "Use sample" reads the
// sample shipped in www/, whose normal map the lighting checks read.
// It checks what a user sees: the dots and the arc on the sphere, that a
// dragged dot lands under the pointer and writes θ and φ, that the job
// sent is the one shown, that the render's highlight sits on the
// character where the gizmo puts it (for lights off-centre both ways),
// the gain of a drag on the normal-map preview, keyframes as dots, and the
// arrow keys.
// Prints one "ok - ..." / "not ok - ..." line per check and "N passed, M
// failed"; exits 1 on any failure. Every request the page makes must stay
// on 127.0.0.1 and the page must log no console error.

import fs from 'node:fs';
import path from 'node:path';
import { check, fail, launch, localContext, note, notOk, offsite, summary, watchdog as startWatchdog } from './harness.mjs';
import zlib from 'node:zlib';

const [base, outDir, inDir] = process.argv.slice(2);
if (!base || !outDir || !inDir) {
  console.error('usage: node gizmo.test.mjs URL OUTDIR INDIR');
  process.exit(2);
}
fs.mkdirSync(outDir, { recursive: true });

const FRAMES = 4;
// Every wait below ends as soon as its condition holds; its limit is a
// hang detector, generous for a busy machine, never a speed check.
const WAIT = 30_000;
const WATCHDOG_MS = 200_000;
const watchdog = startWatchdog(WATCHDOG_MS);
// how far (degrees) the render's highlight may be from where the gizmo
// puts it: the painting's highlight is a broad spot, the detail layer
// moves the brightest pixels a little
const HIGHLIGHT_TOL = 15;


// --- requests and console -------------------------------------------------
const consoleErrors = [];

// --- PNG reading: 8- or 16-bit gray, RGB, gray+alpha or RGBA, not
// interlaced; into {w, h, px: Float32Array of RGBA in 0..1}
function readPNG(buf) {
  if (buf.readUInt32BE(0) !== 0x89504e47) fail('not a PNG');
  let off = 8, w = 0, h = 0, depth = 0, type = 0, interlace = 0;
  const idat = [];
  while (off < buf.length) {
    const len = buf.readUInt32BE(off);
    const t = buf.toString('latin1', off + 4, off + 8);
    const data = buf.subarray(off + 8, off + 8 + len);
    if (t === 'IHDR') {
      w = data.readUInt32BE(0); h = data.readUInt32BE(4);
      depth = data[8]; type = data[9]; interlace = data[12];
    } else if (t === 'IDAT') {
      idat.push(data);
    } else if (t === 'IEND') {
      break;
    }
    off += 12 + len;
  }
  const chans = { 0: 1, 2: 3, 4: 2, 6: 4 }[type];
  if (!chans || (depth !== 8 && depth !== 16) || interlace) fail(`PNG type ${type}, depth ${depth}, interlace ${interlace}: not read here`);
  const bpp = chans * depth / 8, stride = w * bpp;
  const raw = zlib.inflateSync(Buffer.concat(idat));
  const img = Buffer.alloc(h * stride);
  for (let y = 0; y < h; y++) {
    const f = raw[y * (stride + 1)];
    const src = raw.subarray(y * (stride + 1) + 1, (y + 1) * (stride + 1));
    const cur = img.subarray(y * stride, (y + 1) * stride);
    const prev = y ? img.subarray((y - 1) * stride, y * stride) : Buffer.alloc(stride);
    for (let i = 0; i < stride; i++) {
      const a = i >= bpp ? cur[i - bpp] : 0, b = prev[i], c = i >= bpp ? prev[i - bpp] : 0;
      let v = src[i];
      if (f === 1) v += a;
      else if (f === 2) v += b;
      else if (f === 3) v += (a + b) >> 1;
      else if (f === 4) {
        const p = a + b - c, pa = Math.abs(p - a), pb = Math.abs(p - b), pc = Math.abs(p - c);
        v += pa <= pb && pa <= pc ? a : pb <= pc ? b : c;
      }
      cur[i] = v & 255;
    }
  }
  const px = new Float32Array(w * h * 4);
  const max = depth === 16 ? 65535 : 255;
  for (let i = 0; i < w * h; i++) {
    const s = (k) => (depth === 16 ? img.readUInt16BE((i * chans + k) * 2) : img[i * chans + k]) / max;
    const g = chans <= 2;
    px[i * 4] = s(0);
    px[i * 4 + 1] = g ? s(0) : s(1);
    px[i * 4 + 2] = g ? s(0) : s(2);
    px[i * 4 + 3] = chans === 4 ? s(3) : chans === 2 ? s(1) : 1;
  }
  return { w, h, px };
}

// --- the renderer's math, to check the gizmo against the pictures ---------
const RAD = Math.PI / 180;
// Rᵀ·h for R = Ry(φ)·Rx(θ) (src/core/lighting.c lb_rotation)
function onCharacter(theta, phi, h) {
  const t = theta * RAD, p = phi * RAD;
  const ct = Math.cos(t), st = Math.sin(t), cp = Math.cos(p), sp = Math.sin(p);
  const R = [cp, sp * st, sp * ct, 0, ct, -st, -sp, cp * st, cp * ct];
  return [R[0] * h[0] + R[3] * h[1] + R[6] * h[2],
    R[1] * h[0] + R[4] * h[1] + R[7] * h[2],
    R[2] * h[0] + R[5] * h[1] + R[8] * h[2]];
}
const angleDeg = (a, b) => {
  const d = (a[0] * b[0] + a[1] * b[1] + a[2] * b[2]) / (Math.hypot(...a) * Math.hypot(...b));
  return Math.acos(Math.max(-1, Math.min(1, d))) / RAD;
};

// A normal map (PNG bytes) read as view space, +y up, packed as (n + 1) /
// 2 (the defaults): a unit normal per pixel, null where it is transparent.
function readNormals(png) {
  const m = readPNG(png);
  const n = new Array(m.w * m.h).fill(null);
  for (let i = 0; i < m.w * m.h; i++) {
    if (m.px[i * 4 + 3] < 0.5) continue;
    const v = [0, 1, 2].map((k) => m.px[i * 4 + k] * 2 - 1);
    const l = Math.hypot(...v);
    if (l > 0.5) n[i] = v.map((x) => x / l);
  }
  return { w: m.w, h: m.h, n };
}
// the one "Use sample" takes (www/sample-normals.png), read once the
// daemon answers
let normalMap = null;

// Where a rendered frame ({w, h, px} as readPNG's, the normal map's size)
// is bright: its luminance box-blurred (radius 3) over the character; the
// brightest pixel's normal, the blurred luminance at the pixel whose
// normal is nearest `want` (and the angle between them), and the mean.
function highlightOf(f, want) {
  const { w, h, n } = normalMap;
  if (f.w !== w || f.h !== h) fail(`the frame is ${f.w}x${f.h}, the normal map ${w}x${h}`);
  const lum = new Float32Array(w * h);
  for (let i = 0; i < w * h; i++)
    lum[i] = f.px[i * 4 + 3] * (0.2126 * f.px[i * 4] + 0.7152 * f.px[i * 4 + 1] + 0.0722 * f.px[i * 4 + 2]);
  const R = 3;
  const blur = new Float32Array(w * h);
  for (let y = 0; y < h; y++)
    for (let x = 0; x < w; x++) {
      if (!n[y * w + x]) continue;
      let s = 0, c = 0;
      for (let dy = -R; dy <= R; dy++)
        for (let dx = -R; dx <= R; dx++) {
          const xx = x + dx, yy = y + dy;
          if (xx < 0 || yy < 0 || xx >= w || yy >= h || !n[yy * w + xx]) continue;
          s += lum[yy * w + xx];
          c++;
        }
      blur[y * w + x] = s / c;
    }
  let best = -1, bi = -1, near = 1e9, ni = -1, sum = 0, cnt = 0;
  for (let i = 0; i < w * h; i++) {
    if (!n[i]) continue;
    sum += blur[i];
    cnt++;
    if (blur[i] > best) { best = blur[i]; bi = i; }
    const a = angleDeg(n[i], want);
    if (a < near) { near = a; ni = i; }
  }
  return {
    brightest: n[bi], brightestAt: [bi % w, Math.floor(bi / w)], max: best,
    at: blur[ni], atPixel: [ni % w, Math.floor(ni / w)], nearest: near, mean: sum / cnt,
    lumAt: (v) => { // blurred luminance at the pixel whose normal is nearest v
      let d = 1e9, k = -1;
      for (let i = 0; i < w * h; i++) if (n[i]) { const a = angleDeg(n[i], v); if (a < d) { d = a; k = i; } }
      return blur[k];
    },
  };
}

// --- the page -------------------------------------------------------------
const browser = await launch();
let code = 1;
try {
  const context = await localContext(browser, { viewport: { width: 1280, height: 900 } });
  const page = await context.newPage();
  page.setDefaultTimeout(WAIT);
  page.on('console', (m) => {
    if (m.type() !== 'error') return;
    const t = m.text();
    // a live preview of a form the daemon refuses says so under the preview
    if (/Failed to load resource: the server responded with a status of 4\d\d/.test(t) &&
        (m.location().url || '').includes('/api/v1/preview')) return;
    consoleErrors.push(t);
  });
  page.on('pageerror', (e) => consoleErrors.push(`uncaught: ${e.message}`));

  const dots = () => page.evaluate(() => window.litblitGizmo.dots());
  const dot = async (name) => (await dots()).find((d) => d.name === name);
  // the canvas's box on the page, scrolled into view first (a pointer off
  // the viewport reaches nothing)
  const box = async () => {
    await page.locator('#gizmo').scrollIntoViewIfNeeded();
    return page.locator('#gizmo').boundingBox();
  };
  const num = async (id) => Number(await page.inputValue(id));
  // the gizmo's pixel at CSS (x, y), as drawn: [r, g, b, a]
  const pixel = (x, y) => page.evaluate(([x, y]) => {
    const cv = document.getElementById('gizmo');
    const k = cv.width / cv.getBoundingClientRect().width;
    return [...cv.getContext('2d').getImageData(Math.round(x * k), Math.round(y * k), 1, 1).data];
  }, [x, y]);
  // the live preview once it shows the form as it stands now, its pixels
  // as readPNG's (read through a canvas: the page's CSP keeps fetch off
  // its blob: URL)
  const freshPreview = async () => {
    await page.waitForFunction(() => {
      const lp = window.litblitPreview;
      const im = document.getElementById('live-img');
      return !lp.busy && !lp.stale && !im.hidden && im.complete && im.naturalWidth > 0 &&
        Number(im.dataset.serial) === lp.asked;
    }, null, { timeout: WAIT, polling: 100 });
    const { w, h, b64 } = await page.evaluate(() => {
      const im = document.getElementById('live-img');
      const c = document.createElement('canvas');
      c.width = im.naturalWidth;
      c.height = im.naturalHeight;
      const g = c.getContext('2d');
      g.drawImage(im, 0, 0);
      const u = g.getImageData(0, 0, c.width, c.height).data;
      let s = '';
      for (let i = 0; i < u.length; i += 0x8000) s += String.fromCharCode(...u.subarray(i, i + 0x8000));
      return { w: c.width, h: c.height, b64: btoa(s) };
    });
    const bytes = Buffer.from(b64, 'base64');
    const px = new Float32Array(w * h * 4);
    for (let i = 0; i < px.length; i++) px[i] = bytes[i] / 255;
    return { w, h, px };
  };
  // drag with the mouse from (x0, y0) to (x1, y1), CSS px of the page
  const drag = async (x0, y0, x1, y1, steps = 12) => {
    await page.mouse.move(x0, y0);
    await page.mouse.down();
    for (let i = 1; i <= steps; i++) {
      await page.mouse.move(x0 + ((x1 - x0) * i) / steps, y0 + ((y1 - y0) * i) / steps);
      await page.waitForTimeout(10);
    }
    await page.mouse.up();
  };
  const setField = async (id, v) => {
    await page.fill(id, String(v));
    await page.locator(id).dispatchEvent('change');
  };

  flow: {
    const loaded = await check('the form loads with the gizmo in the Lighting card, after its lead paragraph', async () => {
      const r = await page.goto(base + '/');
      if (!r || r.status() !== 200) return `GET / answered ${r && r.status()}`;
      await page.waitForFunction(() => window.litblitGizmo && document.querySelector('#frames')?.value !== '',
        null, { timeout: WAIT });
      const where = await page.evaluate(() => {
        const b = document.getElementById('gizmo-box');
        const prev = b && b.previousElementSibling;
        return b && b.closest('#sec-lighting') && prev && prev.classList.contains('card-lead') &&
          b.querySelector('canvas#gizmo') ? '' : 'not in #sec-lighting right after .card-lead';
      });
      if (where) return where;
      const b = await box();
      if (!b || Math.abs(b.width - 160) > 1 || Math.abs(b.height - 160) > 1) return `the canvas is ${b && b.width}x${b && b.height} CSS px`;
      const label = await page.getAttribute('#gizmo', 'aria-label');
      if (!label || !/light/i.test(label)) return `aria-label "${label}"`;
      if (await page.getAttribute('#gizmo', 'tabindex') !== '0') return 'the canvas is not focusable';
    });
    if (!loaded) break flow;
    await check('the sample\'s normal map is served (sample-normals.png)', async () => {
      const r = await fetch(`${base}/sample-normals.png`);
      if (!r.ok) return `GET /sample-normals.png answered ${r.status}`;
      normalMap = readNormals(Buffer.from(await r.arrayBuffer()));
    });
    if (!normalMap) break flow;

    await check('"Use sample": the gizmo shows the exemplar, S, E and the current frame\'s dot and the arc', async () => {
      await page.click('#use-sample');
      await page.waitForFunction(() => window.litblitGizmo.picture && window.litblitPreview.inputs.ready(), null, { timeout: WAIT });
      await setField('#frames', FRAMES);
      const d = await dots();
      const names = d.map((x) => x.name).sort().join(',');
      if (names !== 'current,end,start') return `dots: ${names}`;
      const s = d.find((x) => x.name === 'start'), e = d.find((x) => x.name === 'end');
      if (s.theta !== await num('#theta-start') || s.phi !== await num('#phi-start')) return `S is θ ${s.theta} φ ${s.phi}, the fields say otherwise`;
      if (Math.hypot(s.x - e.x, s.y - e.y) < 15) return 'S and E are on top of each other';
      // what is drawn: S green, E red, the arc's yellow halfway between
      const ps = await pixel(s.x - 4.5, s.y), pe = await pixel(e.x - 4.5, e.y);
      if (!(ps[1] > ps[0] + 40 && ps[1] > ps[2])) return `S is drawn rgba(${ps}), not green`;
      if (!(pe[0] > pe[1] + 60 && pe[0] > pe[2] + 60)) return `E is drawn rgba(${pe}), not red`;
      // the sweep θ 0 is a straight arc: its middle is halfway
      const pm = await pixel((s.x + e.x) / 2, (s.y + e.y) / 2);
      if (!(pm[0] > 200 && pm[1] > 160 && pm[2] < 150)) return `the arc's middle is drawn rgba(${pm}), not yellow`;
      const h = await page.evaluate(() => window.litblitGizmo.h);
      note(`the exemplar's highlight h = (${h.map((v) => v.toFixed(3)).join(', ')})`);
      if (!(h[0] < -0.05 && h[1] > 0.1)) return `h = ${h}: the sample is lit from the upper left`;
    });

    await check('typing θ and φ moves the dots (S to where Rᵀh puts it)', async () => {
      const s0 = await dot('start'), e0 = await dot('end');
      await setField('#phi-start', 10);
      await setField('#theta-start', -20);
      const s1 = await dot('start'), e1 = await dot('end');
      if (Math.hypot(s1.x - s0.x, s1.y - s0.y) < 5) return `S did not move (${s0.x},${s0.y})`;
      if (e1.x !== e0.x || e1.y !== e0.y) return 'E moved with S';
      if (s1.theta !== -20 || s1.phi !== 10) return `S is θ ${s1.theta} φ ${s1.phi}`;
      const h = await page.evaluate(() => window.litblitGizmo.h);
      const n = onCharacter(-20, 10, h);
      const b = await box();
      const r = 160 / 2 - 14;
      const want = [80 + n[0] * r, 80 - n[1] * r];
      if (Math.hypot(s1.x - want[0], s1.y - want[1]) > 0.5) return `S at (${s1.x}, ${s1.y}), Rᵀh at (${want})`;
      if (!b) return 'no box';
      await setField('#phi-start', -30);
      await setField('#theta-start', 0);
    });

    // A drag of S to a point of the sphere; then the live preview and the
    // rendered frame must be brightest where the gizmo put the highlight.
    const h = await page.evaluate(() => window.litblitGizmo.h);
    const dragS = async (tx, ty) => {
      const s = await dot('start');
      const b = await box();
      await drag(b.x + s.x, b.y + s.y, b.x + tx, b.y + ty);
    };
    // targets as disc coordinates (x right, y up, of the radius), where
    // each of -θ and -φ would put the highlight 30° or more away: right and
    // low (θ < 0, φ < 0), left and high (θ > 0, φ > 0), right and high
    // (θ > 0, φ < 0)
    const targets = [[0.45, -0.35], [-0.55, 0.78], [0.3, 0.75]];
    const where = ['right, low', 'left, high', 'right, high'];
    let job = null;
    for (const [k, [ux, uy]] of targets.entries()) {
      const r = 160 / 2 - 14;
      const tx = 80 + ux * r, ty = 80 - uy * r;
      let shown = null;
      const moved = await check(`dragging S to (${ux}, ${uy}) of the disc: the dot ends under the pointer, θ/φ start written`, async () => {
        const t0 = await num('#theta-start'), p0 = await num('#phi-start');
        await dragS(tx, ty);
        const s = await dot('start');
        shown = s;
        const t1 = await num('#theta-start'), p1 = await num('#phi-start');
        note(`S: θ ${t0} -> ${t1}, φ ${p0} -> ${p1}; at (${s.x.toFixed(1)}, ${s.y.toFixed(1)}), the pointer at (${tx.toFixed(1)}, ${ty.toFixed(1)})`);
        if (Math.hypot(s.x - tx, s.y - ty) > 2) return `S is at (${s.x.toFixed(1)}, ${s.y.toFixed(1)}), ${Math.hypot(s.x - tx, s.y - ty).toFixed(1)} px from the pointer`;
        if (!s.front) return 'S is drawn behind the sphere';
        if (t1 === t0 && p1 === p0) return 'the fields did not change';
        if (s.theta !== t1 || s.phi !== p1) return `the gizmo says θ ${s.theta} φ ${s.phi}, the fields ${t1} ${p1}`;
        if (Math.abs(t1 * 10 - Math.round(t1 * 10)) > 1e-9 || Math.abs(p1 * 10 - Math.round(p1 * 10)) > 1e-9) return `not rounded to 0.1°: ${t1} ${p1}`;
        const rest = await page.locator('#rest-json').textContent();
        if (!rest.includes(`"theta":[${t1},`) || !rest.includes(`"phi":[${p1},`)) return `the REST call does not say θ ${t1} φ ${p1}`;
      });
      if (!moved) continue;
      // the normal the gizmo shows the highlight on: where S is drawn
      const ux1 = (shown.x - 80) / 66, uy1 = (80 - shown.y) / 66;
      const want = [ux1, uy1, Math.sqrt(Math.max(0, 1 - ux1 * ux1 - uy1 * uy1))];
      // the wrong signs: where the highlight would be with -θ or -φ
      const wrong = [onCharacter(-shown.theta, shown.phi, h), onCharacter(shown.theta, -shown.phi, h)];
      const judge = (png, what) => {
        const hl = highlightOf(png, want);
        note(`${what}: the brightest spot's normal is ${angleDeg(hl.brightest, want).toFixed(1)}° from Rᵀh (pixel ${hl.brightestAt}); ` +
          `at Rᵀh (pixel ${hl.atPixel}, a normal ${hl.nearest.toFixed(1)}° off) ${hl.at.toFixed(3)}, mean ${hl.mean.toFixed(3)}, ` +
          `with -θ ${hl.lumAt(wrong[0]).toFixed(3)} (${angleDeg(wrong[0], want).toFixed(0)}° away), with -φ ${hl.lumAt(wrong[1]).toFixed(3)} (${angleDeg(wrong[1], want).toFixed(0)}° away)`);
        if (hl.nearest > 8) return `the character has no normal within 8° of Rᵀh (${hl.nearest.toFixed(1)}°): a bad target`;
        const off = angleDeg(hl.brightest, want);
        if (off > HIGHLIGHT_TOL) return `the brightest spot's normal is ${off.toFixed(1)}° from where the gizmo puts the highlight`;
        if (!(hl.at > hl.mean * 1.15)) return `at Rᵀh the frame is ${hl.at.toFixed(3)}, not brighter than its mean ${hl.mean.toFixed(3)}`;
        for (const [i, wv] of wrong.entries()) {
          if (angleDeg(wv, want) < 2 * HIGHLIGHT_TOL) fail(`${i ? '-φ' : '-θ'} would put the highlight only ${angleDeg(wv, want).toFixed(0)}° away: a target that does not tell the signs`);
          if (!(hl.lumAt(wv) < hl.at)) return `the frame is as bright where ${i ? '-φ' : '-θ'} would put the highlight`;
        }
      };
      await check(`the live preview of frame 0 is brightest where the gizmo shows S (${where[k]})`, async () => {
        await page.locator('#live-frame').evaluate((el) => {
          el.value = '0';
          el.dispatchEvent(new Event('input', { bubbles: true }));
        });
        return judge(await freshPreview(), 'preview');
      });
      if (k === 0) {
        await check('the submitted job\'s spec.lighting is what the gizmo shows, and its rendered frame 0 is brightest at S', async () => {
          const [resp] = await Promise.all([
            page.waitForResponse((r) => r.request().method() === 'POST' && r.url() === `${base}/api/v1/jobs`, { timeout: WAIT }),
            page.click('#render'),
          ]);
          const doc = await resp.json();
          if (resp.status() >= 300) return `POST /api/v1/jobs answered ${resp.status()}: ${JSON.stringify(doc).slice(0, 200)}`;
          const d = await dots();
          const s = d.find((x) => x.name === 'start'), e = d.find((x) => x.name === 'end');
          let st;
          for (let i = 0; i < 120; i++) {
            st = await (await fetch(`${base}/api/v1/jobs/${doc.id}`)).json();
            if (['succeeded', 'failed', 'canceled'].includes(st.status)) break;
            await new Promise((r) => setTimeout(r, 250));
          }
          const l = st.spec.lighting;
          if (JSON.stringify([l.theta, l.phi]) !== JSON.stringify([[s.theta, e.theta], [s.phi, e.phi]]))
            return `spec.lighting θ ${l.theta} φ ${l.phi}, the gizmo θ [${s.theta}, ${e.theta}] φ [${s.phi}, ${e.phi}]`;
          if (st.status !== 'succeeded') return `the job ${st.status}: ${st.error && (st.error.message || st.error)}`;
          job = st;
          const png = Buffer.from(await (await fetch(`${base}/api/v1/jobs/${doc.id}/frames/0.png`)).arrayBuffer());
          fs.writeFileSync(path.join(outDir, 'gizmo-frame-0.png'), png);
          return judge(readPNG(png), 'rendered frame 0');
        });
      }
    }
    if (job) note(`job ${job.id} rendered`);

    await check('the current frame\'s dot follows the scrub bar along the arc, from S to E', async () => {
      const set = (v) => page.locator('#live-frame').evaluate((el, v) => {
        el.value = String(v);
        el.dispatchEvent(new Event('input', { bubbles: true }));
      }, v);
      await set(0);
      const s = await dot('start'), c0 = await dot('current');
      if (Math.hypot(s.x - c0.x, s.y - c0.y) > 0.01) return 'at frame 0 the current dot is not on S';
      await set(FRAMES - 1);
      const e = await dot('end'), c3 = await dot('current');
      if (Math.hypot(e.x - c3.x, e.y - c3.y) > 0.01) return `at frame ${FRAMES - 1} the current dot is not on E`;
      await set(1);
      const c1 = await dot('current');
      const t = 1 / (FRAMES - 1);
      if (Math.abs(c1.theta - (s.theta + t * (e.theta - s.theta))) > 1e-9 || Math.abs(c1.phi - (s.phi + t * (e.phi - s.phi))) > 1e-9)
        return `frame 1 is θ ${c1.theta} φ ${c1.phi}: not a third of the way`;
      await set(0);
    });

    await check('dragging the current frame\'s dot moves both ends by the same amount', async () => {
      // the default sweep: the current frame's dot apart from S and E
      await setField('#theta-start', 0);
      await setField('#theta-end', 0);
      await setField('#phi-start', -30);
      await setField('#phi-end', 30);
      const s0 = await dot('start'), e0 = await dot('end');
      // the current frame (1) is between the ends, off both
      await page.locator('#live-frame').evaluate((el) => {
        el.value = '1';
        el.dispatchEvent(new Event('input', { bubbles: true }));
      });
      const c = await dot('current');
      const b = await box();
      await drag(b.x + c.x, b.y + c.y, b.x + c.x - 12, b.y + c.y + 10);
      const s1 = await dot('start'), e1 = await dot('end');
      const dt = [s1.theta - s0.theta, e1.theta - e0.theta], dp = [s1.phi - s0.phi, e1.phi - e0.phi];
      if (Math.abs(dt[0] - dt[1]) > 0.11 || Math.abs(dp[0] - dp[1]) > 0.11) return `θ moved by ${dt}, φ by ${dp}`;
      if (Math.abs(dt[0]) < 1 && Math.abs(dp[0]) < 1) return 'nothing moved';
      const c1 = await dot('current');
      if (Math.hypot(c1.x - c.x + 12, c1.y - c.y - 10) > 3) return `the current dot went to (${c1.x.toFixed(1)}, ${c1.y.toFixed(1)}), the pointer to (${c.x - 12}, ${c.y + 10})`;
      await page.locator('#live-frame').evaluate((el) => {
        el.value = '0';
        el.dispatchEvent(new Event('input', { bubbles: true }));
      });
    });

    await check('arrow keys on the focused gizmo: Up turns θ start by +1°, Shift+Left φ end by +1°', async () => {
      const t0 = await num('#theta-start'), p0 = await num('#phi-end');
      await page.focus('#gizmo');
      await page.keyboard.press('ArrowUp');
      await page.keyboard.press('Shift+ArrowLeft');
      const t1 = await num('#theta-start'), p1 = await num('#phi-end');
      if (Math.abs(t1 - t0 - 1) > 1e-9) return `θ start ${t0} -> ${t1}`;
      if (Math.abs(p1 - p0 - 1) > 1e-9) return `φ end ${p0} -> ${p1}`;
      if ((await dot('start')).theta !== t1) return 'the S dot did not follow';
    });

    await check('a drag across the whole normal-map preview turns φ by 30° to 90°, and the gizmo\'s dots move', async () => {
      await setField('#theta-start', 0);
      await setField('#theta-end', 0);
      await setField('#phi-start', -30);
      await setField('#phi-end', 30);
      const nb = await page.locator('#normal-preview').boundingBox();
      await page.locator('#normal-preview').scrollIntoViewIfNeeded();
      const b = await page.locator('#normal-preview').boundingBox();
      const s0 = await dot('start');
      const p0 = await num('#phi-start'), t0 = await num('#theta-start');
      const y = b.y + b.height / 2;
      await drag(b.x + 1, y, b.x + b.width - 1, y, 25);
      const p1 = await num('#phi-start'), t1 = await num('#theta-start');
      const s1 = await dot('start');
      note(`the drag across ${b.width} px: φ ${p0} -> ${p1}, θ ${t0} -> ${t1}`);
      if (!nb) return 'no preview';
      if (Math.abs(p1 - p0) > 90) return `φ turned by ${p1 - p0}°`;
      if (Math.abs(p1 - p0) < 30) return `φ turned by only ${p1 - p0}°`;
      if (Math.abs(t1 - t0) > 1) return `θ turned by ${t1 - t0}° on a level drag`;
      if (Math.hypot(s1.x - s0.x, s1.y - s0.y) < 5) return 'the S dot did not move';
      if (!(s1.x > s0.x + 5)) return `a drag to the right moved the S dot from x ${s0.x} to ${s1.x}: the highlight must follow the pointer`;
      if (s1.phi !== p1) return `the S dot says φ ${s1.phi}, the field ${p1}`;
    });

    await check('a short click on the normal-map preview still places a light spot', async () => {
      const n0 = await page.evaluate(() => window.litblitPreview.spots.toJSON().length);
      const p0 = await num('#phi-start');
      const b = await page.locator('#normal-preview').boundingBox();
      await page.mouse.click(b.x + b.width * 0.4, b.y + b.height * 0.45);
      await page.waitForFunction((n) => window.litblitPreview.spots.toJSON().length > n, n0, { timeout: WAIT });
      if (await num('#phi-start') !== p0) return 'the click turned the light';
    });

    await check('keyframes typed into #keyframes show as dots labelled by frame, the arc through them', async () => {
      await page.fill('#keyframes', '0 0 -30\n# a comment\n2 10 0\n3 -5 35');
      const d = await dots();
      const keys = d.filter((x) => x.name === 'key');
      if (keys.length !== 3) return `${keys.length} keyframe dots (${d.map((x) => x.name)})`;
      if (d.some((x) => x.name === 'start' || x.name === 'end')) return 'S and E are still shown';
      if (keys.map((x) => x.label).join() !== '0,2,3') return `labels ${keys.map((x) => x.label)}`;
      const k2 = keys[1];
      if (k2.theta !== 10 || k2.phi !== 0) return `keyframe 2 says θ ${k2.theta} φ ${k2.phi}`;
      const want = onCharacter(10, 0, h);
      if (Math.hypot(k2.x - (80 + want[0] * 66), k2.y - (80 - want[1] * 66)) > 0.5) return 'keyframe 2 is not at Rᵀh';
      const p = await pixel(k2.x - 4.5, k2.y);
      if (!(p[2] > p[0] + 60)) return `keyframe 2 is drawn rgba(${p}), not blue`;
      const legend = await page.locator('#gizmo-legend').innerText();
      if (!/keyframe/.test(legend)) return `the legend says "${legend}"`;
    });

    await check('dragging a keyframe\'s dot rewrites its line (frame kept) and puts it under the pointer', async () => {
      const k2 = (await dots()).filter((x) => x.name === 'key')[1];
      const b = await box();
      const tx = k2.x - 20, ty = k2.y + 15;
      await drag(b.x + k2.x, b.y + k2.y, b.x + tx, b.y + ty);
      const text = await page.inputValue('#keyframes');
      if (text === '0 0 -30\n# a comment\n2 10 0\n3 -5 35') return 'the text did not change';
      const lines = text.split('\n');
      const k = (await dots()).filter((x) => x.name === 'key')[1];
      if (lines.length !== 4 || lines[0] !== '0 0 -30' || lines[1] !== '# a comment' || lines[3] !== '3 -5 35') return `the text is now ${JSON.stringify(text)}`;
      if (lines[2] !== `2 ${k.theta} ${k.phi}`) return `line 3 is "${lines[2]}", the dot says θ ${k.theta} φ ${k.phi}`;
      if (Math.hypot(k.x - tx, k.y - ty) > 2) return `the dot is ${Math.hypot(k.x - tx, k.y - ty).toFixed(1)} px from the pointer`;
      const rest = await page.locator('#rest-json').textContent();
      if (!rest.includes(`{"frame":2,"theta":${k.theta},"phi":${k.phi}}`)) return 'the REST call does not have the keyframe';
    });

    await check('screenshot of the gizmo with keyframes, one behind the sphere (gizmo.png, 1280 px wide)', async () => {
      await setField('#frames', 32);
      await page.fill('#keyframes', '0 -25 -45\n10 20 0\n20 -10 40\n31 10 95');
      const d = await dots();
      const back = d.filter((x) => !x.front).map((x) => x.label);
      if (back.join() !== '31') return `behind the sphere: ${back.join() || 'none'}, not keyframe 31`;
      // hollow: the middle of the rim dot is drawn light
      const k31 = d.find((x) => x.label === '31');
      const p = await pixel(k31.x + 4.5, k31.y);
      if (!(p[0] > 200 && p[1] > 200 && p[2] > 200)) return `keyframe 31 (behind) is drawn rgba(${p}), not hollow`;
      await page.locator('#live-frame').evaluate((el) => {
        el.value = '14';
        el.dispatchEvent(new Event('input', { bubbles: true }));
      });
      await page.locator('#sec-lighting').scrollIntoViewIfNeeded();
      await page.evaluate(() => document.getElementById('sec-lighting').scrollIntoView({ block: 'start' }));
      await page.screenshot({ path: path.join(outDir, 'gizmo.png') });
      const png = fs.readFileSync(path.join(outDir, 'gizmo.png'));
      if (png.readUInt32BE(16) !== 1280) return `the screenshot is ${png.readUInt32BE(16)} px wide`;
    });

    await check('"Reset to defaults": back to S and E of the default sweep', async () => {
      await page.click('#reset');
      const d = await dots();
      if (d.map((x) => x.name).sort().join() !== 'current,end,start') return `dots ${d.map((x) => x.name)}`;
      const s = d.find((x) => x.name === 'start');
      if (s.theta !== await num('#theta-start') || s.phi !== await num('#phi-start')) return 'S is not the fields\' start';
    });
  }

  await check('no request left 127.0.0.1', async () => {
    if (offsite.length) return offsite.slice(0, 5).join(', ');
  });
  await check('no console errors', async () => {
    if (consoleErrors.length) return consoleErrors.slice(0, 5).join('\n');
  });
  await context.close();
  code = summary();
} catch (e) {
  notOk('uncaught error', e && e.stack ? e.stack : e);
  code = summary() || 1;
} finally {
  clearTimeout(watchdog);
  await browser.close().catch(() => {});
}
process.exit(code);
