// The browser form as an artist meets it (issue 29): the demo link, a job
// opened again for editing, one frame numbering, the default layers and
// the step order at desktop and phone width. Debian's chromium driven by
// playwright-core against two real litblitd on loopback.
//
//   node artist.test.mjs URL DEMO_LINK OUTDIR INDIR
//
// URL is a daemon's base (http://127.0.0.1:PORT) whose state the test
// fills itself; DEMO_LINK is the line's link that another daemon, started
// with --demo, printed on its standard output (http://.../?job=ID).
// INDIR holds `litblit sample` (exemplar.png, normals.png) and
// normals-dx.exr (tests/exrgen: y down, half floats). OUTDIR receives the
// screenshots artist-1280.png and artist-390.png (the demo link landing),
// artist-1280-top.png (the same page's top: the inputs and the light; the
// README shows it and artist-390.png) and artist-reopened.png.
// Prints one "ok - ..." / "not ok - ..." line per check and "N passed, M
// failed"; exits 1 on any failure. The page must log no console error and
// reach nothing but 127.0.0.1.

import crypto from 'node:crypto';
import fs from 'node:fs';
import path from 'node:path';
import { check, fail, launch, localContext, note, notOk, offsite, summary, watchdog as startWatchdog } from './harness.mjs';

const [base, demoLink, outDir, inDir] = process.argv.slice(2);
if (!base || !demoLink || !outDir || !inDir) {
  console.error('usage: node artist.test.mjs URL DEMO_LINK OUTDIR INDIR');
  process.exit(2);
}
fs.mkdirSync(outDir, { recursive: true });
const WAIT = 30_000;
const WATCHDOG_MS = 200_000;
const watchdog = startWatchdog(WATCHDOG_MS);



// --- the API, from here ----------------------------------------------------
async function api(origin, method, url, body, headers) {
  const r = await fetch(origin + url, { method, body, headers });
  const buf = Buffer.from(await r.arrayBuffer());
  return { status: r.status, headers: r.headers, buf, json: () => JSON.parse(buf.toString()) };
}
async function jobDoc(origin, id) {
  const r = await api(origin, 'GET', `/api/v1/jobs/${id}`);
  if (r.status !== 200) fail(`GET /api/v1/jobs/${id}: ${r.status}`);
  return r.json();
}
async function waitJob(origin, id) {
  const t0 = Date.now();
  for (;;) {
    const d = await jobDoc(origin, id);
    if (['succeeded', 'failed', 'canceled'].includes(d.status)) return d;
    if (Date.now() - t0 > 60_000) fail(`job ${id} still ${d.status} after 60 s`);
    await new Promise((r) => setTimeout(r, 200));
  }
}
// sha256 of each frame of a layer, in order
async function frameHashes(origin, doc, layer) {
  const out = [];
  for (let i = 0; i < doc.progress.total; i++) {
    const r = await api(origin, 'GET', `/api/v1/jobs/${doc.id}/frames/${i}.png?layer=${layer}`);
    if (r.status !== 200) fail(`frame ${i} (${layer}) of ${doc.id}: HTTP ${r.status}`);
    out.push(crypto.createHash('sha256').update(r.buf).digest('hex'));
  }
  return out;
}
// The spec without what may differ between a job and its copy: nothing but
// the name (which the form keeps too; compared separately).
const specOf = (doc) => JSON.stringify({ ...doc.spec, name: undefined });
function firstDiff(a, b, where = 'spec') {
  if (JSON.stringify(a) === JSON.stringify(b)) return '';
  if (a && b && typeof a === 'object' && typeof b === 'object') {
    for (const k of new Set([...Object.keys(a), ...Object.keys(b)])) {
      const d = firstDiff(a[k], b[k], `${where}.${k}`);
      if (d) return d;
    }
  }
  return `${where}: ${JSON.stringify(a)} against ${JSON.stringify(b)}`;
}

// --- the page ----------------------------------------------------------------
const consoleErrors = [];
let phase = 'setup';

const browser = await launch();

async function newPage(width, height) {
  const context = await localContext(browser, { viewport: { width, height }, acceptDownloads: true });
  const page = await context.newPage();
  page.setDefaultTimeout(WAIT);
  page.on('console', (m) => {
    if (m.type() !== 'error') return;
    const t = m.text();
    if (phase === 'bad-link' && /status of 404/.test(t)) return;
    if (/status of 4\d\d/.test(t) && (m.location().url || '').includes('/api/v1/preview')) return;
    consoleErrors.push(`[${phase}] ${t}`);
  });
  page.on('pageerror', (e) => consoleErrors.push(`[${phase}] uncaught: ${e.message}`));
  return page;
}
const arrived = (page) => page.waitForFunction(() => document.body.dataset.arrived === '1', null, { timeout: WAIT });
const restored = (page, id) => page.waitForFunction((x) => document.body.dataset.restored === x, id, { timeout: WAIT });
const text = (page, id) => page.$eval('#' + id, (e) => e.textContent);
const value = (page, id) => page.$eval('#' + id, (e) => e.value);

