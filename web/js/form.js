// The job form. Its fields are built from what the server reports: the robot from
// GET /v1/robots/rabbit, every field's unit, range and default (robot and limits documents) and the
// request limits (speed range, random starts, iterations, time limit) from GET /v1/limits. Every
// input is registered under the request path it fills ("robot.links.torso.mass",
// "limits.torque_template[1][0]"), so a problem+json `field` from the server lands next to the input
// it names, and an error goes away as soon as its field is edited.

import { el, fmt, prettyUnit, richText } from './format.js';

const ROBOT_GROUPS = [
  { legend: 'Torso', prefix: 'links.torso.' },
  { legend: 'Femur (each leg)', prefix: 'links.femur.' },
  { legend: 'Tibia (each leg)', prefix: 'links.tibia.' },
  { legend: 'Joints and gravity', prefix: '' },  // everything else
];

// Short labels; units, ranges and defaults come from the server's field table.
const LINK_FIELD = { length: 'Length', mass: 'Mass', com: 'CoM distance', inertia: 'Inertia about CoM' };

const ROBOT_LABELS = {
  gravity: 'Gravity',
  rotor_inertia: 'Rotor inertia (reflected, per joint)',
  'friction.coulomb.hip': 'Coulomb friction Γ_s, hips',
  'friction.coulomb.knee': 'Coulomb friction Γ_s, knees',
  'friction.viscous.hip': 'Viscous friction F_v, hips',
  'friction.viscous.knee': 'Viscous friction F_v, knees',
};

const LIMIT_LABELS = {
  friction_coefficient: 'Friction coefficient μ',
  min_normal_force: 'Minimum normal force',
  swing_clearance: 'Swing clearance y_{max}',
  max_joint_rate: 'Maximum joint rate |ω|',
  'joint_stops.hip.min': 'Hip stop, lower (δ_2, δ_2−δ_3)',
  'joint_stops.hip.max': 'Hip stop, upper',
  'joint_stops.knee.min': 'Knee stop, lower (δ_1, δ_4)',
  'joint_stops.knee.max': 'Knee stop, upper',
  leg_reach_margin: 'Leg reach margin',
  min_alpha_rate: 'Minimum |α̇|',
};
const LIMIT_GROUPS = [
  { legend: 'Contact and swing foot', paths: ['friction_coefficient', 'min_normal_force', 'swing_clearance'] },
  { legend: 'Joints', paths: ['max_joint_rate'] },
];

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
// ("robot.links.torso.mass" → "robot.links.torso" → "robot"), else nothing. A shown message
// belongs to an owner (the box of the form that submitted) and goes away when its input (or
// anything inside its container) is edited; `dismiss` events tell the owners.
export class ErrorRegistry extends EventTarget {
  constructor() {
    super();
    this.targets = new Map();  // path → { input?, error, container, path }
    this.shown = [];           // targets showing a message
  }

  register(path, target) {
    target.path = path;
    this.targets.set(path, target);
    const source = target.input || target.container;
    if (source) {
      const fixed = () => { if (this.shown.includes(target)) this.dismiss(target); };
      source.addEventListener('input', fixed);
      source.addEventListener('change', fixed);
    }
  }

