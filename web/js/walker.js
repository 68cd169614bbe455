// The stick figure walking, drawn on a <canvas> from a trajectory document (gaitsynth.trajectory/1):
// play, pause, scrub, playback speed. Positions are interpolated linearly between samples; the
// trajectory covers whole half steps of a cyclic gait, so playback loops seamlessly by shifting the
// world by the distance the hip travelled over one loop. Like the server's GIF it shows the swing
// foot's path over the current single support with the clearance parabola it must stay above,
// the centre of mass projected on the ground, and a scale for the reaction arrows.

import { setupCanvas, cssHeightOf } from './canvas.js';

const LEG_COLORS = { a: '#1f5fbf', b: '#d9730d' };

function lerp(a, b, s) { return a + (b - a) * s; }
function lerpPoint(p, q, s) { return [lerp(p[0], q[0], s), lerp(p[1], q[1], s)]; }

export class Walker {
  constructor(canvas, { scrub, playButton, timeOut, rate, forces }) {
    this.canvas = canvas;
    this.scrub = scrub;
    this.playButton = playButton;
    this.timeOut = timeOut;
    this.rate = rate;
    this.forces = forces;
    this.samples = [];
    this.duration = 0;
    this.stride = 0;
    this.t = 0;
    this.loops = 0;
    this.playing = false;
    this.raf = 0;
    this.lastTick = 0;
    this.weight = 1;
    this.cssHeight = cssHeightOf(canvas, 320);
    this.speed = null;          // speed of the loaded gait, m/s
    this.stepLength = 0;
    this.clearance = 0;         // y_max of the clearance parabola, m

    playButton.addEventListener('click', () => this.toggle());
    scrub.addEventListener('input', () => this.seek(Number(scrub.value), { fromScrub: true }));
    rate.addEventListener('change', () => { this.lastTick = performance.now(); });
    forces.addEventListener('change', () => this.draw());
    if (typeof ResizeObserver === 'function') new ResizeObserver(() => this.draw()).observe(canvas);
  }

  get loaded() { return this.samples.length > 1; }

  // `trajectory`: the document (its robot gives the weight that scales the reaction arrows);
  // `clearance`: y_max of the gait's limits, for the parabola under the swing foot.
  load(trajectory, { clearance = 0 } = {}) {
    const wasPlaying = this.playing;
    this.pause();
    this.samples = trajectory.samples || [];
    const first = this.samples[0], last = this.samples[this.samples.length - 1];
    this.duration = last ? last.t - first.t : 0;
    this.t0 = first ? first.t : 0;
    this.stride = last ? last.hip[0] - first.hip[0] : 0;
    this.speed = trajectory.speed ?? null;
    this.stepLength = trajectory.step_length || 0;
    this.clearance = clearance;
    // each sample's phase: [first, last] index of the run of samples with its support
    this.phaseOf = new Array(this.samples.length);
    for (let i = 0; i < this.samples.length;) {
      let j = i;
      while (j + 1 < this.samples.length && this.samples[j + 1].support === this.samples[i].support) j++;
      for (let k = i; k <= j; k++) this.phaseOf[k] = [i, j];
      i = j + 1;
    }
    const r = trajectory.robot;
    if (r && r.links) {
      const m = r.links.torso.mass + 2 * (r.links.femur.mass + r.links.tibia.mass);
      this.weight = m * (r.gravity || 9.81);
    }
    this.loops = 0;
    this.scrub.max = String(this.duration);
    this.scrub.step = '0.001';
    this.seek(Math.min(this.t, this.duration));
    if (wasPlaying || this.autoplay) this.play();
  }

  clear() {
    this.pause();
    this.samples = [];
    this.speed = null;
    this.draw();
  }

  play() {
    if (!this.loaded || this.playing) return;
    this.playing = true;
    this.playButton.textContent = 'Pause';
    this.playButton.setAttribute('aria-pressed', 'true');
    this.lastTick = performance.now();
    const tick = (now) => {
      if (!this.playing) return;
      const dt = Math.min(0.1, (now - this.lastTick) / 1000) * Number(this.rate.value || 1);
      this.lastTick = now;
      let t = this.t + dt;
      if (t > this.duration) {
        t -= this.duration;
        this.loops += 1;
      }
      this.seek(t);
      this.raf = requestAnimationFrame(tick);
    };
    this.raf = requestAnimationFrame(tick);
  }

  pause() {
    this.playing = false;
    cancelAnimationFrame(this.raf);
    this.playButton.textContent = 'Play';
    this.playButton.setAttribute('aria-pressed', 'false');
    this.describe();
  }

  toggle() { if (this.playing) this.pause(); else this.play(); }

  seek(t, { fromScrub = false } = {}) {
    this.t = Math.max(0, Math.min(this.duration, t));
    if (fromScrub) this.loops = 0;
    else this.scrub.value = String(this.t);
    this.timeOut.textContent = `${this.t.toFixed(3)} s / ${this.duration.toFixed(3)} s`;
    this.draw();
    if (!this.playing) this.describe();
  }

