// The Inputs section: the exemplar and the normal map(s), chosen with the
// file inputs, dropped on the drop zone or loaded from the built-in sample;
// each is checked like the daemon would and previewed. The normal-map
// preview is a canvas the local light spots are drawn on (spots.js).

import { checkFile, describe, formatBytes } from './png.js';

const $ = (id) => document.getElementById(id);

// Files whose name says so go to the exemplar slot when dropped together.
const EXEMPLAR_NAME = /exemplar|style|sphere|paint|litsphere/i;
const NORMAL_NAME = /normal|nrm|norm/i;

const byName = (a, b) => a.name.localeCompare(b.name, undefined, { numeric: true });

export class Inputs {
  // limits: /api/v1/info "limits"; onChange(): after any change;
  // onError(message, fieldId): a refused file
  constructor(limits, onChange, onError) {
    this.limits = limits;
    this.onChange = onChange;
    this.onError = onError;
    this.exemplar = null;     // File
    this.exemplarInfo = null; // header info
    this.normals = [];        // File[] in file-name order
    this.normalInfos = [];
    this.normalImage = null;  // HTMLImageElement of the first map
    this.exemplarURL = '';
    this.normalURL = '';
    this.drawOverlay = null;  // (ctx, w, h) => void, set by the spots editor
    this.bind();
  }

  bind() {
    $('exemplar-file').addEventListener('change', (ev) => {
      const f = ev.target.files;
      if (f && f.length) this.setExemplar(f[0]);
    });
    $('normal-files').addEventListener('change', (ev) => {
      const f = ev.target.files;
      if (f && f.length) this.setNormals(Array.from(f));
    });
    const zone = $('drop-zone');
    let depth = 0;
    zone.addEventListener('dragenter', (ev) => {
      ev.preventDefault();
      depth++;
      zone.classList.add('dragging');
    });
    zone.addEventListener('dragover', (ev) => {
      ev.preventDefault();
      if (ev.dataTransfer) ev.dataTransfer.dropEffect = 'copy';
      for (const s of zone.querySelectorAll('.slot'))
        s.classList.toggle('drop-target', s.contains(ev.target));
    });
    zone.addEventListener('dragleave', () => {
      depth = Math.max(0, depth - 1);
      if (depth === 0) this.clearDrag();
    });
    zone.addEventListener('drop', (ev) => {
      ev.preventDefault();
      depth = 0;
      this.clearDrag();
      const files = ev.dataTransfer ? Array.from(ev.dataTransfer.files || []) : [];
      if (files.length) this.dropped(files, ev.target);
    });
    // a file dropped beside the zone must not replace the page
    window.addEventListener('dragover', (ev) => ev.preventDefault());
    window.addEventListener('drop', (ev) => ev.preventDefault());
  }

  clearDrag() {
    const zone = $('drop-zone');
    zone.classList.remove('dragging');
    for (const s of zone.querySelectorAll('.slot')) s.classList.remove('drop-target');
  }

  // Dropped on a slot: that slot takes them. Dropped elsewhere in the zone:
  // names decide, then an empty exemplar slot takes the first file.
  dropped(files, target) {
    const slot = target && target.closest ? target.closest('.slot') : null;
    if (slot && slot.dataset.slot === 'exemplar') {
      this.setExemplar(files[0]);
      return;
    }
    if (slot && slot.dataset.slot === 'normal') {
      this.setNormals(files);
      return;
    }
    let ex = files.find((f) => EXEMPLAR_NAME.test(f.name) && !NORMAL_NAME.test(f.name));
    let rest = files.filter((f) => f !== ex);
    if (!ex && !this.exemplar) {
      ex = rest.find((f) => !NORMAL_NAME.test(f.name));
      rest = rest.filter((f) => f !== ex);
    }
    const jobs = [];
    if (ex) jobs.push(this.setExemplar(ex));
    if (rest.length) jobs.push(this.setNormals(rest));
    return Promise.all(jobs);
  }

  async setExemplar(file) {
    let info;
    try {
      info = await checkFile(file, 'exemplar', this.limits);
    } catch (err) {
      this.onError(err.message, 'exemplar-file');
      $('exemplar-slot').classList.add('invalid');
      return false;
    }
    $('exemplar-slot').classList.remove('invalid');
    this.exemplar = file;
    this.exemplarInfo = info;
    if (this.exemplarURL) URL.revokeObjectURL(this.exemplarURL);
    this.exemplarURL = URL.createObjectURL(file);
    const img = $('exemplar-preview');
    img.src = this.exemplarURL;
    img.hidden = false;
    $('exemplar-empty').hidden = true;
    $('exemplar-info').textContent = `${file.name} · ${describe(info)} · ${formatBytes(file.size)}`;
    this.onChange();
    return true;
  }

