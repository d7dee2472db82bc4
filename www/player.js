// The Result section: an animation player over a job's frames (play/pause,
// scrub, speed), the layer switch showing the same frame, and downloads of
// the current frame, of the zip and of the animation (exports.js). Frames
// are decoded ahead of time so playback does not flicker; frames not
// rendered yet are skipped. Once the job has succeeded the player asks the
// daemon for the shown layer's animated WebP (GET .../animation.webp, made
// on that first request): when it is there, Play at 1x shows it (an <img>
// the browser animates, the label following by the clock) instead of
// stepping PNG frames, and pause or scrubbing go back to the PNG frame at
// that position.

import { downloadWithToken, fetchMade, needsToken, resourceURL } from './api.js';
import { AnimDownloads } from './exports.js';
import { VIEW_LAYERS } from './form.js';
import { frameFile, frameLabel } from './frames.js';

const $ = (id) => document.getElementById(id);
const PRELOAD = 8;
// browsers show a frame of 10 ms or less for 100 ms: above this rate (whole
// milliseconds a frame in the WebP) PNG frames are stepped instead
const ANIM_MAX_FPS = 90;

export class Player {
  // showError(message): puts a message in #error; formats: the animation
  // formats the daemon makes (GET /api/v1/info)
  constructor(showError, formats) {
    this.showError = showError || ((m) => {
      $('error').textContent = m;
      $('error').hidden = false;
    });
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
    this.succeeded = false; // the job has succeeded: its animations can be made
    this.anims = new Map(); // layer -> {state: pending|ready|failed, blob, name}
    this.abort = null;      // stops the job's animation requests
    this.animating = false; // #player shows the animated WebP
    this.animURL = '';      // its blob: URL
    this.t0 = 0;            // when it started
    $('play').addEventListener('click', () => this.toggle());
    $('scrub').addEventListener('input', () => {
      this.pause();
      this.follow = false;
      this.show(Number($('scrub').value));
    });
    $('speed').addEventListener('change', () => this.reschedule());
    $('layer').addEventListener('change', () => {
      this.layer = $('layer').value;
      this.wantAnimation(this.layer);
      this.animState();
      if (this.playing) this.restart();
      else this.show(this.current);
    });
    for (const id of ['download-frame', 'download-zip']) {
      $(id).addEventListener('click', (ev) => this.download(ev, $(id)));
    }
    $('player').addEventListener('error', () => {
      $('frame-label').classList.add('warn');
    });
    this.downloads = new AnimDownloads(this, this.showError, formats);
    this.clear();
  }

