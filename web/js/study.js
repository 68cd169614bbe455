// The design-study panel: up to two axes over numeric robot or limits fields and a list of speeds,
// on top of the design form's robot, limits, friction and solver; the grid of cells at one speed
// fills in while the study runs (each cell coloured by its C_Γ, ✕ where no feasible gait was
// found, with the limiting constraint in its tooltip); clicking a cell opens its gait.

import { request } from './api.js';
import { el, fmt } from './format.js';
import { describeError } from './problems.js';

const $ = (id) => document.getElementById(id);

// C_Γ at t ∈ [0, 1] of the grid's range: the colours of the server's heatmap (render/study_plots.cpp)
function colour(t) {
  const mix = (p, q, s) => p.map((v, i) => Math.round(v + (q[i] - v) * s));
  const low = [48, 18, 120], mid = [33, 145, 140], high = [250, 225, 40];
  const c = t < 0.5 ? mix(low, mid, 2 * t) : mix(mid, high, 2 * t - 1);
  return `rgb(${c[0]}, ${c[1]}, ${c[2]})`;
}

export class StudyPanel {
  // `form`: the design form (its robot, limits, friction and solver are the base); `open(id)`
  // opens the gait of a finished cell.
  constructor(form, { open }) {
    this.form = form;
    this.open = open;
    this.study = null;  // { id, doc, cells }
    this.timer = null;
    $('study-form').addEventListener('submit', (ev) => { ev.preventDefault(); this.submit(); });
    $('study-cancel').addEventListener('click', () => this.cancel());
    $('study-speed').addEventListener('change', () => this.draw());
  }

  // The numeric fields of the robot and limits documents, from GET /v1/limits.
  setFields(limitsDoc) {
    const fields = (limitsDoc && limitsDoc.fields) || [];
    for (const id of ['study-x-field', 'study-y-field']) {
      const select = $(id);
      select.replaceChildren();
      if (id === 'study-y-field') select.append(el('option', { value: '' }, '(none: one axis)'));
      for (const f of fields) {
        const path = `${f.document}.${f.path}`;
        select.append(el('option', { value: path }, `${path}${f.unit ? ` (${f.unit})` : ''}`));
      }
    }
    $('study-x-field').value = 'robot.links.torso.mass';
    $('study-y-field').value = 'robot.links.femur.length';
  }

  read() {
    const number = (id) => ($(id).value.trim() === '' ? NaN : Number($(id).value));
    const axes = [];
    for (const a of ['x', 'y']) {
      const field = $(`study-${a}-field`).value;
      if (!field) continue;
      axes.push({ field, from: number(`study-${a}-from`), to: number(`study-${a}-to`), steps: number(`study-${a}-steps`) });
    }
    const speeds = $('study-speeds').value.split(/[\s,]+/).filter((s) => s !== '').map(Number);
    const { body } = this.form.read();
    const base = {};
    for (const key of ['robot', 'limits', 'coulomb_friction', 'solver']) if (body[key] !== undefined) base[key] = body[key];
    return { base, axes, speeds };
  }

  message(text, error = false) {
    const m = $('study-status');
    m.textContent = text;
    m.classList.toggle('error', error);
  }

  async submit() {
    const body = this.read();
    let doc;
    try {
      doc = await request('POST', '/v1/studies', body);
    } catch (e) {
      this.message(describeError(e), true);  // the detail names every bad field
      return;
    }
    this.study = { id: doc.id, doc, cells: [] };
    const speed = $('study-speed');
    speed.replaceChildren(...doc.speeds.map((v) => el('option', { value: String(v) }, `${fmt(v, 3)} m/s`)));
    $('study-cancel').hidden = false;
    $('study-csv').href = `/v1/studies/${doc.id}/cells?format=csv`;
    $('study-csv').hidden = false;
    this.poll();
  }

