// The progress panel: the focused job's status, an estimated percentage, the constraint stage and
// the convergence chart (criterion and largest violation against the evaluations). A running job's
// trace comes from its progress events; a finished one shows the history stored with it
// (`result_summary.convergence`), so a reopened job shows how it converged.

import { api } from './api.js';
import { Chart } from './chart.js';
import { el, fmt, fmtUnit, shortId } from './format.js';
import { FINISHED } from './jobs.js';
import { describeError } from './problems.js';

const $ = (id) => document.getElementById(id);

// The constraint levels the optimizer satisfies one after another (docs/method.md).
export const LEVELS = [
  'the three configurations exist and α decreases',
  'legs long enough in double support',
  'joint stops',
  'α̇ < 0 in double support',
  'f > 0 and α̇ < 0 in single support',
  'every limit (the full problem)',
];

// The verification tolerance of the scaled constraint rows, drawn as a guide.
const TOLERANCE = 1e-5;

export function jobTitle(doc) {
  const r = doc.request || {};
  if (doc.kind === 'simulation')
    return `Simulation of job ${String(r.source_job || '').slice(0, 8)} · ${r.half_steps ?? 20} half steps`;
  const friction = r.coulomb_friction === false ? 'no Coulomb friction' : 'Coulomb friction';
  const what = doc.kind === 'sweep'
    ? `Sweep of ${r.speeds.length} speeds, ${fmt(r.speeds[0], 3)}–${fmt(r.speeds[r.speeds.length - 1], 3)} m/s`
    : `Gait at ${fmt(r.speed, 4)} m/s`;
  return `${what} · ${optionsText(r, friction)}`;
}

// "Coulomb friction · custom robot" — what sets a job apart from the defaults.
export function optionsText(request, friction) {
  const r = request || {};
  const f = friction ?? (r.coulomb_friction === false ? 'no Coulomb friction' : 'Coulomb friction');
  const custom = [r.robot && 'custom robot', r.limits && 'custom limits'].filter(Boolean).join(', ');
  return `${f}${custom ? ' · ' + custom : ''}`;
}

export class ProgressPanel {
  constructor(store) {
    this.store = store;
    this.focused = null;        // id of the job in the panel
    this.traces = new Map();    // id → { criterion, violation, offset, lastEval, maxPercent }
    this.chart = new Chart($('progress-chart'), { emptyText: 'Waiting for progress…' });
    store.addEventListener('update', (ev) => this.onUpdate(ev.detail));
    store.addEventListener('end', (ev) => { if (ev.detail.id === this.focused) this.render(ev.detail); });
    store.addEventListener('gone', (ev) => { if (ev.detail === this.focused) $('job-message').textContent = 'This job was deleted.'; });
    $('cancel').addEventListener('click', () => this.cancel());
  }

  trace(id) {
    let t = this.traces.get(id);
    if (!t) {
      t = { criterion: [], violation: [], offset: 0, lastEval: -1, maxPercent: 0 };
      this.traces.set(id, t);
    }
    return t;
  }

  onUpdate(doc) {
    const p = doc.progress;
    if (p && doc.status === 'running') {
      const t = this.trace(doc.id);
      // evaluations restart at each optimization of a sweep or a restart: keep the x axis growing
      if (p.evaluations < t.lastEval) t.offset += t.lastEval;
      if (p.evaluations !== t.lastEval) {
        t.lastEval = p.evaluations;
        const x = t.offset + p.evaluations;
        if (p.criterion !== null && Number.isFinite(p.criterion)) t.criterion.push([x, p.criterion]);
        if (p.max_violation !== null && Number.isFinite(p.max_violation)) t.violation.push([x, Math.max(p.max_violation, 1e-9)]);
      }
    }
    if (this.focused === doc.id) this.render(doc);
  }

  focus(doc) {
    this.focused = doc.id;
    $('progress-empty').hidden = true;
    $('progress-body').hidden = false;
    this.render(doc);
  }