  // A job's status document (with spec) to show; keeps nothing of the last one.
  setJob(doc) {
    this.stopAnimation();
    this.pause();
    this.token++;
    this.cache.clear();
    this.forgetAnimations();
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

  // The job `id` (the one shown) has succeeded: ask for the animated WebP of
  // the layer shown, and offer the animation downloads. Once per job.
  succeededJob(id) {
    if (!this.job || this.job.id !== id || this.succeeded) return;
    this.succeeded = true;
    this.abort = new AbortController();
    this.downloads.enable();
    this.wantAnimation(this.layer);
    if (this.autoplay) {
      this.autoplay = false;
      if (!matchMedia('(prefers-reduced-motion: reduce)').matches) this.play();
    }
  }

  clear() {
    this.stopAnimation();
    this.pause();
    this.token++;
    this.job = null;
    this.ready.clear();
    this.cache.clear();
    this.forgetAnimations();
    $('player').hidden = true;
    $('player').removeAttribute('src');
    $('player').dataset.kind = '';
    this.showEmpty('Rendered frames play here.');
    $('scrub').disabled = true;
    $('scrub').max = '0';
    $('scrub').value = '0';
    $('play').disabled = true;
    $('layer').disabled = true;
    $('speed').disabled = true;
    $('frame-label').textContent = 'frame –';
    for (const id of ['download-frame', 'download-zip']) {
      const a = $(id);
      a.removeAttribute('href');
      a.removeAttribute('download');
      a.setAttribute('aria-disabled', 'true');
    }
  }

  // The job's animations forgotten: requests stopped, blobs let go.
  forgetAnimations() {
    if (this.abort) this.abort.abort();
    this.abort = null;
    this.succeeded = false;
    this.anims.clear();
    if (this.animURL) URL.revokeObjectURL(this.animURL);
    this.animURL = '';
    this.downloads.reset();
    this.animState();
  }

  animationURL(format, layer) {
    return `/api/v1/jobs/${this.job.id}/animation.${format}?layer=${encodeURIComponent(layer)}`;
  }

  // The name a download of the animation gets when the daemon names none.
  animationName(layer, format) {
    return `${safeName(this.job.name)}-${layer}.${format}`;
  }

  // A layer's animated WebP once it is here ({blob, name}), else null.
  animation(layer) {
    const a = this.anims.get(layer);
    return a && a.state === 'ready' ? a : null;
  }

  // Ask for a layer's animated WebP once (again after it failed), polling
  // while the daemon encodes it; an error answer is shown in #error and
  // the player keeps stepping PNG frames.
  wantAnimation(layer) {
    if (!this.succeeded || !this.job || !this.job.layers.includes(layer)) return;
    const had = this.anims.get(layer);
    if (had && had.state !== 'failed') return;
    const a = { state: 'pending', blob: null, name: '' };
    this.anims.set(layer, a);
    const token = this.token;
    fetchMade(this.animationURL('webp', layer), { signal: this.abort.signal }).then(({ blob, name }) => {
      if (token !== this.token) return;
      a.blob = blob;
      a.name = name || this.animationName(layer, 'webp');
      a.state = 'ready';
      this.animState();
    }, (err) => {
      if (token !== this.token || (err && err.name === 'AbortError')) return;
      a.state = 'failed';
      this.animState();
      this.showError(err.message);
    });
  }

  // The shown layer's animated WebP on the play button (data-animation:
  // pending, ready or failed; empty when none is asked for).
  animState() {
    const a = this.anims.get(this.layer);
    $('play').dataset.animation = a ? a.state : '';
  }

  // Whether Play shows the animated WebP: it is here, every frame is in and
  // it plays at its own speed.
  canAnimate() {
    return !!(this.job && this.animation(this.layer) && this.ready.size === this.job.total
      && this.job.fps <= ANIM_MAX_FPS && (Number($('speed').value) || 1) === 1);
  }

  // Show the animated WebP from its start, for the timer chain `loop`: a
  // blob: URL of its own each time, so that the browser starts it afresh.
  async playAnimation(loop) {
    const layer = this.layer;
    const a = this.animation(layer);
    const url = URL.createObjectURL(a.blob);
    const pre = new Image();
    pre.src = url;
    try {
      await pre.decode();
    } catch (_) {
      URL.revokeObjectURL(url);
      a.state = 'failed'; // not a picture this browser can show: step frames
      this.animState();
      if (this.playing && loop === this.loop) this.schedule();
      return;
    }
    if (!this.playing || loop !== this.loop || this.layer !== layer || !this.job) {
      URL.revokeObjectURL(url);
      return;
    }
    clearTimeout(this.timer);
    if (this.animURL) URL.revokeObjectURL(this.animURL);
    this.animURL = url;
    this.animating = true;
    const img = $('player');
    img.src = url;
    img.dataset.kind = 'webp';
    img.alt = `Animation of the ${layer} layer, ${this.job.total} frames at ${this.job.fps} fps`;
    img.hidden = false;
    $('player-empty').hidden = true;
    $('frame-label').classList.remove('warn');
    this.t0 = performance.now();
    this.current = -1;
    this.animTick(loop);
  }

  // The frame the animated WebP is at, by the clock.
  animFrame() {
    return Math.floor((performance.now() - this.t0) * this.job.fps / 1000) % this.job.total;
  }

  // The label and scrub bar follow the animated WebP, a tick a frame.
  animTick(loop) {
    if (!this.playing || !this.animating || loop !== this.loop) return;
    const t = (performance.now() - this.t0) * this.job.fps / 1000;
    const n = Math.floor(t) % this.job.total;
    if (n !== this.current) {
      this.current = n;
      this.update();
    }
    clearTimeout(this.timer);
    this.timer = setTimeout(() => this.animTick(loop), Math.max(4, (Math.floor(t) + 1 - t) * 1000 / this.job.fps));
  }

  // Leave the animated WebP at the frame it is at (the caller shows it);
  // false when it was not shown.
  stopAnimation() {
    if (!this.animating) return false;
    this.current = this.animFrame();
    this.animating = false;
    clearTimeout(this.timer);
    this.timer = 0;
    this.update();
    return true;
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
      if (token !== this.token || this.current !== n || this.layer !== layer || this.animating) return;
      const img = $('player');
      img.src = src;
      img.dataset.kind = 'png';
      img.alt = `${frameLabel(n, this.job.total)}, ${layer} layer`;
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
    $('frame-label').textContent = frameLabel(n, job.total) + (ready ? '' : ' (not rendered yet)');
    $('play').disabled = this.ready.size < 2;
    const a = $('download-frame');
    if (ready) {
      a.href = this.url(this.layer, n);
      a.download = frameFile(this.layer, n);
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
    if (this.canAnimate()) this.playAnimation(this.loop);
    else this.schedule();
  }

  // Stop; from the animated WebP, show the PNG frame it was at.
  pause() {
    const wasAnimating = this.stopAnimation();
    this.playing = false;
    clearTimeout(this.timer);
    this.timer = 0;
    const b = $('play');
    b.setAttribute('aria-pressed', 'false');
    b.querySelector('.play-text').textContent = 'Play';
    b.classList.remove('playing');
    if (wasAnimating) this.show(this.current);
  }

  // The speed changed: frames at the new pace (the WebP plays at 1x only;
  // stepping goes over to it when it loops).
  reschedule() {
    if (!this.playing) return;
    if (this.animating) {
      if (!this.canAnimate()) this.restart();
      return;
    }
    this.loop++;
    this.schedule();
  }

  // Play on after a change of layer or speed: that layer's animated WebP
  // from its start when it can, else its frames from the current one.
  restart() {
    this.stopAnimation();
    this.loop++;
    if (this.canAnimate()) {
      this.playAnimation(this.loop);
    } else {
      this.show(this.current);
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
    const n = this.next();
    // looping to the start: the animated WebP from there, once it is here
    if (n <= this.current && this.canAnimate()) {
      this.playAnimation(loop);
      return;
    }
    const t0 = performance.now();
    await this.show(n);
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
    downloadWithToken(a.getAttribute('href'), a.download || 'download').catch((err) => this.showError(err.message));
  }
}

function safeName(s) {
  return String(s || 'litblit').replace(/[^A-Za-z0-9._-]/g, '_');
}
