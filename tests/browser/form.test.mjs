// End-to-end test of the browser form (www/) in a real browser: Debian's
// chromium driven by playwright-core against a real litblitd on loopback.
//
//   node form.test.mjs URL OUTDIR INDIR
//
// URL is the daemon's base (http://127.0.0.1:PORT), OUTDIR receives the
// screenshots (form.png, finished.png, player.png, player-phone.png,
// phone.png, conventions.png, exemplar-normals.png,
// exemplar-normals-more.png, exemplar-normals-phone.png,
// exemplar-camera-error.png) and the downloads (frame.png, frames.zip,
// anim-*.{webp,mp4,webm,gif}), INDIR holds `litblit sample -o INDIR --size
// N` (exemplar.png, normals.png) and, made by tests/exrgen from
// normals.png, normals-dx.exr (DirectX-style: y down) and normals-world.exr
// (world space, seen by the camera-to-world matrix in camera.json).
// The painted half sphere and its exemplar normal map are made here
// (halfSphere) and saved to OUTDIR (painted-half.png,
// painted-half_normals.png; as OpenEXR, and in world space seen by
// camera.json, by tests/exrgen).
// Prints one "ok - ..." / "not ok - ..." line per check and "N passed, M
// failed"; exits 1 on any failure. Every request the page makes must stay
// on 127.0.0.1 and the page must log no console error.

import { spawnSync } from 'node:child_process';
import crypto from 'node:crypto';
import fs from 'node:fs';
import http from 'node:http';
import path from 'node:path';
import zlib from 'node:zlib';
import { check, fail, launch, localContext, note, notOk, offsite, summary, watchdog as startWatchdog } from './harness.mjs';

const [base, outDir, inDir] = process.argv.slice(2);
if (!base || !outDir || !inDir) {
  console.error('usage: node form.test.mjs URL OUTDIR INDIR');
  process.exit(2);
}
fs.mkdirSync(outDir, { recursive: true });

// "W × H" as the form shows a PNG's size, read from its IHDR
const pngSize = (f) => {
  const b = fs.readFileSync(f);
  return `${b.readUInt32BE(16)}\\s*[×x]\\s*${b.readUInt32BE(20)}`;
};
const EX_SIZE = new RegExp(pngSize(path.join(inDir, 'exemplar.png')));
const NM_SIZE = new RegExp(pngSize(path.join(inDir, 'normals.png')));
const DX_EXR = path.join(inDir, 'normals-dx.exr');
const WORLD_EXR = path.join(inDir, 'normals-world.exr');
const CAMERA = path.join(inDir, 'camera.json');
const EXR_FRAMES = 2;

// --- PNG writing, for the exemplar normal map test -------------------------
const CRC_TABLE = Array.from({ length: 256 }, (_, n) => {
  let c = n;
  for (let k = 0; k < 8; k++) c = c & 1 ? 0xedb88320 ^ (c >>> 1) : c >>> 1;
  return c >>> 0;
});
const crc32 = (buf) => {
  let c = 0xffffffff;
  for (const b of buf) c = CRC_TABLE[(c ^ b) & 0xff] ^ (c >>> 8);
  return (c ^ 0xffffffff) >>> 0;
};
// an RGBA 8-bit PNG of w x h pixels (rgba: w*h*4 bytes)
function pngRGBA(w, h, rgba) {
  const chunk = (type, data) => {
    const len = Buffer.alloc(4);
    len.writeUInt32BE(data.length);
    const td = Buffer.concat([Buffer.from(type, 'latin1'), data]);
    const crc = Buffer.alloc(4);
    crc.writeUInt32BE(crc32(td));
    return Buffer.concat([len, td, crc]);
  };
  const ihdr = Buffer.alloc(13);
  ihdr.writeUInt32BE(w, 0);
  ihdr.writeUInt32BE(h, 4);
  ihdr[8] = 8; ihdr[9] = 6; // 8-bit RGBA
  const raw = Buffer.alloc(h * (1 + w * 4));
  for (let y = 0; y < h; y++) {
    raw[y * (1 + w * 4)] = 0; // filter none
    Buffer.from(rgba.buffer, rgba.byteOffset + y * w * 4, w * 4).copy(raw, y * (1 + w * 4) + 1);
  }
  return Buffer.concat([Buffer.from([0x89, 0x50, 0x4e, 0x47, 0x0d, 0x0a, 0x1a, 0x0a]),
    chunk('IHDR', ihdr), chunk('IDAT', zlib.deflateSync(raw)), chunk('IEND', Buffer.alloc(0))]);
}
// A painting of the upper half of a lit sphere (warm light from the upper
// left over blue, with diagonal strokes) and its normal map (view space,
// +y up, +z toward the viewer, packed as (n + 1) / 2), both n x n;
// elsewhere transparent: the painting shows only normals with y > 0.
function halfSphere(n) {
  const paint = new Uint8Array(n * n * 4);
  const nrm = new Uint8Array(n * n * 4);
  const l = [-0.45, 0.55, 0.7];
  const ll = Math.hypot(...l);
  for (let j = 0; j < n; j++) {
    for (let i = 0; i < n; i++) {
      const x = ((i + 0.5) / n) * 2 - 1, y = 1 - ((j + 0.5) / n) * 2;
      const r2 = x * x + y * y;
      if (r2 >= 1 || y <= 0) continue;
      const z = Math.sqrt(1 - r2);
      const d = Math.max(0, (x * l[0] + y * l[1] + z * l[2]) / ll);
      const stroke = 0.12 * Math.sin((i * 0.9 + j * 0.45));
      const t = Math.min(1, Math.max(0, d + stroke));
      const o = (j * n + i) * 4;
      paint[o] = Math.round(40 + 210 * t);
      paint[o + 1] = Math.round(60 + 150 * t);
      paint[o + 2] = Math.round(150 - 60 * t);
      paint[o + 3] = 255;
      nrm[o] = Math.round((x + 1) * 127.5);
      nrm[o + 1] = Math.round((y + 1) * 127.5);
      nrm[o + 2] = Math.round((z + 1) * 127.5);
      nrm[o + 3] = 255;
    }
  }
  return { painting: pngRGBA(n, n, paint), normals: pngRGBA(n, n, nrm) };
}
const EXN_SIDE = 128;

const FRAMES = 4;
const K = 8;
// Every wait below ends as soon as its condition holds; its limit is a
// hang detector, generous for a busy machine, never a speed check.
const WAIT = 30_000;
const WATCHDOG_MS = 240_000;
const watchdog = startWatchdog(WATCHDOG_MS);


// --- requests and console -------------------------------------------------
const consoleErrors = [];
let phase = 'setup';      // 'bad-input' allows the daemon's 4xx answers

// --- zip: the central directory, minimally --------------------------------
function zipEntries(buf) {
  if (buf.length < 22 || buf.readUInt32LE(0) !== 0x04034b50) fail('not a zip (no "PK\\3\\4" at the start)');
  let eocd = -1;
  for (let i = buf.length - 22; i >= Math.max(0, buf.length - 22 - 65535); i--) {
    if (buf.readUInt32LE(i) === 0x06054b50) { eocd = i; break; }
  }
  if (eocd < 0) fail('no end-of-central-directory record');
  const count = buf.readUInt16LE(eocd + 10);
  let off = buf.readUInt32LE(eocd + 16);
  const names = [];
  for (let n = 0; n < count; n++) {
    if (off + 46 > buf.length || buf.readUInt32LE(off) !== 0x02014b50) fail(`bad central directory entry ${n}`);
    const nameLen = buf.readUInt16LE(off + 28);
    const extraLen = buf.readUInt16LE(off + 30);
    const commentLen = buf.readUInt16LE(off + 32);
    names.push(buf.toString('utf8', off + 46, off + 46 + nameLen));
    off += 46 + nameLen + extraLen + commentLen;
  }
  return names;
}

