// The job form: the robot's fields are built from the document the server reports
// (GET /v1/robots/rabbit), the limits from the SPEC §3 defaults (the server has no endpoint for
// them), the solver options are optional. Every input is registered under the request path it
// fills ("robot.links.torso.mass", "limits.torque_template[1][0]"), so a problem+json `field`
// from the server lands next to the input it names.

import { el, fmt } from './format.js';

// SPEC §3 / README "Documents and limits": the defaults of gaitsynth.limits/1.
export const DEFAULT_LIMITS = {
  torque_template: [[0, 140], [12, 140]],
  max_joint_rate: 12,
  friction_coefficient: 0.7,
  min_normal_force: 20,
  swing_clearance: 0.05,
  joint_stops: {
    hip: { min: -4.537856055, max: -1.919862177 },
    knee: { min: -4.01425728, max: -2.21656815 },
  },
  leg_reach_margin: 0.002,
  min_alpha_rate: 0.02,
};

const ROBOT_GROUPS = [
  { legend: 'Torso', prefix: 'links.torso.' },
  { legend: 'Femur (each leg)', prefix: 'links.femur.' },
  { legend: 'Tibia (each leg)', prefix: 'links.tibia.' },
  { legend: 'Joints and gravity', prefix: '' },  // everything else
];

const LINK_FIELD = {
  length: ['Length', 'm'],
  mass: ['Mass', 'kg'],
  com: ['CoM distance', 'm'],
  inertia: ['Inertia about CoM', 'kg·m²'],
};

const ROBOT_META = {
  gravity: ['Gravity', 'm/s²'],
  rotor_inertia: ['Rotor inertia (reflected, per joint)', 'kg·m²'],
  'friction.coulomb.hip': ['Coulomb friction Γs, hips', 'N·m'],
  'friction.coulomb.knee': ['Coulomb friction Γs, knees', 'N·m'],
  'friction.viscous.hip': ['Viscous friction Fv, hips', 'N·m·s/rad'],
  'friction.viscous.knee': ['Viscous friction Fv, knees', 'N·m·s/rad'],
};

const LIMIT_META = {
  friction_coefficient: ['Friction coefficient μ', ''],
  min_normal_force: ['Minimum normal force', 'N'],
  swing_clearance: ['Swing clearance y_max', 'm'],
  max_joint_rate: ['Maximum joint rate |ω|', 'rad/s'],
  'joint_stops.hip.min': ['Hip stop, lower (δ2, δ2−δ3)', 'rad'],
  'joint_stops.hip.max': ['Hip stop, upper', 'rad'],
  'joint_stops.knee.min': ['Knee stop, lower (δ1, δ4)', 'rad'],
  'joint_stops.knee.max': ['Knee stop, upper', 'rad'],
  leg_reach_margin: ['Leg reach margin', ''],
  min_alpha_rate: ['Minimum |α̇|', 'rad/s'],
};

function flatten(obj, prefix = '', out = {}) {
  for (const [k, v] of Object.entries(obj || {})) {
    const path = prefix ? `${prefix}.${k}` : k;
    if (v && typeof v === 'object' && !Array.isArray(v)) flatten(v, path, out);
    else out[path] = v;
  }
  return out;
}

function setPath(obj, path, value) {
  const keys = path.split('.');
  let o = obj;
  for (const k of keys.slice(0, -1)) o = o[k] ??= {};
  o[keys[keys.length - 1]] = value;
}

export function stableJson(v) {
  if (Array.isArray(v)) return `[${v.map(stableJson).join(',')}]`;
  if (v && typeof v === 'object')
    return `{${Object.keys(v).sort().map((k) => `${JSON.stringify(k)}:${stableJson(v[k])}`).join(',')}}`;
  return JSON.stringify(v);
}

function idFor(path) { return 'f-' + path.replace(/[^A-Za-z0-9]+/g, '-'); }

// Where messages for a path go: exact registration, else the nearest registered parent
// ("robot.links.torso.mass" → "robot.links.torso" → "robot"), else nothing.
export class ErrorRegistry {
  constructor() {
    this.targets = new Map();  // path → { input?, error, container, details? }
    this.shown = [];
  }

