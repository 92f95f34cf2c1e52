// Capture: a hair or calibration capture with a label and a frame count; the result's skew table.
import { api, el, say } from './api.js';

export function enter(main) {
  const kind = el('select', { id: 'capture-kind' }, el('option', { value: 'hair' }, 'hair'), el('option', { value: 'calibration' }, 'calibration'));
  const label = el('input', { id: 'capture-label', required: true, pattern: '[\\w.\\-]+', placeholder: 'label' });
  const frames = el('input', { id: 'capture-frames', type: 'number', min: 1, max: 64, value: 8 });
  const dslr = el('input', { id: 'capture-dslr', type: 'checkbox', checked: true });
  const button = el('button', { id: 'capture-go', type: 'submit' }, 'Capture');
  const result = el('div', { id: 'capture-result' });
  const form = el(
    'form',
    { class: 'card', id: 'capture-form' },
    el('label', {}, 'kind ', kind),
    el('label', {}, 'label ', label),
    el('label', {}, 'depth frames ', frames),
    el('label', {}, dslr, ' DSLR stills'),
    button,
  );
  form.addEventListener('submit', async (e) => {
    e.preventDefault();
    button.disabled = true;
    say('capturing…');
    result.replaceChildren();
    try {
      const r = await api('capture', {
        method: 'POST',
        body: { kind: kind.value, label: label.value, frames: Number(frames.value), dslr: dslr.checked },
      });
      say(`captured ${r.name}${r.partial ? ' (partial)' : ''}`);
      result.append(
        el('p', { id: 'capture-session', 'data-session': r.name }, 'session ', el('a', { href: '#/sessions' }, r.name), r.partial ? ' (PARTIAL)' : ''),
        el('p', {}, `${(r.wire_bytes / 1e6).toFixed(1)} MB on the wire; on disk ${r.trigger_to_disk_s.toFixed(2)} s after the trigger`),
        el(
          'table',
          { class: 'list', id: 'skews' },
          el('tr', {}, el('th', {}, 'station'), el('th', {}, 'present'), el('th', {}, 'max skew ms'), el('th', {}, 'note')),
          r.skews.map((s) =>
            el('tr', { 'data-station': s.station }, el('td', {}, s.station), el('td', {}, s.present ? 'yes' : 'NO'), el('td', {}, s.max_skew_ms.toFixed(2)), el('td', {}, s.error)),
          ),
        ),
      );
    } catch (err) {
      say(`capture failed: ${err.message}`, true);
      result.append(el('p', { class: 'error' }, err.message));
    } finally {
      button.disabled = false;
    }
  });
  main.append(el('h2', {}, 'Capture'), form, result);
}
