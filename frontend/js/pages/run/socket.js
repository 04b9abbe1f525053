// The live connection of the page on screen: WS /api/runs/{id}/live through ReconnectingSocket
// (live.js: the token goes as the subprotocol `genie.token.<token>` beside `genie`, never in the URL;
// reconnects by itself with a 0.5 s → 5 s backoff). Its state drives the connection banner, the events
// missed while it was down are fetched when it comes back, and each message goes to its handler by type.
//
// What the server sends (backend/routes/live.py, services/live.py, services/run/*, services/overlays.py):
//
// Binary messages: first byte = kind, the rest a JPEG (only the newest of each kind waits for a slow client)
//   1  camera frame with the SAM-TP mask and the candidate / fused / chosen paths drawn in
//   2  BEV frame
//
// JSON messages, by `type` (telemetry and plan may be dropped for a slow client; the others never are):
//   hello       once, on connect: {run: RunOut, mission: MissionOut | null}
//   telemetry   ~5 Hz: {t, target_index: int (checkpoints reached so far), command: {linear, angular, reason},
//               frame_age_s, cycle_ms: number | null, reports_dropped: int, distance_to_go_m: number | null,
//               once the pose is known: east_m, north_m, yaw_rad, heading_deg, speed_mps, position_sigma_m,
//               once the rover reports: battery, signal_level, orientation_deg,
//               gps: {lat, lon, east_m, north_m, sigma_m, signal} | null}
//               (east / north in metres in the mission's ENU frame)
//   plan        with each frame pair, while someone watches: {t, status: string | null,
//               candidates: [polyline], branches: [polyline], chosen: polyline | null,
//               goal_xy_m: [x, y] | null, route: [[e, n], ...] | null}
//               (polylines in the robot frame, [[x_right_m, y_forward_m], ...]; route in the mission's ENU)
//   event       each run event once stored: {id, t, kind, data: {...}}
//   run_state   each status change: {status, reason, intervention_active: bool, link_back?: true}
//               (link_back: paused by a link loss and the rover answers again; the operator resumes)
//   score       on a checkpoint, an intervention and the end: the ScoreOut fields {score, max_score,
//               normalized, checkpoints_reached, checkpoints_total, interventions, penalty, flipped,
//               timed_out, rules, items: [{rule, value, detail}], lines: [string],
//               per_checkpoint: [{sequence, reached, credit, t_s: number | null}]}
//   attention   the navigator asks for an intervention: {message, east_m, north_m, checkpoint}
//               (checkpoint: the 1-based one it was heading for)
//   run         handled ({...RunOut} or {run: RunOut}) but not sent by the server today
//
// Close codes that stop the reconnects: 1008, 4401 (token required), 4403 (origin not allowed),
// 4404 (run not found); any 44xx is treated so.
//
// (The control socket, WS /api/runs/{id}/control, in controls.js, answers each message it gets with
// {ok: true}, {ok: true, estop: true} or {error: string}.)

import { get } from "../../api.js";
import { ReconnectingSocket } from "../../live.js";
import { $, isActiveStatus } from "../../util.js";
import { scheduleRunRefresh, setRun } from "./controls.js";
import { addEvent, onTelemetry, setMission, setScore } from "./telemetry.js";
import { onFrame, onPlan } from "./viewer.js";

export function openLive(st) {
  const app = st.app;
  st.live = new ReconnectingSocket(`/api/runs/${st.id}/live`, {
    onJson: (msg) => {
      if (st.alive) onMessage(st, msg);
    },
    onBinary: (kind, blob) => {
      if (st.alive) onFrame(st, kind, blob);
    },
    onState: (state, info) => {
      if (!st.alive) return;
      $("#view-run").dataset.live = state;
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
          catchUp(st);
        } else app.setBanner("live", null);
      } else if (state === "closed" && st.run && !st.run.active) {
        app.setBanner("live", null);
      }
    },
    shouldReconnect: (ev) => {
      if (ev.code === 1008 || (ev.code >= 4400 && ev.code < 4500)) {
        app.setBanner("live", `Live connection refused (${ev.reason || ev.code}).`, "error");
        return false;
      }
      return !(st.run && !st.run.active);
    },
  }).open();
}

export function closeLive(st) {
  if (st.live) st.live.close();
  st.live = null;
}

/** The events missed while disconnected. */
async function catchUp(st) {
  const ids = Array.from(st.events.keys());
  const after = ids.length ? Math.max(...ids) : 0;
  try {
    const evs = await get(`/api/runs/${st.id}/events${after ? `?after=${after}` : ""}`);
    if (st.alive && Array.isArray(evs)) for (const e of evs) addEvent(st, e);
  } catch {
    /* next time */
  }
}

function onMessage(st, msg) {
  switch (msg.type) {
    case "hello":
      if (msg.mission) setMission(st, msg.mission);
      if (msg.run) setRun(st, msg.run);
      break;
    case "telemetry":
      onTelemetry(st, msg);
      break;
    case "plan":
      onPlan(st, msg);
      break;
    case "event":
      addEvent(st, msg);
      break;
    case "run": {
      const { type, ...run } = msg;
      setRun(st, run.run && typeof run.run === "object" ? run.run : run);
      break;
    }
    case "run_state": {
      // partial state change {status, reason, intervention_active, ...}: merge, then fetch the full RunOut
      if (!st.run) break;
      const { type, ...patch } = msg;
      const merged = { ...st.run, ...patch };
      if (patch.status) merged.active = isActiveStatus(patch.status);
      setRun(st, merged);
      if (patch.link_back) st.app.toast("the rover's link is back: press Resume to continue", "info", 10000);
      st.app.refreshAlerts(); // a lost link or an answered request: the alerts change with the state
      scheduleRunRefresh(st);
      break;
    }
    case "attention": // the banner and the tone are alerts.js's (GET /api/alerts): ask it now
      st.app.refreshAlerts();
      st.app.toast(msg.message || "the robot asks for an intervention", "error", 10000);
      break;
    case "score": {
      const { type, ...score } = msg;
      setScore(st, score.score && typeof score.score === "object" ? score.score : score);
      break;
    }
    default:
      break;
  }
}