// The cards in reading order, as a reader sees them: by their top edge,
// then, for cards whose tops are level (within 4 px), left to right.
async function readingOrder(page) {
  const boxes = await page.$$eval('main section.card', (cards) => cards.map((c) => {
    const r = c.getBoundingClientRect();
    return { id: c.id, step: Number(c.querySelector('.step').textContent), top: r.top + scrollY, left: r.left };
  }));
  boxes.sort((a, b) => (Math.abs(a.top - b.top) > 4 ? a.top - b.top : a.left - b.left));
  return boxes;
}

// Render what the form holds now; the new job's status document, ended.
async function renderCopy(page, origin, oldId) {
  await page.click('#render');
  const id = await page.waitForFunction((old) => {
    const m = /[?&]job=([0-9a-f]{32})/.exec(location.search);
    return m && m[1] !== old ? m[1] : null;
  }, oldId, { timeout: WAIT }).then((h) => h.jsonValue());
  return waitJob(origin, id);
}

let code = 1;
try {
  const demoOrigin = new URL(demoLink).origin;
  const demoId = new URL(demoLink).searchParams.get('job') || '';

  // ---- the demo link ---------------------------------------------------
  phase = 'demo';
  const page = await newPage(1280, 900);
  await check('the demo link names a job (litblitd --demo printed /?job=ID)', () =>
    (/^[0-9a-f]{32}$/.test(demoId) ? undefined : `link ${demoLink}`));
  const demo = await waitJob(demoOrigin, demoId);
  await page.goto(demoLink);
  await arrived(page);
  await check('the demo link opens the demo job: the result shows it and the URL keeps naming it', async () => {
    const meta = await text(page, 'result-meta');
    if (!/litblit sample/.test(meta) || !/succeeded/.test(meta)) return `result-meta "${meta}"`;
    const url = await page.evaluate(() => location.href);
    if (!url.endsWith(`/?job=${demoId}`)) return `URL ${url}`;
  });
  await check('the link shows the result: the Result card is in view on arrival', async () => {
    const r = await page.$eval('#sec-result', (e) => { const b = e.getBoundingClientRect(); return [b.top, innerHeight]; });
    if (!(r[0] >= -2 && r[0] < r[1] / 2)) return `Result card top at ${r[0]} of ${r[1]} px`;
  });
  await check('the demo job plays: Play is pressed and the frame shown moves on', async () => {
    await page.waitForFunction(() => document.querySelector('#play').getAttribute('aria-pressed') === 'true');
    const a = await text(page, 'frame-label');
    await page.waitForFunction((x) => document.querySelector('#frame-label').textContent !== x, a, { timeout: 5000 });
    const b = await text(page, 'frame-label');
    if (!/^frame \d+ of 0–31$/.test(b)) return `label "${b}"`;
  });
  await restored(page, demoId);
  await check('Open restored the inputs: the exemplar and the normal map are back in their slots', async () => {
    const ex = await text(page, 'exemplar-info');
    const nm = await text(page, 'normal-info');
    if (!/litblit_sample_exemplar\.png · 512\s*×\s*512/.test(ex)) return `exemplar-info "${ex}"`;
    if (!/litblit_sample_normals\.png · 512\s*×\s*512/.test(nm)) return `normal-info "${nm}"`;
    if (await page.$eval('#exemplar-preview', (e) => e.hidden || !e.naturalWidth)) return 'no exemplar preview';
  });
  await check('Open restored the settings: the job name, the sweep and the demo\'s layers', async () => {
    const got = [await value(page, 'name'), await value(page, 'frames'), await value(page, 'phi-start'),
      await value(page, 'phi-end'), await value(page, 'theta-start')].join(' ');
    if (got !== 'litblit sample 32 -30 30 0') return `fields "${got}"`;
    const boxes = await page.$$eval('#layer-toggles input', (l) => l.map((c) => `${c.value}:${c.checked}`).join(' '));
    if (boxes !== 'base:true detail:true clusters:true guidance:false') return `layer toggles ${boxes}`;
  });
  await check('the live preview works on the reopened job', async () => {
    await page.waitForFunction(() => {
      const i = document.querySelector('#live-img');
      return !i.hidden && i.naturalWidth > 0;
    });
    const s = await text(page, 'live-status');
    if (!/^frame 0: /.test(s)) return `live-status "${s}"`;
  });
  await page.screenshot({ path: path.join(outDir, 'artist-1280.png') }); // as the link lands
  await page.evaluate(() => scrollTo(0, 0));
  await page.waitForTimeout(300);
  await page.screenshot({ path: path.join(outDir, 'artist-1280-top.png') }); // the inputs and the light

  await check('Render on the unchanged demo job: the same spec, and every frame byte-identical', async () => {
    const copy = await renderCopy(page, demoOrigin, demoId);
    if (copy.status !== 'succeeded') return `copy ${copy.status}: ${copy.error}`;
    const d = firstDiff({ ...demo.spec }, { ...copy.spec });
    if (d) return d;
    const [a, b] = [await frameHashes(demoOrigin, demo, 'final'), await frameHashes(demoOrigin, copy, 'final')];
    const diff = a.findIndex((h, i) => h !== b[i]);
    if (a.length !== 32 || diff >= 0) return `frame ${diff} differs (${a.length} frames)`;
    note(`the copy ${copy.id}: 32 final frames, sha256 equal to the demo's`);
  });

  // ---- a first visit opens the newest job --------------------------------
  await check('a first visit without ?job opens the newest job, and the URL follows it', async () => {
    const newest = (await api(demoOrigin, 'GET', '/api/v1/jobs?limit=1')).json().jobs[0].id;
    const p2 = await newPage(1280, 900);
    await p2.goto(demoOrigin + '/');
    await arrived(p2);
    const url = await p2.evaluate(() => location.href);
    await p2.context().close();
    if (!url.endsWith(`/?job=${newest}`)) return `URL ${url}, newest ${newest}`;
  });
  await check('a link to a deleted job says so and opens nothing', async () => {
    phase = 'bad-link';
    const p2 = await newPage(1280, 900);
    await p2.goto(`${demoOrigin}/?job=${'0'.repeat(32)}`);
    await arrived(p2);
    const err = await text(p2, 'error');
    const meta = await text(p2, 'result-meta');
    const url = await p2.evaluate(() => location.search);
    await p2.context().close();
    phase = 'demo';
    if (!/does not exist/.test(err)) return `error "${err}"`;
    if (meta !== 'No job open' || url !== '') return `meta "${meta}", search "${url}"`;
  });

  // ---- every input of a richer job, through the API ------------------------
  phase = 'reopen';
  const form = new FormData();
  const rich = {
    name: 'rich job', mode: 'multilayer', frames: 2, fps: 12,
    lighting: { keyframes: [{ frame: 0, theta: 10, phi: -40 }, { frame: 1, theta: -5, phi: 25 }],
      interpolation: 'linear' },
    params: { sigma: 0.05, k: 64, wp: 2, alpha: 1.2, seed: 7, sampling: 'bilinear', anchor_grid: 0.25 },
    edits: { posterize: 6, smooth: 0.01, local: [{ x: 0.3, y: 0.4, radius: 0.15, strength: 2 }] },
    guide: { y: 'down' },
    layers: ['final', 'guidance', 'labels'],
    output: { bit_depth: 16 },
  };
  form.append('job', new Blob([JSON.stringify(rich)], { type: 'application/json' }), 'job.json');
  form.append('exemplar', new Blob([fs.readFileSync(path.join(inDir, 'exemplar.png'))], { type: 'image/png' }), 'exemplar.png');
  for (let i = 0; i < 2; i++)
    form.append('normal', new Blob([fs.readFileSync(path.join(inDir, 'normals-dx.exr'))], { type: 'image/x-exr' }), `dx_${i}.exr`);
  const sub = await api(base, 'POST', '/api/v1/jobs', form);
  if (sub.status !== 201 && sub.status !== 202) fail(`submit of the rich job: ${sub.status} ${sub.buf}`);
  const richDoc = await waitJob(base, sub.json().id);
  await check('the rich job (keyframes, spots, edits, guide.y, a 2-map EXR sequence, 16 bits) renders', () =>
    (richDoc.status === 'succeeded' ? undefined : `${richDoc.status}: ${richDoc.error}`));

  const p3 = await newPage(1280, 900);
  await p3.goto(base + '/');
  await arrived(p3);
  await check('Recent jobs lists it with an Open button', async () => {
    await p3.click('#jobs-refresh');
    await p3.waitForSelector(`li.job[data-id="${richDoc.id}"] .job-open`);
  });
  await p3.click(`li.job[data-id="${richDoc.id}"] .job-open`);
  await restored(p3, richDoc.id);
  await check('Open puts every input back: the keyframes, the method, the edits, the spot, the guide and the maps', async () => {
    const got = {
      name: await value(p3, 'name'), frames: await value(p3, 'frames'), fps: await value(p3, 'fps'),
      keyframes: await value(p3, 'keyframes'), interpolation: await value(p3, 'interpolation'),
      sigma: await value(p3, 'sigma'), k: await value(p3, 'k'), wp: await value(p3, 'wp'), alpha: await value(p3, 'alpha'),
      seed: await value(p3, 'seed'), sampling: await value(p3, 'sampling'), posterize: await value(p3, 'posterize'),
      smooth: await value(p3, 'smooth'), y: await value(p3, 'guide-y'),
      spots: await p3.$$eval('#local-list > li', (l) => l.length),
      layers: await p3.$$eval('#layer-toggles input:checked', (l) => l.map((c) => c.value).join(',')),
      maps: await text(p3, 'normal-info'),
    };
    const want = {
      name: 'rich job', frames: '2', fps: '12', keyframes: '0 10 -40\n1 -5 25', interpolation: 'linear',
      sigma: '0.05', k: '64', wp: '2', alpha: '1.2', seed: '7', sampling: 'bilinear', posterize: '6',
      smooth: '0.01', y: 'down', spots: 1, layers: 'guidance',
    };
    for (const [k, v] of Object.entries(want)) if (got[k] !== v) return `${k}: ${JSON.stringify(got[k])}, want ${JSON.stringify(v)}`;
    if (!/^2 maps \(a sequence, one per frame\) · rich_job_normals_0000\.exr … rich_job_normals_0001\.exr · OpenEXR/.test(got.maps))
      return `normal-info "${got.maps}"`;
  });
  await check('what the form has no control for is kept and named under Render', async () => {
    const c = await text(p3, 'carried');
    for (const w of ['params.anchor_grid 0.25', 'output.bit_depth 16', 'layers labels'])
      if (!c.includes(w)) return `"${c}" lacks "${w}"`;
  });
  await p3.screenshot({ path: path.join(outDir, 'artist-reopened.png'), fullPage: true });
  await check('Render of the reopened rich job: the same spec, byte-identical final and guidance frames', async () => {
    const copy = await renderCopy(p3, base, richDoc.id);
    if (copy.status !== 'succeeded') return `copy ${copy.status}: ${copy.error}`;
    const d = firstDiff(richDoc.spec, copy.spec);
    if (d) return d;
    for (const layer of ['final', 'guidance', 'labels']) {
      const [a, b] = [await frameHashes(base, richDoc, layer), await frameHashes(base, copy, layer)];
      const i = a.findIndex((h, j) => h !== b[j]);
      if (i >= 0) return `${layer} frame ${i} differs`;
    }
  });
  await check('an edit after Open is a new job with the edit (the old one stays)', async () => {
    await p3.fill('#seed', '8');
    const cur = await p3.evaluate(() => new URL(location.href).searchParams.get('job'));
    const copy = await renderCopy(p3, base, cur);
    if (copy.spec.params.seed !== 8) return `seed ${copy.spec.params.seed}`;
    if ((await jobDoc(base, richDoc.id)).spec.params.seed !== 7) return 'the old job changed';
  });

  // ---- one frame numbering -------------------------------------------------
  phase = 'frames';
  await check('frame numbers agree: the preview, the player, the thumbnails and the download name', async () => {
    await page.bringToFront();
    // the preview's scrub bar and the player's at frame 3
    await page.$eval('#live-frame', (e) => { e.value = '3'; e.dispatchEvent(new Event('input', { bubbles: true })); });
    await page.waitForFunction(() => /^frame 3: /.test(document.querySelector('#live-status').textContent));
    if (await page.locator('#play').getAttribute('aria-pressed') === 'true') await page.click('#play');
    await page.$eval('#scrub', (e) => { e.value = '3'; e.dispatchEvent(new Event('input', { bubbles: true })); });
    await page.waitForFunction(() => /frames\/3\.png/.test(document.querySelector('#download-frame').href || ''));
    const live = await text(page, 'live-frame-out');
    const player = await text(page, 'frame-label');
    const dl = await page.$eval('#download-frame', (a) => a.download);
    const thumbs = await page.$$eval('#thumbs [aria-label^="Show frame"]', (l) => l.map((b) => b.getAttribute('aria-label')));
    const thumb = thumbs.includes('Show frame 0') && !thumbs.includes('Show frame 32') ? thumbs.find((t) => t === 'Show frame 3') : thumbs.join(',');
    const kf = await page.$eval('#hint-keyframes', (e) => e.textContent);
    const got = `${live} | ${player} | ${dl} | ${thumb}`;
    if (got !== 'frame 3 of 0–31 | frame 3 of 0–31 | frame_0003.png | Show frame 3') return got;
    if (!/frames from 0/.test(kf)) return `keyframes hint "${kf}"`;
  });
  await check('the downloaded frame_0003.png is the API\'s frames/3.png', async () => {
    const [dl] = await Promise.all([page.waitForEvent('download'), page.click('#download-frame')]);
    const file = path.join(outDir, dl.suggestedFilename());
    await dl.saveAs(file);
    const api3 = await api(demoOrigin, 'GET', `/api/v1/jobs/${demoId}/frames/3.png`);
    if (dl.suggestedFilename() !== 'frame_0003.png') return `saved as ${dl.suggestedFilename()}`;
    if (!fs.readFileSync(file).equals(api3.buf)) return 'bytes differ';
  });

  // ---- the default layers ------------------------------------------------------
  phase = 'layers';
  await check('Reset: a job renders final alone, the other layers are toggles that say what they are for', async () => {
    await page.click('#reset');
    const note = await text(page, 'layers-note');
    if (note !== 'Renders final.') return `layers-note "${note}"`;
    const rest = await text(page, 'rest-json');
    if (!rest.includes('"layers":["final"]')) return 'the REST call does not ask for final alone';
    const toggles = await page.$$eval('#layer-toggles label', (l) => l.map((x) => [x.querySelector('input').checked, x.textContent]));
    if (toggles.length !== 4 || toggles.some(([c]) => c)) return `toggles ${JSON.stringify(toggles)}`;
    if (!toggles.every(([, t]) => t.length > 30)) return 'a toggle without its purpose';
    await page.check('#layer-base');
    if (await text(page, 'layers-note') !== 'Renders final, base.') return `after base: ${await text(page, 'layers-note')}`;
    await page.selectOption('#mode', 'litsphere');
    if (!(await page.$eval('#layer-base', (e) => e.disabled))) return 'base still offered in litsphere';
    if (await text(page, 'layers-note') !== 'Renders final.') return `litsphere: ${await text(page, 'layers-note')}`;
    await page.selectOption('#mode', 'multilayer');
    await page.uncheck('#layer-base');
  });

  // ---- the step order at two widths ------------------------------------------
  phase = 'layout';
  for (const [w, h] of [[1280, 900], [390, 844]]) {
    const p = w === 1280 ? page : await newPage(w, h);
    if (p !== page) {
      await p.goto(demoLink);
      await arrived(p);
      await restored(p, demoId);
    }
    await check(`the step numbers follow the reading order at ${w} px`, async () => {
      const order = await readingOrder(p);
      const steps = order.map((b) => b.step).join(' ');
      note(`${w} px: ${order.map((b) => `${b.step} ${b.id} (${Math.round(b.left)}, ${Math.round(b.top)})`).join(' · ')}`);
      if (steps !== '1 2 3 4 5 6 7') return `reads ${steps}`;
    });
    if (w === 390) {
      await p.screenshot({ path: path.join(outDir, 'artist-390.png') });
      await check('at 390 px, Recent jobs is reachable at once: a link in the first screen takes you there', async () => {
        const link = p.locator('#jump-jobs');
        const box = await link.boundingBox();
        if (!box || box.y + box.height > h || box.x + box.width > w) return `link at ${JSON.stringify(box)}`;
        if (!/Recent jobs\s*\d+/.test(await link.textContent())) return `link "${await link.textContent()}"`;
        await link.click();
        await p.waitForFunction(() => {
          const r = document.querySelector('#sec-jobs').getBoundingClientRect();
          return r.top >= -2 && r.bottom <= innerHeight + 2; // the whole card in view
        }, null, { timeout: 5000 });
      });
      await p.context().close();
    }
  }

  await check('the page logged no console error', () => (consoleErrors.length ? consoleErrors.slice(0, 5).join('\n') : undefined));
  await check('every request stayed on 127.0.0.1', () => (offsite.length ? offsite.slice(0, 5).join('\n') : undefined));
  code = summary();
} catch (e) {
  notOk(`the test ran to its end (phase ${phase})`, e && e.stack ? e.stack : e);
  code = summary() || 1;
} finally {
  clearTimeout(watchdog);
  await browser.close();
}
process.exit(code);
