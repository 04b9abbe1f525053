// MaskEditor: a binary mask painted over an image on a canvas — brush, eraser, polygon, undo / redo,
// zoom about the pointer (wheel) and pan (right- or middle-drag, or Shift-drag). The mask is a canvas of
// the image's size, opaque white = on; `toDataURL()` gives it as a PNG. Used by the labelling page.
//
// The canvas's data attributes say what it holds (for the page and its tests): data-ground (the fraction
// of the frame that is on), data-undo / data-redo (stack depths), data-edited, data-accepted, data-zoom.

const UNDO_LIMIT = 60;
const ON = "rgba(102, 187, 106, 0.5)";
const PROPOSAL = "rgba(66, 165, 245, 0.35)";

export function blankCanvas(w, h) {
  return Object.assign(document.createElement("canvas"), { width: w, height: h });
}

/** A grey mask image (> 127 = on) as a canvas where on is opaque white and the rest transparent. */
export function toAlpha(img) {
  const c = blankCanvas(img.naturalWidth || img.width, img.naturalHeight || img.height);
  const ctx = c.getContext("2d");
  ctx.drawImage(img, 0, 0);
  const d = ctx.getImageData(0, 0, c.width, c.height);
  for (let p = 0; p < d.data.length; p += 4) {
    const on = d.data[p] > 127;
    d.data[p] = d.data[p + 1] = d.data[p + 2] = 255;
    d.data[p + 3] = on ? 255 : 0;
  }
  ctx.putImageData(d, 0, 0);
  return c;
}

function tinted(src, color) {
  const c = blankCanvas(src.width, src.height);
  const ctx = c.getContext("2d");
  ctx.drawImage(src, 0, 0);
  ctx.globalCompositeOperation = "source-in";
  ctx.fillStyle = color;
  ctx.fillRect(0, 0, c.width, c.height);
  return c;
}

export class MaskEditor {
  constructor(canvas, { onChange = () => {} } = {}) {
    this.canvas = canvas;
    this.onChange = onChange;
    this.tool = "brush";
    this.size = 12;
    this.showProposal = true;
    this.image = null;
    this.mask = null;
    this.proposal = null;
    this.accepted = false;
    this.edited = false;
    this.undoStack = [];
    this.redoStack = [];
    this.poly = []; // vertices in image pixels
    this.drawing = null; // {erase, last}
    this.panning = null;
    this.hover = null;
    this.view = { scale: 1, ox: 0, oy: 0 }; // screen = o + scale * image
    canvas.addEventListener("pointerdown", (ev) => this.onDown(ev));
    canvas.addEventListener("pointermove", (ev) => this.onMove(ev));
    canvas.addEventListener("pointerup", () => this.onUp());
    canvas.addEventListener("pointerleave", () => {
      this.hover = null;
      this.render();
    });
    canvas.addEventListener("dblclick", () => this.closePolygon());
    canvas.addEventListener("contextmenu", (ev) => ev.preventDefault());
    canvas.addEventListener("wheel", (ev) => this.onWheel(ev), { passive: false });
  }

  /** A new image; the proposal and a saved mask (grey images) are optional. */
  load(image, proposal = null, saved = null) {
    const w = image.naturalWidth;
    const h = image.naturalHeight;
    this.image = image;
    this.mask = blankCanvas(w, h);
    this.proposal = proposal ? toAlpha(proposal) : null;
    if (saved) this.ctx().drawImage(toAlpha(saved), 0, 0);
    this.undoStack = [];
    this.redoStack = [];
    this.poly = [];
    this.accepted = this.edited = false;
    this.fit();
    this.changed();
  }

  ctx() {
    return this.mask.getContext("2d");
  }

  snapshot() {
    return this.ctx().getImageData(0, 0, this.mask.width, this.mask.height);
  }

  pushUndo() {
    this.undoStack.push(this.snapshot());
    if (this.undoStack.length > UNDO_LIMIT) this.undoStack.shift();
    this.redoStack = [];
  }

