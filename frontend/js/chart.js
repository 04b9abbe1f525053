// A small line chart on a canvas (no chart library): one line per series over a shared time axis, with
// axes, grid and tick labels. Steps (`step: true`) keep a value until the next point, as a score does.

import { duration } from "./util.js";

function niceStep(raw) {
  if (!(raw > 0)) return 1;
  const p = 10 ** Math.floor(Math.log10(raw));
  const f = raw / p;
  return (f < 1.5 ? 1 : f < 3.5 ? 2 : f < 7.5 ? 5 : 10) * p;
}

/** A tick spacing in seconds that reads well as m:ss (10 s, 30 s, 1 min, 5 min, ...). */
function timeStep(raw) {
  for (const s of [1, 2, 5, 10, 15, 30, 60, 120, 300, 600, 900, 1800, 3600]) if (s >= raw) return s;
  return niceStep(raw / 3600) * 3600;
}

export class LineChart {
  /** `opts`: {yLabel, yMin, yMax (a floor for the top), step, timeAxis (x in seconds shown as m:ss)} */
  constructor(canvas, opts = {}) {
    this.canvas = canvas;
    this.opts = { yLabel: "", yMin: 0, yMax: 1, step: false, timeAxis: true, ...opts };
    this.series = []; // [{label, color, points: [[x, y], ...]}]
    this._raf = 0;
    const ro = new ResizeObserver(() => this.invalidate());
    ro.observe(canvas);
  }

  set(series) {
    this.series = series || [];
    this.invalidate();
  }

  invalidate() {
    if (this._raf) return;
    this._raf = requestAnimationFrame(() => {
      this._raf = 0;
      this.draw();
    });
  }

  draw() {
    const c = this.canvas;
    const r = c.getBoundingClientRect();
    const w = Math.max(1, r.width);
    const h = Math.max(1, r.height);
    const dpr = window.devicePixelRatio || 1;
    if (c.width !== Math.round(w * dpr) || c.height !== Math.round(h * dpr)) {
      c.width = Math.round(w * dpr);
      c.height = Math.round(h * dpr);
    }
    const ctx = c.getContext("2d");
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    ctx.fillStyle = "#11161c";
    ctx.fillRect(0, 0, w, h);
    const pad = { l: 44, r: 12, t: 12, b: 26 };
    const pw = Math.max(10, w - pad.l - pad.r);
    const ph = Math.max(10, h - pad.t - pad.b);
    let x1 = 1;
    let y0 = this.opts.yMin;
    let y1 = this.opts.yMax;
    for (const s of this.series) {
      for (const [x, y] of s.points) {
        x1 = Math.max(x1, x);
        y0 = Math.min(y0, y);
        y1 = Math.max(y1, y);
      }
    }
    if (y1 - y0 < 1e-9) y1 = y0 + 1;
    const X = (x) => pad.l + (x / x1) * pw;
    const Y = (y) => pad.t + ph - ((y - y0) / (y1 - y0)) * ph;

    ctx.font = "10px system-ui, sans-serif";
    ctx.lineWidth = 1;
    const ys = niceStep((y1 - y0) / 4);
    ctx.textAlign = "right";
    for (let y = Math.ceil(y0 / ys) * ys; y <= y1 + 1e-9; y += ys) {
      ctx.strokeStyle = Math.abs(y) < ys / 2 ? "rgba(255,255,255,0.25)" : "rgba(255,255,255,0.08)";
      ctx.beginPath();
      ctx.moveTo(pad.l, Math.round(Y(y)) + 0.5);
      ctx.lineTo(pad.l + pw, Math.round(Y(y)) + 0.5);
      ctx.stroke();
      ctx.fillStyle = "rgba(201,211,221,0.7)";
      ctx.fillText(String(Number(y.toFixed(3))), pad.l - 4, Y(y) + 3);
    }
    const xs = this.opts.timeAxis ? timeStep(x1 / 6) : niceStep(x1 / 6);
    ctx.textAlign = "center";
    for (let x = 0; x <= x1 + 1e-9; x += xs) {
      ctx.strokeStyle = "rgba(255,255,255,0.08)";
      ctx.beginPath();
      ctx.moveTo(Math.round(X(x)) + 0.5, pad.t);
      ctx.lineTo(Math.round(X(x)) + 0.5, pad.t + ph);
      ctx.stroke();
      ctx.fillStyle = "rgba(201,211,221,0.7)";
      ctx.fillText(this.opts.timeAxis ? duration(x) : String(x), X(x), pad.t + ph + 14);
    }
    ctx.textAlign = "left";
    if (this.opts.yLabel) {
      ctx.fillStyle = "rgba(201,211,221,0.55)";
      ctx.fillText(this.opts.yLabel, pad.l + 4, pad.t + 10);
    }

    for (const s of this.series) {
      if (!s.points.length) continue;
      ctx.beginPath();
      s.points.forEach(([x, y], i) => {
        if (i === 0) ctx.moveTo(X(x), Y(y));
        else {
          if (this.opts.step) ctx.lineTo(X(x), Y(s.points[i - 1][1]));
          ctx.lineTo(X(x), Y(y));
        }
      });
      ctx.strokeStyle = s.color;
      ctx.lineWidth = 2.2;
      ctx.setLineDash(s.dash || []);
      ctx.stroke();
      ctx.setLineDash([]);
      for (const [x, y] of s.points) {
        ctx.beginPath();
        ctx.arc(X(x), Y(y), 2.5, 0, 2 * Math.PI);
        ctx.fillStyle = s.color;
        ctx.fill();
      }
    }
    c.dataset.drawn = String((Number(c.dataset.drawn) || 0) + 1);
    c.dataset.series = String(this.series.length);
  }
}
