// Compare runs (#/compare?runs=1,2,...): the runs' trajectories overlaid on the map with the mission's
// checkpoints, the score over time (one line per run), a side-by-side table and the Rerun viewer with the
// recordings together. The address is the link to share: it opens the same comparison.

import { config, get } from "../api.js";
import { LineChart } from "../chart.js";
import { EnuMap, latLonToEnu, missionCheckpoints } from "../map.js";
import { openViewerAt } from "../rerun.js";
import { localTileUrl } from "../tiles.js";
import { $, clear, duration, el, num, setStatusPill } from "../util.js";

/** One colour a run, told apart on the dark map and chart (checkpoint red and green are kept for checkpoints). */
const RUN_COLORS = ["#4fc3f7", "#ffb300", "#ce93d8", "#9ccc65", "#f06292", "#fff59d"];

let app = null;
let map = null;
let chart = null;
let data = null;
let seq = 0;

export function init(appCtx) {
  app = appCtx;
  map = new EnuMap($("#compare-map"));
  chart = new LineChart($("#compare-chart"), { yLabel: "score", step: true });
  $("#compare-copy").addEventListener("click", () => copyLink());
  $("#compare-viewer-open").addEventListener("click", () => {
    const panel = $("#compare-viewer-panel");
    if (!panel.hidden) {
      panel.hidden = true;
      clear(panel);
    } else openViewer(panel);
  });
}

/** `runs=1,2,3` from the route → [1, 2, 3] (anything that is not an id is dropped, the server says the rest). */
function parseRunIds(text) {
  return String(text || "")
    .split(",")
    .map((s) => s.trim())
    .filter((s) => /^\d+$/.test(s))
    .map(Number);
}

function compareHash(ids) {
  return `#/compare?runs=${ids.join(",")}`;
}

export async function show(params) {
  const my = ++seq;
  const ids = parseRunIds(params.runs);
  const panel = $("#compare-viewer-panel");
  panel.hidden = true;
  clear(panel);
  setLink(ids);
  $("#compare-title").textContent = ids.length ? `Compare runs ${ids.join(", ")}` : "Compare runs";
  let body;
  try {
    body = await get(`/api/runs/compare?ids=${ids.join(",")}`);
  } catch (err) {
    if (my !== seq) return;
    data = null;
    renderError(err.detail || err.message);
    return;
  }
  if (my !== seq) return;
  data = body;
  render();
  map.invalidate();
  requestAnimationFrame(() => map.fit());
}

export function hide() {
  const panel = $("#compare-viewer-panel");
  panel.hidden = true;
  clear(panel);
}

function setLink(ids) {
  const hash = compareHash(ids);
  $("#compare-link").href = hash;
  $("#compare-link").textContent = hash;
  $("#compare-link-input").value = `${window.location.origin}${window.location.pathname}${hash}`;
}

async function copyLink() {
  const input = $("#compare-link-input");
  try {
    await navigator.clipboard.writeText(input.value);
    app.toast("link copied", "ok");
  } catch {
    input.select(); // no clipboard (plain http): leave it selected for Ctrl+C
    app.toast("press Ctrl+C to copy the selected link");
  }
}

function renderError(message) {
  const meta = clear($("#compare-meta"));
  meta.append(el("span", { class: "error-text", dataset: { testid: "compare-error" } }, message));
  $("#compare-note").hidden = true;
  clear($("#compare-legend"));
  clear($("#compare-head"));
  clear($("#compare-rows"));
  $("#compare-content").hidden = true;
}

const color = (i) => RUN_COLORS[i % RUN_COLORS.length];

