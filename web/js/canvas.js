// Canvas helpers shared by the charts and the stick figure.

import { subscriptRuns } from './format.js';

// Sizes the backing store of `canvas` to its CSS width (at least `minWidth`) × `cssHeight`
// times devicePixelRatio, so lines and text stay crisp, and returns a context drawing in CSS
// pixels.
export function setupCanvas(canvas, cssHeight, minWidth = 50) {
  const w = Math.max(minWidth, canvas.clientWidth || canvas.width);
  const h = cssHeight;
  const dpr = window.devicePixelRatio || 1;
  if (canvas.width !== Math.round(w * dpr) || canvas.height !== Math.round(h * dpr)) {
    canvas.width = Math.round(w * dpr);
    canvas.height = Math.round(h * dpr);
  }
  const ctx = canvas.getContext('2d');
  ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  return { ctx, w, h, dpr };
}

// Fixes a canvas's CSS height from its height attribute (the backing store changes with the DPR).
export function cssHeightOf(canvas, fallback) {
  const h = Number(canvas.getAttribute('height')) || fallback;
  canvas.style.height = `${h}px`;
  return h;
}

// fillText with "C_Γ"-style subscripts drawn smaller and lowered; honours textAlign
// (left, center, right) and keeps the context's font.
export function fillRich(ctx, text, x, y) {
  const runs = subscriptRuns(text);
  if (runs.length === 1 && !runs[0].sub) { ctx.fillText(text, x, y); return; }
  const font = ctx.font;
  const size = Number((/(\d+(?:\.\d+)?)px/.exec(font) || [0, 11])[1]);
  const subFont = font.replace(/(\d+(?:\.\d+)?)px/, `${Math.round(size * 0.75)}px`);
  const widths = runs.map((r) => { ctx.font = r.sub ? subFont : font; return ctx.measureText(r.text).width; });
  const total = widths.reduce((a, b) => a + b, 0);
  const align = ctx.textAlign;
  let px = align === 'center' ? x - total / 2 : align === 'right' || align === 'end' ? x - total : x;
  ctx.textAlign = 'left';
  runs.forEach((r, i) => {
    ctx.font = r.sub ? subFont : font;
    ctx.fillText(r.text, px, r.sub ? y + size * 0.3 : y);
    px += widths[i];
  });
  ctx.font = font;
  ctx.textAlign = align;
}
