// Label frames (#/label/{runId}): step through the frames a run kept, mark frames, start from the
// perception model's proposal (A accepts it), refine with brush / eraser / polygon, undo / redo, zoom
// (wheel) and pan (right- or middle-drag, or Shift-drag), and save the mask into a labelled set
// (POST /api/labels/{set}/frames). The mask is a canvas of the frame's size: opaque = reachable ground.
//
// Keys: ←/→ frame, B brush, E eraser, P polygon (click vertices; Enter or a click on the first one
// closes it, Backspace drops the last), [ ] brush size, A accept proposal, M mark, Enter save,
// Ctrl+Z undo, Ctrl+Shift+Z (or Ctrl+Y) redo. Esc and Space stay the e-stop.

import { authHeaders, get, post } from "../api.js";
import { MaskEditor } from "../mask_editor.js";
import { $, clear, el, num, typingTarget } from "../util.js";

let app = null;
let root = null;
let visible = false;
let runId = null;
let frames = [];
let cur = 0;
let loadSeq = 0;
let ed = null; // the MaskEditor on the page's canvas
let proposalModel = null;
let saved = new Set(); // frame indices saved in this visit

export function init(appCtx) {
  app = appCtx;
  root = $("#view-label");
  build();
  window.addEventListener("keydown", onKey, true);
}

export async function show(params) {
  visible = true;
  if (params.id !== runId) {
    runId = params.id;
    saved = new Set();
    cur = 0;
  }
  $("[data-testid=label-title]", root).textContent = `Label frames · run ${runId}`;
  $("[data-testid=label-back]", root).href = `#/history/${runId}`;
  const setInput = $("[data-testid=label-set]", root);
  if (!setInput.value) setInput.value = "runs";
  await loadListing();
  const slider = $("[data-testid=label-slider]", root);
  slider.max = String(Math.max(0, frames.length - 1));
  $("[data-testid=label-empty]", root).hidden = frames.length > 0;
  $("[data-testid=label-editor]", root).hidden = frames.length === 0;
  if (frames.length) await goto(Math.min(cur, frames.length - 1));
}

export function hide() {
  visible = false;
}

const setName = () => $("[data-testid=label-set]", root).value.trim();

/** The run's frames, with which of them have a label in the set named on the page. */
async function loadListing() {
  const name = setName();
  try {
    let listing;
    try {
      listing = await get(`/api/runs/${runId}/frames${name ? `?set=${encodeURIComponent(name)}` : ""}`);
    } catch (err) {
      if (err.status !== 422) throw err;
      listing = await get(`/api/runs/${runId}/frames`); // a set name the server refuses: no labelled flags
    }
    frames = listing.frames || [];
    renderInfo(listing.info || {});
  } catch (err) {
    frames = [];
    setStatus(`cannot load the run's frames: ${err.detail || err.message}`, "error");
  }
}

// --- layout ------------------------------------------------------------------------------------------------

function tbtn(text, testid, title, onclick, extra = {}) {
  return el("button", { type: "button", class: "secondary small", testid, title, onclick, ...extra }, text);
}