function render() {
  const { runs, missions } = data;
  $("#compare-content").hidden = false;
  const byId = new Map(missions.map((m) => [m.id, m]));
  const frame = byId.get(data.frame_mission_id) || missions[0];
  const meta = clear($("#compare-meta"));
  meta.append(
    data.same_mission
      ? `${runs.length} runs of mission “${frame.name}” (${frame.checkpoints.length} checkpoints)`
      : `${runs.length} runs of ${missions.length} missions: ${missions.map((m) => `“${m.name}”`).join(", ")}`,
  );
  const note = $("#compare-note");
  note.hidden = data.same_mission;
  note.textContent = data.same_mission
    ? ""
    : "These runs drove different missions: checkpoint times and scores are not like for like. The map shows every mission's checkpoints.";

  renderLegend(runs);
  renderMap(runs, missions, frame);
  chart.set(runs.map((r, i) => ({ label: `run ${r.run_id}`, color: color(i), points: r.score_timeline })));
  const maxScore = Math.max(1, ...runs.map((r) => r.max_score || 0));
  chart.opts.yMax = maxScore;
  chart.invalidate();
  renderTable(runs, byId);
  renderViewerState(runs);
}

function renderLegend(runs) {
  const legend = clear($("#compare-legend"));
  runs.forEach((r, i) => {
    legend.append(
      el(
        "li",
        { dataset: { testid: "compare-legend-item", runId: r.run_id, color: color(i) } },
        el("i", { style: `background:${color(i)}` }),
        el("a", { href: `#/history/${r.run_id}` }, `run ${r.run_id}`),
        ` · ${r.run.strategy} · ${r.run.control} · ${r.run.perception}`,
        el("span", { class: "muted" }, ` · ${num(r.distance_m, 1)} m`),
      ),
    );
  });
}

function renderMap(runs, missions, frame) {
  let checkpoints = missionCheckpoints(frame);
  for (const m of missions) {
    if (m.id === frame.id) continue;
    checkpoints = checkpoints.concat(
      m.checkpoints.map((cp, i) => {
        const [e, n] = latLonToEnu(frame.origin, cp.lat, cp.lon);
        const name = `${m.name}: ${cp.name || `CP${i + 1}`}`;
        return { e, n, r: cp.radius_m ?? m.radius_m ?? 0, name, reached: false, group: m.id };
      }),
    );
  }
  map.setTileUrl(localTileUrl(config()));
  map.set({
    origin: frame.origin,
    checkpoints,
    trajectory: [],
    tracks: runs.map((r, i) => ({ points: r.trajectory.map((p) => [p[1], p[2]]), color: color(i) })),
    robot: null,
    gps: [],
    path: null,
    route: null,
  });
}

/** `better`: "high" or "low" marks the best value of a row (ties: all of them). */
function row(metric, label, runs, cell, { better = null, value = null } = {}) {
  const vals = value ? runs.map(value) : null;
  let best = null;
  if (better && vals) {
    const known = vals.filter((v) => v !== null && v !== undefined && Number.isFinite(v));
    if (known.length > 1) best = better === "high" ? Math.max(...known) : Math.min(...known);
  }
  return el(
    "tr",
    { dataset: { testid: "compare-row", metric } },
    el("th", { scope: "row" }, label),
    ...runs.map((r, i) =>
      el(
        "td",
        { class: best !== null && vals[i] === best ? "best" : "", dataset: { runId: r.run_id } },
        cell(r, i),
      ),
    ),
  );
}

