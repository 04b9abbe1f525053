// Live run: camera and BEV frames (binary WS kinds 1 and 2), the plan's polylines, the map, telemetry,
// the score, the event log; pause / resume / stop, interventions with a reason, keyboard teleop.

import { api, auth, config, get, onAuthChange, post } from "../api.js";
import { FRAME_BEV, FRAME_CAMERA, ReconnectingSocket } from "../live.js";
import { EnuMap, missionCheckpoints } from "../map.js";
import { drawPlan, robotToEnu } from "../plan.js";
import { Teleop } from "../teleop.js";
import { $, clear, duration, el, isActiveStatus, num, setStatusPill, summarize } from "../util.js";
import { localTileUrl } from "./missions.js";

export const STALE_S = 2.0;
const MAX_TRAJ = 20000;
const MAX_GPS = 60;
const MAX_EVENTS = 500;

let app = null;
let map = null;
let teleop = null;
let visible = false;

/** What one run's page knows; reset to this when another run is opened. */
function runState(runId) {
  return {
    id: runId,
    run: null,
    mission: null,
    score: null,
    events: new Map(), // id -> event
    trajectory: [],
    gps: [],
    pose: null,
    telemetry: null,
    telemetryAt: 0,
    plan: null,
    plans: 0,
    frames: { [FRAME_CAMERA]: 0, [FRAME_BEV]: 0 },
    frameAt: { [FRAME_CAMERA]: 0, [FRAME_BEV]: 0 },
    controlAcks: 0,
    teleopAccepted: 0,
    teleopRejected: 0,
    viewerOpen: false,
  };
}

// connection and teleop bookkeeping outlive a reset (the sockets are closed and reopened separately)
const S = {
  ...runState(null),
  urls: { [FRAME_CAMERA]: null, [FRAME_BEV]: null },
  live: null,
  control: null,
  teleopInFlight: false,
  teleopPending: null,
};

export function init(appCtx) {
  app = appCtx;
  map = new EnuMap($("#run-map"), {
    follow: true,
    onUserMove: () => {
      $("#map-follow").checked = false;
      map.follow = false;
    },
  });
  $("#map-follow").addEventListener("change", (ev) => {
    map.follow = ev.target.checked;
    map.userMoved = false;
    map.invalidate();
  });
  $("#map-fit").addEventListener("click", () => {
    $("#map-follow").checked = false;
    map.follow = false;
    map.fit();
  });
  teleop = new Teleop({ send: sendTeleop, onChange: renderTeleop });
  const speed = $("#teleop-speed");
  speed.addEventListener("input", () => {
    teleop.setSpeed(speed.value);
    $("#teleop-speed-out").textContent = Number(speed.value).toFixed(1);
  });
  for (const b of document.querySelectorAll("#teleop .pad button")) {
    const dir = b.dataset.dir;
    b.addEventListener("pointerdown", (ev) => {
      ev.preventDefault();
      b.setPointerCapture(ev.pointerId);
      teleop.press(dir);
    });
    for (const t of ["pointerup", "pointercancel", "lostpointercapture"]) b.addEventListener(t, () => teleop.release(dir));
    b.addEventListener("contextmenu", (ev) => ev.preventDefault());
  }
  $("#btn-pause").addEventListener("click", () => action("pause"));
  $("#btn-resume").addEventListener("click", () => action("resume"));
  $("#btn-stop").addEventListener("click", () => action("stop"));
  $("#btn-intervention-start").addEventListener("click", startIntervention);
  $("#btn-intervention-end").addEventListener("click", endIntervention);
  $("#intervention-reason").addEventListener("keydown", (ev) => {
    if (ev.key === "Enter") {
      ev.preventDefault();
      startIntervention();
    }
  });
  $("#btn-run-viewer").addEventListener("click", () => toggleViewer());
  onAuthChange(() => {
    updateControls();
    syncControlSocket();
  });
  setInterval(tickStale, 250);
}

// --- page lifecycle -----------------------------------------------------------------------------------