function build() {
  clear(root);
  const toolBtn = (tool, text, key) =>
    tbtn(text, `tool-${tool}`, `${text} (${key})`, () => setTool(tool), { dataset: { tool } });
  root.append(
    el(
      "div",
      { class: "panel label-page" },
      el(
        "div",
        { class: "row" },
        el("h2", { testid: "label-title" }, "Label frames"),
        el("a", { class: "button secondary small", href: "#/history", testid: "label-back" }, "← run history"),
        el("a", { class: "button secondary small", href: "#/datasets", testid: "label-to-sets" }, "Labelled sets"),
        el("span", { class: "muted small", testid: "label-info" }),
      ),
      el("p", { class: "muted", testid: "label-empty", hidden: true }, "This run kept no frames (GENIE_RUN_FRAMES_MAX_MB=0, or it never drove)."),
      el(
        "div",
        { testid: "label-editor", class: "label-editor" },
        el(
          "div",
          { class: "row label-nav" },
          tbtn("◀ Prev", "label-prev", "Previous frame (←)", () => goto(cur - 1)),
          el("input", {
            type: "range", min: "0", max: "0", value: "0", step: "1", class: "label-slider", testid: "label-slider",
            "aria-label": "frame", oninput: (ev) => goto(Number(ev.target.value)),
          }),
          tbtn("Next ▶", "label-next", "Next frame (→)", () => goto(cur + 1)),
          el("span", { class: "small", testid: "label-frame" }, "–"),
          el(
            "label",
            { class: "check" },
            el("input", { type: "checkbox", testid: "label-mark", onchange: (ev) => mark(ev.target.checked) }),
            " marked (M)",
          ),
        ),
        el(
          "div",
          { class: "row label-tools" },
          toolBtn("brush", "Brush", "B"),
          toolBtn("eraser", "Eraser", "E"),
          toolBtn("polygon", "Polygon", "P"),
          el(
            "label",
            { class: "small" },
            "size ",
            el("input", {
              type: "range", min: "1", max: "60", value: "12", testid: "label-size",
              oninput: (ev) => ed.setSize(Number(ev.target.value)),
            }),
          ),
          tbtn("Accept proposal (A)", "label-accept", "Replace the mask with the model's proposal", () => acceptProposal()),
          el("label", { class: "check small" },
            el("input", { type: "checkbox", checked: true, testid: "label-show-proposal", onchange: (ev) => {
              ed.showProposal = ev.target.checked;
              ed.render();
            } }), " show proposal"),
          tbtn("Clear", "label-clear", "Empty the mask", () => ed.clear()),
          tbtn("Undo", "label-undo", "Undo (Ctrl+Z)", () => ed.undo()),
          tbtn("Redo", "label-redo", "Redo (Ctrl+Shift+Z)", () => ed.redo()),
          tbtn("Fit", "label-fit", "Fit the frame in the view", () => ed.fit()),
          el("label", { class: "small" }, "set ",
            el("input", {
              type: "text", testid: "label-set", maxlength: "64", size: "14", spellcheck: "false",
              onchange: async () => { await loadListing(); goto(cur); },
            })),
          el("button", { type: "button", testid: "label-save", "data-requires-auth": "", title: "Save the label (Enter)", onclick: () => save() }, "Save (Enter)"),
        ),
        el(
          "div",
          { class: "label-canvas-wrap" },
          el("canvas", { class: "label-canvas", testid: "label-canvas", width: 960, height: 540, tabindex: "0" }),
        ),
        el("p", { class: "muted small", testid: "label-status", role: "status" }, ""),
        el("p", { class: "muted small" },
          "Keys: ←/→ frame · B brush · E eraser · P polygon (Enter closes) · [ ] size · A accept proposal · M mark · Enter save · Ctrl+Z / Ctrl+Shift+Z · wheel zoom · right-drag or Shift-drag pan"),
      ),
    ),
  );
  ed = new MaskEditor(canvas());
  setTool("brush");
}

const canvas = () => $("[data-testid=label-canvas]", root);

function setStatus(text, kind = "info") {
  const node = $("[data-testid=label-status]", root);
  node.textContent = text;
  node.dataset.kind = kind;
}

function renderInfo(info) {
  const parts = [];
  if (info.kept !== undefined) parts.push(`${info.kept} frames kept`);
  if (info.width) parts.push(`${info.width} px wide`);
  if (info.stride > 1) parts.push(`every ${info.stride}th cycle near the budget`);
  if (info.budget_reached) parts.push(`budget of ${num(info.max_bytes / 1048576, 0)} MB reached: later frames not kept`);
  if (info.dropped_busy) parts.push(`${info.dropped_busy} dropped (writer busy)`);
  $("[data-testid=label-info]", root).textContent = parts.join(" · ");
}

// --- frames ------------------------------------------------------------------------------------------------

async function fetchImage(path) {
  const res = await fetch(path, { headers: authHeaders(), cache: "no-store" });
  if (!res.ok) {
    let detail = res.statusText;
    try {
      detail = (await res.json()).detail || detail;
    } catch {
      /* not JSON */
    }
    throw new Error(detail);
  }
  const url = URL.createObjectURL(await res.blob());
  const img = new Image();
  img.src = url;
  await img.decode();
  URL.revokeObjectURL(url);
  return { img, model: res.headers.get("X-Genie-Model") };
}

