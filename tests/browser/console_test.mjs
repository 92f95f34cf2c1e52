// Browser test of hair-server's web console (issue 17): a real hair-server with four simulated
// hair-node stations on loopback, its console opened in Debian's chromium driven by
// playwright-core. It signs in with the operator token, sees the four stations stream with
// previews, captures a session and sees it listed, draws a crop box and a three-point strand on
// a DSLR photo and checks the file the server stored, moves, inserts and deletes points, starts a
// reconstruction with the annotations and sees its progress move, cancels it, and checks that the API refuses a request without the token. A
// screenshot of each page goes to the artifacts folder.
//
//   node tests/browser/console_test.mjs --build BUILD_DIR --artifacts DIR [--chromium /usr/bin/chromium]
import { spawn, spawnSync } from 'node:child_process';
import fs from 'node:fs';
import net from 'node:net';
import os from 'node:os';
import path from 'node:path';

let chromium;
try {
  ({ chromium } = await import('playwright-core'));
} catch (e) {
  console.error(`playwright-core is not installed (${e.message}); run: npm ci --prefix tests/browser (deploy/install-deps.sh does)`);
  process.exit(1);
}

const args = Object.fromEntries(
  process.argv
    .slice(2)
    .reduce((pairs, a, i, all) => (a.startsWith('--') ? [...pairs, [a.slice(2), all[i + 1]]] : pairs), []),
);
const build = path.resolve(args.build || 'build');
const artifacts = path.resolve(args.artifacts || path.join(build, 'tests/browser/artifacts'));
const chromiumPath = args.chromium || '/usr/bin/chromium';
const tool = (rel) => path.join(build, rel);

const started = Date.now();
const elapsed = () => `${((Date.now() - started) / 1000).toFixed(1)} s`;
const log = (...m) => console.log(`[${elapsed()}]`, ...m);
const failures = [];
function check(ok, what) {
  if (ok) log(`ok: ${what}`);
  else {
    log(`FAILED: ${what}`);
    failures.push(what);
  }
  return ok;
}
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
// Waits and timeouts stretched by HAIR_TEST_TIME_SCALE where the programs run slower (the
// sanitizer builds; tests/support/test_time.h is the C++ tests' side of it).
const timeScale = (() => {
  const v = process.env.HAIR_TEST_TIME_SCALE;
  if (v === undefined || v === '') return 1;
  const s = Number(v);
  if (!(s >= 1 && s <= 100)) {
    console.error(`HAIR_TEST_TIME_SCALE='${v}': expected a number from 1 to 100 (how many times slower the programs run)`);
    process.exit(2);
  }
  return s;
})();
const T = (ms) => Math.round(ms * timeScale);

// Ports 20000-32767 free now (below Linux's ephemeral range, like tests/support/free_port.h).
function portFree(port) {
  return new Promise((resolve) => {
    const s = net.createServer();
    s.once('error', () => resolve(false));
    s.listen(port, '127.0.0.1', () => s.close(() => resolve(true)));
  });
}
async function freePorts(count) {
  const span = 32767 - 20000 - count;
  const start = process.pid % span;
  for (let k = 0; k < span; ++k) {
    const base = 20000 + ((start + k * 7) % span);
    let all = true;
    for (let i = 0; i < count && all; ++i) all = await portFree(base + i);
    if (all) return base;
  }
  throw new Error('no free ports');
}

const children = [];
function startChild(name, exe, argv) {
  // A program that is not built is the test's failure, named, not a crash that leaves the
  // processes already started running.
  if (!fs.existsSync(exe)) throw new Error(`${exe} is not built (build every target: deploy/build.sh)`);
  const out = fs.openSync(path.join(artifacts, `${name}.log`), 'w');
  const child = spawn(exe, argv, { stdio: ['ignore', out, out] });
  child.name = name;
  child.on('error', (e) => failures.push(`${name} (${exe}): ${e.message}`));
  children.push(child);
  return child;
}
async function stopChildren() {
  for (const c of children) if (c.exitCode === null) c.kill('SIGTERM');
  const deadline = Date.now() + 5000;
  while (children.some((c) => c.exitCode === null && c.signalCode === null) && Date.now() < deadline) await sleep(100);
  for (const c of children) if (c.exitCode === null && c.signalCode === null) c.kill('SIGKILL');
}
function run(exe, argv) {
  const r = spawnSync(exe, argv, { encoding: 'utf8' });
  if (r.status !== 0) throw new Error(`${path.basename(exe)} ${argv.join(' ')} failed: ${r.stdout}${r.stderr}`);
  return r.stdout;
}