  /** One undoable change of the mask. */
  edit(fn, edited = true) {
    if (!this.mask) return;
    this.pushUndo();
    fn(this.ctx());
    if (edited) this.edited = true;
    this.changed();
  }

  undo() {
    if (!this.undoStack.length) return;
    this.redoStack.push(this.snapshot());
    this.ctx().putImageData(this.undoStack.pop(), 0, 0);
    this.changed();
  }

  redo() {
    if (!this.redoStack.length) return;
    this.undoStack.push(this.snapshot());
    this.ctx().putImageData(this.redoStack.pop(), 0, 0);
    this.changed();
  }

  clear() {
    this.edit((ctx) => ctx.clearRect(0, 0, this.mask.width, this.mask.height));
  }

  /** The mask becomes the proposal (undoable); false when there is none. */
  acceptProposal() {
    if (!this.mask || !this.proposal) return false;
    this.accepted = true;
    this.edit((ctx) => {
      ctx.clearRect(0, 0, this.mask.width, this.mask.height);
      ctx.drawImage(this.proposal, 0, 0);
    }, false);
    this.edited = false;
    this.changed();
    return true;
  }

  setTool(tool) {
    this.tool = tool;
    if (tool !== "polygon") this.poly = [];
    this.render();
  }

  setSize(v) {
    this.size = Math.max(1, Math.min(60, v));
    this.render();
  }

  dropVertex() {
    this.poly.pop();
    this.render();
  }

  /** Fill the polygon drawn so far (erase = cut it out); false when it has fewer than 3 vertices. */
  closePolygon(erase = false) {
    if (this.poly.length < 3) return false;
    const pts = this.poly;
    this.poly = [];
    this.edit((ctx) => {
      ctx.save();
      ctx.globalCompositeOperation = erase ? "destination-out" : "source-over";
      ctx.fillStyle = "#fff";
      ctx.beginPath();
      pts.forEach(([x, y], k) => (k ? ctx.lineTo(x, y) : ctx.moveTo(x, y)));
      ctx.closePath();
      ctx.fill();
      ctx.restore();
    });
    return true;
  }

  fit() {
    if (!this.image) return;
    const cv = this.canvas;
    const w = this.image.naturalWidth;
    const h = this.image.naturalHeight;
    const v = this.view;
    v.scale = Math.min(cv.width / w, cv.height / h);
    v.ox = (cv.width - w * v.scale) / 2;
    v.oy = (cv.height - h * v.scale) / 2;
    cv.dataset.zoom = v.scale.toFixed(3);
    this.render();
  }

  toDataURL() {
    return this.mask.toDataURL("image/png");
  }

  groundFraction() {
    const d = this.snapshot().data;
    let n = 0;
    for (let p = 3; p < d.length; p += 4) if (d[p] > 127) n += 1;
    return n / (d.length / 4);
  }

  changed() {
    const ds = this.canvas.dataset;
    ds.ground = this.groundFraction().toFixed(4);
    ds.undo = String(this.undoStack.length);
    ds.redo = String(this.redoStack.length);
    ds.edited = this.edited ? "true" : "false";
    ds.accepted = this.accepted ? "true" : "false";
    this.render();
    this.onChange(this);
  }

  // -- pointer --------------------------------------------------------------------------------------------

  toImage(ev) {
    const cv = this.canvas;
    const r = cv.getBoundingClientRect();
    const sx = ((ev.clientX - r.left) * cv.width) / r.width;
    const sy = ((ev.clientY - r.top) * cv.height) / r.height;
    return [(sx - this.view.ox) / this.view.scale, (sy - this.view.oy) / this.view.scale, sx, sy];
  }

  stamp(x0, y0, x1, y1, erase) {
    const ctx = this.ctx();
    ctx.save();
    ctx.globalCompositeOperation = erase ? "destination-out" : "source-over";
    ctx.strokeStyle = ctx.fillStyle = "#fff";
    ctx.lineWidth = this.size;
    ctx.lineCap = ctx.lineJoin = "round";
    ctx.beginPath();
    ctx.moveTo(x0, y0);
    ctx.lineTo(x1, y1);
    ctx.stroke();
    ctx.beginPath();
    ctx.arc(x1, y1, this.size / 2, 0, Math.PI * 2);
    ctx.fill();
    ctx.restore();
  }

