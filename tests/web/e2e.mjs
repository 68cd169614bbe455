// End-to-end test of the web front-end: the real `gaitsynth serve` on a loopback port, Debian's
// Chromium driven by playwright-core. Run by tests/scripts/web.sh, which passes:
//   GAITSYNTH_BINARY   the gaitsynth executable
//   GAITSYNTH_SOURCE   the source tree (its web/ is served)
//   GAITSYNTH_WORK     a fresh temporary directory (data dir, browser profile, server log)
//   GAITSYNTH_ARTIFACTS where screenshots and the server log go when a step fails
//   CHROMIUM           the browser (default /usr/bin/chromium)
// This script owns the server's life (it restarts it once, to check that the history survives a
// restart and that the page says when the server is unreachable); it writes the server's pid to
// $GAITSYNTH_WORK/server.pid so web.sh can stop a leftover one.

import { spawn } from 'node:child_process';
import fs from 'node:fs';
import path from 'node:path';
import { setTimeout as sleep } from 'node:timers/promises';
import { chromium } from 'playwright-core';

const env = (k, d) => process.env[k] || d;
const BIN = env('GAITSYNTH_BINARY');
const SRC = env('GAITSYNTH_SOURCE');
const WORK = env('GAITSYNTH_WORK');
const ARTIFACTS = env('GAITSYNTH_ARTIFACTS', path.join(WORK || '.', 'artifacts'));
const CHROMIUM = env('CHROMIUM', '/usr/bin/chromium');
if (!BIN || !SRC || !WORK) {
  console.error('e2e.mjs: set GAITSYNTH_BINARY, GAITSYNTH_SOURCE and GAITSYNTH_WORK (tests/scripts/web.sh does)');
  process.exit(2);
}
const DATA = path.join(WORK, 'data');
const LOG = path.join(WORK, 'server.log');
const T0 = Date.now();
const since = () => `${((Date.now() - T0) / 1000).toFixed(1)} s`;
const log = (...a) => console.log(`[web ${since()}]`, ...a);

// --- the server ---------------------------------------------------------------------------------

let server = null;
let port = 0;

async function startServer(wantPort = 0) {
  const portFile = path.join(WORK, 'port');
  fs.rmSync(portFile, { force: true });
  const out = fs.openSync(LOG, 'a');
  const args = ['serve', '--host', '127.0.0.1', '--port', String(wantPort), '--port-file', portFile, '--data', DATA,
    '--web', path.join(SRC, 'web'), '--workers', '1', '--log-level', 'warn', '--shutdown', 'cancel'];
  const child = spawn(BIN, args, { stdio: ['ignore', out, out] });
  fs.closeSync(out);
  const exited = new Promise((resolve) => child.once('exit', (code, signal) => resolve({ code, signal })));
  child.exited = exited;
  fs.writeFileSync(path.join(WORK, 'server.pid'), String(child.pid));
  const deadline = Date.now() + 30000;
  while (Date.now() < deadline) {
    if (child.exitCode !== null) throw new Error(`gaitsynth serve exited with ${child.exitCode}; see ${LOG}`);
    if (fs.existsSync(portFile)) {
      const text = fs.readFileSync(portFile, 'utf8').trim();
      if (/^\d+$/.test(text)) {
        try {
          const res = await fetch(`http://127.0.0.1:${text}/healthz`);
          if (res.ok) {
            server = child;
            port = Number(text);
            return port;
          }
        } catch { /* not yet */ }
      }
    }
    await sleep(100);
  }
  child.kill('SIGKILL');
  throw new Error(`gaitsynth serve did not come up within 30 s; see ${LOG}`);
}

async function stopServer() {
  if (!server) return;
  const child = server;
  server = null;
  child.kill('SIGTERM');
  const done = await Promise.race([child.exited, sleep(15000).then(() => null)]);
  if (!done) {
    child.kill('SIGKILL');
    await child.exited;
    throw new Error('gaitsynth serve did not stop within 15 s of SIGTERM');
  }
  fs.rmSync(path.join(WORK, 'server.pid'), { force: true });
}

// --- steps --------------------------------------------------------------------------------------

const timings = [];
let page, browser, context;
const pageErrors = [];