// --- the page -------------------------------------------------------------
const browser = await launch();
let code = 1;
try {
  const context = await localContext(browser, {
    viewport: { width: 1280, height: 900 }, acceptDownloads: true,
  });
  const page = await context.newPage();
  page.setDefaultTimeout(WAIT);
  page.on('console', (m) => {
    if (m.type() !== 'error') return;
    const t = m.text();
    if (phase === 'bad-input' && /Failed to load resource: the server responded with a status of 4\d\d/.test(t)) return;
    // a live preview of a form the daemon refuses says so under the preview
    if (/Failed to load resource: the server responded with a status of 4\d\d/.test(t) &&
        (m.location().url || '').includes('/api/v1/preview')) return;
    consoleErrors.push(`[${phase}] ${t}`);
  });
  page.on('pageerror', (e) => consoleErrors.push(`[${phase}] uncaught: ${e.message}`));
  // which URLs those "Failed to load resource" lines were about
  const httpErrors = [];
  page.on('response', (r) => {
    if (r.status() >= 400) httpErrors.push(`[${phase}] ${r.status()} ${r.request().method()} ${r.url().replace(base, '')}`);
  });
  page.on('dialog', (d) => d.accept());
  // what the page uploads: assets (with their Content-Type) and job posts
  const assetPosts = [];
  const jobPosts = [];
  page.on('request', (req) => {
    if (req.method() !== 'POST') return;
    const u = req.url().replace(base, '');
    if (u.split('?')[0] === '/api/v1/assets') assetPosts.push({ type: req.headers()['content-type'] || '', url: u, req });
    if (u === '/api/v1/jobs') jobPosts.push({ body: req.postDataBuffer() || Buffer.alloc(0), req });
  });
  // the animations the page asks for, each once a phase
  const animAsked = [];
  page.on('request', (req) => {
    const m = /\/api\/v1\/jobs\/([0-9a-f]+)\/animation\.(\w+)\?(?:.*&)?layer=(\w+)/.exec(req.url());
    if (m && !animAsked.some((a) => a.job === m[1] && a.format === m[2] && a.layer === m[3] && a.phase === phase))
      animAsked.push({ job: m[1], format: m[2], layer: m[3], phase });
  });

  const text = (sel) => page.locator(sel).innerText();
  const visible = (sel) => page.locator(sel).isVisible();
  const imgLoaded = (sel) => page.locator(sel).evaluate((im) => im.complete && im.naturalWidth > 0);

  flow: { // a broken form stops here (break flow); section 9 still runs
    // 1. the empty form
    const loaded = await check('the form loads and its app script fills in the defaults', async () => {
      const r = await page.goto(base + '/');
      if (!r || r.status() !== 200) return `GET / answered ${r && r.status()}`;
      await page.waitForFunction(() => document.querySelector('#frames')?.value !== ''
        && document.querySelector('#mode')?.options.length > 0, null, { timeout: WAIT });
      const modes = await page.locator('#mode option').evaluateAll((os) => os.map((o) => o.value));
      for (const m of ['multilayer', 'litsphere', 'styleblit'])
        if (!modes.includes(m)) return `#mode has no "${m}" (has ${modes.join(', ')})`;
    });
    if (!loaded) {
      notOk('the rest of the test', 'skipped: the form did not start');
      break flow;
    }
    await check('every hook the test uses is on the page', async () => {
      const ids = ['exemplar-file', 'normal-files', 'use-sample', 'exemplar-preview', 'normal-preview',
        'mode', 'frames', 'fps', 'theta-start', 'theta-end', 'phi-start', 'phi-end', 'k', 'sigma',
        'render', 'progress', 'status', 'thumbs', 'error', 'player', 'play', 'scrub', 'speed',
        'frame-label', 'layer', 'download-frame', 'download-zip', 'anim-format', 'download-anim',
        'anim-status', 'jobs', 'token',
        'conventions', 'conventions-summary', 'guide-space', 'guide-y', 'guide-z', 'guide-encoding',
        'guide-projection', 'guide-fov', 'guide-layer', 'guide-camera', 'camera-file', 'warnings', 'rest-json',
        'exn-box', 'exn-file', 'exn-hint', 'exn-info', 'exn-clear', 'exn-coverage'];
      const missing = await page.evaluate((l) => l.filter((id) => !document.getElementById(id)), ids);
      if (missing.length) return 'missing #' + missing.join(', #');
    });
    await check('every choice of info.choices has its select: its values, its default chosen (mode, sampling, interpolation, the guide\'s)', async () => {
      const info = await (await fetch(`${base}/api/v1/info`)).json();
      const keys = Object.keys(info.choices || {}).filter((k) => !info.choices[k].set);
      for (const k of ['mode', 'params.sampling', 'lighting.interpolation', 'guide.y'])
        if (!keys.includes(k)) return `info.choices has no "${k}"`;
      for (const k of ['modes', 'samplings', 'interpolations'])
        if (k in info) return `info still has "${k}" beside info.choices`;
      for (const k of keys) {
        const sel = page.locator(`select[data-key="${k}"]`);
        if (await sel.count() !== 1) return `${await sel.count()} selects for ${k}`;
        const vals = await sel.locator('option').evaluateAll((os) => os.map((o) => o.value));
        if (JSON.stringify(vals) !== JSON.stringify(info.choices[k].values)) return `${k} offers ${vals.join(', ')}, info says ${info.choices[k].values.join(', ')}`;
        if (await sel.inputValue() !== info.choices[k].default) return `${k} is "${await sel.inputValue()}", the default is "${info.choices[k].default}"`;
      }
    });
    await check('the form reads info.choices alone: a value and a choice added there appear, the new choice sent only when changed', async () => {
      const info = await (await fetch(`${base}/api/v1/info`)).json();
      info.choices.mode.values.push('testmode');
      info.choices['params.grain'] = { values: ['fine', 'coarse'], default: 'fine', set: false, flag: 'grain', help: 'a choice this page has no control for' };
      const route = `${base}/api/v1/info`;
      await page.route(route, (r) => r.fulfill({ status: 200, contentType: 'application/json', body: JSON.stringify(info) }));
      try {
        await page.goto(base + '/');
        await page.waitForFunction(() => document.querySelector('#mode')?.options.length > 0
          && document.querySelector('#frames')?.value !== '', null, { timeout: WAIT });
        const modes = await page.locator('#mode option').evaluateAll((os) => os.map((o) => o.value));
        if (!modes.includes('testmode')) return `#mode offers ${modes.join(', ')}: not info.choices.mode`;
        const sel = page.locator('#sec-method select[data-key="params.grain"]');
        if (await sel.count() !== 1) return 'no select for the added choice params.grain in the method card';
        const vals = await sel.locator('option').evaluateAll((os) => os.map((o) => o.value));
        if (vals.join() !== 'fine,coarse' || await sel.inputValue() !== 'fine') return `params.grain offers ${vals.join(', ')}, shows "${await sel.inputValue()}"`;
        const label = await page.locator('label[for="choice-params-grain"]').count();
        if (label !== 1) return 'the added select has no label';
        if ((await page.locator('#rest-json').textContent()).includes('grain')) return 'the default of params.grain is sent';
        await sel.selectOption('coarse');
        const rest = await page.locator('#rest-json').textContent();
        if (!/"params":\{[^}]*"grain":"coarse"/.test(rest)) return `the REST call has no "params": {"grain": "coarse"}: ${rest.slice(0, 300)}`;
      } finally {
        await page.unroute(route);
        await page.goto(base + '/');
        await page.waitForFunction(() => document.querySelector('#frames')?.value !== ''
          && document.querySelector('#mode')?.options.length > 0, null, { timeout: WAIT });
      }
    });
    await check('no bearer-token field: this daemon has no tokens', async () => {
      if (await visible('#token')) return '#token is shown';
    });
    const unlabelled = () => page.evaluate(() => [...document.querySelectorAll('input, select, textarea, button')]
      .filter((e) => e.offsetParent !== null || e.type === 'file')
      .filter((e) => {
        if (e.type === 'hidden') return false;
        if (e.getAttribute('aria-label') || e.getAttribute('aria-labelledby')) return false;
        if (e.labels && e.labels.length) return false;
        if (e.tagName === 'BUTTON' && e.textContent.trim()) return false;
        return true;
      }).map((e) => e.id || e.outerHTML.slice(0, 60)));
    await check('every visible control has a label', async () => {
      const bad = await unlabelled();
      if (bad.length) return 'unlabelled: ' + bad.join(', ');
    });
    await check('screenshot of the empty form (form.png)', async () => {
      await page.screenshot({ path: path.join(outDir, 'form.png'), fullPage: true });
    });

    // 2. inputs
    await check('an exemplar chosen: its preview and size appear', async () => {
      await page.setInputFiles('#exemplar-file', path.join(inDir, 'exemplar.png'));
      await page.waitForFunction(() => {
        const im = document.querySelector('#exemplar-preview');
        return im && !im.hidden && im.complete && im.naturalWidth > 0;
      }, null, { timeout: WAIT });
      await page.waitForFunction((re) => new RegExp(re).test(document.querySelector('#exemplar-info').textContent),
        EX_SIZE.source, { timeout: WAIT }).catch(() => {});
      const info = await text('#exemplar-info');
      if (!EX_SIZE.test(info)) return `#exemplar-info says "${info}", not the size /${EX_SIZE.source}/`;
    });
    await check('a normal map chosen: its preview and size appear', async () => {
      await page.setInputFiles('#normal-files', path.join(inDir, 'normals.png'));
      await page.waitForFunction(() => !document.querySelector('#normal-preview').hidden, null, { timeout: WAIT });
      await page.waitForFunction((re) => new RegExp(re).test(document.querySelector('#normal-info').textContent),
        NM_SIZE.source, { timeout: WAIT }).catch(() => {});
      const info = await text('#normal-info');
      if (!NM_SIZE.test(info)) return `#normal-info says "${info}", not the size /${NM_SIZE.source}/`;
      const box = await page.locator('#normal-preview').boundingBox();
      if (!box || box.width < 16) return 'the normal-map preview has no size';
    });
    await check(`job set up: ${FRAMES} frames, k = ${K}`, async () => {
      for (const [sel, v] of [['#frames', FRAMES], ['#k', K]]) {
        await page.fill(sel, String(v));
        await page.locator(sel).dispatchEvent('change');
        const got = await page.inputValue(sel);
        if (got !== String(v)) return `${sel} is "${got}"`;
      }
    });

    // 2b. the live preview: it follows the form; dragging on the normal
    // map turns the light, with at most two preview requests in flight
    const open = new Set();
    let most = 0, sent = 0;
    const isPreview = (r) => r.url().endsWith('/api/v1/preview') && r.method() === 'POST';
    page.on('request', (r) => {
      if (!isPreview(r)) return;
      open.add(r);
      sent++;
      most = Math.max(most, open.size);
    });
    const closed = (r) => { open.delete(r); };
    page.on('requestfinished', closed);
    page.on('requestfailed', closed);
    let before = 0;
    await check('the live preview shows the frame (a 256 px PNG from POST /api/v1/preview)', async () => {
      // read the size in the same evaluation that sees the picture loaded:
      // a newer preview may replace its src (naturalWidth 0 while it loads)
      // between two evaluations
      const [w, serial] = await (await page.waitForFunction(() => {
        const im = document.querySelector('#live-img');
        return im && !im.hidden && im.complete && im.naturalWidth > 0
          && [Math.max(im.naturalWidth, im.naturalHeight), Number(im.dataset.serial)];
      }, null, { timeout: WAIT })).jsonValue();
      before = serial;
      // 256 px, or the map's own size when it is smaller
      const png = fs.readFileSync(path.join(inDir, 'normals.png'));
      const want = Math.min(256, Math.max(png.readUInt32BE(16), png.readUInt32BE(20)));
      if (w !== want) return `the preview is ${w} px on its longer side, not ${want}`;
    });
    await check('dragging on the normal map turns the light: φ and θ change, a new preview is shown, no light spot is placed, at most two requests in flight', async () => {
      sent = 0;
      most = open.size;
      const phi0 = await page.inputValue('#phi-start');
      const theta0 = await page.inputValue('#theta-start');
      const spots0 = await page.evaluate(() => window.litblitPreview.spots.toJSON().length);
      await page.locator('#normal-preview').scrollIntoViewIfNeeded();
      const box = await page.locator('#normal-preview').boundingBox();
      const x = box.x + box.width / 2, y = box.y + box.height / 2;
      await page.mouse.move(x, y);
      await page.mouse.down();
      for (let i = 1; i <= 25; i++) {
        await page.mouse.move(x + i * box.width / 60, y - i * box.height / 120);
        await page.waitForTimeout(15);
      }
      await page.mouse.up();
      const phi1 = await page.inputValue('#phi-start');
      const theta1 = await page.inputValue('#theta-start');
      if (phi1 === phi0 || theta1 === theta0) return `φ ${phi0} -> ${phi1}, θ ${theta0} -> ${theta1}`;
      const spots1 = await page.evaluate(() => window.litblitPreview.spots.toJSON().length);
      if (spots1 !== spots0) return `the drag placed a light spot (${spots0} -> ${spots1})`;
      // the newest state is asked for once the one in flight is answered
      await page.waitForFunction((b) => {
        const lp = window.litblitPreview;
        const im = document.querySelector('#live-img');
        return !lp.busy && !lp.stale && Number(im.dataset.serial) > b && im.complete;
      }, before, { timeout: WAIT });
      if (most > 2) return `${most} preview requests were in flight at once`;
      note(`the drag sent ${sent} preview requests, at most ${most} in flight`);
      if (sent > 30) return `${sent} requests for a 25-step drag: not debounced`;
    });
    await check('the scrub bar previews another frame', async () => {
      const b = Number(await page.getAttribute('#live-img', 'data-serial'));
      const src0 = await page.getAttribute('#live-img', 'src');
      await page.locator('#live-frame').evaluate((el) => {
        el.value = el.max;
        el.dispatchEvent(new Event('input', { bubbles: true }));
      });
      await page.waitForFunction((n) => Number(document.querySelector('#live-img').dataset.serial) > n &&
        !window.litblitPreview.busy, b, { timeout: WAIT });
      const label = await text('#live-frame-out');
      if (!/^frame 3 of 0–3$/.test(label)) return `the label says "${label}"`;
      if ((await page.getAttribute('#live-img', 'src')) === src0) return 'the same picture';
    });
    await check('screenshot of the live preview (preview.png)', async () => {
      await page.locator('#sec-inputs').screenshot({ path: path.join(outDir, 'preview.png') });
    });

    // 3. render
    phase = 'render';
    let rendered = false;
    rendered = await check(`Render: the progress bar fills and ${FRAMES} thumbnails appear`, async () => {
      // final alone by default; the player below shows clusters too
      await page.check('#layer-clusters');
      await page.click('#render');
      await page.waitForFunction((n) => {
        const p = document.querySelector('#progress');
        return p.max > 0 && p.value >= p.max
          && document.querySelectorAll('#thumbs img.thumb').length === n;
      }, FRAMES, { timeout: 4 * WAIT, polling: 200 }).catch(async (e) => {
        const st = await page.evaluate(() => ({
          value: document.querySelector('#progress').value, max: document.querySelector('#progress').max,
          thumbs: document.querySelectorAll('#thumbs img.thumb').length,
          status: document.querySelector('#status').textContent,
          error: document.querySelector('#error').textContent,
        }));
        fail(`${e.message.split('\n')[0]}; page: ${JSON.stringify(st)}`);
      });
      const pr = await page.evaluate(() => [document.querySelector('#progress').value, document.querySelector('#progress').max]);
      note(`progress ${pr[0]} / ${pr[1]}`);
    });
    let jobId = null;
    if (rendered) {
      await check('every thumbnail loads', async () => {
        await page.waitForFunction(() => [...document.querySelectorAll('#thumbs img.thumb')]
          .every((im) => im.complete && im.naturalWidth > 0), null, { timeout: WAIT });
      });
      await check('#status says the job succeeded', async () => {
        // "succeeded" (the API's word) or "done"; never a failure or a cancel
        const good = (t) => /\b(succeeded|done)\b/i.test(t) && !/fail|cancel|error/i.test(t);
        // a function, not a string: a string predicate is compiled in the
        // page, which the form's CSP (no 'unsafe-eval') refuses with a
        // console error whenever the first look is not already true
        await page.waitForFunction(() => {
          const t = document.querySelector('#status').textContent;
          return /\b(succeeded|done)\b/i.test(t) && !/fail|cancel|error/i.test(t);
        }, null, { timeout: WAIT }).catch(() => {});
        const s = await text('#status');
        if (!good(s)) return `#status is "${s}"`;
        note(`#status: ${s}`);
      });
    } else {
      notOk('the rest of the test', 'skipped: no finished job');
    }

    // 4. the player
    if (rendered) {
      phase = 'player';
      await check('the player shows a frame', async () => {
        await page.waitForFunction(() => {
          const im = document.querySelector('#player');
          return !im.hidden && im.complete && im.naturalWidth > 0;
        }, null, { timeout: WAIT });
        const src = await page.getAttribute('#player', 'src');
        const m = /\/api\/v1\/jobs\/([0-9a-f]{32})\/frames\/\d+\.png/.exec(src || '');
        if (!m) return `#player src "${src}" is not a frame URL`;
        jobId = m[1];
        note(`job ${jobId}`);
      });
      await check('play: aria-pressed turns true and the frame label moves', async () => {
        const before = await text('#frame-label');
        await page.click('#play');
        const pressed = await page.getAttribute('#play', 'aria-pressed');
        if (pressed !== 'true') return `aria-pressed is "${pressed}" after a click`;
        const seen = new Set([before]);
        const t0 = Date.now();
        while (Date.now() - t0 < WAIT && seen.size < 3) {
          seen.add(await text('#frame-label'));
          await page.waitForTimeout(50);
        }
        if (seen.size < 3) return `label only showed ${[...seen].map((s) => `"${s}"`).join(', ')} in ${WAIT / 1000} s`;
        note(`labels seen: ${[...seen].join(' | ')}`);
      });
      await check('pause: aria-pressed turns false and the label stays', async () => {
        await page.click('#play');
        const pressed = await page.getAttribute('#play', 'aria-pressed');
        if (pressed !== 'false') return `aria-pressed is "${pressed}"`;
        const a = await text('#frame-label');
        await page.waitForTimeout(400);
        const b = await text('#frame-label');
        if (a !== b) return `label moved from "${a}" to "${b}" while paused`;
      });
      await check(`scrub to 2: label "frame 2 of 0–${FRAMES - 1}", the image changes`, async () => {
        // from a known other frame, so that the src must change
        await page.fill('#scrub', '0');
        await page.waitForFunction(() => /frames\/0\.png/.test(document.querySelector('#player').src), null, { timeout: WAIT });
        const before = await page.getAttribute('#player', 'src');
        await page.fill('#scrub', '2');
        await page.waitForFunction((n) => document.querySelector('#frame-label').textContent.trim() === `frame 2 of 0–${n - 1}`,
          FRAMES, { timeout: WAIT }).catch(() => {});
        const label = (await text('#frame-label')).trim();
        if (label !== `frame 2 of 0–${FRAMES - 1}`) return `label is "${label}"`;
        const after = await page.getAttribute('#player', 'src');
        if (after === before) return `src stayed "${after}"`;
        if (!/\/frames\/2\.png/.test(after)) return `src "${after}" is not frame 2`;
        await page.waitForFunction(() => document.querySelector('#player').complete
          && document.querySelector('#player').naturalWidth > 0, null, { timeout: WAIT });
      });
      await check('layer "clusters": the same frame as clusters, and it loads', async () => {
        await page.selectOption('#layer', 'clusters');
        await page.waitForFunction(() => /[?&]layer=clusters\b/.test(document.querySelector('#player').src),
          null, { timeout: WAIT }).catch(() => {});
        const src = await page.getAttribute('#player', 'src');
        if (!/[?&]layer=clusters\b/.test(src)) return `src "${src}" has no layer=clusters`;
        if (!/\/frames\/2\.png/.test(src)) return `src "${src}" is not frame 2 any more`;
        await page.waitForFunction(() => document.querySelector('#player').complete, null, { timeout: WAIT });
        if (!(await imgLoaded('#player'))) return 'the clusters image did not load (naturalWidth 0)';
      });
      await check('download the current frame: a PNG', async () => {
        const [dl] = await Promise.all([page.waitForEvent('download', { timeout: WAIT }), page.click('#download-frame')]);
        const f = path.join(outDir, 'frame.png');
        await dl.saveAs(f);
        const b = fs.readFileSync(f);
        if (b.subarray(0, 8).toString('hex') !== '89504e470d0a1a0a') return `${dl.suggestedFilename()} is not a PNG`;
        note(`frame download: ${dl.suggestedFilename()} (${b.length} bytes) from ${dl.url().replace(base, '')}`);
      });
      await check(`download the zip: ${FRAMES} frame_*.png entries`, async () => {
        const [dl] = await Promise.all([page.waitForEvent('download', { timeout: WAIT }), page.click('#download-zip')]);
        const f = path.join(outDir, 'frames.zip');
        await dl.saveAs(f);
        const b = fs.readFileSync(f);
        if (b.subarray(0, 2).toString() !== 'PK') return 'the download does not start with "PK"';
        const names = zipEntries(b);
        const frames = names.filter((n) => /(^|\/)frame_\d{4}\.png$/.test(n));
        note(`zip ${dl.suggestedFilename()}: ${b.length} bytes, ${names.length} entries: ${names.slice(0, 6).join(' ')}${names.length > 6 ? ' ...' : ''}`);
        if (frames.length !== FRAMES) return `${frames.length} frame_*.png entries`;
        // CRCs and local headers too, where Python is at hand
        const py = spawnSync('python3', ['-m', 'zipfile', '-t', f], { encoding: 'utf8' });
        if (py.error) note('python3 not found: zip CRCs not checked');
        else if (py.status !== 0) return `python3 -m zipfile -t: ${(py.stderr || py.stdout).trim()}`;
      });
      await check('recent jobs: the job is listed as succeeded', async () => {
        await page.waitForFunction(() => /succeeded/i.test(document.querySelector('#jobs').textContent),
          null, { timeout: WAIT }).catch(() => {});
        const items = await page.locator('#jobs > li').allInnerTexts();
        if (items.length !== 1) return `${items.length} items in #jobs (one job was submitted)`;
        if (!/succeeded/i.test(items[0])) return `the item says "${items[0].replace(/\s+/g, ' ')}"`;
        for (const b of ['.job-open', '.job-delete'])
          if (await page.locator(`#jobs > li ${b}`).count() !== 1) return `no ${b} button`;
      });
      await check('screenshot of the finished job (finished.png)', async () => {
        await page.selectOption('#layer', 'final');
        await page.waitForFunction(() => {
          const im = document.querySelector('#player');
          return !/layer=(?!final)/.test(im.src) && im.complete && im.naturalWidth > 0;
        }, null, { timeout: WAIT });
        await page.evaluate(() => window.scrollTo(0, 0));
        await page.screenshot({ path: path.join(outDir, 'finished.png') });
      });

      // 4b. the animations: the player's animated WebP, the downloads
      phase = 'animation';
      const asked = (layer) => animAsked.some((a) => a.job === jobId && a.format === 'webp' && a.layer === layer);
      await check('the succeeded job\'s animated WebP is asked for, for each layer the player showed (final, clusters)', async () => {
        await page.waitForFunction(() => document.querySelector('#play').dataset.animation === 'ready', null, { timeout: WAIT });
        for (const l of ['final', 'clusters']) if (!asked(l)) return `no animation.webp?layer=${l} asked for: ${JSON.stringify(animAsked)}`;
      });
      await check('Play shows the animated WebP: image/webp ("RIFF....WEBP"), as large as a frame, animated by the browser, the label moving', async () => {
        const png = Buffer.from(await (await fetch(`${base}/api/v1/jobs/${jobId}/frames/0.png`)).arrayBuffer());
        const fw = png.readUInt32BE(16), fh = png.readUInt32BE(20);
        await page.click('#play');
        // what is shown is read in the evaluation that sees it loaded
        const got = await (await page.waitForFunction(() => {
          const im = document.querySelector('#player');
          const pl = window.litblitPlayer;
          return im.dataset.kind === 'webp' && im.complete && im.naturalWidth > 0
            && [im.src, pl.animURL, im.naturalWidth, im.naturalHeight, document.querySelector('#play').getAttribute('aria-pressed')];
        }, null, { timeout: WAIT })).jsonValue();
        const [src, own, w, h, pressed] = got;
        if (pressed !== 'true') return `aria-pressed is "${pressed}"`;
        if (!src.startsWith('blob:') || src !== own) return `#player src "${src}" is not the player's animation (${own})`;
        if (w !== fw || h !== fh) return `the WebP is ${w}x${h}, a frame ${fw}x${fh}`;
        // its bytes: the blob the src was made of (a fetch of a blob: URL
        // is outside the page's CSP)
        const r = await page.evaluate(async () => {
          const a = window.litblitPlayer.animation('final');
          const head = Array.from(new Uint8Array(await a.blob.slice(0, 12).arrayBuffer()));
          return { type: a.blob.type, head, size: a.blob.size };
        });
        const head = Buffer.from(r.head);
        if (r.type !== 'image/webp') return `the animation's type is "${r.type}"`;
        if (head.toString('latin1', 0, 4) !== 'RIFF' || head.toString('latin1', 8, 12) !== 'WEBP')
          return `the animation starts ${head.toString('hex')}, not RIFF....WEBP`;
        // what the browser paints (a canvas would get the first frame only)
        const pics = new Set(), labels = new Set();
        for (let i = 0; i < 8 && (pics.size < 2 || labels.size < 2); i++) {
          pics.add(crypto.createHash('sha1').update(await page.locator('#player').screenshot()).digest('hex'));
          labels.add(await text('#frame-label'));
          await page.waitForTimeout(30);
        }
        if (await page.getAttribute('#player', 'src') !== src) return 'the WebP was replaced while playing';
        if (pics.size < 2) return 'the player showed one picture in 8 screenshots: not animated';
        if (labels.size < 2) return `the label stayed "${[...labels][0]}"`;
        note(`animated WebP ${w}x${h}, ${r.size} bytes; ${pics.size} pictures, labels ${[...labels].join(' | ')}`);
      });
      await check('pause: the PNG frame at the label\'s position is shown again', async () => {
        await page.click('#play');
        const pressed = await page.getAttribute('#play', 'aria-pressed');
        if (pressed !== 'false') return `aria-pressed is "${pressed}"`;
        const [n, label, w] = await (await page.waitForFunction(() => {
          const im = document.querySelector('#player');
          const m = /\/frames\/(\d+)\.png\?layer=final\b/.exec(im.src);
          return im.dataset.kind === 'png' && m && im.complete && im.naturalWidth > 0
            && [Number(m[1]), document.querySelector('#frame-label').textContent.trim(), im.naturalWidth];
        }, null, { timeout: WAIT })).jsonValue();
        if (label !== `frame ${n} of 0–${FRAMES - 1}`) return `frame ${n} is shown, the label says "${label}"`;
        note(`paused at frame ${n} (${w} px)`);
      });
      const SIGS = {
        webp: [(b) => b.toString('latin1', 0, 4) === 'RIFF' && b.toString('latin1', 8, 12) === 'WEBP', 'RIFF....WEBP'],
        mp4: [(b) => b.toString('latin1', 4, 8) === 'ftyp', '"ftyp" at 4'],
        webm: [(b) => b.subarray(0, 4).toString('hex') === '1a45dfa3', '1A 45 DF A3'],
        gif: [(b) => b.toString('latin1', 0, 6) === 'GIF89a', 'GIF89a'],
      };
      const saved = new Map(); // extension -> {name, bytes}
      await check('Download animation in WebP, MP4, WebM and GIF: "encoding…" while the daemon makes them, then four files', async () => {
        const dls = [];
        const onDl = (d) => dls.push(d);
        page.on('download', onDl);
        try {
          for (const f of Object.keys(SIGS)) {
            await page.selectOption('#anim-format', f);
            await page.click('#download-anim');
          }
          await page.waitForFunction(() => /encoding…/.test(document.querySelector('#anim-status').textContent),
            null, { timeout: WAIT });
          note(`#anim-status: ${await text('#anim-status')}`);
          const t0 = Date.now();
          while (dls.length < 4 && Date.now() - t0 < 2 * WAIT) await page.waitForTimeout(50);
        } finally {
          page.off('download', onDl);
        }
        for (const d of dls) {
          const name = d.suggestedFilename();
          const f = path.join(outDir, 'anim-' + name);
          await d.saveAs(f);
          saved.set(path.extname(name).slice(1), { name, bytes: fs.readFileSync(f) });
        }
        if (dls.length !== 4) return `${dls.length} downloads: ${[...saved.values()].map((v) => v.name).join(', ')}; #anim-status "${await text('#anim-status')}"`;
        if (await visible('#error')) return `#error: ${await text('#error')}`;
      });
      for (const [ext, [isIt, sig]] of Object.entries(SIGS)) {
        await check(`the ${ext} download: ${sig}, its name *-final.${ext}`, async () => {
          const v = saved.get(ext);
          if (!v) return `no *.${ext} among the downloads (${[...saved.values()].map((x) => x.name).join(', ')})`;
          if (!v.name.endsWith(`-final.${ext}`)) return `named "${v.name}"`;
          if (!isIt(v.bytes)) return `${v.name} starts ${v.bytes.subarray(0, 12).toString('hex')}`;
          note(`${v.name}: ${v.bytes.length} bytes`);
        });
      }
      await check('screenshot of the player and its downloads (player.png)', async () => {
        await page.locator('#sec-result').screenshot({ path: path.join(outDir, 'player.png') });
      });
      await check('phone size (390x844): the downloads row fits, no sideways scrolling (player-phone.png)', async () => {
        await page.setViewportSize({ width: 390, height: 844 });
        try {
          await page.waitForTimeout(200);
          await page.locator('#sec-result .downloads').scrollIntoViewIfNeeded();
          await page.locator('#sec-result').screenshot({ path: path.join(outDir, 'player-phone.png') });
          const [w, out] = await page.evaluate(() => [document.documentElement.scrollWidth,
            [...document.querySelectorAll('.downloads a, .downloads select, .downloads button')]
              .filter((e) => { const r = e.getBoundingClientRect(); return r.left < 0 || r.right > 390 || r.width < 40; })
              .map((e) => e.id)]);
          if (w > 391) return `the page is ${w} px wide`;
          if (out.length) return `outside the screen or squeezed: #${out.join(', #')}`;
        } finally {
          await page.setViewportSize({ width: 1280, height: 900 });
        }
      });
    }

    // 5. a bad input: a text file as the exemplar
    phase = 'bad-input';
    await check('a non-PNG exemplar: #error shows a message', async () => {
      await page.setInputFiles('#exemplar-file', {
        name: 'notes.png', mimeType: 'image/png', buffer: Buffer.from('this is not a PNG file\n'),
      });
      await page.waitForFunction(() => {
        const e = document.querySelector('#error');
        return e && !e.hidden && e.offsetParent !== null && e.textContent.trim() !== '';
      }, null, { timeout: WAIT });
      const msg = (await text('#error')).trim();
      if (!/png/i.test(msg)) return `the message "${msg}" does not say what is wrong (no "PNG")`;
      note(`#error: ${msg}`);
    });

    // 6. phone size
    phase = 'phone';
    await check('phone size (390x844): no sideways scrolling (phone.png)', async () => {
      await page.setViewportSize({ width: 390, height: 844 });
      await page.waitForTimeout(200);
      await page.screenshot({ path: path.join(outDir, 'phone.png') });
      const w = await page.evaluate(() => document.documentElement.scrollWidth);
      if (w > 391) return `the page is ${w} px wide`;
    });
    await page.setViewportSize({ width: 1280, height: 900 });

    // 7. a new visit: open the job from the list, then delete it; the sample
    if (rendered && jobId) {
      phase = 'reopen';
      await check('after a reload, "open" in the jobs list shows the job again', async () => {
        await page.goto(base + '/');
        await page.locator('#jobs > li .job-open').first().click({ timeout: WAIT });
        await page.waitForFunction((n) => document.querySelectorAll('#thumbs img.thumb').length === n
          && /frame \d+ of /.test(document.querySelector('#frame-label').textContent), FRAMES, { timeout: WAIT });
        await page.waitForFunction((id) => (document.querySelector('#player').getAttribute('src') || '').includes(id)
          && document.querySelector('#player').naturalWidth > 0, jobId, { timeout: WAIT }).catch(() => {});
        const src = await page.getAttribute('#player', 'src');
        if (!src || !src.includes(jobId)) return `#player src "${src}" is not job ${jobId}`;
      });
      await check('the reopened job\'s animated WebP is asked for again and is ready for Play', async () => {
        await page.waitForFunction(() => document.querySelector('#play').dataset.animation === 'ready', null, { timeout: WAIT });
        if (!animAsked.some((a) => a.job === jobId && a.format === 'webp' && a.layer === 'final' && a.phase === 'reopen'))
          return 'no animation.webp?layer=final asked for after the reload';
      });
      await check('"delete" removes the job from the list and the daemon', async () => {
        await page.locator('#jobs > li .job-delete').first().click();
        await page.waitForFunction(() => document.querySelectorAll('#jobs > li').length === 0, null, { timeout: WAIT });
        const st = (await fetch(`${base}/api/v1/jobs/${jobId}`)).status; // from here, not the page
        if (st !== 404) return `GET /api/v1/jobs/${jobId} answers ${st}`;
      });
    }
    phase = 'sample';
    await check('"Use sample" loads the built-in exemplar and normal map', async () => {
      await page.click('#use-sample');
      await page.waitForFunction(() => {
        const im = document.querySelector('#exemplar-preview');
        return !im.hidden && im.complete && im.naturalWidth > 0 && !document.querySelector('#normal-preview').hidden;
      }, null, { timeout: WAIT });
    });

    // 8. OpenEXR normal maps, the conventions group and the job's warnings
    phase = 'exr';
    const info = await (await fetch(`${base}/api/v1/info`)).json();
    const daemonJob = async (id) => (await fetch(`${base}/api/v1/jobs/${id}`)).json();
    // press Render; resolves to the daemon's answer to the job POST
    const submitJob = async () => {
      const [resp] = await Promise.all([
        page.waitForResponse((r) => r.request().method() === 'POST' && r.url() === `${base}/api/v1/jobs`, { timeout: WAIT }),
        page.click('#render'),
      ]);
      return { status: resp.status(), doc: await resp.json().catch(() => null) };
    };
    // a submitted job until it ends: the page's #status and the daemon agree
    const finished = async (id) => {
      await page.waitForFunction(() => /^Done:/.test(document.querySelector('#status').textContent)
        || document.querySelector('#status').dataset.state === 'failed', null, { timeout: 4 * WAIT, polling: 200 });
      const st = await text('#status');
      const job = await daemonJob(id);
      if (job.status !== 'succeeded') fail(`job ${id} ${job.status}: ${job.error}; #status "${st}"`);
      if (!/^Done:/.test(st)) fail(`#status is "${st}"`);
      return job;
    };
    const shownWarnings = () => page.locator('#warnings .warning-text').allInnerTexts();
    let dxAsset = null;
    const exrReady = await check('an OpenEXR normal map chosen: uploaded as image/x-exr with ?purpose=normals, its name and the daemon\'s size shown instead of a preview', async () => {
      await page.goto(base + '/');
      await page.waitForFunction(() => document.querySelector('#frames')?.value !== ''
        && document.querySelector('#guide-y')?.options.length > 0, null, { timeout: WAIT });
      const accept = await page.getAttribute('#normal-files', 'accept');
      if (!/\.exr\b/.test(accept || '') || !/image\/x-exr/.test(accept)) return `#normal-files accept="${accept}"`;
      await page.setInputFiles('#exemplar-file', path.join(inDir, 'exemplar.png'));
      const before = assetPosts.length;
      await page.setInputFiles('#normal-files', DX_EXR);
      await page.waitForFunction(() => /normals-dx\.exr/.test(document.querySelector('#normal-info').textContent)
        && !document.querySelector('#normal-preview').hidden, null, { timeout: WAIT });
      const infoText = await text('#normal-info');
      if (!NM_SIZE.test(infoText) || !/OpenEXR/.test(infoText)) return `#normal-info says "${infoText}", not OpenEXR and the size /${NM_SIZE.source}/`;
      // (the live preview uploads the exemplar, a PNG, as an asset too)
      const posts = assetPosts.slice(before).filter((p) => p.type !== 'image/png');
      if (posts.length !== 1) return `${posts.length} POST /api/v1/assets for one EXR`;
      if (posts[0].type !== 'image/x-exr') return `the EXR went up as Content-Type "${posts[0].type}"`;
      // as a normal map: one without a normal layer is refused at once
      if (!/[?&]purpose=normals(&|$)/.test(posts[0].url)) return `the EXR went up as ${posts[0].url}, not ?purpose=normals`;
      const resp = await posts[0].req.response();
      if (!resp || (resp.status() !== 201 && resp.status() !== 200)) return `POST /api/v1/assets answered ${resp && resp.status()}`;
      // the asset id is the SHA-256 of the bytes; the size is normals.png's
      const png = fs.readFileSync(path.join(inDir, 'normals.png'));
      dxAsset = {
        id: 'sha256:' + crypto.createHash('sha256').update(fs.readFileSync(DX_EXR)).digest('hex'),
        width: png.readUInt32BE(16), height: png.readUInt32BE(20),
      };
      const c = await page.evaluate(() => {
        const cv = document.querySelector('#normal-preview');
        return { w: cv.width, h: cv.height, label: cv.getAttribute('aria-label') };
      });
      if (c.w * dxAsset.height !== c.h * dxAsset.width) return `the preview is ${c.w}x${c.h}, the map ${dxAsset.width}x${dxAsset.height}`;
      if (!/OpenEXR/.test(c.label || '')) return `the preview's label "${c.label}" does not say it is an OpenEXR map`;
      note(`#normal-info: ${infoText}`);
    });
    if (exrReady) {
      await check('a click on the EXR placeholder places a light spot where clicked', async () => {
        const box = await page.locator('#normal-preview').boundingBox();
        await page.mouse.click(box.x + box.width * 0.25, box.y + box.height * 0.75);
        const n = await page.locator('#local-list > li').count();
        if (n !== 1) return `${n} spots after one click`;
        const x = Number(await page.locator('#local-list input.spot-x').inputValue());
        const y = Number(await page.locator('#local-list input.spot-y').inputValue());
        if (Math.abs(x - 0.25) > 0.02 || Math.abs(y - 0.75) > 0.02) return `the spot is at ${x}, ${y}, not 0.25, 0.75`;
        // the ranges and the new spot's values are the daemon's (/api/v1/info "local")
        const r = await page.locator('#local-list input.spot-radius').evaluate((e) => [e.min, e.max, e.value]);
        if (r.join() !== '0,4,0.1') return `the radius input has min, max, value ${r.join()}, not the daemon's 0, 4, 0.1`;
        await page.locator('#local-list .spot-remove').click();
        if (await page.locator('#local-list > li').count() !== 0) return 'Remove left the spot';
      });
      for (const [sel, v] of [['#frames', EXR_FRAMES], ['#k', K]]) {
        await page.fill(sel, String(v));
        await page.locator(sel).dispatchEvent('change');
      }
      let warned = false;
      await check('Render the DirectX-style EXR: it succeeds and the daemon\'s warning is shown as a status, not an error', async () => {
        const posted = jobPosts.length;
        const r = await submitJob();
        if (r.status !== 202) return `POST /api/v1/jobs answered ${r.status}: ${JSON.stringify(r.doc)}`;
        const body = jobPosts[posted].body.toString('latin1');
        if (!/name="job"/.test(body)) return 'the job POST\'s body could not be read';
        if (/name="normal"/.test(body)) return 'the EXR was sent again as a "normal" part (the job should name the asset)';
        if (r.doc.spec.normals !== dxAsset.id) return `the job's normals are ${JSON.stringify(r.doc.spec.normals)}, not the uploaded ${dxAsset.id}`;
        const job = await finished(r.doc.id);
        if (!job.warnings || !job.warnings.some((w) => /guide\.y/.test(w)))
          return `the daemon gave no guide.y warning for a DirectX-style map: ${JSON.stringify(job.warnings)}`;
        await page.waitForFunction(() => document.querySelectorAll('#warnings .warning-text').length > 0, null, { timeout: WAIT });
        const shown = await shownWarnings();
        if (JSON.stringify(shown) !== JSON.stringify(job.warnings))
          return `#warnings shows ${JSON.stringify(shown)}, the daemon says ${JSON.stringify(job.warnings)}`;
        if (!(await visible('#warnings .warnings'))) return 'the warning is not visible';
        const role = await page.evaluate(() => document.querySelector('#warnings .warning-text').closest('[role="status"], [aria-live="polite"]')?.id || '');
        if (role !== 'warnings') return 'the warning is not in a role="status" region';
        if (await visible('#error')) return `#error is shown: "${await text('#error')}"`;
        warned = true;
        note(`warning: ${shown.join(' | ')}`);
      });
      await check('the conventions group opens: a select per info.choices guide entry, defaults chosen; fov for perspective only; camera for world only', async () => {
        await page.click('#conventions-summary');
        if (!(await page.getAttribute('#conventions', 'open') !== null)) return 'the group did not open';
        for (const [key, c] of Object.entries(info.choices || {})) {
          if (!key.startsWith('guide.')) continue;
          const id = '#guide-' + key.replace(/^guide\./, '').replace(/[^a-z0-9]+/gi, '-');
          const vals = await page.locator(`${id} option`).evaluateAll((os) => os.map((o) => o.value));
          if (JSON.stringify(vals) !== JSON.stringify(c.values)) return `${id} offers ${vals.join(', ')}, info says ${c.values.join(', ')}`;
          const v = await page.inputValue(id);
          if (v !== c.default) return `${id} is "${v}", the default is "${c.default}"`;
        }
        if (!info.choices || !info.choices['guide.y']) return 'info has no choices["guide.y"]';
        if (await visible('#guide-fov')) return 'fov is shown with an orthographic projection';
        await page.selectOption('#guide-projection', 'perspective');
        if (!(await visible('#guide-fov'))) return 'fov is not shown for perspective';
        await page.selectOption('#guide-projection', 'orthographic');
        if (await visible('#guide-fov')) return 'fov is still shown after going back to orthographic';
        if (!(await page.locator('#guide-camera').isDisabled())) return 'the camera is enabled in view space';
        const bad = await unlabelled();
        if (bad.length) return 'unlabelled: ' + bad.join(', ');
      });
      await check('screenshot of the conventions group and a warning (conventions.png)', async () => {
        if (!warned) return 'no warning to show';
        await page.screenshot({ path: path.join(outDir, 'conventions.png'), fullPage: true });
      });
      await check('phone size with the group open and a warning: no sideways scrolling', async () => {
        await page.setViewportSize({ width: 390, height: 844 });
        await page.waitForTimeout(200);
        const w = await page.evaluate(() => document.documentElement.scrollWidth);
        await page.setViewportSize({ width: 1280, height: 900 });
        if (w > 391) return `the page is ${w} px wide`;
      });
      await check('the warning\'s "Set guide.y to down" button sets the guide.y select', async () => {
        if (!warned) return 'no warning shown';
        const b = page.locator('#warnings .warning-fix', { hasText: 'guide.y' });
        if (await b.count() !== 1) return `${await b.count()} "Set guide.y ..." buttons`;
        await b.click();
        const v = await page.inputValue('#guide-y');
        if (v !== 'down') return `#guide-y is "${v}" after the click`;
        if (!(await b.isDisabled())) return 'the button is still enabled';
        await page.selectOption('#guide-y', 'up'); // back: the next check sets it itself
      });
      await check('guide.y down: the job sends "guide": {"y": "down"} only and renders without a warning', async () => {
        await page.selectOption('#guide-y', 'down');
        const rest = await page.locator('#rest-json').textContent(); // in a closed <details>
        if (!rest.includes('"guide":{"y":"down"}')) return `the REST call has no "guide":{"y":"down"}: ${rest.slice(0, 300)}`;
        const posted = jobPosts.length;
        const r = await submitJob();
        if (r.status !== 202) return `POST /api/v1/jobs answered ${r.status}: ${JSON.stringify(r.doc)}`;
        const sent = /name="job"[^]*?\r\n\r\n([^]*?)\r\n--/.exec(jobPosts[posted].body.toString('utf8'));
        const guide = sent ? JSON.parse(sent[1]).guide : undefined;
        if (JSON.stringify(guide) !== '{"y":"down"}') return `the job part's guide is ${JSON.stringify(guide)}`;
        const job = await finished(r.doc.id);
        if (job.spec.guide.y !== 'down') return `the daemon's spec has guide.y "${job.spec.guide.y}"`;
        if (job.warnings.length) return `the daemon still warns: ${JSON.stringify(job.warnings)}`;
        const shown = await shownWarnings();
        if (shown.length) return `#warnings still shows ${JSON.stringify(shown)}`;
      });
      const wexr = fs.readFileSync(WORLD_EXR);
      const camText = fs.readFileSync(CAMERA, 'utf8');
      phase = 'bad-input';
      await check('a truncated EXR: refused with the daemon\'s message, the map before stays', async () => {
        await page.setInputFiles('#normal-files', {
          name: 'cut.exr', mimeType: 'image/x-exr', buffer: wexr.subarray(0, Math.floor(wexr.length / 2)),
        });
        await page.waitForFunction(() => !document.querySelector('#error').hidden
          && document.querySelector('#normal-slot').classList.contains('invalid'), null, { timeout: WAIT });
        const msg = (await text('#error')).trim();
        if (!/^normal part \("cut\.exr"\): .*OpenEXR/.test(msg)) return `#error says "${msg}"`;
        const infoText = await text('#normal-info');
        if (!/normals-dx\.exr/.test(infoText)) return `#normal-info says "${infoText}"`;
        note(`#error: ${msg}`);
      });
      phase = 'exr';
      await check('a world-space EXR dropped on the normal-map slot: uploaded and shown', async () => {
        await page.selectOption('#guide-y', 'up');
        const dt = await page.evaluateHandle(({ b64, name }) => {
          const bin = atob(b64);
          const bytes = new Uint8Array(bin.length);
          for (let i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
          const d = new DataTransfer();
          d.items.add(new File([bytes], name));
          return d;
        }, { b64: wexr.toString('base64'), name: 'normals-world.exr' });
        const before = assetPosts.length;
        await page.dispatchEvent('#normal-preview', 'drop', { dataTransfer: dt });
        // the map's size, not "Checking normals-world.exr with the daemon…",
        // which is shown before the upload starts
        await page.waitForFunction(() => /normals-world\.exr · .*OpenEXR/.test(document.querySelector('#normal-info').textContent),
          null, { timeout: WAIT });
        const posts = assetPosts.slice(before);
        if (posts.length !== 1 || posts[0].type !== 'image/x-exr') return `uploads: ${JSON.stringify(posts.map((p) => p.type))}`;
        const ex = await text('#exemplar-info');
        if (!/exemplar\.png/.test(ex)) return `the dropped EXR replaced the exemplar: #exemplar-info "${ex}"`;
      });
      await check('space world: the camera field is enabled and required; text that is not JSON is refused next to it, nothing sent', async () => {
        await page.selectOption('#guide-space', 'world');
        if (await page.locator('#guide-camera').isDisabled()) return 'the camera is disabled in world space';
        if (!(await page.locator('#guide-camera').evaluate((t) => t.required))) return 'the camera is not required';
        await page.fill('#guide-camera', '[[1, 0, 0, 0], [0, 1');
        const posted = jobPosts.length;
        await page.click('#render');
        await page.waitForFunction(() => !document.querySelector('#error').hidden, null, { timeout: WAIT });
        const msg = (await text('#error')).trim();
        if (!/guide\.camera/.test(msg) || !/JSON/.test(msg)) return `#error says "${msg}"`;
        const inline = (await page.locator('#field-guide-camera .field-error').allInnerTexts()).join(' ');
        if (inline.trim() !== msg) return `next to the field: "${inline}", #error: "${msg}"`;
        if (await page.getAttribute('#guide-camera', 'aria-invalid') !== 'true') return 'the camera is not marked invalid';
        if (jobPosts.length !== posted) return 'the job was sent anyway';
      });
      phase = 'bad-input';
      await check('a camera that is JSON but not a matrix: the daemon\'s message, which names guide.camera, is shown next to the field', async () => {
        await page.fill('#guide-camera', '[[1, 0, 0], [0, 1, 0]]');
        const r = await submitJob();
        if (r.status !== 422 || !r.doc || !r.doc.error) return `POST /api/v1/jobs answered ${r.status}: ${JSON.stringify(r.doc)}`;
        if (r.doc.error.field !== 'guide.camera') return `the daemon's field is "${r.doc.error.field}"`;
        await page.waitForFunction(() => !document.querySelector('#error').hidden
          && document.querySelector('#field-guide-camera .field-error'), null, { timeout: WAIT });
        const inline = (await page.locator('#field-guide-camera .field-error').innerText()).trim();
        if (inline !== r.doc.error.message) return `next to the field: "${inline}"; the daemon: "${r.doc.error.message}"`;
        if (await page.getAttribute('#guide-camera', 'aria-invalid') !== 'true') return 'the camera is not marked invalid';
        const focused = await page.evaluate(() => document.activeElement && document.activeElement.id);
        if (focused !== 'guide-camera') return `focus is on #${focused}`;
        note(`#error: ${r.doc.error.message}`);
      });
      phase = 'exr';
      await check('the camera from a .json file (Load .json…) fills the field', async () => {
        await page.setInputFiles('#camera-file', CAMERA);
        await page.waitForFunction(() => document.querySelector('#guide-camera').value.includes('0.939693'), null, { timeout: WAIT });
        const v = JSON.parse(await page.inputValue('#guide-camera'));
        if (JSON.stringify(v) !== JSON.stringify(JSON.parse(camText))) return `the field holds ${JSON.stringify(v)}`;
      });
      await check('the Blender add-on\'s job.json (guide.camera, a matrix per frame) loaded for the guide: its matrices; a .json without one: refused next to the field, naming guide.camera and the file', async () => {
        const want = JSON.parse(camText);
        const job = { exemplar: 'exemplar.png', normals: ['n_0001.exr', 'n_0002.exr'], frames: 2,
          guide: { space: 'world', layer: 'ViewLayer.Normal', projection: 'orthographic', camera: [want, want] } };
        await page.setInputFiles('#camera-file', { name: 'job.json', mimeType: 'application/json', buffer: Buffer.from(JSON.stringify(job)) });
        await page.waitForFunction(() => document.querySelector('#guide-camera').value.startsWith('[\n'), null, { timeout: WAIT });
        const v = JSON.parse(await page.inputValue('#guide-camera'));
        if (JSON.stringify(v) !== JSON.stringify([want, want])) return `the field holds ${JSON.stringify(v)}`;
        await page.setInputFiles('#camera-file', { name: 'empty.json', mimeType: 'application/json', buffer: Buffer.from('{}') });
        await page.waitForFunction(() => document.querySelector('#field-guide-camera .field-error'), null, { timeout: WAIT });
        const msg = (await page.locator('#field-guide-camera .field-error').innerText()).trim();
        if (!/^guide\.camera: empty\.json holds no 4×4 /.test(msg)) return `next to the field: "${msg}"`;
        if (await page.inputValue('#guide-camera') !== '') return 'the matrices before are still in the field';
        note(`next to the field: ${msg}`);
      });
      await check('world space with the camera pasted: the job renders (succeeded) with the camera, no warning', async () => {
        await page.fill('#guide-camera', '');
        await page.locator('#guide-camera').focus();
        await page.keyboard.insertText(camText);
        const r = await submitJob();
        if (r.status !== 202) return `POST /api/v1/jobs answered ${r.status}: ${JSON.stringify(r.doc)}`;
        const job = await finished(r.doc.id);
        const want = JSON.parse(camText);
        const got = job.spec.guide.camera;
        const flat = (m) => (Array.isArray(m) && Array.isArray(m[0]) && Array.isArray(m[0][0]) ? m[0] : m).flat();
        if (job.spec.guide.space !== 'world' || !got || flat(got).length !== 16
          || flat(got).some((x, i) => Math.abs(x - flat(want)[i]) > 1e-9))
          return `the daemon's spec.guide is ${JSON.stringify(job.spec.guide)}`;
        if (job.warnings.length) return `the daemon warns: ${JSON.stringify(job.warnings)}`;
        const shown = await shownWarnings();
        if (shown.length) return `#warnings shows ${JSON.stringify(shown)}`;
        if (await visible('#error')) return `#error is shown: "${await text('#error')}"`;
      });
    } else {
      notOk('the rest of the OpenEXR checks', 'skipped: no EXR map in the form');
    }

    // 8b. the exemplar normal map: a painting of the upper half of a
    // sphere with its own normal map (made here), its coverage picture,
    // the live preview and the job carrying it, the coverage warning
    phase = 'exemplar-normals';
    const exnInfo = await (await fetch(`${base}/api/v1/info`)).json();
    const half = halfSphere(EXN_SIDE);
    fs.writeFileSync(path.join(outDir, 'painted-half.png'), half.painting);
    fs.writeFileSync(path.join(outDir, 'painted-half_normals.png'), half.normals);
    const exnId = 'sha256:' + crypto.createHash('sha256').update(half.normals).digest('hex');
    const previews = []; // the job documents of the preview requests
    const coverages = []; // the coverage pictures the page asked for: [url, status]
    page.on('response', (r) => {
      if (/\/api\/v1\/assets\/[^/]+\/coverage\.png/.test(r.url())) coverages.push([r.url().replace(base, ''), r.status()]);
    });
    page.on('request', (req) => {
      if (req.method() !== 'POST' || !req.url().endsWith('/api/v1/preview')) return;
      try {
        previews.push(JSON.parse(req.postData() || '{}').job || {});
      } catch { previews.push({}); }
    });
    // the job of the next preview request (after `n` of them) once its
    // answer is shown
    const nextPreview = async (n) => {
      await page.waitForFunction((k) => {
        const lp = window.litblitPreview;
        const im = document.querySelector('#live-img');
        return lp.asked > k && !lp.busy && !lp.stale && Number(im.dataset.serial) === lp.asked
          && im.complete && im.naturalWidth > 0;
      }, n, { timeout: 2 * WAIT });
      return previews[previews.length - 1];
    };
    // two pixels of the coverage sphere shown: above and below the equator
    const coveragePixels = () => page.evaluate(() => {
      const im = document.querySelector('#exn-coverage');
      if (!im || im.offsetParent === null || !im.complete || !im.naturalWidth) return null;
      const c = document.createElement('canvas');
      c.width = im.naturalWidth; c.height = im.naturalHeight;
      const g = c.getContext('2d');
      g.drawImage(im, 0, 0);
      const at = (x, y) => Array.from(g.getImageData(x, y, 1, 1).data);
      return { up: at(64, 30), down: at(64, 98) };
    });
    const white = (p) => p[0] > 230 && p[1] > 230 && p[2] > 230 && p[3] > 230;
    await check('a daemon without exemplar_guide choices (an older one): no exemplar normal map slot', async () => {
      const older = JSON.parse(JSON.stringify(exnInfo));
      for (const k of Object.keys(older.choices || {})) if (k.startsWith('exemplar_guide.')) delete older.choices[k];
      const route = `${base}/api/v1/info`;
      await page.route(route, (r) => r.fulfill({ status: 200, contentType: 'application/json', body: JSON.stringify(older) }));
      try {
        await page.goto(base + '/');
        await page.waitForFunction(() => document.querySelector('#frames')?.value !== '', null, { timeout: WAIT });
        if (await visible('#exn-box')) return 'the slot is shown';
        if (await page.locator('#exn-file').evaluate((e) => e.closest('[hidden]') === null)) return '#exn-file is not in a hidden box';
      } finally {
        await page.unroute(route);
      }
    });
    const exnReady = await check('an exemplar normal map chosen beside a painted half sphere: uploaded as a PNG with ?purpose=normals, its name and size shown', async () => {
      await page.goto(base + '/');
      await page.waitForFunction(() => document.querySelector('#frames')?.value !== ''
        && document.querySelector('#mode')?.options.length > 0, null, { timeout: WAIT });
      for (const k of ['exemplar_guide.y', 'exemplar_guide.z'])
        if (!exnInfo.choices || !exnInfo.choices[k]) return `info has no choices["${k}"]`;
      const hint = await text('#exn-hint');
      if (!/normal map of the painted image/.test(hint)) return `the hint says "${hint}"`;
      await page.setInputFiles('#exemplar-file', { name: 'painted-half.png', mimeType: 'image/png', buffer: half.painting });
      await page.setInputFiles('#normal-files', path.join(inDir, 'normals.png'));
      for (const [sel, v] of [['#frames', EXR_FRAMES], ['#k', K]]) {
        await page.fill(sel, String(v));
        await page.locator(sel).dispatchEvent('change');
      }
      if (await visible('#exn-clear')) return 'Clear is shown without a map';
      const before = assetPosts.length;
      await page.setInputFiles('#exn-file', { name: 'painted-half_normals.png', mimeType: 'image/png', buffer: half.normals });
      await page.waitForFunction(() => /painted-half_normals\.png · /.test(document.querySelector('#exn-info').textContent),
        null, { timeout: WAIT });
      const info = await text('#exn-info');
      if (!new RegExp(`${EXN_SIDE}\\s*×\\s*${EXN_SIDE}`).test(info)) return `#exn-info says "${info}"`;
      const posts = assetPosts.slice(before).filter((p) => /[?&]purpose=normals(&|$)/.test(p.url));
      if (posts.length !== 1) return `${posts.length} POST /api/v1/assets?purpose=normals for the map: ${JSON.stringify(assetPosts.slice(before).map((p) => p.url))}`;
      if (posts[0].type !== 'image/png') return `the map went up as "${posts[0].type}"`;
      const resp = await posts[0].req.response();
      if (!resp || (resp.status() !== 201 && resp.status() !== 200)) return `POST ${posts[0].url} answered ${resp && resp.status()}`;
      if ((await resp.json()).id !== exnId) return 'the asset id is not the SHA-256 of the map';
      if (!(await visible('#exn-clear'))) return 'no Clear button';
      note(`#exn-info: ${info}`);
    });
    if (exnReady) {
      await check('the coverage sphere loads: GET /api/v1/assets/{id}/coverage.png, 128 px, with an alt text', async () => {
        const w = await (await page.waitForFunction(() => {
          const im = document.querySelector('#exn-coverage');
          return im && im.offsetParent !== null && im.complete && im.naturalWidth > 0 && im.naturalWidth;
        }, null, { timeout: WAIT })).jsonValue();
        if (w !== 128) return `the coverage picture is ${w} px wide`;
        if (JSON.stringify(coverages) !== JSON.stringify([[`/api/v1/assets/${exnId}/coverage.png`, 200]]))
          return `the coverage pictures asked for: ${JSON.stringify(coverages)}`;
        const alt = await page.getAttribute('#exn-coverage', 'alt');
        if (!/normals/.test(alt || '') || !/sphere/.test(alt)) return `its alt text is "${alt}"`;
        // the covered normals (the upper half) white, the others not
        const px = await coveragePixels();
        if (!px || !white(px.up) || white(px.down)) return `above the equator ${px && px.up}, below ${px && px.down}: not the upper half white`;
        await page.locator('#drop-zone').screenshot({ path: path.join(outDir, 'exemplar-normals.png') });
      });
      await check('its conventions: exemplar_guide.y and .z selects beside it, as info.choices says', async () => {
        for (const k of ['y', 'z']) {
          const sel = page.locator(`#exn-box select[data-key="exemplar_guide.${k}"]`);
          if (await sel.count() !== 1 || !(await sel.isVisible())) return `no visible exemplar_guide.${k} select beside the map`;
          const vals = await sel.locator('option').evaluateAll((os) => os.map((o) => o.value));
          const c = exnInfo.choices[`exemplar_guide.${k}`];
          if (JSON.stringify(vals) !== JSON.stringify(c.values) || await sel.inputValue() !== c.default)
            return `exemplar_guide.${k} offers ${vals.join(', ')} (${await sel.inputValue()}), info says ${c.values.join(', ')} (${c.default})`;
        }
        const bad = await unlabelled();
        if (bad.length) return 'unlabelled: ' + bad.join(', ');
      });
      await check('the live preview sends exemplar_normals (the asset id), and exemplar_guide when changed', async () => {
        let job = await nextPreview(0);
        if (job.exemplar_normals !== exnId) return `the preview's job has exemplar_normals ${JSON.stringify(job.exemplar_normals)}`;
        if ('exemplar_guide' in job) return `exemplar_guide sent at its defaults: ${JSON.stringify(job.exemplar_guide)}`;
        const n = await page.evaluate(() => window.litblitPreview.asked);
        try {
          await page.selectOption('#exn-box select[data-key="exemplar_guide.y"]', 'down');
          job = await nextPreview(n);
          if (JSON.stringify(job.exemplar_guide) !== '{"y":"down"}' || job.exemplar_normals !== exnId)
            return `after y down the preview sends ${JSON.stringify({ exemplar_normals: job.exemplar_normals, exemplar_guide: job.exemplar_guide })}`;
          const rest = await page.locator('#rest-json').textContent();
          if (!rest.includes(`"exemplar_normals":"${exnId}","exemplar_guide":{"y":"down"}`)) return `the REST call: ${rest.slice(0, 300)}`;
          // the coverage sphere read the same way: the lower half white now
          let px = null;
          for (const t0 = Date.now(); Date.now() - t0 < WAIT; await page.waitForTimeout(100)) {
            px = await coveragePixels();
            if (px && white(px.down) && !white(px.up)) break;
          }
          const last = coverages[coverages.length - 1] || [];
          if (last[0] !== `/api/v1/assets/${exnId}/coverage.png?y=down` || last[1] !== 200)
            return `after y down the coverage pictures asked for: ${JSON.stringify(coverages)}`;
          if (!px || !white(px.down) || white(px.up)) return `read with y down, above the equator ${px && px.up}, below ${px && px.down}: not the lower half white`;
          const m = await page.evaluate(() => window.litblitPreview.asked);
          await page.selectOption('#exn-box select[data-key="exemplar_guide.y"]', exnInfo.choices['exemplar_guide.y'].default);
          await nextPreview(m);
        } finally { // the next checks expect the default
          await page.selectOption('#exn-box select[data-key="exemplar_guide.y"]', exnInfo.choices['exemplar_guide.y'].default);
        }
      });
      await check('exemplar_guide.space world (under "More"): the camera field is shown and required, no coverage picture (it needs the camera); view again: the sphere is back', async () => {
        await page.click('#exn-more > summary');
        const space = page.locator('#exn-box select[data-key="exemplar_guide.space"]');
        if (!(await space.isVisible())) return 'no visible exemplar_guide.space select under More';
        const bad = await unlabelled();
        if (bad.length) return 'unlabelled: ' + bad.join(', ');
        if (await visible('#exn-camera')) return 'the camera is shown in view space';
        try {
          await space.selectOption('world');
          await page.waitForFunction(() => /no coverage picture for world space/.test(document.querySelector('#exn-info').textContent),
            null, { timeout: WAIT }).catch(() => {});
          const info = await text('#exn-info');
          if (!/no coverage picture for world space/.test(info)) return `#exn-info says "${info}"`;
          if (await visible('#exn-coverage')) return 'the coverage sphere is still shown';
          if (!(await visible('#exn-camera')) || !(await page.locator('#exn-camera').evaluate((t) => t.required)))
            return 'the camera is not shown and required';
          const rest = await page.locator('#rest-json').textContent();
          if (!/^exemplar_guide\.camera: /.test(rest)) return `the REST call says "${rest.slice(0, 200)}"`;
          await page.locator('#exn-box').screenshot({ path: path.join(outDir, 'exemplar-normals-more.png') });
          await space.selectOption('view');
          await page.waitForFunction(() => {
            const im = document.querySelector('#exn-coverage');
            return im.offsetParent !== null && im.complete && im.naturalWidth === 128;
          }, null, { timeout: WAIT });
        } finally {
          await space.selectOption('view');
          await page.evaluate(() => { document.querySelector('#exn-more').open = false; });
        }
      });
      await check('Render: the job names the map (no part sent again), renders, and its coverage warning is shown', async () => {
        const posted = jobPosts.length;
        const r = await submitJob();
        if (r.status !== 202) return `POST /api/v1/jobs answered ${r.status}: ${JSON.stringify(r.doc)}`;
        const body = jobPosts[posted].body.toString('utf8');
        const sent = /name="job"[^]*?\r\n\r\n([^]*?)\r\n--/.exec(body);
        const doc = sent ? JSON.parse(sent[1]) : {};
        if (doc.exemplar_normals !== exnId) return `the job part's exemplar_normals is ${JSON.stringify(doc.exemplar_normals)}`;
        if ('exemplar_guide' in doc) return `exemplar_guide sent at its defaults: ${JSON.stringify(doc.exemplar_guide)}`;
        if (/name="exemplar_normals"/.test(body)) return 'the map was sent again as a part';
        if (r.doc.spec.exemplar_normals !== exnId) return `the daemon's spec has exemplar_normals ${JSON.stringify(r.doc.spec.exemplar_normals)}`;
        const job = await finished(r.doc.id);
        const cov = (job.warnings || []).filter((w) => /^the exemplar shows \d+ % of the normals frame \d+ needs/.test(w));
        if (cov.length !== 1) return `the daemon's warnings: ${JSON.stringify(job.warnings)}`;
        await page.waitForFunction(() => document.querySelectorAll('#warnings .warning-text').length > 0, null, { timeout: WAIT });
        const shown = await shownWarnings();
        if (JSON.stringify(shown) !== JSON.stringify(job.warnings))
          return `#warnings shows ${JSON.stringify(shown)}, the daemon says ${JSON.stringify(job.warnings)}`;
        if (!(await visible('#warnings .warnings'))) return 'the warning is not visible';
        const head = await text('#warnings .warnings-note');
        if (/conventions/.test(head)) return `the warning's note says "${head}" (a coverage warning is not about the conventions)`;
        if (await visible('#error')) return `#error is shown: "${await text('#error')}"`;
        note(`warning: ${cov[0]}`);
      });
      phase = 'bad-input'; // the HEAD below answers 404
      await check('a map the daemon no longer holds (HEAD 404) goes again as an "exemplar_normals" part, and the job has it', async () => {
        const url = `${base}/api/v1/assets/${exnId}`;
        await page.route(url, (r) => (r.request().method() === 'HEAD' ? r.fulfill({ status: 404 }) : r.continue()));
        try {
          const posted = jobPosts.length;
          const r = await submitJob();
          if (r.status !== 202) return `POST /api/v1/jobs answered ${r.status}: ${JSON.stringify(r.doc)}`;
          const body = jobPosts[posted].body.toString('latin1');
          if (!/name="exemplar_normals"; filename="painted-half_normals\.png"\r\nContent-Type: image\/png/.test(body))
            return 'no "exemplar_normals" part (image/png) in the job POST';
          const sent = /name="job"[^]*?\r\n\r\n([^]*?)\r\n--/.exec(body);
          const doc = sent ? JSON.parse(sent[1]) : {};
          if ('exemplar_normals' in doc) return `the job part still names ${doc.exemplar_normals}`;
          if (r.doc.spec.exemplar_normals !== exnId) return `the daemon's spec has exemplar_normals ${JSON.stringify(r.doc.spec.exemplar_normals)}`;
          await finished(r.doc.id);
        } finally {
          await page.unroute(url);
        }
      });
      phase = 'exemplar-normals';
      await check('phone size with the exemplar normal map: no sideways scrolling (exemplar-normals-phone.png)', async () => {
        await page.setViewportSize({ width: 390, height: 844 });
        await page.waitForTimeout(200);
        await page.locator('#drop-zone').screenshot({ path: path.join(outDir, 'exemplar-normals-phone.png') });
        const w = await page.evaluate(() => document.documentElement.scrollWidth);
        await page.setViewportSize({ width: 1280, height: 900 });
        if (w > 391) return `the page is ${w} px wide`;
      });
      await check('a map of another size than the exemplar: refused, naming exemplar_normals and both sizes; the map before stays', async () => {
        const posts = assetPosts.length;
        const small = halfSphere(EXN_SIDE / 2).normals;
        await page.setInputFiles('#exn-file', { name: 'small_normals.png', mimeType: 'image/png', buffer: small });
        await page.waitForFunction(() => !document.querySelector('#error').hidden, null, { timeout: WAIT });
        const msg = (await text('#error')).trim();
        const want = `exemplar_normals part ("small_normals.png"): is ${EXN_SIDE / 2}x${EXN_SIDE / 2}, the exemplar is ${EXN_SIDE}x${EXN_SIDE}`;
        if (msg !== want) return `#error says "${msg}", not "${want}"`;
        if (assetPosts.length !== posts) return 'it was uploaded anyway';
        const info = await text('#exn-info');
        if (!/painted-half_normals\.png/.test(info)) return `#exn-info says "${info}"`;
        if (await page.getAttribute('#exn-file', 'aria-invalid') !== 'true') return 'the input is not marked invalid';
        note(`#error: ${msg}`);
      });
      phase = 'bad-input'; // the coverage route answers 422
      await check('the painting itself chosen as its normal map: the daemon\'s words (422) instead of the coverage sphere, the box marked', async () => {
        const seen = coverages.length;
        await page.setInputFiles('#exn-file', { name: 'painted-half.png', mimeType: 'image/png', buffer: half.painting });
        await page.waitForFunction(() => /^painted-half\.png · .* · no coverage picture: /.test(document.querySelector('#exn-info').textContent),
          null, { timeout: WAIT }).catch(() => {});
        const info = await text('#exn-info');
        if (!/^painted-half\.png · .* · no coverage picture: \S/.test(info)) return `#exn-info says "${info}"`;
        const asked = coverages.slice(seen);
        if (asked.length !== 1 || asked[0][1] !== 422) return `the coverage answers: ${JSON.stringify(asked)}`;
        if (await visible('#exn-coverage')) return 'a coverage sphere is shown';
        if (!(await page.locator('#exn-box').evaluate((b) => b.classList.contains('invalid')))) return 'the box is not marked';
        note(`#exn-info: ${info}`);
      });
      phase = 'exemplar-normals';
      await check('Clear: the map and its sphere go, the preview and the job no longer name it', async () => {
        const n = await page.evaluate(() => window.litblitPreview.asked);
        await page.click('#exn-clear');
        if (await visible('#exn-coverage')) return 'the coverage sphere is still shown';
        if (await visible('#exn-clear')) return 'Clear is still shown';
        const job = await nextPreview(n);
        if ('exemplar_normals' in job) return `the preview still sends exemplar_normals ${job.exemplar_normals}`;
        if ((await page.locator('#rest-json').textContent()).includes('exemplar_normals')) return 'the REST call still names it';
        const info = await text('#exn-info');
        if (!/^No file chosen/.test(info)) return `#exn-info says "${info}"`;
      });
      await check('the Blender add-on\'s paint_3.png and paint_3_normals.png dropped together: the exemplar and its normal map', async () => {
        const dt = await page.evaluateHandle(({ a, b }) => {
          const file = (b64, name) => new File([Uint8Array.from(atob(b64), (c) => c.charCodeAt(0))], name, { type: 'image/png' });
          const d = new DataTransfer();
          d.items.add(file(b, 'paint_3_normals.png'));
          d.items.add(file(a, 'paint_3.png'));
          return d;
        }, { a: half.painting.toString('base64'), b: half.normals.toString('base64') });
        await page.dispatchEvent('#drop-zone', 'drop', { dataTransfer: dt });
        await page.waitForFunction(() => /^paint_3_normals\.png · /.test(document.querySelector('#exn-info').textContent)
          && /^paint_3\.png · /.test(document.querySelector('#exemplar-info').textContent), null, { timeout: WAIT });
        const nm = await text('#normal-info');
        if (!/^normals\.png/.test(nm)) return `the normal maps changed: #normal-info "${nm}"`;
        const shown = await page.waitForFunction(() => {
          const im = document.querySelector('#exn-coverage');
          return im.offsetParent !== null && im.complete && im.naturalWidth === 128;
        }, null, { timeout: WAIT }).then(() => true, () => false);
        if (!shown) return 'its coverage sphere is not shown';
      });
      await check('an OpenEXR exemplar normal map (Blender-style, by tests/exrgen from the PNG): uploaded as image/x-exr with ?purpose=normals, shown as OpenEXR, its coverage the upper half', async () => {
        if (!process.env.EXRGEN) return 'EXRGEN is not set (run through run.sh)';
        const png = path.join(outDir, 'painted-half_normals.png');
        const exr = path.join(outDir, 'painted-half_normals.exr');
        const gen = spawnSync(process.env.EXRGEN, [png, exr, '--half'], { encoding: 'utf8' });
        if (gen.status !== 0) return `exrgen: ${(gen.stderr || gen.stdout || String(gen.error)).trim()}`;
        const before = assetPosts.length, seen = coverages.length;
        await page.setInputFiles('#exn-file', exr);
        await page.waitForFunction(() => /^painted-half_normals\.exr · /.test(document.querySelector('#exn-info').textContent),
          null, { timeout: WAIT });
        const info = await text('#exn-info');
        if (!/OpenEXR/.test(info) || !new RegExp(`${EXN_SIDE}\\s*×\\s*${EXN_SIDE}`).test(info)) return `#exn-info says "${info}"`;
        const posts = assetPosts.slice(before);
        if (posts.length !== 1 || posts[0].type !== 'image/x-exr' || !/[?&]purpose=normals(&|$)/.test(posts[0].url))
          return `uploads: ${JSON.stringify(posts.map((p) => [p.type, p.url]))}`;
        let px = null;
        for (const t0 = Date.now(); Date.now() - t0 < WAIT; await page.waitForTimeout(100)) {
          px = coverages.length > seen ? await coveragePixels() : null;
          if (px && white(px.up) && !white(px.down)) break;
        }
        if (!px || !white(px.up) || white(px.down)) return `above the equator ${px && px.up}, below ${px && px.down}: not the upper half white`;
        note(`#exn-info: ${info}`);
      });
      // the exemplar normal map in world space, seen by camera.json (as
      // run.sh makes normals-world.exr), its camera loaded from that file
      const camMatrix = JSON.parse(fs.readFileSync(CAMERA, 'utf8'));
      const exnSpace = page.locator('#exn-box select[data-key="exemplar_guide.space"]');
      const exnWorld = await check('a world-space exemplar normal map (tests/exrgen --camera) with its camera from camera.json: "Load .json…" beside exemplar_guide.camera, labelled, reached and opened from the keyboard; the job\'s spec has the file\'s matrix', async () => {
        if (!process.env.EXRGEN) return 'EXRGEN is not set (run through run.sh)';
        const png = path.join(outDir, 'painted-half_normals.png');
        const exr = path.join(outDir, 'painted-half_normals-world.exr');
        const gen = spawnSync(process.env.EXRGEN, [png, exr, '--camera', CAMERA], { encoding: 'utf8' });
        if (gen.status !== 0) return `exrgen: ${(gen.stderr || gen.stdout || String(gen.error)).trim()}`;
        await page.setInputFiles('#exn-file', exr);
        await page.waitForFunction(() => /^painted-half_normals-world\.exr · /.test(document.querySelector('#exn-info').textContent),
          null, { timeout: WAIT });
        await page.evaluate(() => { document.querySelector('#exn-more').open = true; });
        await exnSpace.selectOption('world');
        if (await page.locator('#exn-camera-file').count() !== 1) return 'no #exn-camera-file beside the exemplar\'s camera';
        const bad = await unlabelled();
        if (bad.length) return 'unlabelled: ' + bad.join(', ');
        const name = await page.locator('#exn-camera-file').evaluate((e) => (e.getAttribute('aria-labelledby') || '')
          .split(/\s+/).map((id) => document.getElementById(id)?.textContent.trim() || '').join(' '));
        if (!/Load \.json/.test(name) || !/Camera matrix/.test(name)) return `#exn-camera-file is labelled "${name}"`;
        // Shift+Tab from the textarea reaches it; Space opens the file chooser
        await page.focus('#exn-camera');
        await page.keyboard.press('Shift+Tab');
        const focused = await page.evaluate(() => document.activeElement && document.activeElement.id);
        if (focused !== 'exn-camera-file') return `Shift+Tab from #exn-camera goes to #${focused}`;
        // (Space again if the chooser did not come: on a loaded machine
        // the first press was seen to be lost once in a few runs)
        let chooser = null;
        for (let tries = 0; !chooser && tries < 3; tries++) {
          await page.focus('#exn-camera-file');
          [chooser] = await Promise.all([
            page.waitForEvent('filechooser', { timeout: WAIT / 3 }).catch(() => null),
            page.keyboard.press('Space')]);
        }
        if (!chooser) return 'Space on #exn-camera-file opened no file chooser (3 tries)';
        await chooser.setFiles(CAMERA);
        await page.waitForFunction(() => document.querySelector('#exn-camera').value.includes('0.939693'), null, { timeout: WAIT });
        const v = JSON.parse(await page.inputValue('#exn-camera'));
        if (JSON.stringify(v) !== JSON.stringify(camMatrix)) return `#exn-camera holds ${JSON.stringify(v)}`;
        if (await page.inputValue('#guide-camera') !== '') return 'the guide\'s camera was filled too';
        const posted = jobPosts.length;
        const r = await submitJob();
        if (r.status !== 202) return `POST /api/v1/jobs answered ${r.status}: ${JSON.stringify(r.doc)}`;
        const sent = /name="job"[^]*?\r\n\r\n([^]*?)\r\n--/.exec(jobPosts[posted].body.toString('utf8'));
        const eg = sent ? JSON.parse(sent[1]).exemplar_guide : undefined;
        if (!eg || eg.space !== 'world' || JSON.stringify(eg.camera) !== JSON.stringify(camMatrix))
          return `the job part's exemplar_guide is ${JSON.stringify(eg)}`;
        const job = await finished(r.doc.id);
        const spec = job.spec.exemplar_guide || {};
        if (spec.space !== 'world' || JSON.stringify(spec.camera) !== JSON.stringify(camMatrix))
          return `GET /api/v1/jobs/${r.doc.id}: spec.exemplar_guide is ${JSON.stringify(spec)}, the file holds ${JSON.stringify(camMatrix)}`;
        if ('camera' in (job.spec.guide || {})) return `the job's guide has a camera: ${JSON.stringify(job.spec.guide)}`;
        if (await visible('#error')) return `#error is shown: "${await text('#error')}"`;
      });
      if (exnWorld) {
        await check('the Blender add-on\'s job.json (guide.camera, one frame) loaded as the exemplar\'s camera: its matrix; with a matrix per frame: refused, naming exemplar_guide.camera', async () => {
          const job = { exemplar: 'paint_3.png', normals: 'frames/normals_0003.exr', frames: 1,
            guide: { space: 'world', layer: 'ViewLayer.Normal', projection: 'orthographic', camera: camMatrix } };
          await page.setInputFiles('#exn-camera-file', { name: 'job.json', mimeType: 'application/json', buffer: Buffer.from(JSON.stringify(job)) });
          await page.waitForFunction(() => document.querySelector('#exn-camera').value.includes('0.939693'), null, { timeout: WAIT });
          const v = JSON.parse(await page.inputValue('#exn-camera'));
          if (JSON.stringify(v) !== JSON.stringify(camMatrix)) return `#exn-camera holds ${JSON.stringify(v)}`;
          job.guide.camera = [camMatrix, camMatrix];
          await page.setInputFiles('#exn-camera-file', { name: 'shot.json', mimeType: 'application/json', buffer: Buffer.from(JSON.stringify(job)) });
          await page.waitForFunction(() => document.querySelector('#field-exn-camera .field-error'), null, { timeout: WAIT });
          const msg = (await page.locator('#field-exn-camera .field-error').innerText()).trim();
          if (!/^exemplar_guide\.camera: shot\.json\b/.test(msg) || !/\b2 matrices\b/.test(msg)) return `next to the field: "${msg}"`;
          if (await page.inputValue('#exn-camera') !== '') return 'the matrix before is still in the field';
          note(`next to the field: ${msg}`);
        });
        await check('a .json without a 4×4 matrix for the exemplar\'s camera: the error names exemplar_guide.camera and the file, next to the field; Render sends nothing', async () => {
          await page.fill('#exn-camera', JSON.stringify(camMatrix)); // a matrix before: the file replaces it
          await page.setInputFiles('#exn-camera-file', { name: 'not-a-camera.json', mimeType: 'application/json', buffer: Buffer.from('{"frames": 4, "rows": [[1, 0, 0], [0, 1, 0]]}\n') });
          await page.waitForFunction(() => document.querySelector('#field-exn-camera .field-error'), null, { timeout: WAIT });
          const inline = (await page.locator('#field-exn-camera .field-error').innerText()).trim();
          if (!/^exemplar_guide\.camera: not-a-camera\.json holds no 4×4 /.test(inline)) return `next to the field: "${inline}"`;
          if (await page.getAttribute('#exn-camera', 'aria-invalid') !== 'true') return 'the camera is not marked invalid';
          if (await page.inputValue('#exn-camera') !== '') return 'the matrix before is still in the field';
          const rest = await page.locator('#rest-json').textContent();
          if (rest.trim() !== inline) return `the REST call says "${rest.slice(0, 200)}"`;
          await page.locator('#exn-box').screenshot({ path: path.join(outDir, 'exemplar-camera-error.png') });
          const posted = jobPosts.length;
          await page.click('#render');
          await page.waitForFunction(() => !document.querySelector('#error').hidden, null, { timeout: WAIT });
          const msg = (await text('#error')).trim();
          if (msg !== inline) return `#error says "${msg}", next to the field "${inline}"`;
          const again = (await page.locator('#field-exn-camera .field-error').allInnerTexts()).map((t) => t.trim());
          if (JSON.stringify(again) !== JSON.stringify([msg])) return `next to the field after Render: ${JSON.stringify(again)}`;
          const focused = await page.evaluate(() => document.activeElement && document.activeElement.id);
          if (focused !== 'exn-camera') return `focus is on #${focused}`;
          if (jobPosts.length !== posted) return 'the job was sent anyway';
          // typing in the field: the file's error goes
          await page.fill('#exn-camera', JSON.stringify(camMatrix));
          if (await page.locator('#field-exn-camera .field-error').count()) return 'the error stays after typing a matrix';
          if (/not-a-camera/.test(await page.locator('#rest-json').textContent())) return 'the REST call still has the file\'s error';
          note(`#error: ${msg}`);
        });
      } else {
        notOk('the rest of the exemplar camera checks', 'skipped: no world-space exemplar normal map with its camera');
      }
      await exnSpace.selectOption('view').catch(() => {});
      await page.evaluate(() => { document.querySelector('#exn-more').open = false; }).catch(() => {});
      await check('"Use sample" (a lit sphere) clears the exemplar normal map', async () => {
        await page.click('#use-sample');
        await page.waitForFunction(() => /^sample-exemplar\.png · /.test(document.querySelector('#exemplar-info').textContent),
          null, { timeout: WAIT });
        const info = await text('#exn-info');
        if (!/^No file chosen/.test(info)) return `#exn-info says "${info}"`;
        if (await visible('#exn-coverage')) return 'the coverage sphere is still shown';
      });
    } else {
      notOk('the rest of the exemplar normal map checks', 'skipped: no exemplar normal map in the form');
    }
  }

  // 10. a page of another origin (a server the test starts on another
  // port) posts a job to the daemon as a "simple" cross-origin request,
  // which the browser sends without a preflight: the daemon refuses it
  // (CSRF) and stores nothing
  await check('a page of another origin cannot submit a job (the daemon answers 403 cross_origin and has no new job)', async () => {
    const count = async () => {
      const r = await fetch(`${base}/api/v1/jobs`);
      return (await r.json()).jobs.length;
    };
    const before = await count();
    const site = http.createServer((req, res) => {
      res.writeHead(200, { 'Content-Type': 'text/html' });
      res.end('<title>elsewhere</title>');
    });
    await new Promise((ok) => site.listen(0, '127.0.0.1', ok));
    const other = await browser.newContext();
    try {
      const evil = await other.newPage();
      await evil.goto(`http://127.0.0.1:${site.address().port}/`);
      const ex = fs.readFileSync(path.join(inDir, 'exemplar.png')).toString('base64');
      const nm = fs.readFileSync(path.join(inDir, 'normals.png')).toString('base64');
      const sent = await evil.evaluate(async ({ url, ex, nm }) => {
        const bytes = (b64) => Uint8Array.from(atob(b64), (c) => c.charCodeAt(0));
        const fd = new FormData();
        fd.append('job', new Blob(['{"frames": 1}'], { type: 'application/json' }));
        fd.append('exemplar', new Blob([bytes(ex)], { type: 'image/png' }), 'ex.png');
        fd.append('normal', new Blob([bytes(nm)], { type: 'image/png' }), 'nm.png');
        try {
          await fetch(url, { method: 'POST', body: fd, mode: 'no-cors' });
          return 'sent';
        } catch (e) {
          return String(e);
        }
      }, { url: `${base}/api/v1/jobs`, ex, nm });
      if (sent !== 'sent') return `the page could not send the request: ${sent}`;
    } finally {
      await other.close();
      site.close();
    }
    const after = await count();
    if (after !== before) return `the daemon took the job: ${before} jobs before, ${after} after`;
  });

  // 9. what the page did along the way
  await check('no request left 127.0.0.1', async () => {
    if (offsite.length) return offsite.slice(0, 5).join(', ');
  });
  await check('no console errors', async () => {
    if (consoleErrors.length) {
      return consoleErrors.slice(0, 5).join('\n')
        + (httpErrors.length ? '\nHTTP errors: ' + httpErrors.slice(0, 5).join(', ') : '');
    }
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
