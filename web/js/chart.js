// A small line/scatter chart on a <canvas>: one or more panels stacked vertically sharing the x
// axis, linear or log y, crisp at any device pixel ratio, redrawn on resize. No dependencies.
//
//   const chart = new Chart(canvas);
//   chart.draw({ xLabel, panels: [{ label, log, series: [{ label, color, points: [[x, y]...],
//                mode: 'line' | 'points' | 'both', marker: (point) => 'filled' | 'hollow' | 'cross' }] ,
//                guides: [{ y, label }] }] });
//   chart.hit(clientX, clientY, accept?, radius = 24) → { series, index, point } of the nearest
//   marker within `radius` px that `accept` takes, or null
//   chart.enableTooltip(tip, describe, accept?) shows `describe(marker)` in the element `tip` and a
//   pointer cursor while the mouse is near a marker.
// A panel with `robust: true` keeps its linear axis on the bulk of the data: values far above
// (or below) it, such as one 1e6 criterion of a random start, are drawn clipped at the edge.
// Labels may carry subscripts written "C_Γ", "y_{max}".

import { setupCanvas, cssHeightOf, fillRich } from './canvas.js';

function niceStep(span, count) {
  const raw = span / Math.max(1, count);
  const mag = 10 ** Math.floor(Math.log10(raw));
  const norm = raw / mag;
  return (norm < 1.5 ? 1 : norm < 3 ? 2 : norm < 7 ? 5 : 10) * mag;
}

function linearTicks(lo, hi, count) {
  if (!(hi > lo)) return [lo];
  const step = niceStep(hi - lo, count);
  const out = [];
  for (let v = Math.ceil(lo / step) * step; v <= hi + step * 1e-9; v += step) out.push(Math.abs(v) < step * 1e-9 ? 0 : v);
  return out;
}

function tickText(v) {
  const a = Math.abs(v);
  if (a !== 0 && (a >= 1e5 || a < 1e-3)) return v.toExponential(0).replace(/-/g, '−');
  return Number(v.toPrecision(4)).toString().replace(/-/g, '−');
}

export class Chart {
  constructor(canvas, { emptyText = 'No data yet' } = {}) {
    this.canvas = canvas;
    this.emptyText = emptyText;
    this.model = null;
    this.markers = [];
    this.ranges = [];  // per panel: { lo, hi, clipped } of the last drawing (data units, before log)
    this.cssHeight = cssHeightOf(canvas, 180);
    if (typeof ResizeObserver === 'function') {
      this.observer = new ResizeObserver(() => this.model && this.draw(this.model));
      this.observer.observe(canvas);
    }
  }