async function step(name, fn) {
  const t = Date.now();
  try {
    await fn();
  } catch (e) {
    const slug = name.replace(/[^a-z0-9]+/gi, '-').toLowerCase();
    fs.mkdirSync(ARTIFACTS, { recursive: true });
    const shot = path.join(ARTIFACTS, `failed-${slug}.png`);
    try { if (page) await page.screenshot({ path: shot, fullPage: true }); } catch { /* page gone */ }
    try { if (page) fs.writeFileSync(path.join(ARTIFACTS, `failed-${slug}.html`), await page.content()); } catch { /* gone */ }
    throw new Error(`step "${name}" failed: ${e.message}\n  screenshot: ${shot}`, { cause: e });
  }
  const ms = Date.now() - t;
  timings.push([name, ms]);
  log(`ok   ${name} (${(ms / 1000).toFixed(2)} s)`);
}

function check(cond, message) {
  if (!cond) throw new Error(message);
}

// GAITSYNTH_WEB_SCREENSHOTS=DIR keeps a screenshot of each stage (for looking at the page).
const SHOTS = process.env.GAITSYNTH_WEB_SCREENSHOTS;
async function snap(name) {
  if (!SHOTS) return;
  fs.mkdirSync(SHOTS, { recursive: true });
  await page.screenshot({ path: path.join(SHOTS, `${name}.png`), fullPage: true });
  for (const panel of ['design', 'progress', 'result', 'sweep', 'history'])
    await page.locator(`.panel-${panel}`).screenshot({ path: path.join(SHOTS, `${name}-${panel}.png`) });
}

// true once the four plots show the gait in the result panel (their source names its job)
const plotsShown = () => page.evaluate(() => {
  const id = window.gaitsynth.state.shown && window.gaitsynth.state.shown.id;
  const imgs = [...document.querySelectorAll('#plots img')];
  return !!id && imgs.length === 4 && imgs.every((i) => !i.dataset.src && (i.getAttribute('src') || '').includes(id) && i.complete);
});
async function waitPlots(timeout = 30000) {
  const end = Date.now() + timeout;
  while (!(await plotsShown())) {
    if (Date.now() > end) throw new Error('the plots did not load');
    await sleep(25);
  }
}

const text = (sel) => page.locator(sel).innerText();
const canvasPixels = (sel) => page.$eval(sel, (c) => c.toDataURL('image/png'));

// Waits for the job to reach `status`; a job that ends in another state fails at once, naming it.
async function waitStatus(status, timeout = 30000) {
  await page.waitForFunction((s) => {
    const now = document.getElementById('job-status').dataset.status;
    return now === s || (['succeeded', 'failed', 'cancelled'].includes(now) && s !== 'running');
  }, status, { timeout });
  const reached = await page.evaluate(() => document.getElementById('job-status').dataset.status);
  if (reached !== status) throw new Error(`the job ended ${reached}, expected ${status}`);
}

async function apiJson(urlPath) {
  const res = await fetch(`http://127.0.0.1:${port}${urlPath}`);
  return res.json();
}

// --- the test -----------------------------------------------------------------------------------

