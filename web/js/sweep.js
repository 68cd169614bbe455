// The speed sweep: its form, the live chart of C_Γ against speed (hover for a point's values,
// click near a point to open its gait) and the table of points.

import { api, artefactUrl } from './api.js';
import { Chart } from './chart.js';
import { el, fmt, richText } from './format.js';
import { FINISHED } from './jobs.js';
import { ProblemBox, describeError } from './problems.js';

const $ = (id) => document.getElementById(id);

export class SweepPanel extends EventTarget {
  // `submit(body)`: how the page submits (the form's options); `open(id, point)`: opens a gait.
  constructor(store, errors, jobForm, { open, onSubmitted }) {
    super();
    this.store = store;
    this.jobForm = jobForm;
    this.open = open;
    this.onSubmitted = onSubmitted;
    this.sweep = null;  // { id, speeds, points (once finished), provisional, index, selected }
    this.maxSpeeds = 200;
    this.chart = new Chart($('sweep-chart'), { emptyText: 'Run a sweep to see C_Γ against speed' });
    this.box = new ProblemBox($('sweep-form-error'), $('sweep-form'), errors);
    const speedsError = $('speeds-error');
    errors.register('speeds', { input: $('sweep-from'), error: speedsError, container: $('sweep-form') });
    errors.register('speeds.from', { input: $('sweep-from'), error: speedsError, container: $('sweep-from') });
    errors.register('speeds.to', { input: $('sweep-to'), error: speedsError, container: $('sweep-to') });
    errors.register('speeds.step', { input: $('sweep-step'), error: speedsError, container: $('sweep-step') });
    for (const id of ['sweep-from', 'sweep-to', 'sweep-step']) $(id).addEventListener('input', () => this.updateCount());
    this.updateCount();
    $('sweep-form').addEventListener('submit', (ev) => { ev.preventDefault(); this.submit(); });
    $('sweep-cancel').addEventListener('click', () => this.cancel());
    $('sweep-chart').addEventListener('click', (ev) => {
      const s = this.sweep;
      if (!s || !s.points) return;
      const m = this.chart.hit(ev.clientX, ev.clientY, (k) => k.series === 1);
      if (m && s.points[m.index] && s.points[m.index].defined !== false) this.openPoint(m.index);
    });
    this.chart.enableTooltip($('sweep-tip'), (m) => {
      const p = m.point[2];
      const open = this.sweep && this.sweep.points && p && p.defined !== false ? ' · click to open' : '';
      return `${fmt(m.point[0], 4)} m/s · C_Γ ${fmt(m.point[1], 5)}${p ? (p.feasible ? ' · feasible' : ' · infeasible') : ' · provisional'}${open}`.replace('C_Γ', 'CΓ');
    }, (k) => k.series >= 1);
    store.addEventListener('update', (ev) => this.onUpdate(ev.detail));
    store.addEventListener('end', (ev) => { if (this.sweep && this.sweep.id === ev.detail.id) this.finish(ev.detail); });
    this.draw();
  }

  // Each input's problem names it (From, To or Step), so the right field is marked.
  read() {
    const value = (id) => $(id).value.trim() === '' ? NaN : Number($(id).value);
    const from = value('sweep-from'), to = value('sweep-to'), step = value('sweep-step');
    const problems = [];
    if (!Number.isFinite(from)) problems.push({ field: 'speeds.from', message: 'From: enter a speed' });
    if (!Number.isFinite(to)) problems.push({ field: 'speeds.to', message: 'To: enter a speed' });
    if (!Number.isFinite(step) || step <= 0) problems.push({ field: 'speeds.step', message: 'Step: must be a positive speed' });
    else if (Number.isFinite(from) && Number.isFinite(to) && to < from) problems.push({ field: 'speeds.to', message: 'To: must be at least From' });
    if (problems.length) return { problems };
    const speeds = [];
    for (let i = 0; ; i++) {
      const v = Number((from + i * step).toFixed(9));
      if (v > to + step * 1e-6) break;
      if (speeds.length >= this.maxSpeeds) {
        return { problems: [{ field: 'speeds.step', message: `Step: more than ${this.maxSpeeds} speeds (the server's limit); take a larger step` }] };
      }
      speeds.push(v);
    }
    return { speeds, problems };
  }

  updateCount() {
    const { speeds } = this.read();
    $('sweep-count').textContent = speeds ? `${speeds.length} speed${speeds.length === 1 ? '' : 's'}.` : '';
  }

  async submit() {
    const { speeds, problems } = this.read();
    if (problems.length) { this.box.showLocal(problems); return; }
    const { body, problems: formProblems } = this.jobForm.read();
    const relevant = formProblems.filter((p) => p.field !== 'speed');
    if (relevant.length) { this.box.showLocal(relevant); return; }
    delete body.speed;
    body.speeds = speeds;
    let doc;
    try {
      doc = await api.submitSweep(body);
    } catch (e) {
      this.box.show(e);
      return;
    }
    this.box.clear();
    this.store.remember(doc);
    this.start(doc);
    this.onSubmitted(doc);
    this.store.watch(doc);
  }