export async function show({ id }) {
  visible = true;
  const runId = Number(id);
  $("#run-empty").hidden = true;
  $("#run-body").hidden = false;
  if (S.id === runId && S.live) {
    map.invalidate();
    return;
  }
  teardown();
  reset(runId);
  app.setCurrentRun(runId, null);
  let run;
  try {
    run = await get(`/api/runs/${runId}`);
  } catch (err) {
    if (S.id !== runId) return;
    showEmpty(err.status === 404 ? `Run ${runId} not found.` : `Cannot load run ${runId}: ${err.detail || err.message}`);
    return;
  }
  if (S.id !== runId) return;
  setRun(run);
  const [mission, score, events, traj] = await Promise.allSettled([
    get(`/api/missions/${run.mission_id}`),
    get(`/api/runs/${runId}/score`),
    get(`/api/runs/${runId}/events`),
    get(`/api/runs/${runId}/trajectory`),
  ]);
  if (S.id !== runId) return;
  if (mission.status === "fulfilled" && !S.mission) setMission(mission.value);
  if (score.status === "fulfilled" && score.value) setScore(score.value);
  else if (run.score) setScore(run.score);
  if (events.status === "fulfilled" && Array.isArray(events.value)) for (const e of events.value) addEvent(e);
  if (traj.status === "fulfilled" && traj.value && Array.isArray(traj.value.points)) {
    const pts = traj.value.points.map((p) => [p[1], p[2]]);
    S.trajectory = pts.concat(S.trajectory);
    const last = traj.value.points[traj.value.points.length - 1];
    if (last && !S.pose) S.pose = { e: last[1], n: last[2], yaw: last[3], sigma: null };
    renderMap();
  }
  if (S.trajectory.length || (S.mission && !S.pose)) requestAnimationFrame(() => map.fit());
  openLive(runId);
}

export function hide() {
  visible = false;
  teleop.setEnabled(false);
  teardown();
  S.id = null;
}

function teardown() {
  if (S.live) S.live.close();
  S.live = null;
  closeControl();
  if (app) {
    app.setBanner("live", null);
    app.setBanner("attention", null);
  }
  for (const k of [FRAME_CAMERA, FRAME_BEV]) {
    if (S.urls[k]) URL.revokeObjectURL(S.urls[k]);
    S.urls[k] = null;
  }
}

function reset(runId) {
  Object.assign(S, runState(runId));
  $("#run-title").textContent = `Run ${runId}`;
  $("#run-status").textContent = "…";
  $("#run-elapsed").textContent = "";
  for (const img of [$("#camera-img"), $("#bev-img")]) {
    img.removeAttribute("src");
    img.dataset.frame = "0";
  }
  $("#camera-frames").textContent = "0";
  $("#bev-frames").textContent = "0";
  $("#plan-count").textContent = "0";
  $("#plan-status").textContent = "–";
  for (const id of ["tm-speed", "tm-heading", "tm-battery", "tm-signal", "tm-gps", "tm-sigma", "tm-frame-age"]) {
    $(`#${id}`).textContent = "–";
  }
  for (const id of ["tm-cycle", "tm-command", "tm-target", "frame-age", "frame-recv"]) $(`#${id}`).textContent = "–";
  clear($("#event-log"));
  clear($("#score-cps"));
  $("#score-total").textContent = "–";
  $("#score-norm").textContent = "";
  $("#score-penalty").textContent = "";
  $("#score-lines").textContent = "";
  $("#event-count").textContent = "";
  const viewer = $("#run-viewer");
  viewer.hidden = true;
  clear(viewer);
  drawPlan($("#plan-canvas"), null);
  map.follow = $("#map-follow").checked;
  map.userMoved = false;
  map.set({ checkpoints: [], trajectory: [], gps: [], robot: null, path: null, route: null, origin: null });
  map.setTileUrl(localTileUrl(config()));
  updateControls();
}

function showEmpty(message, withLinks = true) {
  const box = clear($("#run-empty"));
  box.hidden = false;
  $("#run-body").hidden = true;
  box.append(el("h2", {}, "Live run"), el("p", { dataset: { testid: "run-empty-message" } }, message));
  if (withLinks) {
    box.append(
      el(
        "p",
        {},
        el("a", { class: "button", href: "#/missions" }, "Start a run from Missions"),
        " ",
        el("a", { class: "button secondary", href: "#/history" }, "History"),
      ),
    );
  }
}

