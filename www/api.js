// The daemon's HTTP API as the page uses it: JSON requests with the bearer
// token when one is set, errors turned into ApiError carrying the daemon's
// own message, authenticated image/download URLs as blob: URLs, and files
// the daemon makes on the first request (an animation), asked again while
// it answers 202.

const TOKEN_KEY = 'litblit.token';

export class ApiError extends Error {
  // status: HTTP status (0 = network); code/field: the daemon's error object
  constructor(status, code, message, field) {
    super(message);
    this.status = status;
    this.code = code || '';
    this.field = field || '';
  }
}

let token = '';
try {
  token = sessionStorage.getItem(TOKEN_KEY) || '';
} catch (_) {
  token = '';
}

export function getToken() {
  return token;
}

export function setToken(t) {
  token = (t || '').trim();
  try {
    if (token) sessionStorage.setItem(TOKEN_KEY, token);
    else sessionStorage.removeItem(TOKEN_KEY);
  } catch (_) { /* storage disabled: keep it in memory */ }
}

// Whether requests must carry the token (EventSource and <img> cannot).
export function needsToken() {
  return token !== '';
}

export function authHeaders(extra) {
  const h = Object.assign({}, extra || {});
  if (token) h.Authorization = 'Bearer ' + token;
  return h;
}

// The daemon's error document, or a readable stand-in when the body is not one.
async function errorFrom(resp) {
  let body = null;
  try {
    body = await resp.json();
  } catch (_) {
    body = null;
  }
  const e = body && body.error;
  if (e && typeof e.message === 'string')
    return new ApiError(resp.status, e.code, e.message, e.field);
  return new ApiError(resp.status, 'http_' + resp.status,
    `${resp.status} ${resp.statusText || 'error'} from the daemon`, '');
}

// fetch() with the token; resolves to the Response when it is 2xx/304,
// throws ApiError otherwise.
export async function request(method, url, opts) {
  const o = opts || {};
  let resp;
  try {
    resp = await fetch(url, {
      method,
      headers: authHeaders(o.headers),
      body: o.body,
      cache: 'no-store',
      signal: o.signal,
    });
  } catch (err) {
    if (err && err.name === 'AbortError') throw err;
    throw new ApiError(0, 'network', 'cannot reach the daemon: ' + (err && err.message ? err.message : err), '');
  }
  if (!resp.ok && resp.status !== 304) throw await errorFrom(resp);
  return resp;
}

export async function getJSON(url, opts) {
  const resp = await request('GET', url, opts);
  return resp.json();
}

export async function postJSON(url, doc) {
  const resp = await request('POST', url, {
    headers: { 'Content-Type': 'application/json' },
    body: doc === undefined ? undefined : JSON.stringify(doc),
  });
  return resp.status === 204 ? null : resp.json();
}

export async function del(url) {
  await request('DELETE', url);
}

// POST a body with upload progress (fetch has none): onProgress(loaded,
// total) while it goes out. headers: extra request headers (a Blob body's
// Content-Type is given here; a FormData sets its own). Resolves to the
// parsed JSON answer; rejects with ApiError carrying the daemon's words.
function postWithProgress(url, body, headers, onProgress) {
  return new Promise((resolve, reject) => {
    const xhr = new XMLHttpRequest();
    xhr.open('POST', url);
    const h = authHeaders(headers);
    for (const k of Object.keys(h)) xhr.setRequestHeader(k, h[k]);
    xhr.responseType = 'text';
    if (onProgress && xhr.upload)
      xhr.upload.onprogress = (ev) => {
        if (ev.lengthComputable) onProgress(ev.loaded, ev.total);
      };
    xhr.onerror = () => reject(new ApiError(0, 'network', 'cannot reach the daemon (upload interrupted)', ''));
    xhr.onload = () => {
      let doc = null;
      try {
        doc = JSON.parse(xhr.responseText);
      } catch (_) {
        doc = null;
      }
      if (xhr.status >= 200 && xhr.status < 300) {
        resolve(doc);
        return;
      }
      const e = doc && doc.error;
      if (e && typeof e.message === 'string')
        reject(new ApiError(xhr.status, e.code, e.message, e.field));
      else
        reject(new ApiError(xhr.status, 'http_' + xhr.status,
          `${xhr.status} ${xhr.statusText || 'error'} from the daemon`, ''));
    };
    xhr.send(body);
  });
}

// A multipart job submission (POST /api/v1/jobs).
export function postForm(url, form, onProgress) {
  return postWithProgress(url, form, {}, onProgress);
}

