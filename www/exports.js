// The Result section's animation download: a format (WebP, MP4, WebM,
// GIF) and "Download animation", for the player's job and layer once the
// job has succeeded. The daemon makes the file on the first request and
// answers 202 while it is queued or encoding ("encoding…" beside the
// button), then the file, saved under the name its Content-Disposition
// gives. Several may be on their way at once; the player's own animated
// WebP is saved as it is, without asking again.

import { fetchMade, saveBlob } from './api.js';

const $ = (id) => document.getElementById(id);
const LABELS = { webp: 'WebP', mp4: 'MP4', webm: 'WebM', gif: 'GIF' };

export class AnimDownloads {
  // player: the Player (its job, layer and animated WebPs);
  // showError(message): puts a message in #error
  // formats: the daemon's (GET /api/v1/info's animation_formats), in its
  // order; the page's four when it names none
  constructor(player, showError, formats) {
    this.player = player;
    if (Array.isArray(formats) && formats.length) {
      const sel = $('anim-format');
      sel.replaceChildren(...formats.map((f, i) => {
        const o = document.createElement('option');
        o.value = f;
        o.textContent = LABELS[f] || f.toUpperCase();
        o.selected = i === 0;
        return o;
      }));
    }
    this.showError = showError;
    this.pending = new Map(); // "format/layer" -> what #anim-status says of it
    this.abort = null;        // stops the job's requests; null: nothing to offer
    this.saved = '';
    $('download-anim').addEventListener('click', () => this.start());
  }

  // No job, or one that has not succeeded (yet): nothing on its way, nothing
  // to download.
  reset() {
    if (this.abort) this.abort.abort();
    this.abort = null;
    this.pending.clear();
    this.saved = '';
    $('download-anim').disabled = true;
    $('anim-format').disabled = true;
    this.show();
  }

  // The player's job has succeeded.
  enable() {
    if (this.abort) return;
    this.abort = new AbortController();
    $('download-anim').disabled = false;
    $('anim-format').disabled = false;
  }

  async start() {
    const p = this.player;
    if (!p.job || !this.abort) return;
    const format = $('anim-format').value;
    const layer = p.layer;
    const key = `${format}/${layer}`;
    if (this.pending.has(key)) return; // on its way already
    const fallback = p.animationName(layer, format);
    const own = format === 'webp' ? p.animation(layer) : null;
    if (own) {
      saveBlob(own.blob, own.name || fallback);
      this.saved = `Saved ${own.name || fallback}.`;
      this.show();
      return;
    }
    const what = `${LABELS[format] || format} (${layer})`;
    const abort = this.abort;
    this.pending.set(key, `${what}: asking…`);
    this.show();
    try {
      const { blob, name } = await fetchMade(p.animationURL(format, layer), {
        signal: abort.signal,
        onPending: (doc) => {
          if (abort !== this.abort) return;
          this.pending.set(key, `${what}: encoding…${doc.status === 'queued' ? ' (queued)' : ''}`);
          this.show();
        },
      });
      if (abort !== this.abort) return;
      saveBlob(blob, name || fallback);
      this.saved = `Saved ${name || fallback}.`;
    } catch (err) {
      if (abort !== this.abort || (err && err.name === 'AbortError')) return;
      this.saved = '';
      this.showError(err.message);
    } finally {
      if (abort === this.abort) {
        this.pending.delete(key);
        this.show();
      }
    }
  }

  show() {
    const busy = this.pending.size > 0;
    $('anim-status').textContent = busy ? [...this.pending.values()].join(' · ') : this.saved;
    $('download-anim').classList.toggle('busy', busy);
  }
}
