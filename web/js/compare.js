// Two gaits side by side: the one pinned ("A") and the one on display ("B"). Their curves overlaid
// (convergence of the criterion, motor torques and α over time, from the trajectories the page
// already has) and their 18 parameters in one table.

import { Chart } from './chart.js';
import { el, fmt, richText, shortId } from './format.js';
import { PARAMETERS } from './parameters.js';

const $ = (id) => document.getElementById(id);
const A = '#1f5fbf', B = '#d9730d';

export class ComparePanel {
  constructor(gaitView) {
    this.view = gaitView;
    this.pinned = null;  // the `current` of the gait view when pinned
    this.charts = {
      convergence: new Chart($('compare-convergence'), { emptyText: 'No stored convergence history for these gaits' }),
      torques: new Chart($('compare-torques'), { emptyText: 'No trajectories' }),
      alpha: new Chart($('compare-alpha'), { emptyText: 'No trajectories' }),
    };
    $('pin').addEventListener('click', () => this.pin());
    $('unpin').addEventListener('click', () => this.unpin());
    gaitView.addEventListener('shown', () => this.render());
  }

  pin() {
    if (!this.view.current) return;
    this.pinned = this.view.current;
    this.render();
  }

  unpin() {
    this.pinned = null;
    this.render();
  }

  label(g) {
    return `${fmt(g.result.speed, 4)} m/s (${g.point === null ? `job ${shortId(g.id)}` : `sweep ${shortId(g.id)} point ${g.point + 1}`})`;
  }

  render() {
    const a = this.pinned, b = this.view.current;
    const same = a && b && a.id === b.id && a.point === b.point;
    $('pin-note').textContent = !a ? 'Pin this gait, then open another one to compare the two.'
      : same ? `Pinned. Open another gait (history or sweep) to compare it with this one.`
        : `Comparing with the pinned gait at ${this.label(a)}.`;
    $('unpin').hidden = !a;
    $('compare').hidden = !a || !b || same;
    if ($('compare').hidden) return;
    $('compare-a').textContent = `A: ${this.label(a)}`;
    $('compare-b').textContent = `B: ${this.label(b)}`;
    this.renderTable(a, b);
    this.drawCurves(a, b);
  }

  renderTable(a, b) {
    const body = $('compare-parameters').tBodies[0];
    body.replaceChildren();
    const row = (symbol, unit, va, vb, key) => el('tr', { dataset: { parameter: key } },
      el('td', { class: 'symbol' }, ...richText(symbol)), el('td', { text: unit }),
      el('td', { class: 'num', text: fmt(va, 5) }), el('td', { class: 'num', text: fmt(vb, 5) }),
      el('td', { class: 'num', text: Number.isFinite(va) && Number.isFinite(vb) ? fmt(vb - va, 3) : '–' }));
    body.append(row('C_Γ', 'N²·m·s', a.result.criterion, b.result.criterion, 'criterion'));
    body.append(row('v', 'm/s', a.result.speed, b.result.speed, 'speed'));
    const pa = a.result.parameters || {}, pb = b.result.parameters || {};
    for (const [key, symbol, , unit] of PARAMETERS) body.append(row(symbol, unit, pa[key], pb[key], key));
  }

  drawCurves(a, b) {
    const conv = (g) => {
      const h = g.point === null && g.job.result_summary && g.job.result_summary.convergence;
      return Array.isArray(h) ? h.filter((q) => Number.isFinite(q[1])).map((q) => [q[0], q[1]]) : [];
    };
    this.charts.convergence.draw({
      xLabel: 'evaluations', legend: true,
      panels: [{ label: 'C_Γ', robust: true, series: [
        { label: 'A', color: A, points: conv(a) }, { label: 'B', color: B, points: conv(b), dash: [6, 4] }] }],
    });
    const samples = (g) => (g.trajectory && g.trajectory.samples) || [];
    const torque = (g, joint, colour, dash, name) => ({
      label: name, color: colour, dash,
      points: samples(g).map((s) => [s.t, s.motor_torques[joint]]),
    });
    this.charts.torques.draw({
      xLabel: 'time t (s)', legend: true,
      panels: [
        { label: 'a hip Γ (N·m)', series: [torque(a, 'a_hip', A, null, 'A'), torque(b, 'a_hip', B, [6, 4], 'B')] },
        { label: 'a knee Γ (N·m)', series: [torque(a, 'a_knee', A, null, ''), torque(b, 'a_knee', B, [6, 4], '')] },
      ],
    });
    const alpha = (g, colour, dash, name) => ({ label: name, color: colour, dash, points: samples(g).map((s) => [s.t, s.q[0]]) });
    this.charts.alpha.draw({
      xLabel: 'time t (s)', legend: true,
      panels: [{ label: 'α (rad)', series: [alpha(a, A, null, 'A'), alpha(b, B, [6, 4], 'B')] }],
    });
  }
}