  register(path, target) { this.targets.set(path, target); }
  unregisterPrefix(prefix) {
    for (const k of [...this.targets.keys()]) if (k.startsWith(prefix)) this.targets.delete(k);
  }

  find(path) {
    let p = path || '';
    while (p) {
      if (this.targets.has(p)) return this.targets.get(p);
      const cut = Math.max(p.lastIndexOf('.'), p.lastIndexOf('['));
      if (cut <= 0) break;
      p = p.slice(0, cut);
    }
    return p && this.targets.has(p) ? this.targets.get(p) : null;
  }

  clear() {
    for (const t of this.shown) {
      t.error.hidden = true;
      t.error.textContent = '';
      if (t.input) t.input.removeAttribute('aria-invalid');
    }
    this.shown = [];
  }

  // Shows `message` next to the input for `path`; returns the element to focus, or null.
  show(path, message) {
    const t = this.find(path);
    if (!t) return null;
    t.error.textContent = message;
    t.error.hidden = false;
    if (t.input) t.input.setAttribute('aria-invalid', 'true');
    for (let d = t.error.closest('details'); d; d = d.parentElement.closest('details')) d.open = true;
    this.shown.push(t);
    return t.input || t.container;
  }
}

// The message without its leading "path: " (the field it sits next to already says where).
export function messageOf(detail, field) {
  if (field && detail.startsWith(field + ': ')) return detail.slice(field.length + 2);
  return detail;
}

export class JobForm {
  constructor(errors) {
    this.errors = errors;
    this.robotDefaults = null;
    this.numberInputs = new Map();  // path → { input, def }
    this.templateRows = [];
    this.speed = document.getElementById('speed');
    this.slider = document.getElementById('speed-slider');
    this.coulomb = document.getElementById('coulomb');
    const reg = (path, inputId, errorId, container) => errors.register(path, {
      input: inputId && document.getElementById(inputId),
      error: document.getElementById(errorId),
      container: container || document.getElementById(inputId),
    });
    reg('speed', 'speed', 'speed-error');
    reg('warm_start', 'speed-slider', 'speed-error');
    reg('coulomb_friction', 'coulomb', 'coulomb_friction-error');
    reg('robot', null, 'robot-error', document.getElementById('robot-section'));
    reg('limits', null, 'limits-error', document.getElementById('limits-section'));
    reg('solver', null, 'solver-error', document.getElementById('solver-section'));
    this.speed.addEventListener('input', () => {
      const v = Number(this.speed.value);
      if (this.speed.value !== '' && Number.isFinite(v)) this.slider.value = String(v);
    });
    document.getElementById('robot-reset').addEventListener('click', () => this.resetSection('robot.'));
    document.getElementById('limits-reset').addEventListener('click', () => {
      this.resetSection('limits.');
      this.setTemplate(DEFAULT_LIMITS.torque_template);
    });
    this.buildLimits();
    this.buildSolver();
  }

  // --- building ---------------------------------------------------------------------------

  numberField(path, label, unit, def, { placeholder } = {}) {
    const id = idFor(path);
    const input = el('input', { id, type: 'number', step: 'any', inputmode: 'decimal', 'aria-describedby': `${id}-error` });
    if (def !== undefined && def !== null) input.value = String(def);
    if (placeholder !== undefined) input.placeholder = placeholder;
    const error = el('p', { id: `${id}-error`, class: 'field-error', hidden: true });
    const container = el('div', { class: 'field', dataset: { path } },
      el('label', { for: id }, label, unit ? ' ' : '', unit ? el('span', { class: 'unit', text: unit }) : null),
      input, error);
    this.errors.register(path, { input, error, container });
    this.numberInputs.set(path, { input, def, container });
    input.addEventListener('input', () => this.markChanged());
    return container;
  }

