// Jobs: calibration and reconstruction jobs with live progress, cancel, and their outputs.
import { api, el, fileLink, say } from './api.js';

const POLL_MS = 700;
let timer = null;
const filesShown = new Set();

function jobNode(j) {
  return el(
    'section',
    { class: 'card job', 'data-job': j.job_id },
    el('h3', {}, j.job_id, ' ', el('span', { class: 'state' })),
    el('progress', { max: 1, value: 0 }),
    el('span', { class: 'percent' }),
    el('p', { class: 'stage' }),
    el('p', { class: 'message muted' }),
    el('button', { type: 'button', class: 'cancel', onclick: () => cancel(j.job_id) }, 'Cancel'),
    el('ul', { class: 'files' }),
  );
}

async function cancel(id) {
  try {
    const r = await api(`jobs/${encodeURIComponent(id)}/cancel`, { method: 'POST' });
    say(`job ${id}: ${r.state}`);
  } catch (e) {
    say(`cancel ${id}: ${e.message}`, true);
  }
}

async function showFiles(node, j) {
  if (filesShown.has(j.job_id)) return;
  filesShown.add(j.job_id);
  try {
    const r = await api(`jobs/${encodeURIComponent(j.job_id)}`);
    const ul = node.querySelector('.files');
    const wanted = r.files.filter((f) => f.endsWith('.html') || f.includes('render'));
    for (const f of wanted.length ? wanted : r.files)
      ul.append(el('li', {}, el('a', { href: fileLink(`jobs/${encodeURIComponent(j.job_id)}/files/${f}`), target: '_blank' }, f)));
  } catch (e) {
    filesShown.delete(j.job_id);
  }
}

function update(node, j) {
  node.dataset.state = j.state;
  node.querySelector('.state').textContent = j.state;
  node.querySelector('.state').className = `state ${j.state}`;
  node.querySelector('progress').value = j.fraction;
  node.querySelector('.percent').textContent = ` ${(100 * j.fraction).toFixed(0)} %`;
  node.querySelector('.stage').textContent = j.stage;
  node.querySelector('.message').textContent = j.message;
  node.querySelector('.cancel').hidden = !(j.state === 'running' || j.state === 'queued');
  if (j.state === 'succeeded') showFiles(node, j);
}

async function poll(list) {
  try {
    const r = await api('jobs');
    for (const j of r.jobs) {
      let node = list.querySelector(`[data-job="${j.job_id}"]`);
      if (!node) {
        node = jobNode(j);
        list.prepend(node);
      }
      update(node, j);
    }
  } catch (e) {
    say(`jobs: ${e.message}`, true);
  }
}

async function startForm() {
  const session = el('select', { id: 'job-session' });
  const rig = el('input', { id: 'job-calibration', placeholder: 'newest rig' });
  const withAnn = el('input', { id: 'job-annotations', type: 'checkbox' });
  const calib = el('select', { id: 'job-calibration-sessions', multiple: true, size: 3 });
  const rigName = el('input', { id: 'job-rig-name', placeholder: 'rig-<UTC>' });
  try {
    const r = await api('sessions');
    for (const s of r.sessions) (s.calibration ? calib : session).append(el('option', { value: s.name }, s.name));
  } catch (e) {
    say(`sessions: ${e.message}`, true);
  }
  const recon = el(
    'form',
    { class: 'card', id: 'reconstruct-form' },
    el('h3', {}, 'Reconstruct'),
    el('label', {}, 'session ', session),
    el('label', {}, 'calibration ', rig),
    el('label', {}, withAnn, ' with annotations'),
    el('button', { type: 'submit' }, 'Start'),
  );
  recon.addEventListener('submit', async (e) => {
    e.preventDefault();
    try {
      const r = await api('reconstruct', { method: 'POST', body: { session: session.value, calibration: rig.value, annotations: withAnn.checked } });
      say(`job ${r.job_id} started`);
    } catch (err) {
      say(`reconstruct: ${err.message}`, true);
    }
  });
  const cal = el(
    'form',
    { class: 'card', id: 'calibrate-form' },
    el('h3', {}, 'Calibrate'),
    el('label', {}, 'sessions ', calib),
    el('label', {}, 'rig name ', rigName),
    el('button', { type: 'submit' }, 'Start'),
  );
  cal.addEventListener('submit', async (e) => {
    e.preventDefault();
    try {
      const sessions = [...calib.selectedOptions].map((o) => o.value);
      const r = await api('calibrate', { method: 'POST', body: { sessions, name: rigName.value } });
      say(`job ${r.job_id} started`);
    } catch (err) {
      say(`calibrate: ${err.message}`, true);
    }
  });
  return el('div', { class: 'grid forms' }, recon, cal);
}

export async function enter(main) {
  const list = el('div', { id: 'jobs' });
  main.append(el('h2', {}, 'Jobs'), list);
  const tick = async () => {
    await poll(list);
    timer = setTimeout(tick, POLL_MS);
  };
  tick();
  main.append(await startForm());
}

export function leave() {
  clearTimeout(timer);
  timer = null;
}
