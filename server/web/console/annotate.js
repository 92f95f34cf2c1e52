// Annotation tool (thesis §4.1.1, §4.3.1): on a station's DSLR photo at full resolution, with zoom
// and pan, the operator draws the hair crop box and strands as control points from root to tip,
// selects, moves, inserts and deletes points, deletes strands, may start from the automatic
// strands, and saves the strand annotation file (v1) through the API, which validates it with the
// pipeline's reader and keeps it beside the session.
import { api, el, imageUrl, say } from './api.js';

const FORMAT = 'hair-rig strand annotations';
const PICK_PX = 9; // how near a click must be to a point to pick it, screen pixels

let st = null; // the page's state while it is shown

function imageToScreen(p) {
  return [(p[0] + 0.5) * st.scale + st.ox, (p[1] + 0.5) * st.scale + st.oy];
}
function screenToImage(x, y) {
  return [(x - st.ox) / st.scale - 0.5, (y - st.oy) / st.scale - 0.5];
}
function clampToImage(p) {
  return [Math.min(Math.max(p[0], -0.5), st.width - 0.5), Math.min(Math.max(p[1], -0.5), st.height - 0.5)];
}

function draw() {
  const c = st.canvas;
  const g = c.getContext('2d');
  g.setTransform(1, 0, 0, 1, 0, 0);
  g.fillStyle = '#222';
  g.fillRect(0, 0, c.width, c.height);
  g.imageSmoothingEnabled = st.scale < 1;
  g.drawImage(st.image, st.ox, st.oy, st.width * st.scale, st.height * st.scale);
  const box = st.dragBox || st.view.crop_box;
  if (box) {
    g.strokeStyle = '#ffd400';
    g.lineWidth = 2;
    g.setLineDash([8, 5]);
    g.strokeRect(box[0] * st.scale + st.ox, box[1] * st.scale + st.oy, box[2] * st.scale, box[3] * st.scale);
    g.setLineDash([]);
  }
  st.view.strands.forEach((s, si) => {
    const chosen = st.selected && st.selected.strand === si;
    g.strokeStyle = chosen ? '#ff4fd8' : si === st.drawing ? '#7cff6b' : '#38c8ff';
    g.lineWidth = chosen ? 3 : 2;
    g.beginPath();
    s.points.forEach((p, i) => {
      const [x, y] = imageToScreen(p);
      if (i === 0) g.moveTo(x, y);
      else g.lineTo(x, y);
    });
    g.stroke();
    s.points.forEach((p, i) => {
      const [x, y] = imageToScreen(p);
      g.fillStyle = chosen && st.selected.point === i ? '#ffffff' : i === 0 ? '#ff8c00' : g.strokeStyle;
      g.beginPath();
      g.arc(x, y, i === 0 ? 5 : 4, 0, 2 * Math.PI);
      g.fill();
    });
  });
  st.info.textContent = `${st.view.strands.length} strand(s) · zoom ${(st.scale * 100).toFixed(0)} %${st.view.crop_box ? ` · crop ${st.view.crop_box.join(', ')}` : ''}${st.dirty ? ' · unsaved' : ''}`;
}

function fit() {
  st.scale = Math.min(st.canvas.width / st.width, st.canvas.height / st.height);
  st.ox = (st.canvas.width - st.width * st.scale) / 2;
  st.oy = (st.canvas.height - st.height * st.scale) / 2;
  draw();
}

function zoomAt(x, y, factor) {
  const s = Math.min(Math.max(st.scale * factor, 0.02), 16);
  st.ox = x - ((x - st.ox) * s) / st.scale;
  st.oy = y - ((y - st.oy) * s) / st.scale;
  st.scale = s;
  draw();
}

function nearestPoint(x, y) {
  let best = null;
  st.view.strands.forEach((s, si) =>
    s.points.forEach((p, pi) => {
      const [sx, sy] = imageToScreen(p);
      const d = Math.hypot(sx - x, sy - y);
      if (d <= PICK_PX && (!best || d < best.d)) best = { strand: si, point: pi, d };
    }),
  );
  return best;
}

