// The live preview beside the inputs: one frame of the job as the form
// stands, rendered small by the daemon (POST /api/v1/preview) and redrawn
// on every change: a parameter, the light spots, the frame on the scrub
// bar, or the light itself, turned by dragging on the normal-map preview
// (a short click there still places a light spot). The exemplar and the
// frame's normal map go up once as assets (POST /api/v1/assets), then
// each preview sends only the job document with their ids (the exemplar
// normal map's too, uploaded when it was chosen). At most one
// preview request is in flight: changes meanwhile only mark the preview
// stale, and the newest state is asked for when the answer is in; an
// answer older than the one shown is dropped.

import { ApiError, authHeaders, postAsset } from './api.js';
import { frameLabel, frameName } from './frames.js';

const $ = (id) => document.getElementById(id);
const SIZE = 256;
const DRAG_PX = 4; // a pointer moving further than this drags the light

export class LivePreview {
  // inputs, form, spots: the page's; onDrag(): after the light moved
  constructor(inputs, form, spots, onDrag) {
    this.inputs = inputs;
    this.form = form;
    this.spots = spots;
    this.onDrag = onDrag;
    this.img = $('live-img');
    this.status = $('live-status');
    this.scrub = $('live-frame');
    this.ids = new WeakMap(); // File -> Promise of its asset id
    this.busy = false;
    this.stale = false;
    this.asked = 0; // serial of the last request sent
    this.shown = 0; // serial of the picture shown
    this.url = '';
    this.inFlight = 0; // requests open now (the browser test reads it)
    this.maxInFlight = 0;
    this.scrub.addEventListener('input', () => this.changed());
    this.bindDrag($('normal-preview'));
  }

  // The frame the scrub bar shows, within the job's frames.
  frame(frames) {
    this.scrub.max = String(Math.max(0, frames - 1));
    const f = Math.min(Number(this.scrub.value) || 0, frames - 1);
    $('live-frame-out').textContent = frameLabel(Math.max(0, f), frames);
    return Math.max(0, f);
  }

  // Drag to turn the light: horizontal motion turns φ, vertical θ, both
  // ends of the sweep together (so an animated light keeps its motion),
  // the way the pointer goes (the gizmo's dots move with it); a drag
  // across the whole image turns by 90° at most. onLight(), when set,
  // is told on every step (the light gizmo redraws).
  bindDrag(canvas) {
    let start = null;
    canvas.addEventListener('pointerdown', (ev) => {
      start = { x: ev.clientX, y: ev.clientY, moved: false,
        theta: [this.form.number('theta-start'), this.form.number('theta-end')],
        phi: [this.form.number('phi-start'), this.form.number('phi-end')] };
      canvas.setPointerCapture(ev.pointerId);
    });
    canvas.addEventListener('pointermove', (ev) => {
      if (!start) return;
      const dx = ev.clientX - start.x, dy = ev.clientY - start.y;
      if (!start.moved && Math.hypot(dx, dy) < DRAG_PX) return;
      start.moved = true;
      const r = canvas.getBoundingClientRect();
      // the highlight follows the pointer: more φ moves it left (n = Rᵀh)
      const dphi = (-dx / Math.max(1, r.width)) * 90;
      const dtheta = (-dy / Math.max(1, r.height)) * 90;
      this.setAngle('phi', start.phi, dphi);
      this.setAngle('theta', start.theta, dtheta);
      canvas.dataset.dragged = '1';
      if (this.onDrag) this.onDrag();
      if (this.onLight) this.onLight();
      this.changed();
    });
    const end = () => {
      start = null;
    };
    canvas.addEventListener('pointerup', end);
    canvas.addEventListener('pointercancel', end);
  }

  setAngle(name, base, delta) {
    for (const [i, which] of [[0, 'start'], [1, 'end']]) {
      const input = $(`${name}-${which}`);
      const lo = Number(input.min), hi = Number(input.max);
      let v = Math.round((base[i] + delta) * 10) / 10;
      if (Number.isFinite(lo) && input.min !== '') v = Math.max(lo, v);
      if (Number.isFinite(hi) && input.max !== '') v = Math.min(hi, v);
      input.value = String(v);
    }
  }

  // The asset id of a file, uploading it once.
  assetId(file, type) {
    let p = this.ids.get(file);
    if (!p) {
      p = postAsset(file, type).then((doc) => doc.id);
      p.catch(() => this.ids.delete(file));
      this.ids.set(file, p);
    }
    return p;
  }

  // Something changed: ask for a new preview, or mark it stale while one
  // is in flight.
  changed() {
    if (!this.inputs.ready()) {
      this.status.textContent = this.inputs.exnPending && this.inputs.exemplar && this.inputs.normals.length ?
        'Waiting for the exemplar normal map to be uploaded…' : 'Choose an exemplar and a normal map to see a preview.';
      return;
    }
    if (this.busy) {
      this.stale = true;
      return;
    }
    this.run();
  }

  async run() {
    this.busy = true;
    this.stale = false;
    const serial = ++this.asked;
    try {
      const doc = this.form.collect(this.spots.toJSON(), this.inputs.defaultName(),
        this.inputs.exemplarNormalsId());
      const frame = this.frame(doc.frames);
      const parts = this.inputs.normalParts();
      const part = parts[parts.length > 1 ? frame : 0];
      doc.exemplar = await this.assetId(this.inputs.exemplar, 'image/png');
      const mapId = part.send ? await this.assetId(part.file, part.type) : part.ref;
      if (parts.length > 1) {
        // a sequence: the frame's map at its place, the others as given
        doc.normals = await Promise.all(parts.map((p, i) => (i === frame ? mapId :
          p.send ? this.assetId(p.file, p.type) : p.ref)));
      } else {
        doc.normals = mapId;
      }
      delete doc.name;
      this.inFlight++;
      this.maxInFlight = Math.max(this.maxInFlight, this.inFlight);
      let resp;
      try {
        resp = await fetch('/api/v1/preview', {
          method: 'POST',
          headers: authHeaders({ 'Content-Type': 'application/json' }),
          body: JSON.stringify({ job: doc, frame, size: SIZE }),
        });
      } finally {
        this.inFlight--;
      }
      if (!resp.ok) {
        let msg = `HTTP ${resp.status}`;
        try {
          const e = (await resp.json()).error;
          msg = e.message || msg;
        } catch (_) { /* not JSON */ }
        if (resp.status !== 429) this.status.textContent = `No preview: ${msg}`;
        if (resp.status === 429) this.stale = true; // try again shortly
        return;
      }
      const blob = await resp.blob();
      if (serial < this.shown) return; // an older answer: dropped
      this.shown = serial;
      if (this.url) URL.revokeObjectURL(this.url);
      this.url = URL.createObjectURL(blob);
      this.img.src = this.url;
      this.img.hidden = false;
      this.img.dataset.serial = String(serial);
      const t = resp.headers.get('Server-Timing') || '';
      const ms = (t.match(/render;dur=([\d.]+)/) || [])[1];
      const prep = (t.match(/prepare;dur=([\d.]+)/) || [])[1];
      this.status.textContent = `${frameName(frame)}: ` +
        (resp.headers.get('X-Litblit-Preview-Cache') === 'hit' ?
          `${ms} ms` : `prepared in ${prep} ms, rendered in ${ms} ms`);
    } catch (err) {
      // a form that does not validate yet, an upload refused: say so
      this.status.textContent = `No preview: ${err instanceof ApiError || err.message ? err.message : err}`;
    } finally {
      this.busy = false;
      if (this.stale) setTimeout(() => this.changed(), 0);
    }
  }
}