  percentOf(doc) {
    if (doc.status === 'succeeded') return 100;
    if (doc.status === 'queued') return 0;
    const t = this.trace(doc.id);
    const p = doc.progress;
    if (!p) return t.maxPercent;
    // An estimate (an optimizer has no known end): levels 0–4 fill the first quarter, the full
    // problem (level 5) the rest, approaching 99 % as its iterations grow; random starts share it.
    const solver = (doc.request && doc.request.solver) || {};
    const starts = 1 + (solver.multistart || 0);
    const stage = p.level < 5 ? (0.25 * Math.max(0, p.level)) / 5 : 0.25 + 0.74 * (1 - Math.exp(-p.iteration / 100));
    let frac = (Math.min(p.start || 0, starts - 1) + stage) / starts;
    if (doc.kind === 'sweep') {
      // the finished speeds, and the one under way
      if (!Array.isArray(p.points)) return null;
      const done = p.points.filter(Boolean).length;
      frac = (done + frac) / doc.request.speeds.length;
    }
    const pct = Math.min(99, Math.max(1, Math.round(frac * 100)));
    if (doc.status === 'running') t.maxPercent = Math.max(t.maxPercent, pct);
    return t.maxPercent;
  }

  // The points to draw: the live trace, or the history stored with a finished job.
  series(doc) {
    const t = this.trace(doc.id);
    const stored = doc.result_summary && doc.result_summary.convergence;
    if (FINISHED.has(doc.status) && Array.isArray(stored) && stored.length > t.criterion.length) {
      return {
        criterion: stored.filter((q) => Number.isFinite(q[1])).map((q) => [q[0], q[1]]),
        violation: stored.filter((q) => Number.isFinite(q[2])).map((q) => [q[0], Math.max(q[2], 1e-9)]),
        stored: true,
      };
    }
    return { criterion: t.criterion, violation: t.violation, stored: false };
  }

  render(doc) {
    $('job-label').textContent = `${jobTitle(doc)} · job ${shortId(doc.id)}` +
      (doc.request && doc.request.warm_start ? ` (warm start from ${shortId(doc.request.warm_start)})` : '');
    const badge = $('job-status');
    badge.textContent = doc.cancel_requested && !FINISHED.has(doc.status) ? `${doc.status}, cancelling` : doc.status;
    badge.dataset.status = doc.status;
    const pct = this.percentOf(doc);
    const bar = $('job-progress');
    if (pct === null) {
      bar.removeAttribute('value');  // indeterminate
      $('job-percent').textContent = '…';
    } else {
      bar.value = pct;
      $('job-percent').textContent = `${pct} %`;
    }
    const p = doc.progress;
    const level = $('p-level');
    level.textContent = p ? `${p.level} of 5: ${LEVELS[p.level] || ''}` : '–';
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
    const { criterion, violation, stored } = this.series(doc);
    this.chart.draw({
      xLabel: stored ? 'evaluations (history stored with the job)' : 'evaluations',
      emptyText: FINISHED.has(doc.status) ? 'No progress was recorded for this job' : 'Waiting for progress…',
      panels: [
        { label: 'C_Γ', robust: true, series: [{ label: 'criterion', color: '#1f5fbf', points: criterion }] },
        { label: 'max violation', log: true, floor: 1e-9, guides: [{ y: TOLERANCE, label: 'tolerance' }],
          series: [{ label: 'violation', color: '#b3261e', points: violation }] },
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
    // a finished job has nothing to cancel: no button rather than a disabled one
    $('cancel').hidden = FINISHED.has(doc.status);
    $('cancel').disabled = false;
  }

  async cancel() {
    const id = this.focused;
    if (!id) return;
    $('cancel').disabled = true;
    $('job-message').textContent = 'Cancelling…';
    try {
      const doc = await api.cancel(id);
      this.store.update(doc);
      if (FINISHED.has(doc.status)) {
        this.store.unwatch(id);
        this.store.end(doc);
      }
    } catch (e) {
      $('job-message').textContent = `Could not cancel: ${describeError(e)}`;
      $('cancel').disabled = false;
    }
  }
}

export { el };
