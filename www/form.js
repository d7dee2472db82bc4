// The job controls: defaults, ranges and help texts come from GET
// /api/v1/info ("defaults", "choices", "mode_layers"), nothing is repeated
// here but the words for the choices the table has no entry for. Every
// select of a choice is the one of "choices" its data-key names: mode,
// params.sampling and lighting.interpolation are the page's own; a choice
// the page has no control for gets a select of its own in the method
// card, sent only when it differs from its default; a set (layers) is
// what the mode renders of the layers the player shows. collect() turns
// the form into the job document. The "Normal map conventions" group is
// the job's guide object: a select per guide.* entry of "choices",
// guide.fov (for perspective), the EXR layer and the camera (for world
// space); only what differs from the defaults is sent. The exemplar
// normal map's conventions (exemplar_guide) are the exemplar_guide.*
// entries of "choices" in the same way, beside that map: y and z shown,
// the others, its EXR layer and its camera (world space) under "More";
// sent only with the map. Both cameras can be loaded from a .json file
// ("Load .json…", loadCamera): the matrix, or a job file's.

const $ = (id) => document.getElementById(id);

// Layers the player can show; "labels" (16-bit cluster ids) is for programs.
export const VIEW_LAYERS = ['final', 'base', 'detail', 'clusters', 'guidance'];

// What each layer beside final is for: a toggle each, off by default (a
// job renders final, as the CLI and the API do).
const LAYER_HELP = {
  base: 'the smooth lit-sphere lookup: is the light where you want it?',
  detail: 'the brush detail copied in patches (gray is none): are the strokes crisp?',
  clusters: 'the patches, a colour each: are they the size of a brush stroke?',
  guidance: 'the edited, rotated normals: do the edits and conventions do what you meant?',
};

const MODE_HELP = {
  multilayer: 'smooth base from the lit sphere plus crisp brush detail copied in patches (the paper).',
  litsphere: 'the exemplar looked up at L(n) per pixel: smooth, but brush strokes smear (Sloan et al. 2001).',
  styleblit: 'jittered-grid chunks of the exemplar copied 1:1, seams blended by voting (Sýkora et al. 2019).',
};

// Spinner steps for the doubles (the table gives ranges, not a sensible
// increment); integers step by 1.
const STEPS = {
  fps: 1, 'params.sigma': 0.005, 'params.wp': 0.5, 'params.alpha': 0.1,
  'params.threshold': 1, 'edits.smooth': 0.005, 'guide.fov': 1,
};

// Labels of the guide choices (the table's keys name them well enough
// otherwise), and a word on some values.
const GUIDE_LABELS = {
  'guide.space': 'Space', 'guide.y': 'Green (+y) points', 'guide.z': 'Blue (+z) points',
  'guide.encoding': 'Encoding', 'guide.alpha': 'Colour and alpha', 'guide.projection': 'Projection',
  'guide.position_space': 'Position passes hold',
};
const GUIDE_VALUE_NOTES = {
  'guide.y': { up: 'up (OpenGL)', down: 'down (DirectX)' },
  'guide.z': { toward: 'toward the viewer' },
};
// The values these choices are tied to (the job parser's rules): the
// camera is for world space, the field of view for perspective.
const WORLD = 'world';
const PERSPECTIVE = 'perspective';

// The exemplar normal map's conventions: the choices under this prefix;
// these are shown at once, the others under "More".
const EX_GUIDE = 'exemplar_guide.';
const EX_SHOWN = ['exemplar_guide.y', 'exemplar_guide.z'];

// A camera-to-world matrix: 4 rows of 4 finite numbers (the daemon checks
// the rest).
function isMatrix(m) {
  return Array.isArray(m) && m.length === 4 && m.every((r) => Array.isArray(r) && r.length === 4
    && r.every((x) => typeof x === 'number' && Number.isFinite(x)));
}

