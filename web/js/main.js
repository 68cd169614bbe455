// gaitsynth front-end: wires the panels (design form, progress, gait, comparison, sweep,
// history) to one another, to the connection state and to the address bar. Each panel owns its
// state in its own module; this file only connects them. Plain ES modules, no build step.

import { api, ApiError, connection } from './api.js';
import { JobForm, ErrorRegistry } from './form.js';
import { el, fmt, shortId } from './format.js';
import { JobStore, FINISHED } from './jobs.js';
import { ProblemBox, describeError } from './problems.js';
import { ProgressPanel } from './progress.js';
import { GaitView } from './gait-view.js';
import { ComparePanel } from './compare.js';
import { SweepPanel } from './sweep.js';
import { HistoryPanel } from './history.js';
import { Walker } from './walker.js';
import { SimulatePanel } from './simulate.js';
import { StudyPanel } from './study.js';

const $ = (id) => document.getElementById(id);
const reducedMotion = window.matchMedia && window.matchMedia('(prefers-reduced-motion: reduce)').matches;

const errors = new ErrorRegistry();
const form = new JobForm(errors);
const jobBox = new ProblemBox($('form-error'), $('job-form'), errors);
const store = new JobStore();
const progress = new ProgressPanel(store);
const walker = new Walker($('walker'), { scrub: $('scrub'), playButton: $('play'), timeOut: $('time-out'), rate: $('rate'), forces: $('show-forces') });
walker.autoplay = !reducedMotion;
walker.draw();
const gait = new GaitView(store, walker, { reducedMotion });
const compare = new ComparePanel(gait);
const simulate = new SimulatePanel();
gait.addEventListener('shown', (ev) => simulate.setGait(ev.detail));
const sweep = new SweepPanel(store, errors, form, {
  open: (id, point) => openGait(id, point),
  onSubmitted: (doc) => { jobBox.clear(); progress.focus(doc); history.schedule(); },
});
const history = new HistoryPanel(store, {
  open: (id) => openJob(id),
  loadSettings: (request) => loadSettings(request),
  compare: (id) => { compare.pin(); openJob(id); },
  isCurrent: (id) => id === progress.focused || (gait.shown && id === gait.shown.id),
  onDeleted: (id) => { if (gait.shown && gait.shown.id === id) { gait.clear(); setHash(null); } },
});

const study = new StudyPanel(form, { open: (id) => openJob(id) });
window.gaitsynthStudy = study;  // for the browser test (tests/web/study.mjs)

let lastSubmitted = null;  // id of the newest single-speed job submitted from this page
let liveJob = null;        // newest job started by the speed slider
let robotLoaded = false, limitsLoaded = false;

// --- connection -----------------------------------------------------------------------------

connection.addEventListener('change', () => {
  const banner = $('offline-banner');
  const status = $('server-status');
  if (connection.state === 'down') {
    banner.className = 'banner banner-error';
    banner.hidden = false;
    banner.textContent = `The gaitsynth server at ${location.origin} is unreachable: ${connection.detail}. ` +
      'Retrying every 2 s; your settings are kept and running jobs resume when it is back.';
    status.textContent = 'Server unreachable';
    status.classList.add('down');
  } else if (connection.state === 'up') {
    status.classList.remove('down');
    if (!banner.hidden && banner.classList.contains('banner-error')) {
      banner.className = 'banner banner-ok';
      banner.textContent = 'Connection to the server restored.';
      setTimeout(() => { if (connection.state === 'up') banner.hidden = true; }, 4000);
      onReconnect();
    }
    refreshServerStatus();
  }
});

async function refreshServerStatus() {
  try {
    const res = await fetch('/healthz', { cache: 'no-store' });
    const h = await res.json();
    const parts = [`Server ${h.status}`];
    if (h.workers) parts.push(`${h.busy_workers}/${h.workers} workers busy`);
    if (h.queue_length) parts.push(`${h.queue_length} queued`);
    if (h.images === false) parts.push('no images');
    $('server-status').textContent = parts.join(' · ');
  } catch { /* the connection object reports it */ }
}

function onReconnect() {
  if (!robotLoaded) loadRobot();
  if (!limitsLoaded) loadLimits();
  history.load();
  for (const w of store.watchers.values()) if (!w.stopped) w.pollOnce();
  const focused = progress.focused && store.get(progress.focused);
  if (focused && !store.watchers.has(focused.id) && !FINISHED.has(focused.status)) store.watch(focused);
}