  setRobot(robot) {
    this.robotDefaults = robot;
    const host = document.getElementById('robot-fields');
    host.replaceChildren();
    this.errors.unregisterPrefix('robot.');
    for (const k of [...this.numberInputs.keys()]) if (k.startsWith('robot.')) this.numberInputs.delete(k);
    const leaves = Object.entries(flatten(robot)).filter(([, v]) => typeof v === 'number');
    const used = new Set();
    for (const g of ROBOT_GROUPS) {
      const mine = leaves.filter(([p]) => !used.has(p) && p.startsWith(g.prefix));
      // the documented order (length, mass, CoM, inertia; the joints' table order), then the rest
      const order = g.prefix ? Object.keys(LINK_FIELD).map((k) => g.prefix + k) : Object.keys(ROBOT_META);
      const rank = (p) => (order.indexOf(p) < 0 ? order.length : order.indexOf(p));
      mine.sort((a, b) => rank(a[0]) - rank(b[0]));
      if (!mine.length) continue;
      const fs = el('fieldset', { dataset: { path: `robot.${g.prefix.replace(/\.$/, '')}` } }, el('legend', { text: g.legend }));
      const grid = el('div', { class: 'grid-fields' });
      for (const [p, v] of mine) {
        used.add(p);
        let label, unit;
        if (g.prefix) {
          const key = p.slice(g.prefix.length);
          [label, unit] = LINK_FIELD[key] || [key, ''];
          if (key === 'com') label = g.prefix.includes('tibia') ? 'CoM from knee' : 'CoM from hip';
        } else {
          [label, unit] = ROBOT_META[p] || [p, ''];
        }
        grid.append(this.numberField(`robot.${p}`, label, unit, v));
      }
      fs.append(grid);
      if (g.prefix) {
        const linkPath = `robot.${g.prefix.slice(0, -1)}`;
        const err = el('p', { class: 'field-error', hidden: true });
        fs.append(err);
        this.errors.register(linkPath, { error: err, container: fs });
      }
      host.append(fs);
    }
    this.markChanged();
  }

  buildLimits() {
    const host = document.getElementById('limits-fields');
    const tpl = el('fieldset', { dataset: { path: 'limits.torque_template' } },
      el('legend', { text: 'Motor template Γmax(|ω|), a polyline' }));
    const table = el('table', { class: 'template-table' },
      el('thead', {}, el('tr', {}, el('th', { scope: 'col', text: '|ω| (rad/s)' }), el('th', { scope: 'col', text: 'Γmax (N·m)' }),
        el('th', { scope: 'col' }, el('span', { class: 'visually-hidden', text: 'Remove' })))),
      el('tbody'));
    this.templateBody = table.tBodies[0];
    const tplError = el('p', { class: 'field-error', hidden: true, id: 'f-limits-torque_template-error' });
    const add = el('button', { type: 'button', class: 'secondary small', text: 'Add a point',
      onclick: () => { const last = this.readTemplateRaw().at(-1) || [0, 140]; this.addTemplateRow([Number(last[0]) + 1, last[1]]); this.markChanged(); } });
    tpl.append(table, tplError, add);
    this.errors.register('limits.torque_template', { error: tplError, container: tpl });
    this.setTemplate(DEFAULT_LIMITS.torque_template);

    const contact = el('fieldset', {}, el('legend', { text: 'Contact and swing foot' }),
      el('div', { class: 'grid-fields' },
        ['friction_coefficient', 'min_normal_force', 'swing_clearance'].map((p) =>
          this.numberField(`limits.${p}`, LIMIT_META[p][0], LIMIT_META[p][1], DEFAULT_LIMITS[p]))));
    const joints = el('fieldset', {}, el('legend', { text: 'Joints' }),
      el('div', { class: 'grid-fields' }, this.numberField('limits.max_joint_rate', ...LIMIT_META.max_joint_rate, DEFAULT_LIMITS.max_joint_rate)));
    const flat = flatten(DEFAULT_LIMITS);
    const more = el('details', { class: 'section' }, el('summary', { text: 'More limits (joint stops, reach, α̇)' }),
      el('div', { class: 'grid-fields' },
        ['joint_stops.hip.min', 'joint_stops.hip.max', 'joint_stops.knee.min', 'joint_stops.knee.max', 'leg_reach_margin', 'min_alpha_rate']
          .map((p) => this.numberField(`limits.${p}`, LIMIT_META[p][0], LIMIT_META[p][1], flat[p]))),
      el('p', { class: 'help', text: 'Joint stops in the paper\'s convention (upright: δ = (−π, −π, 0, −π)).' }));
    host.append(tpl, contact, joints, more);
  }

