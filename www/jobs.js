// The Recent jobs section: GET /api/v1/jobs, refreshed every few seconds
// while the page is visible, each job with its status and buttons to open,
// cancel or delete it. Rows are updated in place so focus stays put.

import { getJSON } from './api.js';

const $ = (id) => document.getElementById(id);
const TERMINAL = new Set(['succeeded', 'failed', 'canceled']);
const EVERY_MS = 3000;

function ago(iso) {
  const t = Date.parse(iso);
  if (!Number.isFinite(t)) return '';
  const s = Math.max(0, Math.round((Date.now() - t) / 1000));
  if (s < 60) return `${s} s ago`;
  if (s < 3600) return `${Math.round(s / 60)} min ago`;
  if (s < 86400) return `${Math.round(s / 3600)} h ago`;
  return `${Math.round(s / 86400)} d ago`;
}

export class JobList {
  // actions: {open(id), cancel(id), remove(id)}, each returning a promise;
  // showError(message)
  constructor(actions, showError) {
    this.actions = actions;
    this.showError = showError;
    this.rows = new Map();
    this.current = '';
    this.timer = 0;
    this.busy = false;
    $('jobs-refresh').addEventListener('click', () => this.refresh());
    document.addEventListener('visibilitychange', () => {
      if (document.visibilityState === 'visible') this.refresh();
    });
  }

  start() {
    this.refresh();
  }

  setCurrent(id) {
    this.current = id || '';
    for (const [rid, row] of this.rows) {
      if (rid === this.current) row.li.setAttribute('aria-current', 'true');
      else row.li.removeAttribute('aria-current');
    }
  }

  async refresh() {
    clearTimeout(this.timer);
    if (!this.busy) {
      this.busy = true;
      try {
        const doc = await getJSON('/api/v1/jobs?limit=50');
        this.render(doc.jobs || []);
        const n = (doc.jobs || []).length;
        $('jobs-count').textContent = n ? `${n}${doc.next ? '+' : ''}` : '';
        $('jobs').removeAttribute('aria-busy');
      } catch (err) {
        $('jobs-empty').textContent = `Cannot list jobs: ${err.message}`;
        $('jobs-empty').hidden = false;
      } finally {
        this.busy = false;
      }
    }
    if (document.visibilityState !== 'hidden')
      this.timer = setTimeout(() => this.refresh(), EVERY_MS);
  }

  render(jobs) {
    const list = $('jobs');
    const seen = new Set();
    let prev = null;
    for (const job of jobs) {
      seen.add(job.id);
      let row = this.rows.get(job.id);
      if (!row) {
        row = this.row(job.id);
        this.rows.set(job.id, row);
      }
      this.fill(row, job);
      const want = prev ? prev.nextSibling : list.firstChild;
      if (want !== row.li) list.insertBefore(row.li, want);
      prev = row.li;
    }
    for (const [id, row] of this.rows) {
      if (!seen.has(id)) {
        row.li.remove();
        this.rows.delete(id);
      }
    }
    $('jobs-empty').textContent = 'No jobs yet.';
    $('jobs-empty').hidden = jobs.length > 0;
    this.setCurrent(this.current);
  }

  row(id) {
    const li = document.createElement('li');
    li.className = 'job';
    li.dataset.id = id;
    const main = document.createElement('div');
    main.className = 'job-main';
    const name = document.createElement('span');
    name.className = 'job-name';
    const status = document.createElement('span');
    status.className = 'job-status';
    main.append(name, status);
    const meta = document.createElement('div');
    meta.className = 'job-meta';
    const bar = document.createElement('progress');
    bar.className = 'job-bar';
    const acts = document.createElement('div');
    acts.className = 'job-actions';
    const mk = (cls, text, fn) => {
      const b = document.createElement('button');
      b.type = 'button';
      b.className = `btn btn-small ${cls}`;
      b.textContent = text;
      b.addEventListener('click', async () => {
        b.disabled = true;
        try {
          await fn(id);
        } catch (err) {
          this.showError(err.message);
        } finally {
          b.disabled = false;
          await this.refresh();
        }
      });
      acts.appendChild(b);
      return b;
    };
    const open = mk('job-open', 'Open', (x) => this.actions.open(x));
    const cancel = mk('job-cancel', 'Cancel', (x) => this.actions.cancel(x));
    const remove = mk('btn-danger job-delete', 'Delete', (x) => this.actions.remove(x));
    li.append(main, meta, bar, acts);
    return { li, name, status, meta, bar, open, cancel, remove };
  }

  fill(row, job) {
    const label = job.name || job.id.slice(0, 12);
    row.name.textContent = label;
    row.name.title = job.id;
    row.status.textContent = job.status;
    row.status.dataset.status = job.status;
    const p = job.progress || { done: 0, total: 0 };
    const warnings = Array.isArray(job.warnings) ? job.warnings : [];
    row.meta.textContent = `${p.done} / ${p.total} frames · ${ago(job.created_at)}` +
      (warnings.length ? ` · ${warnings.length} warning${warnings.length === 1 ? '' : 's'}` : '') +
      (job.error ? ` · ${job.error}` : '');
    row.meta.title = [job.created_at || '', ...warnings].join('\n');
    row.bar.max = Math.max(1, p.total);
    row.bar.value = p.done;
    row.bar.setAttribute('aria-label', `${label}: ${p.done} of ${p.total} frames`);
    row.bar.hidden = TERMINAL.has(job.status);
    row.open.setAttribute('aria-label', `Open job ${label}`);
    row.cancel.setAttribute('aria-label', `Cancel job ${label}`);
    row.remove.setAttribute('aria-label', `Delete job ${label}`);
    // a finished job has nothing to cancel
    row.cancel.disabled = TERMINAL.has(job.status);
  }
}
