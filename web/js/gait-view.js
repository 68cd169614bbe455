// The gait panel: summary, animation, plots, the 18 parameters, constraints and downloads of one
// gait (a single-speed job, or one point of a sweep). Everything is fetched first (result,
// trajectory, the plot images at the size they are shown) and swapped in at once, so the summary
// never names a gait that the animation or the plots do not show yet.

import { api, artefactUrl } from './api.js';
import { Chart } from './chart.js';
import { el, fmt, fmtUnit, richText, shortId } from './format.js';
import { FINISHED } from './jobs.js';
import { PARAMETERS } from './parameters.js';
import { describeError } from './problems.js';
import { optionsText } from './progress.js';

const $ = (id) => document.getElementById(id);

// Server-drawn plots of a gait, in the order shown.
export const PLOTS = [
  ['torque-time', 'Motor torques over time (the criterion integrates their squares)'],
  ['torque-velocity', 'Motor torque against joint rate, inside the motor template'],
  ['normal-forces', 'Normal ground forces of the feet'],
  ['alpha', 'Stance angle α over time'],
];
const DELTA_PLOT = ['joints', 'The paper\'s joint variables δ_1–δ_4 over time'];
const LEG = { a: '#1f5fbf', b: '#d9730d' };
const PRELOAD_TIMEOUT_MS = 8000;

export class GaitView extends EventTarget {
  constructor(store, walker, { reducedMotion = false } = {}) {
    super();
    this.store = store;
    this.walker = walker;
    this.reducedMotion = reducedMotion;
    this.shown = null;      // { id, point } of the gait on display
    this.current = null;    // { id, point, job, result, trajectory } once displayed
    this.token = 0;
    this.maxImage = 1920;   // px, the server's --max-image-size (GET /v1/limits)
    this.jointChart = new Chart($('joint-chart'), { emptyText: 'Joint angles appear with the gait' });
    this.buildPlots();
    this.buildDialog();
    for (const r of document.querySelectorAll('input[name="joint-view"]')) r.addEventListener('change', () => this.showJointView());
    $('joint-chart-download').addEventListener('click', (ev) => { ev.currentTarget.href = $('joint-chart').toDataURL('image/png'); });
  }

  // --- the figures -------------------------------------------------------------------------

  buildPlots() {
    const host = $('plots');
    host.replaceChildren();
    this.figures = new Map();
    for (const [name, caption] of [...PLOTS, DELTA_PLOT]) {
      const fig = this.figure(name, caption);
      if (name === 'joints') {
        // the δ plot sits in the joint-angle section, as its second view
        $('delta-figure').replaceChildren(...fig.children);
        $('delta-figure').dataset.figure = name;
        this.figures.set(name, $('delta-figure'));
      } else {
        host.append(fig);
      }
    }
  }

  figure(name, caption) {
    const img = el('img', { alt: `${caption.replace(/_/g, '')} (plot of the gait)`, dataset: { plot: name } });
    const open = el('button', { type: 'button', class: 'plot-open', 'aria-label': `Open “${caption.replace(/_/g, '')}” full size`,
      onclick: () => this.openFull(name, caption) }, img);
    const download = el('a', { class: 'plot-download', dataset: { plotDownload: name }, text: 'PNG' });
    const fig = el('figure', { dataset: { figure: name } }, open,
      el('figcaption', {}, ...richText(caption), ' · ', download));
    this.figures.set(name, fig);
    return fig;
  }

  buildDialog() {
    const d = $('plot-dialog');
    $('plot-dialog-close').addEventListener('click', () => d.close());
    d.addEventListener('click', (ev) => { if (ev.target === d) d.close(); });
  }

