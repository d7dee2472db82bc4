// What the browser test files share: the TAP-like report ("ok - ...",
// "not ok - ...", "N passed, M failed"), one check at a time, a watchdog
// that ends a hung run, and Debian's chromium launched with a context
// that reaches nothing but 127.0.0.1 (what it tried is kept in `offsite`).

import { chromium } from 'playwright-core';

let passed = 0;
let failed = 0;

export const ok = (what) => { passed++; console.log(`ok - ${what}`); };
export const notOk = (what, detail) => {
  failed++;
  const d = String(detail ?? '').split('\n').slice(0, 8).join('\n#   ');
  console.log(`not ok - ${what}${d ? ': ' + d : ''}`);
};
export const note = (msg) => console.log('# ' + String(msg).replace(/\n/g, '\n# '));
export const fail = (msg) => { throw new Error(msg); };

// One check: fn throws (or returns a string, the reason) to fail.
export async function check(what, fn) {
  try {
    const r = await fn();
    if (typeof r === 'string') notOk(what, r); else ok(what);
    return typeof r !== 'string';
  } catch (e) {
    notOk(what, e && e.message ? e.message.split('\n')[0] : e);
    return false;
  }
}

// Prints the counts; the exit status they make (1 on any failure).
export function summary() {
  console.log(`${passed} passed, ${failed} failed`);
  return failed ? 1 : 0;
}

// After `ms`, a failed check and exit: a run that hangs still says so.
export function watchdog(ms) {
  return setTimeout(() => {
    notOk(`the whole test within ${ms / 1000} s`, 'watchdog fired');
    process.exit(summary() || 1);
  }, ms);
}

export const isLocal = (u) => {
  if (/^(data|blob|about):/.test(u)) return true;
  try { return new URL(u).hostname === '127.0.0.1'; } catch { return false; }
};

// The URLs a page tried to reach off 127.0.0.1 (none may be).
export const offsite = [];

export function launch() {
  return chromium.launch({
    executablePath: '/usr/bin/chromium',
    headless: true,
    args: ['--no-sandbox', '--disable-gpu', '--disable-background-networking',
      '--disable-component-update', '--disable-sync', '--no-first-run', '--disable-quic'],
  });
}

// A browser context that records and refuses every request off loopback.
export async function localContext(browser, options) {
  const context = await browser.newContext(options);
  context.on('request', (req) => { if (!isLocal(req.url())) offsite.push(req.url()); });
  // nothing outside may be reached anyway; do not even try
  await context.route((u) => !isLocal(u.href), (route) => route.abort());
  return context;
}
