// Offline map of the local ENU frame on a canvas: grid, scale bar, north arrow, checkpoints with their
// acceptance radius, the trajectory, GPS fixes with their uncertainty, the robot, its planned path and
// the route to the checkpoint over the navigator's remembered map (dashed); or several runs' trajectories
// (`tracks`), each in its own colour.
// With a tile URL template ({z}/{x}/{y}) and the frame's WGS84 origin, web-mercator tiles are drawn
// underneath; without internet they simply fail to load and the map stays as it is.
// An `edit` handler ({down, move, up, click}, each given the ENU point and the event) lets a page take a
// press before the map pans it (the mission editor drags checkpoints this way, and adds them on a click).

const R_EARTH = 6378137;
const COLORS = {
  bg: "#11161c",
  grid: "rgba(255,255,255,0.07)",
  gridMajor: "rgba(255,255,255,0.16)",
  text: "#c9d3dd",
  traj: "#4fc3f7",
  gps: "rgba(255, 213, 79, 0.9)",
  gpsSigma: "rgba(255, 213, 79, 0.13)",
  cp: "#ef5350",
  cpReached: "#66bb6a",
  cpTarget: "#ffa726",
  robot: "#ffffff",
  path: "#ff9800",
  route: "rgba(255, 152, 0, 0.55)",
  sigma: "rgba(79,195,247,0.18)",
};

function niceStep(raw) {
  const p = 10 ** Math.floor(Math.log10(raw));
  const f = raw / p;
  return (f < 1.5 ? 1 : f < 3.5 ? 2 : f < 7.5 ? 5 : 10) * p;
}

function fmtMetres(m) {
  return m >= 1000 ? `${(m / 1000).toFixed(m >= 10000 ? 0 : 1)} km` : `${m >= 10 ? m.toFixed(0) : m.toFixed(1)} m`;
}

export class EnuMap {
  constructor(canvas, { follow = false, onUserMove = null, edit = null } = {}) {
    this.canvas = canvas;
    this.edit = edit;
    this.ctx = canvas.getContext("2d");
    this.center = [0, 0]; // ENU metres at the canvas centre
    this.scale = 2; // px per metre
    this.follow = follow;
    this.onUserMove = onUserMove;
    this.userMoved = false;
    this.data = {
      checkpoints: [], // {e, n, r, name, reached, target}
      trajectory: [], // [e, n]
      gps: [], // {e, n, sigma}
      robot: null, // {e, n, yaw, sigma}
      path: null, // [[e, n], ...]
      route: null, // [[e, n], ...] to the checkpoint
      tracks: [], // [{points: [[e, n], ...], color}]: several runs' trajectories overlaid
      origin: null, // {lat, lon}
    };
    this.tileUrl = null;
    this.tiles = new Map();
    this.tileErrors = 0;
    this._raf = 0;
    this._dirty = true;
    this._bind();
    const ro = new ResizeObserver(() => this.invalidate());
    ro.observe(canvas);
    this._ro = ro;
  }

  _bind() {
    const c = this.canvas;
    let drag = null;
    let grab = false; // the edit handler took this press
    const at = (ev) => {
      const rect = c.getBoundingClientRect();
      return this.toEnu(ev.clientX - rect.left, ev.clientY - rect.top);
    };
    c.addEventListener("pointerdown", (ev) => {
      c.setPointerCapture(ev.pointerId);
      if (this.edit && this.edit.down && this.edit.down(at(ev), ev)) {
        grab = true;
        drag = null;
        return;
      }
      drag = { x: ev.clientX, y: ev.clientY, c: [...this.center], moved: false };
    });
    c.addEventListener("pointermove", (ev) => {
      if (grab) {
        if (this.edit.move) this.edit.move(at(ev), ev);
        return;
      }
      if (!drag) return;
      const dx = ev.clientX - drag.x;
      const dy = ev.clientY - drag.y;
      if (Math.abs(dx) + Math.abs(dy) > 3) {
        drag.moved = true;
        this._userMove();
      }
      this.center = [drag.c[0] - dx / this.scale, drag.c[1] + dy / this.scale];
      this.invalidate();
    });
    const end = (ev) => {
      if (grab && this.edit.up) this.edit.up(at(ev), ev);
      else if (drag && !drag.moved && ev.type === "pointerup" && this.edit && this.edit.click) {
        this.edit.click(at(ev), ev);
      }
      grab = false;
      drag = null;
    };
    c.addEventListener("pointerup", end);
    c.addEventListener("pointercancel", end);
    c.addEventListener(
      "wheel",
      (ev) => {
        ev.preventDefault();
        const rect = c.getBoundingClientRect();
        const before = this.toEnu(ev.clientX - rect.left, ev.clientY - rect.top);
        const k = Math.exp(-ev.deltaY * 0.0015);
        this.scale = Math.min(200, Math.max(0.02, this.scale * k));
        const after = this.toEnu(ev.clientX - rect.left, ev.clientY - rect.top);
        this.center = [this.center[0] + before[0] - after[0], this.center[1] + before[1] - after[1]];
        this._userMove();
        this.invalidate();
      },
      { passive: false },
    );
    c.addEventListener("dblclick", () => {
      if (this.edit) return; // two clicks that add checkpoints must not also move the view
      this.userMoved = false;
      this.fit();
    });
  }

