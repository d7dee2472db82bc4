// The job controls: defaults, ranges and help texts come from GET
// /api/v1/info ("defaults", "modes", "samplings", "interpolations",
// "mode_layers"), nothing is repeated here but the words for the choices
// the table has no entry for. collect() turns the form into the job document.

const $ = (id) => document.getElementById(id);

// Layers the player can show; "labels" (16-bit cluster ids) is for programs.
export const VIEW_LAYERS = ['final', 'base', 'detail', 'clusters', 'guidance'];

const MODE_HELP = {
  multilayer: 'smooth base from the lit sphere plus crisp brush detail copied in patches (the paper).',
  litsphere: 'the exemplar looked up at L(n) per pixel: smooth, but brush strokes smear (Sloan et al. 2001).',
  styleblit: 'jittered-grid chunks of the exemplar copied 1:1, seams blended by voting (Sýkora et al. 2019).',
};

// Spinner steps for the doubles (the table gives ranges, not a sensible
// increment); integers step by 1.
const STEPS = {
  fps: 1, 'params.sigma': 0.005, 'params.wp': 0.5, 'params.alpha': 0.1,
  'params.threshold': 1, 'edits.smooth': 0.005,
};

function fmt(v) {
  if (typeof v !== 'number') return String(v);
  if (Math.abs(v) >= 1e15) return v === 2 ** 53 ? '2⁵³' : v.toExponential(2);
  return String(v);
}

export class JobForm {
  // info: the /api/v1/info document; onChange(): after any edit
  constructor(info, onChange) {
    this.info = info;
    this.onChange = onChange;
    this.defs = info.defaults || {};
    this.numeric = Array.from(document.querySelectorAll('input[type="number"][data-key]'));
    this.setupNumbers();
    this.setupSelect('mode', info.modes || ['multilayer'], (m) => m);
    this.setupSelect('sampling', info.samplings || ['nearest'], (s) => s);
    this.setupSelect('interpolation', info.interpolations || ['spline'], (s) => s);
    const form = $('job-form');
    form.addEventListener('input', (ev) => this.edited(ev.target));
    form.addEventListener('change', (ev) => this.edited(ev.target));
    $('name').addEventListener('input', () => this.edited($('name')));
    this.refresh();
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

  setupSelect(id, names, label) {
    const sel = $(id);
    sel.textContent = '';
    for (const n of names) {
      const o = document.createElement('option');
      o.value = n;
      o.textContent = label(n);
      sel.appendChild(o);
    }
    sel.value = names[0];
    sel.dataset.default = names[0];
    const def = $('def-' + id);
    if (def) def.textContent = `default ${names[0]}`;
  }

  edited(target) {
    if (target && target.removeAttribute) {
      target.removeAttribute('aria-invalid');
      const f = target.closest && target.closest('.field');
      if (f) f.classList.remove('has-error');
    }
    this.refresh();
    this.onChange();
  }

  // Dim what the chosen mode or the keyframes make irrelevant; mark edits.
  refresh() {
    const mode = $('mode').value;
    $('mode-help').textContent = `${mode}: ${MODE_HELP[mode] || ''}`;
    const keyed = $('keyframes').value.trim() !== '';
    for (const field of document.querySelectorAll('#job-form .field')) {
      const modes = field.dataset.modes ? field.dataset.modes.split(/\s+/) : null;
      let why = '';
      if (modes && !modes.includes(mode)) why = `unused in ${mode}`;
      else if (field.classList.contains('sweep') && keyed) why = 'replaced by keyframes';
      else if (field.dataset.field === 'interpolation' && !keyed) why = 'used with keyframes';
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
    for (const id of ['mode', 'sampling', 'interpolation']) {
      const sel = $(id);
      sel.closest('.field').classList.toggle('changed', sel.value !== sel.dataset.default);
    }
    $('keyframes').closest('.field').classList.toggle('changed', keyed);
    $('layers-note').textContent = `Renders layers: ${this.layers().join(', ')}.`;
  }

  // The layers asked for: what the mode produces, of those the player shows.
  layers() {
    const mode = $('mode').value;
    const ml = (this.info.mode_layers && this.info.mode_layers[mode]) || ['final'];
    return VIEW_LAYERS.filter((l) => ml.includes(l));
  }

  reset() {
    for (const input of this.numeric) {
      if (input.dataset.default !== undefined) input.value = input.dataset.default;
      input.removeAttribute('aria-invalid');
    }
    for (const id of ['mode', 'sampling', 'interpolation']) $(id).value = $(id).dataset.default;
    $('keyframes').value = '';
    $('name').value = '';
    $('flip-y').checked = false;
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
  // defaultName: used when the name field is empty. Throws on a field the
  // page itself cannot read (err.field names it).
  collect(local, defaultName) {
    const doc = {};
    const name = $('name').value.trim() || defaultName;
    if (name) doc.name = name;
    doc.mode = $('mode').value;
    if ($('flip-y').checked) doc.flip_y = true;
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
    return doc;
  }

  // The control a daemon error's "field" names, or null.
  fieldElement(field) {
    if (!field) return null;
    const direct = document.querySelector(`[data-key="${CSS.escape(field)}"]`);
    if (direct) return direct;
    const map = [
      [/^lighting\.theta\[1\]/, 'theta-end'], [/^lighting\.theta/, 'theta-start'],
      [/^lighting\.phi\[1\]/, 'phi-end'], [/^lighting\.phi/, 'phi-start'],
      [/^lighting\.interpolation/, 'interpolation'], [/^lighting/, 'keyframes'],
      [/^params\.sampling/, 'sampling'], [/^mode|^layers/, 'mode'], [/^name/, 'name'],
      [/^flip_y/, 'flip-y'], [/^exemplar/, 'exemplar-file'], [/^normals/, 'normal-files'],
    ];
    for (const [re, id] of map) if (re.test(field)) return $(id);
    return null;
  }
}