function nextId() {
  return st.view.strands.reduce((m, s) => Math.max(m, s.id + 1), 0);
}

function changed() {
  st.dirty = true;
  draw();
}

function finishStrand() {
  if (st.drawing === null) return;
  const s = st.view.strands[st.drawing];
  if (s && s.points.length < 2) st.view.strands.splice(st.drawing, 1);
  st.drawing = null;
  changed();
}

function setTool(tool) {
  if (tool !== 'strand') finishStrand();
  st.tool = tool;
  for (const b of st.toolbar.querySelectorAll('[data-tool]')) b.classList.toggle('active', b.dataset.tool === tool);
  st.canvas.dataset.tool = tool;
}

function deletePoint() {
  if (!st.selected) return;
  const s = st.view.strands[st.selected.strand];
  s.points.splice(st.selected.point, 1);
  if (s.points.length < 2) {
    st.view.strands.splice(st.selected.strand, 1);
    st.selected = null;
  } else {
    st.selected.point = Math.min(st.selected.point, s.points.length - 1);
  }
  changed();
}

function insertPoint() {
  if (!st.selected) return say('select a point first: the new point goes after it', true);
  const s = st.view.strands[st.selected.strand];
  const i = st.selected.point;
  const a = s.points[i];
  const b = i + 1 < s.points.length ? s.points[i + 1] : null;
  const p = b ? [(a[0] + b[0]) / 2, (a[1] + b[1]) / 2] : clampToImage([2 * a[0] - s.points[i - 1][0], 2 * a[1] - s.points[i - 1][1]]);
  s.points.splice(i + 1, 0, p);
  st.selected.point = i + 1;
  changed();
}

function deleteStrand() {
  if (!st.selected) return say('select a strand first', true);
  st.view.strands.splice(st.selected.strand, 1);
  st.selected = null;
  changed();
}

function onDown(e) {
  const [x, y] = [e.offsetX, e.offsetY];
  if (e.button === 1 || e.button === 2 || st.tool === 'pan') {
    st.drag = { kind: 'pan', x, y, ox: st.ox, oy: st.oy };
    return;
  }
  if (st.tool === 'crop') {
    const p = clampToImage(screenToImage(x, y));
    st.drag = { kind: 'crop', from: p };
    return;
  }
  if (st.tool === 'strand') {
    if (st.drawing === null) {
      st.view.strands.push({ id: nextId(), points: [] });
      st.drawing = st.view.strands.length - 1;
    }
    const pts = st.view.strands[st.drawing].points;
    const p = clampToImage(screenToImage(x, y));
    if (pts.length && Math.hypot(...imageToScreen(pts[pts.length - 1]).map((v, k) => v - [x, y][k])) < 2) return; // a double click's second press
    pts.push(p);
    st.selected = { strand: st.drawing, point: st.view.strands[st.drawing].points.length - 1 };
    changed();
    return;
  }
  const hit = nearestPoint(x, y);
  st.selected = hit ? { strand: hit.strand, point: hit.point } : null;
  if (hit) st.drag = { kind: 'move' };
  draw();
}

function onMove(e) {
  if (!st.drag) return;
  const [x, y] = [e.offsetX, e.offsetY];
  if (st.drag.kind === 'pan') {
    st.ox = st.drag.ox + x - st.drag.x;
    st.oy = st.drag.oy + y - st.drag.y;
  } else if (st.drag.kind === 'crop') {
    const [ax, ay] = st.drag.from;
    const [bx, by] = clampToImage(screenToImage(x, y));
    const x0 = Math.max(0, Math.round(Math.min(ax, bx) + 0.5));
    const y0 = Math.max(0, Math.round(Math.min(ay, by) + 0.5));
    const x1 = Math.min(st.width, Math.round(Math.max(ax, bx) + 0.5));
    const y1 = Math.min(st.height, Math.round(Math.max(ay, by) + 0.5));
    st.dragBox = [x0, y0, Math.max(1, x1 - x0), Math.max(1, y1 - y0)];
  } else if (st.drag.kind === 'move' && st.selected) {
    st.view.strands[st.selected.strand].points[st.selected.point] = clampToImage(screenToImage(x, y));
    st.dirty = true;
  }
  draw();
}

