// The console's shell: asks for the operator token once, then routes #/page to its module.
import { api, clearToken, el, say, setToken, token } from './api.js';
import * as stations from './stations.js';
import * as capture from './capture.js';
import * as sessions from './sessions.js';
import * as jobs from './jobs.js';
import * as annotate from './annotate.js';

const pages = { stations, capture, sessions, jobs, annotate };
let current = null;

function signIn(message = '') {
  document.getElementById('nav').hidden = true;
  const main = document.getElementById('main');
  const input = el('input', { id: 'token', type: 'password', autocomplete: 'off', size: 70, placeholder: 'console.token' });
  const form = el(
    'form',
    { id: 'sign-in', class: 'card' },
    el('h2', {}, 'Operator token'),
    el('p', {}, "The token is in the server's keys folder: console.token (hair-keys rig writes it)."),
    input,
    el('button', { type: 'submit' }, 'Open the console'),
    el('p', { class: 'error' }, message),
  );
  form.addEventListener('submit', async (e) => {
    e.preventDefault();
    setToken(input.value.trim());
    try {
      await api('stations');
      route();
    } catch (err) {
      clearToken();
      signIn(err.status === 401 ? 'The server refused this token.' : err.message);
    }
  });
  main.replaceChildren(form);
  input.focus();
}

function route() {
  if (!token()) return signIn();
  document.getElementById('nav').hidden = false;
  const [name, ...args] = (location.hash.replace(/^#\/?/, '') || 'stations').split('/');
  const page = pages[name] || stations;
  if (current && current.leave) current.leave();
  current = page;
  for (const a of document.querySelectorAll('#nav a')) a.classList.toggle('active', a.dataset.page === name);
  say('');
  const main = document.getElementById('main');
  main.replaceChildren();
  main.dataset.page = name;
  page.enter(main, args.map(decodeURIComponent));
}

window.addEventListener('hashchange', route);
window.addEventListener('hair-unauthorized', () => {
  clearToken();
  if (current && current.leave) current.leave();
  current = null;
  signIn('The server refused the token; give it again.');
});
document.getElementById('sign-out').addEventListener('click', () => {
  clearToken();
  if (current && current.leave) current.leave();
  current = null;
  signIn();
});
route();