  setTemplate(points) {
    this.templateBody.replaceChildren();
    this.errors.unregisterPrefix('limits.torque_template[');
    this.templateRows = [];
    for (const p of points) this.addTemplateRow(p);
  }

  addTemplateRow(point) {
    const i = this.templateRows.length;
    const cells = [0, 1].map((j) => {
      const path = `limits.torque_template[${i}][${j}]`;
      const id = idFor(path);
      const input = el('input', { id, type: 'number', step: 'any', inputmode: 'decimal', 'aria-describedby': `${id}-error`,
        'aria-label': `Template point ${i + 1}, ${j ? 'Γmax (N·m)' : '|ω| (rad/s)'}` });
      input.value = String(point[j]);
      input.addEventListener('input', () => this.markChanged());
      const error = el('p', { id: `${id}-error`, class: 'field-error', hidden: true });
      this.errors.register(path, { input, error, container: input });
      return { input, error };
    });
    const rowError = el('p', { class: 'field-error', hidden: true });
    this.errors.register(`limits.torque_template[${i}]`, { input: cells[0].input, error: rowError, container: cells[0].input });
    const remove = el('button', { type: 'button', class: 'secondary small', text: '✕',
      'aria-label': `Remove template point ${i + 1}`,
      onclick: () => {
        const pts = this.readTemplateRaw();
        pts.splice(i, 1);
        this.setTemplate(pts);
        this.markChanged();
      } });
    const row = el('tr', {},
      el('td', {}, cells[0].input, cells[0].error, rowError),
      el('td', {}, cells[1].input, cells[1].error),
      el('td', {}, remove));
    this.templateBody.append(row);
    this.templateRows.push(cells);
  }

  readTemplateRaw() {
    return this.templateRows.map((c) => [c[0].input.value, c[1].input.value]);
  }

  buildSolver() {
    const host = document.getElementById('solver-fields');
    const algId = 'f-solver-algorithm';
    const alg = el('select', { id: algId, 'aria-describedby': `${algId}-error` },
      el('option', { value: '', text: 'default (SLSQP)' }),
      el('option', { value: 'slsqp', text: 'SLSQP' }),
      el('option', { value: 'auglag', text: 'AUGLAG around SLSQP (slower)' }));
    this.algorithm = alg;
    const algError = el('p', { id: `${algId}-error`, class: 'field-error', hidden: true });
    this.errors.register('solver.algorithm', { input: alg, error: algError, container: alg });
    alg.addEventListener('change', () => this.markChanged());
    host.append(
      el('div', { class: 'field' }, el('label', { for: algId, text: 'Algorithm' }), alg, algError),
      el('div', { class: 'grid-fields' },
        this.numberField('solver.multistart', 'Random starts', '', null, { placeholder: '0' }),
        this.numberField('solver.seed', 'Seed', '', null, { placeholder: '1' }),
        this.numberField('solver.time_limit_s', 'Time limit', 's', null, { placeholder: 'server default' }),
        this.numberField('solver.max_iterations', 'Max. iterations', '', null, { placeholder: '400' })),
      el('p', { class: 'help', text: 'Empty fields use the server\'s defaults.' }));
  }

  // --- reading ----------------------------------------------------------------------------