  _userMove() {
    this.userMoved = true;
    if (this.onUserMove) this.onUserMove();
  }

  set(partial) {
    Object.assign(this.data, partial);
    this.invalidate();
  }

  setTileUrl(url) {
    if (url === this.tileUrl) return;
    this.tileUrl = url || null;
    this.tiles.clear();
    this.invalidate();
  }

  get size() {
    const r = this.canvas.getBoundingClientRect();
    return [Math.max(1, r.width), Math.max(1, r.height)];
  }

  toPx(e, n) {
    const [w, h] = this.size;
    return [w / 2 + (e - this.center[0]) * this.scale, h / 2 - (n - this.center[1]) * this.scale];
  }

  toEnu(x, y) {
    const [w, h] = this.size;
    return [this.center[0] + (x - w / 2) / this.scale, this.center[1] - (y - h / 2) / this.scale];
  }

  /** Fit checkpoints (with radius), trajectory and robot into view. */
  fit(pad = 28) {
    const pts = [];
    for (const cp of this.data.checkpoints) {
      const r = cp.r || 0;
      pts.push([cp.e - r, cp.n - r], [cp.e + r, cp.n + r]);
    }
    for (const p of this.data.trajectory) pts.push(p);
    for (const t of this.data.tracks || []) for (const p of t.points) pts.push(p);
    if (this.data.robot) pts.push([this.data.robot.e, this.data.robot.n]);
    if (!pts.length) pts.push([-20, -20], [20, 20]);
    let [x0, y0, x1, y1] = [Infinity, Infinity, -Infinity, -Infinity];
    for (const [e, n] of pts) {
      x0 = Math.min(x0, e);
      y0 = Math.min(y0, n);
      x1 = Math.max(x1, e);
      y1 = Math.max(y1, n);
    }
    const [w, h] = this.size;
    const spanX = Math.max(x1 - x0, 10);
    const spanY = Math.max(y1 - y0, 10);
    this.scale = Math.max(0.02, Math.min((w - 2 * pad) / spanX, (h - 2 * pad) / spanY, 60));
    this.center = [(x0 + x1) / 2, (y0 + y1) / 2];
    this.invalidate();
  }

  invalidate() {
    this._dirty = true;
    if (this._raf) return;
    this._raf = requestAnimationFrame(() => {
      this._raf = 0;
      if (this._dirty) this.draw();
    });
  }

  draw() {
    this._dirty = false;
    const c = this.canvas;
    const dpr = window.devicePixelRatio || 1;
    const [w, h] = this.size;
    if (c.width !== Math.round(w * dpr) || c.height !== Math.round(h * dpr)) {
      c.width = Math.round(w * dpr);
      c.height = Math.round(h * dpr);
    }
    const ctx = this.ctx;
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    if (this.follow && !this.userMoved && this.data.robot) {
      this.center = [this.data.robot.e, this.data.robot.n];
    }
    ctx.fillStyle = COLORS.bg;
    ctx.fillRect(0, 0, w, h);
    const tilesDrawn = this._drawTiles(ctx, w, h);
    this._drawGrid(ctx, w, h, tilesDrawn);
    this._drawData(ctx);
    this._drawScale(ctx, w, h);
    this._drawNorth(ctx, w);
    if (tilesDrawn) {
      ctx.fillStyle = "rgba(0,0,0,0.55)";
      ctx.fillRect(w - 150, h - 16, 150, 16);
      ctx.fillStyle = COLORS.text;
      ctx.font = "10px system-ui, sans-serif";
      ctx.textAlign = "right";
      let host = "";
      try {
        host = new URL(this.tileUrl.replace(/[{}]/g, "")).host;
      } catch {
        host = "tiles";
      }
      ctx.fillText(`basemap: ${host}`, w - 4, h - 4);
      ctx.textAlign = "left";
    }
    c.dataset.drawn = String((Number(c.dataset.drawn) || 0) + 1);
  }

