// The HTTP API of `gaitsynth serve` (docs/api.md §4), same origin. Every call goes through `request`, which
// turns application/problem+json answers into ApiError (status, code, field, detail) and network
// failures into NetworkError, and tells `connection` whether the server answered.

export class ApiError extends Error {
  constructor(status, problem) {
    super(problem.detail || problem.title || `HTTP ${status}`);
    this.name = 'ApiError';
    this.status = status;
    this.code = problem.code || '';
    this.field = problem.field || '';
    this.detail = problem.detail || this.message;
    this.retryAfter = problem.retryAfter || 0;
  }
}

export class NetworkError extends Error {
  constructor(cause) {
    super('the server cannot be reached');
    this.name = 'NetworkError';
    this.cause = cause;
  }
}

// Connection state: 'unknown' | 'up' | 'down'. Emits 'change' events; while down, checks
// /healthz every 2 s until the server answers again.
class Connection extends EventTarget {
  constructor() {
    super();
    this.state = 'unknown';
    this.detail = '';
    this.timer = null;
  }

  markUp() {
    if (this.state === 'up') return;
    this.state = 'up';
    this.detail = '';
    clearTimeout(this.timer);
    this.timer = null;
    this.dispatchEvent(new Event('change'));
  }

  markDown(detail) {
    const was = this.state;
    this.state = 'down';
    this.detail = detail || 'no answer';
    if (was !== 'down') this.dispatchEvent(new Event('change'));
    if (!this.timer) this.schedule();
  }

  schedule() {
    this.timer = setTimeout(async () => {
      this.timer = null;
      await this.check();
      if (this.state === 'down' && !this.timer) this.schedule();
    }, 2000);
  }

  // One /healthz probe; resolves to the health document or null.
  async check() {
    try {
      const res = await fetch('/healthz', { cache: 'no-store' });
      const doc = await res.json().catch(() => null);
      if (res.ok) {
        this.markUp();
        return doc;
      }
      this.markDown(doc && doc.status === 'stopping' ? 'the server is shutting down' : `health check answered ${res.status}`);
      return doc;
    } catch (e) {
      this.markDown('no answer (is `gaitsynth serve` running?)');
      return null;
    }
  }
}

export const connection = new Connection();

async function problemOf(res) {
  const type = res.headers.get('Content-Type') || '';
  let problem = {};
  if (type.includes('json')) problem = await res.json().catch(() => ({}));
  else {
    const text = await res.text().catch(() => '');
    problem = { detail: text ? text.slice(0, 300) : `${res.status} ${res.statusText}` };
  }
  const retry = Number(res.headers.get('Retry-After'));
  if (Number.isFinite(retry) && retry > 0) problem.retryAfter = retry;
  return problem;
}

export async function request(method, path, body) {
  const init = { method, headers: { Accept: 'application/json' }, cache: 'no-cache' };
  if (body !== undefined) {
    init.headers['Content-Type'] = 'application/json';
    init.body = JSON.stringify(body);
  }
  let res;
  try {
    res = await fetch(path, init);
  } catch (e) {
    connection.markDown('no answer (is `gaitsynth serve` running?)');
    throw new NetworkError(e);
  }
  if (res.status === 503) {
    const problem = await problemOf(res);
    // 503 is the server saying it is busy or stopping: it is up, but say why.
    if (problem.code === 'shutting_down') connection.markDown('the server is shutting down');
    throw new ApiError(503, problem);
  }
  connection.markUp();
  if (!res.ok) throw new ApiError(res.status, await problemOf(res));
  if (res.status === 204) return null;
  const type = res.headers.get('Content-Type') || '';
  return type.includes('json') ? res.json() : res.text();
}

