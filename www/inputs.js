// The Inputs section: the exemplar and the normal map(s), chosen with the
// file inputs, dropped on the drop zone or loaded from the built-in sample;
// each is checked like the daemon would and previewed. The normal-map
// preview is a canvas the local light spots are drawn on (spots.js).
// OpenEXR normal maps (when GET /api/v1/info "input_types" has image/x-exr)
// are uploaded as assets as soon as they are chosen: the daemon checks
// them and its answer gives their size, which the preview (a placeholder:
// a browser cannot show an EXR) and the spot placing need. The job then
// names them by asset id instead of sending them again.
// The optional exemplar normal map (the painting's own normals, PNG or
// OpenEXR; the job key exemplar_normals) goes up as an asset
// (?purpose=normals) as soon as it is chosen, for every format: the
// daemon checks it, and its coverage picture (GET
// /api/v1/assets/{id}/coverage.png: the normals the map shows, on a
// sphere, read by the conventions chosen for it) is shown beside it.

import { assetExists, postAsset, request } from './api.js';
import { checkFile, describe, formatBytes, sniff } from './png.js';

const $ = (id) => document.getElementById(id);

// Files whose name says so go to the exemplar slot when dropped together.
const EXEMPLAR_NAME = /exemplar|style|sphere|paint|litsphere/i;
const NORMAL_NAME = /normal|nrm|norm/i;
// A dropped file named like both is the exemplar's normal map (the
// Blender add-on's paint_F_normals.png beside paint_F.png).
const EXN_NAME = /exemplar|paint/i;

const EXR_NAME = /\.exr$/i;
const EXR_TYPE = 'image/x-exr';
// the file-name extension of each input type the daemon names
const EXTENSIONS = { 'image/png': '.png', 'image/x-exr': '.exr' };

const byName = (a, b) => a.name.localeCompare(b.name, undefined, { numeric: true });

export class Inputs {
  // limits: /api/v1/info "limits"; types: its "input_types" (the normal
  // maps' formats); onChange(): after any change; onError(message,
  // fieldId): a refused file
  constructor(limits, types, onChange, onError) {
    this.limits = limits;
    this.types = types && types.length ? types : ['image/png'];
    this.exr = this.types.includes(EXR_TYPE);
    this.onChange = onChange;
    this.onError = onError;
    this.exemplar = null;     // File
    this.exemplarInfo = null; // header info
    this.normals = [];        // File[] in file-name order
    this.normalInfos = [];    // PNG header info, or the EXR's asset document
    this.normalImage = null;  // HTMLImageElement of the first map (PNG)
    this.placeholder = null;  // {name, width, height} of the first map (EXR)
    this.checking = 0;        // serial of the set of maps being checked
    this.pending = false;     // maps being checked or uploaded
    this.exemplarURL = '';
    this.normalURL = '';
    this.drawOverlay = null;  // (ctx, w, h) => void, set by the spots editor
    // the exemplar normal map: {file, id, type, format, width, height}
    // once the daemon holds it; exnChecking: serial of the file being
    // uploaded; exnPending: one is on its way
    this.exn = null;
    this.exnOffered = true; // the daemon takes exemplar_normals
    this.exnChecking = 0;
    this.exnPending = false;
    // the coverage picture: the query of its conventions ('?y=down', ''
    // for the defaults, null when none can be drawn: world space), set by
    // the page; the URL asked for, its blob: URL, what went wrong
    this.coverageQuery = () => '';
    this.coverageAsked = null;
    this.coverageURL = '';
    this.coverageNote = '';
    this.coverageRefused = false; // the daemon read no normal map that way (422)
    this.describeTypes();
    this.bind();
  }