  _drawGrid(ctx, w, h, faint) {
    const step = niceStep(80 / this.scale);
    const [e0, n1] = this.toEnu(0, 0);
    const [e1, n0] = this.toEnu(w, h);
    ctx.lineWidth = 1;
    for (let e = Math.floor(e0 / step) * step; e <= e1; e += step) {
      const [x] = this.toPx(e, 0);
      const major = Math.abs(e) < step / 2;
      ctx.strokeStyle = major ? COLORS.gridMajor : COLORS.grid;
      if (faint && !major) continue;
      ctx.beginPath();
      ctx.moveTo(Math.round(x) + 0.5, 0);
      ctx.lineTo(Math.round(x) + 0.5, h);
      ctx.stroke();
    }
    for (let n = Math.floor(n0 / step) * step; n <= n1; n += step) {
      const [, y] = this.toPx(0, n);
      const major = Math.abs(n) < step / 2;
      ctx.strokeStyle = major ? COLORS.gridMajor : COLORS.grid;
      if (faint && !major) continue;
      ctx.beginPath();
      ctx.moveTo(0, Math.round(y) + 0.5);
      ctx.lineTo(w, Math.round(y) + 0.5);
      ctx.stroke();
    }
    ctx.fillStyle = "rgba(201,211,221,0.55)";
    ctx.font = "10px system-ui, sans-serif";
    ctx.fillText(`grid ${fmtMetres(step)}`, 6, 14);
  }

  _drawData(ctx) {
    const d = this.data;
    // checkpoints: acceptance radius, marker, label
    d.checkpoints.forEach((cp, i) => {
      const [x, y] = this.toPx(cp.e, cp.n);
      const color = cp.reached ? COLORS.cpReached : cp.target ? COLORS.cpTarget : COLORS.cp;
      const r = Math.max(3, (cp.r || 0) * this.scale);
      ctx.beginPath();
      ctx.arc(x, y, r, 0, 2 * Math.PI);
      ctx.fillStyle = `${color}22`;
      ctx.fill();
      ctx.strokeStyle = color;
      ctx.lineWidth = cp.target ? 2.5 : 1.2;
      ctx.setLineDash(cp.reached ? [] : [5, 4]);
      ctx.stroke();
      ctx.setLineDash([]);
      ctx.beginPath();
      ctx.arc(x, y, 4, 0, 2 * Math.PI);
      ctx.fillStyle = color;
      ctx.fill();
      ctx.fillStyle = COLORS.text;
      ctx.font = "bold 11px system-ui, sans-serif";
      ctx.fillText(`${cp.reached ? "✓ " : ""}${cp.name || `CP${i + 1}`}`, x + 7, y - 7);
    });
    // straight lines between checkpoints (of one mission: `group` tells several missions' apart)
    const groups = new Map();
    for (const cp of d.checkpoints) {
      const g = cp.group ?? 0;
      if (!groups.has(g)) groups.set(g, []);
      groups.get(g).push([cp.e, cp.n]);
    }
    for (const pts of groups.values()) this._polyline(ctx, pts, "rgba(239,83,80,0.35)", 1, [2, 6]);
    // GPS fixes with their 1-sigma circle
    for (const g of d.gps) {
      const [x, y] = this.toPx(g.e, g.n);
      if (g.sigma) {
        ctx.beginPath();
        ctx.arc(x, y, Math.max(2, g.sigma * this.scale), 0, 2 * Math.PI);
        ctx.fillStyle = COLORS.gpsSigma;
        ctx.fill();
      }
      ctx.fillStyle = COLORS.gps;
      ctx.fillRect(x - 1.5, y - 1.5, 3, 3);
    }
    // trajectory
    this._polyline(ctx, d.trajectory, COLORS.traj, 2);
    // other runs' trajectories, each in its colour, with a dot where it ended
    for (const t of d.tracks || []) {
      this._polyline(ctx, t.points, t.color, 2.5, t.dash || []);
      const end = t.points[t.points.length - 1];
      if (!end) continue;
      const [x, y] = this.toPx(end[0], end[1]);
      ctx.beginPath();
      ctx.arc(x, y, 4.5, 0, 2 * Math.PI);
      ctx.fillStyle = t.color;
      ctx.fill();
      ctx.strokeStyle = "#000";
      ctx.lineWidth = 1;
      ctx.stroke();
    }
    // route to the checkpoint over the remembered map
    this._polyline(ctx, d.route, COLORS.route, 2, [6, 5]);
    // planned path ahead
    this._polyline(ctx, d.path, COLORS.path, 2.5);
    // robot
    if (d.robot) {
      const [x, y] = this.toPx(d.robot.e, d.robot.n);
      if (d.robot.sigma) {
        ctx.beginPath();
        ctx.arc(x, y, Math.max(3, d.robot.sigma * this.scale), 0, 2 * Math.PI);
        ctx.fillStyle = COLORS.sigma;
        ctx.fill();
      }
      const yaw = d.robot.yaw || 0; // ENU yaw: 0 = east, counter-clockwise
      ctx.save();
      ctx.translate(x, y);
      ctx.rotate(-yaw);
      ctx.beginPath();
      ctx.moveTo(11, 0);
      ctx.lineTo(-7, 6);
      ctx.lineTo(-4, 0);
      ctx.lineTo(-7, -6);
      ctx.closePath();
      ctx.fillStyle = COLORS.robot;
      ctx.strokeStyle = "#000";
      ctx.lineWidth = 1;
      ctx.fill();
      ctx.stroke();
      ctx.restore();
    }
  }

