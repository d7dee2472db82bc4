// End-to-end test of the browser form (www/) in a real browser: Debian's
// chromium driven by playwright-core against a real litblitd on loopback.
//
//   node form.test.mjs URL OUTDIR INDIR
//
// URL is the daemon's base (http://127.0.0.1:PORT), OUTDIR receives the
// screenshots (form.png, finished.png, phone.png) and the downloads, INDIR
// holds `litblit sample -o INDIR --size N` (exemplar.png, normals.png).
// Prints one "ok - ..." / "not ok - ..." line per check and "N passed, M
// failed"; exits 1 on any failure. Every request the page makes must stay
// on 127.0.0.1 and the page must log no console error.

import { chromium } from 'playwright-core';
import { spawnSync } from 'node:child_process';
import fs from 'node:fs';
import path from 'node:path';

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

const FRAMES = 4;
const K = 8;
// Every wait below ends as soon as its condition holds; its limit is a
// hang detector, generous for a busy machine, never a speed check.
const WAIT = 30_000;
const WATCHDOG_MS = 240_000;

let passed = 0;
let failed = 0;
const ok = (what) => { passed++; console.log(`ok - ${what}`); };
const notOk = (what, detail) => {
  failed++;
  const d = String(detail ?? '').split('\n').slice(0, 8).join('\n#   ');
  console.log(`not ok - ${what}${d ? ': ' + d : ''}`);
};
const note = (msg) => console.log('# ' + String(msg).replace(/\n/g, '\n# '));

// One check: fn throws (or returns a string, the reason) to fail.
async function check(what, fn) {
  try {
    const r = await fn();
    if (typeof r === 'string') notOk(what, r); else ok(what);
    return typeof r !== 'string';
  } catch (e) {
    notOk(what, e && e.message ? e.message.split('\n')[0] : e);
    return false;
  }
}
const fail = (msg) => { throw new Error(msg); };

function summary() {
  console.log(`${passed} passed, ${failed} failed`);
  return failed ? 1 : 0;
}

const watchdog = setTimeout(() => {
  notOk(`the whole test within ${WATCHDOG_MS / 1000} s`, 'watchdog fired');
  process.exit(summary() || 1);
}, WATCHDOG_MS);

// --- requests and console -------------------------------------------------
const offsite = [];
const consoleErrors = [];
let phase = 'setup';      // 'bad-input' allows the daemon's 4xx answers
const isLocal = (u) => {
  if (/^(data|blob|about):/.test(u)) return true;
  try { return new URL(u).hostname === '127.0.0.1'; } catch { return false; }
};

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
const browser = await chromium.launch({
  executablePath: '/usr/bin/chromium',
  headless: true,
  args: ['--no-sandbox', '--disable-gpu', '--disable-background-networking',
    '--disable-component-update', '--disable-sync', '--no-first-run', '--disable-quic'],
});
let code = 1;
try {
  const context = await browser.newContext({
    viewport: { width: 1280, height: 900 }, acceptDownloads: true,
  });
  context.on('request', (req) => { if (!isLocal(req.url())) offsite.push(req.url()); });
  // nothing outside may be reached anyway; do not even try
  await context.route((u) => !isLocal(u.href), (route) => route.abort());
  const page = await context.newPage();
  page.setDefaultTimeout(WAIT);
  page.on('console', (m) => {
    if (m.type() !== 'error') return;
    const t = m.text();
    if (phase === 'bad-input' && /Failed to load resource: the server responded with a status of 4\d\d/.test(t)) return;
    consoleErrors.push(`[${phase}] ${t}`);
  });
  page.on('pageerror', (e) => consoleErrors.push(`[${phase}] uncaught: ${e.message}`));
  // which URLs those "Failed to load resource" lines were about
  const httpErrors = [];
  page.on('response', (r) => {
    if (r.status() >= 400) httpErrors.push(`[${phase}] ${r.status()} ${r.request().method()} ${r.url().replace(base, '')}`);
  });
  page.on('dialog', (d) => d.accept());

  const text = (sel) => page.locator(sel).innerText();
  const visible = (sel) => page.locator(sel).isVisible();
  const imgLoaded = (sel) => page.locator(sel).evaluate((im) => im.complete && im.naturalWidth > 0);

  flow: { // a broken form stops here (break flow); section 8 still runs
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
        'frame-label', 'layer', 'download-frame', 'download-zip', 'jobs', 'token'];
      const missing = await page.evaluate((l) => l.filter((id) => !document.getElementById(id)), ids);
      if (missing.length) return 'missing #' + missing.join(', #');
    });
    await check('no bearer-token field: this daemon has no tokens', async () => {
      if (await visible('#token')) return '#token is shown';
    });
    await check('every visible control has a label', async () => {
      const bad = await page.evaluate(() => [...document.querySelectorAll('input, select, textarea, button')]
        .filter((e) => e.offsetParent !== null || e.type === 'file')
        .filter((e) => {
          if (e.type === 'hidden') return false;
          if (e.getAttribute('aria-label') || e.getAttribute('aria-labelledby')) return false;
          if (e.labels && e.labels.length) return false;
          if (e.tagName === 'BUTTON' && e.textContent.trim()) return false;
          return true;
        }).map((e) => e.id || e.outerHTML.slice(0, 60)));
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

    // 3. render
    phase = 'render';
    let rendered = false;
    rendered = await check(`Render: the progress bar fills and ${FRAMES} thumbnails appear`, async () => {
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
      await check(`scrub to 2: label "frame 3 / ${FRAMES}", the image changes`, async () => {
        // from a known other frame, so that the src must change
        await page.fill('#scrub', '0');
        await page.waitForFunction(() => /frames\/0\.png/.test(document.querySelector('#player').src), null, { timeout: WAIT });
        const before = await page.getAttribute('#player', 'src');
        await page.fill('#scrub', '2');
        await page.waitForFunction((n) => document.querySelector('#frame-label').textContent.trim() === `frame 3 / ${n}`,
          FRAMES, { timeout: WAIT }).catch(() => {});
        const label = (await text('#frame-label')).trim();
        if (label !== `frame 3 / ${FRAMES}`) return `label is "${label}"`;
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
          && /frame \d+ \/ /.test(document.querySelector('#frame-label').textContent), FRAMES, { timeout: WAIT });
        await page.waitForFunction((id) => (document.querySelector('#player').getAttribute('src') || '').includes(id)
          && document.querySelector('#player').naturalWidth > 0, jobId, { timeout: WAIT }).catch(() => {});
        const src = await page.getAttribute('#player', 'src');
        if (!src || !src.includes(jobId)) return `#player src "${src}" is not job ${jobId}`;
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

  }

  // 8. what the page did along the way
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