  // { body, problems: [{field, message}] } — problems only for what is not a number at all;
  // ranges and everything else are the server's to judge.
  read() {
    const problems = [];
    const body = {};
    const num = (input, path, { optional = false } = {}) => {
      const text = input.value.trim();
      if (input.validity && input.validity.badInput) {
        problems.push({ field: path, message: 'not a number' });
        return undefined;
      }
      if (text === '') {
        if (!optional) problems.push({ field: path, message: 'enter a number' });
        return undefined;
      }
      const v = Number(text);
      if (!Number.isFinite(v)) {
        problems.push({ field: path, message: 'not a number' });
        return undefined;
      }
      return v;
    };
    const speed = num(this.speed, 'speed');
    if (speed !== undefined) body.speed = speed;
    body.coulomb_friction = this.coulomb.checked;
    const robot = {}, limits = {}, solver = {};
    for (const [path, { input, def }] of this.numberInputs) {
      const optional = path.startsWith('solver.');
      const v = num(input, path, { optional });
      if (v === undefined) continue;
      if (path.startsWith('robot.')) { if (v !== def) setPath(robot, path.slice(6), v); }
      else if (path.startsWith('limits.')) { if (v !== def) setPath(limits, path.slice(7), v); }
      else if (path.startsWith('solver.')) setPath(solver, path.slice(7), v);
    }
    const tpl = this.templateRows.map((c, i) => [num(c[0].input, `limits.torque_template[${i}][0]`),
      num(c[1].input, `limits.torque_template[${i}][1]`)]);
    const def = DEFAULT_LIMITS.torque_template;
    const same = tpl.length === def.length && tpl.every((p, i) => p[0] === def[i][0] && p[1] === def[i][1]);
    if (!same) limits.torque_template = tpl.map((p) => p.map((v) => (v === undefined ? null : v)));
    if (this.algorithm.value) solver.algorithm = this.algorithm.value;
    if (Object.keys(robot).length) body.robot = robot;
    if (Object.keys(limits).length) body.limits = limits;
    if (Object.keys(solver).length) body.solver = solver;
    return { body, problems };
  }

  // The request without its speed and solver (what makes two gaits comparable for a warm start).
  static optionsKey(request) {
    const r = request || {};
    return stableJson({ coulomb_friction: r.coulomb_friction !== false, robot: r.robot || {}, limits: r.limits || {} });
  }

  // --- writing ----------------------------------------------------------------------------

  resetSection(prefix) {
    for (const [path, { input, def }] of this.numberInputs)
      if (path.startsWith(prefix)) input.value = def === undefined || def === null ? '' : String(def);
    this.markChanged();
  }

  // Puts a stored request (a job's `request`) into the form.
  load(request) {
    this.resetSection('robot.');
    this.resetSection('limits.');
    this.resetSection('solver.');
    this.setTemplate(DEFAULT_LIMITS.torque_template);
    this.algorithm.value = '';
    const speed = request.speed ?? (request.speeds ? request.speeds[0] : undefined);
    if (speed !== undefined) { this.speed.value = String(speed); this.slider.value = String(speed); }
    this.coulomb.checked = request.coulomb_friction !== false;
    for (const [section, doc] of [['robot', request.robot], ['limits', request.limits], ['solver', request.solver]]) {
      if (!doc) continue;
      for (const [p, v] of Object.entries(flatten(doc))) {
        if (section === 'limits' && p === 'torque_template') { this.setTemplate(v); continue; }
        if (section === 'solver' && p === 'algorithm') { this.algorithm.value = v; continue; }
        const entry = this.numberInputs.get(`${section}.${p}`);
        if (entry && typeof v === 'number') entry.input.value = String(v);
      }
    }
    this.markChanged();
  }

  setSpeed(v) {
    this.speed.value = String(Number(v.toFixed(6)));
    this.slider.value = String(v);
  }

  markChanged() {
    const count = (prefix) => {
      let n = 0;
      for (const [path, { input, def, container }] of this.numberInputs) {
        if (!path.startsWith(prefix)) continue;
        const changed = prefix === 'solver.' ? input.value.trim() !== '' : input.value.trim() !== '' && Number(input.value) !== def;
        container.classList.toggle('changed', changed);
        if (changed) n++;
      }
      return n;
    };
    const note = (id, n, base) => {
      const e = document.getElementById(id);
      e.textContent = n ? `${n} changed` : base;
      e.classList.toggle('changed', n > 0);
    };
    note('robot-note', count('robot.'), 'RABBIT defaults');
    const tpl = this.readTemplateRaw();
    const def = DEFAULT_LIMITS.torque_template;
    const tplChanged = !(tpl.length === def.length && tpl.every((p, i) => Number(p[0]) === def[i][0] && Number(p[1]) === def[i][1]));
    note('limits-note', count('limits.') + (tplChanged ? 1 : 0), 'SPEC defaults');
    note('solver-note', count('solver.') + (this.algorithm && this.algorithm.value ? 1 : 0), 'defaults');
  }
}

export { fmt };