function onUp() {
  if (st.drag && st.drag.kind === 'crop' && st.dragBox) {
    st.view.crop_box = st.dragBox;
    st.dirty = true;
  }
  st.drag = null;
  st.dragBox = null;
  draw();
}

function onKey(e) {
  if (!st || e.target.tagName === 'INPUT') return;
  if (e.key === 'Enter') finishStrand();
  else if (e.key === 'Delete' || e.key === 'Backspace') deletePoint();
  else if (e.key === 'Escape') finishStrand();
}

function document_() {
  const views = st.doc.views.filter((v) => v.station !== st.station);
  const v = st.view;
  const out = { station: v.station, image: v.image, width: v.width, height: v.height, strands: v.strands.map((s) => ({ id: s.id, points: s.points })) };
  if (v.crop_box) out.crop_box = v.crop_box;
  views.push(out);
  views.sort((a, b) => a.station - b.station);
  return { format: FORMAT, version: 1, session: st.session, image_space: 'dslr', views };
}

async function save() {
  finishStrand();
  try {
    const r = await api(`annotations/${encodeURIComponent(st.session)}`, { method: 'PUT', body: document_() });
    st.doc = document_();
    st.dirty = false;
    draw();
    say(`saved ${r.strands} strand(s) in ${r.views} view(s) to ${r.path}`);
    st.saved.textContent = `saved to ${r.path}`;
    st.saved.dataset.path = r.path;
  } catch (e) {
    say(`not saved: ${e.message}`, true);
  }
}

async function loadAuto() {
  try {
    const r = await api(`sessions/${encodeURIComponent(st.session)}/auto-strands`);
    const v = r.annotations.views.find((w) => w.station === st.station);
    if (!v) return say(`the automatic strands have no view of station ${st.station}`, true);
    st.view.strands = v.strands.map((s) => ({ id: s.id, points: s.points.map((p) => [p[0], p[1]]) }));
    if (!st.view.crop_box && v.crop_box) st.view.crop_box = v.crop_box;
    st.selected = null;
    st.drawing = null;
    changed();
    say(`loaded ${v.strands.length} automatic strand(s) from ${r.path}`);
  } catch (e) {
    say(`automatic strands: ${e.message}`, true);
  }
}

async function reconstruct() {
  if (st.dirty) await save();
  try {
    const r = await api('reconstruct', { method: 'POST', body: { session: st.session, annotations: true } });
    say(`job ${r.job_id} started with the annotations`);
    location.hash = '#/jobs';
  } catch (e) {
    say(`reconstruct: ${e.message}`, true);
  }
}

async function chooser(main) {
  main.append(el('h2', {}, 'Annotate'), el('p', {}, 'Pick a hair session and a station with a DSLR photo.'));
  const list = el('ul', { id: 'annotate-sessions' });
  main.append(list);
  try {
    const r = await api('sessions');
    for (const s of r.sessions.filter((x) => !x.calibration))
      list.append(
        el('li', {}, s.name, ' ', s.stations.filter((x) => x.dslr).map((x) => el('a', { href: `#/annotate/${encodeURIComponent(s.name)}/${x.station}`, class: 'station-link' }, ` station ${x.station}`))),
      );
  } catch (e) {
    say(e.message, true);
  }
}

