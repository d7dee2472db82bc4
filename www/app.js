// The browser form of litblitd: loads the daemon's description
// (/api/v1/info), then wires the sections together: Inputs, Lighting,
// Method, Edits (the job form), Render (submit and follow), Result (the
// player) and Recent jobs. It uses the documented API only.

import { ApiError, del, getJSON, getToken, postForm, postJSON, setToken, forgetResources } from './api.js';
import { JobForm, dropFieldError } from './form.js';
import { LightGizmo } from './gizmo.js';
import { Inputs } from './inputs.js';
import { JobList } from './jobs.js';
import { Player } from './player.js';
import { LivePreview } from './preview.js';
import { formatBytes } from './png.js';
import { Spots } from './spots.js';
import { Tracker } from './track.js';

const $ = (id) => document.getElementById(id);

let info = null;
let form, inputs, spots, player, tracker, jobs, live;
let gizmo = null; // the Lighting card's light gizmo
let autoFrames = null; // the frames value set for a sequence, to undo it
let lastNormals = null; // the normal maps autoFrames was set for

// ---- errors -------------------------------------------------------------

function clearError() {
  $('error').hidden = true;
  $('error').textContent = '';
  for (const el of document.querySelectorAll('[aria-invalid="true"]')) el.removeAttribute('aria-invalid');
  for (const el of document.querySelectorAll('.has-error')) el.classList.remove('has-error');
  for (const el of document.querySelectorAll('.field-error')) dropFieldError(el);
}

// Show `message` (the daemon's own words when it said something) and mark
// the control its field names; in a form field, the message is repeated
// under the control (and described by it), opening the group it is in.
function showError(message, field, elementId) {
  const box = $('error');
  box.textContent = message;
  box.hidden = false;
  let el = elementId ? $(elementId) : null;
  if (!el && field && form) el = spots.markError(field) || form.fieldElement(field);
  if (el) {
    el.setAttribute('aria-invalid', 'true');
    const group = el.closest('details');
    if (group) group.open = true;
    const f = el.closest('.field, .slot, .exn, .spot');
    if (f) f.classList.add('has-error');
    if (f && f.classList.contains('field') && el.id) {
      const p = document.createElement('p');
      p.className = 'field-error';
      p.id = 'error-' + el.id;
      p.dataset.for = el.id;
      p.textContent = message;
      const hint = f.querySelector(':scope > .hint');
      f.insertBefore(p, hint);
      el.setAttribute('aria-describedby', `${p.id} ${el.getAttribute('aria-describedby') || ''}`.trim());
    }
  }
}

// ---- warnings -------------------------------------------------------------

// The job's "warnings" (status document, "done" event): the daemon's words,
// one item each, in a polite live region beside the status (not #error:
// the job rendered). A warning that says "set guide.KEY to VALUE" for a
// choice of the conventions group (or "set exemplar_guide.KEY to VALUE"
// for one of the exemplar normal map's) gets a button that does it.
let shownWarnings = '';

function showWarnings(list) {
  const warnings = Array.isArray(list) ? list.filter((w) => typeof w === 'string' && w) : [];
  const key = JSON.stringify(warnings);
  if (key === shownWarnings) return;
  shownWarnings = key;
  const region = $('warnings');
  region.textContent = '';
  if (!warnings.length) return;
  const box = document.createElement('div');
  box.className = 'warnings';
  const head = document.createElement('p');
  head.className = 'warnings-head';
  head.textContent = warnings.length === 1 ? 'Warning' : `${warnings.length} warnings`;
  const note = document.createElement('span');
  note.className = 'warnings-note';
  // a coverage warning ("the exemplar shows 62 % of the normals ...") is
  // about the painting, not the conventions
  const coverage = (w) => /^the exemplar shows\b/.test(w);
  note.textContent = warnings.every(coverage) ? 'the job rendered; the painting does not show every normal it needs'
    : 'the job rendered; check the normal map conventions';
  head.append(' ', note);
  const ul = document.createElement('ul');
  for (const w of warnings) {
    const li = document.createElement('li');
    const t = document.createElement('span');
    t.className = 'warning-text';
    t.textContent = w;
    li.appendChild(t);
    for (const m of w.matchAll(/\bset ((?:exemplar_)?guide\.[a-z_]+) to ([a-z_]+)/g)) {
      const [, k, v] = m;
      const sel = form.guideSelect(k);
      if (!sel || ![...sel.options].some((o) => o.value === v)) continue;
      const b = document.createElement('button');
      b.type = 'button';
      b.className = 'btn btn-small warning-fix';
      b.textContent = `Set ${k} to ${v}`;
      b.disabled = sel.value === v;
      b.addEventListener('click', () => {
        form.setGuide(k, v);
        const group = sel.closest('details'); // the conventions, or the map's "More"
        if (group) group.open = true;
        b.disabled = true;
        sel.focus();
      });
      li.append(' ', b);
    }
    ul.appendChild(li);
  }
  box.append(head, ul);
  region.appendChild(box);
}