  describe() {
    if (!this.loaded) return;
    const s = this.sampleAt(this.t);
    const what = s.support === 'double' ? 'double support' : `single support on leg ${s.support}`;
    this.canvas.setAttribute('aria-label', `Stick figure at t = ${this.t.toFixed(3)} s, ${what}, hip at ` +
      `x = ${s.hip[0].toFixed(3)} m, y = ${s.hip[1].toFixed(3)} m`);
  }

  // Interpolated geometry at time t (from the trajectory's start).
  sampleAt(t) {
    const S = this.samples;
    const tt = this.t0 + t;
    let lo = 0, hi = S.length - 1;
    while (hi - lo > 1) {
      const mid = (lo + hi) >> 1;
      if (S[mid].t <= tt) lo = mid; else hi = mid;
    }
    this.index = lo;
    const a = S[lo], b = S[hi];
    const span = b.t - a.t;
    const s = span > 0 ? Math.min(1, Math.max(0, (tt - a.t) / span)) : 0;
    const P = (f) => lerpPoint(f(a), f(b), s);
    return {
      support: s < 0.5 ? a.support : b.support,
      hip: P((x) => x.hip),
      top: P((x) => x.torso_top),
      com: P((x) => x.com),
      knees: { a: P((x) => x.knees.a), b: P((x) => x.knees.b) },
      feet: { a: P((x) => x.feet.a), b: P((x) => x.feet.b) },
      reactions: { a: P((x) => x.reactions.a), b: P((x) => x.reactions.b) },
    };
  }

