// Following one job: its progress bar and status line, a thumbnail per
// finished frame, and the player fed as frames arrive. Progress comes from
// the job's Server-Sent Events; without EventSource, with a token (an
// EventSource cannot send headers) or when the stream fails, the job is
// polled every second instead. The job's "warnings" (about the normal
// maps' conventions) are known once map 0 is decoded: they come with the
// status document and the "done" event, and the status is asked for once
// when the first frame is in so that a long job shows them early.

import { getJSON, needsToken, resourceURL } from './api.js';
import { frameName } from './frames.js';

const $ = (id) => document.getElementById(id);
const TERMINAL = new Set(['succeeded', 'failed', 'canceled']);

function seconds(a, b) {
  const t = (Date.parse(b) - Date.parse(a)) / 1000;
  return Number.isFinite(t) && t >= 0 ? t : null;
}

export class Tracker {
  // player: the Player; onEnd(doc): the job reached a final status;
  // showError(message): puts a message in #error; showWarnings(list): the
  // job's warnings ([] for none)
  constructor(player, onEnd, showError, showWarnings) {
    this.player = player;
    this.onEnd = onEnd;
    this.showError = showError;
    this.showWarnings = showWarnings || (() => {});
    this.asked = false; // the status asked for once the first frame is in
    this.id = '';
    this.es = null;
    this.pollTimer = 0;
    this.total = 0;
    this.done = 0;
    this.status = '';
    this.thumbs = new Map(); // index -> element
    this.thumbLayer = 'final';
  }

  stop() {
    if (this.es) {
      this.es.close();
      this.es = null;
    }
    clearTimeout(this.pollTimer);
    this.pollTimer = 0;
  }

  // Forget the job (deleted): empty progress, thumbnails and player.
  reset(text) {
    this.stop();
    this.id = '';
    this.asked = false;
    this.showWarnings([]);
    this.thumbs.clear();
    $('thumbs').textContent = '';
    $('progress').max = 1;
    $('progress').value = 0;
    $('status').textContent = text || '';
    $('cancel-current').hidden = true;
    $('result-meta').textContent = 'No job open';
    this.player.clear();
  }

  // Show a job from its status document (it must carry "spec": the submit
  // answer or GET /api/v1/jobs/{id}) and follow it until it ends.
  open(doc) {
    this.reset();
    this.id = doc.id;
    const layers = (doc.spec && doc.spec.layers) || ['final'];
    this.thumbLayer = layers.includes('final') ? 'final' : layers[0];
    this.player.setJob(doc);
    this.apply(doc);
    if (!TERMINAL.has(doc.status)) this.follow();
  }

  async openId(id) {
    const doc = await getJSON(`/api/v1/jobs/${id}`);
    this.open(doc);
    return doc;
  }

  follow() {
    const id = this.id;
    if (typeof EventSource === 'undefined' || needsToken()) {
      this.poll(id);
      return;
    }
    let ended = false;
    const es = new EventSource(`/api/v1/jobs/${id}/events`);
    this.es = es;
    es.addEventListener('progress', (ev) => {
      const d = JSON.parse(ev.data);
      this.progress(d.done, d.total, this.status === 'queued' && d.done > 0 ? 'running' : this.status);
    });
    es.addEventListener('frame', (ev) => {
      const d = JSON.parse(ev.data);
      if (this.status === 'queued') this.progress(this.done, this.total, 'running');
      this.frame(d.index);
      if (!this.asked) {
        this.asked = true;
        getJSON(`/api/v1/jobs/${id}`).then((doc) => {
          if (this.id === id && this.es === es) this.showWarnings(doc.warnings);
        }, () => {});
      }
    });
    es.addEventListener('done', (ev) => {
      ended = true;
      try {
        const d = JSON.parse(ev.data);
        if (this.id === id && d && Array.isArray(d.warnings)) this.showWarnings(d.warnings);
      } catch (_) { /* the status document below says it too */ }
      es.close();
      if (this.es === es) this.es = null;
      this.refresh(id);
    });
    es.addEventListener('error', () => {
      if (ended || this.es !== es) return;
      // the stream broke (or never opened): poll from here on
      es.close();
      this.es = null;
      this.poll(id);
    });
  }

