// The operator's controls on the live page: the run record and which buttons it enables (pause / resume
// / stop, intervention start with a reason and end), the P and I shortcuts, and teleop — the W A S D /
// arrow keys and the on-screen pad, sent over WS /api/runs/{id}/control while it is open, else over
// POST /api/runs/{id}/teleop. (Esc / Space, the e-stop, is app.js's: it calls releaseTeleop and
// sendEstopOverControl in index.js.)

import { api, auth, get, post } from "../../api.js";
import { ReconnectingSocket } from "../../live.js";
import { Teleop } from "../../teleop.js";
import { $, isActiveStatus, num, setStatusPill } from "../../util.js";
import { renderTitle, setScore } from "./telemetry.js";
import { renderMap, setPlaceholders } from "./viewer.js";


/** Once, at init: the buttons, the reason field and the pad act on the state on screen (`mounted()`). */
export function bindControls(mounted) {
  const on = (fn) => () => {
    const st = mounted();
    if (st) fn(st);
  };
  const speed = $("#teleop-speed");
  speed.addEventListener("input", () => {
    const st = mounted();
    if (st) st.teleop.setSpeed(speed.value);
    $("#teleop-speed-out").textContent = Number(speed.value).toFixed(1);
  });
  for (const b of document.querySelectorAll("#teleop .pad button")) {
    const dir = b.dataset.dir;
    b.addEventListener("pointerdown", (ev) => {
      ev.preventDefault();
      b.setPointerCapture(ev.pointerId);
      const st = mounted();
      if (st) st.teleop.press(dir);
    });
    for (const t of ["pointerup", "pointercancel", "lostpointercapture"]) {
      b.addEventListener(t, on((st) => st.teleop.release(dir)));
    }
    b.addEventListener("contextmenu", (ev) => ev.preventDefault());
  }
  $("#btn-pause").addEventListener("click", on((st) => action(st, "pause")));
  $("#btn-resume").addEventListener("click", on((st) => action(st, "resume")));
  $("#btn-stop").addEventListener("click", on((st) => action(st, "stop")));
  $("#btn-intervention-start").addEventListener("click", on(startIntervention));
  $("#btn-intervention-end").addEventListener("click", on(endIntervention));
  $("#intervention-reason").addEventListener("keydown", (ev) => {
    if (ev.key === "Enter") {
      ev.preventDefault();
      on(startIntervention)();
    }
  });
}

/** This mount's teleop: its commands go to this mount's run, at the speed the slider shows. */
export function createTeleop(st) {
  const send = (linear, angular) => sendTeleop(st, linear, angular);
  const teleop = new Teleop({ send, onChange: () => renderTeleop(st) });
  teleop.setSpeed($("#teleop-speed").value);
  return teleop;
}

// --- the run record ---------------------------------------------------------------------------------------

export function setRun(st, run) {
  if (!st.alive || !run || run.id === undefined) return;
  const prev = st.run;
  // an ended run stays ended: a late message from before the end must not bring it back
  if (prev && prev.id === run.id && prev.active === false && run.active) return;
  st.run = run;
  st.runAt = performance.now();
  st.app.setCurrentRun(run.id, run.rover, run);
  renderTitle(st);
  setStatusPill($("#run-status"), run);
  $("#view-run").dataset.runStatus = run.status;
  setPlaceholders(run);
  if (run.score && !st.score) setScore(st, run.score);
  updateControls(st);
  syncControlSocket(st);
  if (prev && prev.active && !run.active) {
    st.app.toast(`run ${run.id} ended: ${run.status}${run.reason ? ` (${run.reason})` : ""}`, "info", 8000);
    get(`/api/runs/${run.id}/score`)
      .then((s) => st.alive && st.id === run.id && setScore(st, s))
      .catch(() => {});
  }
  renderMap(st);
}

export function scheduleRunRefresh(st) {
  clearTimeout(st.refreshTimer);
  st.refreshTimer = setTimeout(() => refreshRun(st), 300);
}

export async function refreshRun(st) {
  if (!st.alive || !st.id) return;
  try {
    setRun(st, await get(`/api/runs/${st.id}`));
  } catch {
    /* live socket will tell */
  }
}

// --- buttons ----------------------------------------------------------------------------------------------

export function updateControls(st) {
  const r = st.run;
  const locked = auth.locked;
  const status = r ? r.status : null;
  const active = r ? r.active ?? isActiveStatus(status) : false;
  const iv = !!(r && r.intervention_active);
  const set = (id, on, why) => {
    const b = $(id);
    if (!b.dataset.title) b.dataset.title = b.title; // the button's own title, from index.html
    b.disabled = locked || !on;
    b.title = locked ? "locked: needs a valid token" : on ? b.dataset.title || b.title : why || "";
  };
  set("#btn-pause", active && status === "running", "only a running run can pause");
  set("#btn-resume", active && status === "paused" && !iv, iv ? "end the intervention first" : "only a paused run can resume");
  set("#btn-stop", active, "the run has ended");
  set("#btn-intervention-start", active && !iv, iv ? "an intervention is active" : "the run has ended");
  set("#btn-intervention-end", iv, "no intervention is active");
  $("#btn-pause").hidden = status === "paused";
  $("#btn-resume").hidden = status !== "paused";
  $("#intervention-reason").disabled = locked || !active || iv;
  const on = !locked && iv && active;
  st.teleop.setEnabled(on && st.alive);
  $("#teleop").dataset.enabled = on ? "true" : "false";
  $("#view-run").dataset.intervention = iv ? "active" : "none";
  renderTeleop(st);
}

