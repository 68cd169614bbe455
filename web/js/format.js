// Number and text formatting shared by the views.

export function fmt(value, digits = 4) {
  if (value === null || value === undefined || Number.isNaN(value)) return '–';
  if (typeof value !== 'number') return String(value);
  if (!Number.isFinite(value)) return value > 0 ? '∞' : '−∞';
  const a = Math.abs(value);
  if (a !== 0 && (a < 1e-3 || a >= 1e6)) return value.toExponential(Math.max(1, digits - 2)).replace(/-/g, '−');
  return Number(value.toPrecision(digits)).toString().replace(/-/g, '−');
}

export function fmtUnit(value, unit, digits = 4) {
  const text = fmt(value, digits);
  return text === '–' ? text : `${text} ${unit}`;
}

export function shortId(id) {
  return id ? id.slice(0, 8) : '';
}

export function fmtTime(iso) {
  if (!iso) return '';
  const d = new Date(iso);
  if (Number.isNaN(d.getTime())) return iso;
  return d.toLocaleString(undefined, { year: 'numeric', month: 'short', day: 'numeric', hour: '2-digit', minute: '2-digit', second: '2-digit' });
}

// Element factory: el('td', {class: 'num', text: '1'}, child...)
export function el(tag, attrs = {}, ...children) {
  const node = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (v === undefined || v === null || v === false) continue;
    if (k === 'text') node.textContent = v;
    else if (k === 'class') node.className = v;
    else if (k === 'dataset') Object.assign(node.dataset, v);
    else if (k.startsWith('on') && typeof v === 'function') node.addEventListener(k.slice(2), v);
    else if (v === true) node.setAttribute(k, '');
    else node.setAttribute(k, String(v));
  }
  for (const c of children.flat()) {
    if (c === null || c === undefined || c === false) continue;
    node.append(c instanceof Node ? c : document.createTextNode(String(c)));
  }
  return node;
}

// Text with subscripts written as "C_Γ", "y_max" or "T_{ss}" as DOM nodes (<sub>), so that
// symbols read as in the paper instead of with a literal underscore.
const SUBSCRIPT = /_(\{[^}]*\}|[A-Za-zΓα-ω0-9]+)/g;
export function richText(text) {
  const out = [];
  let last = 0;
  for (const m of String(text).matchAll(SUBSCRIPT)) {
    if (m.index > last) out.push(document.createTextNode(text.slice(last, m.index)));
    const sub = m[1].startsWith('{') ? m[1].slice(1, -1) : m[1];
    out.push(el('sub', { text: sub }));
    last = m.index + m[0].length;
  }
  if (last < text.length) out.push(document.createTextNode(text.slice(last)));
  return out;
}

// The same split for canvas text: [{ text, sub }] runs.
export function subscriptRuns(text) {
  const out = [];
  let last = 0;
  for (const m of String(text).matchAll(SUBSCRIPT)) {
    if (m.index > last) out.push({ text: text.slice(last, m.index), sub: false });
    out.push({ text: m[1].startsWith('{') ? m[1].slice(1, -1) : m[1], sub: true });
    last = m.index + m[0].length;
  }
  if (last < text.length) out.push({ text: text.slice(last), sub: false });
  return out;
}

// Units as the server's field table writes them ("kg m^2", "N m s/rad") in print form.
export function prettyUnit(unit) {
  return String(unit || '').replace(/\^2/g, '²').replace(/\^3/g, '³').replace(/ /g, '·');
}