async function goto(i) {
  if (!frames.length) return;
  i = Math.max(0, Math.min(frames.length - 1, i));
  cur = i;
  const f = frames[i];
  const seq = ++loadSeq;
  $("[data-testid=label-slider]", root).value = String(i);
  $("[data-testid=label-frame]", root).textContent =
    `frame ${i + 1} / ${frames.length} · t ${num(f.t, 1)} s${f.labelled ? " · labelled" : ""}`;
  $("[data-testid=label-mark]", root).checked = !!f.marked;
  const cv = canvas();
  cv.dataset.frame = String(i);
  cv.dataset.ready = "false";
  try {
    const savedMask = f.labelled
      ? fetchImage(`/api/labels/${encodeURIComponent(setName())}/runs/${runId}/frames/${i}/mask`).catch(() => ({}))
      : Promise.resolve({});
    const [{ img }, prop, old] = await Promise.all([
      fetchImage(`/api/runs/${runId}/frames/${i}/image`),
      fetchImage(`/api/runs/${runId}/frames/${i}/proposal`).catch((err) => ({ error: err })),
      savedMask,
    ]);
    if (seq !== loadSeq) return;
    ed.load(img, prop.img || null, old.img || null);
    proposalModel = prop.img ? prop.model : null;
    const from = old.img ? " · the saved label loaded" : "";
    setStatus(prop.error ? `no proposal: ${prop.error.message}${from}` : `proposal from ${prop.model || "the model"}${from}`);
    cv.dataset.ready = "true";
    cv.dataset.labelled = old.img ? "true" : "false";
    cv.dataset.saved = saved.has(i) ? "true" : "false";
  } catch (err) {
    if (seq === loadSeq) setStatus(`cannot load frame ${i}: ${err.message}`, "error");
  }
}

async function mark(on) {
  if (!frames.length) return;
  const i = cur;
  try {
    await post(`/api/runs/${runId}/frames/marks`, { indices: [i], marked: on });
    frames[i].marked = on;
    $("[data-testid=label-mark]", root).checked = on;
  } catch (err) {
    $("[data-testid=label-mark]", root).checked = !!frames[i].marked;
    app.toast(`cannot mark: ${err.detail || err.message}`, "error");
  }
}

// --- editing ---------------------------------------------------------------------------------------------

function setTool(tool) {
  ed.setTool(tool);
  for (const b of root.querySelectorAll("[data-tool]")) b.classList.toggle("active", b.dataset.tool === tool);
  root.dataset.tool = tool;
}

function acceptProposal() {
  if (!ed.acceptProposal()) setStatus("no proposal for this frame", "error");
}

function setSize(v) {
  ed.setSize(v);
  $("[data-testid=label-size]", root).value = String(ed.size);
}

// --- saving ------------------------------------------------------------------------------------------------

async function save() {
  if (!ed.mask || !frames.length) return;
  const name = $("[data-testid=label-set]", root).value.trim();
  if (!name) {
    setStatus("give the labelled set a name", "error");
    return;
  }
  // the mask as an opaque-where-ground PNG: the server thresholds alpha and colour at 127
  const url = ed.toDataURL();
  const i = cur;
  try {
    const r = await post(`/api/labels/${encodeURIComponent(name)}/frames`, {
      run_id: runId,
      index: i,
      mask: url,
      proposal: proposalModel,
      edited: ed.edited || !ed.accepted,
    });
    saved.add(i);
    frames[i].labelled = true;
    const cv = canvas();
    cv.dataset.saved = "true";
    cv.dataset.savedCount = String(saved.size);
    setStatus(`saved frame ${i + 1} as ${r.id} into ${r.set} (${r.split}, ${num(r.positive_fraction * 100, 0)} % ground)`, "ok");
  } catch (err) {
    setStatus(`not saved: ${err.detail || err.message}`, "error");
  }
}

// --- keys --------------------------------------------------------------------------------------------------

function onKey(ev) {
  if (!visible || !frames.length) return;
  if (ev.code === "Escape" || ev.code === "Space") return; // the e-stop's
  if (typingTarget(ev.target)) return;
  const k = ev.key.toLowerCase();
  if (ev.ctrlKey || ev.metaKey) {
    if (k === "z" && ev.shiftKey) ed.redo();
    else if (k === "z") ed.undo();
    else if (k === "y") ed.redo();
    else return;
    ev.preventDefault();
    ev.stopPropagation();
    return;
  }
  if (ev.altKey) return;
  const slider = ev.target && ev.target.dataset && ev.target.dataset.testid === "label-slider";
  const actions = {
    arrowleft: () => !slider && goto(cur - 1),
    arrowright: () => !slider && goto(cur + 1),
    b: () => setTool("brush"),
    e: () => setTool("eraser"),
    p: () => setTool("polygon"),
    a: () => acceptProposal(),
    m: () => mark(!frames[cur].marked),
    "[": () => setSize(ed.size - 2),
    "]": () => setSize(ed.size + 2),
    backspace: () => ed.dropVertex(),
    enter: () => {
      if (!(ed.tool === "polygon" && ed.closePolygon(ev.shiftKey))) save();
    },
  };
  const fn = actions[k];
  if (!fn || ev.repeat) return;
  ev.preventDefault();
  ev.stopPropagation();
  fn();
}
