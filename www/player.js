// The Result section: an animation player over a job's frames (play/pause,
// scrub, speed), the layer switch showing the same frame, and downloads of
// the current frame and of the zip. Frames are decoded ahead of time so
// playback does not flicker; frames not rendered yet are skipped.

import { downloadWithToken, needsToken, resourceURL } from './api.js';
import { VIEW_LAYERS } from './form.js';

const $ = (id) => document.getElementById(id);
const pad4 = (n) => String(n).padStart(4, '0');
const PRELOAD = 8;

export class Player {
  constructor() {
    this.job = null;        // {id, name, total, fps, layers}
    this.ready = new Set(); // frame indices on the daemon
    this.cache = new Map(); // "layer/n" -> Promise<src>
    this.current = 0;
    this.layer = 'final';
    this.playing = false;
    this.timer = 0;
    this.token = 0;         // invalidates pending loads of an old job
    this.follow = false;    // show frames as they arrive
    this.loop = 0;          // the current play() timer chain
    $('play').addEventListener('click', () => this.toggle());
    $('scrub').addEventListener('input', () => {
      this.pause();
      this.follow = false;
      this.show(Number($('scrub').value));
    });
    $('speed').addEventListener('change', () => this.reschedule());
    $('layer').addEventListener('change', () => {
      this.layer = $('layer').value;
      this.show(this.current);
    });
    for (const id of ['download-frame', 'download-zip']) {
      $(id).addEventListener('click', (ev) => this.download(ev, $(id)));
    }
    $('player').addEventListener('error', () => {
      $('frame-label').classList.add('warn');
    });
    this.clear();
  }

  // A job's status document (with spec) to show; keeps nothing of the last one.
  setJob(doc) {
    this.pause();
    this.token++;
    this.cache.clear();
    const spec = doc.spec || {};
    let layers = (spec.layers || ['final']).filter((l) => VIEW_LAYERS.includes(l));
    if (!layers.length) layers = (spec.layers || ['final']).slice(0, 1);
    this.job = {
      id: doc.id,
      name: doc.name || doc.id,
      total: (doc.progress && doc.progress.total) || spec.frames || 1,
      fps: spec.fps || 24,
      layers,
    };
    this.ready = new Set((doc.frames || []).map((f) => f.index));
    for (const opt of $('layer').options) {
      opt.disabled = !layers.includes(opt.value);
      opt.textContent = opt.value + (opt.disabled ? ' (not rendered)' : '');
    }
    if (!layers.includes(this.layer)) this.layer = layers.includes('final') ? 'final' : layers[0];
    $('layer').value = this.layer;
    $('layer').disabled = false;
    $('speed').disabled = false;
    const scrub = $('scrub');
    scrub.max = String(Math.max(0, this.job.total - 1));
    scrub.disabled = this.job.total < 2;
    this.current = 0;
    this.follow = true; // show each new frame until the user takes over
    const zip = $('download-zip');
    zip.href = `/api/v1/jobs/${doc.id}/frames.zip`;
    zip.download = `${safeName(this.job.name)}.zip`;
    this.update();
    if (this.ready.size) this.show(this.first());
    else this.showEmpty('Waiting for the first frame…');
  }

  clear() {
    this.pause();
    this.token++;
    this.job = null;
    this.ready.clear();
    this.cache.clear();
    $('player').hidden = true;
    $('player').removeAttribute('src');
    this.showEmpty('Rendered frames play here.');
    $('scrub').disabled = true;
    $('scrub').max = '0';
    $('scrub').value = '0';
    $('play').disabled = true;
    $('layer').disabled = true;
    $('speed').disabled = true;
    $('frame-label').textContent = 'frame – / –';
    for (const id of ['download-frame', 'download-zip']) {
      const a = $(id);
      a.removeAttribute('href');
      a.removeAttribute('download');
      a.setAttribute('aria-disabled', 'true');
    }
  }

  showEmpty(text) {
    const p = $('player-empty');
    p.textContent = text;
    p.hidden = false;
  }

  addFrame(index) {
    if (!this.job || this.ready.has(index)) return;
    const wasEmpty = this.ready.size === 0;
    this.ready.add(index);
    if (wasEmpty || index === this.current || (this.follow && !this.playing && index > this.current))
      this.show(index);
    this.update();
  }

  first() {
    return Math.min(...this.ready);
  }

  url(layer, n) {
    return `/api/v1/jobs/${this.job.id}/frames/${n}.png?layer=${layer}`;
  }

