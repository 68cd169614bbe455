// The Simulate panel of every gait: runs the gait on display (a job's, or a sweep's point) in closed loop in MuJoCo on the server
// (POST /v1/jobs/{id}/simulations, docs/api.md §8) with the half steps, a push and a mass error
// asked for, follows the simulation job, and shows its verdict in one line, the planned and the
// simulated walk side by side, and the tracking and limit-cycle plots.

import { ApiError, api, request } from './api.js';
import { el, fmt, shortId } from './format.js';
import { FINISHED } from './jobs.js';
import { describeError } from './problems.js';

const $ = (id) => document.getElementById(id);
const POLL_MS = 300;
const GIF = { width: 400, height: 300 };
const PLOT = { width: 560, height: 420 };

// The body of the simulation request from the panel's inputs, and the problems found locally
// (named like the server's fields: half_steps, push.impulse, push.time, mass_scale).
export function simulationBody({ halfSteps, impulse, time, massError }) {
  const body = {}, problems = [];
  const number = (text) => (String(text).trim() === '' ? null : Number(text));
  const h = number(halfSteps);
  if (h === null || !Number.isInteger(h) || h < 1) problems.push(['half_steps', 'a whole number of half steps, at least 1']);
  else body.half_steps = h;
  const i = number(impulse), t = number(time);
  if (i !== null && i !== 0) {
    if (!Number.isFinite(i)) problems.push(['push.impulse', 'a number of N·s']);
    if (t === null || !Number.isFinite(t) || t < 0) problems.push(['push.time', 'the time of the push, s ≥ 0']);
    else body.push = { impulse: i, time: t };
  }
  const m = number(massError);
  if (m !== null && m !== 0) {
    if (!Number.isFinite(m) || m <= -90) problems.push(['mass_scale', 'a mass error in %, above −90']);
    else body.mass_scale = 1 + m / 100;
  }
  return { body, problems };
}

// "walks 20 half steps at 0.353 m/s" / "falls at 3.20 s: hip below 0.5 m", from the job's summary.
export function verdictText(summary) {
  if (!summary) return '';
  if (summary.verdict) return summary.verdict;
  return summary.walked ? `walks ${summary.half_steps_completed} half steps` : 'falls';
}

export class SimulatePanel {
  constructor() {
    this.gait = null;    // { id } of the gait the panel simulates, null when it cannot
    this.job = null;     // the simulation job document being followed or shown
    this.timer = 0;
    this.token = 0;
    $('sim-form').addEventListener('submit', (ev) => { ev.preventDefault(); this.submit(); });
    $('sim-cancel').addEventListener('click', () => { if (this.job) api.cancel(this.job.id).catch(() => {}); });
  }

  // A gait is on display (GaitView's `shown` detail): a single-speed job's, or point k of a sweep
  // (simulated by the index of its speed).
  setGait(current) {
    this.stop();
    this.job = null;
    const defined = current && current.result && current.result.defined;
    const point = current && current.point !== null && current.point !== undefined ? current.point : null;
    this.gait = defined ? { id: current.id, point } : null;
    $('sim-submit').disabled = !this.gait;
    $('sim-note').textContent = current && !defined ? 'This gait is undefined: there is no walk to simulate.' : '';
    this.clearOutput();
  }

  clearOutput() {
    $('sim-error').hidden = true;
    $('sim-error').textContent = '';
    $('sim-verdict').textContent = '';
    $('sim-verdict').dataset.walked = '';
    $('sim-status').textContent = '';
    $('sim-cancel').hidden = true;
    $('sim-output').hidden = true;
    for (const id of ['sim-planned', 'sim-simulated', 'sim-tracking', 'sim-limit-cycle']) $(id).removeAttribute('src');
  }

  stop() {
    clearTimeout(this.timer);
    this.token++;
  }

  async submit() {
    if (!this.gait) return;
    const { body, problems } = simulationBody({
      halfSteps: $('sim-half-steps').value, impulse: $('sim-push-impulse').value,
      time: $('sim-push-time').value, massError: $('sim-mass-error').value,
    });
    this.clearOutput();
    if (problems.length) { this.showError(problems.map(([f, m]) => `${f}: ${m}`).join('; ')); return; }
    if (this.gait.point !== null) body.point = this.gait.point;
    $('sim-submit').disabled = true;
    try {
      this.job = await request('POST', `/v1/jobs/${this.gait.id}/simulations`, body);
    } catch (e) {
      $('sim-submit').disabled = !this.gait;
      this.showError(e instanceof ApiError && e.field ? `${e.field}: ${e.detail}` : describeError(e));
      return;
    }
    this.follow(this.job);
  }

  // Shows a simulation job (a finished one from the history, or the one just submitted).
  follow(job) {
    this.stop();
    this.job = job;
    const token = this.token;
    const tick = async () => {
      if (token !== this.token) return;
      let doc = this.job;
      try {
        doc = await api.job(this.job.id);
      } catch (e) {
        $('sim-status').textContent = `Could not follow simulation ${shortId(this.job.id)}: ${describeError(e)}`;
      }
      if (token !== this.token) return;
      this.job = doc;
      if (FINISHED.has(doc.status)) { this.finished(doc); return; }
      const p = doc.progress || {};
      $('sim-cancel').hidden = false;
      $('sim-status').textContent = doc.status === 'queued' ? `Simulation ${shortId(doc.id)} queued…`
        : `Simulating… ${fmt(p.simulated_time ?? 0, 3)} s, ${p.half_steps_completed ?? 0} of ` +
          `${p.half_steps_requested ?? (doc.request || {}).half_steps ?? '?'} half steps`;
      this.timer = setTimeout(tick, POLL_MS);
    };
    tick();
  }

  finished(doc) {
    $('sim-submit').disabled = !this.gait;
    $('sim-cancel').hidden = true;
    if (doc.status !== 'succeeded') {
      $('sim-status').textContent = '';
      this.showError(`Simulation ${shortId(doc.id)} ${doc.status}${doc.error ? `: ${doc.error}` : ''}`);
      return;
    }
    const s = doc.result_summary || {};
    const verdict = $('sim-verdict');
    verdict.textContent = verdictText(s);
    verdict.dataset.walked = s.walked ? 'yes' : 'no';
    const speed = s.speed || {}, step = s.step_length || {};
    $('sim-status').textContent = [
      speed.planned ? `plan ${fmt(speed.planned, 3)} m/s` : '',
      step.measured ? `step ${fmt(step.measured, 3)} m (plan ${fmt(step.planned, 3)} m)` : '',
      `simulation ${shortId(doc.id)}`,
    ].filter(Boolean).join(' · ');
    const source = (doc.request && doc.request.source_job) || (this.gait && this.gait.id);
    const point = doc.request && Number.isInteger(doc.request.point) ? `&point=${doc.request.point}` : '';
    const q = (o) => `width=${o.width}&height=${o.height}`;
    $('sim-planned').src = `/v1/jobs/${source}/animation.gif?${q(GIF)}${point}`;
    $('sim-simulated').src = `/v1/jobs/${doc.id}/animation.gif?${q(GIF)}`;
    $('sim-tracking').src = `/v1/jobs/${doc.id}/plots/tracking.png?${q(PLOT)}`;
    $('sim-limit-cycle').src = `/v1/jobs/${doc.id}/plots/limit-cycle.png?${q(PLOT)}`;
    $('sim-result-link').href = `/v1/jobs/${doc.id}/result`;
    $('sim-output').hidden = false;
  }

  showError(text) {
    const box = $('sim-error');
    box.textContent = text;
    box.hidden = false;
  }
}
