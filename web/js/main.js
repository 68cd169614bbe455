// gaitsynth front-end: wires the form, the job monitor, the gait view, the sweep and the history
// to the HTTP API (SPEC §6). Plain ES module, no build step.

import { api, ApiError, NetworkError, JobWatcher, connection, artefactUrl } from './api.js';
import { Chart } from './chart.js';
import { JobForm, ErrorRegistry, messageOf } from './form.js';
import { el, fmt, fmtUnit, fmtTime, shortId } from './format.js';
import { Walker } from './walker.js';

const $ = (id) => document.getElementById(id);

const PLOTS = [
  ['torque-velocity', 'Motor torque against joint rate, inside the template'],
  ['normal-forces', 'Normal ground forces'],
  ['joints', 'Joint angles'],
  ['alpha', 'Stance angle α over time'],
];
const FINISHED = new Set(['succeeded', 'failed', 'cancelled']);
const reducedMotion = window.matchMedia && window.matchMedia('(prefers-reduced-motion: reduce)').matches;

const errors = new ErrorRegistry();
const form = new JobForm(errors);
const progressChart = new Chart($('progress-chart'), { emptyText: 'Waiting for progress…' });
const sweepChart = new Chart($('sweep-chart'), { emptyText: 'Run a sweep to see C_Γ against speed' });
const walker = new Walker($('walker'), { scrub: $('scrub'), playButton: $('play'), timeOut: $('time-out'), rate: $('rate'), forces: $('show-forces') });
walker.autoplay = !reducedMotion;
walker.draw();

const state = {
  jobs: new Map(),       // id → latest job document we know
  traces: new Map(),     // id → progress trace for the chart
  watchers: new Map(),   // id → JobWatcher
  focused: null,         // id of the job in the progress panel
  lastSubmitted: null,   // id of the newest single-speed job submitted from this page
  liveJob: null,         // newest job started by the speed slider
  shown: null,           // { id, point } of the gait in the result panel
  showToken: 0,
  sweep: null,           // { id, speeds, points (once finished), provisional, index, known, selected }
  nextPage: null,
  robotLoaded: false,
  timeline: [],          // [ms, what, id] of the last events (for measuring the slider's latency)
};

function mark(what, id) {
  state.timeline.push([Math.round(performance.now()), what, id ? shortId(id) : '']);
  if (state.timeline.length > 50) state.timeline.shift();
}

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
    state.images = h.images !== false;
  } catch { /* the connection object reports it */ }
}

function onReconnect() {
  if (!state.robotLoaded) loadRobot();
  loadHistory();
  for (const [id, w] of state.watchers) if (!w.stopped) w.pollOnce();
  if (state.focused && !state.watchers.has(state.focused)) {
    const doc = state.jobs.get(state.focused);
    if (doc && !FINISHED.has(doc.status)) watch(doc);
  }
}

// --- problems -------------------------------------------------------------------------------

function describeError(e) {
  if (e instanceof NetworkError) return 'The server cannot be reached (is `gaitsynth serve` running?).';
  if (e instanceof ApiError) {
    if (e.status === 503 && e.retryAfter) return `${e.detail} (retry in ${e.retryAfter} s)`;
    return e.detail;
  }
  return String(e && e.message ? e.message : e);
}

// Shows a failed submission: next to the field it names when there is one, and in the form's
// box; the focus moves to that field unless `focus` is false (the slider keeps its focus).
function showProblem(e, box, { focus = true } = {}) {
  errors.clear();
  box.hidden = false;
  box.replaceChildren();
  let target = null;
  if (e instanceof ApiError && e.field) target = errors.show(e.field, messageOf(e.detail, e.field));
  const lead = e instanceof NetworkError ? 'Not submitted. '
    : e instanceof ApiError && e.status >= 500 ? 'The server could not take the request. ' : 'The server rejected the request. ';
  box.append(el('strong', { text: lead }), describeError(e));
  if (target) {
    box.append(' ', el('button', { type: 'button', class: 'link', text: 'Go to the field', onclick: () => target.focus() }));
    if (focus) target.focus();
  }
}

function showLocalProblems(problems, box, { focus = true } = {}) {
  errors.clear();
  let first = null;
  for (const p of problems) {
    const f = errors.show(p.field, p.message);
    first ??= f;
  }
  box.hidden = false;
  box.textContent = `${problems.length === 1 ? 'One value needs' : `${problems.length} values need`} fixing before submitting.`;
  if (first && focus) first.focus();
}

function clearProblems(box) {
  errors.clear();
  box.hidden = true;
  box.textContent = '';
}