/** "#/live": the rover's active run if there is one. */
export async function showLatest() {
  visible = true;
  teardown();
  S.id = null;
  let runs = [];
  try {
    runs = await get("/api/runs");
  } catch (err) {
    showEmpty(`Cannot list runs: ${err.detail || err.message}`);
    return;
  }
  const active = (runs || []).find((r) => r.active);
  if (active) {
    window.location.replace(`#/runs/${active.id}`);
    return;
  }
  const last = (runs || [])[0];
  showEmpty(last ? "No run is active right now." : "No runs yet.");
  if (last) {
    $("#run-empty").append(
      el("p", {}, el("a", { href: `#/runs/${last.id}` }, `Last run: #${last.id} ${last.mission_name || ""} (${last.status})`)),
    );
  }
}

// --- live socket --------------------------------------------------------------------------------------

function openLive(runId) {
  S.live = new ReconnectingSocket(`/api/runs/${runId}/live`, {
    onJson: (msg) => {
      if (S.id === runId) onMessage(msg);
    },
    onBinary: (kind, blob) => {
      if (S.id === runId) onFrame(kind, blob);
    },
    onState: (state, info) => {
      if (S.id !== runId) return;
      const node = $("#view-run");
      node.dataset.live = state;
      if (state === "reconnecting") {
        app.setBanner(
          "live",
          info.everOpened
            ? `Live connection lost — reconnecting (attempt ${info.attempt})…`
            : `Cannot open the live connection — retrying (attempt ${info.attempt})…`,
          "error",
        );
      } else if (state === "open") {
        if (info.reconnected) {
          app.setBanner("live", "Live connection restored.", "ok", 3000);
          catchUp(runId);
        } else app.setBanner("live", null);
      } else if (state === "closed" && S.run && !S.run.active) {
        app.setBanner("live", null);
      }
    },
    shouldReconnect: (ev) => {
      if (ev.code === 1008 || (ev.code >= 4400 && ev.code < 4500)) {
        app.setBanner("live", `Live connection refused (${ev.reason || ev.code}).`, "error");
        return false;
      }
      return !(S.run && !S.run.active);
    },
  }).open();
}

async function catchUp(runId) {
  // events missed while disconnected
  const ids = Array.from(S.events.keys());
  const after = ids.length ? Math.max(...ids) : 0;
  try {
    const evs = await get(`/api/runs/${runId}/events${after ? `?after=${after}` : ""}`);
    if (S.id === runId && Array.isArray(evs)) for (const e of evs) addEvent(e);
  } catch {
    /* next time */
  }
}

function onMessage(msg) {
  switch (msg.type) {
    case "hello":
      if (msg.mission) setMission(msg.mission);
      if (msg.run) setRun(msg.run);
      break;
    case "telemetry":
      onTelemetry(msg);
      break;
    case "plan":
      onPlan(msg);
      break;
    case "event":
      addEvent(msg);
      break;
    case "run": {
      const { type, ...run } = msg;
      setRun(run.run && typeof run.run === "object" ? run.run : run);
      break;
    }
    case "run_state": {
      // partial state change {status, reason, intervention_active, ...}: merge, then fetch the full RunOut
      if (!S.run) break;
      const { type, ...patch } = msg;
      const merged = { ...S.run, ...patch };
      if (patch.status) merged.active = isActiveStatus(patch.status);
      setRun(merged);
      if (patch.link_back) app.toast("the rover's link is back: press Resume to continue", "info", 10000);
      scheduleRunRefresh();
      break;
    }
    case "attention":
      app.setBanner("attention", `⚠ Run ${S.id}: ${msg.message || "the robot asks for an intervention"}`, "warn", 30000);
      app.toast(msg.message || "the robot asks for an intervention", "error", 10000);
      break;
    case "score": {
      const { type, ...score } = msg;
      setScore(score.score && typeof score.score === "object" ? score.score : score);
      break;
    }
    default:
      break;
  }
}