export async function enter(main, args) {
  if (args.length < 2) return chooser(main);
  const session = args[0];
  const station = Number(args[1]);
  const canvas = el('canvas', { id: 'annotate-canvas', width: 1000, height: 667 });
  const info = el('span', { id: 'annotate-info' });
  const saved = el('span', { id: 'annotate-saved', class: 'muted' });
  const tool = (name, label) => el('button', { type: 'button', 'data-tool': name, onclick: () => setTool(name) }, label);
  const toolbar = el(
    'div',
    { class: 'toolbar', id: 'annotate-tools' },
    tool('crop', 'Crop box'),
    tool('strand', 'Draw strand'),
    tool('edit', 'Select / move'),
    tool('pan', 'Pan'),
    el('button', { type: 'button', id: 'finish-strand', onclick: () => finishStrand() }, 'Finish strand'),
    el('button', { type: 'button', id: 'insert-point', onclick: () => insertPoint() }, 'Insert point'),
    el('button', { type: 'button', id: 'delete-point', onclick: () => deletePoint() }, 'Delete point'),
    el('button', { type: 'button', id: 'delete-strand', onclick: () => deleteStrand() }, 'Delete strand'),
    el('button', { type: 'button', id: 'zoom-in', onclick: () => zoomAt(canvas.width / 2, canvas.height / 2, 1.5) }, '+'),
    el('button', { type: 'button', id: 'zoom-out', onclick: () => zoomAt(canvas.width / 2, canvas.height / 2, 1 / 1.5) }, '−'),
    el('button', { type: 'button', id: 'zoom-fit', onclick: () => fit() }, 'Fit'),
    el('button', { type: 'button', id: 'load-auto', onclick: () => loadAuto() }, 'Load automatic strands'),
    el('button', { type: 'button', id: 'save-annotations', class: 'primary', onclick: () => save() }, 'Save'),
    el('button', { type: 'button', id: 'reconstruct-annotated', onclick: () => reconstruct() }, 'Reconstruct with these'),
  );
  main.append(el('h2', {}, `Annotate ${session}, station ${station}`), toolbar, el('div', { class: 'canvas-wrap' }, canvas), el('p', {}, info, ' ', saved));
  st = { session, station, canvas, info, saved, toolbar, tool: 'crop', scale: 1, ox: 0, oy: 0, drawing: null, selected: null, drag: null, dirty: false };
  say('loading the photo…');
  try {
    const image = new Image();
    const loaded = new Promise((ok, fail) => {
      image.onload = ok;
      image.onerror = () => fail(new Error('the photo did not decode'));
    });
    image.src = await imageUrl(`sessions/${encodeURIComponent(session)}/stations/${station}/dslr`);
    await loaded;
    st.image = image;
    st.width = image.naturalWidth;
    st.height = image.naturalHeight;
    st.doc = { format: FORMAT, version: 1, session, image_space: 'dslr', views: [] };
    try {
      st.doc = (await api(`annotations/${encodeURIComponent(session)}`)).annotations;
    } catch (e) {
      if (e.status !== 404) throw e;
    }
    const old = st.doc.views.find((v) => v.station === station);
    st.view = {
      station,
      image: `station-${station}/dslr.jpg`,
      width: st.width,
      height: st.height,
      crop_box: old && old.crop_box ? old.crop_box : null,
      strands: old ? old.strands.map((s) => ({ id: s.id, points: s.points })) : [],
    };
  } catch (e) {
    return say(`annotate: ${e.message}`, true);
  }
  canvas.addEventListener('mousedown', onDown);
  canvas.addEventListener('mousemove', onMove);
  window.addEventListener('mouseup', onUp);
  canvas.addEventListener('dblclick', () => st.tool === 'strand' && finishStrand());
  canvas.addEventListener('contextmenu', (e) => e.preventDefault());
  canvas.addEventListener('wheel', (e) => {
    e.preventDefault();
    zoomAt(e.offsetX, e.offsetY, Math.pow(1.2, -e.deltaY / 100));
  });
  window.addEventListener('keydown', onKey);
  setTool('crop');
  fit();
  canvas.dataset.ready = '1';
  canvas.dataset.width = String(st.width);
  canvas.dataset.height = String(st.height);
  say(`${st.width} x ${st.height} photo; drag a crop box, then draw strands root to tip`);
}

export function leave() {
  window.removeEventListener('mouseup', onUp);
  window.removeEventListener('keydown', onKey);
  if (st && st.image) URL.revokeObjectURL(st.image.src);
  st = null;
}