  // The file input, the hints and the drop hint say what the daemon takes.
  describeTypes() {
    const accept = [];
    for (const t of this.types) accept.push(t, EXTENSIONS[t] || '');
    $('normal-files').accept = accept.filter(Boolean).join(',');
    const names = this.exr ? 'PNG or OpenEXR' : 'PNG';
    this.normalText = `No file chosen · normal maps, ${names}`;
    $('normal-info').textContent = this.normalText;
    $('drop-types').textContent = names;
    $('exn-file').accept = $('normal-files').accept;
    this.exnText = `No file chosen · ${names}`;
    $('exn-info').textContent = this.exnText;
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
    $('exn-file').addEventListener('change', (ev) => {
      const f = ev.target.files;
      if (f && f.length) this.setExemplarNormals(f[0]);
      ev.target.value = ''; // the same file chosen again is a change too
    });
    $('exn-clear').addEventListener('click', () => {
      this.clearExemplarNormals();
      $('exn-file').focus();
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
      for (const s of zone.querySelectorAll('.slot, .exn'))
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
    for (const s of zone.querySelectorAll('.slot, .exn')) s.classList.remove('drop-target');
  }

  // Dropped on a slot: that slot takes them. Dropped elsewhere in the zone:
  // names decide, then an empty exemplar slot takes the first file.
  dropped(files, target) {
    const slot = target && target.closest ? target.closest('[data-slot]') : null;
    if (slot && slot.dataset.slot === 'exemplar-normals') {
      this.setExemplarNormals(files[0]);
      return;
    }
    if (slot && slot.dataset.slot === 'exemplar') {
      this.setExemplar(files[0]);
      return;
    }
    if (slot && slot.dataset.slot === 'normal') {
      this.setNormals(files);
      return;
    }
    // an EXR is never an exemplar
    const maybeEx = (f) => !NORMAL_NAME.test(f.name) && !EXR_NAME.test(f.name);
    const exn = this.exnOffered ? files.find((f) => EXN_NAME.test(f.name) && NORMAL_NAME.test(f.name)) : undefined;
    let ex = files.find((f) => EXEMPLAR_NAME.test(f.name) && maybeEx(f));
    let rest = files.filter((f) => f !== ex && f !== exn);
    if (!ex && !this.exemplar) {
      ex = rest.find(maybeEx);
      rest = rest.filter((f) => f !== ex);
    }
    const jobs = [];
    // the exemplar before its normal map, which is checked against its size
    const first = ex ? this.setExemplar(ex) : Promise.resolve(true);
    jobs.push(first);
    if (exn) jobs.push(first.then(() => this.setExemplarNormals(exn)));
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
    this.showExemplarNormals();
    this.onChange();
    return true;
  }

  // Whether the daemon takes an exemplar normal map (an older one has no
  // exemplar_guide choices and refuses the key): without, no slot for it.
  offerExemplarNormals(yes) {
    this.exnOffered = !!yes;
    $('exn-box').hidden = !yes;
    if (!yes && this.exn) this.clearExemplarNormals();
  }

  // "is WxH, the exemplar is WxH" when the exemplar normal map `m` and
  // the exemplar differ in size (the daemon's words), else ''.
  sizeMismatch(m) {
    const e = this.exemplarInfo;
    if (!m || !e || (m.width === e.width && m.height === e.height)) return '';
    return `is ${m.width}x${m.height}, the exemplar is ${e.width}x${e.height}`;
  }

  // The exemplar normal map: checked here as far as a header goes, then
  // uploaded as an asset (?purpose=normals: the daemon refuses a file
  // that is no normal map at once). A refused file leaves the one before.
  async setExemplarNormals(file) {
    const serial = ++this.exnChecking;
    const stale = () => serial !== this.exnChecking;
    const prefix = `exemplar_normals part ("${file.name.slice(0, 80)}"): `;
    const slot = $('exn-box');
    this.exnPending = true;
    slot.setAttribute('aria-busy', 'true');
    let doc, info;
    try {
      // an OpenEXR map is the daemon's to check
      const exr = this.exr && (await sniff(file)) === 'exr';
      info = exr ? { format: 'exr' } : await checkFile(file, 'exemplar_normals', this.limits, this.exr);
      if (stale()) return false;
      const type = info.format === 'exr' ? EXR_TYPE : 'image/png';
      const maxBytes = this.limits && this.limits.max_upload_bytes;
      if (maxBytes && file.size > maxBytes)
        throw new Error(`${prefix}body is larger than the limit of ${maxBytes} bytes (max_upload_bytes)`);
      const mismatch = info.format === 'exr' ? '' : this.sizeMismatch(info);
      if (mismatch) throw new Error(prefix + mismatch);
      $('exn-info').textContent = `Uploading ${file.name} to the daemon…`;
      try {
        doc = await postAsset(file, type, (loaded, total) => {
          if (!stale()) $('exn-info').textContent = `Uploading ${file.name}: ${formatBytes(loaded)} of ${formatBytes(total)}…`;
        }, 'normals');
      } catch (err) {
        throw new Error(prefix + err.message);
      }
      if (!doc || typeof doc.id !== 'string' || !(doc.width > 0) || !(doc.height > 0))
        throw new Error(prefix + 'the daemon\'s answer has no asset id and size');
      const late = this.sizeMismatch(doc);
      if (late) throw new Error(prefix + late);
      if (stale()) return false;
      this.exn = {
        file, id: doc.id, type: doc.type || type, format: info.format === 'exr' ? 'exr' : 'png',
        width: doc.width, height: doc.height, channels: doc.channels, bitDepth: doc.bit_depth,
        info: info.format === 'exr' ? null : info,
      };
    } catch (err) {
      if (stale()) return false;
      this.exnPending = false;
      slot.removeAttribute('aria-busy');
      this.showExemplarNormals();
      slot.classList.add('invalid');
      this.onError(err.message, 'exn-file');
      return false;
    }
    this.exnPending = false;
    slot.removeAttribute('aria-busy');
    slot.classList.remove('invalid');
    this.coverageAsked = null;
    this.coverageNote = '';
    this.showExemplarNormals();
    this.loadCoverage();
    this.onChange();
    return true;
  }

  clearExemplarNormals() {
    this.exnChecking++;
    this.exnPending = false;
    this.exn = null;
    this.coverageAsked = null;
    $('exn-box').removeAttribute('aria-busy');
    $('exn-box').classList.remove('invalid');
    this.showExemplarNormals();
    this.onChange();
  }

  // The slot as the exemplar normal map stands: its name and size (and a
  // size that no longer matches a newly chosen exemplar), the coverage
  // sphere, the Clear button and the map's conventions.
  showExemplarNormals() {
    const m = this.exn;
    $('exn-clear').hidden = !m;
    $('exn-guide').hidden = !m;
    $('exn-box').classList.toggle('chosen', !!m);
    if (!m) {
      if (this.coverageURL) URL.revokeObjectURL(this.coverageURL);
      this.coverageURL = '';
      this.coverageNote = '';
      $('exn-sphere').hidden = true;
      $('exn-coverage').removeAttribute('src');
      $('exn-info').textContent = this.exnText;
      return;
    }
    const what = describe(m.info || { format: 'exr', width: m.width, height: m.height,
      channels: m.channels, bitDepth: m.bitDepth });
    let text = `${m.file.name} · ${what} · ${formatBytes(m.file.size)}`;
    const mismatch = this.sizeMismatch(m);
    if (mismatch) text += ` · ${mismatch}: choose a map of the exemplar's size`;
    if (this.coverageNote) text += ` · ${this.coverageNote}`;
    $('exn-info').textContent = text;
    $('exn-box').classList.toggle('invalid', mismatch !== '' || this.coverageRefused);
  }

  // The daemon's picture of what the map covers (128 px), read by the
  // conventions chosen for it; asked again when they change. A map the
  // daemon cannot read that way (422: no normal map read so) gets its
  // words instead, and the box is marked; the job would be refused.
  async loadCoverage() {
    const m = this.exn;
    if (!m) return;
    const q = this.coverageQuery();
    const url = q === null ? '' : `/api/v1/assets/${m.id}/coverage.png${q}`;
    if (url === this.coverageAsked) return;
    this.coverageAsked = url;
    const current = () => this.exn === m && this.coverageAsked === url;
    const show = (src, note, refused) => {
      this.coverageRefused = !!refused;
      if (this.coverageURL) URL.revokeObjectURL(this.coverageURL);
      this.coverageURL = src;
      if (src) $('exn-coverage').src = src;
      else $('exn-coverage').removeAttribute('src');
      $('exn-sphere').hidden = !src;
      this.coverageNote = note;
      this.showExemplarNormals();
    };
    if (!url) {
      show('', 'no coverage picture for world space');
      return;
    }
    try {
      const blob = await (await request('GET', url)).blob();
      if (current()) show(URL.createObjectURL(blob), '');
    } catch (err) {
      if (current()) show('', `no coverage picture: ${err.message}`, err.status === 422);
    }
  }

  async setNormals(files) {
    const sorted = files.slice().sort(byName);
    const infos = [];
    const serial = ++this.checking;
    const stale = () => serial !== this.checking;
    const fail = (message) => {
      if (stale()) return false;
      this.pending = false;
      $('normal-info').textContent = this.normalText; // what is still chosen
      this.onError(message, 'normal-files');
      $('normal-slot').classList.add('invalid');
      return false;
    };
    this.pending = true;
    $('normal-slot').setAttribute('aria-busy', 'true');
    try {
      for (let i = 0; i < sorted.length; i++) {
        const f = sorted[i];
        if ((await sniff(f)) === 'exr' && this.exr) {
          infos.push(await this.uploadExr(f, i, sorted.length, stale));
        } else {
          infos.push(await checkFile(f, 'normal', this.limits, this.exr));
        }
        if (stale()) return false;
      }
    } catch (err) {
      return fail(err.message);
    } finally {
      if (!stale()) $('normal-slot').removeAttribute('aria-busy');
    }
    if (stale()) return false;
    this.pending = false;
    $('normal-slot').classList.remove('invalid');
    this.normals = sorted;
    this.normalInfos = infos;
    const first = sorted[0], fi = infos[0];
    let text = `${first.name} · ${describe(fi)} · ${formatBytes(first.size)}`;
    if (sorted.length > 1) {
      const total = sorted.reduce((s, f) => s + f.size, 0);
      const same = infos.every((i) => i.width === fi.width && i.height === fi.height);
      const exrs = infos.filter((i) => i.format === 'exr').length;
      const kind = exrs === 0 ? '' : exrs === infos.length ? 'OpenEXR · ' : `${exrs} OpenEXR · `;
      text = `${sorted.length} maps (a sequence, one per frame) · ${first.name} … ${sorted[sorted.length - 1].name} · ` +
        `${kind}${same ? `${fi.width} × ${fi.height}` : 'mixed sizes'} · ${formatBytes(total)}`;
    }
    if (fi.format === 'exr') text += ' · no preview: a browser cannot show OpenEXR';
    this.normalText = text;
    $('normal-info').textContent = text;
    await this.loadNormalImage(first, fi);
    this.onChange();
    return true;
  }

  // An OpenEXR map, checked by the daemon: POST /api/v1/assets. Resolves
  // to {format: "exr", width, height, channels, bitDepth, id}; rejects with
  // the daemon's message, prefixed like a multipart part's.
  async uploadExr(file, i, n, stale) {
    const maxBytes = this.limits && this.limits.max_upload_bytes;
    const prefix = `normal part ("${file.name.slice(0, 80)}"): `;
    if (maxBytes && file.size > maxBytes)
      throw new Error(`body is larger than the limit of ${maxBytes} bytes (max_upload_bytes)`);
    const what = n > 1 ? `${file.name} (${i + 1} of ${n})` : file.name;
    const say = (t) => { if (!stale()) $('normal-info').textContent = t; };
    say(`Checking ${what} with the daemon…`);
    let doc;
    try {
      doc = await postAsset(file, EXR_TYPE, (loaded, total) =>
        say(`Uploading ${what} to check it: ${formatBytes(loaded)} of ${formatBytes(total)}…`), 'normals');
    } catch (err) {
      throw new Error(prefix + err.message);
    }
    if (!doc || typeof doc.id !== 'string' || !(doc.width > 0) || !(doc.height > 0))
      throw new Error(prefix + 'the daemon\'s answer has no asset id and size');
    return {
      format: 'exr', id: doc.id, type: doc.type || EXR_TYPE, width: doc.width, height: doc.height,
      channels: doc.channels, bitDepth: doc.bit_depth,
    };
  }

  // The preview canvas at the map's aspect, drawn at 512..768 px so the
  // spot rings stay crisp when shown larger.
  sizeCanvas(w, h) {
    const canvas = $('normal-preview');
    const side = Math.max(w, h);
    const s = Math.min(768, Math.max(512, side)) / side;
    canvas.width = Math.max(1, Math.round(w * s));
    canvas.height = Math.max(1, Math.round(h * s));
    canvas.hidden = false;
    $('normal-empty').hidden = true;
  }

  loadNormalImage(file, info) {
    if (this.normalURL) URL.revokeObjectURL(this.normalURL);
    this.normalURL = '';
    const canvas = $('normal-preview');
    if (info && info.format === 'exr') {
      // no decoder here: a placeholder of the map's size, from the daemon
      this.normalImage = null;
      this.placeholder = { name: file.name, width: info.width, height: info.height };
      this.sizeCanvas(info.width, info.height);
      canvas.setAttribute('aria-label', `Normal map ${file.name}, OpenEXR ${info.width} × ${info.height}, not shown: ` +
        'click to place a local light spot');
      this.redraw();
      return Promise.resolve();
    }
    this.placeholder = null;
    canvas.setAttribute('aria-label', 'Normal-map preview: click to place a local light spot');
    this.normalURL = URL.createObjectURL(file);
    const img = new Image();
    return new Promise((resolve) => {
      img.onload = () => {
        this.normalImage = img;
        this.sizeCanvas(img.naturalWidth, img.naturalHeight);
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
    else if (this.placeholder) this.drawPlaceholder(ctx, canvas.width, canvas.height);
    if (this.drawOverlay) this.drawOverlay(ctx, canvas.width, canvas.height);
  }

  // What stands for an OpenEXR map: its frame, its name and size.
  drawPlaceholder(ctx, w, h) {
    const p = this.placeholder;
    const u = Math.max(1, Math.min(w, h) / 320);
    ctx.save();
    ctx.fillStyle = '#eef1f8';
    ctx.fillRect(0, 0, w, h);
    ctx.strokeStyle = '#9aa6c4';
    ctx.lineWidth = 2 * u;
    ctx.setLineDash([6 * u, 4 * u]);
    ctx.strokeRect(u, u, w - 2 * u, h - 2 * u);
    ctx.setLineDash([]);
    ctx.fillStyle = '#3d4660';
    ctx.textAlign = 'center';
    ctx.textBaseline = 'middle';
    ctx.font = `650 ${20 * u}px system-ui, sans-serif`;
    ctx.fillText('OpenEXR', w / 2, h / 2 - 26 * u);
    ctx.font = `500 ${13 * u}px system-ui, sans-serif`;
    const name = p.name.length > 34 ? p.name.slice(0, 16) + '…' + p.name.slice(-16) : p.name;
    ctx.fillText(name, w / 2, h / 2 + 2 * u);
    ctx.fillStyle = '#5f6777';
    ctx.fillText(`${p.width} × ${p.height} · no preview in the browser`, w / 2, h / 2 + 24 * u);
    ctx.restore();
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
    // the sample is a lit sphere: a map of another painting goes
    if (this.exn || this.exnPending) this.clearExemplarNormals();
    const ok1 = await this.setExemplar(ex);
    const ok2 = await this.setNormals([nm]);
    return ok1 && ok2;
  }

  // A job's inputs back into the slots, to edit a copy of it: the
  // exemplar, the normal maps (in order) and the exemplar normal map,
  // fetched from the daemon as the assets the spec names. They are named
  // after the job ("golem_exemplar.png", "golem_normals_0003.exr"), so that
  // the slots sort the maps as the job had them. Throws, naming the asset,
  // when one is gone (expired or collected).
  async restore(spec) {
    const stem = (spec.name || 'job').replace(/[^A-Za-z0-9._-]+/g, '_').slice(0, 60) || 'job';
    const fetchAsset = async (id, what) => {
      let blob;
      try {
        blob = await (await request('GET', `/api/v1/assets/${encodeURIComponent(id)}`)).blob();
      } catch (err) {
        throw new Error(`cannot restore the job's ${what} (${id.slice(0, 19)}…): ${err.message}`);
      }
      const head = new Uint8Array(await blob.slice(0, 4).arrayBuffer());
      const exr = head[0] === 0x76 && head[1] === 0x2f && head[2] === 0x31 && head[3] === 0x01;
      return { blob, ext: exr ? 'exr' : 'png', type: exr ? 'image/x-exr' : 'image/png' };
    };
    const list = Array.isArray(spec.normals) ? spec.normals : [spec.normals];
    const many = list.length > 1;
    const [ex, exn, ...maps] = await Promise.all([
      fetchAsset(spec.exemplar, 'exemplar'),
      spec.exemplar_normals ? fetchAsset(spec.exemplar_normals, 'exemplar normal map') : null,
      ...list.map((id, i) => fetchAsset(id, many ? `normal map ${i}` : 'normal map')),
    ]);
    const file = (a, name) => new File([a.blob], `${name}.${a.ext}`, { type: a.type });
    if (this.exn || this.exnPending) this.clearExemplarNormals();
    const files = maps.map((a, i) => file(a, many ? `${stem}_normals_${String(i).padStart(4, '0')}` : `${stem}_normals`));
    const ok1 = await this.setExemplar(file(ex, `${stem}_exemplar`));
    const ok2 = await this.setNormals(files);
    const ok3 = exn ? await this.setExemplarNormals(file(exn, `${stem}_exemplar_normals`)) : true;
    return ok1 && ok2 && ok3;
  }

  ready() {
    return this.exemplar !== null && this.normals.length > 0 && !this.pending && !this.exnPending;
  }

  // The exemplar normal map's asset id, or '' without one.
  exemplarNormalsId() {
    return this.exn ? this.exn.id : '';
  }

  // How the exemplar normal map goes with the job: null without one, else
  // {file, ref, type, send}: by its asset id while the daemon holds it
  // (HEAD), as an "exemplar_normals" part when it has expired since.
  async checkedExemplarNormals() {
    const m = this.exn;
    if (!m) return null;
    if (await assetExists(m.id)) return { file: m.file, ref: m.id, type: m.type, send: false };
    return { file: m.file, ref: m.file.name, type: m.type, send: true };
  }

  // How each normal map goes with the job, in order: {file, ref} where
  // ref is an asset id (an EXR the daemon already holds: not sent again)
  // or the file's name (sent as a "normal" part, typed as what it is).
  normalParts() {
    return this.normals.map((f, i) => {
      const info = this.normalInfos[i] || {};
      if (info.format === 'exr' && info.id) return { file: f, ref: info.id, type: info.type };
      return { file: f, ref: f.name, type: 'image/png', send: true };
    });
  }

  // normalParts() after asking the daemon (HEAD) whether each asset is
  // still there: one that has expired since is sent again as a part.
  async checkedParts() {
    const parts = this.normalParts();
    await Promise.all(parts.map(async (p) => {
      if (!p.send && !(await assetExists(p.ref))) {
        p.ref = p.file.name;
        p.send = true;
      }
    }));
    return parts;
  }

  // The bytes a submission sends: the exemplar and the parts to send.
  totalBytes(parts, exn) {
    const list = parts || this.normalParts();
    return (this.exemplar ? this.exemplar.size : 0) + (exn && exn.send ? exn.file.size : 0) +
      list.filter((p) => p.send).reduce((s, p) => s + p.file.size, 0);
  }

  // The default job name: the normal map's file name without extension,
  // frame number or a "normals" suffix ("golem.000.png" -> "golem").
  defaultName() {
    if (!this.normals.length) return '';
    let stem = this.normals[0].name.replace(/\.(png|exr)$/i, '');
    if (this.normals.length > 1) stem = stem.replace(/[._-]?\d+$/, '') || stem;
    stem = stem.replace(/[._-](normals?|nrm)$/i, '') || stem;
    return stem.replace(/[^\x20-\x7e]/g, '_').slice(0, 100);
  }
}
