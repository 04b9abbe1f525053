// History: past runs with their score breakdown, events and interventions; the .rrd download and the
// embedded Rerun web viewer. Ticked runs open side by side on the comparison page (#/compare?runs=…).

import { config, downloadWithAuth, get } from "../api.js";
import { EnuMap, missionCheckpoints } from "../map.js";
import { openViewer } from "../rerun.js";
import { localTileUrl } from "../tiles.js";
import { $, clear, duration, el, eventItem, num, setStatusPill, when } from "../util.js";

let app = null;
let map = null;
let runs = [];
let selectedId = null;
let visible = false;
let pollTimer = 0;
let detailSeq = 0;
/** runs ticked for the comparison: id -> {mission_id, mission_name}, kept while the filter changes */
const picked = new Map();
const MAX_COMPARE = 6; // the server's cap (GET /api/runs/compare)

export function init(appCtx) {
  app = appCtx;
  map = new EnuMap($("#hist-map"));
  $("#history-filter").addEventListener("change", () => refresh());
  $("#history-compare").addEventListener("click", () => {
    const ids = [...picked.keys()].sort((a, b) => a - b);
    if (ids.length >= 2) window.location.hash = `#/compare?runs=${ids.join(",")}`;
  });
  $("#history-refresh").addEventListener("click", () => {
    refresh();
    if (selectedId !== null) loadDetail(selectedId);
  });
  $("#hist-viewer").addEventListener("click", () => {
    const panel = $("#hist-viewer-panel");
    if (!panel.hidden) {
      panel.hidden = true;
      clear(panel);
    } else if (selectedId !== null) openViewer(selectedId, panel);
  });
  $("#hist-rrd").addEventListener("click", (ev) => {
    const a = ev.currentTarget;
    if (a.getAttribute("aria-disabled") === "true") {
      ev.preventDefault();
      return;
    }
    if (config().public_read === false && selectedId !== null) {
      ev.preventDefault();
      downloadWithAuth(`/api/runs/${selectedId}/recording`, `run_${selectedId}.rrd`).catch((err) =>
        app.toast(`download failed: ${err.detail || err.message}`, "error"),
      );
    }
  });
}

export async function show(params) {
  visible = true;
  const want = params.id !== undefined ? Number(params.id) : null;
  await refresh();
  if (want !== null && Number.isFinite(want)) select(want);
  else if (selectedId === null && runs.length) select(runs[0].id);
  else if (selectedId !== null) select(selectedId);
  clearInterval(pollTimer);
  pollTimer = setInterval(() => {
    if (!visible) return;
    const anyActive = runs.some((r) => r.active);
    if (anyActive) {
      refresh();
      const sel = runs.find((r) => r.id === selectedId);
      if (sel && sel.active) loadDetail(selectedId, true);
    }
  }, 5000);
  map.invalidate();
}

export function hide() {
  visible = false;
  clearInterval(pollTimer);
  pollTimer = 0;
}

export async function refresh() {
  const status = $("#history-filter").value;
  try {
    const list = await get(`/api/runs${status ? `?status=${encodeURIComponent(status)}` : ""}`);
    if (Array.isArray(list)) runs = list;
  } catch (err) {
    app.toast(`cannot list runs: ${err.detail || err.message}`, "error");
  }
  renderList();
}

function renderList() {
  const body = clear($("#history-rows"));
  for (const r of runs) {
    const score = r.score;
    const status = el("span", { class: "status-pill" });
    setStatusPill(status, r);
    body.append(
      el(
        "tr",
        {
          class: r.id === selectedId ? "selected" : "",
          tabindex: "0",
          dataset: { testid: "history-row", runId: r.id, status: r.status },
          onclick: () => {
            window.location.hash = `#/history/${r.id}`;
          },
          onkeydown: (ev) => {
            if (ev.key === "Enter") window.location.hash = `#/history/${r.id}`;
          },
        },
        el(
          "td",
          { class: "pick", onclick: (ev) => ev.stopPropagation(), onkeydown: (ev) => ev.stopPropagation() },
          el("input", {
            type: "checkbox",
            checked: picked.has(r.id),
            "aria-label": `compare run ${r.id}`,
            dataset: { testid: "history-pick", runId: r.id },
            onchange: (ev) => togglePick(r, ev.currentTarget.checked),
          }),
        ),
        el("td", {}, r.id),
        el("td", {}, r.mission_name || `mission ${r.mission_id}`, el("div", { class: "muted small" }, `${r.strategy} · ${r.control}`)),
        el("td", {}, status),
        el("td", { class: "small" }, when(r.started_at || r.created_at)),
        el("td", {}, duration(r.elapsed_s)),
        el("td", {}, `${r.checkpoints_reached ?? 0}/${r.checkpoints_total ?? "?"}`),
        el("td", {}, r.interventions ?? 0),
        el("td", { dataset: { testid: "history-score" } }, score ? `${num(score.score, 2)} / ${num(score.max_score, 0)}` : "–"),
      ),
    );
  }
  $("#history-empty").hidden = runs.length > 0;
  updateCompare();
}

function togglePick(r, on) {
  if (on) picked.set(r.id, { mission_id: r.mission_id, mission_name: r.mission_name });
  else picked.delete(r.id);
  updateCompare();
}