// The camera a .json file `name` (its text) holds for the field `key`
// ("guide.camera" or "exemplar_guide.camera"): the matrix itself (as
// [list(r) for r in cam.matrix_world] prints it), a list of them for the
// guide (one per normal map), an object with it under "camera" (a guide
// object), or a job file (the Blender add-on's job.json): for the
// exemplar its exemplar_guide.camera, else its guide.camera when that is
// one matrix; for the guide its guide.camera. Throws the message, which
// names the field and the file.
function cameraFromFile(text, name, key) {
  const ex = key === 'exemplar_guide.camera';
  const bad = (what, msg) => { throw new Error(`${key}: ${what} ${msg}`); };
  let doc;
  try {
    doc = JSON.parse(text);
  } catch (e) {
    bad(name, `is not JSON (${e.message})`);
  }
  const obj = (o) => (o && typeof o === 'object' && !Array.isArray(o) ? o : {});
  const found = Array.isArray(doc) ? [[doc, name]]
    : [ex && [obj(obj(doc).exemplar_guide).camera, `${name}'s exemplar_guide.camera`],
      [obj(obj(doc).guide).camera, `${name}'s guide.camera`], [obj(doc).camera, `${name}'s camera`]]
      .filter((c) => c && c[0] !== undefined);
  if (!found.length) {
    bad(name, 'holds no 4×4 camera-to-world matrix: expected 4 rows of 4 numbers, {"camera": …}, or a job file with '
      + (ex ? 'exemplar_guide.camera or guide.camera' : 'guide.camera'));
  }
  const [m, what] = found[0];
  if (isMatrix(m)) return m;
  const list = Array.isArray(m) && m.length > 0 && m.every(isMatrix);
  if (list && !ex) return m;
  if (list && m.length === 1) return m[0];
  if (list) bad(what, `holds ${m.length} matrices (one per normal map); the exemplar's camera is one: the painted frame's`);
  bad(what, `holds no 4×4 camera-to-world matrix: expected 4 rows of 4 numbers${ex ? '' : ', or a list of them'}`);
}

// A camera as the textarea shows it: a row per line.
function cameraText(m) {
  const mat = (a, pad) => '[' + a.map((r) => '[' + r.map((x) => JSON.stringify(x)).join(', ') + ']').join(',\n' + pad + ' ') + ']';
  return isMatrix(m) ? mat(m, '') : '[\n' + m.map((a) => ' ' + mat(a, ' ')).join(',\n') + '\n]';
}

// A choice of /api/v1/info that a select can offer.
function usable(c) {
  return !!c && Array.isArray(c.values) && c.values.length > 0;
}

// A labelled select of choice `key` (c: its info.choices entry) with its
// help and default under it; `notes` words some values.
function choiceField(key, c, id, labelText, notes) {
  id = id.replace(/[^a-z0-9]+/gi, '-');
  const field = document.createElement('div');
  field.className = 'field';
  field.dataset.field = id;
  const label = document.createElement('label');
  label.htmlFor = id;
  label.textContent = labelText;
  const sel = document.createElement('select');
  sel.id = id;
  sel.dataset.key = key;
  for (const v of c.values) {
    const o = document.createElement('option');
    o.value = v;
    o.textContent = notes[v] || v;
    sel.appendChild(o);
  }
  const def = c.values.includes(c.default) ? c.default : c.values[0];
  sel.value = def;
  sel.dataset.default = def;
  const hint = document.createElement('p');
  hint.className = 'hint';
  hint.id = 'hint-' + id;
  const help = document.createElement('span');
  help.className = 'help';
  help.textContent = c.help || '';
  const d = document.createElement('span');
  d.className = 'def';
  d.textContent = `default ${def}`;
  hint.append(help, ' ', d);
  sel.setAttribute('aria-describedby', hint.id);
  field.append(label, sel, hint);
  return { field, sel };
}

// doc["params.x"] as doc.params.x: the job document's path of a key.
function setPath(doc, key, value) {
  const parts = key.split('.');
  let o = doc;
  for (const p of parts.slice(0, -1)) {
    if (typeof o[p] !== 'object' || o[p] === null) o[p] = {};
    o = o[p];
  }
  o[parts[parts.length - 1]] = value;
}

// doc.params.x for "params.x", doc.lighting.theta[0] for
// "lighting.theta[0]"; undefined when absent.
function getPath(doc, key) {
  let o = doc;
  for (const p of key.split('.')) {
    if (o === null || typeof o !== 'object') return undefined;
    const m = /^([a-z_]+)\[(\d+)\]$/.exec(p);
    o = m ? (Array.isArray(o[m[1]]) ? o[m[1]][Number(m[2])] : undefined) : o[p];
  }
  return o;
}

function fmt(v) {
  if (typeof v !== 'number') return String(v);
  if (Math.abs(v) >= 1e15) return v === 2 ** 53 ? '2⁵³' : v.toExponential(2);
  return String(v);
}

// Show `message` under the form control `el` (in a .field), as app.js
// showError does for a field: the field marked, the control invalid and
// described by the message; dropFieldError removes it.
export function markFieldError(el, message) {
  const f = el.closest('.field');
  if (!f || !el.id) return;
  el.setAttribute('aria-invalid', 'true');
  f.classList.add('has-error');
  const p = document.createElement('p');
  p.className = 'field-error';
  p.id = 'error-' + el.id;
  p.dataset.for = el.id;
  p.textContent = message;
  f.insertBefore(p, f.querySelector(':scope > .hint'));
  el.setAttribute('aria-describedby', `${p.id} ${el.getAttribute('aria-describedby') || ''}`.trim());
}

