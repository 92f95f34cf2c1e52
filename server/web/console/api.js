// The console's one way to the server's JSON API: every call carries the operator token, kept
// in this browser tab's session storage after the operator gave it once.
const KEY = 'hair-rig-token';

export class ApiError extends Error {
  constructor(message, status) {
    super(message);
    this.status = status;
  }
}

export function token() {
  return sessionStorage.getItem(KEY) || '';
}
export function setToken(t) {
  sessionStorage.setItem(KEY, t);
}
export function clearToken() {
  sessionStorage.removeItem(KEY);
}

function headers(extra = {}) {
  return { Authorization: `Bearer ${token()}`, ...extra };
}

// GET (no body) or another method with a JSON body; resolves to the reply object, rejects with
// an ApiError carrying the server's message.
export async function api(path, { method = 'GET', body, raw } = {}) {
  const init = { method, headers: headers() };
  if (body !== undefined) {
    init.headers['Content-Type'] = 'application/json';
    init.body = raw ? body : JSON.stringify(body);
  }
  const res = await fetch(`/api/${path}`, init);
  let reply;
  try {
    reply = await res.json();
  } catch {
    reply = { ok: false, error: `HTTP ${res.status}` };
  }
  if (res.status === 401) window.dispatchEvent(new CustomEvent('hair-unauthorized'));
  if (!res.ok || !reply.ok) throw new ApiError(reply.error || `HTTP ${res.status}`, res.status);
  return reply;
}

// An image of the API as an object URL (images need the token too); the caller revokes it.
export async function imageUrl(path) {
  const res = await fetch(`/api/${path}`, { headers: headers() });
  if (!res.ok) throw new ApiError(`HTTP ${res.status} for ${path}`, res.status);
  return URL.createObjectURL(await res.blob());
}

// Shows an API image in img, replacing (and revoking) what it showed; marks it data-loaded.
export async function showImage(img, path) {
  const url = await imageUrl(path);
  const old = img.dataset.objectUrl;
  img.onload = () => {
    img.dataset.loaded = '1';
    if (old) URL.revokeObjectURL(old);
  };
  img.dataset.objectUrl = url;
  img.src = url;
}

// A link a new tab opens (report.html, renders): the token rides in the query.
export function fileLink(path) {
  return `/api/${path}?token=${encodeURIComponent(token())}`;
}

// Builds an element: el('td', {class: 'x'}, 'text', child...).
export function el(tag, attrs = {}, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (v === undefined || v === null || v === false) continue;
    if (k.startsWith('on')) e.addEventListener(k.slice(2), v);
    else if (k === 'class') e.className = v;
    else e.setAttribute(k, v === true ? '' : v);
  }
  for (const c of children.flat()) {
    if (c === undefined || c === null) continue;
    e.append(c instanceof Node ? c : document.createTextNode(String(c)));
  }
  return e;
}

export function say(text, error = false) {
  const s = document.getElementById('status');
  s.textContent = text;
  s.className = error ? 'error' : '';
}