async function main() {
  fs.mkdirSync(DATA, { recursive: true });
  await startServer(0);
  const base = () => `http://127.0.0.1:${port}/`;
  log(`server on ${base()}`);

  // a fresh profile directory (playwright takes it as the persistent context's userDataDir)
  context = await chromium.launchPersistentContext(path.join(WORK, 'chromium-profile'), {
    executablePath: CHROMIUM,
    headless: true,
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
      '--disable-background-networking', '--disable-component-update', '--disable-sync'],
    viewport: { width: 1280, height: 900 },
    acceptDownloads: true,
  });
  browser = context;
  page = context.pages()[0] || await context.newPage();
  page.setDefaultTimeout(20000);
  page.on('pageerror', (e) => pageErrors.push(String(e)));
  page.on('console', (m) => { if (m.type() === 'error' && !/Failed to load resource/.test(m.text())) pageErrors.push(m.text()); });

  await step('page loads with the robot from the server', async () => {
    await page.goto(base());
    await page.waitForSelector('#f-robot-links-torso-mass', { state: 'attached' });
    const robot = await apiJson('/v1/robots/rabbit');
    const mass = await page.inputValue('#f-robot-links-torso-mass');
    check(Number(mass) === robot.links.torso.mass, `torso mass field shows ${mass}, the server says ${robot.links.torso.mass}`);
    check(await page.inputValue('#f-limits-friction-coefficient') === '0.7', 'μ field does not show the default 0.7');
    check((await text('#server-status')).includes('ok'), 'the header does not report the server as ok');
  });

  await step('every control has a label and every action is a button', async () => {
    const unlabeled = await page.$$eval('input, select', (els) => els
      .filter((e) => e.type !== 'hidden' && !e.getAttribute('aria-label') && !(e.labels && e.labels.length))
      .map((e) => e.id || e.outerHTML.slice(0, 60)));
    check(unlabeled.length === 0, `controls without a label: ${unlabeled.join(', ')}`);
    const clickableDivs = await page.$$eval('div[onclick], span[onclick]', (els) => els.length);
    check(clickableDivs === 0, 'clickable divs/spans found');
    // keyboard: Tab from the top reaches the skip link, the speed controls and the Optimize button
    await page.focus('body');
    const seen = [];
    for (let i = 0; i < 40 && !seen.includes('submit'); i++) {
      await page.keyboard.press('Tab');
      seen.push(await page.evaluate(() => document.activeElement.id || document.activeElement.tagName));
    }
    check(seen.indexOf('speed-slider') >= 0 && seen.indexOf('speed') > seen.indexOf('speed-slider'),
      `focus order does not go slider → speed: ${seen.join(' ')}`);
    check(seen.includes('submit'), `Tab never reaches the Optimize button: ${seen.join(' ')}`);
  });

  await step('a bad value shows the server\'s message next to its field', async () => {
    await page.click('#robot-section > summary');
    await page.fill('#f-robot-links-torso-mass', '-5');
    await page.click('#submit');
    const err = page.locator('#f-robot-links-torso-mass-error');
    await err.waitFor({ state: 'visible' });
    const shown = await err.innerText();
    // the same request straight to the API: the message must be the server's own
    const res = await fetch(`http://127.0.0.1:${port}/v1/jobs`, { method: 'POST', headers: { 'Content-Type': 'application/json' },
      body: JSON.stringify({ speed: 0.3, coulomb_friction: true, robot: { links: { torso: { mass: -5 } } } }) });
    const problem = await res.json();
    check(res.status === 400 && problem.field === 'robot.links.torso.mass', `unexpected problem ${JSON.stringify(problem)}`);
    check(problem.detail.endsWith(shown.replace(/^⚠\s*/, '')), `shown "${shown}", server says "${problem.detail}"`);
    check(await page.getAttribute('#f-robot-links-torso-mass', 'aria-invalid') === 'true', 'the field is not marked invalid');
    check(await page.evaluate(() => document.activeElement.id) === 'f-robot-links-torso-mass', 'focus did not move to the bad field');
    check((await text('#form-error')).includes('must be'), 'the form summary does not carry the message');
    await page.click('#robot-reset');
    check(await page.inputValue('#f-robot-links-torso-mass') === '12', 'reset did not restore the default');
  });

  let firstJob;
  await step('submit a gait and watch its progress reach 100 %', async () => {
    await page.fill('#speed', '0.3');
    // record every status and percentage the page shows while the job runs
    await page.evaluate(() => {
      window.__seen = { status: [], percent: [] };
      const watch = (id, key) => new MutationObserver(() => {
        const v = id === 'job-status' ? document.getElementById(id).dataset.status : document.getElementById(id).textContent;
        if (window.__seen[key].at(-1) !== v) window.__seen[key].push(v);
      }).observe(document.getElementById(id), { attributes: true, childList: true, characterData: true, subtree: true });
      watch('job-status', 'status');
      watch('job-percent', 'percent');
    });
    await page.click('#submit');
    await page.waitForFunction(() => document.getElementById('job-status').dataset.status !== '');
    await waitStatus('succeeded', 60000);
    await page.waitForFunction(() => document.getElementById('job-percent').textContent === '100 %');
    check(await page.$eval('#job-progress', (p) => p.value) === 100, 'the progress bar is not full');
    firstJob = await page.evaluate(() => window.gaitsynth.state.focused);
    const job = await apiJson(`/v1/jobs/${firstJob}`);
    check(job.status === 'succeeded' && job.request.speed === 0.3, `job ${firstJob}: ${job.status}`);
    check((await text('#p-level')).includes('5'), 'the level of the last progress is not shown');
    const seen = await page.evaluate(() => window.__seen);
    check(seen.status.includes('running'), `the page never showed the job running: ${seen.status.join(' → ')}`);
    log(`     statuses ${seen.status.join(' → ')}; percentages ${seen.percent.join(' ')}`);
  });

  await step('the result summary and the constraint table', async () => {
    await page.waitForFunction(() => document.getElementById('walker-message').textContent === '');
    const result = await apiJson(`/v1/jobs/${firstJob}/result`);
    check((await text('#r-feasible')).startsWith(result.feasible ? 'yes' : 'no'), 'feasible does not match the result');
    check((await text('#r-step')).includes('m'), 'no step length');
    for (const id of ['#r-criterion', '#r-tss', '#r-tds']) check((await text(id)) !== '–', `${id} is empty`);
    const rows = await page.$$eval('#constraints tbody tr', (r) => r.length);
    check(rows === result.constraints.length, `constraint table has ${rows} rows, the result ${result.constraints.length}`);
  });

  await step('the animation canvas changes between frames (scrub, then play)', async () => {
    await page.waitForFunction(() => window.gaitsynth.walker.loaded);
    if (await page.getAttribute('#play', 'aria-pressed') === 'true') await page.click('#play');  // pause
    await page.focus('#scrub');
    await page.keyboard.press('Home');
    const a = await canvasPixels('#walker');
    await page.keyboard.press('PageUp');
    await page.keyboard.press('PageUp');
    const b = await canvasPixels('#walker');
    check(a !== b, 'the canvas is the same at two scrub positions');
    check(Number(await page.inputValue('#scrub')) > 0, 'the scrubber did not move');
    await page.keyboard.press('Home');
    await page.click('#play');
    check(await page.getAttribute('#play', 'aria-pressed') === 'true', 'Play did not start the animation');
    const c = await canvasPixels('#walker');
    await sleep(300);
    const d = await canvasPixels('#walker');
    check(c !== d, 'the canvas did not change while playing');
    check(Number(await page.inputValue('#scrub')) > 0, 'playing did not advance the time');
    await page.selectOption('#rate', '0.25');
    await page.click('#play');
    check(await page.getAttribute('#play', 'aria-pressed') === 'false', 'Pause did not stop the animation');
    const e1 = await canvasPixels('#walker');
    await sleep(200);
    check(e1 === await canvasPixels('#walker'), 'the canvas changes while paused');
  });

  await step('the four plots load', async () => {
    await waitPlots();
    const sizes = await page.$$eval('#plots img', (imgs) => imgs.map((i) => [i.dataset.plot, i.naturalWidth]));
    for (const [name, w] of sizes) check(w > 0, `plot ${name} did not load`);
    await snap('desktop-gait');
  });

  await step('downloads: result JSON, trajectory JSON and CSV, GIF', async () => {
    for (const kind of ['result', 'trajectory']) {
      const [dl] = await Promise.all([page.waitForEvent('download'), page.click(`#downloads a[data-download="${kind}"]`)]);
      const file = await dl.path();
      const doc = JSON.parse(fs.readFileSync(file, 'utf8'));
      check(doc.schema === `gaitsynth.${kind}/1`, `${kind} download has schema ${doc.schema}`);
      check(dl.suggestedFilename().endsWith('.json'), `${kind} download is named ${dl.suggestedFilename()}`);
    }
    const [csv] = await Promise.all([page.waitForEvent('download'), page.click('#downloads a[data-download="csv"]')]);
    const lines = fs.readFileSync(await csv.path(), 'utf8').trim().split('\n');
    // line 1: schema version and units (docs/api.md, Trajectory CSV); line 2: the column header
    check(lines[0].startsWith('# gaitsynth.trajectory/1 csv;'), `the CSV download starts with ${lines[0].slice(0, 40)}`);
    check(lines.length > 10 && lines[1].startsWith('t,support,'), 'the CSV download is not a table');
    const gifHref = await page.getAttribute('#downloads a[data-download="gif"]', 'href');
    check(!!gifHref, 'no GIF link');
    const gif = await fetch(`http://127.0.0.1:${port}${gifHref}`);
    const bytes = Buffer.from(await gif.arrayBuffer());
    check(gif.ok && bytes.subarray(0, 4).toString('latin1') === 'GIF8', `the GIF link answers ${gif.status} ${gif.headers.get('content-type')}`);
  });

  await step('the speed slider re-optimizes warm-started and the gait follows', async () => {
    await page.focus('#speed-slider');
    const t = Date.now();
    for (let i = 0; i < 5; i++) await page.keyboard.press('ArrowRight');  // 0.30 → 0.35
    await page.waitForFunction(() => document.getElementById('result-label').textContent.startsWith('0.35 m/s'), null, { timeout: 30000 });
    await page.waitForFunction(() => window.gaitsynth.walker.loaded && document.getElementById('walker-message').textContent === '');
    const gaitMs = Date.now() - t;
    await waitPlots();
    const plotsMs = Date.now() - t;
    const widths = await page.$$eval('#plots img', (imgs) => imgs.map((i) => i.naturalWidth));
    check(widths.every((w) => w > 0), `plots of the new gait did not load: ${widths}`);
    const id = await page.evaluate(() => window.gaitsynth.state.shown.id);
    const job = await apiJson(`/v1/jobs/${id}`);
    check(job.request.warm_start === firstJob, `the slider's job was warm-started from ${job.request.warm_start}, not ${firstJob}`);
    check(await page.inputValue('#speed') === '0.35', 'the speed field did not follow the slider');
    const ms = (a, b) => Date.parse(job[b]) - Date.parse(job[a]);
    const tl = await page.evaluate(() => window.gaitsynth.state.timeline);
    const t0 = tl.find((e) => e[1] === 'submit (slider)');
    if (t0) log(`     slider timeline (ms after its submission): ${tl.filter((e) => e[0] >= t0[0]).map((e) => `${e[1]} +${e[0] - t0[0]}`).join(', ')}`);
    log(`     slider: gait shown ${gaitMs} ms, plots ${plotsMs} ms after the last key press ` +
      `(queued ${ms('created_at', 'started_at')} ms, solved in ${ms('started_at', 'finished_at')} ms)`);
    timings.push(['  slider → gait (ms)', gaitMs], ['  slider → plots (ms)', plotsMs]);
  });

  await step('a cancel takes effect', async () => {
    await page.click('#solver-section > summary');
    // nine starts at 0.1 m/s (the slowest gait to optimize, seconds per start even on an idle
    // machine): far more work than the cancel needs, so the job cannot finish first
    await page.fill('#f-solver-multistart', '8');
    await page.fill('#speed', '0.1');
    await page.click('#submit');
    await waitStatus('running', 30000);
    const id = await page.evaluate(() => window.gaitsynth.state.focused);
    await page.waitForFunction(() => window.gaitsynth.progressChart.markers !== undefined &&
      window.gaitsynth.state.traces.get(window.gaitsynth.state.focused)?.criterion.length >= 2, null, { timeout: 20000 });
    await snap('desktop-running');
    const t = Date.now();
    await page.click('#cancel');
    await waitStatus('cancelled', 60000);
    const cancelMs = Date.now() - t;
    log(`     cancel took effect ${cancelMs} ms after the click`);
    timings.push(['  cancel → cancelled (ms)', cancelMs]);
    const job = await apiJson(`/v1/jobs/${id}`);
    check(job.status === 'cancelled', `the server says the job is ${job.status}`);
    check(await page.isDisabled('#cancel'), 'Cancel is still enabled after the job ended');
    await page.fill('#f-solver-multistart', '');
    await page.fill('#speed', '0.3');
  });

  await step('a speed sweep fills the chart; clicking a point opens its gait', async () => {
    await page.fill('#sweep-from', '0.2');
    await page.fill('#sweep-to', '0.4');
    await page.fill('#sweep-step', '0.1');
    await page.click('#sweep-submit');
    await page.waitForFunction(() => document.getElementById('sweep-status').textContent.startsWith('Sweep finished'), null, { timeout: 60000 });
    await page.waitForFunction(() => window.gaitsynth.sweepChart.markers.filter((k) => k.series === 1).length === 3);
    const rows = await page.$$eval('#sweep-table tbody tr', (r) => r.length);
    check(rows === 3, `sweep table has ${rows} rows`);
    const box = await page.locator('#sweep-chart').boundingBox();
    const m = await page.evaluate(() => {
      const k = window.gaitsynth.sweepChart.markers.find((q) => q.series === 1 && q.index === 2);
      return { x: k.px, y: k.py };
    });
    await page.mouse.click(box.x + m.x, box.y + m.y);
    await page.waitForFunction(() => document.getElementById('result-label').textContent.includes('point 3 of sweep'));
    await page.waitForFunction(() => window.gaitsynth.walker.loaded && document.getElementById('walker-message').textContent === '');
    check((await text('#result-label')).startsWith('0.4 m/s'), `opened ${await text('#result-label')}`);
    check(/#job=[0-9a-f]{32}&point=2$/.test(page.url()), `the address does not keep the point: ${page.url()}`);
  });

  let historyCount = 0;
  await step('the history survives a reload and reopens the gait', async () => {
    const listed = (await apiJson('/v1/jobs?page_size=100')).jobs.length;
    await page.reload();
    await page.waitForFunction((n) => document.querySelectorAll('#history li').length === Math.min(n, 20), listed);
    historyCount = await page.$$eval('#history li', (l) => l.length);
    await page.waitForFunction(() => document.getElementById('result-label').textContent.includes('point 3 of sweep'));
    check(historyCount >= 4, `only ${historyCount} jobs in the history`);
  });

  await step('server down: the page says so; back up: the history is still there', async () => {
    await stopServer();
    await page.click('#history-refresh');
    await page.waitForSelector('#offline-banner:not([hidden])');
    check((await text('#offline-banner')).includes('unreachable'), 'the banner does not say the server is unreachable');
    check((await text('#history-message')).includes('cannot be reached'), 'the history does not say why it failed');
    await snap('desktop-offline');
    await page.click('#submit');
    await page.waitForSelector('#form-error:not([hidden])');
    check((await text('#form-error')).includes('cannot be reached'), 'a submission while down does not explain itself');
    await startServer(port);
    await page.waitForFunction(() => document.getElementById('offline-banner').textContent.includes('restored'), null, { timeout: 15000 });
    await page.waitForFunction((n) => document.querySelectorAll('#history li').length >= n, historyCount, { timeout: 15000 });
    await page.reload();
    await page.waitForFunction((n) => document.querySelectorAll('#history li').length >= n, historyCount);
    // open the first gait from the history, by keyboard
    const open = page.locator(`#history li[data-id="${firstJob}"] button`, { hasText: 'Open' });
    await open.focus();
    await page.keyboard.press('Enter');
    await page.waitForFunction((id) => window.gaitsynth.state.shown && window.gaitsynth.state.shown.id === id, firstJob);
    await page.waitForFunction(() => document.getElementById('result-label').textContent.startsWith('0.3 m/s'));
  });

  await step('phone width: one column, nothing wider than the screen', async () => {
    await page.setViewportSize({ width: 390, height: 844 });
    await sleep(200);
    const overflow = await page.evaluate(() => document.documentElement.scrollWidth - window.innerWidth);
    check(overflow <= 1, `the page is ${overflow} px wider than a 390 px screen`);
    const x = await page.evaluate(() => [...document.querySelectorAll('.panel')].map((p) => Math.round(p.getBoundingClientRect().left)));
    check(new Set(x).size === 1, `panels are not in one column: ${x}`);
    await snap('phone');
    await page.setViewportSize({ width: 1280, height: 900 });
  });

  await step('no script errors', async () => {
    check(pageErrors.length === 0, `script errors: ${pageErrors.join(' | ')}`);
  });
}

let failed = false;
try {
  await main();
} catch (e) {
  failed = true;
  console.error(`[web ${since()}] FAIL ${e.message}`);
  if (e.cause && e.cause.stack) console.error(e.cause.stack.split('\n').slice(1, 4).join('\n'));
  if (pageErrors.length) console.error(`page errors: ${pageErrors.join(' | ')}`);
  try { fs.mkdirSync(ARTIFACTS, { recursive: true }); fs.copyFileSync(LOG, path.join(ARTIFACTS, 'server.log')); } catch { /* none */ }
} finally {
  try { if (browser) await browser.close(); } catch { /* gone */ }
  try { await stopServer(); } catch (e) { failed = true; console.error(String(e)); }
}
console.log(`[web ${since()}] ${failed ? 'FAILED' : 'passed'}; step timings:`);
for (const [name, ms] of timings) console.log(`  ${String(ms).padStart(6)} ms  ${name}`);
process.exit(failed ? 1 : 0);