  async setNormals(files) {
    const sorted = files.slice().sort(byName);
    const infos = [];
    try {
      for (const f of sorted) infos.push(await checkFile(f, 'normal', this.limits));
    } catch (err) {
      this.onError(err.message, 'normal-files');
      $('normal-slot').classList.add('invalid');
      return false;
    }
    $('normal-slot').classList.remove('invalid');
    this.normals = sorted;
    this.normalInfos = infos;
    const first = sorted[0], fi = infos[0];
    let text = `${first.name} · ${describe(fi)} · ${formatBytes(first.size)}`;
    if (sorted.length > 1) {
      const total = sorted.reduce((s, f) => s + f.size, 0);
      const same = infos.every((i) => i.width === fi.width && i.height === fi.height);
      text = `${sorted.length} maps (a sequence, one per frame) · ${first.name} … ${sorted[sorted.length - 1].name} · ` +
        `${same ? `${fi.width} × ${fi.height}` : 'mixed sizes'} · ${formatBytes(total)}`;
    }
    $('normal-info').textContent = text;
    await this.loadNormalImage(first);
    this.onChange();
    return true;
  }

  loadNormalImage(file) {
    if (this.normalURL) URL.revokeObjectURL(this.normalURL);
    this.normalURL = URL.createObjectURL(file);
    const img = new Image();
    return new Promise((resolve) => {
      img.onload = () => {
        this.normalImage = img;
        const canvas = $('normal-preview');
        // drawn at 512..768 px so the spot rings stay crisp when shown larger
        const side = Math.max(img.naturalWidth, img.naturalHeight);
        const s = Math.min(768, Math.max(512, side)) / side;
        canvas.width = Math.max(1, Math.round(img.naturalWidth * s));
        canvas.height = Math.max(1, Math.round(img.naturalHeight * s));
        canvas.hidden = false;
        $('normal-empty').hidden = true;
        this.redraw();
        resolve();
      };
      img.onerror = () => {
        // the header was fine but the browser cannot show it: keep the file
        this.normalImage = null;
        resolve();
      };
      img.src = this.normalURL;
    });
  }

  redraw() {
    const canvas = $('normal-preview');
    const ctx = canvas.getContext('2d');
    ctx.clearRect(0, 0, canvas.width, canvas.height);
    if (this.normalImage) ctx.drawImage(this.normalImage, 0, 0, canvas.width, canvas.height);
    if (this.drawOverlay) this.drawOverlay(ctx, canvas.width, canvas.height);
  }

  // The built-in sample, shipped beside the page (made by `litblit sample`).
  async useSample() {
    const get = async (url, name) => {
      const resp = await fetch(url, { cache: 'no-cache' });
      if (!resp.ok) throw new Error(`cannot load the sample ${url}: ${resp.status}`);
      const blob = await resp.blob();
      return new File([blob], name, { type: 'image/png' });
    };
    const [ex, nm] = await Promise.all([
      get('sample-exemplar.png', 'sample-exemplar.png'),
      get('sample-normals.png', 'sample-normals.png'),
    ]);
    const ok1 = await this.setExemplar(ex);
    const ok2 = await this.setNormals([nm]);
    return ok1 && ok2;
  }

  ready() {
    return this.exemplar !== null && this.normals.length > 0;
  }

  totalBytes() {
    return (this.exemplar ? this.exemplar.size : 0) + this.normals.reduce((s, f) => s + f.size, 0);
  }

  // The default job name: the normal map's file name without extension,
  // frame number or a "normals" suffix ("golem.000.png" -> "golem").
  defaultName() {
    if (!this.normals.length) return '';
    let stem = this.normals[0].name.replace(/\.png$/i, '');
    if (this.normals.length > 1) stem = stem.replace(/[._-]?\d+$/, '') || stem;
    stem = stem.replace(/[._-](normals?|nrm)$/i, '') || stem;
    return stem.replace(/[^\x20-\x7e]/g, '_').slice(0, 100);
  }
}