  async cancel() {
    if (!this.sweep) return;
    try { this.store.update(await api.cancel(this.sweep.id)); } catch (e) { $('sweep-status').textContent = describeError(e); }
  }

  start(doc) {
    this.sweep = { id: doc.id, speeds: doc.request.speeds, points: null, provisional: [], index: 0, selected: null };
    $('sweep-table').hidden = true;
    document.querySelector('figure.sweep-plot')?.remove();
    this.renderStatus(doc);
    this.draw();
  }

  onUpdate(doc) {
    const s = this.sweep;
    if (!s || s.id !== doc.id) return;
    const p = doc.progress;
    if (p && doc.status === 'running') {
      // the speed under way, and every speed (null until solved)
      if (Number.isInteger(p.point)) s.index = Math.min(s.speeds.length - 1, Math.max(0, p.point));
      if (Array.isArray(p.points))
        s.provisional = p.points.map((q) => (q && Number.isFinite(q.criterion) ? { criterion: q.criterion, feasible: q.feasible } : null));
      this.draw();
    }
    this.renderStatus(doc);
  }

  // "3 of 8 done · solving 0.6 m/s": the points are solved outward from the easiest speed, not in
  // order, so the count of finished ones is what measures progress.
  renderStatus(doc) {
    const s = this.sweep;
    const running = !FINISHED.has(doc.status);
    $('sweep-cancel').hidden = !running;
    $('sweep-submit').disabled = running;
    const p = doc.progress || {};
    const done = Array.isArray(p.points) ? p.points.filter(Boolean).length : 0;
    const text = {
      queued: 'Sweep queued…',
      running: Array.isArray(p.points)
        ? `Sweep running: ${done} of ${s.speeds.length} done` +
          (Number.isInteger(p.point) && !p.points[p.point] ? ` · solving ${fmt(s.speeds[s.index], 3)} m/s…` : '…')
        : `Sweep of ${s.speeds.length} speeds running (${fmt(p.elapsed_s || 0, 2)} s)…`,
      succeeded: `Sweep finished: ${doc.result_summary ? `${doc.result_summary.feasible_points} of ${doc.result_summary.points} speeds feasible` : ''}. Click a point to open its gait.`,
      failed: `Sweep failed: ${doc.error || ''}`,
      cancelled: 'Sweep cancelled.',
    }[doc.status];
    $('sweep-status').textContent = text;
  }

  async finish(doc) {
    this.renderStatus(doc);
    if (doc.status !== 'succeeded') { this.draw(); return; }
    try {
      const result = await api.result(doc.id);
      if (!this.sweep || this.sweep.id !== doc.id) return;
      this.sweep.points = result.points;
    } catch (e) {
      $('sweep-status').textContent = `Could not load the sweep: ${describeError(e)}`;
      return;
    }
    this.draw();
    this.renderTable(doc);
  }

  draw() {
    const s = this.sweep;
    if (!s) { this.chart.draw({ panels: [] }); return; }
    const final = s.points ? s.points.map((p) => [p.speed, p.defined === false ? NaN : p.criterion, p]) : [];
    const prov = s.points ? [] : s.provisional.map((p, i) => (p ? [s.speeds[i], p.criterion] : null)).filter(Boolean);
    const xMin = s.speeds[0] - 0.02, xMax = s.speeds[s.speeds.length - 1] + 0.02;
    this.chart.draw({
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

  renderTable(doc) {
    const s = this.sweep;
    const body = $('sweep-table').tBodies[0];
    body.replaceChildren();
    s.points.forEach((p, i) => {
      const open = el('button', { type: 'button', class: 'secondary small', text: 'Open', 'aria-label': `Open the gait at ${p.speed} m/s`,
        disabled: p.defined === false, onclick: () => this.openPoint(i) });
      body.append(el('tr', { dataset: { point: i } },
        el('td', { class: 'num', text: fmt(p.speed, 4) }),
        el('td', { class: 'num', text: fmt(p.criterion, 6) }),
        el('td', { class: p.feasible ? 'status-ok' : 'status-bad', text: p.feasible ? 'yes' : 'no' }),
        el('td', {}, open)));
    });
    $('sweep-table').hidden = false;
    const job = this.store.get(doc.id) || doc;
    if (job.links && job.links.plots && job.links.plots['criterion-speed']) {
      const img = el('img', { src: artefactUrl(doc.id, 'criterion-speed'), alt: 'C_Γ against speed, as drawn by the server'.replace('C_Γ', 'CΓ') });
      $('sweep-table').parentElement.after(el('figure', { class: 'sweep-plot plots' }, img,
        el('figcaption', {}, ...richText('C_Γ against speed, as the server draws it'))));
    }
  }

  select(point) {
    if (!this.sweep) return;
    this.sweep.selected = point;
    this.draw();
  }

  openPoint(i) {
    this.select(i);
    this.open(this.sweep.id, i);
  }

  // Shows a sweep job in the panel (from the history or the address).
  async show(doc) {
    this.start(doc);
    if (doc.status === 'succeeded') await this.finish(doc);
    else this.store.watch(doc);
  }
}