// --- submitting -----------------------------------------------------------------------------

function nearestGait(speed, key) {
  let best = null, bestScore = Infinity;
  for (const j of state.jobs.values()) {
    if (j.kind !== 'optimize' || j.status !== 'succeeded' || !j.result_summary || !j.result_summary.defined) continue;
    const score = Math.abs(j.request.speed - speed) + (JobForm.optionsKey(j.request) === key ? 0 : 10) +
      (j.result_summary.feasible ? 0 : 5);
    if (score < bestScore) { bestScore = score; best = j; }
  }
  return best;
}

async function submitJob({ live = false } = {}) {
  const box = $('form-error');
  const { body, problems } = form.read();
  if (problems.length) { showLocalProblems(problems, box, { focus: !live }); return null; }
  if (live) {
    const warm = nearestGait(body.speed, JobForm.optionsKey(body));
    if (warm) body.warm_start = warm.id;
    const previous = state.liveJob && state.jobs.get(state.liveJob);
    if (previous && !FINISHED.has(previous.status)) api.cancel(previous.id).catch(() => {});
  }
  let doc;
  mark(live ? 'submit (slider)' : 'submit');
  try {
    doc = await api.submitJob(body);
  } catch (e) {
    if (live && e instanceof ApiError && e.field === 'warm_start') {  // that gait went away: start afresh
      delete body.warm_start;
      try { doc = await api.submitJob(body); } catch (e2) { showProblem(e2, box, { focus: !live }); return null; }
    } else {
      showProblem(e, box, { focus: !live });
      return null;
    }
  }
  clearProblems(box);
  mark('accepted', doc.id);
  state.lastSubmitted = doc.id;
  if (live) state.liveJob = doc.id;
  remember(doc);
  focusJob(doc);
  watch(doc);
  scheduleHistory();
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

// --- watching jobs --------------------------------------------------------------------------

function remember(doc) {
  state.jobs.set(doc.id, doc);
}

function watch(doc) {
  if (FINISHED.has(doc.status) || state.watchers.has(doc.id)) return;
  const w = new JobWatcher(doc.id, {
    onUpdate: (d) => onJobUpdate(d),
    onEnd: (d) => { state.watchers.delete(d.id); onJobEnd(d); },
    onGone: () => {
      state.watchers.delete(doc.id);
      state.jobs.delete(doc.id);
      if (state.focused === doc.id) $('job-message').textContent = 'This job was deleted.';
      scheduleHistory();
    },
  });
  state.watchers.set(doc.id, w);
  w.start();
}

function trace(id) {
  let t = state.traces.get(id);
  if (!t) {
    t = { criterion: [], violation: [], offset: 0, lastEval: -1, x: 0, maxPercent: 0 };
    state.traces.set(id, t);
  }
  return t;
}

function onJobUpdate(doc) {
  // A reply written before the job ended (the cancel's, racing the stream's `end`) must not undo it.
  const known = state.jobs.get(doc.id);
  if (known && FINISHED.has(known.status) && !FINISHED.has(doc.status)) return;
  remember(doc);
  const p = doc.progress;
  if (p && doc.status === 'running') {
    const t = trace(doc.id);
    // evaluations restart at each optimization of a sweep or a restart: keep the x axis growing
    if (p.evaluations < t.lastEval) t.offset += t.lastEval;
    if (p.evaluations !== t.lastEval) {
      t.lastEval = p.evaluations;
      const x = t.offset + p.evaluations;
      if (p.criterion !== null && Number.isFinite(p.criterion)) t.criterion.push([x, p.criterion]);
      if (p.max_violation !== null && Number.isFinite(p.max_violation)) t.violation.push([x, Math.max(p.max_violation, 1e-9)]);
    }
    if (state.sweep && state.sweep.id === doc.id) trackSweep(p);
  }
  if (state.focused === doc.id) renderProgress(doc);
  if (state.sweep && state.sweep.id === doc.id) renderSweepStatus(doc);
}

function onJobEnd(doc) {
  mark(`ended ${doc.status}`, doc.id);
  remember(doc);
  if (state.focused === doc.id) renderProgress(doc);
  scheduleHistory();
  refreshServerStatus();
  if (doc.kind === 'sweep') {
    if (state.sweep && state.sweep.id === doc.id) finishSweep(doc);
    return;
  }
  if (doc.status === 'succeeded') {
    // follow the newest submission (an undefined gait too: its constraints say why); an older job
    // finishing late does not replace it
    if (doc.id === state.lastSubmitted || !state.shown) showGait(doc.id, null);
  }
}

// --- the progress panel ---------------------------------------------------------------------

function jobTitle(doc) {
  const r = doc.request || {};
  const friction = r.coulomb_friction === false ? 'no Coulomb friction' : 'Coulomb friction';
  const custom = [r.robot && 'custom robot', r.limits && 'custom limits'].filter(Boolean).join(', ');
  const what = doc.kind === 'sweep'
    ? `Sweep of ${r.speeds.length} speeds, ${fmt(r.speeds[0], 3)}–${fmt(r.speeds[r.speeds.length - 1], 3)} m/s`
    : `Gait at ${fmt(r.speed, 4)} m/s`;
  return `${what} · ${friction}${custom ? ' · ' + custom : ''}`;
}

function percentOf(doc) {
  if (doc.status === 'succeeded') return 100;
  if (doc.status === 'queued') return 0;
  const t = trace(doc.id);
  const p = doc.progress;
  if (!p) return t.maxPercent;
  // An estimate (an optimizer has no known end): levels 0–4 fill the first quarter, the full
  // problem (level 5) the rest, approaching 99 % as its iterations grow; random starts share it.
  const solver = (doc.request && doc.request.solver) || {};
  const starts = 1 + (solver.multistart || 0);
  const stage = p.level < 5 ? (0.25 * Math.max(0, p.level)) / 5 : 0.25 + 0.74 * (1 - Math.exp(-p.iteration / 100));
  let frac = (Math.min(p.start || 0, starts - 1) + stage) / starts;
  if (doc.kind === 'sweep') {
    // which speed is under way is known only from a server that reports `progress.point`
    if (!Number.isInteger(p.point)) return null;
    frac = (p.point + frac) / doc.request.speeds.length;
  }
  const pct = Math.min(99, Math.max(1, Math.round(frac * 100)));
  if (doc.status === 'running') t.maxPercent = Math.max(t.maxPercent, pct);
  return t.maxPercent;
}

function focusJob(doc) {
  state.focused = doc.id;
  $('progress-empty').hidden = true;
  $('progress-body').hidden = false;
  renderProgress(doc);
  markCurrentInHistory();
}

function renderProgress(doc) {
  $('job-label').textContent = `${jobTitle(doc)} · job ${shortId(doc.id)}` +
    (doc.request && doc.request.warm_start ? ` (warm start from ${shortId(doc.request.warm_start)})` : '');
  const badge = $('job-status');
  badge.textContent = doc.cancel_requested && !FINISHED.has(doc.status) ? `${doc.status}, cancelling` : doc.status;
  badge.dataset.status = doc.status;
  const pct = percentOf(doc);
  const bar = $('job-progress');
  if (pct === null) {
    bar.removeAttribute('value');  // indeterminate
    $('job-percent').textContent = '…';
  } else {
    bar.value = pct;
    $('job-percent').textContent = `${pct} %`;
  }
  const p = doc.progress;
  $('p-level').textContent = p ? `${p.level} of 5` : '–';
  $('p-iteration').textContent = p ? String(p.iteration) : '–';
  $('p-criterion').textContent = p ? fmtUnit(p.criterion, 'N²·m·s', 5) : '–';
  $('p-violation').textContent = p ? fmt(p.max_violation, 3) : '–';
  $('p-elapsed').textContent = p ? `${fmt(p.elapsed_s, 3)} s` : '–';
  const starts = doc.request && doc.request.solver && doc.request.solver.multistart;
  $('p-start-wrap').hidden = !starts;
  $('p-start').textContent = p && starts ? `${p.start + 1} of ${starts + 1}` : '–';
  if (doc.status === 'succeeded' && doc.result_summary) {
    const s = doc.result_summary;
    $('p-criterion').textContent = doc.kind === 'sweep' ? `${s.feasible_points} of ${s.points} feasible` : fmtUnit(s.criterion, 'N²·m·s', 5);
    if (s.elapsed_s !== undefined) $('p-elapsed').textContent = `${fmt(s.elapsed_s, 3)} s`;
  }
  const t = trace(doc.id);
  progressChart.draw({
    xLabel: 'evaluations',
    emptyText: FINISHED.has(doc.status) ? 'No progress was recorded for this job' : 'Waiting for progress…',
    panels: [
      { label: 'C_Γ', series: [{ label: 'criterion', color: '#1f5fbf', points: t.criterion }] },
      { label: 'max violation', log: true, floor: 1e-9, guides: [{ y: 1e-5, label: 'tolerance' }],
        series: [{ label: 'violation', color: '#b3261e', points: t.violation }] },
    ],
  });
  const msg = $('job-message');
  msg.classList.toggle('error', doc.status === 'failed');
  if (doc.status === 'failed') msg.textContent = `Failed: ${doc.error || 'no reason given'}`;
  else if (doc.status === 'cancelled') msg.textContent = doc.error ? `Cancelled: ${doc.error}` : 'Cancelled.';
  else if (doc.status === 'queued') msg.textContent = doc.error || 'Waiting for a free worker…';
  else if (doc.status === 'succeeded') {
    const s = doc.result_summary || {};
    msg.textContent = doc.kind === 'sweep' ? 'Sweep finished.'
      : s.defined === false ? 'Finished, but no half step exists there (undefined gait).'
        : s.feasible ? `Feasible optimum found (${s.status || 'done'}).`
          : `Finished without a feasible gait${s.limiting_constraint ? ` (limiting: ${s.limiting_constraint})` : ''}.`;
  } else msg.textContent = '';
  $('cancel').disabled = FINISHED.has(doc.status);
}

$('cancel').addEventListener('click', async () => {
  const id = state.focused;
  if (!id) return;
  $('cancel').disabled = true;
  $('job-message').textContent = 'Cancelling…';
  try {
    const doc = await api.cancel(id);
    onJobUpdate(doc);
    if (FINISHED.has(doc.status)) {
      const w = state.watchers.get(id);
      if (w) { w.stop(); state.watchers.delete(id); }
      onJobEnd(doc);
    }
  } catch (e) {
    $('job-message').textContent = `Could not cancel: ${describeError(e)}`;
    $('cancel').disabled = false;
  }
});

// --- the gait view --------------------------------------------------------------------------

async function showGait(id, point) {
  const token = ++state.showToken;
  state.shown = { id, point };
  setHash(id, point);
  markCurrentInHistory();
  $('result-empty').hidden = true;
  $('result-body').hidden = false;
  const message = $('walker-message');
  message.classList.remove('error');
  message.textContent = 'Loading the gait…';
  let job, result;
  // the trajectory is fetched alongside the result (a gait known to be undefined has none)
  const known = state.jobs.get(id);
  const maybeDefined = !(known && known.kind === 'optimize' && known.result_summary && known.result_summary.defined === false);
  const trajectory = maybeDefined ? api.trajectory(id, { point, halfSteps: 2, dt: 0.01 }) : null;
  if (trajectory) trajectory.catch(() => {});  // handled below
  try {
    job = known;
    if (!job || !FINISHED.has(job.status)) { job = await api.job(id); remember(job); }
    const doc = await api.result(id);
    mark('result', id);
    result = point === null ? doc : doc.points[point];
  } catch (e) {
    if (token !== state.showToken) return;
    message.classList.add('error');
    message.textContent = `Could not load the gait: ${describeError(e)}`;
    return;
  }
  if (token !== state.showToken) return;
  renderSummary(job, result, point);
  renderConstraints(result);
  const defined = result.defined !== false;
  renderPlots(job, point, defined);
  renderDownloads(job, result, point, defined);
  if (!defined) {
    walker.clear();
    message.textContent = 'No half step exists for this result, so there is nothing to animate.';
    return;
  }
  try {
    const traj = await (trajectory || api.trajectory(id, { point, halfSteps: 2, dt: 0.01 }));
    if (token !== state.showToken) return;
    mark('trajectory', id);
    walker.load(traj);
    message.textContent = '';
  } catch (e) {
    if (token !== state.showToken) return;
    message.classList.add('error');
    message.textContent = `Could not load the trajectory: ${describeError(e)}`;
  } finally {
    if (token === state.showToken) loadPlots();
  }
}

function renderSummary(job, r, point) {
  const where = point === null ? `job ${shortId(job.id)}` : `point ${point + 1} of sweep ${shortId(job.id)}`;
  $('result-label').textContent = `${fmt(r.speed, 4)} m/s · ${r.coulomb_friction === false ? 'no Coulomb friction' : 'Coulomb friction'} · ${where}`;
  $('r-criterion').textContent = fmtUnit(r.criterion, 'N²·m·s', 6);
  $('r-step').textContent = fmtUnit(r.step_length, 'm', 4);
  $('r-tss').textContent = fmtUnit(r.single_support_duration, 's', 4);
  $('r-tds').textContent = fmtUnit(r.double_support_duration, 's', 4);
  const f = $('r-feasible');
  f.textContent = r.feasible ? 'yes' : `no${r.limiting_constraint ? ` (${r.limiting_constraint})` : ''}`;
  f.className = r.feasible ? 'yes' : 'no';
  const s = r.solver || {};
  $('r-solver').textContent = [s.algorithm, s.status, s.iterations !== undefined && `${s.iterations} it.`,
    s.elapsed_s !== undefined && `${fmt(s.elapsed_s, 3)} s`].filter(Boolean).join(' · ') || '–';
}

function renderConstraints(r) {
  const body = $('constraints').tBodies[0];
  body.replaceChildren();
  const rows = (r.constraints || []).map((c) => ({ ...c, margin: c.kind === 'equality' ? -Math.abs(c.value) : -c.value }));
  rows.sort((a, b) => (a.satisfied === b.satisfied ? a.margin - b.margin : a.satisfied ? 1 : -1));
  for (const c of rows) {
    const active = c.satisfied && c.kind !== 'equality' && Math.abs(c.value) < 1e-4;
    // `satisfied` is judged at 1e-6, the optimizer's verification (`feasible`) at 1e-5
    const tolerated = !c.satisfied && r.feasible && Math.abs(c.value) <= 1e-5;
    const status = tolerated ? ['within 1e-5', 'status-active']
      : !c.satisfied ? ['violated', 'status-bad'] : active ? ['active', 'status-active'] : ['holds', 'status-ok'];
    const bad = !c.satisfied && !tolerated;
    body.append(el('tr', { class: bad ? 'violated' : active || tolerated ? 'active' : '' },
      el('td', { text: String(c.level) }),
      el('td', { class: 'name', text: c.name }),
      el('td', { text: c.kind || 'inequality' }),
      el('td', { class: 'num', text: fmt(c.value, 4) }),
      el('td', { class: 'num', text: c.kind === 'equality' ? `|r| ${fmt(Math.abs(c.value), 3)}` : fmt(c.margin, 4) }),
      el('td', { class: status[1], title: tolerated ? 'above the 1e-6 of `satisfied`, inside the 1e-5 the optimizer verifies feasibility with' : null,
        text: (c.satisfied ? '✓ ' : tolerated ? '≈ ' : '✗ ') + status[0] })));
  }
}

function renderPlots(job, point, defined) {
  const host = $('plots');
  const hasImages = job.links && job.links.plots;
  const note = !defined ? 'No plots: the gait is undefined.'
    : !hasImages ? 'This server draws no images (built without the render layer).' : '';
  if (note) { host.replaceChildren(el('p', { class: 'help', text: note })); return; }
  // The figures are kept from one gait to the next (the slider): each keeps showing its previous
  // image until the new one has loaded. The sources are set by loadPlots() once the animation has
  // its trajectory, since the server samples the gait again for each plot.
  if (host.querySelectorAll('img[data-plot]').length !== PLOTS.length) host.replaceChildren();
  for (const [name, caption] of PLOTS) {
    const url = artefactUrl(job.id, name, { point });
    let img = host.querySelector(`img[data-plot="${name}"]`);
    if (!img) {
      img = el('img', { alt: `${caption} (plot of the gait)`, decoding: 'async', dataset: { plot: name } });
      const fig = el('figure', {}, img, el('figcaption', { text: caption }));
      img.addEventListener('load', () => fig.classList.remove('stale'));
      img.addEventListener('error', async () => {
        if (!img.getAttribute('src')) return;
        let why = 'the image could not be loaded';
        try { const r = await fetch(img.src); if (!r.ok) why = (await r.json()).detail || why; } catch (e) { why = describeError(e); }
        fig.querySelector('.plot-error')?.remove();
        fig.append(el('p', { class: 'plot-error', text: why }));
      });
      host.append(fig);
    }
    img.dataset.src = url;
    img.closest('figure').classList.add('stale');
    img.closest('figure').querySelector('.plot-error')?.remove();
  }
}

function loadPlots() {
  for (const img of document.querySelectorAll('#plots img[data-src]')) {
    img.src = img.dataset.src;
    img.removeAttribute('data-src');
  }
}

function renderDownloads(job, r, point, defined) {
  const host = $('downloads');
  host.replaceChildren();
  const base = `gaitsynth-${shortId(job.id)}${point === null ? '' : `-p${point}`}-${fmt(r.speed, 3)}ms`;
  const items = [[point === null ? 'Result (JSON)' : 'Sweep result (JSON)', artefactUrl(job.id, 'result'), `${point === null ? base : `gaitsynth-${shortId(job.id)}-sweep`}-result.json`, 'result']];
  if (defined) {
    items.push(['Trajectory (JSON)', artefactUrl(job.id, 'trajectory', { point }), `${base}-trajectory.json`, 'trajectory']);
    items.push(['Trajectory (CSV)', artefactUrl(job.id, 'csv', { point }), `${base}-trajectory.csv`, 'csv']);
    if (job.links && job.links.animation) items.push(['Animation (GIF)', artefactUrl(job.id, 'gif', { point }), `${base}.gif`, 'gif']);
  }
  for (const [label, href, name, kind] of items)
    host.append(el('li', {}, el('a', { href, download: name, dataset: { download: kind } }, label)));
}

// --- sweep ----------------------------------------------------------------------------------

function sweepSpeeds() {
  const from = Number($('sweep-from').value), to = Number($('sweep-to').value), step = Number($('sweep-step').value);
  if (![from, to, step].every(Number.isFinite) || step <= 0 || to < from) return null;
  const out = [];
  for (let i = 0; ; i++) {
    const v = Number((from + i * step).toFixed(9));
    if (v > to + step * 1e-6 || out.length > 200) break;
    out.push(v);
  }
  return out;
}

function updateSweepCount() {
  const s = sweepSpeeds();
  $('sweep-count').textContent = s ? `${s.length} speed${s.length === 1 ? '' : 's'}.` : '';
}
for (const id of ['sweep-from', 'sweep-to', 'sweep-step']) $(id).addEventListener('input', updateSweepCount);
updateSweepCount();
errors.register('speeds', { input: $('sweep-from'), error: $('speeds-error'), container: $('sweep-from') });

$('sweep-form').addEventListener('submit', async (ev) => {
  ev.preventDefault();
  const box = $('sweep-form-error');
  const speeds = sweepSpeeds();
  if (!speeds) {
    showLocalProblems([{ field: 'speeds', message: 'give From ≤ To and a positive Step' }], box);
    return;
  }
  const { body, problems } = form.read();
  const relevant = problems.filter((p) => p.field !== 'speed');
  if (relevant.length) { showLocalProblems(relevant, box); return; }
  delete body.speed;
  body.speeds = speeds;
  let doc;
  try {
    doc = await api.submitSweep(body);
  } catch (e) {
    showProblem(e, box);
    return;
  }
  clearProblems(box);
  remember(doc);
  startSweepView(doc);
  focusJob(doc);
  watch(doc);
  scheduleHistory();
});

$('sweep-cancel').addEventListener('click', async () => {
  if (!state.sweep) return;
  try { onJobUpdate(await api.cancel(state.sweep.id)); } catch (e) { $('sweep-status').textContent = describeError(e); }
});

function startSweepView(doc) {
  state.sweep = { id: doc.id, speeds: doc.request.speeds, points: null, provisional: [], index: 0, known: false, selected: null };
  $('sweep-table').hidden = true;
  const old = document.querySelector('.sweep-plot');
  if (old) old.remove();
  renderSweepStatus(doc);
  drawSweep();
}

// The server's sweep progress (this version) is that of the optimization under way, without
// saying which speed it is at; the chart fills in when the sweep ends. A server that adds
// `progress.point` (index of the speed being optimized) and `progress.points` (the finished
// ones: [{speed, criterion, feasible}]) gets the chart filled in as the sweep runs.
function trackSweep(p) {
  const s = state.sweep;
  if (Number.isInteger(p.point)) s.index = Math.min(s.speeds.length - 1, Math.max(0, p.point));
  if (Array.isArray(p.points)) {
    s.provisional = p.points.map((q) => (q && Number.isFinite(q.criterion) ? { criterion: q.criterion, feasible: q.feasible } : null));
    s.known = true;
  }
  drawSweep();
}

function renderSweepStatus(doc) {
  const s = state.sweep;
  const running = !FINISHED.has(doc.status);
  $('sweep-cancel').hidden = !running;
  $('sweep-submit').disabled = running;
  const text = {
    queued: 'Sweep queued…',
    running: s.known || Number.isInteger(doc.progress && doc.progress.point)
      ? `Sweep running: speed ${s.index + 1} of ${s.speeds.length} (${fmt(s.speeds[s.index], 3)} m/s)…`
      : `Sweep of ${s.speeds.length} speeds running (${fmt(doc.progress ? doc.progress.elapsed_s : 0, 2)} s); the points appear when it ends…`,
    succeeded: `Sweep finished: ${doc.result_summary ? `${doc.result_summary.feasible_points} of ${doc.result_summary.points} speeds feasible` : ''}. Click a point to open its gait.`,
    failed: `Sweep failed: ${doc.error || ''}`,
    cancelled: 'Sweep cancelled.',
  }[doc.status];
  $('sweep-status').textContent = text;
}

async function finishSweep(doc) {
  renderSweepStatus(doc);
  if (doc.status !== 'succeeded') { drawSweep(); return; }
  try {
    const result = await api.result(doc.id);
    if (!state.sweep || state.sweep.id !== doc.id) return;
    state.sweep.points = result.points;
    state.sweep.index = result.points.length;
  } catch (e) {
    $('sweep-status').textContent = `Could not load the sweep: ${describeError(e)}`;
    return;
  }
  drawSweep();
  renderSweepTable(doc);
}

function drawSweep() {
  const s = state.sweep;
  if (!s) { sweepChart.draw({ panels: [] }); return; }
  const final = s.points ? s.points.map((p) => [p.speed, p.defined === false ? NaN : p.criterion, p]) : [];
  const prov = s.points ? [] : s.provisional.map((p, i) => (p ? [s.speeds[i], p.criterion] : null)).filter(Boolean);
  const xMin = s.speeds[0] - 0.02, xMax = s.speeds[s.speeds.length - 1] + 0.02;
  sweepChart.draw({
    xLabel: 'speed (m/s)', xMin, xMax,
    emptyText: s.points ? 'No point of the sweep has a defined gait' : 'Sweep running…',
    panels: [{
      label: 'C_Γ (N²·m·s)',
      series: [
        // the curve through the feasible optima, then every point (series 1: what a click opens)
        { label: 'feasible', color: '#1f5fbf', points: final.filter((p) => p[2].feasible), mode: 'line' },
        { label: 'final', color: '#1f5fbf', points: final, mode: 'points',
          marker: (p, i) => (i === s.selected ? 'selected' : p[2] && p[2].feasible ? 'filled' : 'cross') },
        { label: 'running', color: '#5b6475', points: prov, mode: 'points', marker: () => 'hollow' },
      ],
    }],
  });
}

function renderSweepTable(doc) {
  const s = state.sweep;
  const body = $('sweep-table').tBodies[0];
  body.replaceChildren();
  s.points.forEach((p, i) => {
    const open = el('button', { type: 'button', class: 'secondary small', text: 'Open', 'aria-label': `Open the gait at ${p.speed} m/s`,
      disabled: p.defined === false, onclick: () => openSweepPoint(i) });
    body.append(el('tr', { dataset: { point: i } },
      el('td', { class: 'num', text: fmt(p.speed, 4) }),
      el('td', { class: 'num', text: fmt(p.criterion, 6) }),
      el('td', { class: p.feasible ? 'status-ok' : 'status-bad', text: p.feasible ? 'yes' : 'no' }),
      el('td', {}, open)));
  });
  $('sweep-table').hidden = false;
  const job = state.jobs.get(doc.id) || doc;
  if (job.links && job.links.plots && job.links.plots['criterion-speed']) {
    const img = el('img', { src: artefactUrl(doc.id, 'criterion-speed'), alt: 'C_Γ against speed, as drawn by the server', class: 'sweep-plot' });
    $('sweep-table').parentElement.after(el('figure', { class: 'sweep-plot plots' }, img));
  }
}

function openSweepPoint(i) {
  state.sweep.selected = i;
  drawSweep();
  showGait(state.sweep.id, i);
}

$('sweep-chart').addEventListener('click', (ev) => {
  const s = state.sweep;
  if (!s || !s.points) return;
  const m = sweepChart.hit(ev.clientX, ev.clientY, (k) => k.series === 1);
  if (m && s.points[m.index] && s.points[m.index].defined !== false) openSweepPoint(m.index);
});

async function openSweep(doc) {
  startSweepView(doc);
  if (doc.status === 'succeeded') await finishSweep(doc);
  else watch(doc);
}

// --- history --------------------------------------------------------------------------------

let historyTimer = 0;
function scheduleHistory() {
  clearTimeout(historyTimer);
  historyTimer = setTimeout(() => loadHistory(), 250);
}

async function loadHistory(more = false) {
  const msg = $('history-message');
  try {
    const page = await api.jobs(more ? state.nextPage : null);
    for (const j of page.jobs) {
      const known = state.jobs.get(j.id);
      if (!known || FINISHED.has(j.status) || !FINISHED.has(known.status)) remember(j);
    }
    state.nextPage = page.next_page_token || null;
    renderHistory(page.jobs, more);
    msg.textContent = page.jobs.length || more ? '' : 'No jobs yet.';
    msg.classList.remove('error');
  } catch (e) {
    msg.textContent = `Could not load the history: ${describeError(e)}`;
    msg.classList.add('error');
  }
  $('history-more').hidden = !state.nextPage;
}

function renderHistory(jobs, append) {
  const list = $('history');
  if (!append) list.replaceChildren();
  for (const j of jobs) {
    const s = j.result_summary || {};
    const result = j.status !== 'succeeded' ? ''
      : j.kind === 'sweep' ? `${s.feasible_points}/${s.points} feasible`
        : s.defined === false ? 'undefined gait' : `C_Γ ${fmt(s.criterion, 5)}${s.feasible ? '' : ' (infeasible)'}`;
    const buttons = el('div', { class: 'buttons' },
      el('button', { type: 'button', class: 'secondary small', text: 'Open', 'aria-label': `Open job ${shortId(j.id)}`,
        onclick: () => openJob(j.id) }),
      el('button', { type: 'button', class: 'secondary small', text: 'Settings', 'aria-label': `Put the settings of job ${shortId(j.id)} into the form`,
        onclick: () => loadSettings(j.request) }),
      FINISHED.has(j.status) ? el('button', { type: 'button', class: 'secondary small', text: 'Delete',
        'aria-label': `Delete job ${shortId(j.id)}`, onclick: () => deleteJob(j.id) }) : null);
    list.append(el('li', { dataset: { id: j.id, status: j.status } },
      el('div', {},
        el('div', { class: 'what' }, jobTitle(j), ' ', el('span', { class: 'badge', dataset: { status: j.status }, text: j.status })),
        el('div', { class: 'meta', text: [fmtTime(j.created_at), `job ${shortId(j.id)}`, result].filter(Boolean).join(' · ') })),
      buttons));
  }
  markCurrentInHistory();
}

// A job's settings back into the form (and a sweep's speeds into the sweep form).
function loadSettings(request) {
  form.load(request);
  const v = request.speeds;
  if (v && v.length) {
    $('sweep-from').value = String(v[0]);
    $('sweep-to').value = String(v[v.length - 1]);
    if (v.length > 1) $('sweep-step').value = String(Number((v[1] - v[0]).toFixed(9)));
    updateSweepCount();
    $('sweep-from').focus();
  } else {
    $('speed').focus();
  }
}

function markCurrentInHistory() {
  for (const li of $('history').children) {
    const current = li.dataset.id === state.focused || (state.shown && li.dataset.id === state.shown.id);
    li.classList.toggle('current', !!current);
  }
}

async function openJob(id, point = null) {
  let doc = state.jobs.get(id);
  try {
    if (!doc || !FINISHED.has(doc.status)) doc = await api.job(id);
  } catch (e) {
    $('history-message').textContent = `Could not open job ${shortId(id)}: ${describeError(e)}`;
    return;
  }
  remember(doc);
  focusJob(doc);
  if (doc.kind === 'sweep') {
    await openSweep(doc);
    if (doc.status === 'succeeded' && point !== null) openSweepPoint(point);
    else if (doc.status === 'succeeded') setHash(id, null);
  } else if (doc.status === 'succeeded') {
    showGait(id, null);
  } else {
    setHash(id, null);
    watch(doc);
  }
}

async function deleteJob(id) {
  try {
    await api.remove(id);
    state.jobs.delete(id);
    if (state.shown && state.shown.id === id) { state.shown = null; $('result-body').hidden = true; $('result-empty').hidden = false; walker.clear(); setHash(null); }
    loadHistory();
  } catch (e) {
    $('history-message').textContent = `Could not delete: ${describeError(e)}`;
  }
}

$('history-refresh').addEventListener('click', () => loadHistory());
$('history-more').addEventListener('click', () => loadHistory(true));

// --- the address bar keeps the open job: a reload reopens it ------------------------------

function setHash(id, point) {
  const hash = id ? `#job=${id}${point === null || point === undefined ? '' : `&point=${point}`}` : '';
  if (location.hash !== hash) history.replaceState(null, '', hash || location.pathname);
}

function hashJob() {
  const m = /^#job=([0-9a-f]{32})(?:&point=(\d+))?$/.exec(location.hash);
  return m ? { id: m[1], point: m[2] === undefined ? null : Number(m[2]) } : null;
}

// --- start ----------------------------------------------------------------------------------

async function loadRobot() {
  try {
    form.setRobot(await api.robot());
    state.robotLoaded = true;
  } catch (e) {
    $('robot-fields').replaceChildren(el('p', { class: 'field-error', text: `Could not load the robot: ${describeError(e)}` }));
  }
}

async function start() {
  await Promise.all([loadRobot(), loadHistory(), refreshServerStatus()]);
  const h = hashJob();
  if (h) openJob(h.id, h.point);
}

drawSweep();
start();

// For the end-to-end tests and the curious: the state, read-only by convention.
window.gaitsynth = { state, walker, sweepChart, progressChart };