// Remove a message shown under a control (app.js showError) and its
// aria-describedby reference.
export function dropFieldError(p) {
  const owner = p.dataset.for ? $(p.dataset.for) : null;
  if (owner) {
    const ids = (owner.getAttribute('aria-describedby') || '').split(/\s+/).filter((t) => t && t !== p.id);
    if (ids.length) owner.setAttribute('aria-describedby', ids.join(' '));
    else owner.removeAttribute('aria-describedby');
  }
  p.remove();
}

export class JobForm {
  // info: the /api/v1/info document; onChange(): after any edit
  constructor(info, onChange) {
    this.info = info;
    this.onChange = onChange;
    this.defs = info.defaults || {};
    // a camera .json file without a camera (loadCamera): its message by
    // the field's key, until the field is typed in or loaded again
    this.cameraErrors = {};
    this.numeric = Array.from(document.querySelectorAll('input[type="number"][data-key]'));
    this.setupNumbers();
    const choices = info.choices || {};
    this.guideSelects = this.setupGuide(choices);
    this.exSelects = this.setupExemplarGuide(choices);
    this.setupSelect('mode', choices, 'multilayer');
    this.setupSelect('sampling', choices, 'nearest');
    this.setupSelect('interpolation', choices, 'spline');
    this.otherSelects = this.setupOtherChoices(choices);
    const form = $('job-form');
    form.addEventListener('input', (ev) => {
      if (ev.target.dataset && ev.target.dataset.key) delete this.cameraErrors[ev.target.dataset.key];
      this.edited(ev.target);
    });
    form.addEventListener('change', (ev) => this.edited(ev.target));
    $('name').addEventListener('input', () => this.edited($('name')));
    this.layerBoxes = this.setupLayers();
    // keys of a reopened job the page has no control for, sent as they were
    this.carried = new Map();
    this.refresh();
  }

  // Fill the form from a job's spec (GET /api/v1/jobs/{id}: every default
  // filled in), to edit a copy of it. What the page has no control for
  // (output.*, shot.*, params.anchor_grid, guide.position, a choice it
  // does not show) and that differs from its default is kept as it is
  // and sent with the job, listed under Render (#carried); Reset drops it.
  load(spec) {
    this.reset();
    const put = (el, v) => {
      if (el && v !== undefined && v !== null) el.value = String(v);
    };
    put($('name'), spec.name || '');
    for (const input of this.numeric) put(input, getPath(spec, input.dataset.key));
    for (const sel of [$('mode'), $('sampling'), $('interpolation'), ...this.guideSelects,
      ...this.exSelects, ...this.otherSelects]) {
      const v = getPath(spec, sel.dataset.key);
      if (typeof v === 'string' && [...sel.options].some((o) => o.value === v)) sel.value = v;
    }
    const l = spec.lighting || {};
    if (Array.isArray(l.keyframes) && l.keyframes.length)
      $('keyframes').value = l.keyframes.map((k) => `${k.frame} ${k.theta} ${k.phi}`).join('\n');
    const g = spec.guide || {};
    put($('guide-layer'), g.layer || '');
    if (g.camera) $('guide-camera').value = cameraText(g.camera);
    const eg = spec.exemplar_guide || {};
    put($('exn-layer'), eg.layer || '');
    if (eg.camera && $('exn-camera')) $('exn-camera').value = cameraText(eg.camera);
    const layers = Array.isArray(spec.layers) ? spec.layers : ['final'];
    for (const cb of this.layerBoxes) cb.checked = layers.includes(cb.value);
    // numbers of the table without a control, and the guide's position
    // passes (asset ids: the form has no slot for them)
    for (const [key, d] of Object.entries(this.defs)) {
      if (document.querySelector(`input[data-key="${CSS.escape(key)}"]`)) continue;
      const v = getPath(spec, key);
      if (typeof v === 'number' && v !== d.default) this.carried.set(key, v);
    }
    if (g.position !== undefined && g.position !== null && !(Array.isArray(g.position) && !g.position.length))
      this.carried.set('guide.position', g.position);
    // a layer the page does not show ("labels"): asked for again
    const extra = layers.filter((x) => !VIEW_LAYERS.includes(x));
    if (extra.length) this.carried.set('layers+', extra);
    this.refresh();
  }

  // A checkbox per layer beside final, in #layer-toggles (the Render card,
  // outside the form element: its own listeners).
  setupLayers() {
    const box = $('layer-toggles');
    const out = [];
    for (const layer of VIEW_LAYERS.slice(1)) {
      const label = document.createElement('label');
      label.className = 'layer-toggle';
      const cb = document.createElement('input');
      cb.type = 'checkbox';
      cb.id = 'layer-' + layer;
      cb.value = layer;
      cb.addEventListener('change', () => this.edited(cb));
      const name = document.createElement('span');
      name.className = 'layer-name';
      name.textContent = layer;
      const help = document.createElement('span');
      help.className = 'layer-help';
      help.textContent = LAYER_HELP[layer] || '';
      const unused = document.createElement('span');
      unused.className = 'inactive-note';
      label.append(cb, name, help, unused);
      box.appendChild(label);
      out.push(cb);
    }
    return out;
  }