export function renderTeleop(st) {
  if (!st.alive) return;
  const t = st.teleop;
  const cmd = t.cmd;
  const state = $("#teleop-state");
  if (!t.enabled) {
    state.textContent = auth.locked ? "locked" : st.run && st.run.intervention_active ? "off" : "needs intervention";
    state.dataset.state = "off";
  } else if (t.held.size) {
    state.textContent = "driving";
    state.dataset.state = "driving";
  } else {
    state.textContent = "ready (hold keys)";
    state.dataset.state = "ready";
  }
  const line = $("#teleop-cmd");
  line.textContent = `linear ${num(cmd.linear, 2)} · angular ${num(cmd.angular, 2)} · sent ${t.sent} · accepted ${st.teleopAccepted}`;
  line.dataset.sent = String(t.sent);
  line.dataset.accepted = String(st.teleopAccepted);
  for (const b of document.querySelectorAll("#teleop .pad button")) {
    b.classList.toggle("held", t.held.has(b.dataset.dir));
    b.disabled = !t.enabled;
  }
}

async function action(st, name) {
  if (!st.run) return;
  try {
    const run = await post(`/api/runs/${st.run.id}/${name}`, {});
    if (run && run.id !== undefined) setRun(st, run);
  } catch (err) {
    st.app.toast(`${name} failed: ${err.detail || err.message}`, "error");
    refreshRun(st);
  }
}

async function startIntervention(st) {
  if (!st.run || st.run.intervention_active) return;
  const box = $("#intervention-reason");
  const reason = box.value.trim();
  if (!reason) {
    box.focus();
    box.classList.add("need");
    st.app.toast("give a reason for the intervention, then press Enter", "error");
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
    await post(`/api/runs/${st.run.id}/interventions`, { reason, who });
    box.value = "";
    box.blur();
    st.app.toast("intervention started: teleop with W A S D / arrows", "ok");
  } catch (err) {
    st.app.toast(`intervention failed: ${err.detail || err.message}`, "error");
  }
  await refreshRun(st);
}

async function endIntervention(st) {
  if (!st.run) return;
  st.teleop.releaseAll();
  try {
    await post(`/api/runs/${st.run.id}/interventions/end`, { note: "" });
    st.app.toast("intervention ended: the navigator drives again", "ok");
  } catch (err) {
    st.app.toast(`ending the intervention failed: ${err.detail || err.message}`, "error");
  }
  await refreshRun(st);
}

// --- shortcuts (app.js → index.js) ------------------------------------------------------------------------

export function keyDown(st, ev) {
  const teleop = st.teleop;
  if (teleop.enabled && Teleop.isTeleopKey(ev.code)) {
    teleop.keyDown(ev.code);
    return true;
  }
  if (ev.repeat) return false;
  const usable = (sel) => !$(sel).disabled && !$(sel).hidden;
  if (ev.code === "KeyP" && st.run) {
    if (usable("#btn-pause")) action(st, "pause");
    else if (usable("#btn-resume")) action(st, "resume");
    else if (auth.locked) st.app.toast("locked: pause / resume need a valid token", "error");
    return true;
  }
  if (ev.code === "KeyI" && st.run) {
    if (usable("#btn-intervention-end")) endIntervention(st);
    else if (!usable("#btn-intervention-start")) {
      if (auth.locked) st.app.toast("locked: interventions need a valid token", "error");
    } else if ($("#intervention-reason").value.trim()) startIntervention(st);
    else $("#intervention-reason").focus();
    return true;
  }
  return false;
}

export function keyUp(st, ev) {
  if (Teleop.isTeleopKey(ev.code)) {
    st.teleop.keyUp(ev.code);
    return st.teleop.enabled;
  }
  return false;
}

// --- teleop transport: the control websocket when open, else POST /teleop ---------------------------------

export function syncControlSocket(st) {
  const want = st.alive && st.run && st.run.intervention_active && st.run.active && !auth.locked && auth.token;
  if (want && !st.control) {
    st.control = new ReconnectingSocket(`/api/runs/${st.run.id}/control`, {
      onJson: (msg) => {
        if (msg && msg.ok && !msg.estop) {
          st.controlAcks += 1;
          st.teleopAccepted += 1;
        } else if (msg && msg.error) {
          st.teleopRejected += 1;
          if (/intervention|not active/i.test(msg.error)) refreshRun(st);
        }
        renderTeleop(st);
      },
      shouldReconnect: (ev) => !(ev.code === 1008 || (ev.code >= 4400 && ev.code < 4500)),
    }).open();
  } else if (!want && st.control) {
    closeControl(st);
  }
}

export function closeControl(st) {
  if (st.control) st.control.close();
  st.control = null;
}

/** {"estop": true} on the control socket when it is open; true when it went. */
export function sendEstop(st) {
  return !!(st.control && st.control.isOpen && st.control.send({ estop: true }));
}

function sendTeleop(st, linear, angular) {
  if (!st.run) return;
  const cmd = { linear, angular };
  if (st.control && st.control.isOpen && st.control.send(cmd)) return;
  postTeleop(st, cmd);
}

function postTeleop(st, cmd) {
  // latest wins: one request in flight, the newest command queued behind it (a stop is never dropped,
  // not even once the page has moved on: this mount's run stays its target)
  if (st.teleopInFlight) {
    st.teleopPending = cmd;
    return;
  }
  st.teleopInFlight = true;
  const runId = st.run.id;
  api("POST", `/api/runs/${runId}/teleop`, cmd, { timeoutMs: 3000 })
    .then(() => {
      st.teleopAccepted += 1;
    })
    .catch((err) => {
      st.teleopRejected += 1;
      if (err.status === 409) refreshRun(st);
    })
    .finally(() => {
      st.teleopInFlight = false;
      const next = st.teleopPending;
      st.teleopPending = null;
      if (next && st.run && st.run.id === runId) postTeleop(st, next);
      renderTeleop(st);
    });
}