function onFrame(kind, blob) {
  if (kind !== FRAME_CAMERA && kind !== FRAME_BEV) return;
  const img = kind === FRAME_CAMERA ? $("#camera-img") : $("#bev-img");
  const url = URL.createObjectURL(blob);
  const old = S.urls[kind];
  S.urls[kind] = url;
  img.src = url;
  if (old) setTimeout(() => URL.revokeObjectURL(old), 1000);
  S.frames[kind] += 1;
  S.frameAt[kind] = performance.now();
  img.dataset.frame = String(S.frames[kind]);
  $(kind === FRAME_CAMERA ? "#camera-frames" : "#bev-frames").textContent = String(S.frames[kind]);
}

function onTelemetry(t) {
  S.telemetry = t;
  S.telemetryAt = performance.now();
  if (Number.isFinite(t.east_m) && Number.isFinite(t.north_m)) {
    S.pose = { e: t.east_m, n: t.north_m, yaw: t.yaw_rad ?? 0, sigma: t.position_sigma_m };
    const last = S.trajectory[S.trajectory.length - 1];
    if (!last || Math.hypot(last[0] - t.east_m, last[1] - t.north_m) > 0.05) {
      S.trajectory.push([t.east_m, t.north_m]);
      if (S.trajectory.length > MAX_TRAJ) S.trajectory.splice(0, S.trajectory.length - MAX_TRAJ);
    }
  }
  if (t.gps && Number.isFinite(t.gps.east_m)) {
    const last = S.gps[S.gps.length - 1];
    if (!last || last.e !== t.gps.east_m || last.n !== t.gps.north_m) {
      S.gps.push({ e: t.gps.east_m, n: t.gps.north_m, sigma: t.gps.sigma_m });
      if (S.gps.length > MAX_GPS) S.gps.shift();
    }
  }
  const set = (id, v) => {
    $(`#${id}`).textContent = v;
  };
  set("tm-speed", `${num(t.speed_mps, 2)} m/s (${num((t.speed_mps ?? 0) * 3.6, 1)} km/h)`);
  set("tm-heading", t.heading_deg !== undefined && t.heading_deg !== null ? `${num(t.heading_deg, 0)}°` : "–");
  set("tm-battery", t.battery !== undefined && t.battery !== null ? `${num(t.battery, 0)} %` : "–");
  set("tm-signal", t.signal_level !== undefined && t.signal_level !== null ? String(t.signal_level) : "–");
  set("tm-gps", t.gps ? `fix ± ${num(t.gps.sigma_m, 1)} m` : "no fix");
  $("#tm-gps").dataset.fix = t.gps ? "yes" : "no";
  set("tm-sigma", t.position_sigma_m !== undefined && t.position_sigma_m !== null ? `${num(t.position_sigma_m, 1)} m` : "–");
  set("tm-frame-age", t.frame_age_s !== undefined && t.frame_age_s !== null ? `${num(t.frame_age_s, 2)} s` : "–");
  set("tm-cycle", t.cycle_ms !== undefined && t.cycle_ms !== null ? `${num(t.cycle_ms, 0)} ms` : "–");
  const c = t.command || {};
  set("tm-command", `lin ${num(c.linear, 2)} · ang ${num(c.angular, 2)}${c.reason ? ` (${c.reason})` : ""}`);
  let target = "–";
  if (t.target_index !== undefined && t.target_index !== null) {
    const cp = S.mission && (S.mission.checkpoints || [])[t.target_index];
    target = `${cp ? cp.name || `CP${cp.sequence}` : `#${t.target_index}`}`;
    if (Number.isFinite(t.distance_to_go_m)) target += ` · ${num(t.distance_to_go_m, 1)} m to go`;
  }
  set("tm-target", target);
  tickStale();
  renderMap();
}

function onPlan(p) {
  S.plan = p;
  S.plans += 1;
  $("#plan-count").textContent = String(S.plans);
  const st = $("#plan-status");
  const n = (p.candidates || []).length;
  const b = (p.branches || []).length;
  st.textContent = `${p.status || "?"} · ${n} candidates · ${b} branches${p.chosen ? " · chosen" : ""}`;
  st.dataset.status = p.status || "";
  drawPlan($("#plan-canvas"), p);
  renderMap();
}