function renderTable(runs, byId) {
  const head = clear($("#compare-head"));
  head.append(
    el(
      "tr",
      {},
      el("th", {}, ""),
      ...runs.map((r, i) =>
        el(
          "th",
          { dataset: { testid: "compare-col", runId: r.run_id } },
          el("i", { class: "swatch", style: `background:${color(i)}` }),
          el("a", { href: `#/history/${r.run_id}` }, `Run ${r.run_id}`),
        ),
      ),
    ),
  );
  const body = clear($("#compare-rows"));
  const pill = (r) => {
    const p = el("span", { class: "status-pill" });
    setStatusPill(p, r.run);
    return p;
  };
  body.append(
    row("mission", "Mission", runs, (r) => (byId.get(r.mission_id) || {}).name || `mission ${r.mission_id}`),
    row("status", "Status", runs, pill),
    row("score", "Final score", runs, (r) => (r.final_score === null ? "–" : `${num(r.final_score, 2)} / ${num(r.max_score, 0)}`), {
      better: "high",
      value: (r) => r.final_score,
    }),
    row("checkpoints", "Checkpoints reached", runs, (r) => `${r.checkpoint_times_s.filter((t) => t !== null).length}/${r.checkpoint_times_s.length}`, {
      better: "high",
      value: (r) => r.checkpoint_times_s.filter((t) => t !== null).length,
    }),
  );
  const nCp = Math.max(0, ...runs.map((r) => r.checkpoint_times_s.length));
  for (let k = 0; k < nCp; k++) {
    const names = new Set(
      runs.map((r) => {
        const m = byId.get(r.mission_id);
        return (m && m.checkpoints[k] && m.checkpoints[k].name) || `CP${k + 1}`;
      }),
    );
    const label = `${names.size === 1 ? [...names][0] : `CP${k + 1}`} reached at`;
    body.append(
      row(`cp${k + 1}`, label, runs, (r) => (r.checkpoint_times_s[k] === null || r.checkpoint_times_s[k] === undefined ? "–" : duration(r.checkpoint_times_s[k])), {
        better: "low",
        value: (r) => r.checkpoint_times_s[k] ?? null,
      }),
    );
  }
  body.append(
    row("interventions", "Interventions", runs, (r) => String(r.interventions.count), { better: "low", value: (r) => r.interventions.count }),
    row("intervention_time", "Intervention time", runs, (r) => duration(r.interventions.total_s), {
      better: "low",
      value: (r) => r.interventions.total_s,
    }),
    row("recoveries", "Recoveries", runs, (r) => `${r.recoveries.count}${r.recoveries.count ? ` (${r.recoveries.succeeded} succeeded)` : ""}`, {
      better: "low",
      value: (r) => r.recoveries.count,
    }),
    row("collisions", "Collision-guard stops", runs, (r) => String(r.collision_guard_stops.count), {
      better: "low",
      value: (r) => r.collision_guard_stops.count,
    }),
    row("duration", "Duration", runs, (r) => duration(r.duration_s), { better: "low", value: (r) => r.duration_s }),
    row("distance", "Distance driven", runs, (r) => `${num(r.distance_m, 1)} m`),
    row("strategy", "Strategy", runs, (r) => r.run.strategy),
    row("perception", "Perception", runs, (r) => r.run.perception),
    row("control", "Control", runs, (r) => r.run.control),
    row("recording", "Recording", runs, (r) => (r.run.has_recording ? "yes" : "none")),
  );
}

function renderViewerState(runs) {
  const withRec = runs.filter((r) => r.run.has_recording);
  const without = runs.filter((r) => !r.run.has_recording).map((r) => r.run_id);
  const state = $("#compare-viewer-state");
  state.textContent = !withRec.length
    ? "None of these runs has a recording."
    : without.length
      ? `Run${without.length > 1 ? "s" : ""} ${without.join(", ")} ha${without.length > 1 ? "ve" : "s"} no recording; the viewer opens the other${withRec.length > 1 ? "s" : ""}.`
      : `${withRec.length} recordings, opened together.`;
  state.dataset.recordings = String(withRec.length);
  $("#compare-viewer-open").disabled = !withRec.length;
}

function openViewer(panel) {
  if (!data) return;
  const ids = data.runs.filter((r) => r.run.has_recording).map((r) => r.run_id);
  if (!ids.length) return;
  const path = ids.length === 1 ? `/api/runs/${ids[0]}/viewer` : `/api/runs/compare/viewer?${ids.map((i) => `ids=${i}`).join("&")}`;
  openViewerAt(path, panel, `Rerun viewer, runs ${ids.join(", ")}`);
}