  unregisterPrefix(prefix) {
    for (const k of [...this.targets.keys()]) if (k.startsWith(prefix)) this.targets.delete(k);
    this.shown = this.shown.filter((t) => !t.path.startsWith(prefix));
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

  hide(t) {
    t.error.hidden = true;
    t.error.textContent = '';
    if (t.input) t.input.removeAttribute('aria-invalid');
  }

  dismiss(t) {
    this.hide(t);
    this.shown = this.shown.filter((x) => x !== t);
    this.dispatchEvent(new CustomEvent('dismiss', { detail: { owner: t.owner, path: t.path } }));
  }

  // Clears the messages of `owner` (every message when owner is undefined).
  clear(owner) {
    for (const t of this.shown) if (owner === undefined || t.owner === owner) this.hide(t);
    this.shown = this.shown.filter((t) => !(owner === undefined || t.owner === owner));
    this.dispatchEvent(new CustomEvent('dismiss', { detail: { owner } }));
  }

  count(owner, prefix = '') {
    return this.shown.filter((t) => (owner === undefined || t.owner === owner) && t.path.startsWith(prefix)).length;
  }

  // Shows `message` next to the input for `path`; returns the element to focus, or null.
  show(path, message, owner) {
    const t = this.find(path);
    if (!t) return null;
    t.error.textContent = message;
    t.error.hidden = false;
    t.owner = owner;
    if (t.input) t.input.setAttribute('aria-invalid', 'true');
    for (let d = t.error.closest('details'); d; d = d.parentElement.closest('details')) d.open = true;
    if (!this.shown.includes(t)) this.shown.push(t);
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
    this.robotName = 'RABBIT';
    this.fields = { robot: new Map(), limits: new Map() };  // path → { unit, default, min, max, description }
    this.templateDefault = [];
    this.requestLimits = null;
    this.numberInputs = new Map();  // path → { input, def, container }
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
      this.setTemplate(this.templateDefault);
    });
    errors.addEventListener('dismiss', () => this.markChanged());
    this.buildSolver();
  }

  // --- building ---------------------------------------------------------------------------

  numberField(path, label, unit, def, { placeholder, min, max, title } = {}) {
    const id = idFor(path);
    const input = el('input', { id, type: 'number', step: 'any', inputmode: 'decimal', 'aria-describedby': `${id}-error`,
      min, max, title });
    if (def !== undefined && def !== null) input.value = String(def);
    if (placeholder !== undefined) input.placeholder = placeholder;
    const error = el('p', { id: `${id}-error`, class: 'field-error', hidden: true });
    const container = el('div', { class: 'field', dataset: { path } },
      el('label', { for: id }, ...richText(label), unit ? ' ' : '', unit ? el('span', { class: 'unit', text: prettyUnit(unit) }) : null),
      input, error);
    this.errors.register(path, { input, error, container });
    this.numberInputs.set(path, { input, def, container });
    input.addEventListener('input', () => this.markChanged());
    return container;
  }

  // A field of the server's table as an input: its unit, range (min/max and a tooltip) and default.
  tableField(doc, path, label, value) {
    const f = this.fields[doc].get(path) || {};
    const range = f.min !== undefined ? ` (${fmt(f.min, 6)} to ${fmt(f.max, 6)}${f.unit ? ' ' + prettyUnit(f.unit) : ''})` : '';
    return this.numberField(`${doc}.${path}`, label || f.description || path, f.unit || '', value ?? f.default,
      { min: f.min, max: f.max, title: f.description ? `${f.description}${range}` : undefined });
  }

  // GET /v1/limits: the request limits, and the unit, range and default of every robot and limits
  // field. Builds the limits section and sets the ranges of the speed and solver inputs.
  setServerLimits(doc) {
    this.requestLimits = doc;
    for (const f of doc.fields || []) if (this.fields[f.document]) this.fields[f.document].set(f.path, f);
    this.templateDefault = (doc.torque_template && doc.torque_template.default) || [];
    const sp = doc.speed || {};
    for (const input of [this.speed, this.slider]) {
      if (sp.min !== undefined) input.min = String(sp.min);
      if (sp.max !== undefined) input.max = String(sp.max);
    }
    document.getElementById('speed-range').textContent =
      sp.min !== undefined ? `The server accepts ${fmt(sp.min)} to ${fmt(sp.max)} m/s.` : '';
    const solver = doc.solver || {};
    const setMax = (path, lim) => {
      const e = this.numberInputs.get(path);
      if (!e || !lim) return;
      if (lim.min !== undefined) e.input.min = String(lim.min);
      if (lim.max !== undefined) e.input.max = String(lim.max);
      if (lim.default !== undefined) e.input.placeholder = `${fmt(lim.default)} (server default)`;
      const label = e.container.querySelector('label');
      label.querySelector('.range')?.remove();
      if (lim.max !== undefined) label.append(el('span', { class: 'unit range', text: ` ≤ ${fmt(lim.max)}` }));
    };
    setMax('solver.multistart', solver.multistart);
    setMax('solver.max_iterations', solver.max_iterations);
    setMax('solver.time_limit_s', solver.time_limit_s);
    this.buildLimits();
    if (this.robotDefaults) this.setRobot(this.robotDefaults);
  }

  setRobot(robot) {
    this.robotDefaults = robot;
    this.robotName = (robot.name || 'rabbit').toUpperCase();
    const host = document.getElementById('robot-fields');
    host.replaceChildren();
    this.errors.unregisterPrefix('robot.');
    for (const k of [...this.numberInputs.keys()]) if (k.startsWith('robot.')) this.numberInputs.delete(k);
    const leaves = Object.entries(flatten(robot)).filter(([, v]) => typeof v === 'number');
    const used = new Set();
    for (const g of ROBOT_GROUPS) {
      const mine = leaves.filter(([p]) => !used.has(p) && p.startsWith(g.prefix));
      // the documented order (length, mass, CoM, inertia; the joints' table order), then the rest
      const order = g.prefix ? Object.keys(LINK_FIELD).map((k) => g.prefix + k) : Object.keys(ROBOT_LABELS);
      const rank = (p) => (order.indexOf(p) < 0 ? order.length : order.indexOf(p));
      mine.sort((a, b) => rank(a[0]) - rank(b[0]));
      if (!mine.length) continue;
      const fs = el('fieldset', { dataset: { path: `robot.${g.prefix.replace(/\.$/, '')}` } }, el('legend', { text: g.legend }));
      const grid = el('div', { class: 'grid-fields' });
      for (const [p, v] of mine) {
        used.add(p);
        let label;
        if (g.prefix) {
          const key = p.slice(g.prefix.length);
          label = LINK_FIELD[key] || key;
          if (key === 'com') label = g.prefix.includes('tibia') ? 'CoM from knee' : 'CoM from hip';
        } else {
          label = ROBOT_LABELS[p] || p;
        }
        grid.append(this.tableField('robot', p, label, v));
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
    host.replaceChildren();
    this.errors.unregisterPrefix('limits.');
    for (const k of [...this.numberInputs.keys()]) if (k.startsWith('limits.')) this.numberInputs.delete(k);
    const tpl = el('fieldset', { dataset: { path: 'limits.torque_template' } },
      el('legend', {}, ...richText('Motor template Γ_{max}(|ω|), a polyline')));
    const table = el('table', { class: 'template-table' },
      el('thead', {}, el('tr', {}, el('th', { scope: 'col', text: '|ω| (rad/s)' }), el('th', { scope: 'col' }, ...richText('Γ_{max} (N·m)')),
        el('th', { scope: 'col' }, el('span', { class: 'visually-hidden', text: 'Remove' })))),
      el('tbody'));
    this.templateBody = table.tBodies[0];
    const tplError = el('p', { class: 'field-error', hidden: true, id: 'f-limits-torque_template-error' });
    const add = el('button', { type: 'button', class: 'secondary small', text: 'Add a point',
      onclick: () => {
        const last = this.readTemplateRaw().at(-1) || this.templateDefault.at(-1) || [0, 0];
        this.addTemplateRow([Number(last[0]) + 1, last[1]]);
        this.markChanged();
      } });
    tpl.append(table, tplError, add);
    this.errors.register('limits.torque_template', { error: tplError, container: tpl });
    this.setTemplate(this.templateDefault);

    const all = [...this.fields.limits.keys()];
    const grouped = new Set(LIMIT_GROUPS.flatMap((g) => g.paths));
    const groups = LIMIT_GROUPS.map((g) => el('fieldset', {}, el('legend', { text: g.legend }),
      el('div', { class: 'grid-fields' }, g.paths.filter((p) => this.fields.limits.has(p)).map((p) => this.tableField('limits', p, LIMIT_LABELS[p])))));
    const more = el('details', { class: 'section' }, el('summary', { text: 'More limits (joint stops, reach, α̇)' }),
      el('div', { class: 'grid-fields' }, all.filter((p) => !grouped.has(p)).map((p) => this.tableField('limits', p, LIMIT_LABELS[p]))),
      el('p', { class: 'help', text: 'Joint stops in the paper\'s convention (upright: δ = (−π, −π, 0, −π)).' }));
    host.append(tpl, ...groups, more);
    this.markChanged();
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
        this.numberField('solver.multistart', 'Random starts', '', null, { placeholder: '0', min: 0 }),
        this.numberField('solver.seed', 'Seed', '', null, { placeholder: '1' }),
        this.numberField('solver.time_limit_s', 'Time limit', 's', null, { placeholder: 'server default' }),
        this.numberField('solver.max_iterations', 'Max. iterations', '', null, { placeholder: 'server default', min: 1 })),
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
    if (!this.sameTemplate(tpl)) limits.torque_template = tpl.map((p) => p.map((v) => (v === undefined ? null : v)));
    if (this.algorithm.value) solver.algorithm = this.algorithm.value;
    if (Object.keys(robot).length) body.robot = robot;
    if (Object.keys(limits).length) body.limits = limits;
    if (Object.keys(solver).length) body.solver = solver;
    return { body, problems };
  }

  sameTemplate(points) {
    const def = this.templateDefault;
    return points.length === def.length && points.every((p, i) => Number(p[0]) === def[i][0] && Number(p[1]) === def[i][1]);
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
    for (const t of [...this.errors.shown]) if (t.path.startsWith(prefix)) this.errors.dismiss(t);
    this.markChanged();
  }

  // Puts a stored request (a job's `request`) into the form; `speed` overrides its speed (a
  // sweep's point).
  load(request, { speed } = {}) {
    this.resetSection('robot.');
    this.resetSection('limits.');
    this.resetSection('solver.');
    this.setTemplate(this.templateDefault);
    this.algorithm.value = '';
    const v = speed ?? request.speed ?? (request.speeds ? request.speeds[0] : undefined);
    if (v !== undefined) this.setSpeed(v);
    this.coulomb.checked = request.coulomb_friction !== false;
    for (const [section, doc] of [['robot', request.robot], ['limits', request.limits], ['solver', request.solver]]) {
      if (!doc) continue;
      for (const [p, val] of Object.entries(flatten(doc))) {
        if (section === 'limits' && p === 'torque_template') { this.setTemplate(val); continue; }
        if (section === 'solver' && p === 'algorithm') { this.algorithm.value = val; continue; }
        const entry = this.numberInputs.get(`${section}.${p}`);
        if (entry && typeof val === 'number') entry.input.value = String(val);
      }
    }
    this.markChanged();
  }

  setSpeed(v) {
    this.speed.value = String(Number(Number(v).toFixed(6)));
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
    // the note on a closed section: its problems first, then how many values differ from the defaults
    const note = (id, prefix, n, base) => {
      const e = document.getElementById(id);
      const bad = this.errors.count(undefined, prefix);
      e.textContent = bad ? `${bad} to fix` : n ? `${n} changed` : base;
      e.classList.toggle('changed', n > 0 && !bad);
      e.classList.toggle('bad', bad > 0);
    };
    note('robot-note', 'robot', count('robot.'), `${this.robotName} defaults`);
    const tplChanged = this.templateRows.length > 0 && !this.sameTemplate(this.readTemplateRaw());
    note('limits-note', 'limits', count('limits.') + (tplChanged ? 1 : 0), 'defaults');
    note('solver-note', 'solver', count('solver.') + (this.algorithm && this.algorithm.value ? 1 : 0), 'server defaults');
  }
}

export { fmt };