// ---- the daemon ---------------------------------------------------------

function describeDaemon(i) {
  const l = i.limits || {};
  const parts = [`litblitd ${i.version}`];
  if (l.max_upload_bytes) parts.push(`uploads up to ${formatBytes(l.max_upload_bytes)}`);
  if (l.max_pixels) parts.push(`${(l.max_pixels / 1e6).toFixed(1)} MP per image`);
  if (l.max_frames) parts.push(`${l.max_frames} frames per job`);
  return parts.join(' · ');
}

function showTokenBox(message) {
  $('token-box').hidden = false;
  $('token').value = getToken();
  if (message) $('daemon-info').textContent = message;
}

async function loadInfo() {
  for (;;) {
    try {
      const doc = await getJSON('/api/v1/info');
      if (doc.auth) showTokenBox();
      $('daemon-info').textContent = describeDaemon(doc);
      $('daemon-info').dataset.state = 'ok';
      return doc;
    } catch (err) {
      if (err instanceof ApiError && err.status === 401) {
        $('daemon-info').dataset.state = 'auth';
        showTokenBox(getToken() ? 'The token was refused: enter a valid bearer token.'
          : 'This daemon requires a bearer token.');
        $('token').focus();
        await new Promise((resolve) => { tokenWaiter = resolve; });
        continue;
      }
      $('daemon-info').dataset.state = 'down';
      $('daemon-info').textContent = `Cannot reach litblitd (${err.message}); retrying…`;
      await new Promise((r) => setTimeout(r, 3000));
    }
  }
}

let tokenWaiter = null;

function applyToken() {
  setToken($('token').value);
  forgetResources('/');
  if (tokenWaiter) {
    const w = tokenWaiter;
    tokenWaiter = null;
    w();
  } else if (jobs) {
    jobs.refresh();
  }
}

// ---- inputs and the form ------------------------------------------------

function inputsChanged() {
  clearError();
  // a sequence renders one frame per map: follow a new set of maps only
  if (inputs.normals !== lastNormals) {
    lastNormals = inputs.normals;
    const n = inputs.normals.length;
    const frames = $('frames');
    if (n > 1) {
      frames.value = String(n);
      autoFrames = n;
    } else if (autoFrames !== null) {
      if (Number(frames.value) === autoFrames) frames.value = frames.dataset.default;
      autoFrames = null;
    }
  }
  $('name').placeholder = inputs.defaultName() || 'job name';
  form.refresh();
  updateRest();
  if (live) live.changed();
  if (gizmo) gizmo.update();
  if (inputs.ready() && !tracker.id)
    $('status').textContent = 'Ready: press Render (the defaults work as they are).';
}

function formChanged() {
  updateRest();
  inputs.loadCoverage(); // the exemplar normal map's conventions may have changed
  if (live) live.changed();
  if (gizmo) gizmo.update();
}