function addEvent(ev) {
  if (!ev || ev.id === undefined || S.events.has(ev.id)) return;
  S.events.set(ev.id, ev);
  const log = $("#event-log");
  const item = eventItem(ev);
  // keep newest first, ordered by id
  let placed = false;
  for (const child of log.children) {
    if (Number(child.dataset.eventId) < ev.id) {
      log.insertBefore(item, child);
      placed = true;
      break;
    }
  }
  if (!placed) log.append(item);
  while (log.children.length > MAX_EVENTS) log.lastChild.remove();
  $("#event-count").textContent = `(${S.events.size})`;
}

export function eventItem(ev) {
  const t = Number.isFinite(ev.t) ? duration(ev.t) : "";
  return el(
    "li",
    { class: `ev ev-${String(ev.kind).replace(/[^a-z0-9_-]/gi, "")}`, dataset: { testid: "event", kind: ev.kind, eventId: ev.id } },
    el("span", { class: "ev-t" }, t),
    el("span", { class: "ev-kind" }, ev.kind),
    el("span", { class: "ev-data" }, summarize(ev.data)),
  );
}

// --- state → UI ---------------------------------------------------------------------------------------

function setMission(m) {
  S.mission = m;
  const first = !map.data.checkpoints.length;
  map.set({ origin: m.origin || null });
  renderMap();
  if (first && !S.pose) requestAnimationFrame(() => map.fit());
  renderScore();
  if (S.run) renderTitle();
}

function setRun(run) {
  if (!run || run.id === undefined) return;
  const prev = S.run;
  // an ended run stays ended: a late message from before the end must not bring it back
  if (prev && prev.id === run.id && prev.active === false && run.active) return;
  S.run = run;
  S.runAt = performance.now();
  app.setCurrentRun(run.id, run.rover, run);
  renderTitle();
  setStatusPill($("#run-status"), run);
  $("#view-run").dataset.runStatus = run.status;
  for (const ph of document.querySelectorAll("#view-run .placeholder")) {
    ph.textContent = run.active ? ph.dataset.liveText : `run ${run.status}: no live frames`;
  }
  if (run.score && !S.score) setScore(run.score);
  updateControls();
  syncControlSocket();
  if (prev && prev.active && !run.active) {
    app.toast(`run ${run.id} ended: ${run.status}${run.reason ? ` (${run.reason})` : ""}`, "info", 8000);
    get(`/api/runs/${run.id}/score`)
      .then((s) => S.id === run.id && setScore(s))
      .catch(() => {});
  }
  renderMap();
}

function renderTitle() {
  const r = S.run;
  if (!r) return;
  const name = r.mission_name || (S.mission && S.mission.name) || `mission ${r.mission_id}`;
  $("#run-title").textContent = `Run ${r.id} · ${name}`;
  $("#run-title").title = `${r.rover} · ${r.strategy} · ${r.control} · ${r.perception}`;
  let elapsed = r.elapsed_s;
  if (r.active && Number.isFinite(elapsed) && S.runAt) elapsed += (performance.now() - S.runAt) / 1000;
  $("#run-elapsed").textContent = `${duration(elapsed)} · ${r.checkpoints_reached ?? 0}/${r.checkpoints_total ?? "?"} checkpoints · ${r.strategy}, ${r.control}`;
}

function setScore(score) {
  if (!score) return;
  S.score = score;
  renderScore();
  renderMap();
}

function renderScore() {
  const s = S.score;
  if (!s) return;
  $("#score-total").textContent = `${num(s.score, 2)} / ${num(s.max_score, 0)}`;
  $("#score-norm").textContent = `normalized ${num(s.normalized, 3)}${s.flipped ? " · FLIPPED" : ""}`;
  $("#score-penalty").textContent = `${s.interventions ?? 0} intervention${s.interventions === 1 ? "" : "s"} · penalty −${num(s.penalty ?? 0, 2)} · ${s.checkpoints_reached}/${s.checkpoints_total} checkpoints`;
  const body = clear($("#score-cps"));
  const cps = (S.mission && S.mission.checkpoints) || [];
  for (const p of s.per_checkpoint || []) {
    const cp = cps.find((c) => c.sequence === p.sequence);
    body.append(
      el(
        "tr",
        { class: p.reached ? "reached" : "", dataset: { testid: "score-cp-row", sequence: p.sequence } },
        el("td", {}, p.sequence),
        el("td", {}, cp ? cp.name || `CP${cp.sequence}` : `CP${p.sequence}`),
        el("td", {}, p.reached ? "✓" : "–"),
        el("td", {}, num(p.credit, 2)),
        el("td", {}, p.t_s !== null && p.t_s !== undefined ? duration(p.t_s) : "–"),
      ),
    );
  }
  $("#score-lines").textContent = (s.lines || []).join("\n");
}

