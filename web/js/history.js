// The history: the server's jobs, newest first, paged. Open, put the settings back into the form,
// compare, delete. A delete waits a few seconds with an Undo before it reaches the server (the
// server's DELETE cannot be undone); leaving the page sends the pending ones.

import { api } from './api.js';
import { el, fmt, fmtTime, richText, shortId } from './format.js';
import { FINISHED } from './jobs.js';
import { describeError } from './problems.js';
import { jobTitle } from './progress.js';

const $ = (id) => document.getElementById(id);
export const UNDO_MS = 6000;

export class HistoryPanel {
  constructor(store, { open, loadSettings, compare, isCurrent, onDeleted }) {
    this.store = store;
    this.open = open;
    this.loadSettings = loadSettings;
    this.compare = compare;
    this.isCurrent = isCurrent;
    this.onDeleted = onDeleted;
    this.nextPage = null;
    this.pending = new Map();  // id → timer of a delete waiting for its undo time
    this.timer = 0;
    $('history-refresh').addEventListener('click', () => this.load());
    $('history-more').addEventListener('click', () => this.load(true));
    // a page closed during the undo time still deletes (keepalive outlives the page)
    window.addEventListener('pagehide', () => {
      for (const id of this.pending.keys()) fetch(`/v1/jobs/${id}`, { method: 'DELETE', keepalive: true }).catch(() => {});
    });
  }

  schedule() {
    clearTimeout(this.timer);
    this.timer = setTimeout(() => this.load(), 250);
  }

  async load(more = false) {
    const msg = $('history-message');
    try {
      const page = await api.jobs(more ? this.nextPage : null);
      for (const j of page.jobs) {
        const known = this.store.get(j.id);
        // a finished job's own document (with its convergence history) is kept over the list's entry
        const full = known && known.result_summary && known.result_summary.convergence;
        if (!full && (!known || FINISHED.has(j.status) || !FINISHED.has(known.status))) this.store.remember(j);
      }
      this.nextPage = page.next_page_token || null;
      this.render(page.jobs, more);
      msg.textContent = page.jobs.length || more ? '' : 'No jobs yet.';
      msg.classList.remove('error');
    } catch (e) {
      msg.textContent = `Could not load the history: ${describeError(e)}`;
      msg.classList.add('error');
    }
    $('history-more').hidden = !this.nextPage;
  }

  render(jobs, append) {
    const list = $('history');
    // A refresh rebuilds the list; a keyboard user's focus stays on the same job's same button
    // (without this it fell to the page's body, and an Enter meant for "Open" went nowhere).
    const focused = list.contains(document.activeElement) ? document.activeElement : null;
    const keep = focused && { id: focused.closest('li')?.dataset.id, text: focused.textContent };
    if (!append) list.replaceChildren();
    for (const j of jobs) {
      if (this.pending.has(j.id)) continue;
      const s = j.result_summary || {};
      const result = j.status !== 'succeeded' ? ''
        : j.kind === 'simulation' ? s.verdict || ''
        : j.kind === 'sweep' ? `${s.feasible_points}/${s.points} feasible`
          : s.defined === false ? 'undefined gait' : `C_Γ ${fmt(s.criterion, 5)}${s.feasible ? '' : ' (infeasible)'}`;
      const gait = j.kind === 'optimize' && j.status === 'succeeded' && s.defined !== false;
      const buttons = el('div', { class: 'buttons' },
        el('button', { type: 'button', class: 'secondary small', text: 'Open', 'aria-label': `Open job ${shortId(j.id)}`,
          onclick: () => this.open(j.id) }),
        j.kind === 'simulation' ? null : el('button', { type: 'button', class: 'secondary small', text: 'Settings', 'aria-label': `Put the settings of job ${shortId(j.id)} into the form`,
          onclick: () => this.loadSettings(j.request) }),
        gait ? el('button', { type: 'button', class: 'secondary small', text: 'Compare', 'aria-label': `Compare job ${shortId(j.id)} with the gait on display`,
          onclick: () => this.compare(j.id) }) : null,
        FINISHED.has(j.status) ? el('button', { type: 'button', class: 'secondary small', text: 'Delete',
          'aria-label': `Delete job ${shortId(j.id)}`, onclick: () => this.remove(j.id) }) : null);
      const meta = [fmtTime(j.created_at), `job ${shortId(j.id)}`, result].filter(Boolean).join(' · ');
      list.append(el('li', { dataset: { id: j.id, status: j.status } },
        el('div', {},
          el('div', { class: 'what' }, jobTitle(j), ' ', el('span', { class: 'badge', dataset: { status: j.status }, text: j.status })),
          el('div', { class: 'meta' }, ...richText(meta))),
        buttons));
    }
    if (keep && !list.contains(document.activeElement)) {
      const again = [...list.querySelectorAll(`li[data-id="${keep.id}"] button`)].find((b) => b.textContent === keep.text);
      if (again) again.focus();
    }
    this.markCurrent();
  }

  markCurrent() {
    for (const li of $('history').children) li.classList.toggle('current', !!li.dataset.id && this.isCurrent(li.dataset.id));
  }

  // Hides the entry at once and deletes it after UNDO_MS unless Undo is pressed.
  remove(id) {
    const li = $('history').querySelector(`li[data-id="${id}"]`);
    if (li) li.hidden = true;
    const undo = $('history-undo');
    undo.hidden = false;
    $('history-undo-text').textContent = `Job ${shortId(id)} will be deleted. `;
    $('history-undo-button').onclick = () => {
      clearTimeout(this.pending.get(id));
      this.pending.delete(id);
      if (li) li.hidden = false;
      undo.hidden = this.pending.size === 0;
      $('history-undo-button').focus();
    };
    clearTimeout(this.pending.get(id));
    this.pending.set(id, setTimeout(() => this.commit(id), UNDO_MS));
  }

  async commit(id) {
    clearTimeout(this.pending.get(id));
    if (!this.pending.delete(id)) return;
    if (this.pending.size === 0) $('history-undo').hidden = true;
    try {
      await api.remove(id);
      this.store.forget(id);
      this.onDeleted(id);
    } catch (e) {
      $('history-message').textContent = `Could not delete job ${shortId(id)}: ${describeError(e)}`;
    }
    this.load();
  }

  // Deletes every entry waiting for its undo time now.
  async commitAll() {
    await Promise.all([...this.pending.keys()].map((id) => this.commit(id)));
  }
}
