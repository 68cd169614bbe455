// End-to-end test of the web front-end: the real `gaitsynth serve` on a loopback port, Debian's
// Chromium driven by playwright-core. Run by tests/scripts/web.sh, which passes:
//   GAITSYNTH_BINARY   the gaitsynth executable
//   GAITSYNTH_SOURCE   the source tree (its web/ is served)
//   GAITSYNTH_WORK     a fresh temporary directory (data dir, browser profile, server log)
//   GAITSYNTH_ARTIFACTS where screenshots and the server log go when a step fails
//   CHROMIUM           the browser (default /usr/bin/chromium)
// GAITSYNTH_WEB_KEEP_GOING=1 runs every step even after one fails (to list what fails, e.g.
// against an older web/ given as GAITSYNTH_SOURCE); the run still fails.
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

const KEEP_GOING = process.env.GAITSYNTH_WEB_KEEP_GOING === '1';
const failures = [];
async function step(name, fn) {
  const t = Date.now();
  try {
    await fn();
  } catch (e) {
    if (KEEP_GOING) {
      failures.push(name);
      log(`FAIL ${name}: ${e.message.split('\n')[0]}`);
      // a modal left open would fail every later step
      try { await page.evaluate(() => document.querySelectorAll('dialog[open]').forEach((d) => d.close())); } catch { /* gone */ }
      return;
    }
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

// true once the plots (four in the grid, the δ plot in the joint-angle section) show the gait in
// the result panel (their source names its job)
const PLOT_NAMES = ['torque-time', 'torque-velocity', 'normal-forces', 'alpha', 'joints'];
const plotsShown = () => page.evaluate((n) => {
  const id = window.gaitsynth.gait.shown && window.gaitsynth.gait.shown.id;
  const imgs = [...document.querySelectorAll('#plots img, #delta-figure img')];
  return !!id && imgs.length === n && imgs.every((i) => (i.getAttribute('src') || '').includes(id) && i.complete && i.naturalWidth > 0);
}, PLOT_NAMES.length);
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
    viewport: { width: 1400, height: 1000 },
    acceptDownloads: true,
  });
  browser = context;
  page = context.pages()[0] || await context.newPage();
  page.setDefaultTimeout(20000);
  page.on('pageerror', (e) => pageErrors.push(String(e)));
  page.on('console', (m) => { if (m.type() === 'error' && !/Failed to load resource/.test(m.text())) pageErrors.push(m.text()); });
  // The previous front-end (one global `state`) under this one's names, so that the same test run
  // against it (GAITSYNTH_WEB_KEEP_GOING=1, GAITSYNTH_SOURCE=<older tree>) fails on the bugs and not
  // on the renaming. Inert for this front-end.
  await page.addInitScript(() => {
    let g;
    Object.defineProperty(window, 'gaitsynth', { configurable: true, get: () => g, set: (v) => {
      g = v;
      if (v && v.state && !v.gait) {
        const s = v.state;
        v.gait = { get shown() { return s.shown; } };
        v.progress = { get focused() { return s.focused; }, traces: s.traces };
        v.store = { timeline: s.timeline };
      }
    } });
  });
  // every text with an underscore drawn on a canvas, to check that no symbol shows one ("C_Γ")
  await page.addInitScript(() => {
    window.__canvasTexts = new Set();
    const fill = CanvasRenderingContext2D.prototype.fillText;
    CanvasRenderingContext2D.prototype.fillText = function (text, ...rest) {
      if (String(text).includes('_') && window.__canvasTexts.size < 100) window.__canvasTexts.add(String(text));
      return fill.call(this, text, ...rest);
    };
  });

  await step('page loads with the robot from the server', async () => {
    await page.goto(base());
    await page.waitForSelector('#f-robot-links-torso-mass', { state: 'attached' });
    await page.waitForSelector('#f-limits-friction-coefficient', { state: 'attached' });
    const robot = await apiJson('/v1/robots/rabbit');
    const mass = await page.inputValue('#f-robot-links-torso-mass');
    check(Number(mass) === robot.links.torso.mass, `torso mass field shows ${mass}, the server says ${robot.links.torso.mass}`);
    check(await page.inputValue('#f-limits-friction-coefficient') === '0.7', 'μ field does not show the default 0.7');
    check((await text('#server-status')).includes('ok'), 'the header does not report the server as ok');
  });

  await step('before the first run the gait column explains the page in plain words', async () => {
    check(await page.isVisible('#result-empty'), 'the empty gait column is not shown');
    const intro = (await text('#result-empty')).trim();
    const sentences = intro.split(/(?<=\.)\s+/).filter(Boolean);
    check(sentences.length === 2, `the introduction has ${sentences.length} sentences: "${intro}"`);
    check(await page.isVisible('#result-empty svg'), 'the introduction does not show the robot');
    const body = await page.evaluate(() => document.body.innerText);
    for (const jargon of ['SPEC', 'level 5 of 5'])
      check(!body.includes(jargon), `the page says "${jargon}"`);
  });

  await step('the form is built from GET /v1/limits', async () => {
    const res = await fetch(`http://127.0.0.1:${port}/v1/limits`);
    check(res.ok, `GET /v1/limits answers ${res.status}`);
    const limits = await res.json();
    check(await page.getAttribute('#speed', 'max') === String(limits.speed.max), 'the speed field does not take its maximum from the server');
    check(await page.getAttribute('#speed-slider', 'max') === String(limits.speed.max), 'the slider does not reach the server\'s largest speed');
    check(await page.getAttribute('#f-solver-multistart', 'max') === String(limits.solver.multistart.max), 'random starts are not capped as the server caps them');
    const mu = limits.fields.find((f) => f.document === 'limits' && f.path === 'friction_coefficient');
    check(Number(await page.inputValue('#f-limits-friction-coefficient')) === mu.default, 'μ does not show the server\'s default');
    const robotInputs = await page.$$eval('#robot-fields input', (i) => i.length);
    check(robotInputs === limits.fields.filter((f) => f.document === 'robot').length, `${robotInputs} robot inputs for the server's fields`);
    // a server with other limits gets another form
    const other = structuredClone(limits);
    other.speed.max = 1.5;
    other.solver.multistart.max = 3;
    other.fields.find((f) => f.document === 'limits' && f.path === 'friction_coefficient').default = 0.55;
    await page.route('**/v1/limits', (r) => r.fulfill({ contentType: 'application/json', body: JSON.stringify(other) }));
    await page.reload();
    await page.waitForFunction(() => document.getElementById('f-solver-multistart').max === '3');
    check(await page.getAttribute('#speed-slider', 'max') === '1.5', 'the slider ignores the served speed range');
    check(await page.inputValue('#f-limits-friction-coefficient') === '0.55', 'the limits form ignores the served default');
    await page.unroute('**/v1/limits');
    await page.reload();
    await page.waitForFunction((m) => document.getElementById('f-solver-multistart').max === String(m), limits.solver.multistart.max);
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

  await step('a fixed value clears its error, the summary box and the section note', async () => {
    await page.fill('#f-robot-links-torso-length', '-1');
    await page.click('#submit');
    await page.locator('#f-robot-links-torso-length-error').waitFor({ state: 'visible' });
    check(!(await page.isHidden('#form-error')), 'no summary box');
    await page.fill('#f-robot-links-torso-length', '0.625');
    await page.keyboard.press('Tab');
    check(await page.isHidden('#f-robot-links-torso-length-error'), 'the error stays after the value was fixed');
    check(await page.getAttribute('#f-robot-links-torso-length', 'aria-invalid') === null, 'the field stays marked invalid');
    check(await page.isHidden('#form-error'), 'the summary box stays after the value was fixed');
    check((await text('#robot-note')).trim() === 'RABBIT defaults', `the robot section says "${await text('#robot-note')}"`);
    // the sweep form: a zero step marks Step (not From), and fixing it clears the box
    await page.fill('#sweep-step', '0');
    await page.click('#sweep-submit');
    await page.waitForSelector('#sweep-form-error:not([hidden])');
    check(await page.getAttribute('#sweep-step', 'aria-invalid') === 'true', 'Step = 0 does not mark Step');
    check(await page.getAttribute('#sweep-from', 'aria-invalid') === null, 'Step = 0 marks From');
    check(await page.evaluate(() => document.activeElement.id) === 'sweep-step', 'focus did not go to Step');
    await page.fill('#sweep-step', '0.1');
    check(await page.isHidden('#sweep-form-error'), 'the sweep\'s box stays after Step was fixed');
    check(await page.getAttribute('#sweep-step', 'aria-invalid') === null, 'Step stays marked invalid');
  });

  let firstJob;
  await step('submit a gait and watch its progress reach 100 %', async () => {
    await page.fill('#speed', '0.3');
    // A plain gait at 0.3 m/s is solved in tens of milliseconds, before the page's event stream
    // opens (the page then rightly shows queued → succeeded). Four random starts make it run for
    // about a second, so there is a "running" to see; the field is emptied again afterwards.
    await page.click('#solver-section > summary');
    await page.fill('#f-solver-multistart', '4');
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
    firstJob = await page.evaluate(() => window.gaitsynth.progress.focused);
    const job = await apiJson(`/v1/jobs/${firstJob}`);
    check(job.status === 'succeeded' && job.request.speed === 0.3, `job ${firstJob}: ${job.status}`);
    check((await text('#p-level')).includes('5 of 5: every limit'), `the stage reads "${await text('#p-level')}"`);
    check(await page.isHidden('#cancel'), 'a Cancel button stays on the succeeded job');
    const seen = await page.evaluate(() => window.__seen);
    check(seen.status.includes('running'), `the page never showed the job running: ${seen.status.join(' → ')}`);
    log(`     statuses ${seen.status.join(' → ')}; percentages ${seen.percent.join(' ')}`);
    await page.fill('#f-solver-multistart', '');
    await page.click('#solver-section > summary');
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

  await step('plots: at the displayed size × devicePixelRatio, torque-time among them, full size on click, a PNG link each', async () => {
    await waitPlots();
    const sizes = await page.$$eval('#plots img', (imgs) => imgs.map((i) => ({
      name: i.dataset.plot, w: i.naturalWidth, h: i.naturalHeight, css: i.closest('.plot-open').clientWidth, dpr: window.devicePixelRatio })));
    check(sizes.map((x) => x.name).join(',') === 'torque-time,torque-velocity,normal-forces,alpha', `plots: ${sizes.map((x) => x.name)}`);
    for (const x of sizes) {
      check(Math.abs(x.w - Math.round(x.css * x.dpr)) <= 1, `plot ${x.name} is ${x.w} px wide for ${x.css} CSS px × ${x.dpr}`);
      check(Math.abs(x.h - Math.round((x.w * 3) / 4)) <= 1, `plot ${x.name} is ${x.w}×${x.h}`);
    }
    const links = await page.$$eval('#plots [data-plot-download]', (a) => a.map((x) => x.getAttribute('href')));
    check(links.length === 4 && links.every((h, i) => h.includes(`/plots/${sizes[i].name}.png`) && /width=\d{3,}/.test(h)), `plot links: ${links}`);
    const png = await fetch(`http://127.0.0.1:${port}${links[0]}`);
    check(png.ok && png.headers.get('content-type') === 'image/png', `the torque-time link answers ${png.status}`);
    await page.click('#plots figure[data-figure="torque-time"] .plot-open');
    await page.waitForFunction(() => document.getElementById('plot-dialog').open && document.getElementById('plot-dialog-img').complete &&
      document.getElementById('plot-dialog-img').naturalWidth > 0);
    const full = await page.$eval('#plot-dialog-img', (i) => i.naturalWidth);
    check(full > sizes[0].w * 1.2, `the full-size plot is ${full} px wide, the figure ${sizes[0].w}`);
    await snap('desktop-plot-dialog');
    await page.keyboard.press('Escape');
    check(!(await page.evaluate(() => document.getElementById('plot-dialog').open)), 'Escape does not close the full-size plot');
    await snap('desktop-gait');
  });

  await step('joint angles per leg are the default view and continuous; δ1–δ4 second with the note', async () => {
    check(await page.isChecked('input[name="joint-view"][value="leg"]'), 'the per-leg view is not the default');
    check(await page.isVisible('#joint-chart') && await page.isHidden('#joint-delta-view'), 'the per-leg chart is not what shows');
    const jumps = await page.evaluate(() => {
      const c = window.gaitsynth.gait.current.trajectory.samples;
      const model = window.gaitsynth.gait.jointChart.model;
      const worst = (f) => Math.max(...c.slice(1).map((s, i) => Math.abs(f(s) - f(c[i]))));
      return {
        points: model.panels.flatMap((p) => p.series.map((s) => s.points.length)),
        samples: c.length,
        leg: Math.max(...['a_hip', 'a_knee', 'b_hip', 'b_knee'].map((k) => worst((s) => s.joint_angles[k]))),
        delta: Math.max(...[1, 2, 3, 4].map((j) => worst((s) => s.q[j]))),
      };
    });
    check(jumps.points.length === 4 && jumps.points.every((n) => n === jumps.samples), `joint chart series ${jumps.points} for ${jumps.samples} samples`);
    check(jumps.leg < 0.1, `a per-leg joint angle jumps by ${jumps.leg} rad between samples`);
    check(jumps.delta > 0.3, `δ does not jump at the leg swap (${jumps.delta} rad): the test's premise`);
    await page.check('input[name="joint-view"][value="delta"]');
    check(await page.isVisible('#delta-figure img') && await page.isHidden('#joint-leg-view'), 'the δ view does not show the δ plot');
    check((await text('#delta-note')).includes('swap'), 'no note on why δ jumps');
    await page.check('input[name="joint-view"][value="leg"]');
    check((await text('#jumps-note')).includes('acceleration'), 'no note on why forces and torques jump');
  });

  await step('the 18 parameters with names and units', async () => {
    const result = await apiJson(`/v1/jobs/${firstJob}/result`);
    const rows = await page.$$eval('#parameters tbody tr', (r) => r.map((x) => ({ key: x.dataset.parameter,
      cells: [...x.cells].map((c) => c.textContent.trim()) })));
    check(rows.length === 18, `${rows.length} parameter rows`);
    check(new Set(rows.map((r) => r.key)).size === 18 && rows.every((r) => r.key in result.parameters), 'the rows are not the result\'s 18 parameters');
    for (const r of rows) {
      check(r.cells[1].length > 5 && r.cells[3].length > 0, `parameter ${r.key} has no meaning or unit: ${r.cells}`);
      const shown = Number(r.cells[2].replace('−', '-'));
      const v = result.parameters[r.key];
      check(Math.abs(shown - v) <= 1e-4 * Math.max(1, Math.abs(v)), `${r.key} shows ${r.cells[2]}, the result ${v}`);
    }
  });

  await step('the live canvas shows the swing-foot path, the CoM projection and a reaction scale', async () => {
    await page.focus('#scrub');
    await page.keyboard.press('Home');
    await page.keyboard.press('PageUp');  // into the first single support
    await page.check('#show-forces');
    const m = await page.evaluate(() => {
      const w = window.gaitsynth.walker;
      const c = document.getElementById('walker');
      const ctx = c.getContext('2d');
      const dpr = window.devicePixelRatio || 1;
      const px = (p) => Array.from(ctx.getImageData(Math.round(p[0] * dpr), Math.round(p[1] * dpr), 1, 1).data);
      return { marks: w.marks, com: px(w.marks.comGround), scale: w.forceScale };
    });
    check(m.marks.swingPathPoints > 10, `the swing-foot path has ${m.marks.swingPathPoints} points`);
    check(m.com[0] > 150 && m.com[1] < 90 && m.com[2] < 90, `no CoM marker on the ground under the CoM: ${m.com}`);
    check(m.scale && m.scale.newtons > 0 && m.scale.px > 10, `no reaction scale: ${JSON.stringify(m.scale)}`);
    await page.uncheck('#show-forces');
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

  await step('Simulate: a bad half-step count is named; the gait walks in MuJoCo, a hard push makes it fall; the verdict in one line, both walks and both plots load', async () => {
    check(!(await page.isDisabled('#sim-submit')), 'Simulate is disabled on a single-speed gait');
    // the server's limit, named by the server
    await page.fill('#sim-half-steps', '500');
    await page.click('#sim-submit');
    await page.waitForFunction(() => !document.getElementById('sim-error').hidden);
    check((await text('#sim-error')).startsWith('half_steps:'), `the error reads "${await text('#sim-error')}"`);
    const imagesOf = (id) => page.evaluate((sim) => ['sim-planned', 'sim-simulated', 'sim-tracking', 'sim-limit-cycle'].map((i) => {
      const img = document.getElementById(i);
      return { id: i, src: img.getAttribute('src') || '', ok: img.complete && img.naturalWidth > 0, sim };
    }), id);
    const simulate = async (halfSteps, impulse, time) => {
      await page.fill('#sim-half-steps', String(halfSteps));
      await page.fill('#sim-push-impulse', String(impulse));
      await page.fill('#sim-push-time', String(time));
      await page.fill('#sim-mass-error', '0');
      await page.click('#sim-submit');
      await page.waitForFunction(() => /^(walks|falls) /.test(document.getElementById('sim-verdict').textContent), null, { timeout: 90000 });
      const id = await page.evaluate(() => window.gaitsynth.simulate.job.id);
      const job = await apiJson(`/v1/jobs/${id}`);
      check(job.kind === 'simulation' && job.request.source_job === firstJob && job.request.half_steps === halfSteps,
        `the simulation job ${JSON.stringify(job.request)}`);
      const verdict = await text('#sim-verdict');
      check(verdict === job.result_summary.verdict, `the page says "${verdict}", the job "${job.result_summary.verdict}"`);
      // both walks side by side and the two plots, loaded (the simulated ones are this job's)
      const end = Date.now() + 60000;
      let imgs = await imagesOf(id);
      while (!imgs.every((i) => i.ok)) {
        if (Date.now() > end) throw new Error(`images did not load: ${JSON.stringify(imgs)}`);
        await sleep(50);
        imgs = await imagesOf(id);
      }
      check(imgs[0].src.includes(firstJob) && imgs.slice(1).every((i) => i.src.includes(id)), `image sources ${JSON.stringify(imgs)}`);
      return { verdict, job };
    };
    const walk = await simulate(6, 0, 2);
    check(/^walks 6 half steps at 0\.\d+ m\/s$/.test(walk.verdict), `the walk's verdict reads "${walk.verdict}"`);
    check(walk.job.result_summary.walked === true, 'the summary says it did not walk');
    const push = await simulate(8, 80, 1.2);
    check(/^falls at \d+\.\d+ s: \S.+/.test(push.verdict), `the pushed walk's verdict reads "${push.verdict}"`);
    check(push.job.request.push.impulse === 80 && push.job.request.push.time === 1.2, 'the push is not in the request');
    log(`     "${walk.verdict}"; "${push.verdict}"`);
  });

  await step('the speed slider re-optimizes warm-started and the gait follows', async () => {
    // whenever the summary changes, the animation and the plots show the same gait already
    await page.evaluate(() => {
      window.__mismatch = [];
      new MutationObserver(() => {
        const label = document.getElementById('result-label').textContent;
        const g = window.gaitsynth.gait, w = window.gaitsynth.walker;
        const speed = Number(label.split(' ')[0]);
        const id = g.shown && g.shown.id;
        const imgs = [...document.querySelectorAll('#plots img')];
        if (w.speed !== speed) window.__mismatch.push(`label ${speed} m/s, animation ${w.speed} m/s`);
        if (!imgs.every((i) => (i.getAttribute('src') || '').includes(id) && i.complete)) window.__mismatch.push(`label ${speed} m/s, plots of another gait`);
      }).observe(document.getElementById('result-label'), { childList: true, characterData: true, subtree: true });
    });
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
    const id = await page.evaluate(() => window.gaitsynth.gait.shown.id);
    const job = await apiJson(`/v1/jobs/${id}`);
    check(job.request.warm_start === firstJob, `the slider's job was warm-started from ${job.request.warm_start}, not ${firstJob}`);
    check(await page.inputValue('#speed') === '0.35', 'the speed field did not follow the slider');
    const mismatch = await page.evaluate(() => window.__mismatch);
    check(mismatch.length === 0, `the summary ran ahead of the animation or plots: ${mismatch.join('; ')}`);
    const ms = (a, b) => Date.parse(job[b]) - Date.parse(job[a]);
    const tl = await page.evaluate(() => window.gaitsynth.store.timeline);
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
    const id = await page.evaluate(() => window.gaitsynth.progress.focused);
    await page.waitForFunction(() => window.gaitsynth.progressChart.markers !== undefined &&
      window.gaitsynth.progress.traces.get(window.gaitsynth.progress.focused)?.criterion.length >= 2, null, { timeout: 20000 });
    await snap('desktop-running');
    const t = Date.now();
    await page.click('#cancel');
    await waitStatus('cancelled', 60000);
    const cancelMs = Date.now() - t;
    log(`     cancel took effect ${cancelMs} ms after the click`);
    timings.push(['  cancel → cancelled (ms)', cancelMs]);
    const job = await apiJson(`/v1/jobs/${id}`);
    check(job.status === 'cancelled', `the server says the job is ${job.status}`);
    check(await page.isHidden('#cancel'), 'a Cancel button stays on the finished job');
    await page.fill('#f-solver-multistart', '');
    await page.fill('#speed', '0.3');
  });

  let sweepJob;
  await step('a speed sweep: progress counts the finished speeds; hover shows a point, a click near it opens its gait in view', async () => {
    await page.fill('#sweep-from', '0.2');
    await page.fill('#sweep-to', '0.4');
    await page.fill('#sweep-step', '0.1');
    // three plain speeds are solved before the page's stream opens; two random starts at each
    // (the solver section is still open from the cancel) leave a running sweep to see
    await page.fill('#f-solver-multistart', '2');
    await page.evaluate(() => {
      window.__sweepTexts = [];
      new MutationObserver(() => window.__sweepTexts.push(document.getElementById('sweep-status').textContent))
        .observe(document.getElementById('sweep-status'), { childList: true, characterData: true, subtree: true });
    });
    await page.click('#sweep-submit');
    await page.waitForFunction(() => document.getElementById('sweep-status').textContent.startsWith('Sweep finished'), null, { timeout: 60000 });
    await page.waitForFunction(() => window.gaitsynth.sweepChart.markers.filter((k) => k.series === 1).length === 3);
    sweepJob = await page.evaluate(() => window.gaitsynth.sweep.sweep.id);
    const texts = await page.evaluate(() => window.__sweepTexts.filter((t) => t.startsWith('Sweep running')));
    check(texts.length > 0, 'no running status was shown');
    await page.fill('#f-solver-multistart', '');
    let last = 0;
    for (const t of texts) {
      const m = /^Sweep running: (\d) of 3 done/.exec(t);
      check(m, `the running status does not count the finished speeds: "${t}"`);
      check(Number(m[1]) >= last, `the count of finished speeds went back: ${texts.join(' | ')}`);
      last = Number(m[1]);
    }
    log(`     sweep statuses: ${[...new Set(texts)].join(' | ')}`);
    check((await text('#sweep-legend')).includes('○'), 'the legend does not explain the hollow circles');
    const rows = await page.$$eval('#sweep-table tbody tr', (r) => r.length);
    check(rows === 3, `sweep table has ${rows} rows`);
    await page.locator('#sweep-chart').scrollIntoViewIfNeeded();
    const box = await page.locator('#sweep-chart').boundingBox();
    const m = await page.evaluate(() => {
      const k = window.gaitsynth.sweepChart.markers.find((q) => q.series === 1 && q.index === 2);
      return { x: k.px, y: k.py };
    });
    await page.mouse.move(box.x + m.x + 3, box.y + m.y + 2);
    await page.waitForSelector('#sweep-tip:not([hidden])');
    check((await text('#sweep-tip')).startsWith('0.4 m/s'), `the tooltip says "${await text('#sweep-tip')}"`);
    check(await page.$eval('#sweep-chart', (c) => c.style.cursor) === 'pointer', 'no pointer cursor over a point');
    // the result panel is above the fold now: opening a point brings it into view
    check(await page.evaluate(() => document.querySelector('.panel-result').getBoundingClientRect().top < -50), 'the test\'s premise: the gait panel is scrolled away');
    await page.mouse.click(box.x + m.x + 14, box.y + m.y + 10);  // 17 px off the marker
    await page.waitForFunction(() => document.getElementById('result-label').textContent.includes('point 3 of sweep'));
    await page.waitForFunction(() => window.gaitsynth.walker.loaded && document.getElementById('walker-message').textContent === '');
    check((await text('#result-label')).startsWith('0.4 m/s'), `opened ${await text('#result-label')}`);
    check(/#job=[0-9a-f]{32}&point=2$/.test(page.url()), `the address does not keep the point: ${page.url()}`);
    await page.waitForFunction(() => { const t = document.querySelector('.panel-result').getBoundingClientRect().top; return t > -5 && t < 200; },
      null, { timeout: 5000 });
    check(await page.evaluate(() => document.querySelector('.panel-result').classList.contains('just-opened')), 'the opened gait is not marked');
    // the form follows the gait on display
    check(await page.inputValue('#speed') === '0.4', `the speed field says ${await page.inputValue('#speed')} for the 0.4 m/s gait`);
    check(await page.isVisible('#form-follows'), 'the form does not say it follows the opened gait');
  });

  await step('a sweep point is simulated too, by the index of its speed', async () => {
    check(!(await page.isDisabled('#sim-submit')), 'Simulate is disabled on a sweep point');
    await page.fill('#sim-half-steps', '2');
    await page.fill('#sim-push-impulse', '0');
    await page.click('#sim-submit');
    await page.waitForFunction(() => /^(walks|falls) /.test(document.getElementById('sim-verdict').textContent), null, { timeout: 60000 });
    const id = await page.evaluate(() => window.gaitsynth.simulate.job.id);
    const job = await apiJson(`/v1/jobs/${id}`);
    check(job.request.source_job === sweepJob && job.request.point === 2, `the simulation request ${JSON.stringify(job.request)}`);
    check((await text('#sim-verdict')) === job.result_summary.verdict, 'the verdict differs from the job\'s');
    await page.waitForFunction(() => { const i = document.getElementById('sim-planned'); return i.complete && i.naturalWidth > 0 && i.src.includes('point=2'); });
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

  let sliderJob;
  await step('the address is followed: Back returns to the previous gait, a typed address opens its gait; two gaits compared', async () => {
    await page.goBack();
    await page.waitForFunction(() => document.getElementById('result-label').textContent.startsWith('0.35 m/s'));
    await page.waitForFunction(() => window.gaitsynth.walker.loaded && window.gaitsynth.walker.speed === 0.35);
    sliderJob = await page.evaluate(() => window.gaitsynth.gait.shown.id);
    check(page.url().endsWith(`#job=${sliderJob}`), `Back left the address at ${page.url()}`);
    // pin it, then type the address of the sweep's first point
    await page.click('#pin');
    await page.evaluate((h) => { location.hash = h; }, `#job=${sweepJob}&point=0`);
    await page.waitForFunction(() => document.getElementById('result-label').textContent.startsWith('0.2 m/s'));
    const gif = await page.getAttribute('#downloads a[data-download="trajectory"]', 'href');
    check(gif.includes(sweepJob) && gif.includes('point=0'), `the downloads still name another gait: ${gif}`);
    await page.waitForSelector('#compare:not([hidden])');
    const rows = await page.$$eval('#compare-parameters tbody tr', (r) => r.map((x) => [...x.cells].map((c) => c.textContent.trim())));
    check(rows.length === 20, `${rows.length} rows in the comparison (criterion, speed and 18 parameters expected)`);
    check(rows[1][2] === '0.35' && rows[1][3] === '0.2', `the speeds compared: ${rows[1]}`);
    const series = await page.evaluate(() => Object.fromEntries(Object.entries(window.gaitsynth.compare.charts)
      .map(([k, c]) => [k, c.model.panels.flatMap((p) => p.series.map((x) => x.points.length))])));
    check(series.torques.every((n) => n > 20) && series.alpha.every((n) => n > 20), `overlaid curves: ${JSON.stringify(series)}`);
    check(series.convergence[0] > 3, `the pinned gait has no convergence history to overlay: ${series.convergence}`);
    await snap('desktop-compare');
    await page.click('#unpin');
    check(await page.isHidden('#compare'), 'Unpin does not end the comparison');
  });

  await step('a custom robot\'s gait is labelled as such', async () => {
    await page.fill('#speed', '0.3');
    if (!(await page.getAttribute('#robot-section', 'open'))) await page.click('#robot-section > summary');
    await page.fill('#f-robot-links-torso-mass', '12.5');
    await page.click('#submit');
    await page.waitForFunction(() => document.getElementById('result-label').textContent.startsWith('0.3 m/s'), null, { timeout: 30000 });
    check((await text('#result-label')).includes('custom robot'), `the label of a custom robot's gait: "${await text('#result-label')}"`);
    await page.click('#robot-reset');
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
    await page.waitForFunction((id) => window.gaitsynth.gait.shown && window.gaitsynth.gait.shown.id === id, firstJob);
    await page.waitForFunction(() => document.getElementById('result-label').textContent.startsWith('0.3 m/s'));
    // the reopened job shows how it converged, from the history stored with it
    const job = await apiJson(`/v1/jobs/${firstJob}`);
    const stored = job.result_summary.convergence;
    check(Array.isArray(stored) && stored.length > 3 && stored.length <= 200, `stored convergence: ${stored && stored.length} points`);
    const drawn = await page.evaluate(() => {
      const p = window.gaitsynth.progress;
      const s = p.series(window.gaitsynth.store.get(p.focused));
      return { stored: s.stored, n: s.criterion.length, label: p.chart.model.xLabel };
    });
    check(drawn.stored && drawn.n > 3, `the reopened job's chart: ${JSON.stringify(drawn)}`);
  });

  await step('delete asks for nothing but can be undone', async () => {
    const cancelled = (await apiJson('/v1/jobs?status=cancelled')).jobs[0].id;
    const li = `#history li[data-id="${cancelled}"]`;
    await page.click(`${li} button:has-text("Delete")`);
    check(await page.isHidden(li), 'the entry stays after Delete');
    await page.waitForSelector('#history-undo:not([hidden])');
    await page.click('#history-undo-button');
    check(await page.isVisible(li), 'Undo does not bring the entry back');
    await sleep(300);
    check((await fetch(`http://127.0.0.1:${port}/v1/jobs/${cancelled}`)).status === 200, 'the job was deleted despite Undo');
    await page.click(`${li} button:has-text("Delete")`);
    await page.evaluate(() => window.gaitsynth.history.commitAll());  // the undo time, skipped
    check((await fetch(`http://127.0.0.1:${port}/v1/jobs/${cancelled}`)).status === 404, 'the job was not deleted after the undo time');
    await page.waitForFunction((sel) => !document.querySelector(sel), li);
  });

  await step('phone width: one column, nothing wider than the screen', async () => {
    await page.setViewportSize({ width: 390, height: 844 });
    await sleep(200);
    const overflow = await page.evaluate(() => document.documentElement.scrollWidth - window.innerWidth);
    check(overflow <= 1, `the page is ${overflow} px wider than a 390 px screen`);
    const x = await page.evaluate(() => [...document.querySelectorAll('.panel')].map((p) => Math.round(p.getBoundingClientRect().left)));
    check(new Set(x).size === 1, `panels are not in one column: ${x}`);
    await snap('phone');
    await page.setViewportSize({ width: 1400, height: 1000 });
  });

  await step('the progress chart keeps its scale when one start reports a huge criterion', async () => {
    const r = await page.evaluate(() => {
      const c = window.gaitsynth.progressChart;
      const pts = Array.from({ length: 30 }, (_, i) => [i, 5000 - 10 * i]);
      pts[3] = [3, 1e6];
      c.draw({ panels: [{ label: 'C_Γ', robust: true, series: [{ points: pts }] }] });
      const out = c.ranges[0];
      const p = window.gaitsynth.progress;
      p.render(window.gaitsynth.store.get(p.focused));
      return out;
    });
    check(r.clipped && r.hi < 6000, `the axis reaches ${r.hi} for data between 4700 and 5000 and one 1e6`);
  });

  await step('no symbol is written with an underscore', async () => {
    const drawn = await page.evaluate(() => [...window.__canvasTexts].filter((t) => t.includes('_')));
    check(drawn.length === 0, `canvas text with underscores: ${drawn.slice(0, 5).join(' | ')}`);
    // symbols, as opposed to the constraint names (identifiers such as torque_template.leg1_hip)
    const bad = await page.evaluate(() => document.body.innerText.split('\n')
      .filter((l) => /C_Γ|y_max|y_\{|Γ_|F_v|δ_\d|α_\{|T_\{|θ_\{|x_\{/.test(l)));
    check(bad.length === 0, `text with underscores: ${bad.slice(0, 5).join(' | ')}`);
  });

  await step('no script errors', async () => {
    check(pageErrors.length === 0, `script errors: ${pageErrors.join(' | ')}`);
  });
}

let failed = false;
try {
  await main();
  if (failures.length) throw new Error(`${failures.length} steps failed: ${failures.join('; ')}`);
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
