// Browser test of the Study panel (web/js/study.js): the real `gaitsynth serve` on a loopback
// port, Debian's Chromium driven by playwright-core. Run by tests/scripts/web.sh after e2e.mjs,
// with the same environment (GAITSYNTH_BINARY, GAITSYNTH_SOURCE, GAITSYNTH_WORK,
// GAITSYNTH_ARTIFACTS, CHROMIUM). A 2 × 2 study at one speed: the grid fills in while the cells
// run, each cell shows its C_Γ as the server lists it, a bad axis is named, a click opens the gait.

import { spawn } from 'node:child_process';
import fs from 'node:fs';
import path from 'node:path';
import { setTimeout as sleep } from 'node:timers/promises';
import { chromium } from 'playwright-core';

const BIN = process.env.GAITSYNTH_BINARY, SRC = process.env.GAITSYNTH_SOURCE;
const WORK = path.join(process.env.GAITSYNTH_WORK, 'study');
const ARTIFACTS = process.env.GAITSYNTH_ARTIFACTS || path.join(WORK, 'artifacts');
const CHROMIUM = process.env.CHROMIUM || '/usr/bin/chromium';
fs.mkdirSync(WORK, { recursive: true });
const log = (...a) => console.log('[study]', ...a);
let failures = 0;
const check = (ok, what) => { console.log(`${ok ? 'ok  ' : 'FAIL'}  ${what}`); if (!ok) failures++; };

const portFile = path.join(WORK, 'port');
const out = fs.openSync(path.join(WORK, 'server.log'), 'a');
const server = spawn(BIN, ['serve', '--host', '127.0.0.1', '--port', '0', '--port-file', portFile, '--data', path.join(WORK, 'data'),
  '--web', path.join(SRC, 'web'), '--workers', '1', '--log-level', 'warn', '--shutdown', 'cancel'], { stdio: ['ignore', out, out] });
let port = 0;
for (let i = 0; i < 300 && !port; i++) {
  if (fs.existsSync(portFile) && /^\d+$/.test(fs.readFileSync(portFile, 'utf8').trim())) port = Number(fs.readFileSync(portFile, 'utf8'));
  else await sleep(100);
}
if (!port) { console.error('the server did not start'); server.kill('SIGKILL'); process.exit(1); }
const base = `http://127.0.0.1:${port}`;

const context = await chromium.launchPersistentContext(path.join(WORK, 'profile'), {
  executablePath: CHROMIUM, headless: true, viewport: { width: 1400, height: 1000 },
  args: ['--headless', '--no-sandbox', '--disable-gpu', '--no-first-run', '--disable-background-networking'],
});
const page = context.pages()[0] || await context.newPage();
page.setDefaultTimeout(30000);
const pageErrors = [];
page.on('pageerror', (e) => pageErrors.push(String(e)));
try {
  await page.goto(base + '/');
  // the axes offer the robot's and the limits' numeric fields
  await page.waitForFunction(() => document.querySelectorAll('#study-x-field option').length > 20);
  const options = await page.$$eval('#study-x-field option', (o) => o.map((x) => x.value));
  check(options.includes('robot.links.torso.mass') && options.includes('limits.max_joint_rate'), 'the axes list robot and limits fields');

  // a bad study: the panel says which field
  await page.fill('#study-x-steps', '0');
  await page.click('#study-submit');
  await page.waitForFunction(() => /axes\[0\]\.steps/.test(document.getElementById('study-status').textContent));
  check(true, `a bad study names its field: ${await page.textContent('#study-status')}`);

  // 2 × 2 cells at 0.3 m/s
  await page.fill('#study-x-from', '10');
  await page.fill('#study-x-to', '12');
  await page.fill('#study-x-steps', '2');
  await page.selectOption('#study-y-field', 'robot.links.femur.length');
  await page.fill('#study-y-from', '0.38');
  await page.fill('#study-y-to', '0.4');
  await page.fill('#study-y-steps', '2');
  await page.fill('#study-speeds', '0.3');
  // seven starts a cell (the design form's solver is the study's base): a cell takes about half a
  // second, so the grid is seen part-way through however fast one optimization is
  await page.click('#solver-section > summary');
  await page.fill('#f-solver-multistart', '6');
  await page.click('#study-submit');
  // live: a state with some cells finished and some not is seen before the end
  let partial = false;
  const deadline = Date.now() + 120000;
  let done = 0;
  while (Date.now() < deadline) {
    done = await page.$$eval('#study-grid td.study-cell[data-status="succeeded"]', (t) => t.length).catch(() => 0);
    const all = await page.$$eval('#study-grid td.study-cell', (t) => t.length).catch(() => 0);
    if (done > 0 && done < all) partial = true;
    if (all === 4 && done === 4) break;
    await sleep(100);
  }
  check(done === 4, `the grid filled in (${done} of 4 cells)`);
  check(partial, 'the grid was seen filling (some cells done, others not)');

  // each cell shows the C_Γ the server lists
  const id = await page.evaluate(() => window.gaitsynthStudy.study.id);
  const cells = (await (await fetch(`${base}/v1/studies/${id}/cells`)).json()).cells;
  const shown = await page.$$eval('#study-grid td.study-cell', (t) => t.map((x) => ({ index: Number(x.dataset.index), text: x.textContent })));
  const matches = shown.filter((s) => {
    const c = cells.find((x) => x.index === s.index);
    return c && (c.feasible ? Math.abs(Number(s.text) - c.criterion) <= 1e-3 * c.criterion : s.text === '✕');
  });
  check(matches.length === 4, `the cells show the server's C_Γ (${matches.length} of 4 agree)`);
  const colours = await page.$$eval('#study-grid td.study-cell', (t) => new Set(t.map((x) => x.style.background)).size);
  check(colours >= 2, `the cells are coloured by C_Γ (${colours} colours)`);

  // a click opens that cell's gait
  const target = cells.find((c) => c.index === 3);
  await page.click('#study-grid td.study-cell[data-index="3"] button');
  await page.waitForFunction((job) => location.hash.includes(job), target.job);
  check(true, `clicking cell 3 opened its gait (${await page.evaluate(() => location.hash)})`);
  check(pageErrors.length === 0, `no page errors ${pageErrors.join('; ')}`);
} catch (e) {
  failures++;
  console.error('FAIL ', e.message);
  fs.mkdirSync(ARTIFACTS, { recursive: true });
  await page.screenshot({ path: path.join(ARTIFACTS, 'study.png'), fullPage: true }).catch(() => {});
  fs.copyFileSync(path.join(WORK, 'server.log'), path.join(ARTIFACTS, 'study-server.log'));
} finally {
  await context.close();
  server.kill('SIGTERM');
}
process.exit(failures ? 1 : 0);