// One file as an asset (POST /api/v1/assets) with its Content-Type;
// resolves to the asset document ({id, type, width, height, ...}).
// `purpose` "normals" has the daemon refuse a file with no normal layer
// at once (422 no_normal_layer) rather than at render.
export function postAsset(blob, type, onProgress, purpose) {
  const url = '/api/v1/assets' + (purpose ? `?purpose=${encodeURIComponent(purpose)}` : '');
  return postWithProgress(url, blob, { 'Content-Type': type }, onProgress);
}

// Whether the daemon still holds an asset (HEAD, the cheap question).
export async function assetExists(id) {
  if (!/^sha256:[0-9a-f]{64}$/.test(id)) return false;
  try {
    await request('HEAD', `/api/v1/assets/${id}`);
    return true;
  } catch (err) {
    if (err instanceof ApiError && err.status === 404) return false;
    throw err;
  }
}

// Authenticated resources as blob: URLs, cached by URL (frames never
// change once they exist). Without a token the URL itself is returned.
const blobCache = new Map();

export async function resourceURL(url) {
  if (!needsToken()) return url;
  const hit = blobCache.get(url);
  if (hit) return hit;
  const resp = await request('GET', url);
  const obj = URL.createObjectURL(await resp.blob());
  blobCache.set(url, obj);
  return obj;
}

export function forgetResources(prefix) {
  for (const [url, obj] of blobCache) {
    if (url.startsWith(prefix)) {
      URL.revokeObjectURL(obj);
      blobCache.delete(url);
    }
  }
}

// Save a Blob as a download named `name`.
export function saveBlob(blob, name) {
  const obj = URL.createObjectURL(blob);
  const a = document.createElement('a');
  a.href = obj;
  a.download = name;
  document.body.appendChild(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(obj), 60000);
}

// Download with the token: fetch it whole, then save it under `name`.
export async function downloadWithToken(url, name) {
  const resp = await request('GET', url);
  saveBlob(await resp.blob(), name);
}

// The file name of a Content-Disposition header, its base name only ('' when
// it has none).
export function dispositionName(header) {
  const h = header || '';
  let name = '';
  const star = /filename\*\s*=\s*UTF-8''([^;\s]+)/i.exec(h);
  if (star) {
    try {
      name = decodeURIComponent(star[1]);
    } catch (_) { /* a malformed escape: the plain name below */ }
  }
  const m = name ? null : /filename\s*=\s*(?:"((?:[^"\\]|\\.)*)"|([^;\s]+))/i.exec(h);
  if (m) name = m[1] !== undefined ? m[1].replace(/\\(.)/g, '$1') : m[2];
  return name.replace(/^.*[/\\]/, '');
}

// Milliseconds a 202 asks to wait (Retry-After: seconds or a date),
// 1 s when it says nothing readable; kept within 0.2..30 s.
function retryAfterMs(resp) {
  const v = (resp.headers.get('Retry-After') || '').trim();
  let ms = 1000;
  if (/^\d+$/.test(v)) ms = Number(v) * 1000;
  else if (v && Number.isFinite(Date.parse(v))) ms = Date.parse(v) - Date.now();
  return Math.min(30000, Math.max(200, ms));
}

function sleep(ms, signal) {
  return new Promise((resolve, reject) => {
    if (signal && signal.aborted) {
      reject(new DOMException('aborted', 'AbortError'));
      return;
    }
    const t = setTimeout(done, ms);
    function done() {
      if (signal) signal.removeEventListener('abort', stop);
      resolve();
    }
    function stop() {
      clearTimeout(t);
      reject(new DOMException('aborted', 'AbortError'));
    }
    if (signal) signal.addEventListener('abort', stop, { once: true });
  });
}

// A file the daemon makes on the first request (a job's animation): while
// it answers 202, onPending(doc) hears its {"status": "queued"|"encoding",
// ...} and the request is repeated after its Retry-After. Resolves to
// {blob, name} (name from Content-Disposition, '' without one) once it
// answers 200; rejects with ApiError on an error answer (the daemon's
// message) and with an AbortError when `signal` aborts.
export async function fetchMade(url, opts) {
  const o = opts || {};
  for (;;) {
    const resp = await request('GET', url, { signal: o.signal });
    if (resp.status !== 202) {
      let blob;
      try {
        blob = await resp.blob();
      } catch (err) {
        if (err && err.name === 'AbortError') throw err;
        throw new ApiError(0, 'network', 'the download was interrupted: ' + (err && err.message ? err.message : err), '');
      }
      return { blob, name: dispositionName(resp.headers.get('Content-Disposition')) };
    }
    let doc = null;
    try {
      doc = await resp.json();
    } catch (_) {
      doc = null;
    }
    if (o.onPending) o.onPending(doc || {});
    await sleep(retryAfterMs(resp), o.signal);
  }
}
