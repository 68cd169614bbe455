// How failures are told: a box at the top of a form (the summary) and each message next to the
// field it names. A box closes by itself once every field message it opened has been fixed, or
// when anything in its form is edited if it named no field.

import { ApiError, NetworkError } from './api.js';
import { el } from './format.js';
import { messageOf } from './form.js';

export function describeError(e) {
  if (e instanceof NetworkError) return 'The server cannot be reached (is `gaitsynth serve` running?).';
  if (e instanceof ApiError) {
    if (e.status === 503 && e.retryAfter) return `${e.detail} (retry in ${e.retryAfter} s)`;
    return e.detail;
  }
  return String(e && e.message ? e.message : e);
}

export class ProblemBox {
  // `box`: the summary element; `form`: the form whose edits may close it; `errors`: the registry.
  constructor(box, form, errors) {
    this.box = box;
    this.errors = errors;
    errors.addEventListener('dismiss', (ev) => {
      if ((ev.detail.owner === this || ev.detail.owner === undefined) && !this.box.hidden && this.fields > 0 &&
          errors.count(this) === 0) this.clear();
    });
    form.addEventListener('input', () => { if (!this.box.hidden && errors.count(this) === 0) this.clear(); });
    this.fields = 0;
  }

  // A failed submission: next to the field it names when there is one, and in the box; the focus
  // moves to that field unless `focus` is false (the slider keeps its focus).
  show(e, { focus = true } = {}) {
    this.fields = 0;
    this.errors.clear(this);
    this.box.hidden = false;
    this.box.replaceChildren();
    let target = null;
    if (e instanceof ApiError && e.field) target = this.errors.show(e.field, messageOf(e.detail, e.field), this);
    this.fields = target ? 1 : 0;
    const lead = e instanceof NetworkError ? 'Not submitted. '
      : e instanceof ApiError && e.status >= 500 ? 'The server could not take the request. ' : 'The server rejected the request. ';
    this.box.append(el('strong', { text: lead }), describeError(e));
    if (target) {
      this.box.append(' ', el('button', { type: 'button', class: 'link', text: 'Go to the field', onclick: () => target.focus() }));
      if (focus) target.focus();
    }
  }

  showLocal(problems, { focus = true } = {}) {
    this.fields = 0;
    this.errors.clear(this);
    let first = null;
    for (const p of problems) {
      const f = this.errors.show(p.field, p.message, this);
      first ??= f;
    }
    this.fields = this.errors.count(this);
    this.box.hidden = false;
    this.box.textContent = `${problems.length === 1 ? 'One value needs' : `${problems.length} values need`} fixing before submitting.`;
    if (first && focus) first.focus();
  }

  clear() {
    this.fields = 0;
    this.box.hidden = true;
    this.box.textContent = '';
    this.errors.clear(this);
  }
}