  /** Stroke an ENU polyline [[e, n], ...] (nothing for fewer than two points). */
  _polyline(ctx, pts, style, width, dash = []) {
    if (!pts || pts.length < 2) return;
    ctx.beginPath();
    pts.forEach(([e, n], i) => {
      const [x, y] = this.toPx(e, n);
      if (i === 0) ctx.moveTo(x, y);
      else ctx.lineTo(x, y);
    });
    ctx.setLineDash(dash);
    ctx.strokeStyle = style;
    ctx.lineWidth = width;
    ctx.stroke();
    ctx.setLineDash([]);
  }

  _drawScale(ctx, w, h) {
    const target = Math.min(140, w * 0.3);
    const m = niceStep(target / this.scale);
    const px = m * this.scale;
    const x0 = 12;
    const y0 = h - 14;
    ctx.fillStyle = "rgba(0,0,0,0.5)";
    ctx.fillRect(x0 - 6, y0 - 18, px + 12 + 40, 26);
    ctx.strokeStyle = COLORS.text;
    ctx.lineWidth = 2;
    ctx.beginPath();
    ctx.moveTo(x0, y0 - 5);
    ctx.lineTo(x0, y0);
    ctx.lineTo(x0 + px, y0);
    ctx.lineTo(x0 + px, y0 - 5);
    ctx.stroke();
    ctx.fillStyle = COLORS.text;
    ctx.font = "11px system-ui, sans-serif";
    ctx.fillText(fmtMetres(m), x0 + px + 6, y0);
  }

  _drawNorth(ctx, w) {
    const x = w - 22;
    const y = 30;
    ctx.fillStyle = "rgba(0,0,0,0.5)";
    ctx.beginPath();
    ctx.arc(x, y, 16, 0, 2 * Math.PI);
    ctx.fill();
    ctx.beginPath();
    ctx.moveTo(x, y - 12);
    ctx.lineTo(x + 6, y + 6);
    ctx.lineTo(x, y + 2);
    ctx.lineTo(x - 6, y + 6);
    ctx.closePath();
    ctx.fillStyle = COLORS.text;
    ctx.fill();
    ctx.font = "bold 10px system-ui, sans-serif";
    ctx.textAlign = "center";
    ctx.fillText("N", x, y + 16 + 10);
    ctx.textAlign = "left";
  }

  // --- basemap tiles (web mercator) ----------------------------------------------------------------

  _enuToLatLon(e, n) {
    const o = this.data.origin;
    const lat = o.lat + (n / R_EARTH) * (180 / Math.PI);
    const lon = o.lon + (e / (R_EARTH * Math.cos((o.lat * Math.PI) / 180))) * (180 / Math.PI);
    return [lat, lon];
  }

  _latLonToEnu(lat, lon) {
    const o = this.data.origin;
    const n = ((lat - o.lat) * Math.PI * R_EARTH) / 180;
    const e = ((lon - o.lon) * Math.PI * R_EARTH * Math.cos((o.lat * Math.PI) / 180)) / 180;
    return [e, n];
  }