  onDown(ev) {
    if (!this.mask) return;
    this.canvas.focus();
    const [x, y, sx, sy] = this.toImage(ev);
    if (ev.button === 1 || ev.button === 2 || ev.shiftKey) {
      this.panning = { x: sx, y: sy, ox: this.view.ox, oy: this.view.oy };
      this.canvas.setPointerCapture(ev.pointerId);
      return;
    }
    if (ev.button !== 0) return;
    if (this.tool === "polygon") {
      const first = this.poly[0];
      const near = first && Math.hypot(first[0] - x, first[1] - y) * this.view.scale < 10;
      if (near && this.poly.length >= 3) this.closePolygon();
      else this.poly.push([x, y]);
      this.render();
      return;
    }
    this.pushUndo();
    this.drawing = { erase: this.tool === "eraser" || ev.altKey, last: [x, y] };
    this.stamp(x, y, x, y, this.drawing.erase);
    this.edited = true;
    this.canvas.setPointerCapture(ev.pointerId);
    this.render();
  }

  onMove(ev) {
    const [x, y, sx, sy] = this.toImage(ev);
    this.hover = [x, y];
    if (this.panning) {
      this.view.ox = this.panning.ox + sx - this.panning.x;
      this.view.oy = this.panning.oy + sy - this.panning.y;
    } else if (this.drawing) {
      const [lx, ly] = this.drawing.last;
      this.stamp(lx, ly, x, y, this.drawing.erase);
      this.drawing.last = [x, y];
    }
    this.render();
  }

  onUp() {
    const stroke = this.drawing;
    this.drawing = null;
    this.panning = null;
    if (stroke) this.changed();
  }

  onWheel(ev) {
    if (!this.image) return;
    ev.preventDefault();
    const [, , sx, sy] = this.toImage(ev);
    const v = this.view;
    const scale = Math.max(0.2, Math.min(40, v.scale * Math.exp(-ev.deltaY * 0.0015)));
    v.ox = sx - ((sx - v.ox) * scale) / v.scale;
    v.oy = sy - ((sy - v.oy) * scale) / v.scale;
    v.scale = scale;
    this.canvas.dataset.zoom = scale.toFixed(3);
    this.render();
  }

  // -- drawing --------------------------------------------------------------------------------------------

  render() {
    const cv = this.canvas;
    const ctx = cv.getContext("2d");
    const v = this.view;
    ctx.setTransform(1, 0, 0, 1, 0, 0);
    ctx.fillStyle = "#0b0f14";
    ctx.fillRect(0, 0, cv.width, cv.height);
    if (!this.image) return;
    ctx.setTransform(v.scale, 0, 0, v.scale, v.ox, v.oy);
    ctx.imageSmoothingEnabled = v.scale < 2;
    ctx.drawImage(this.image, 0, 0);
    if (this.proposal && this.showProposal) ctx.drawImage(tinted(this.proposal, PROPOSAL), 0, 0);
    ctx.drawImage(tinted(this.mask, ON), 0, 0);
    ctx.lineWidth = 1.5 / v.scale;
    if (this.poly.length) {
      ctx.strokeStyle = "#ffca28";
      ctx.beginPath();
      this.poly.forEach(([x, y], k) => (k ? ctx.lineTo(x, y) : ctx.moveTo(x, y)));
      if (this.hover) ctx.lineTo(...this.hover);
      ctx.stroke();
      const s = 4 / v.scale;
      for (const [x, y] of this.poly) ctx.strokeRect(x - s / 2, y - s / 2, s, s);
    }
    if (this.hover && this.tool !== "polygon") {
      ctx.strokeStyle = this.tool === "eraser" ? "#ef5350" : "#fff";
      ctx.beginPath();
      ctx.arc(this.hover[0], this.hover[1], this.size / 2, 0, Math.PI * 2);
      ctx.stroke();
    }
  }
}