  setupNumbers() {
    for (const input of this.numeric) {
      const key = input.dataset.key;
      const d = this.defs[key];
      const field = input.closest('.field');
      let hint = field.querySelector('.hint');
      if (!hint) {
        hint = document.createElement('p');
        hint.className = 'hint';
        hint.id = 'hint-' + input.id;
        field.appendChild(hint);
      }
      input.setAttribute('aria-describedby', hint.id);
      if (!d) {
        hint.textContent = 'not offered by this daemon';
        input.disabled = true;
        continue;
      }
      const isInt = d.type !== 'double';
      input.min = String(d.min);
      input.max = String(d.max);
      input.step = isInt ? '1' : String(STEPS[key] || 1);
      input.dataset.default = String(d.default);
      input.dataset.type = d.type;
      input.placeholder = fmt(d.default);
      input.value = String(d.default);
      hint.textContent = '';
      const help = document.createElement('span');
      help.className = 'help';
      help.textContent = d.help;
      const def = document.createElement('span');
      def.className = 'def';
      def.textContent = `default ${fmt(d.default)} · ${fmt(d.min)} to ${fmt(d.max)}`;
      hint.append(help, ' ', def);
    }
  }

  // One select per guide.* choice of the table, in its order, ahead of
  // the fov, layer and camera fields; without any, the group is hidden (an
  // older daemon).
  setupGuide(choices) {
    const before = $('field-guide-fov');
    const selects = [];
    for (const key of Object.keys(choices)) {
      const c = choices[key];
      if (!key.startsWith('guide.') || !usable(c)) continue;
      const { field, sel } = choiceField(key, c, 'guide-' + key.slice(6),
        GUIDE_LABELS[key] || key.slice(6), GUIDE_VALUE_NOTES[key] || {});
      before.parentNode.insertBefore(field, before);
      selects.push(sel);
    }
    $('conventions').hidden = selects.length === 0;
    $('camera-file').addEventListener('change', (ev) => this.loadCamera(ev.target, $('guide-camera')));
    return selects;
  }

  // One small select per exemplar_guide.* choice of the table, beside the
  // exemplar normal map: y and z in a row, the rest under "More" with the
  // EXR layer and the camera (for world space).
  setupExemplarGuide(choices) {
    const row = $('exn-guide');
    const more = document.createElement('details');
    more.className = 'exn-more';
    more.id = 'exn-more';
    const sum = document.createElement('summary');
    const state = document.createElement('span');
    state.className = 'conv-state';
    state.id = 'exn-more-state';
    sum.append('More conventions ', state);
    const grid = document.createElement('div');
    grid.className = 'grid exn-more-grid';
    more.append(sum, grid);
    const shown = document.createElement('div');
    shown.className = 'exn-shown';
    const selects = [];
    const keys = Object.keys(choices).filter((k) => k.startsWith(EX_GUIDE) && usable(choices[k]));
    for (const key of keys) {
      const g = 'guide.' + key.slice(EX_GUIDE.length);
      const { field, sel } = choiceField(key, choices[key], 'exn-' + key.slice(EX_GUIDE.length),
        GUIDE_LABELS[g] || key.slice(EX_GUIDE.length), GUIDE_VALUE_NOTES[g] || {});
      (EX_SHOWN.includes(key) ? shown : grid).appendChild(field);
      selects.push(sel);
    }
    const text = (id, key, label, hint, area) => {
      const field = document.createElement('div');
      field.className = 'field wide';
      field.dataset.field = id;
      field.id = 'field-' + id;
      const l = document.createElement('label');
      l.htmlFor = id;
      l.textContent = label;
      const input = document.createElement(area ? 'textarea' : 'input');
      input.id = id;
      input.dataset.key = key;
      input.spellcheck = false;
      input.autocomplete = 'off';
      if (area) input.rows = 3; else { input.type = 'text'; input.maxLength = 255; input.placeholder = 'auto'; }
      const h = document.createElement('p');
      h.className = 'hint';
      h.id = 'hint-' + id;
      h.textContent = hint;
      input.setAttribute('aria-describedby', h.id);
      field.append(l, input, h);
      grid.appendChild(field);
      return { field, label: l, input };
    };
    text('exn-layer', 'exemplar_guide.layer', 'EXR layer',
      'The layer prefix of the normals in an OpenEXR exemplar normal map; auto as for the normal maps.', false);
    if (selects.some((s) => s.dataset.key === 'exemplar_guide.space')) {
      const cam = text('exn-camera', 'exemplar_guide.camera', 'Camera matrix',
        'The painted view\'s camera-to-world 4×4 matrix as JSON rows, or a .json file of it (or a job file\'s); required when the space is world.', true);
      // "Load .json…" beside its label, as the guide's camera has it
      const labels = document.createElement('div');
      labels.className = 'label-row';
      cam.label.className = 'label';
      cam.label.id = 'exn-camera-title';
      const file = document.createElement('input');
      file.type = 'file';
      file.id = 'exn-camera-file';
      file.className = 'file-input';
      file.accept = '.json,application/json';
      file.setAttribute('aria-labelledby', 'exn-camera-file-label exn-camera-title');
      const button = document.createElement('label');
      button.htmlFor = file.id;
      button.className = 'btn btn-small';
      button.id = 'exn-camera-file-label';
      button.textContent = 'Load .json…';
      labels.append(cam.label, file, button);
      cam.field.prepend(labels);
      file.addEventListener('change', () => this.loadCamera(file, cam.input));
    }
    row.append(shown, more);
    return selects;
  }