  _drawTiles(ctx, w, h) {
    const o = this.data.origin;
    if (!this.tileUrl || !o || !Number.isFinite(o.lat) || !Number.isFinite(o.lon)) return false;
    const latR = (o.lat * Math.PI) / 180;
    const mpp = 1 / this.scale; // metres per CSS pixel
    const z = Math.max(0, Math.min(19, Math.round(Math.log2((156543.03392 * Math.cos(latR)) / mpp))));
    const n2 = 2 ** z;
    const tileX = (lon) => ((lon + 180) / 360) * n2;
    const tileY = (lat) => {
      const r = (lat * Math.PI) / 180;
      return ((1 - Math.log(Math.tan(r) + 1 / Math.cos(r)) / Math.PI) / 2) * n2;
    };
    const tileLon = (x) => (x / n2) * 360 - 180;
    const tileLat = (y) => (Math.atan(Math.sinh(Math.PI * (1 - (2 * y) / n2))) * 180) / Math.PI;
    const [e0, nTop] = this.toEnu(0, 0);
    const [e1, nBot] = this.toEnu(w, h);
    const [latTop, lonLeft] = this._enuToLatLon(e0, nTop);
    const [latBot, lonRight] = this._enuToLatLon(e1, nBot);
    const x0 = Math.floor(tileX(lonLeft));
    const x1 = Math.floor(tileX(lonRight));
    const y0 = Math.floor(tileY(latTop));
    const y1 = Math.floor(tileY(latBot));
    if ((x1 - x0 + 1) * (y1 - y0 + 1) > 64) return false;
    let drawn = 0;
    for (let tx = x0; tx <= x1; tx++) {
      for (let ty = y0; ty <= y1; ty++) {
        if (ty < 0 || ty >= n2) continue;
        const wx = ((tx % n2) + n2) % n2;
        const key = `${z}/${wx}/${ty}`;
        let img = this.tiles.get(key);
        if (!img) {
          img = new Image();
          img.decoding = "async";
          img.referrerPolicy = "no-referrer";
          img.onload = () => this.invalidate();
          img.onerror = () => {
            img.failed = true;
            this.tileErrors += 1;
          };
          img.src = this.tileUrl.replace("{z}", z).replace("{x}", wx).replace("{y}", ty).replace("{s}", "a");
          this.tiles.set(key, img);
          if (this.tiles.size > 400) this.tiles.delete(this.tiles.keys().next().value);
        }
        if (!img.complete || img.failed || !img.naturalWidth) continue;
        const [ea, na] = this._latLonToEnu(tileLat(ty), tileLon(tx));
        const [eb, nb] = this._latLonToEnu(tileLat(ty + 1), tileLon(tx + 1));
        const [pa, qa] = this.toPx(ea, na);
        const [pb, qb] = this.toPx(eb, nb);
        ctx.globalAlpha = 0.85;
        ctx.drawImage(img, pa, qa, pb - pa + 0.5, qb - qa + 0.5);
        ctx.globalAlpha = 1;
        drawn += 1;
      }
    }
    return drawn > 0;
  }
}

/** ENU metres around `origin` {lat, lon} -> [lat, lon] (the map's own local approximation, for editing). */
export function enuToLatLon(origin, e, n) {
  const lat = origin.lat + (n / R_EARTH) * (180 / Math.PI);
  const lon = origin.lon + (e / (R_EARTH * Math.cos((origin.lat * Math.PI) / 180))) * (180 / Math.PI);
  return [lat, lon];
}

/** [lat, lon] -> ENU metres [e, n] around `origin`: the inverse of enuToLatLon. */
export function latLonToEnu(origin, lat, lon) {
  const n = ((lat - origin.lat) * Math.PI * R_EARTH) / 180;
  const e = ((lon - origin.lon) * Math.PI * R_EARTH * Math.cos((origin.lat * Math.PI) / 180)) / 180;
  return [e, n];
}

/** Mission -> map checkpoints, with `reached` from a score's per_checkpoint (or a count) and the target. */
export function missionCheckpoints(mission, { perCheckpoint = null, reachedCount = 0, targetIndex = null } = {}) {
  if (!mission) return [];
  const enu = mission.checkpoints_enu || [];
  const cps = mission.checkpoints || [];
  const reachedBySeq = new Map();
  if (perCheckpoint) for (const p of perCheckpoint) reachedBySeq.set(p.sequence, !!p.reached);
  return enu.map(([e, n], i) => {
    const cp = cps[i] || {};
    const seq = cp.sequence ?? i + 1;
    const reached = reachedBySeq.has(seq) ? reachedBySeq.get(seq) : i < reachedCount;
    return {
      e,
      n,
      r: cp.radius_m ?? mission.radius_m ?? 0,
      name: cp.name || `CP${seq}`,
      reached,
      target: !reached && targetIndex !== null && targetIndex === i,
    };
  });
}