// --- submitting -----------------------------------------------------------------------------

function nearestGait(speed, key) {
  let best = null, bestScore = Infinity;
  for (const j of store.values()) {
    if (j.kind !== 'optimize' || j.status !== 'succeeded' || !j.result_summary || !j.result_summary.defined) continue;
    const score = Math.abs(j.request.speed - speed) + (JobForm.optionsKey(j.request) === key ? 0 : 10) +
      (j.result_summary.feasible ? 0 : 5);
    if (score < bestScore) { bestScore = score; best = j; }
  }
  return best;
}

async function submitJob({ live = false } = {}) {
  const { body, problems } = form.read();
  if (problems.length) { jobBox.showLocal(problems, { focus: !live }); return null; }
  if (live) {
    const warm = nearestGait(body.speed, JobForm.optionsKey(body));
    if (warm) body.warm_start = warm.id;
    const previous = liveJob && store.get(liveJob);
    if (previous && !FINISHED.has(previous.status)) api.cancel(previous.id).catch(() => {});
  }
  let doc;
  store.mark(live ? 'submit (slider)' : 'submit');
  try {
    doc = await api.submitJob(body);
  } catch (e) {
    if (live && e instanceof ApiError && e.field === 'warm_start') {  // that gait went away: start afresh
      delete body.warm_start;
      try { doc = await api.submitJob(body); } catch (e2) { jobBox.show(e2, { focus: !live }); return null; }
    } else {
      jobBox.show(e, { focus: !live });
      return null;
    }
  }
  // accepted: the problems of either form are history
  jobBox.clear();
  sweep.box.clear();
  store.mark('accepted', doc.id);
  lastSubmitted = doc.id;
  if (live) liveJob = doc.id;
  store.remember(doc);
  progress.focus(doc);
  history.markCurrent();
  store.watch(doc);
  history.schedule();
  setFormNote('');
  return doc;
}

$('job-form').addEventListener('submit', (ev) => {
  ev.preventDefault();
  submitJob();
});

// The speed slider: moving it re-optimizes, warm-started from the nearest finished gait.
let liveTimer = 0;
$('speed-slider').addEventListener('input', () => {
  form.setSpeed(Number($('speed-slider').value));
  if (!$('live-slider').checked) return;
  clearTimeout(liveTimer);
  liveTimer = setTimeout(() => submitJob({ live: true }), 120);
});

store.addEventListener('end', (ev) => {
  const doc = ev.detail;
  history.schedule();
  refreshServerStatus();
  if (doc.kind === 'sweep' || doc.kind === 'simulation' || doc.status !== 'succeeded') return;
  // follow the newest submission (an undefined gait too: its constraints say why); an older job
  // finishing late does not replace it
  if (doc.id === lastSubmitted || !gait.shown) gait.show(doc.id, null, { replaceHistory: doc.id === liveJob });
});
store.addEventListener('gone', () => history.schedule());

// --- opening gaits ----------------------------------------------------------------------------

function setFormNote(text) {
  $('form-follows').textContent = text;
  $('form-follows').hidden = !text;
}

// A gait the user opened (history, sweep point, address): shown, revealed, and the form takes its
// settings so that Optimize re-runs what is on display.
async function openGait(id, point) {
  if (point !== null) sweep.select(point);
  await gait.show(id, point, { reveal: true });
  const c = gait.current;
  if (!c || c.id !== id || c.point !== point) return;
  form.load(c.job.request, { speed: c.result.speed });
  setFormNote(`The form now holds the settings of the gait on display (${fmt(c.result.speed, 4)} m/s, ` +
    `${point === null ? `job ${shortId(id)}` : `point ${point + 1} of sweep ${shortId(id)}`}).`);
}

