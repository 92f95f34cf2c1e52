// Stations: the live status of every station and its small depth and RGB previews, polled.
import { api, el, say, showImage } from './api.js';

const POLL_MS = 1000;
let timer = null;

function fmt(x, digits = 1) {
  return typeof x === 'number' ? x.toFixed(digits) : '';
}

function card(s) {
  const depth = el('img', { class: 'preview', alt: `station ${s.station} depth`, 'data-kind': 'depth' });
  const rgb = el('img', { class: 'preview', alt: `station ${s.station} RGB`, 'data-kind': 'rgb' });
  return el(
    'section',
    { class: 'card station', 'data-station': s.station },
    el('h3', {}, `Station ${s.station} `, el('span', { class: `state ${s.state}` }, s.state)),
    el('div', { class: 'previews' }, depth, rgb),
    el(
      'table',
      { class: 'kv' },
      el('tr', {}, el('th', {}, 'host'), el('td', { 'data-field': 'host' }, s.host)),
      el('tr', {}, el('th', {}, 'devices'), el('td', { 'data-field': 'devices' }, s.devices.join(', '))),
      el('tr', {}, el('th', {}, 'fps'), el('td', { 'data-field': 'fps' }, fmt(s.fps))),
      el('tr', {}, el('th', {}, 'clock offset'), el('td', { 'data-field': 'clock' }, `${fmt(s.clock_offset_ms, 3)} ms`)),
      el('tr', {}, el('th', {}, 'heartbeat age'), el('td', { 'data-field': 'heartbeat' }, `${fmt(s.last_heartbeat_ago_ms, 0)} ms`)),
      el('tr', {}, el('th', {}, 'dropped frames'), el('td', { 'data-field': 'dropped' }, s.frames_dropped)),
    ),
  );
}

function update(node, s) {
  const state = node.querySelector('.state');
  state.textContent = s.state;
  state.className = `state ${s.state}`;
  const set = (f, v) => (node.querySelector(`[data-field="${f}"]`).textContent = v);
  set('host', s.host);
  set('devices', s.devices.join(', '));
  set('fps', fmt(s.fps));
  set('clock', `${fmt(s.clock_offset_ms, 3)} ms`);
  set('heartbeat', `${fmt(s.last_heartbeat_ago_ms, 0)} ms`);
  set('dropped', s.frames_dropped);
  for (const img of node.querySelectorAll('img.preview')) {
    const p = s.preview && s.preview[img.dataset.kind];
    if (!p || String(p.server_time_ns) === img.dataset.time) continue;
    img.dataset.time = String(p.server_time_ns);
    showImage(img, `stations/${s.station}/preview/${img.dataset.kind}`).catch(() => {});
  }
}

async function poll(grid, count) {
  try {
    const r = await api('stations');
    count.textContent = `${r.stations.length} station(s), ${r.stations.filter((s) => s.state === 'streaming').length} streaming`;
    const seen = new Set();
    for (const s of r.stations) {
      seen.add(String(s.station));
      let node = grid.querySelector(`[data-station="${s.station}"]`);
      if (!node) {
        node = card(s);
        grid.append(node);
      }
      update(node, s);
    }
    for (const n of [...grid.children]) if (!seen.has(n.dataset.station)) n.remove();
    // Cards in station order, whichever station said hello first.
    const cards = [...grid.children].sort((a, b) => Number(a.dataset.station) - Number(b.dataset.station));
    if (cards.some((c, i) => grid.children[i] !== c)) grid.append(...cards);
  } catch (e) {
    say(`stations: ${e.message}`, true);
  }
}

export function enter(main) {
  const count = el('p', { id: 'station-count' });
  const grid = el('div', { id: 'stations', class: 'grid' });
  main.append(el('h2', {}, 'Stations'), count, grid);
  const tick = async () => {
    await poll(grid, count);
    timer = setTimeout(tick, POLL_MS);
  };
  tick();
}

export function leave() {
  clearTimeout(timer);
  timer = null;
}
