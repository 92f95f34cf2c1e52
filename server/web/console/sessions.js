// Sessions: complete and partial sessions of the store, with their manifest and thumbnails.
import { api, el, say, showImage } from './api.js';

const POLL_MS = 2000;
let timer = null;

function thumbs(s) {
  return el(
    'div',
    { class: 'thumbs' },
    s.stations.map((st) => {
      const box = el('figure', { class: 'thumb', 'data-station': st.station }, el('figcaption', {}, `station ${st.station}${st.present ? '' : ' (missing)'}`));
      if (st.present) {
        for (const kind of ['rgb', 'depth']) {
          const img = el('img', { alt: `${s.name} station ${st.station} ${kind}`, 'data-kind': kind });
          box.append(img);
          showImage(img, `sessions/${encodeURIComponent(s.name)}/stations/${st.station}/${kind}?width=120`).catch(() => {});
        }
        if (st.dslr && !s.calibration)
          box.append(el('a', { class: 'annotate', href: `#/annotate/${encodeURIComponent(s.name)}/${st.station}` }, 'annotate'));
      } else {
        box.append(el('p', { class: 'muted' }, st.missing_reason));
      }
      return box;
    }),
  );
}

function manifestView(s) {
  const pre = el('pre', { class: 'manifest' }, 'loading…');
  const d = el('details', {}, el('summary', {}, 'manifest.json'), pre);
  d.addEventListener('toggle', async () => {
    if (!d.open) return;
    try {
      const r = await api(`sessions/${encodeURIComponent(s.name)}`);
      pre.textContent = JSON.stringify(r.manifest, null, 2);
    } catch (e) {
      pre.textContent = e.message;
    }
  });
  return d;
}

function row(s) {
  const actions = el('div', { class: 'actions' });
  if (!s.calibration) {
    actions.append(el('button', { type: 'button', class: 'reconstruct', onclick: () => startReconstruct(s.name, false) }, 'Reconstruct'));
    if (s.annotated)
      actions.append(el('button', { type: 'button', class: 'reconstruct-annotated', onclick: () => startReconstruct(s.name, true) }, 'Reconstruct with annotations'));
  }
  return el(
    'section',
    { class: 'card session', 'data-session': s.name },
    el('h3', {}, s.name, ' ', el('span', { class: `badge ${s.calibration ? 'calibration' : 'hair'}` }, s.calibration ? 'calibration' : 'hair'), s.partial ? el('span', { class: 'badge partial' }, 'partial') : null),
    el('p', { class: 'muted' }, `${s.created_utc} · ${s.path}`),
    thumbs(s),
    manifestView(s),
    actions,
  );
}

async function startReconstruct(session, annotations) {
  try {
    const r = await api('reconstruct', { method: 'POST', body: { session, annotations } });
    say(`job ${r.job_id} started`);
    location.hash = '#/jobs';
  } catch (e) {
    say(`reconstruct: ${e.message}`, true);
  }
}

async function poll(list) {
  try {
    const r = await api('sessions');
    const have = new Set([...list.children].map((n) => n.dataset.session));
    for (const s of r.sessions.slice().reverse()) if (!have.has(s.name)) list.prepend(row(s));
    const names = new Set(r.sessions.map((s) => s.name));
    for (const n of [...list.children]) if (!names.has(n.dataset.session)) n.remove();
    document.getElementById('session-count').textContent = `${r.sessions.length} session(s)`;
  } catch (e) {
    say(`sessions: ${e.message}`, true);
  }
}

export function enter(main) {
  const list = el('div', { id: 'sessions' });
  main.append(el('h2', {}, 'Sessions'), el('p', { id: 'session-count' }), list);
  const tick = async () => {
    await poll(list);
    timer = setTimeout(tick, POLL_MS);
  };
  tick();
}

export function leave() {
  clearTimeout(timer);
  timer = null;
}