  // The plot at the dialog's size (what the screen can show, × devicePixelRatio).
  openFull(name, caption) {
    if (!this.current) return;
    const d = $('plot-dialog');
    const dpr = window.devicePixelRatio || 1;
    const cssW = Math.min(window.innerWidth * 0.92, (window.innerHeight * 0.8 * 4) / 3);
    const w = Math.min(this.maxImage, Math.round(cssW * dpr));
    const url = artefactUrl(this.current.id, name, { point: this.current.point, width: w, height: Math.round((w * 3) / 4) });
    const img = $('plot-dialog-img');
    img.style.width = `${Math.round(cssW)}px`;
    img.alt = caption.replace(/_/g, '');
    img.src = url;
    $('plot-dialog-caption').replaceChildren(...richText(caption));
    const a = $('plot-dialog-download');
    a.href = url;
    a.download = `${this.fileBase()}-${name}-${w}px.png`;
    if (!d.open) d.showModal();
  }

  // Size requested for a figure: its displayed width × devicePixelRatio, 4:3.
  plotSize(name) {
    const fig = this.figures.get(name);
    const button = fig && fig.querySelector('.plot-open');
    const dpr = window.devicePixelRatio || 1;
    let css = button ? button.clientWidth : 0;
    if (!css) css = Math.max(260, ($('plots').clientWidth || 640) / 2 - 12);
    const w = Math.max(32, Math.min(this.maxImage, Math.round(css * dpr)));
    return { width: w, height: Math.max(32, Math.min(this.maxImage, Math.round((w * 3) / 4))) };
  }

  // Loads one plot into a detached image; resolves to { name, img } or { name, error }.
  async preload(name, id, point) {
    const { width, height } = this.plotSize(name);
    const url = artefactUrl(id, name, { point, width, height });
    const img = el('img', { dataset: { plot: name } });
    img.src = url;
    try {
      await Promise.race([img.decode(), new Promise((_, no) => setTimeout(() => no(new Error('timeout')), PRELOAD_TIMEOUT_MS))]);
      return { name, img, url };
    } catch (e) {
      let why = 'the image could not be loaded';
      try { const r = await fetch(url); if (!r.ok) why = (await r.json()).detail || why; } catch (e2) { why = describeError(e2); }
      return { name, error: why, url };
    }
  }

  // --- showing a gait ------------------------------------------------------------------------

  // `reveal`: opened by the user from elsewhere on the page (history, sweep, address): scroll the
  // panel into view and mark it.
  // `replaceHistory`: the address replaces the current history entry (a gait of the slider).
  async show(id, point = null, { reveal = false, replaceHistory = false } = {}) {
    const token = ++this.token;
    this.shown = { id, point };
    this.dispatchEvent(new CustomEvent('showing', { detail: { id, point, replaceHistory } }));
    $('result-empty').hidden = true;
    $('result-body').hidden = false;
    const message = $('walker-message');
    message.classList.remove('error');
    message.textContent = 'Loading the gait…';
    $('result-body').classList.add('loading');
    const known = this.store.get(id);
    const maybeDefined = !(known && known.kind === 'optimize' && known.result_summary && known.result_summary.defined === false);
    const trajectory = maybeDefined ? api.trajectory(id, { point, halfSteps: 2, dt: 0.01 }) : null;
    if (trajectory) trajectory.catch(() => {});  // handled below
    let job, result, traj = null, plots = [];
    try {
      job = known;
      // a list entry lacks the convergence history (the comparison overlays it)
      const whole = job && FINISHED.has(job.status) && (job.kind === 'sweep' || (job.result_summary && job.result_summary.convergence));
      if (!whole) { job = await api.job(id); this.store.remember(job); }
      const doc = await api.result(id);
      this.store.mark('result', id);
      result = point === null ? doc : doc.points[point];
      if (!result) throw new Error(`the sweep has no point ${point + 1}`);
    } catch (e) {
      if (token !== this.token) return;
      $('result-body').classList.remove('loading');
      message.classList.add('error');
      message.textContent = `Could not load the gait: ${describeError(e)}`;
      return;
    }
    if (token !== this.token) return;
    message.textContent = `Loading the gait at ${fmt(result.speed, 4)} m/s…`;
    const defined = result.defined !== false;
    const images = defined && !!(job.links && job.links.plots);
    let trajError = null;
    if (defined) {
      const wanted = images ? [...PLOTS.map((p) => p[0]), DELTA_PLOT[0]] : [];
      const loads = wanted.map((name) => this.preload(name, id, point));
      try { traj = await (trajectory || api.trajectory(id, { point, halfSteps: 2, dt: 0.01 })); this.store.mark('trajectory', id); }
      catch (e) { trajError = e; }
      plots = await Promise.all(loads);
      if (token !== this.token) return;
      this.store.mark('plots', id);
    }
    // everything at once
    $('result-body').classList.remove('loading');
    this.current = { id, point, job, result, trajectory: traj };
    this.renderSummary(job, result, point);
    this.renderParameters(result);
    this.renderConstraints(result);
    this.renderPlots(plots, defined, images);
    this.renderDownloads(job, result, point, defined);
    message.textContent = '';
    if (!defined) {
      this.walker.clear();
      this.jointChart.draw({ panels: [] });
      message.textContent = 'No half step exists for this result, so there is nothing to animate.';
    } else if (trajError) {
      this.walker.clear();
      message.classList.add('error');
      message.textContent = `Could not load the trajectory: ${describeError(trajError)}`;
    } else {
      this.walker.load(traj, { clearance: (result.limits && result.limits.swing_clearance) || 0 });
      this.drawJoints(traj);
    }
    this.dispatchEvent(new CustomEvent('shown', { detail: this.current }));
    if (reveal) this.reveal();
  }