function renderMap() {
  if (!S.mission && !S.pose) return;
  const t = S.telemetry;
  const path = S.plan && S.plan.chosen && S.pose ? robotToEnu(S.plan.chosen, S.pose) : null;
  map.set({
    checkpoints: missionCheckpoints(S.mission, {
      perCheckpoint: S.score ? S.score.per_checkpoint : null,
      reachedCount: S.run ? S.run.checkpoints_reached || 0 : 0,
      targetIndex: t && t.target_index !== undefined ? t.target_index : null,
    }),
    trajectory: S.trajectory,
    gps: S.gps,
    robot: S.pose,
    path,
    route: S.plan && S.plan.route ? S.plan.route : null,
  });
}

function tickStale() {
  if (!visible || !S.run) return;
  const now = performance.now();
  const active = S.run.active;
  const recv = S.frameAt[FRAME_CAMERA] ? (now - S.frameAt[FRAME_CAMERA]) / 1000 : null;
  const bevRecv = S.frameAt[FRAME_BEV] ? (now - S.frameAt[FRAME_BEV]) / 1000 : null;
  let age = null;
  if (S.telemetry && Number.isFinite(S.telemetry.frame_age_s)) {
    age = S.telemetry.frame_age_s + (now - S.telemetryAt) / 1000;
  }
  $("#frame-age").textContent = age === null ? "–" : `${age.toFixed(1)} s`;
  $("#frame-recv").textContent = recv === null ? "never" : `${recv.toFixed(1)} s ago`;
  const camStale = active && ((age !== null && age > STALE_S) || recv === null || recv > STALE_S);
  const bevStale = active && ((age !== null && age > STALE_S) || bevRecv === null || bevRecv > STALE_S);
  setStale($("#camera-panel"), camStale, age, recv);
  setStale($("#bev-panel"), bevStale, age, bevRecv);
  $("#tm-frame-age").classList.toggle("stale", !!(active && age !== null && age > STALE_S));
  renderTitle();
}

function setStale(panel, stale, age, recv) {
  const was = panel.dataset.stale === "true";
  if (was !== !!stale) panel.dataset.stale = stale ? "true" : "false";
  const badge = panel.querySelector(".stale-badge");
  if (badge && stale) {
    const a = Math.max(age ?? 0, recv ?? 0);
    badge.textContent = recv === null && age === null ? "NO FRAMES" : `STALE ${a.toFixed(1)} s`;
  }
}

// --- controls -----------------------------------------------------------------------------------------

function updateControls() {
  const r = S.run;
  const locked = auth.locked;
  const st = r ? r.status : null;
  const active = r ? r.active ?? isActiveStatus(st) : false;
  const iv = !!(r && r.intervention_active);
  const set = (id, on, why) => {
    const b = $(id);
    b.disabled = locked || !on;
    b.title = locked ? "locked: needs a valid token" : on ? b.dataset.title || b.title : why || "";
  };
  for (const id of ["#btn-pause", "#btn-resume", "#btn-stop", "#btn-intervention-start", "#btn-intervention-end"]) {
    const b = $(id);
    if (!b.dataset.title) b.dataset.title = b.title;
  }
  set("#btn-pause", active && st === "running", "only a running run can pause");
  set("#btn-resume", active && st === "paused" && !iv, iv ? "end the intervention first" : "only a paused run can resume");
  set("#btn-stop", active, "the run has ended");
  set("#btn-intervention-start", active && !iv, iv ? "an intervention is active" : "the run has ended");
  set("#btn-intervention-end", iv, "no intervention is active");
  $("#btn-pause").hidden = st === "paused";
  $("#btn-resume").hidden = st !== "paused";
  $("#intervention-reason").disabled = locked || !active || iv;
  const on = !locked && iv && active;
  teleop.setEnabled(on && visible);
  const panel = $("#teleop");
  panel.dataset.enabled = on ? "true" : "false";
  $("#view-run").dataset.intervention = iv ? "active" : "none";
  renderTeleop(teleop.cmd, teleop);
}