  // The coverage picture's query of the exemplar normal map's
  // conventions: '?y=down&...' (what differs from the defaults), '' for
  // the defaults, null for world space (it needs the camera: no picture).
  coverageQuery() {
    if (this.exValue('exemplar_guide.space') === WORLD) return null;
    const q = new URLSearchParams();
    for (const sel of this.exSelects)
      if (sel.value !== sel.dataset.default) q.set(sel.dataset.key.slice(EX_GUIDE.length), sel.value);
    const layer = $('exn-layer').value.trim();
    if (layer) q.set('layer', layer);
    const s = q.toString();
    return s ? '?' + s : '';
  }

  exValue(key) {
    const sel = this.exSelects.find((s) => s.dataset.key === key);
    return sel ? sel.value : '';
  }

  // The job's exemplar_guide object: the keys that differ from the
  // defaults, or null when none does. Throws (err.field) on a camera
  // that is not JSON.
  exemplarGuide() {
    const g = {};
    for (const sel of this.exSelects)
      if (sel.value !== sel.dataset.default) g[sel.dataset.key.slice(EX_GUIDE.length)] = sel.value;
    const layer = $('exn-layer').value.trim();
    if (layer) g.layer = layer;
    if (this.exValue('exemplar_guide.space') === WORLD) {
      const text = $('exn-camera').value.trim();
      const bad = (msg) => {
        const err = new Error(`exemplar_guide.camera: ${msg}`);
        err.field = 'exemplar_guide.camera';
        throw err;
      };
      const loaded = this.cameraErrors['exemplar_guide.camera'];
      if (loaded) bad(loaded.slice('exemplar_guide.camera: '.length));
      if (!text) bad('a world-space exemplar normal map needs the camera: paste its 4×4 camera-to-world matrix as JSON, or load a .json file');
      try {
        g.camera = JSON.parse(text);
      } catch (e) {
        bad(`not JSON (${e.message})`);
      }
    }
    return Object.keys(g).length ? g : null;
  }

  // A select per choice of the table that the page has no control for
  // (a choice added to lb_enum_defs), at the end of the method card.
  setupOtherChoices(choices) {
    const grid = $('sec-method').querySelector('.grid');
    const selects = [];
    for (const key of Object.keys(choices)) {
      const c = choices[key];
      if (key.startsWith('guide.') || key.startsWith(EX_GUIDE) || !usable(c) || c.set) continue;
      if (document.querySelector(`[data-key="${CSS.escape(key)}"]`)) continue;
      const { field, sel } = choiceField(key, c, 'choice-' + key, key, {});
      grid.appendChild(field);
      selects.push(sel);
    }
    return selects;
  }

  // The select of a guide choice ("guide.space", or the exemplar normal
  // map's "exemplar_guide.y"), or null.
  guideSelect(key) {
    const list = key.startsWith(EX_GUIDE) ? this.exSelects : this.guideSelects;
    return list.find((s) => s.dataset.key === key) || null;
  }

  guideValue(key) {
    const sel = this.guideSelect(key);
    return sel ? sel.value : '';
  }

  // A .json file picked (input) for a camera textarea (area: #guide-camera
  // or #exn-camera, its data-key the job's field): the camera it holds
  // (cameraFromFile) into the textarea, a row per line. A file without
  // one empties the textarea and says why under it; the job is not sent
  // (guide(), exemplarGuide()) until the field is typed in or loaded again.
  async loadCamera(input, area) {
    const f = input.files && input.files[0];
    if (!f) return;
    const key = area.dataset.key;
    let msg = '';
    try {
      area.value = cameraText(cameraFromFile(await f.text(), f.name, key));
    } catch (err) {
      area.value = '';
      msg = err.message.startsWith(key + ': ') ? err.message : `${key}: ${f.name} could not be read (${err.message})`;
    }
    input.value = '';
    if (msg) this.cameraErrors[key] = msg;
    else delete this.cameraErrors[key];
    this.edited(area);
    if (msg) markFieldError(area, msg);
  }

