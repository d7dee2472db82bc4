// Local light spots (the job's edits.local): placed by clicking on the
// normal-map preview or with "Add spot", listed in #local-list with their
// position, radius and strength, drawn over the preview.

const $ = (id) => document.getElementById(id);

// The inputs' steps; their ranges, help and defaults come from
// /api/v1/info "local" (the daemon's table, src/core/spec.c).
const STEPS = { x: 0.01, y: 0.01, radius: 0.01, strength: 0.1 };

const round3 = (v) => Math.round(v * 1000) / 1000;

export class Spots {
  // inputs: the Inputs (its canvas and redraw); defs: /api/v1/info
  // "local"; onChange(): after any edit
  constructor(inputs, defs, onChange) {
    this.ranges = {};
    this.defaults = {};
    for (const [key, d] of Object.entries(defs || {})) {
      this.ranges[key] = { min: d.min, max: d.max, step: STEPS[key] || 0.01, label: key, help: d.help };
      if (d.default !== undefined) this.defaults[key] = d.default;
    }
    this.inputs = inputs;
    this.onChange = onChange;
    this.spots = [];
    this.serial = 0;
    inputs.drawOverlay = (ctx, w, h) => this.draw(ctx, w, h);
    const canvas = $('normal-preview');
    canvas.addEventListener('click', (ev) => {
      // the end of a drag that turned the light (preview.js) is no click
      if (canvas.dataset.dragged) {
        delete canvas.dataset.dragged;
        return;
      }
      // the map is letterboxed in the element (object-fit: contain)
      const r = canvas.getBoundingClientRect();
      const s = Math.min(r.width / canvas.width, r.height / canvas.height);
      if (!(s > 0)) return;
      const w = canvas.width * s, h = canvas.height * s;
      const x = (ev.clientX - r.left - (r.width - w) / 2) / w;
      const y = (ev.clientY - r.top - (r.height - h) / 2) / h;
      if (x < 0 || x > 1 || y < 0 || y > 1) return;
      this.add(x, y);
    });
    canvas.addEventListener('keydown', (ev) => {
      if (ev.key === 'Enter' || ev.key === ' ') {
        ev.preventDefault();
        this.add(0.5, 0.5);
      }
    });
    $('add-spot').addEventListener('click', () => this.add(0.5, 0.5));
  }

  add(x, y) {
    if (this.spots.length >= 64) return; // LB_MAX_LOCAL_OPS
    const spot = { id: ++this.serial, x: round3(x), y: round3(y), ...this.defaults };
    this.spots.push(spot);
    this.render();
    const row = $('local-list').lastElementChild;
    if (row) row.classList.add('fresh');
    this.changed();
  }

  remove(id) {
    const i = this.spots.findIndex((s) => s.id === id);
    if (i < 0) return;
    this.spots.splice(i, 1);
    this.render();
    this.changed();
    const rows = $('local-list').children;
    const next = rows[Math.min(i, rows.length - 1)];
    (next ? next.querySelector('.spot-remove') : $('add-spot')).focus();
  }

  // A reopened job's edits.local.
  load(list) {
    this.spots = (Array.isArray(list) ? list : []).map((s) => ({ ...this.defaults, ...s, id: ++this.serial }));
    this.render();
    this.changed();
  }

  clear() {
    this.spots = [];
    this.render();
    this.changed();
  }

  changed() {
    this.inputs.redraw();
    this.onChange();
  }

  // the job document's edits.local
  toJSON() {
    return this.spots.map((s) => ({ x: s.x, y: s.y, radius: s.radius, strength: s.strength }));
  }

  render() {
    const list = $('local-list');
    list.textContent = '';
    this.spots.forEach((s, i) => list.appendChild(this.row(s, i)));
  }

  row(spot, i) {
    const li = document.createElement('li');
    li.className = 'spot';
    li.dataset.spot = String(spot.id);
    const badge = document.createElement('span');
    badge.className = 'spot-badge' + (spot.strength < 0 ? ' neg' : '');
    badge.textContent = String(i + 1);
    badge.setAttribute('aria-hidden', 'true');
    li.appendChild(badge);
    for (const key of Object.keys(this.ranges)) {
      const r = this.ranges[key];
      const id = `spot-${spot.id}-${key}`;
      const wrap = document.createElement('span');
      wrap.className = 'spot-field';
      const label = document.createElement('label');
      label.htmlFor = id;
      label.textContent = r.label;
      label.title = r.help;
      const input = document.createElement('input');
      input.type = 'number';
      input.id = id;
      input.className = `spot-${key}`;
      input.min = String(r.min);
      input.max = String(r.max);
      input.step = String(r.step);
      input.inputMode = 'decimal';
      input.value = String(spot[key]);
      input.setAttribute('aria-label', `spot ${i + 1} ${r.label} (${r.help})`);
      input.addEventListener('input', () => {
        const v = input.valueAsNumber;
        if (Number.isFinite(v)) {
          spot[key] = v;
          if (key === 'strength') badge.classList.toggle('neg', v < 0);
          this.changed();
        }
      });
      wrap.append(label, input);
      li.appendChild(wrap);
    }
    const rm = document.createElement('button');
    rm.type = 'button';
    rm.className = 'btn btn-small btn-quiet spot-remove';
    rm.textContent = 'Remove';
    rm.setAttribute('aria-label', `Remove spot ${i + 1}`);
    rm.addEventListener('click', () => this.remove(spot.id));
    li.appendChild(rm);
    return li;
  }

  // The spots over the preview: a ring of the spot's radius, its number.
  draw(ctx, w, h) {
    const scale = Math.max(1, w / 320);
    this.spots.forEach((s, i) => {
      const cx = s.x * w, cy = s.y * h, r = Math.max(2, s.radius * w);
      const neg = s.strength < 0;
      ctx.save();
      ctx.beginPath();
      ctx.arc(cx, cy, r, 0, Math.PI * 2);
      ctx.fillStyle = neg ? 'rgba(40, 70, 200, 0.22)' : 'rgba(255, 200, 40, 0.28)';
      ctx.fill();
      ctx.lineWidth = 2 * scale;
      ctx.strokeStyle = neg ? '#2746c8' : '#f0a800';
      ctx.setLineDash([5 * scale, 3 * scale]);
      ctx.stroke();
      ctx.setLineDash([]);
      ctx.beginPath();
      ctx.arc(cx, cy, 9 * scale, 0, Math.PI * 2);
      ctx.fillStyle = neg ? '#2746c8' : '#1f2430';
      ctx.fill();
      ctx.fillStyle = '#fff';
      ctx.font = `600 ${11 * scale}px system-ui, sans-serif`;
      ctx.textAlign = 'center';
      ctx.textBaseline = 'middle';
      ctx.fillText(String(i + 1), cx, cy + 0.5);
      ctx.restore();
    });
  }

  // Mark the input an error names ("edits.local[2].radius"); true if found.
  markError(field) {
    const m = /^edits\.local\[(\d+)\](?:\.(\w+))?/.exec(field || '');
    if (!m) return null;
    const spot = this.spots[Number(m[1])];
    if (!spot) return null;
    const key = m[2] && this.ranges[m[2]] ? m[2] : 'radius';
    return $(`spot-${spot.id}-${key}`);
  }
}
