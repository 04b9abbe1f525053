// Live run page (#/runs/{id}; #/live = the active run): the entry app.js imports. init() builds the
// page's widgets once; show() / showLatest() mount a fresh state (state.js) for what is on screen and
// hide() tears it down. The modules beside this one each take that state:
//   socket.js     the live connection and its messages
//   telemetry.js  title, telemetry, score, event log
//   viewer.js     camera / BEV frames and their STALE flags, the plan, the map, the Rerun viewer
//   controls.js   pause / resume / stop, interventions, the P and I shortcuts, teleop

import { get, onAuthChange } from "../../api.js";
import { EnuMap } from "../../map.js";
import { $, clear, el } from "../../util.js";
import * as controls from "./controls.js";
import { closeLive, openLive } from "./socket.js";
import { createRunState } from "./state.js";
import { addEvent, renderTitle, resetTelemetry, setMission, setScore } from "./telemetry.js";
import { bindViewer, fitMapSoon, releaseFrames, renderMap, resetViewer, tickStale } from "./viewer.js";

let ui = null; // the page's widgets, built once by init(): {app, map}
let current = null; // the state of the mount on screen; null while another page is

export function init(appCtx) {
  const map = new EnuMap($("#run-map"), {
    follow: true,
    onUserMove: () => {
      $("#map-follow").checked = false;
      map.follow = false;
    },
  });
  ui = { app: appCtx, map };
  const mounted = () => current;
  bindViewer(map, mounted);
  controls.bindControls(mounted);
  onAuthChange(() => {
    if (!current) return;
    controls.updateControls(current);
    controls.syncControlSocket(current);
  });
}

// --- mounts -----------------------------------------------------------------------------------------------

function mount(runId) {
  if (current) unmount(current);
  const st = createRunState(runId, ui);
  st.teleop = controls.createTeleop(st);
  st.staleTimer = setInterval(() => {
    if (tickStale(st)) renderTitle(st);
  }, 250);
  current = st;
  return st;
}

function unmount(st) {
  st.teleop.dispose(); // lets go of held keys: the stop still goes out, over the control socket if open
  closeLive(st);
  controls.closeControl(st);
  st.app.setBanner("live", null);
  st.app.setBanner("attention", null);
  releaseFrames(st);
  clearInterval(st.staleTimer);
  clearTimeout(st.refreshTimer);
  st.alive = false;
  if (current === st) current = null;
}

/** A newly opened run: every panel blank. */
function reset(st) {
  resetTelemetry(st);
  resetViewer(st);
  controls.updateControls(st);
}

// --- page lifecycle (app.js) ------------------------------------------------------------------------------

export async function show({ id }) {
  const runId = Number(id);
  $("#run-empty").hidden = true;
  $("#run-body").hidden = false;
  if (current && current.id === runId && current.live) {
    ui.map.invalidate();
    return;
  }
  const st = mount(runId);
  reset(st);
  st.app.setCurrentRun(runId, null);
  let run;
  try {
    run = await get(`/api/runs/${runId}`);
  } catch (err) {
    if (!st.alive) return;
    showEmpty(err.status === 404 ? `Run ${runId} not found.` : `Cannot load run ${runId}: ${err.detail || err.message}`);
    return;
  }
  if (!st.alive) return;
  controls.setRun(st, run);
  const [mission, score, events, traj] = await Promise.allSettled([
    get(`/api/missions/${run.mission_id}`),
    get(`/api/runs/${runId}/score`),
    get(`/api/runs/${runId}/events`),
    get(`/api/runs/${runId}/trajectory`),
  ]);
  if (!st.alive) return;
  if (mission.status === "fulfilled" && !st.mission) setMission(st, mission.value);
  if (score.status === "fulfilled" && score.value) setScore(st, score.value);
  else if (run.score) setScore(st, run.score);
  if (events.status === "fulfilled" && Array.isArray(events.value)) for (const e of events.value) addEvent(st, e);
  if (traj.status === "fulfilled" && traj.value && Array.isArray(traj.value.points)) {
    const pts = traj.value.points.map((p) => [p[1], p[2]]);
    st.trajectory = pts.concat(st.trajectory);
    const last = traj.value.points[traj.value.points.length - 1];
    if (last && !st.pose) st.pose = { e: last[1], n: last[2], yaw: last[3], sigma: null };
    renderMap(st);
  }
  if (st.trajectory.length || (st.mission && !st.pose)) fitMapSoon(st);
  openLive(st);
}

/** "#/live": the rover's active run if there is one. */
export async function showLatest() {
  mount(null);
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

export function hide() {
  if (current) unmount(current);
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

// --- shortcuts and the e-stop (app.js) --------------------------------------------------------------------

export function keyDown(ev) {
  return current ? controls.keyDown(current, ev) : false;
}

export function keyUp(ev) {
  return current ? controls.keyUp(current, ev) : false;
}

export function releaseTeleop() {
  if (current) current.teleop.releaseAll();
}

export function sendEstopOverControl() {
  return current ? controls.sendEstop(current) : false;
}

export function currentRun() {
  return current ? current.run : null;
}