export const api = {
  health: () => connection.check(),
  robot: () => request('GET', '/v1/robots/rabbit'),
  limits: () => request('GET', '/v1/limits'),
  submitJob: (body) => request('POST', '/v1/jobs', body),
  submitSweep: (body) => request('POST', '/v1/sweeps', body),
  job: (id) => request('GET', `/v1/jobs/${id}`),
  jobs: (pageToken, pageSize = 20) =>
    request('GET', `/v1/jobs?page_size=${pageSize}` + (pageToken ? `&page_token=${encodeURIComponent(pageToken)}` : '')),
  cancel: (id) => request('POST', `/v1/jobs/${id}/cancel`),
  remove: (id) => request('DELETE', `/v1/jobs/${id}`),
  result: (id) => request('GET', `/v1/jobs/${id}/result`),
  trajectory: (id, { point = null, halfSteps = 2, dt = 0.01 } = {}) =>
    request('GET', `/v1/jobs/${id}/trajectory?half_steps=${halfSteps}&dt=${dt}` + (point === null ? '' : `&point=${point}`)),
};

// URLs of a job's artefacts (`point`: index of a sweep's speed, null for a single-speed job).
export function artefactUrl(id, what, { point = null, width, height } = {}) {
  const q = [];
  if (width) q.push(`width=${width}`);
  if (height) q.push(`height=${height}`);
  if (point !== null && point !== undefined) q.push(`point=${point}`);
  const base = `/v1/jobs/${id}`;
  const path = {
    result: '/result',
    trajectory: '/trajectory',
    csv: '/trajectory',
    gif: '/animation.gif',
  }[what] ?? `/plots/${what}.png`;
  if (what === 'csv') q.push('format=csv');
  if (what === 'result') q.length = 0;  // the result of a sweep is the whole sweep document
  return base + path + (q.length ? `?${q.join('&')}` : '');
}

// Follows one job until it ends: Server-Sent Events (`progress`, then `end`), falling back to
// polling GET /v1/jobs/{id} when the stream is refused (e.g. 429) or the server goes away.
export class JobWatcher {
  constructor(id, { onUpdate, onEnd, onGone }) {
    this.id = id;
    this.onUpdate = onUpdate;
    this.onEnd = onEnd;
    this.onGone = onGone || (() => {});
    this.stopped = false;
    this.source = null;
    this.pollTimer = null;
    this.lastEvent = 0;
    this.watchdog = null;
  }

  start() {
    if (typeof EventSource === 'function') this.openStream();
    else this.poll();
    // Safety net: a silent stream for 5 s gets one poll (cheap, and catches a missed end).
    this.watchdog = setInterval(() => {
      if (!this.stopped && Date.now() - this.lastEvent > 5000) this.pollOnce();
    }, 2500);
    return this;
  }

  stop() {
    this.stopped = true;
    if (this.source) this.source.close();
    this.source = null;
    clearTimeout(this.pollTimer);
    clearInterval(this.watchdog);
  }

  handle(doc) {
    if (this.stopped) return;
    this.lastEvent = Date.now();
    const finished = ['succeeded', 'failed', 'cancelled'].includes(doc.status);
    this.onUpdate(doc);
    if (finished) {
      this.stop();
      this.onEnd(doc);
    }
  }

  openStream() {
    const source = new EventSource(`/v1/jobs/${this.id}/events`);
    this.source = source;
    this.lastEvent = Date.now();
    source.addEventListener('open', () => connection.markUp());
    source.addEventListener('progress', (e) => this.handle(JSON.parse(e.data)));
    source.addEventListener('end', (e) => {
      const doc = JSON.parse(e.data);
      if (doc.deleted) {
        this.stop();
        this.onGone();
        return;
      }
      this.handle(doc);
    });
    // `timeout` and `shutdown` end the stream; EventSource reconnects by itself (retry: 2000).
    source.addEventListener('error', () => {
      if (this.stopped) return;
      if (source.readyState === EventSource.CLOSED) {
        // refused (429, 404...): poll instead
        this.source = null;
        this.poll();
      } else {
        connection.check();
      }
    });
  }

  async pollOnce() {
    if (this.stopped) return;
    try {
      this.handle(await api.job(this.id));
    } catch (e) {
      if (e instanceof ApiError && e.status === 404) {
        this.stop();
        this.onGone();
      }
    }
  }

  poll() {
    if (this.stopped) return;
    this.pollOnce().finally(() => {
      if (!this.stopped) this.pollTimer = setTimeout(() => this.poll(), connection.state === 'down' ? 2000 : 400);
    });
  }
}