// The same job as a REST client would send it.
function updateRest() {
  let doc;
  try {
    doc = form.collect(spots.toJSON(), inputs.defaultName(), inputs.exemplarNormalsId());
  } catch (err) {
    $('rest-json').textContent = err.message;
    return;
  }
  const normals = inputs.normalParts();
  refer(doc, normals);
  const parts = ['curl -fsS'];
  if (getToken()) parts.push('-H "Authorization: Bearer $TOKEN"');
  const q = (t) => `'${String(t).replace(/'/g, `'\\''`)}'`; // shell single quotes
  parts.push(`-F ${q('job=' + JSON.stringify(doc))}`);
  parts.push(`-F ${q('exemplar=@' + (inputs.exemplar ? inputs.exemplar.name : 'exemplar.png'))}`);
  if (!normals.length) parts.push(`-F ${q('normal=@normals.png')}`);
  for (const p of normals) if (p.send) parts.push(`-F ${q('normal=@' + p.file.name)}`);
  parts.push(`${location.origin}/api/v1/jobs`);
  $('rest-json').textContent = parts.join(' \\\n     ');
}

// ---- render -------------------------------------------------------------

// Name the normal maps in the document when some are asset ids (an EXR
// already uploaded): ids and part file names in order. Otherwise "normals"
// stays absent and the daemon takes the parts in order.
function refer(doc, parts) {
  if (parts.some((p) => !p.send)) doc.normals = parts.length === 1 ? parts[0].ref : parts.map((p) => p.ref);
}

async function submit(ev) {
  ev.preventDefault();
  clearError();
  if (inputs.pending) {
    showError('The normal maps are still being checked; press Render again when they are shown.', '', 'normal-files');
    return;
  }
  if (inputs.exnPending) {
    showError('The exemplar normal map is still being uploaded; press Render again when it is shown.', '', 'exn-file');
    return;
  }
  if (!inputs.ready()) {
    const which = !inputs.exemplar ? 'exemplar-file' : 'normal-files';
    showError('Choose a style exemplar and a normal map first, or press “Use sample”.', '', which);
    $(which).focus();
    return;
  }
  let doc;
  try {
    doc = form.collect(spots.toJSON(), inputs.defaultName(), inputs.exemplarNormalsId());
  } catch (err) {
    showError(err.message, err.field);
    const el = form.fieldElement(err.field);
    if (el) el.focus();
    return;
  }
  const button = $('render');
  button.disabled = true;
  button.classList.add('busy');
  tracker.reset('Uploading…');
  try {
    const normals = await inputs.checkedParts();
    refer(doc, normals);
    // the exemplar normal map by its asset id, or as a part when expired
    const exn = await inputs.checkedExemplarNormals();
    if (exn && exn.send) delete doc.exemplar_normals;
    const bytes = inputs.totalBytes(normals, exn);
    const limit = info.limits && info.limits.max_upload_bytes;
    if (limit && bytes > limit) {
      tracker.reset('Not submitted.');
      showError(`body is larger than the limit of ${limit} bytes (max_upload_bytes)`, '', 'normal-files');
      return;
    }
    const fd = new FormData();
    fd.append('job', new Blob([JSON.stringify(doc)], { type: 'application/json' }), 'job.json');
    fd.append('exemplar', inputs.exemplar, inputs.exemplar.name);
    if (exn && exn.send) fd.append('exemplar_normals', new File([exn.file], exn.file.name, { type: exn.type }), exn.file.name);
    // each part typed as what it is (a File's own type may be empty)
    for (const p of normals) if (p.send) fd.append('normal', new File([p.file], p.file.name, { type: p.type }), p.file.name);

    const status = await postForm('/api/v1/jobs', fd, (loaded, total) => {
      $('progress').max = total;
      $('progress').value = loaded;
      $('status').textContent = `Uploading ${formatBytes(Math.min(loaded, bytes))} of ${formatBytes(bytes)}…`;
    });
    tracker.open(status);
    jobs.setCurrent(status.id);
    showInURL(status.id);
    jobs.refresh();
  } catch (err) {
    tracker.reset('Not submitted.');
    showError(err.message, err.field);
    const el = err.field ? (spots.markError(err.field) || form.fieldElement(err.field)) : null;
    if (el) el.focus();
  } finally {
    button.disabled = false;
    button.classList.remove('busy');
  }
}

// ---- jobs ---------------------------------------------------------------

// The URL names the open job (/?job=ID), so that a reload or a shared link
// shows the same; without one, nothing is open.
function showInURL(id) {
  const url = new URL(location.href);
  if (id) url.searchParams.set('job', id);
  else url.searchParams.delete('job');
  if (url.href !== location.href) history.replaceState(null, '', url.href);
}

// Open a job: its result in the player (playing once it has succeeded,
// when `play`), and its inputs, lighting, parameters, edits and guide
// settings back in the form, so that Render submits an edited copy. The
// result stays when the inputs cannot be had again (an asset collected
// since): the error says which.
async function openJob(id, play) {
  clearError();
  player.autoplay = !!play;
  let doc;
  try {
    doc = await tracker.openId(id);
  } catch (err) {
    player.autoplay = false;
    throw err;
  }
  jobs.setCurrent(id);
  showInURL(id);
  if (!doc.spec) return doc;
  delete document.body.dataset.restored;
  try {
    await inputs.restore(doc.spec);
    form.load(doc.spec);
    spots.load(doc.spec.edits && doc.spec.edits.local);
    lastNormals = inputs.normals;
    autoFrames = null;
    form.refresh();
    updateRest();
    live.changed();
    document.body.dataset.restored = id; // for the browser test
  } catch (err) {
    showError(`The job is shown, but its inputs could not be put back in the form: ${err.message}`, '', 'exemplar-file');
  }
  return doc;
}

const actions = {
  async open(id) {
    const p = openJob(id, false);
    $('sec-result').scrollIntoView({ behavior: 'smooth', block: 'start' });
    await p;
  },
  async cancel(id) {
    await postJSON(`/api/v1/jobs/${id}/cancel`);
    if (tracker.id === id && !tracker.es) tracker.poll(id);
  },
  async remove(id) {
    await del(`/api/v1/jobs/${id}`);
    forgetResources(`/api/v1/jobs/${id}/`);
    if (tracker.id === id) {
      tracker.reset('The job was deleted.');
      jobs.setCurrent('');
      showInURL('');
    }
  },
};

// On arrival: the job the URL names (the demo link litblitd --demo
// prints), playing; else, on this browser's first visit to the daemon,
// the newest job it can see. A later visit without ?job starts with an
// empty form (the URL says what is open).
const VISITED = 'litblit.visited';

function firstVisit() {
  try {
    if (localStorage.getItem(VISITED)) return false;
    localStorage.setItem(VISITED, '1');
  } catch (_) { /* storage off: every visit is a first one */ }
  return true;
}

async function openOnArrival() {
  const first = firstVisit();
  const want = new URL(location.href).searchParams.get('job');
  if (want !== null) {
    if (!/^[0-9a-f]{32}$/.test(want)) {
      showError(`The link names no job: "${want.slice(0, 40)}" is not a job id (32 hex digits).`);
      showInURL('');
      return;
    }
    try {
      const p = openJob(want, true);
      // the link is for the result: show it, the form is above
      $('sec-result').scrollIntoView({ block: 'start' });
      await p;
      $('sec-result').scrollIntoView({ block: 'start' }); // the inputs above have their size now
    } catch (err) {
      showInURL('');
      showError(err.status === 404 ? `The link's job ${want} does not exist (it was deleted, or this is another daemon).`
        : `Cannot open the link's job ${want}: ${err.message}`);
    }
    return;
  }
  if (!first) return;
  let newest;
  try {
    newest = ((await getJSON('/api/v1/jobs?limit=1')).jobs || [])[0];
  } catch (_) {
    return; // the job list says why
  }
  if (newest && !tracker.id) await openJob(newest.id, true).catch((err) => showError(err.message));
}