  // One of the page's own selects, filled from the choice its data-key
  // names; an older daemon without it: its default alone.
  setupSelect(id, choices, fallback) {
    const sel = $(id);
    const c = choices[sel.dataset.key];
    const names = usable(c) ? c.values : [fallback];
    const def = usable(c) && names.includes(c.default) ? c.default : names[0];
    sel.textContent = '';
    for (const n of names) {
      const o = document.createElement('option');
      o.value = n;
      o.textContent = n;
      sel.appendChild(o);
    }
    sel.value = def;
    sel.dataset.default = def;
    const d = $('def-' + id);
    if (d) d.textContent = `default ${def}`;
  }

  edited(target) {
    if (target && target.removeAttribute) {
      target.removeAttribute('aria-invalid');
      const f = target.closest && target.closest('.field');
      if (f) {
        f.classList.remove('has-error');
        for (const p of f.querySelectorAll('.field-error')) dropFieldError(p);
      }
    }
    this.refresh();
    this.onChange();
  }

  // Dim what the chosen mode or the keyframes make irrelevant; mark edits.
  refresh() {
    const mode = $('mode').value;
    $('mode-help').textContent = `${mode}: ${MODE_HELP[mode] || ''}`;
    const keyed = $('keyframes').value.trim() !== '';
    const world = this.guideValue('guide.space') === WORLD;
    for (const field of document.querySelectorAll('#job-form .field')) {
      const modes = field.dataset.modes ? field.dataset.modes.split(/\s+/) : null;
      let why = '';
      if (modes && !modes.includes(mode)) why = `unused in ${mode}`;
      else if (field.classList.contains('sweep') && keyed) why = 'replaced by keyframes';
      else if (field.dataset.field === 'interpolation' && !keyed) why = 'used with keyframes';
      else if (field.dataset.field === 'guide-camera' && !world) why = 'used with world space';
      field.classList.toggle('inactive', why !== '');
      let note = field.querySelector('.inactive-note');
      if (why) {
        if (!note) {
          note = document.createElement('span');
          note.className = 'inactive-note';
          field.querySelector('label, .label').appendChild(note);
        }
        note.textContent = why;
      } else if (note) {
        note.remove();
      }
    }
    for (const input of this.numeric) {
      const d = input.dataset.default;
      const changed = input.value !== '' && d !== undefined && Number(input.value) !== Number(d);
      input.closest('.field').classList.toggle('changed', changed);
    }
    for (const sel of [$('mode'), $('sampling'), $('interpolation'), ...this.otherSelects])
      sel.closest('.field').classList.toggle('changed', sel.value !== sel.dataset.default);
    $('keyframes').closest('.field').classList.toggle('changed', keyed);
    this.refreshGuide();
    this.refreshExemplarGuide();
    const ml = this.modeLayers();
    for (const cb of this.layerBoxes) {
      const off = !ml.includes(cb.value);
      cb.disabled = off;
      cb.closest('.layer-toggle').classList.toggle('inactive', off);
      cb.parentElement.querySelector('.inactive-note').textContent = off ? `not made in ${mode}` : '';
    }
    $('layers-note').textContent = `Renders ${this.layers().join(', ')}.`;
    const kept = [...this.carried].map(([k, v]) => (k === 'layers+' ? `layers ${v.join(', ')}`
      : k === 'guide.position' ? `guide.position (${Array.isArray(v) ? v.length : 1} position pass${Array.isArray(v) && v.length > 1 ? 'es' : ''})`
        : `${k} ${JSON.stringify(v)}`));
    $('carried').hidden = kept.length === 0;
    $('carried').textContent = kept.length ? `Kept from the job opened, sent as it was: ${kept.join(' · ')}. Reset to defaults drops it.` : '';
  }

  // The conventions group: fov shown for perspective only, the camera
  // enabled (and required) for world space only, what is changed marked
  // and counted in the summary (so a closed group still says so).
  refreshGuide() {
    const changed = [];
    for (const sel of this.guideSelects) {
      const c = sel.value !== sel.dataset.default;
      sel.closest('.field').classList.toggle('changed', c);
      if (c) changed.push(`${sel.dataset.key.slice(6)} ${sel.value}`);
    }
    const persp = this.guideValue('guide.projection') === PERSPECTIVE;
    $('field-guide-fov').hidden = !persp;
    const fov = $('guide-fov');
    if (persp && fov.value !== '' && Number(fov.value) !== Number(fov.dataset.default)) changed.push(`fov ${fov.value}°`);
    const layer = $('guide-layer');
    const hasLayer = layer.value.trim() !== '';
    layer.closest('.field').classList.toggle('changed', hasLayer);
    if (hasLayer) changed.push(`layer ${layer.value.trim()}`);
    const world = this.guideValue('guide.space') === WORLD;
    const cam = $('guide-camera');
    cam.disabled = !world;
    cam.required = world;
    $('camera-file').disabled = !world;
    $('camera-file-label').setAttribute('aria-disabled', String(!world));
    $('guide-camera-req').hidden = !world;
    $('field-guide-camera').classList.toggle('changed', world && cam.value.trim() !== '');
    if (world && cam.value.trim() !== '') changed.push('camera');
    $('conventions-state').textContent = changed.length ? changed.join(' · ') : 'defaults';
    $('conventions').classList.toggle('changed', changed.length > 0);
  }

