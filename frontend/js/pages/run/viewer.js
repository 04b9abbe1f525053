// What the live page draws: the camera and BEV frames (binary WS kinds 1 and 2) and their STALE flags,
// the plan panel (the planner's polylines in the robot frame), the map of the local ENU frame with the
// trajectory, GPS fixes, checkpoints and the chosen path ahead, and the Rerun viewer panel.

import { config } from "../../api.js";
import { FRAME_BEV, FRAME_CAMERA } from "../../live.js";
import { missionCheckpoints } from "../../map.js";
import { drawPlan, robotToEnu } from "../../plan.js";
import { openViewer } from "../../rerun.js";
import { localTileUrl } from "../../tiles.js";
import { $, clear } from "../../util.js";
import { STALE_S } from "./state.js";

/** Once, at init: the map's follow / fit controls and the Rerun button. `mounted()` = the state on screen. */
export function bindViewer(map, mounted) {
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
  $("#btn-run-viewer").addEventListener("click", () => toggleViewer(mounted()));
}

/** A newly opened run: no frames, no plan, an empty map. */
export function resetViewer(st) {
  for (const img of [$("#camera-img"), $("#bev-img")]) {
    img.removeAttribute("src");
    img.dataset.frame = "0";
  }
  $("#camera-frames").textContent = "0";
  $("#bev-frames").textContent = "0";
  $("#plan-count").textContent = "0";
  $("#plan-status").textContent = "–";
  for (const id of ["frame-age", "frame-recv"]) $(`#${id}`).textContent = "–";
  const viewer = $("#run-viewer");
  viewer.hidden = true;
  clear(viewer);
  drawPlan($("#plan-canvas"), null);
  const map = st.map;
  map.follow = $("#map-follow").checked;
  map.userMoved = false;
  map.set({ checkpoints: [], trajectory: [], gps: [], robot: null, path: null, route: null, origin: null });
  map.setTileUrl(localTileUrl(config()));
}

/** The frames' object URLs, freed when the mount ends. */
export function releaseFrames(st) {
  for (const k of [FRAME_CAMERA, FRAME_BEV]) {
    if (st.urls[k]) URL.revokeObjectURL(st.urls[k]);
    st.urls[k] = null;
  }
}

/** The panels' placeholder text, by whether the run is still live. */
export function setPlaceholders(run) {
  for (const ph of document.querySelectorAll("#view-run .placeholder")) {
    ph.textContent = run.active ? ph.dataset.liveText : `run ${run.status}: no live frames`;
  }
}

// --- frames ---------------------------------------------------------------------------------------------

export function onFrame(st, kind, blob) {
  if (kind !== FRAME_CAMERA && kind !== FRAME_BEV) return;
  const img = kind === FRAME_CAMERA ? $("#camera-img") : $("#bev-img");
  const url = URL.createObjectURL(blob);
  const old = st.urls[kind];
  st.urls[kind] = url;
  img.src = url;
  if (old) setTimeout(() => URL.revokeObjectURL(old), 1000);
  st.frames[kind] += 1;
  st.frameAt[kind] = performance.now();
  img.dataset.frame = String(st.frames[kind]);
  $(kind === FRAME_CAMERA ? "#camera-frames" : "#bev-frames").textContent = String(st.frames[kind]);
}

/** Frame age (telemetry's frame_age_s, or the time since the last frame came) and the STALE flags. */
export function tickStale(st) {
  if (!st.alive || !st.run) return false;
  const now = performance.now();
  const active = st.run.active;
  const recv = st.frameAt[FRAME_CAMERA] ? (now - st.frameAt[FRAME_CAMERA]) / 1000 : null;
  const bevRecv = st.frameAt[FRAME_BEV] ? (now - st.frameAt[FRAME_BEV]) / 1000 : null;
  let age = null;
  if (st.telemetry && Number.isFinite(st.telemetry.frame_age_s)) {
    age = st.telemetry.frame_age_s + (now - st.telemetryAt) / 1000;
  }
  $("#frame-age").textContent = age === null ? "–" : `${age.toFixed(1)} s`;
  $("#frame-recv").textContent = recv === null ? "never" : `${recv.toFixed(1)} s ago`;
  const camStale = active && ((age !== null && age > STALE_S) || recv === null || recv > STALE_S);
  const bevStale = active && ((age !== null && age > STALE_S) || bevRecv === null || bevRecv > STALE_S);
  setStale($("#camera-panel"), camStale, age, recv);
  setStale($("#bev-panel"), bevStale, age, bevRecv);
  $("#tm-frame-age").classList.toggle("stale", !!(active && age !== null && age > STALE_S));
  return true;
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

// --- plan and map -----------------------------------------------------------------------------------------

export function onPlan(st, p) {
  st.plan = p;
  st.plans += 1;
  $("#plan-count").textContent = String(st.plans);
  const status = $("#plan-status");
  const n = (p.candidates || []).length;
  const b = (p.branches || []).length;
  status.textContent = `${p.status || "?"} · ${n} candidates · ${b} branches${p.chosen ? " · chosen" : ""}`;
  status.dataset.status = p.status || "";
  drawPlan($("#plan-canvas"), p);
  renderMap(st);
}

export function renderMap(st) {
  if (!st.mission && !st.pose) return;
  const t = st.telemetry;
  const path = st.plan && st.plan.chosen && st.pose ? robotToEnu(st.plan.chosen, st.pose) : null;
  st.map.set({
    checkpoints: missionCheckpoints(st.mission, {
      perCheckpoint: st.score ? st.score.per_checkpoint : null,
      reachedCount: st.run ? st.run.checkpoints_reached || 0 : 0,
      targetIndex: t && t.target_index !== undefined ? t.target_index : null,
    }),
    trajectory: st.trajectory,
    gps: st.gps,
    robot: st.pose,
    path,
    route: st.plan && st.plan.route ? st.plan.route : null,
  });
}

/** Fit the map to what it shows, on the next frame (once the panel has its size). */
export function fitMapSoon(st) {
  requestAnimationFrame(() => st.map.fit());
}

// --- Rerun viewer -----------------------------------------------------------------------------------------

async function toggleViewer(st) {
  const panel = $("#run-viewer");
  if (!panel.hidden) {
    panel.hidden = true;
    clear(panel);
    return;
  }
  await openViewer(st ? st.id : null, panel);
}
