// Labelled sets (#/datasets): the sets labelled from runs (GET /api/labels) with their image counts and
// splits, and a fine-tune job of the ground model on one of them (POST /api/labels/{set}/finetune), its
// progress bar and loss curve polled from GET /api/finetune/{id}, and cancel.

import { get, post } from "../api.js";
import { $, clear, el, num } from "../util.js";

let app = null;
let root = null;
let visible = false;
let sets = [];
let job = null;
let pollTimer = 0;

export function init(appCtx) {
  app = appCtx;
  root = $("#view-datasets");
  root.append(
    el(
      "div",
      { class: "grid datasets-grid" },
      el(
        "div",
        { class: "panel" },
        el("div", { class: "row" }, el("h2", {}, "Labelled sets"),
          el("button", { type: "button", class: "secondary small", testid: "sets-refresh", onclick: () => refresh() }, "Refresh")),
        el("p", { class: "muted small" },
          "Frames labelled from runs (History → a run → Label frames), in the dataset format of docs/perception.md: ",
          el("code", {}, "genie dataset check"), ", ", el("code", {}, "genie train-ground --data"), " and ",
          el("code", {}, "genie distill"), " take a set folder as it is."),
        el("div", { class: "table-wrap" },
          el("table", { class: "list", testid: "sets-table" },
            el("thead", {}, el("tr", {}, el("th", {}, "Set"), el("th", {}, "Images"), el("th", {}, "Splits"),
              el("th", {}, "Runs"), el("th", {}, "Check"), el("th", {}, ""))),
            el("tbody", { testid: "sets-rows" }))),
        el("p", { class: "muted empty", testid: "sets-empty", hidden: true }, "No labelled sets yet."),
      ),
      el(
        "div",
        { class: "panel", testid: "finetune-panel" },
        el("h2", {}, "Fine-tune the ground model"),
        el("div", { class: "row" },
          el("label", {}, "steps ", el("input", { type: "number", min: "1", max: "500", value: "20", testid: "finetune-steps", class: "num-input" })),
          el("span", { class: "muted small", testid: "finetune-set" }, "choose a set on the left")),
        el("progress", { max: "1", value: "0", testid: "finetune-progress", class: "finetune-progress" }),
        el("p", { class: "small", testid: "finetune-state" }, "no job"),
        el("canvas", { width: 520, height: 220, class: "loss-canvas", testid: "loss-canvas" }),
        el("div", { class: "row" },
          el("button", { type: "button", class: "secondary danger", testid: "finetune-cancel", "data-requires-auth": "",
            hidden: true, onclick: () => cancel() }, "Cancel")),
        el("p", { class: "muted small", testid: "finetune-weights" }),
      ),
    ),
  );
  drawLoss([]);
}

export async function show() {
  visible = true;
  await refresh();
  if (job && !final(job)) poll();
}

export function hide() {
  visible = false;
  clearTimeout(pollTimer);
}

const final = (j) => ["done", "failed", "cancelled"].includes(j.state);

async function refresh() {
  try {
    sets = await get("/api/labels");
  } catch (err) {
    app.toast(`cannot list labelled sets: ${err.detail || err.message}`, "error");
    sets = [];
  }
  const body = clear($("[data-testid=sets-rows]", root));
  for (const s of sets) {
    const splits = Object.entries(s.splits || {}).map(([k, v]) => `${k} ${v}`).join(" · ") || "–";
    body.append(
      el("tr", { dataset: { testid: "set-row", set: s.name, images: s.images } },
        el("td", {}, el("b", {}, s.name)),
        el("td", { dataset: { testid: "set-images" } }, s.images),
        el("td", { class: "small", dataset: { testid: "set-splits" } }, splits),
        el("td", { class: "small" }, (s.runs || []).map((r) => el("a", { href: `#/label/${r}` }, `run ${r} `))),
        el("td", { class: "small" }, s.ok ? "ok" : el("span", { class: "error-text" }, (s.errors || []).join("; "))),
        el("td", {}, el("button", { type: "button", class: "small", testid: "set-finetune", "data-requires-auth": "",
          onclick: () => start(s.name) }, "Fine-tune"))),
    );
  }
  $("[data-testid=sets-empty]", root).hidden = sets.length > 0;
}

