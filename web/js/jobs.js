// The jobs the page knows (the latest document of each) and the watchers that follow running
// ones. Panels listen: `update` (a newer document), `end` (a job finished), `gone` (deleted).

import { JobWatcher } from './api.js';
import { shortId } from './format.js';

export const FINISHED = new Set(['succeeded', 'failed', 'cancelled']);

export class JobStore extends EventTarget {
  constructor() {
    super();
    this.jobs = new Map();      // id → latest job document
    this.watchers = new Map();  // id → JobWatcher
    this.timeline = [];         // [ms, what, id] of the last events (the slider's latency)
  }

  get(id) { return this.jobs.get(id); }
  values() { return this.jobs.values(); }
  remember(doc) { this.jobs.set(doc.id, doc); }
  forget(id) { this.jobs.delete(id); }

  mark(what, id) {
    this.timeline.push([Math.round(performance.now()), what, id ? shortId(id) : '']);
    if (this.timeline.length > 50) this.timeline.shift();
  }

  emit(type, detail) { this.dispatchEvent(new CustomEvent(type, { detail })); }

  // A newer document of a job. A reply written before the job ended (a cancel's, racing the
  // stream's `end`) must not undo the end.
  update(doc) {
    const known = this.jobs.get(doc.id);
    if (known && FINISHED.has(known.status) && !FINISHED.has(doc.status)) return false;
    this.remember(doc);
    this.emit('update', doc);
    return true;
  }

  end(doc) {
    this.mark(`ended ${doc.status}`, doc.id);
    this.remember(doc);
    this.emit('end', doc);
  }

  watch(doc) {
    if (FINISHED.has(doc.status) || this.watchers.has(doc.id)) return;
    const w = new JobWatcher(doc.id, {
      onUpdate: (d) => this.update(d),
      onEnd: (d) => { this.watchers.delete(d.id); this.end(d); },
      onGone: () => {
        this.watchers.delete(doc.id);
        this.jobs.delete(doc.id);
        this.emit('gone', doc.id);
      },
    });
    this.watchers.set(doc.id, w);
    w.start();
  }

  unwatch(id) {
    const w = this.watchers.get(id);
    if (w) { w.stop(); this.watchers.delete(id); }
  }
}