  // The exemplar normal map's conventions: what is changed marked (and
  // counted on "More", so a closed one still says so), the camera for
  // world space only.
  refreshExemplarGuide() {
    let hidden = 0;
    for (const sel of this.exSelects) {
      const c = sel.value !== sel.dataset.default;
      sel.closest('.field').classList.toggle('changed', c);
      if (c && !EX_SHOWN.includes(sel.dataset.key)) hidden++;
    }
    const layer = $('exn-layer');
    layer.closest('.field').classList.toggle('changed', layer.value.trim() !== '');
    if (layer.value.trim() !== '') hidden++;
    const cam = $('exn-camera');
    if (cam) {
      const world = this.exValue('exemplar_guide.space') === WORLD;
      cam.disabled = !world;
      cam.required = world;
      $('exn-camera-file').disabled = !world;
      $('field-exn-camera').hidden = !world;
    }
    $('exn-more-state').textContent = hidden ? `${hidden} changed` : '';
  }

  // Set a guide choice (a warning's "set guide.y to down" or "set
  // exemplar_guide.y to up"); true if done.
  setGuide(key, value) {
    const sel = this.guideSelect(key);
    if (!sel || ![...sel.options].some((o) => o.value === value)) return false;
    sel.value = value;
    this.edited(sel);
    return true;
  }

  // The job's guide object: the keys that differ from the defaults, or
  // null when none does. Throws (err.field) on a camera that is not JSON.
  guide() {
    const g = {};
    for (const sel of this.guideSelects)
      if (sel.value !== sel.dataset.default) g[sel.dataset.key.slice(6)] = sel.value;
    if (this.guideValue('guide.projection') === PERSPECTIVE && this.defs['guide.fov']) {
      const fov = this.number('guide-fov');
      if (fov !== this.defs['guide.fov'].default) g.fov = fov;
    }
    const layer = $('guide-layer').value.trim();
    if (layer) g.layer = layer;
    if (this.guideValue('guide.space') === WORLD) {
      const text = $('guide-camera').value.trim();
      const bad = (msg) => {
        const err = new Error(`guide.camera: ${msg}`);
        err.field = 'guide.camera';
        throw err;
      };
      const loaded = this.cameraErrors['guide.camera'];
      if (loaded) bad(loaded.slice('guide.camera: '.length));
      if (!text) bad('world-space normals need the camera: paste its 4×4 camera-to-world matrix as JSON, or load a .json file');
      try {
        g.camera = JSON.parse(text);
      } catch (e) {
        bad(`not JSON (${e.message})`);
      }
    }
    return Object.keys(g).length ? g : null;
  }

  // The layers the mode makes (mode_layers of /api/v1/info).
  modeLayers() {
    const mode = $('mode').value;
    return (this.info.mode_layers && this.info.mode_layers[mode]) || ['final'];
  }

  // The layers asked for: final, and those toggled on that the mode makes.
  layers() {
    const ml = this.modeLayers();
    return ['final', ...this.layerBoxes.filter((cb) => cb.checked && ml.includes(cb.value)).map((cb) => cb.value)];
  }

  reset() {
    for (const input of this.numeric) {
      if (input.dataset.default !== undefined) input.value = input.dataset.default;
      input.removeAttribute('aria-invalid');
    }
    for (const sel of [$('mode'), $('sampling'), $('interpolation'), ...this.otherSelects])
      sel.value = sel.dataset.default;
    $('keyframes').value = '';
    $('name').value = '';
    for (const cb of this.layerBoxes) cb.checked = false;
    if (this.carried) this.carried.clear();
    for (const sel of this.guideSelects) sel.value = sel.dataset.default;
    for (const sel of this.exSelects) sel.value = sel.dataset.default;
    $('exn-layer').value = '';
    if ($('exn-camera')) $('exn-camera').value = '';
    $('guide-layer').value = '';
    $('guide-camera').value = '';
    this.cameraErrors = {};
    for (const f of document.querySelectorAll('.has-error')) f.classList.remove('has-error');
    this.refresh();
  }

