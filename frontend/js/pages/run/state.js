// One mount of the live-run page: everything the page knows about the run on screen, its sockets and
// its timers. index.js creates a fresh one each time a run is opened (and an empty one for "#/live"),
// hands it to every module, and tears it down when the page is left or another run is opened, so
// nothing of one run survives navigation. Only the page's widgets, built once (the map, the app
// context), are shared between mounts; they come in `ui`.

import { FRAME_BEV, FRAME_CAMERA } from "../../live.js";

export const STALE_S = 2.0; // a camera / BEV frame older than this is flagged STALE
export const MAX_TRAJ = 20000; // trajectory points kept for the map
export const MAX_GPS = 60; // GPS fixes kept for the map
export const MAX_EVENTS = 500; // event log lines kept

/**
 * @param {number|null} runId  null for the "#/live" mount that has no run (yet)
 * @param {{app: object, map: import("../../map.js").EnuMap}} ui  the page's widgets (index.js)
 */
export function createRunState(runId, ui) {
  return {
    id: runId,
    alive: true, // false once torn down: late replies and socket callbacks then leave the page alone
    app: ui.app, // toast, setBanner, setCurrentRun (app.js)
    map: ui.map,
    teleop: null, // this mount's Teleop (controls.js)

    // the run as the server reports it
    run: null,
    runAt: 0, // performance.now() when `run` came (the elapsed time counts on from there)
    mission: null,
    score: null,
    events: new Map(), // id -> event
    trajectory: [], // [e, n]
    gps: [], // {e, n, sigma}
    pose: null, // {e, n, yaw, sigma}
    telemetry: null,
    telemetryAt: 0,
    plan: null,
    plans: 0,
    frames: { [FRAME_CAMERA]: 0, [FRAME_BEV]: 0 },
    frameAt: { [FRAME_CAMERA]: 0, [FRAME_BEV]: 0 },
    urls: { [FRAME_CAMERA]: null, [FRAME_BEV]: null }, // object URLs of the frames on screen

    // connections
    live: null, // ReconnectingSocket, /api/runs/{id}/live (socket.js)
    control: null, // ReconnectingSocket, /api/runs/{id}/control, during an intervention (controls.js)

    // teleop transport
    controlAcks: 0,
    teleopAccepted: 0,
    teleopRejected: 0,
    teleopInFlight: false, // a POST /teleop is on its way
    teleopPending: null, // the newest command waiting behind it

    // timers
    staleTimer: 0,
    refreshTimer: 0,
  };
}