async function start(name) {
  const steps = Number($("[data-testid=finetune-steps]", root).value) || 20;
  $("[data-testid=finetune-set]", root).textContent = `set ${name}`;
  try {
    job = await post(`/api/labels/${encodeURIComponent(name)}/finetune`, { steps });
  } catch (err) {
    app.toast(`cannot start fine-tuning: ${err.detail || err.message}`, "error");
    return;
  }
  render();
  poll();
}

async function cancel() {
  if (!job) return;
  try {
    job = await post(`/api/finetune/${job.id}/cancel`, {});
  } catch (err) {
    app.toast(`cannot cancel: ${err.detail || err.message}`, "error");
  }
  render();
}

function poll() {
  clearTimeout(pollTimer);
  pollTimer = setTimeout(async () => {
    if (!visible || !job) return;
    try {
      job = await get(`/api/finetune/${job.id}`);
    } catch (err) {
      app.toast(`fine-tune job: ${err.detail || err.message}`, "error");
      return;
    }
    render();
    if (!final(job)) poll();
  }, 500);
}

function render() {
  const panel = $("[data-testid=finetune-panel]", root);
  const bar = $("[data-testid=finetune-progress]", root);
  bar.max = job.steps;
  bar.value = job.step;
  panel.dataset.state = job.state;
  panel.dataset.step = String(job.step);
  const last = job.loss.length ? ` · loss ${num(job.loss[job.loss.length - 1], 4)}` : "";
  const what = job.frames ? ` · ${job.frames} frames, ${job.pixels} pixels` : "";
  $("[data-testid=finetune-state]", root).textContent =
    `job ${job.id} on ${job.set}: ${job.state} · step ${job.step} / ${job.steps}${last}${what}${job.error ? ` · ${job.error}` : ""}`;
  $("[data-testid=finetune-cancel]", root).hidden = final(job);
  $("[data-testid=finetune-weights]", root).textContent = job.weights
    ? `weights: ${job.weights} (use with GENIE_GROUND_WEIGHTS=… and --perception ground)`
    : "";
  drawLoss(job.loss);
}

function drawLoss(loss) {
  const cv = $("[data-testid=loss-canvas]", root);
  const ctx = cv.getContext("2d");
  const W = cv.width;
  const H = cv.height;
  const pad = { l: 48, r: 12, t: 14, b: 26 };
  ctx.fillStyle = "#10151c";
  ctx.fillRect(0, 0, W, H);
  ctx.strokeStyle = "#2a3442";
  ctx.strokeRect(pad.l, pad.t, W - pad.l - pad.r, H - pad.t - pad.b);
  ctx.fillStyle = "#8b98a7";
  ctx.font = "11px system-ui, sans-serif";
  ctx.fillText("loss", pad.l + 6, pad.t + 14);
  ctx.fillText("step", (W + pad.l - pad.r) / 2 - 12, H - 8);
  cv.dataset.points = String(loss.length);
  if (!loss.length) return;
  const lo = Math.min(...loss);
  const hi = Math.max(...loss);
  const span = hi - lo || Math.max(hi, 1e-6) * 0.1;
  const x = (k) => pad.l + ((W - pad.l - pad.r) * (loss.length === 1 ? 0.5 : k / (loss.length - 1)));
  const y = (v) => pad.t + (H - pad.t - pad.b) * (1 - (v - lo + span * 0.05) / (span * 1.1));
  ctx.fillText(num(hi, 3), 6, y(hi) + 4);
  ctx.fillText(num(lo, 3), 6, y(lo) + 4);
  ctx.fillText("1", pad.l - 2, H - 10);
  ctx.fillText(String(loss.length), W - pad.r - 10, H - 10);
  ctx.strokeStyle = "#42a5f5";
  ctx.lineWidth = 2;
  ctx.beginPath();
  loss.forEach((v, k) => (k ? ctx.lineTo(x(k), y(v)) : ctx.moveTo(x(k), y(v))));
  ctx.stroke();
  ctx.fillStyle = "#42a5f5";
  for (let k = 0; k < loss.length; k += 1) ctx.fillRect(x(k) - 2, y(loss[k]) - 2, 4, 4);
}