function renderTeleop(cmd, t) {
  const state = $("#teleop-state");
  if (!t.enabled) {
    state.textContent = auth.locked ? "locked" : S.run && S.run.intervention_active ? "off" : "needs intervention";
    state.dataset.state = "off";
  } else if (t.held.size) {
    state.textContent = "driving";
    state.dataset.state = "driving";
  } else {
    state.textContent = "ready (hold keys)";
    state.dataset.state = "ready";
  }
  const line = $("#teleop-cmd");
  line.textContent = `linear ${num(cmd.linear, 2)} · angular ${num(cmd.angular, 2)} · sent ${t.sent} · accepted ${S.teleopAccepted}`;
  line.dataset.sent = String(t.sent);
  line.dataset.accepted = String(S.teleopAccepted);
  for (const b of document.querySelectorAll("#teleop .pad button")) {
    b.classList.toggle("held", t.held.has(b.dataset.dir));
    b.disabled = !t.enabled;
  }
}

async function action(name) {
  if (!S.run) return;
  try {
    const run = await post(`/api/runs/${S.run.id}/${name}`, {});
    if (run && run.id !== undefined) setRun(run);
  } catch (err) {
    app.toast(`${name} failed: ${err.detail || err.message}`, "error");
    refreshRun();
  }
}

let refreshTimer = 0;
function scheduleRunRefresh() {
  clearTimeout(refreshTimer);
  refreshTimer = setTimeout(refreshRun, 300);
}

async function refreshRun() {
  if (!S.id) return;
  try {
    setRun(await get(`/api/runs/${S.id}`));
  } catch {
    /* live socket will tell */
  }
}

async function startIntervention() {
  if (!S.run || S.run.intervention_active) return;
  const box = $("#intervention-reason");
  const reason = box.value.trim();
  if (!reason) {
    box.focus();
    box.classList.add("need");
    app.toast("give a reason for the intervention, then press Enter", "error");
    return;
  }
  box.classList.remove("need");
  let who = "operator";
  try {
    who = localStorage.getItem("genie.operator") || who;
  } catch {
    /* ignore */
  }
  try {
    await post(`/api/runs/${S.run.id}/interventions`, { reason, who });
    box.value = "";
    box.blur();
    app.toast("intervention started: teleop with W A S D / arrows", "ok");
  } catch (err) {
    app.toast(`intervention failed: ${err.detail || err.message}`, "error");
  }
  await refreshRun();
}

async function endIntervention() {
  if (!S.run) return;
  teleop.releaseAll();
  try {
    await post(`/api/runs/${S.run.id}/interventions/end`, { note: "" });
    app.toast("intervention ended: the navigator drives again", "ok");
  } catch (err) {
    app.toast(`ending the intervention failed: ${err.detail || err.message}`, "error");
  }
  await refreshRun();
}

// --- teleop transport: the control websocket when open, else POST /teleop ---------------------------

function syncControlSocket() {
  const want = visible && S.run && S.run.intervention_active && S.run.active && !auth.locked && auth.token;
  if (want && !S.control) {
    const runId = S.run.id;
    S.control = new ReconnectingSocket(`/api/runs/${runId}/control`, {
      onJson: (msg) => {
        if (msg && msg.ok && !msg.estop) {
          S.controlAcks += 1;
          S.teleopAccepted += 1;
        } else if (msg && msg.error) {
          S.teleopRejected += 1;
          if (/intervention|not active/i.test(msg.error)) refreshRun();
        }
        renderTeleop(teleop.cmd, teleop);
      },
      shouldReconnect: (ev) => !(ev.code === 1008 || (ev.code >= 4400 && ev.code < 4500)),
    }).open();
  } else if (!want && S.control) {
    closeControl();
  }
}