// ---- start --------------------------------------------------------------

async function main() {
  $('token-apply').addEventListener('click', applyToken);
  $('token').addEventListener('keydown', (ev) => {
    if (ev.key === 'Enter') {
      ev.preventDefault();
      applyToken();
    }
  });
  info = await loadInfo();

  player = new Player((m) => showError(m), info.animation_formats);
  window.litblitPlayer = player; // for the browser test
  tracker = new Tracker(player, () => jobs.refresh(), (m) => showError(m), showWarnings);
  inputs = new Inputs(info.limits || {}, info.input_types, inputsChanged, (msg, id) => {
    clearError();
    showError(msg, '', id);
  });
  spots = new Spots(inputs, info.local, formChanged);
  form = new JobForm(info, formChanged);
  inputs.coverageQuery = () => form.coverageQuery();
  inputs.offerExemplarNormals(Object.keys(info.choices || {}).some((k) => k.startsWith('exemplar_guide.')));
  live = new LivePreview(inputs, form, spots, updateRest);
  window.litblitPreview = live; // for the browser test
  gizmo = new LightGizmo(form, inputs);
  live.onLight = () => gizmo.update();
  window.litblitGizmo = gizmo; // for the browser test
  jobs = new JobList(actions, (m) => showError(m));

  $('job-form').addEventListener('submit', submit);
  $('reset').addEventListener('click', () => {
    form.reset();
    spots.clear();
    lastNormals = null;
    autoFrames = null;
    inputsChanged();
    clearError();
    updateRest();
    gizmo.update();
  });
  $('use-sample').addEventListener('click', async () => {
    const b = $('use-sample');
    b.disabled = true;
    try {
      await inputs.useSample();
    } catch (err) {
      showError(err.message);
    } finally {
      b.disabled = false;
    }
  });
  $('cancel-current').addEventListener('click', () => {
    if (tracker.id) actions.cancel(tracker.id).catch((err) => showError(err.message)).then(() => jobs.refresh());
  });
  updateRest();
  jobs.start();
  $('main').inert = false;
  document.body.classList.add('ready');
  await openOnArrival();
  document.body.dataset.arrived = '1'; // for the browser test
}

main().catch((err) => {
  $('main').inert = false;
  const box = $('error');
  box.textContent = `The page could not start: ${err.message}`;
  box.hidden = false;
});