async function main() {
  fs.mkdirSync(artifacts, { recursive: true });
  for (const f of fs.readdirSync(artifacts)) fs.rmSync(path.join(artifacts, f), { recursive: true, force: true });
  const tmp = fs.mkdtempSync(path.join(os.tmpdir(), 'hair-web-'));
  const keys = path.join(tmp, 'keys');
  const sessions = path.join(tmp, 'sessions');
  const annotations = path.join(tmp, 'annotations');
  const calibrations = path.join(tmp, 'calibrations');
  run(tool('server/tools/hair-keys'), ['rig', '--out', keys, '--stations', '4', '--operators', '1']);
  const token = fs.readFileSync(path.join(keys, 'console.token'), 'utf8').trim();
  const base = await freePorts(3);
  const stations = `tcp://127.0.0.1:${base}`;
  const operators = `tcp://127.0.0.1:${base + 1}`;
  const url = `http://127.0.0.1:${base + 2}`;
  startChild('hair-server', tool('server/tools/hair-server'), [
    '--keys', keys, '--stations', stations, '--operators', operators, '--sessions', sessions,
    '--calibrations', calibrations, '--annotations', annotations, '--http', `127.0.0.1:${base + 2}`,
    '--reconstruct-args', '--quality preview --no-render', '--cancel-grace-s', '2',
    '--heartbeat-timeout-ms', String(T(4000)), '--capture-timeout-ms', String(T(90000)),
  ]);
  for (let s = 1; s <= 4; ++s)
    startChild(`hair-node-${s}`, tool('node/hair-node'), [
      '--station', String(s), '--server', stations, '--key', path.join(keys, `stations/station-${s}.key`),
      '--server-key', path.join(keys, 'server.pub'), '--camera', `hairsim://station/${s}?strands=300&fps=10`, '--preview-ms', '500',
    ]);
  log(`server ${url}, stations ${stations}, keys ${keys}`);
  let rigReady = null;

  const browser = await chromium.launch({ executablePath: chromiumPath, headless: true, args: ['--no-sandbox', '--disable-gpu'] });
  const page = await browser.newPage({ viewport: { width: 1400, height: 1000 } });
  page.setDefaultTimeout(T(30000));
  try {
    page.on('pageerror', (e) => log(`page error: ${e.message}`));
    page.on('console', (m) => m.type() === 'error' && log(`console: ${m.text()}`));
    const shot = async (name) => {
      const file = path.join(artifacts, `${name}.png`);
      await page.screenshot({ path: file, fullPage: true });
      log(`screenshot ${file}`);
    };

    // Wait for the console to answer, then: the API refuses requests without the right token.
    for (let i = 0; i < T(100); ++i) {
      try {
        if ((await fetch(`${url}/`)).ok) break;
      } catch {}
      await sleep(200);
    }
    const none = await fetch(`${url}/api/stations`);
    check(none.status === 401, `GET /api/stations without a token is refused (HTTP ${none.status})`);
    const wrong = await fetch(`${url}/api/sessions`, { headers: { Authorization: 'Bearer 0000000000000000000000000000' } });
    check(wrong.status === 401, `GET /api/sessions with a wrong token is refused (HTTP ${wrong.status})`);
    const noTokenCapture = await fetch(`${url}/api/capture`, { method: 'POST', body: '{"label":"x"}' });
    check(noTokenCapture.status === 401, `POST /api/capture without a token is refused (HTTP ${noTokenCapture.status})`);
    const right = await fetch(`${url}/api/stations`, { headers: { Authorization: `Bearer ${token}` } });
    check(right.status === 200, `GET /api/stations with the token answers (HTTP ${right.status})`);

    // Sign in: a wrong token is refused by the page too, the right one opens the console.
    await page.goto(url);
    await page.fill('#token', 'not-the-token-at-all');
    await page.click('#sign-in button');
    await page.waitForSelector('#sign-in .error:has-text("refused")');
    check(await page.isHidden('#nav'), 'the refused page shows no console, only the token form');
    await shot('sign-in-refused');
    await page.fill('#token', token);
    await page.click('#sign-in button');
    await page.waitForSelector('#nav:not([hidden])');

    // Stations: four streaming, each with a depth and an RGB preview shown.
    await page.waitForFunction(
      () =>
        document.querySelectorAll('.station .state.streaming').length === 4 &&
        document.querySelectorAll('.station img.preview[data-loaded]').length === 8,
      null,
      { timeout: T(60000), polling: 250 },
    );
    const stationRows = await page.$$eval('.station', (ns) =>
      ns.map((n) => ({ id: n.dataset.station, fps: n.querySelector('[data-field="fps"]').textContent, w: n.querySelector('img.preview').naturalWidth })),
    );
    check(stationRows.length === 4 && stationRows.every((s) => s.w > 0), `four stations stream with previews: ${JSON.stringify(stationRows)}`);
    await shot('stations');

    // Capture: a hair session with DSLR stills; its skew table, then the session listed.
    await page.click('#nav a[data-page="capture"]');
    await page.fill('#capture-label', 'web-test');
    await page.fill('#capture-frames', '2');
    await page.click('#capture-go');
    await page.waitForSelector('#capture-session', { timeout: T(120000) });
    const session = await page.getAttribute('#capture-session', 'data-session');
    const skews = await page.$$eval('#skews tr[data-station]', (rs) => rs.map((r) => r.children[1].textContent));
    check(skews.length === 4 && skews.every((p) => p === 'yes'), `capture ${session}: four stations present (${skews.join(',')})`);
    await shot('capture');
    // The rig the simulated stations stand in, for the reconstruct job: the simulator's true rig
    // (hair-sim writes it with its truth), made now that the stations' DSLRs have rendered.
    const sim = startChild('hair-sim', tool('server/tools/hair-sim'), ['--out', path.join(tmp, 'sim'), '--strands', '20', '--no-dslr', '--no-contact-sheet', '--threads', '1']);
    rigReady = new Promise((resolve) => sim.on('exit', (code) => resolve(code)));
    await page.click('#nav a[data-page="sessions"]');
    await page.waitForFunction(
      (name) => {
        const s = document.querySelector(`.session[data-session="${name}"]`);
        return s && s.querySelectorAll('.thumb img[data-loaded]').length === 8;
      },
      session,
      { timeout: T(20000) },
    );
    check(true, `session ${session} listed on the Sessions page with its 8 thumbnails`);
    await shot('sessions');

    // Annotate station 1's DSLR photo: a crop box and one strand of three points, saved.
    await page.click(`.session[data-session="${session}"] .thumb[data-station="1"] a.annotate`);
    await page.waitForSelector('#annotate-canvas[data-ready]', { timeout: T(30000) });
    const canvas = await page.$('#annotate-canvas');
    const box = await canvas.boundingBox();
    const at = (x, y) => [box.x + x, box.y + y];
    await page.click('[data-tool="crop"]');
    await page.mouse.move(...at(350, 120));
    await page.mouse.down();
    await page.mouse.move(...at(500, 300), { steps: 5 });
    await page.mouse.move(...at(650, 520), { steps: 5 });
    await page.mouse.up();
    await page.click('[data-tool="strand"]');
    for (const [x, y] of [[480, 200], [500, 300], [540, 420]]) await page.mouse.click(...at(x, y));
    await page.click('#finish-strand');
    await page.click('#save-annotations');
    await page.waitForSelector('#annotate-saved[data-path]', { timeout: T(10000) });
    const stored = await page.getAttribute('#annotate-saved', 'data-path');
    await shot('annotate');
    check(stored === path.join(annotations, `${session}.json`), `annotations stored beside the session store: ${stored}`);
    const doc = JSON.parse(fs.readFileSync(stored, 'utf8'));
    const view = doc.views && doc.views[0];
    check(doc.format === 'hair-rig strand annotations' && doc.version === 1 && doc.session === session, 'the stored file is a v1 annotation file of the session');
    check(view && view.station === 1 && view.image === 'station-1/dslr.jpg' && view.width === 4752 && view.height === 3168, `its view is station 1's full-resolution photo: ${JSON.stringify(view && { ...view, strands: undefined })}`);
    const crop = view && view.crop_box;
    check(Array.isArray(crop) && crop.length === 4 && crop[2] > 500 && crop[3] > 500 && crop[0] + crop[2] <= 4752 && crop[1] + crop[3] <= 3168, `crop box ${JSON.stringify(crop)}`);
    const strand = view && view.strands.length === 1 && view.strands[0];
    const pts = strand ? strand.points : [];
    check(pts.length === 3, `one strand of three points: ${JSON.stringify(pts)}`);
    check(
      pts.length === 3 && pts[0][1] < pts[1][1] && pts[1][1] < pts[2][1] && pts.every((p) => p[0] >= crop[0] && p[0] <= crop[0] + crop[2] && p[1] >= crop[1] && p[1] <= crop[1] + crop[3]),
      'its points run root to tip in the order drawn, inside the crop box',
    );
    check(!fs.readdirSync(path.join(sessions, session)).some((f) => f.includes('annot')), 'nothing was written into the session folder');
    const verify = spawnSync(tool('server/tools/hair-session'), ['verify', path.join(sessions, session)], { encoding: 'utf8' });
    check(verify.status === 0, `the session still verifies against its manifest (hair-session verify: ${verify.status})`);
    const bad = await fetch(`${url}/api/annotations/${session}`, {
      method: 'PUT',
      headers: { Authorization: `Bearer ${token}` },
      body: JSON.stringify({ ...doc, views: [{ ...view, strands: [{ id: 0, points: [[10, 10]] }] }] }),
    });
    const badReply = await bad.json();
    check(bad.status === 400 && /at least 2/.test(badReply.error), `a one-point strand is refused by the pipeline's reader: ${bad.status} ${badReply.error}`);
    check(JSON.parse(fs.readFileSync(stored, 'utf8')).views[0].strands[0].points.length === 3, 'and the stored file is unchanged');

    // Edit: select the middle point and drag it, insert a point after it, delete the tip, save.
    await page.click('[data-tool="edit"]');
    await page.mouse.move(...at(500, 300));
    await page.mouse.down();
    await page.mouse.move(...at(520, 310), { steps: 4 });
    await page.mouse.up();
    await page.click('#insert-point');
    await page.mouse.click(...at(540, 420));
    await page.click('#delete-point');
    await page.$eval('#annotate-saved', (n) => n.removeAttribute('data-path'));
    await page.click('#save-annotations');
    await page.waitForSelector('#annotate-saved[data-path]', { timeout: T(10000) });
    const edited = JSON.parse(fs.readFileSync(stored, 'utf8')).views[0].strands[0].points;
    const moved = edited[1];
    check(
      edited.length === 3 && moved[0] > pts[1][0] + 50 && Math.abs(edited[0][0] - pts[0][0]) < 1e-6 && edited[2][1] < pts[2][1],
      `moved the middle point, inserted one after it and deleted the tip: ${JSON.stringify(edited)}`,
    );

    // Jobs: reconstruct with these annotations from the tool; its progress moves; cancel it.
    check((await rigReady) === 0, 'hair-sim wrote the true rig for the reconstruct job');
    fs.mkdirSync(calibrations, { recursive: true });
    fs.copyFileSync(path.join(tmp, 'sim/truth/rig.yaml'), path.join(calibrations, 'rig-test.yaml'));
    await page.click('#reconstruct-annotated');
    await page.waitForSelector('.job[data-state="running"]', { timeout: T(20000) });
    const seen = async () => page.$eval('.job', (n) => `${n.querySelector('progress').value.toFixed(3)} ${n.querySelector('.stage').textContent}`);
    const first = await seen();
    await page.waitForFunction(
      (f) => {
        const n = document.querySelector('.job');
        return `${n.querySelector('progress').value.toFixed(3)} ${n.querySelector('.stage').textContent}` !== f || n.dataset.state !== 'running';
      },
      first,
      { timeout: T(60000), polling: 100 },
    );
    const movedTo = await seen();
    const stateNow = await page.getAttribute('.job', 'data-state');
    check(stateNow === 'running' && movedTo !== first, `the job's progress moved: '${first}' -> '${movedTo}' (${stateNow})`);
    check(
      /reconstructing \S+ with \S+rig-test.yaml and the operator's annotations/.test(fs.readFileSync(path.join(artifacts, 'hair-server.log'), 'utf8')),
      'the job runs hair-reconstruct with the saved annotations',
    );
    await shot('jobs');
    await page.click('.job button.cancel');
    await page.waitForSelector('.job[data-state="cancelled"]', { timeout: T(30000) });
    check(true, 'the job was cancelled from the page');
    await shot('jobs-cancelled');
  } catch (e) {
    const status = await page.textContent('#status').catch(() => '');
    log(`the page's status line: ${status}`);
    await page.screenshot({ path: path.join(artifacts, 'failure.png'), fullPage: true }).catch(() => {});
    throw e;
  } finally {
    await browser.close();
  }
  fs.rmSync(tmp, { recursive: true, force: true });
}

try {
  await main();
} catch (e) {
  failures.push(String(e && e.stack ? e.stack : e));
  log(`FAILED: ${e && e.stack ? e.stack : e}`);
} finally {
  await stopChildren();
}
log(failures.length ? `${failures.length} check(s) failed; logs and screenshots in ${artifacts}` : `all checks passed; screenshots in ${artifacts}`);
process.exit(failures.length ? 1 : 0);