  // Decode frame n of a layer once; resolves to the src to show.
  load(layer, n) {
    const key = `${layer}/${n}`;
    let p = this.cache.get(key);
    if (!p) {
      p = resourceURL(this.url(layer, n)).then((src) => new Promise((resolve, reject) => {
        const img = new Image();
        img.onload = () => resolve(src);
        img.onerror = () => reject(new Error(`frame ${n} (${layer}) could not be loaded`));
        img.src = src;
      }));
      p.catch(() => this.cache.delete(key));
      this.cache.set(key, p);
    }
    return p;
  }

  async show(n) {
    if (!this.job) return;
    this.current = n;
    this.update();
    if (!this.ready.has(n)) return;
    const token = this.token, layer = this.layer;
    try {
      const src = await this.load(layer, n);
      if (token !== this.token || this.current !== n || this.layer !== layer) return;
      const img = $('player');
      img.src = src;
      img.alt = `Frame ${n + 1} of ${this.job.total}, ${layer} layer`;
      img.hidden = false;
      $('player-empty').hidden = true;
      $('frame-label').classList.remove('warn');
    } catch (_) {
      if (token === this.token) $('frame-label').classList.add('warn');
    }
    this.preload(n);
  }

  preload(n) {
    const order = this.readyOrder();
    const i = order.indexOf(n);
    for (let k = 1; k <= PRELOAD && i >= 0 && k < order.length; k++)
      this.load(this.layer, order[(i + k) % order.length]).catch(() => {});
  }

  readyOrder() {
    return Array.from(this.ready).sort((a, b) => a - b);
  }

  update() {
    const job = this.job;
    if (!job) return;
    const n = this.current;
    const ready = this.ready.has(n);
    $('scrub').value = String(n);
    $('frame-label').textContent = `frame ${n + 1} / ${job.total}` + (ready ? '' : ' (not rendered yet)');
    $('play').disabled = this.ready.size < 2;
    const a = $('download-frame');
    if (ready) {
      a.href = this.url(this.layer, n);
      a.download = `${this.layer === 'final' ? 'frame' : this.layer}_${pad4(n)}.png`;
      a.removeAttribute('aria-disabled');
    } else {
      a.removeAttribute('href');
      a.setAttribute('aria-disabled', 'true');
    }
    const zip = $('download-zip');
    if (this.ready.size) zip.removeAttribute('aria-disabled');
    else zip.setAttribute('aria-disabled', 'true');
  }

  toggle() {
    if (this.playing) this.pause();
    else this.play();
  }

  play() {
    if (!this.job || this.ready.size < 2) return;
    this.playing = true;
    this.follow = false;
    this.loop++;
    $('play').setAttribute('aria-pressed', 'true');
    $('play').querySelector('.play-text').textContent = 'Pause';
    $('play').classList.add('playing');
    this.schedule();
  }

  pause() {
    this.playing = false;
    clearTimeout(this.timer);
    this.timer = 0;
    const b = $('play');
    b.setAttribute('aria-pressed', 'false');
    b.querySelector('.play-text').textContent = 'Play';
    b.classList.remove('playing');
  }

  reschedule() {
    if (this.playing) {
      this.loop++;
      this.schedule();
    }
  }

  // The next rendered frame after the current one, looping.
  next() {
    const order = this.readyOrder();
    for (const i of order) if (i > this.current) return i;
    return order[0];
  }

  frameDelay() {
    const speed = Number($('speed').value) || 1;
    return 1000 / (this.job.fps * speed);
  }

  // One timer chain per play(): `loop` tells a stale chain to stop.
  schedule(wait) {
    const loop = this.loop;
    clearTimeout(this.timer);
    this.timer = setTimeout(() => this.step(loop), wait === undefined ? this.frameDelay() : wait);
  }

  async step(loop) {
    if (!this.playing || loop !== this.loop) return;
    const t0 = performance.now();
    await this.show(this.next());
    if (!this.playing || loop !== this.loop) return;
    this.schedule(Math.max(0, this.frameDelay() - (performance.now() - t0)));
  }

  // With a token the browser cannot fetch the link itself: fetch, then save.
  download(ev, a) {
    if (a.getAttribute('aria-disabled') === 'true' || !a.getAttribute('href')) {
      ev.preventDefault();
      return;
    }
    if (!needsToken()) return;
    ev.preventDefault();
    downloadWithToken(a.getAttribute('href'), a.download || 'download').catch((err) => {
      const e = $('error');
      e.textContent = err.message;
      e.hidden = false;
    });
  }
}

function safeName(s) {
  return String(s || 'litblit').replace(/[^A-Za-z0-9._-]/g, '_');
}