  // A number field's value: its default when empty; throws the daemon's
  // range message when it is not a number at all.
  number(id) {
    const input = $(id);
    const d = this.defs[input.dataset.key];
    if (input.value === '' && !input.validity.badInput) return d ? d.default : undefined;
    const v = input.valueAsNumber;
    if (!Number.isFinite(v) || (d && d.type !== 'double' && !Number.isInteger(v))) {
      const what = d && d.type !== 'double' ? 'an integer' : 'a number';
      const range = d ? ` in ${d.min}..${d.max}` : '';
      const err = new Error(`${input.dataset.key}: must be ${what}${range}`);
      err.field = input.dataset.key;
      throw err;
    }
    return v;
  }

  // "frame theta phi" lines into lighting.keyframes.
  keyframes() {
    const text = $('keyframes').value;
    const out = [];
    const lines = text.split('\n');
    for (let i = 0; i < lines.length; i++) {
      const line = lines[i].replace(/#.*/, '').trim();
      if (!line) continue;
      const parts = line.split(/[\s,;]+/);
      const nums = parts.map(Number);
      if (parts.length !== 3 || nums.some((n) => !Number.isFinite(n)) || !Number.isInteger(nums[0])) {
        const err = new Error(`lighting.keyframes: line ${i + 1} ("${line.slice(0, 40)}"): expected "frame theta phi", an integer frame and two angles in degrees`);
        err.field = 'lighting.keyframes';
        throw err;
      }
      out.push({ frame: nums[0], theta: nums[1], phi: nums[2] });
    }
    return out;
  }

  // The job document without exemplar/normals. local: edits.local;
  // defaultName: used when the name field is empty; exemplarNormals: the
  // exemplar normal map's asset id ('' without one), sent with its
  // exemplar_guide. Throws on a field the page itself cannot read
  // (err.field names it).
  collect(local, defaultName, exemplarNormals) {
    const doc = {};
    const name = $('name').value.trim() || defaultName;
    if (name) doc.name = name;
    doc.mode = $('mode').value;
    if (exemplarNormals) {
      doc.exemplar_normals = exemplarNormals;
      const g = this.exemplarGuide();
      if (g) doc.exemplar_guide = g;
    }
    const guide = this.guide();
    if (guide) doc.guide = guide;
    doc.frames = this.number('frames');
    doc.fps = this.number('fps');
    const kf = this.keyframes();
    if (kf.length) {
      doc.lighting = { keyframes: kf, interpolation: $('interpolation').value };
    } else {
      doc.lighting = {
        theta: [this.number('theta-start'), this.number('theta-end')],
        phi: [this.number('phi-start'), this.number('phi-end')],
      };
    }
    doc.params = {
      sigma: this.number('sigma'),
      k: this.number('k'),
      wp: this.number('wp'),
      alpha: this.number('alpha'),
      seed: this.number('seed'),
      sampling: $('sampling').value,
      threshold: this.number('threshold'),
      blend_radius: this.number('blend-radius'),
    };
    doc.edits = {
      posterize: this.number('posterize'),
      smooth: this.number('smooth'),
    };
    if (local && local.length) doc.edits.local = local;
    doc.layers = this.layers();
    for (const sel of this.otherSelects)
      if (sel.value !== sel.dataset.default) setPath(doc, sel.dataset.key, sel.value);
    for (const [key, v] of this.carried) {
      if (key === 'layers+') doc.layers.push(...v);
      else setPath(doc, key, v);
    }
    return doc;
  }

  // The control a daemon error's "field" names, or null.
  fieldElement(field) {
    if (!field) return null;
    const direct = document.querySelector(`[data-key="${CSS.escape(field)}"]`);
    if (direct) return direct;
    const guide = /^guide\.([a-z_]+)/.exec(field);
    if (guide) {
      const el = document.querySelector(`[data-key="guide.${guide[1]}"]`);
      if (el) return el;
      if (guide[1] === 'position') return $('normal-files');
    }
    const map = [
      [/^lighting\.theta\[1\]/, 'theta-end'], [/^lighting\.theta/, 'theta-start'],
      [/^lighting\.phi\[1\]/, 'phi-end'], [/^lighting\.phi/, 'phi-start'],
      [/^lighting\.interpolation/, 'interpolation'], [/^lighting/, 'keyframes'],
      [/^params\.sampling/, 'sampling'], [/^mode|^layers/, 'mode'], [/^name/, 'name'],
      [/^exemplar_guide\.camera/, 'exn-camera'], [/^exemplar_guide\.layer/, 'exn-layer'],
      [/^exemplar_normals|^exemplar_guide/, 'exn-file'],
      [/^exemplar/, 'exemplar-file'], [/^normals/, 'normal-files'],
    ];
    for (const [re, id] of map) if (re.test(field)) return $(id);
    if (/^flip_y/.test(field)) return this.guideSelect('guide.y'); // the legacy key is guide.y down
    return null;
  }
}
