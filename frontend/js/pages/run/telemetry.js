// The run's numbers: the title line (mission, elapsed time, checkpoints), the telemetry panel (speed,
// heading, battery, signal, GPS fix, position σ, frame age, cycle time, command, target and distance),
// the score panel (credit per checkpoint, intervention penalty) and the event log. Telemetry also feeds
// the pose, trajectory and GPS fixes the map draws.

import { $, clear, duration, el, eventItem, num } from "../../util.js";
import { MAX_EVENTS, MAX_GPS, MAX_TRAJ } from "./state.js";
import { fitMapSoon, renderMap, tickStale } from "./viewer.js";

const TELEMETRY_IDS = [
  "tm-speed",
  "tm-heading",
  "tm-battery",
  "tm-signal",
  "tm-gps",
  "tm-sigma",
  "tm-frame-age",
  "tm-cycle",
  "tm-command",
  "tm-target",
];

/** A newly opened run: its title, blank telemetry, no events, no score. */
export function resetTelemetry(st) {
  $("#run-title").textContent = `Run ${st.id}`;
  $("#run-status").textContent = "…";
  $("#run-elapsed").textContent = "";
  for (const id of TELEMETRY_IDS) $(`#${id}`).textContent = "–";
  clear($("#event-log"));
  clear($("#score-cps"));
  $("#score-total").textContent = "–";
  $("#score-norm").textContent = "";
  $("#score-penalty").textContent = "";
  $("#score-lines").textContent = "";
  $("#event-count").textContent = "";
}

export function renderTitle(st) {
  const r = st.run;
  if (!r) return;
  const name = r.mission_name || (st.mission && st.mission.name) || `mission ${r.mission_id}`;
  $("#run-title").textContent = `Run ${r.id} · ${name}`;
  $("#run-title").title = `${r.rover} · ${r.strategy} · ${r.control} · ${r.perception}`;
  let elapsed = r.elapsed_s;
  if (r.active && Number.isFinite(elapsed) && st.runAt) elapsed += (performance.now() - st.runAt) / 1000;
  $("#run-elapsed").textContent = `${duration(elapsed)} · ${r.checkpoints_reached ?? 0}/${r.checkpoints_total ?? "?"} checkpoints · ${r.strategy}, ${r.control}`;
}

export function setMission(st, m) {
  st.mission = m;
  const first = !st.map.data.checkpoints.length;
  st.map.set({ origin: m.origin || null });
  renderMap(st);
  if (first && !st.pose) fitMapSoon(st);
  renderScore(st);
  if (st.run) renderTitle(st);
}

// --- telemetry ------------------------------------------------------------------------------------------

export function onTelemetry(st, t) {
  st.telemetry = t;
  st.telemetryAt = performance.now();
  if (Number.isFinite(t.east_m) && Number.isFinite(t.north_m)) {
    st.pose = { e: t.east_m, n: t.north_m, yaw: t.yaw_rad ?? 0, sigma: t.position_sigma_m };
    const last = st.trajectory[st.trajectory.length - 1];
    if (!last || Math.hypot(last[0] - t.east_m, last[1] - t.north_m) > 0.05) {
      st.trajectory.push([t.east_m, t.north_m]);
      if (st.trajectory.length > MAX_TRAJ) st.trajectory.splice(0, st.trajectory.length - MAX_TRAJ);
    }
  }
  if (t.gps && Number.isFinite(t.gps.east_m)) {
    const last = st.gps[st.gps.length - 1];
    if (!last || last.e !== t.gps.east_m || last.n !== t.gps.north_m) {
      st.gps.push({ e: t.gps.east_m, n: t.gps.north_m, sigma: t.gps.sigma_m });
      if (st.gps.length > MAX_GPS) st.gps.shift();
    }
  }
  const set = (id, v) => {
    $(`#${id}`).textContent = v;
  };
  const has = (v) => v !== undefined && v !== null;
  set("tm-speed", `${num(t.speed_mps, 2)} m/s (${num((t.speed_mps ?? 0) * 3.6, 1)} km/h)`);
  set("tm-heading", has(t.heading_deg) ? `${num(t.heading_deg, 0)}°` : "–");
  set("tm-battery", has(t.battery) ? `${num(t.battery, 0)} %` : "–");
  set("tm-signal", has(t.signal_level) ? String(t.signal_level) : "–");
  set("tm-gps", t.gps ? `fix ± ${num(t.gps.sigma_m, 1)} m` : "no fix");
  $("#tm-gps").dataset.fix = t.gps ? "yes" : "no";
  set("tm-sigma", has(t.position_sigma_m) ? `${num(t.position_sigma_m, 1)} m` : "–");
  set("tm-frame-age", has(t.frame_age_s) ? `${num(t.frame_age_s, 2)} s` : "–");
  set("tm-cycle", has(t.cycle_ms) ? `${num(t.cycle_ms, 0)} ms` : "–");
  const c = t.command || {};
  set("tm-command", `lin ${num(c.linear, 2)} · ang ${num(c.angular, 2)}${c.reason ? ` (${c.reason})` : ""}`);
  let target = "–";
  if (has(t.target_index)) {
    const cp = st.mission && (st.mission.checkpoints || [])[t.target_index];
    target = `${cp ? cp.name || `CP${cp.sequence}` : `#${t.target_index}`}`;
    if (Number.isFinite(t.distance_to_go_m)) target += ` · ${num(t.distance_to_go_m, 1)} m to go`;
  }
  set("tm-target", target);
  if (tickStale(st)) renderTitle(st);
  renderMap(st);
}

// --- events ---------------------------------------------------------------------------------------------

export function addEvent(st, ev) {
  if (!ev || ev.id === undefined || st.events.has(ev.id)) return;
  st.events.set(ev.id, ev);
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
  $("#event-count").textContent = `(${st.events.size})`;
}

// --- score ----------------------------------------------------------------------------------------------

export function setScore(st, score) {
  if (!score) return;
  st.score = score;
  renderScore(st);
  renderMap(st);
}

export function renderScore(st) {
  const s = st.score;
  if (!s) return;
  $("#score-total").textContent = `${num(s.score, 2)} / ${num(s.max_score, 0)}`;
  $("#score-norm").textContent = `normalized ${num(s.normalized, 3)}${s.flipped ? " · FLIPPED" : ""}`;
  $("#score-penalty").textContent = `${s.interventions ?? 0} intervention${s.interventions === 1 ? "" : "s"} · penalty −${num(s.penalty ?? 0, 2)} · ${s.checkpoints_reached}/${s.checkpoints_total} checkpoints`;
  const body = clear($("#score-cps"));
  const cps = (st.mission && st.mission.checkpoints) || [];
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