  reveal() {
    const panel = document.querySelector('.panel-result');
    const r = panel.getBoundingClientRect();
    if (r.top < 0 || r.top > window.innerHeight * 0.5) panel.scrollIntoView({ block: 'start', behavior: this.reducedMotion ? 'auto' : 'smooth' });
    panel.classList.remove('just-opened');
    void panel.offsetWidth;  // restart the highlight
    panel.classList.add('just-opened');
    $('result-title').focus({ preventScroll: true });
  }

  clear() {
    this.token++;
    this.shown = null;
    this.current = null;
    $('result-body').hidden = true;
    $('result-empty').hidden = false;
    this.walker.clear();
  }

  fileBase() {
    const c = this.current;
    if (!c) return 'gaitsynth';
    return `gaitsynth-${shortId(c.id)}${c.point === null ? '' : `-p${c.point}`}-${fmt(c.result.speed, 3)}ms`;
  }

  renderSummary(job, r, point) {
    const where = point === null ? `job ${shortId(job.id)}` : `point ${point + 1} of sweep ${shortId(job.id)}`;
    $('result-label').textContent = `${fmt(r.speed, 4)} m/s · ${optionsText(job.request)} · ${where}`;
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

  renderParameters(r) {
    const body = $('parameters').tBodies[0];
    body.replaceChildren();
    const p = r.parameters || {};
    for (const [key, symbol, meaning, unit] of PARAMETERS) {
      body.append(el('tr', { dataset: { parameter: key } },
        el('td', { class: 'symbol' }, ...richText(symbol)),
        el('td', { text: meaning }),
        el('td', { class: 'num', text: fmt(p[key], 5) }),
        el('td', { text: unit })));
    }
  }

  renderConstraints(r) {
    const body = $('constraints').tBodies[0];
    body.replaceChildren();
    const rows = (r.constraints || []).map((c) => ({ ...c, margin: c.kind === 'equality' ? -Math.abs(c.value) : -c.value }));
    rows.sort((a, b) => (a.satisfied === b.satisfied ? a.margin - b.margin : a.satisfied ? 1 : -1));
    for (const c of rows) {
      // `satisfied` and `feasible` share the engine's one tolerance
      const active = c.satisfied && c.kind !== 'equality' && Math.abs(c.value) < 1e-4;
      const status = !c.satisfied ? ['violated', 'status-bad'] : active ? ['active', 'status-active'] : ['holds', 'status-ok'];
      body.append(el('tr', { class: !c.satisfied ? 'violated' : active ? 'active' : '' },
        el('td', { text: String(c.level) }),
        el('td', { class: 'name', text: c.name }),
        el('td', { text: c.kind || 'inequality' }),
        el('td', { class: 'num', text: fmt(c.value, 4) }),
        el('td', { class: 'num', text: c.kind === 'equality' ? `|r| ${fmt(Math.abs(c.value), 3)}` : fmt(c.margin, 4) }),
        el('td', { class: status[1], text: (c.satisfied ? '✓ ' : '✗ ') + status[0] })));
    }
  }

  renderPlots(plots, defined, images) {
    const note = !defined ? 'No plots: the gait is undefined.'
      : !images ? 'This server draws no images (built without the render layer).' : '';
    $('plots-note').textContent = note;
    $('plots-note').hidden = !note;
    for (const [name, fig] of this.figures) {
      fig.hidden = !images;
      fig.querySelector('.plot-error')?.remove();
      const loaded = plots.find((p) => p.name === name);
      if (!loaded) continue;
      const old = fig.querySelector('img');
      if (loaded.img) {
        loaded.img.alt = old.alt;
        old.replaceWith(loaded.img);
      } else {
        old.removeAttribute('src');
        fig.append(el('p', { class: 'plot-error', text: loaded.error }));
      }
      // a download at a size made for reading and printing
      const w = Math.min(this.maxImage, 1600);
      const a = fig.querySelector('[data-plot-download]');
      a.href = artefactUrl(this.current.id, name, { point: this.current.point, width: w, height: Math.round((w * 3) / 4) });
      a.download = `${this.fileBase()}-${name}.png`;
      a.setAttribute('aria-label', `Download the plot ${name} (PNG, ${w} px wide)`);
    }
    this.showJointView();
  }

  // --- joint angles ------------------------------------------------------------------------

  showJointView() {
    const view = document.querySelector('input[name="joint-view"]:checked').value;
    $('joint-leg-view').hidden = view !== 'leg';
    $('joint-delta-view').hidden = view !== 'delta';
    if (view === 'leg' && this.current && this.current.trajectory) this.drawJoints(this.current.trajectory);
  }

  // The joint angles (docs/method.md §2) of each physical leg, continuous across the steps.
  drawJoints(traj) {
    const S = traj.samples || [];
    const series = (joint) => ['a', 'b'].map((leg) => ({
      label: `leg ${leg}`, color: LEG[leg], points: S.map((s) => [s.t, s.joint_angles[`${leg}_${joint}`]]),
    }));
    this.jointChart.draw({
      xLabel: 'time t (s)', legend: true,
      panels: [{ label: 'hip (rad)', series: series('hip') }, { label: 'knee (rad)', series: series('knee') }],
    });
    const a = $('joint-chart-download');
    a.download = `${this.fileBase()}-joint-angles.png`;
  }

  renderDownloads(job, r, point, defined) {
    const host = $('downloads');
    host.replaceChildren();
    const base = this.fileBase();
    const items = [[point === null ? 'Result (JSON)' : 'Sweep result (JSON)', artefactUrl(job.id, 'result'), `${point === null ? base : `gaitsynth-${shortId(job.id)}-sweep`}-result.json`, 'result']];
    if (defined) {
      items.push(['Trajectory (JSON)', artefactUrl(job.id, 'trajectory', { point }), `${base}-trajectory.json`, 'trajectory']);
      items.push(['Trajectory (CSV)', artefactUrl(job.id, 'csv', { point }), `${base}-trajectory.csv`, 'csv']);
      if (job.links && job.links.animation) items.push(['Animation (GIF)', artefactUrl(job.id, 'gif', { point }), `${base}.gif`, 'gif']);
    }
    for (const [label, href, name, kind] of items)
      host.append(el('li', {}, el('a', { href, download: name, dataset: { download: kind } }, label)));
  }
}