  async poll() {
    clearTimeout(this.timer);
    const s = this.study;
    if (!s) return;
    try {
      const [doc, cells] = await Promise.all([
        request('GET', `/v1/studies/${s.id}`),
        request('GET', `/v1/studies/${s.id}/cells?page_size=1000`),
      ]);
      s.doc = doc;
      s.cells = cells.cells;
      this.draw();
      const c = doc.counts;
      const eta = doc.eta_s === null || doc.eta_s === undefined ? '' : ` · ETA ${fmt(doc.eta_s, 2)} s`;
      this.message(`Study ${doc.status}: ${c.done + c.failed + c.cancelled} of ${doc.cells} cells done, ${c.feasible} feasible, ` +
        `${c.running} running${doc.status === 'running' ? eta : ''}`);
      if (doc.status === 'succeeded' || doc.status === 'cancelled') {
        $('study-cancel').hidden = true;
        return;
      }
    } catch (e) {
      this.message(describeError(e), true);
    }
    this.timer = setTimeout(() => this.poll(), 700);
  }

  async cancel() {
    if (!this.study) return;
    try {
      await request('POST', `/v1/studies/${this.study.id}/cancel`);
    } catch (e) {
      this.message(describeError(e), true);
    }
  }

  // The grid at the chosen speed: rows the second axis (or one row), columns the first.
  draw() {
    const s = this.study;
    const table = $('study-grid');
    if (!s) { table.hidden = true; return; }
    const axes = s.doc.axes;
    const speed = Number($('study-speed').value);
    const xs = axes[0] ? axes[0].values : [null];
    const ys = axes[1] ? axes[1].values : [null];
    const at = new Map();
    let lo = Infinity, hi = -Infinity;
    for (const c of s.cells) {
      if (c.speed !== speed) continue;
      const key = `${axes[0] ? c.values[axes[0].field] : ''}|${axes[1] ? c.values[axes[1].field] : ''}`;
      at.set(key, c);
      if (c.feasible && Number.isFinite(c.criterion)) { lo = Math.min(lo, c.criterion); hi = Math.max(hi, c.criterion); }
    }
    const head = el('tr', {}, el('th', { scope: 'col' }, axes[1] ? `${axes[1].field} \\ ${axes[0] ? axes[0].field : ''}` : (axes[0] ? axes[0].field : '')),
      ...xs.map((x) => el('th', { scope: 'col', class: 'num' }, x === null ? '' : fmt(x, 4))));
    const rows = ys.map((y) => el('tr', {}, el('th', { scope: 'row', class: 'num' }, y === null ? '' : fmt(y, 4)),
      ...xs.map((x) => {
        const c = at.get(`${x === null ? '' : x}|${y === null ? '' : y}`);
        const td = el('td', { class: 'study-cell' });
        if (!c) return td;
        td.dataset.index = String(c.index);
        td.dataset.status = c.status;
        if (c.status === 'succeeded') {
          const t = hi > lo ? (c.criterion - lo) / (hi - lo) : 0.5;
          td.dataset.feasible = String(c.feasible);
          if (c.feasible) td.style.background = colour(t);
          const button = el('button', { type: 'button', class: c.feasible ? 'cell-open' : 'cell-open infeasible',
            title: c.feasible ? `C_Γ ${fmt(c.criterion, 5)} N²·m·s · step ${fmt(c.step_length, 3)} m · click to open its gait`
              : `no feasible gait: ${c.limiting_constraint || 'undefined'} · click to open the best gait found` },
          c.feasible ? fmt(c.criterion, 4) : '✕');
          button.addEventListener('click', () => this.open(c.job));
          td.append(button);
        } else {
          td.textContent = c.status === 'running' ? '…' : c.status === 'queued' ? '' : c.status;
        }
        return td;
      })));
    table.replaceChildren(el('caption', {}, `C_Γ (N²·m·s) at ${fmt(speed, 3)} m/s; click a cell to open its gait`),
      el('thead', {}, head), el('tbody', {}, ...rows));
    table.hidden = false;
  }
}