  draw() {
    const { ctx, w: cssW, h: cssH } = setupCanvas(this.canvas, this.cssHeight, 100);
    ctx.fillStyle = '#fbfcfe';
    ctx.fillRect(0, 0, cssW, cssH);
    const groundY = cssH - 36;
    const scale = (groundY - 16) / 1.5;  // px per metre: RABBIT stands about 1.43 m tall
    if (!this.loaded) {
      ctx.fillStyle = '#5b6475';
      ctx.font = '13px system-ui, sans-serif';
      ctx.textAlign = 'center';
      ctx.fillText('No trajectory loaded', cssW / 2, cssH / 2);
      return;
    }
    const s = this.sampleAt(this.t);
    this.marks = { swingPathPoints: 0 };
    const shift = this.loops * this.stride;
    const camX = s.hip[0] + shift;
    const X = (p) => cssW / 2 + (p[0] + shift - camX) * scale;
    const Y = (p) => groundY - p[1] * scale;

    // ground with a tick every 0.1 m (world coordinates, so it scrolls as the robot walks)
    ctx.strokeStyle = '#8a93a3';
    ctx.lineWidth = 2;
    ctx.beginPath(); ctx.moveTo(0, groundY + 0.5); ctx.lineTo(cssW, groundY + 0.5); ctx.stroke();
    ctx.lineWidth = 1;
    ctx.fillStyle = '#5b6475';
    ctx.font = '10px system-ui, sans-serif';
    ctx.textAlign = 'center';
    const halfWidthM = cssW / 2 / scale;
    for (let k = Math.floor((camX - halfWidthM) * 10); k <= Math.ceil((camX + halfWidthM) * 10); k++) {
      const px = cssW / 2 + (k / 10 - camX) * scale;
      ctx.beginPath();
      ctx.moveTo(px, groundY);
      ctx.lineTo(px, groundY + (k % 10 === 0 ? 10 : 5));
      ctx.stroke();
      if (k % 5 === 0) ctx.fillText(`${(k / 10).toFixed(1)} m`, px, groundY + 20);
    }

    const line = (p, q, color, width) => {
      ctx.strokeStyle = color;
      ctx.lineWidth = width;
      ctx.lineCap = 'round';
      ctx.beginPath(); ctx.moveTo(X(p), Y(p)); ctx.lineTo(X(q), Y(q)); ctx.stroke();
    };
    const dot = (p, color, r) => {
      ctx.fillStyle = color;
      ctx.beginPath(); ctx.arc(X(p), Y(p), r, 0, 2 * Math.PI); ctx.fill();
    };

    // the swing foot's path over this single support, above the clearance parabola
    // y_max·(1 − x²/d²), x from the stance foot
    if (s.support === 'a' || s.support === 'b') {
      const stance = s.support, swing = stance === 'a' ? 'b' : 'a';
      const [first, last] = this.phaseOf[this.index] || [this.index, this.index];
      const d = this.stepLength, foot = this.samples[first].feet[stance];
      if (d > 0 && this.clearance > 0) {
        ctx.strokeStyle = '#b9c1cf';
        ctx.lineWidth = 1.25;
        ctx.setLineDash([5, 4]);
        ctx.beginPath();
        for (let i = 0; i <= 32; i++) {
          const x = -d + (2 * d * i) / 32;
          const p = [foot[0] + x, this.clearance * (1 - (x * x) / (d * d))];
          if (i) ctx.lineTo(X(p), Y(p)); else ctx.moveTo(X(p), Y(p));
        }
        ctx.stroke();
      }
      this.marks = { swingPathPoints: last - first + 1 };
      ctx.strokeStyle = LEG_COLORS[swing];
      ctx.globalAlpha = 0.45;
      ctx.lineWidth = 2;
      ctx.setLineDash([2, 3]);
      ctx.beginPath();
      for (let k = first; k <= last; k++) {
        const p = this.samples[k].feet[swing];
        if (k > first) ctx.lineTo(X(p), Y(p)); else ctx.moveTo(X(p), Y(p));
      }
      ctx.stroke();
      ctx.setLineDash([]);
      ctx.globalAlpha = 1;
    }
    // the centre of mass projected on the ground
    this.marks.comGround = [X(s.com), groundY];
    ctx.strokeStyle = 'rgba(179, 38, 30, 0.55)';
    ctx.lineWidth = 1;
    ctx.setLineDash([3, 3]);
    ctx.beginPath(); ctx.moveTo(X(s.com), Y(s.com)); ctx.lineTo(X(s.com), groundY); ctx.stroke();
    ctx.setLineDash([]);
    ctx.fillStyle = '#b3261e';
    ctx.beginPath();
    ctx.moveTo(X(s.com), groundY - 5); ctx.lineTo(X(s.com) + 5, groundY); ctx.lineTo(X(s.com), groundY + 5); ctx.lineTo(X(s.com) - 5, groundY);
    ctx.fill();

    // the leg further from the viewer first (leg b), then the torso, then leg a
    for (const leg of ['b', 'a']) {
      line(s.hip, s.knees[leg], LEG_COLORS[leg], 7);
      line(s.knees[leg], s.feet[leg], LEG_COLORS[leg], 6);
      dot(s.knees[leg], '#1d2330', 3.5);
      dot(s.feet[leg], LEG_COLORS[leg], 4);
      if (leg === 'b') line(s.hip, s.top, '#3b4252', 9);
    }
    dot(s.hip, '#1d2330', 5);
    // centre of mass
    ctx.strokeStyle = '#b3261e';
    ctx.lineWidth = 1.5;
    const cx = X(s.com), cy = Y(s.com);
    ctx.beginPath(); ctx.arc(cx, cy, 5, 0, 2 * Math.PI);
    ctx.moveTo(cx - 7, cy); ctx.lineTo(cx + 7, cy); ctx.moveTo(cx, cy - 7); ctx.lineTo(cx, cy + 7); ctx.stroke();

    if (this.forces.checked) {
      const k = 0.6 / this.weight;  // the robot's weight draws as 0.6 m
      for (const leg of ['a', 'b']) {
        const R = s.reactions[leg];
        if (Math.hypot(R[0], R[1]) < 1e-6) continue;
        const f = s.feet[leg];
        const tip = [f[0] + R[0] * k, f[1] + R[1] * k];
        line(f, tip, '#1e7a3c', 2);
        const ang = Math.atan2(-(tip[1] - f[1]), tip[0] - f[0]);
        ctx.fillStyle = '#1e7a3c';
        ctx.beginPath();
        ctx.moveTo(X(tip), Y(tip));
        ctx.lineTo(X(tip) - 8 * Math.cos(ang - 0.4), Y(tip) - 8 * Math.sin(ang - 0.4));
        ctx.lineTo(X(tip) - 8 * Math.cos(ang + 0.4), Y(tip) - 8 * Math.sin(ang + 0.4));
        ctx.fill();
      }
      // scale: a bar of a round force near a quarter of the weight
      const quarter = this.weight / 4;
      const mag = 10 ** Math.floor(Math.log10(quarter));
      const bar = [1, 2, 5, 10].map((m) => m * mag).filter((v) => v <= quarter).pop() || mag;
      const len = bar * k * scale;
      const bx = cssW - 14 - len, by = 22;
      ctx.strokeStyle = '#1e7a3c';
      ctx.lineWidth = 2;
      ctx.beginPath(); ctx.moveTo(bx, by); ctx.lineTo(bx + len, by);
      ctx.moveTo(bx, by - 4); ctx.lineTo(bx, by + 4); ctx.moveTo(bx + len, by - 4); ctx.lineTo(bx + len, by + 4); ctx.stroke();
      ctx.fillStyle = '#1e7a3c';
      ctx.font = '11px system-ui, sans-serif';
      ctx.textAlign = 'right';
      ctx.fillText(`reaction ${bar} N (weight ${Math.round(this.weight)} N)`, cssW - 14, by + 16);
      this.forceScale = { newtons: bar, px: len };
    }

    // caption
    ctx.fillStyle = '#1d2330';
    ctx.font = '12px system-ui, sans-serif';
    ctx.textAlign = 'left';
    const support = s.support === 'double' ? 'double support' : `single support on ${s.support}`;
    ctx.fillText(`t = ${this.t.toFixed(3)} s · ${support}`, 10, 18);
    ctx.fillStyle = LEG_COLORS.a; ctx.fillText('■ leg a', 10, 34);
    ctx.fillStyle = LEG_COLORS.b; ctx.fillText('■ leg b', 64, 34);
  }
}