/** Compare needs two to six runs; runs of different missions compare too, and the note says so. */
function updateCompare() {
  const btn = $("#history-compare");
  const note = $("#history-compare-note");
  const n = picked.size;
  const missionIds = new Set([...picked.values()].map((p) => p.mission_id));
  btn.disabled = n < 2 || n > MAX_COMPARE;
  btn.textContent = n ? `Compare ${n}` : "Compare";
  btn.dataset.count = String(n);
  note.dataset.state = n > MAX_COMPARE ? "too-many" : missionIds.size > 1 ? "different-missions" : n ? "same-mission" : "";
  note.textContent =
    n > MAX_COMPARE
      ? `at most ${MAX_COMPARE} runs`
      : n === 1
        ? "tick one more run"
        : missionIds.size > 1
          ? "different missions: compared anyway"
          : "";
}

function select(id) {
  selectedId = id;
  for (const row of document.querySelectorAll("#history-rows tr")) {
    row.classList.toggle("selected", Number(row.dataset.runId) === id);
  }
  const panel = $("#hist-viewer-panel");
  panel.hidden = true;
  clear(panel);
  loadDetail(id);
}

async function loadDetail(id, quiet = false) {
  const seq = ++detailSeq;
  let run;
  try {
    run = await get(`/api/runs/${id}`);
  } catch (err) {
    if (seq !== detailSeq) return;
    $("#hist-title").textContent = `Run ${id}`;
    $("#hist-meta").textContent = err.status === 404 ? "not found" : `cannot load: ${err.detail || err.message}`;
    $("#hist-actions").hidden = true;
    return;
  }
  const [score, events, ivs, traj, mission] = await Promise.allSettled([
    get(`/api/runs/${id}/score`),
    get(`/api/runs/${id}/events`),
    get(`/api/runs/${id}/interventions`),
    get(`/api/runs/${id}/trajectory`),
    get(`/api/missions/${run.mission_id}`),
  ]);
  if (seq !== detailSeq) return;
  const val = (p) => (p.status === "fulfilled" ? p.value : null);
  renderDetail(run, val(score) || run.score, val(events) || [], val(ivs) || [], val(traj), val(mission), quiet);
}

function renderDetail(run, score, events, ivs, traj, mission, quiet) {
  $("#hist-title").textContent = `Run ${run.id} · ${run.mission_name || (mission && mission.name) || ""}`;
  const meta = $("#hist-meta");
  clear(meta);
  const pill = el("span", { class: "status-pill", dataset: { testid: "hist-status" } });
  setStatusPill(pill, run);
  meta.append(
    pill,
    ` ${run.rover} · ${run.strategy} · ${run.control} · ${run.perception} · started ${when(run.started_at || run.created_at)}`,
    run.ended_at ? ` · ended ${when(run.ended_at)}` : "",
    ` · ${duration(run.elapsed_s)}`,
  );
  $("#hist-actions").hidden = false;
  $("#hist-live").href = `#/runs/${run.id}`;
  $("#hist-live").textContent = run.active ? "Open live run" : "Open run page";
  $("#hist-label").href = `#/label/${run.id}`;
  const rrd = $("#hist-rrd");
  rrd.href = `/api/runs/${run.id}/recording`;
  rrd.setAttribute("download", `run_${run.id}.rrd`);
  rrd.setAttribute("aria-disabled", run.has_recording ? "false" : "true");
  rrd.classList.toggle("disabled", !run.has_recording);
  rrd.title = run.has_recording ? "the run's Rerun recording" : "no recording written yet";

  if (score) {
    $("#hist-score").textContent = `${num(score.score, 2)} / ${num(score.max_score, 0)}`;
    $("#hist-norm").textContent = `normalized ${num(score.normalized, 3)} · penalty −${num(score.penalty ?? 0, 2)}${score.flipped ? " · FLIPPED" : ""}`;
    $("#hist-lines").textContent = (score.lines || []).join("\n");
  } else {
    $("#hist-score").textContent = "–";
    $("#hist-norm").textContent = "";
    $("#hist-lines").textContent = "";
  }
  const cpsBody = clear($("#hist-cps"));
  for (const p of (score && score.per_checkpoint) || []) {
    cpsBody.append(
      el(
        "tr",
        { class: p.reached ? "reached" : "", dataset: { testid: "hist-cp-row" } },
        el("td", {}, p.sequence),
        el("td", {}, p.reached ? "✓" : "–"),
        el("td", {}, num(p.credit, 2)),
        el("td", {}, p.t_s !== null && p.t_s !== undefined ? duration(p.t_s) : "–"),
      ),
    );
  }
  const ivList = clear($("#hist-interventions"));
  if (!ivs.length) ivList.append(el("li", { class: "muted" }, "none"));
  for (const iv of ivs) {
    ivList.append(
      el(
        "li",
        { dataset: { testid: "hist-intervention" } },
        el("b", {}, iv.reason || "(no reason)"),
        ` · ${iv.who || "?"} · ${when(iv.started_at)} → ${iv.ended_at ? when(iv.ended_at) : "active"}`,
        iv.note ? el("span", { class: "muted" }, ` · ${iv.note}`) : null,
      ),
    );
  }
  const evList = clear($("#hist-events"));
  for (const ev of [...events].sort((a, b) => b.id - a.id).slice(0, 500)) evList.append(eventItem(ev));
  if (!events.length) evList.append(el("li", { class: "muted" }, "no events"));

  const points = (traj && traj.points) || [];
  const last = points[points.length - 1];
  map.setTileUrl(localTileUrl(config()));
  map.set({
    origin: mission ? mission.origin : null,
    checkpoints: missionCheckpoints(mission, {
      perCheckpoint: score ? score.per_checkpoint : null,
      reachedCount: run.checkpoints_reached || 0,
    }),
    trajectory: points.map((p) => [p[1], p[2]]),
    robot: last ? { e: last[1], n: last[2], yaw: last[3] } : null,
    gps: [],
    path: null,
  });
  if (!quiet) requestAnimationFrame(() => map.fit());
}