function closeControl() {
  if (S.control) S.control.close();
  S.control = null;
}

function sendTeleop(linear, angular) {
  if (!S.run) return;
  const cmd = { linear, angular };
  if (S.control && S.control.isOpen && S.control.send(cmd)) return;
  postTeleop(cmd);
}

function postTeleop(cmd) {
  // latest wins: one request in flight, the newest command queued behind it (a stop is never dropped)
  if (S.teleopInFlight) {
    S.teleopPending = cmd;
    return;
  }
  S.teleopInFlight = true;
  const runId = S.run.id;
  api("POST", `/api/runs/${runId}/teleop`, cmd, { timeoutMs: 3000 })
    .then(() => {
      S.teleopAccepted += 1;
    })
    .catch((err) => {
      S.teleopRejected += 1;
      if (err.status === 409) refreshRun();
    })
    .finally(() => {
      S.teleopInFlight = false;
      const next = S.teleopPending;
      S.teleopPending = null;
      if (next && S.run && S.run.id === runId) postTeleop(next);
      renderTeleop(teleop.cmd, teleop);
    });
}

// --- shortcuts (called by app.js) ---------------------------------------------------------------------

export function keyDown(ev) {
  if (!visible) return false;
  if (teleop.enabled && Teleop.isTeleopKey(ev.code)) {
    teleop.keyDown(ev.code);
    return true;
  }
  if (ev.repeat) return false;
  const usable = (sel) => !$(sel).disabled && !$(sel).hidden;
  if (ev.code === "KeyP" && S.run) {
    if (usable("#btn-pause")) action("pause");
    else if (usable("#btn-resume")) action("resume");
    else if (auth.locked) app.toast("locked: pause / resume need a valid token", "error");
    return true;
  }
  if (ev.code === "KeyI" && S.run) {
    if (usable("#btn-intervention-end")) endIntervention();
    else if (!usable("#btn-intervention-start")) {
      if (auth.locked) app.toast("locked: interventions need a valid token", "error");
    } else if ($("#intervention-reason").value.trim()) startIntervention();
    else $("#intervention-reason").focus();
    return true;
  }
  return false;
}

export function keyUp(ev) {
  if (Teleop.isTeleopKey(ev.code)) {
    teleop.keyUp(ev.code);
    return teleop.enabled;
  }
  return false;
}

export function releaseTeleop() {
  if (teleop) teleop.releaseAll();
}

export function sendEstopOverControl() {
  return !!(S.control && S.control.isOpen && S.control.send({ estop: true }));
}

// --- Rerun viewer -------------------------------------------------------------------------------------

async function toggleViewer() {
  const panel = $("#run-viewer");
  if (!panel.hidden) {
    panel.hidden = true;
    clear(panel);
    return;
  }
  await openViewer(S.id, panel);
}

export async function openViewer(runId, panel) {
  clear(panel);
  panel.hidden = false;
  panel.append(el("p", { class: "muted" }, "asking the server for the viewer…"));
  let url = null;
  try {
    const res = await get(`/api/runs/${runId}/viewer`);
    url = res && res.url;
  } catch (err) {
    clear(panel).append(el("p", { class: "error-text", dataset: { testid: "viewer-error" } }, `Rerun viewer: ${err.detail || err.message}`));
    return;
  }
  clear(panel);
  if (!url) {
    panel.append(el("p", { class: "error-text", dataset: { testid: "viewer-error" } }, "The server has no Rerun viewer for this run."));
    return;
  }
  panel.append(
    el(
      "p",
      { class: "row" },
      el("b", {}, "Rerun viewer"),
      el("a", { href: url, target: "_blank", rel: "noopener", dataset: { testid: "viewer-link" } }, "open in a new tab ↗"),
      el("button", { type: "button", class: "small secondary", onclick: () => ((panel.hidden = true), clear(panel)) }, "close"),
    ),
    el("iframe", { src: url, title: `Rerun viewer, run ${runId}`, dataset: { testid: "viewer-frame" }, allow: "fullscreen" }),
  );
}

export function currentRun() {
  return S.run;
}