  draw(model) {
    this.model = model;
    const { ctx, w, h } = setupCanvas(this.canvas, this.cssHeight);
    ctx.clearRect(0, 0, w, h);
    ctx.fillStyle = '#fff';
    ctx.fillRect(0, 0, w, h);
    this.markers = [];
    this.ranges = [];
    const panels = model.panels || [];
    const all = panels.flatMap((p) => p.series.flatMap((s) => s.points)).filter((p) => Number.isFinite(p[0]));
    ctx.font = '11px system-ui, sans-serif';
    if (!all.length) {
      ctx.fillStyle = '#5b6475';
      ctx.textAlign = 'center';
      fillRich(ctx, model.emptyText || this.emptyText, w / 2, h / 2);
      return;
    }
    let xlo = model.xMin ?? Math.min(...all.map((p) => p[0]));
    let xhi = model.xMax ?? Math.max(...all.map((p) => p[0]));
    if (!(xhi > xlo)) { xlo -= 0.5; xhi += 0.5; }
    const left = 58, right = 12, top = 8, bottom = 30, gap = 18;
    const plotW = w - left - right;
    const panelH = (h - top - bottom - gap * (panels.length - 1)) / panels.length;
    const X = (x) => left + ((x - xlo) / (xhi - xlo)) * plotW;

    panels.forEach((panel, pi) => {
      const y0 = top + pi * (panelH + gap);
      const tx = (v) => (panel.log ? Math.log10(Math.max(v, panel.floor ?? 1e-12)) : v);
      const ys = panel.series.flatMap((s) => s.points.map((p) => p[1])).filter((v) => Number.isFinite(v)).map(tx);
      let clipped = false;
      if (panel.robust && !panel.log && ys.length >= 5) {
        const sorted = [...ys].sort((a, b) => a - b);
        const q = (f) => sorted[Math.round(f * (sorted.length - 1))];
        const q10 = q(0.1), q90 = q(0.9);
        const spread = Math.max(q90 - q10, Math.abs(q90) * 0.05, 1e-12);
        const keep = ys.filter((v) => v <= q90 + 3 * spread && v >= q10 - 3 * spread);
        clipped = keep.length < ys.length;
        ys.length = 0;
        ys.push(...keep);
      }
      for (const g of panel.guides || []) ys.push(tx(g.y));
      let ylo = ys.length ? Math.min(...ys) : 0, yhi = ys.length ? Math.max(...ys) : 1;
      if (!(yhi > ylo)) { const d = Math.abs(ylo) * 0.1 || 1; ylo -= d; yhi += d; }
      const pad = (yhi - ylo) * 0.08;
      ylo -= pad; yhi += pad;
      this.ranges.push({ lo: ylo, hi: yhi, clipped });
      // clipped values sit on the panel's edge
      const Y = (v) => y0 + panelH - ((Math.min(yhi, Math.max(ylo, tx(v))) - ylo) / (yhi - ylo)) * panelH;

      // frame and grid
      ctx.strokeStyle = '#d5d9e0';
      ctx.lineWidth = 1;
      ctx.strokeRect(left + 0.5, y0 + 0.5, plotW, panelH);
      ctx.fillStyle = '#5b6475';
      ctx.textAlign = 'right';
      ctx.textBaseline = 'middle';
      const ticks = Math.max(2, Math.min(4, Math.floor(panelH / 28)));
      const yt = panel.log
        ? linearTicks(Math.ceil(ylo), Math.floor(yhi), ticks).filter((v) => Number.isInteger(v)).map((e) => 10 ** e)
        : linearTicks(ylo, yhi, ticks);
      for (const v of yt) {
        const py = Math.round(Y(v)) + 0.5;
        if (py < y0 || py > y0 + panelH) continue;
        ctx.strokeStyle = '#eef0f4';
        ctx.beginPath(); ctx.moveTo(left, py); ctx.lineTo(left + plotW, py); ctx.stroke();
        ctx.fillText(panel.log ? `1e${Math.round(Math.log10(v))}`.replace(/-/g, '−') : tickText(v), left - 4, py);
      }
      for (const g of panel.guides || []) {
        const py = Math.round(Y(g.y)) + 0.5;
        ctx.strokeStyle = '#b3261e';
        ctx.setLineDash([4, 3]);
        ctx.beginPath(); ctx.moveTo(left, py); ctx.lineTo(left + plotW, py); ctx.stroke();
        ctx.setLineDash([]);
        if (g.label) { ctx.fillStyle = '#b3261e'; ctx.textAlign = 'left'; ctx.fillText(g.label, left + 4, py - 7); }
      }
      ctx.save();
      ctx.translate(12, y0 + panelH / 2);
      ctx.rotate(-Math.PI / 2);
      ctx.textAlign = 'center';
      ctx.fillStyle = '#1d2330';
      fillRich(ctx, panel.label || '', 0, 0);
      ctx.restore();
      if (clipped) {
        ctx.fillStyle = '#8a5a00';
        ctx.textAlign = 'right';
        ctx.textBaseline = 'top';
        ctx.fillText('outliers clipped to the edge', left + plotW - 4, y0 + 3);
      }

      // series
      ctx.save();
      ctx.beginPath();
      ctx.rect(left, y0, plotW, panelH);
      ctx.clip();
      panel.series.forEach((s, si) => {
        const pts = s.points.filter((p) => Number.isFinite(p[0]) && Number.isFinite(p[1]));
        const mode = s.mode || 'line';
        ctx.strokeStyle = s.color || '#1f5fbf';
        ctx.fillStyle = s.color || '#1f5fbf';
        ctx.lineWidth = 1.75;
        if (mode !== 'points' && pts.length) {
          // a non-finite value breaks the line (phase boundaries where a quantity jumps)
          ctx.beginPath();
          if (s.dash) ctx.setLineDash(s.dash);
          let pen = false;
          for (const p of s.points) {
            if (!Number.isFinite(p[0]) || !Number.isFinite(p[1])) { pen = false; continue; }
            if (pen) ctx.lineTo(X(p[0]), Y(p[1])); else ctx.moveTo(X(p[0]), Y(p[1]));
            pen = true;
          }
          ctx.stroke();
          ctx.setLineDash([]);
        }
        if (mode !== 'line' || pts.length === 1) {
          s.points.forEach((p, index) => {
            if (!Number.isFinite(p[0]) || !Number.isFinite(p[1])) return;
            const px = X(p[0]), py = Y(p[1]);
            const kind = s.marker ? s.marker(p, index) : 'filled';
            ctx.beginPath();
            if (kind === 'cross') {
              ctx.strokeStyle = '#b3261e';
              ctx.moveTo(px - 5, py - 5); ctx.lineTo(px + 5, py + 5);
              ctx.moveTo(px + 5, py - 5); ctx.lineTo(px - 5, py + 5);
              ctx.stroke();
              ctx.strokeStyle = s.color || '#1f5fbf';
            } else {
              ctx.arc(px, py, kind === 'selected' ? 6.5 : 4.5, 0, 2 * Math.PI);
              if (kind === 'hollow') { ctx.fillStyle = '#fff'; ctx.fill(); ctx.stroke(); ctx.fillStyle = s.color || '#1f5fbf'; }
              else { ctx.fill(); if (kind === 'selected') { ctx.strokeStyle = '#1d2330'; ctx.stroke(); ctx.strokeStyle = s.color; } }
            }
            this.markers.push({ series: si, index, point: p, px, py });
          });
        }
      });
      ctx.restore();

      // x axis on the last panel
      if (pi === panels.length - 1) {
        ctx.fillStyle = '#5b6475';
        ctx.textAlign = 'center';
        ctx.textBaseline = 'top';
        for (const v of linearTicks(xlo, xhi, Math.max(2, Math.floor(plotW / 70)))) {
          const px = Math.round(X(v)) + 0.5;
          ctx.fillText(tickText(v), px, y0 + panelH + 4);
        }
        ctx.fillStyle = '#1d2330';
        fillRich(ctx, model.xLabel || '', left + plotW / 2, y0 + panelH + 16);
      }
    });

    // legend (top right of the first panel)
    const legend = panels.flatMap((p) => p.series.filter((s) => s.label && s.points.length))
      .filter((s, i, all) => all.findIndex((t) => t.label === s.label) === i);
    if (model.legend && legend.length) {
      ctx.textAlign = 'right';
      ctx.textBaseline = 'top';
      let ly = top + 4;
      for (const s of legend) {
        ctx.fillStyle = s.color;
        ctx.fillRect(w - right - 10, ly + 2, 8, 8);
        ctx.fillStyle = '#1d2330';
        fillRich(ctx, s.label, w - right - 14, ly);
        ly += 14;
      }
    }
  }

  // The marker nearest to a client position (within `radius` px), or null.
  hit(clientX, clientY, accept = () => true, radius = 24) {
    const r = this.canvas.getBoundingClientRect();
    const x = clientX - r.left, y = clientY - r.top;
    let best = null, bestD = radius * radius;
    for (const m of this.markers) {
      if (!accept(m)) continue;
      const d = (m.px - x) ** 2 + (m.py - y) ** 2;
      if (d < bestD) { bestD = d; best = m; }
    }
    return best;
  }

  enableTooltip(tip, describe, accept = () => true) {
    const c = this.canvas;
    c.addEventListener('mousemove', (ev) => {
      const m = this.hit(ev.clientX, ev.clientY, accept);
      c.style.cursor = m ? 'pointer' : '';
      if (!m) { tip.hidden = true; return; }
      tip.textContent = describe(m);
      tip.hidden = false;
      const left = Math.min(m.px + 12, c.clientWidth - tip.offsetWidth - 4);
      tip.style.left = `${Math.max(0, left)}px`;
      tip.style.top = `${Math.max(0, m.py - tip.offsetHeight - 8)}px`;
    });
    c.addEventListener('mouseleave', () => { tip.hidden = true; c.style.cursor = ''; });
  }
}