let opensRequested = 0;  // how many times a job was opened: the start leaves the user's choice alone
async function openJob(id, point = null) {
  opensRequested++;
  let doc = store.get(id);
  try {
    // the list's entries leave out the convergence history: the job's own document has it
    const whole = doc && FINISHED.has(doc.status) && (doc.status !== 'succeeded' ||
      (doc.result_summary && doc.result_summary.convergence));
    if (!whole) doc = await api.job(id);
  } catch (e) {
    $('history-message').textContent = `Could not open job ${shortId(id)}: ${describeError(e)}`;
    return;
  }
  if (doc.kind === 'simulation') {  // its gait, with the simulation in its Simulate panel
    const source = doc.request && doc.request.source_job;
    const point = Number.isInteger(doc.request && doc.request.point) ? doc.request.point : null;
    if (source) await openJob(source, point);
    if (gait.current && gait.current.id === source) simulate.follow(doc);
    return;
  }
  store.remember(doc);
  progress.focus(doc);
  history.markCurrent();
  if (doc.kind === 'sweep') {
    if (!sweep.sweep || sweep.sweep.id !== id || !sweep.sweep.points) await sweep.show(doc);
    if (doc.status === 'succeeded' && point !== null) await openGait(id, point);
    else setHash(id, null);
  } else if (doc.status === 'succeeded') {
    await openGait(id, null);
  } else {
    setHash(id, null);
    store.watch(doc);
  }
}

function loadSettings(request) {
  form.load(request);
  const v = request.speeds;
  if (v && v.length) {
    $('sweep-from').value = String(v[0]);
    $('sweep-to').value = String(v[v.length - 1]);
    if (v.length > 1) $('sweep-step').value = String(Number((v[1] - v[0]).toFixed(9)));
    sweep.updateCount();
    $('sweep-from').focus();
  } else {
    $('speed').focus();
  }
}

// --- the address: #job=ID[&point=K], one history entry per opened gait ------------------------

function hashOf(id, point) {
  return id ? `#job=${id}${point === null || point === undefined ? '' : `&point=${point}`}` : '';
}

function setHash(id, point, { replace = false } = {}) {
  const hash = hashOf(id, point);
  if (location.hash === hash || (!hash && !location.hash)) return;
  if (replace || !location.hash) history_.replaceState(null, '', hash || location.pathname);
  else history_.pushState(null, '', hash || location.pathname);
}
const history_ = window.history;

function hashJob() {
  const m = /^#job=([0-9a-f]{32})(?:&point=(\d+))?$/.exec(location.hash);
  return m ? { id: m[1], point: m[2] === undefined ? null : Number(m[2]) } : null;
}

gait.addEventListener('showing', (ev) => {
  setHash(ev.detail.id, ev.detail.point, { replace: ev.detail.replaceHistory });
  history.markCurrent();
});

// Back, Forward, or an address typed by hand: open what it names.
function followAddress() {
  const h = hashJob();
  if (!h) return;
  if (gait.shown && gait.shown.id === h.id && gait.shown.point === h.point) return;
  openJob(h.id, h.point);
}
window.addEventListener('popstate', followAddress);
window.addEventListener('hashchange', followAddress);

// --- start ----------------------------------------------------------------------------------

async function loadRobot() {
  try {
    form.setRobot(await api.robot());
    robotLoaded = true;
  } catch (e) {
    $('robot-fields').replaceChildren(el('p', { class: 'field-error', text: `Could not load the robot: ${describeError(e)}` }));
  }
}

async function loadLimits() {
  try {
    const doc = await api.limits();
    form.setServerLimits(doc);
    study.setFields(doc);
    if (doc.sweep_speeds && doc.sweep_speeds.max) sweep.maxSpeeds = doc.sweep_speeds.max;
    if (doc.images && doc.images.size && doc.images.size.max) gait.maxImage = doc.images.size.max;
    sweep.updateCount();
    limitsLoaded = true;
  } catch (e) {
    $('limits-fields').replaceChildren(el('p', { class: 'field-error', text: `Could not load the server's limits: ${describeError(e)}` }));
  }
}

async function start() {
  await Promise.all([loadLimits(), loadRobot(), history.load(), refreshServerStatus()]);
  // the history is up before the rest: a job opened from it meanwhile is the one to show, not the
  // address the page was loaded with (followed afterwards, it replaced the user's choice)
  if (opensRequested === 0) followAddress();
}

start();

// For the end-to-end tests and the curious (read-only by convention).
window.gaitsynth = {
  store, form, progress, gait, compare, sweep, history, walker, simulate,
  sweepChart: sweep.chart, progressChart: progress.chart,
};