  poll(id) {
    const tick = async () => {
      if (this.id !== id) return;
      let doc;
      try {
        doc = await getJSON(`/api/v1/jobs/${id}`);
      } catch (err) {
        if (this.id !== id) return;
        if (err.status === 404) {
          this.reset('The job no longer exists.');
          return;
        }
        $('status').textContent = `Lost the daemon (${err.message}); retrying…`;
        this.pollTimer = setTimeout(tick, 2000);
        return;
      }
      if (this.id !== id) return;
      this.apply(doc);
      if (!TERMINAL.has(doc.status)) this.pollTimer = setTimeout(tick, 1000);
    };
    this.pollTimer = setTimeout(tick, 0);
  }

  // The final state after a "done" event: the status document says how.
  async refresh(id) {
    try {
      const doc = await getJSON(`/api/v1/jobs/${id}`);
      if (this.id === id) this.apply(doc);
    } catch (err) {
      if (this.id === id) this.poll(id);
    }
  }

  apply(doc) {
    const p = doc.progress || { done: 0, total: 0 };
    for (const f of doc.frames || []) this.frame(f.index);
    this.progress(p.done, p.total, doc.status, doc);
    if (Array.isArray(doc.warnings)) this.showWarnings(doc.warnings);
    const name = doc.name || doc.id.slice(0, 8);
    const mode = doc.spec ? ` · ${doc.spec.mode}` : '';
    $('result-meta').textContent = `${name}${mode} · ${p.total} frame${p.total === 1 ? '' : 's'} · ${doc.status}`;
    if (TERMINAL.has(doc.status)) {
      this.stop();
      if (doc.status === 'failed' && doc.error) this.showError(doc.error);
      if (doc.status === 'succeeded') this.player.succeededJob(doc.id);
      this.onEnd(doc);
    }
  }

  progress(done, total, status, doc) {
    this.done = done;
    this.total = total;
    this.status = status || this.status;
    const bar = $('progress');
    bar.max = Math.max(1, total);
    bar.value = Math.min(done, total);
    let text;
    switch (this.status) {
      case 'queued':
        text = `Queued: waiting for a render worker (${total} frames).`;
        break;
      case 'running':
        text = `Rendering: ${done} of ${total} frames.`;
        break;
      case 'succeeded': {
        const t = doc ? seconds(doc.started_at, doc.finished_at) : null;
        text = `Done: ${total} frame${total === 1 ? '' : 's'}${t === null ? '' : t < 1 ? ' in under a second' : ` in ${t} s`}.`;
        break;
      }
      case 'failed':
        text = `Failed after ${done} of ${total} frames.`;
        break;
      case 'canceled':
        text = `Canceled after ${done} of ${total} frames.`;
        break;
      default:
        text = `${done} of ${total} frames.`;
    }
    $('status').textContent = text;
    $('status').dataset.state = this.status;
    $('cancel-current').hidden = TERMINAL.has(this.status);
  }

  // A finished frame: its thumbnail, in frame order, and the player.
  frame(index) {
    if (this.thumbs.has(index)) return;
    const id = this.id;
    const btn = document.createElement('button');
    btn.type = 'button';
    btn.className = 'thumb-btn';
    btn.dataset.index = String(index);
    btn.setAttribute('aria-label', `Show ${frameName(index)}`);
    const img = document.createElement('img');
    img.className = 'thumb';
    img.alt = frameName(index);
    img.decoding = 'async';
    img.width = 64;
    img.height = 64;
    btn.appendChild(img);
    btn.addEventListener('click', () => {
      this.player.pause();
      this.player.follow = false;
      this.player.show(index);
    });
    let before = null;
    for (const [i, el] of this.thumbs) if (i > index && (!before || i < Number(before.dataset.index))) before = el;
    $('thumbs').insertBefore(btn, before);
    this.thumbs.set(index, btn);
    resourceURL(`/api/v1/jobs/${id}/frames/${index}.png?layer=${this.thumbLayer}`)
      .then((src) => { if (this.id === id) img.src = src; })
      .catch(() => btn.classList.add('broken'));
    this.player.addFrame(index);
  }
}
