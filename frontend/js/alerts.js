// Alerts an operator cannot miss, on every page: a banner per condition with its reason and the one action
// that answers it, and a tone (WebAudio, generated here: no audio file) until someone acknowledges it.
//
// The conditions come from GET /api/alerts (backend/services/alerts.py), polled every POLL_MS on every
// page; the live run page asks for an early poll when its socket says something changed (refresh()).
// Each alert: {id, kind, level: "critical" | "warning", message, run_id, rover, action, action_label}
//   intervention_request → start_intervention   link_lost → estop
//   database             → system_status        stale_camera → pause_run
// A banner goes away by itself when the server stops listing its alert. Acknowledging silences it but
// keeps it on screen while the condition holds; if the condition ends and comes back, it sounds again.
// The mute switch in the top bar silences every tone and is kept in localStorage (MUTE_KEY).
//
// Nothing here waits on anything the e-stop needs: the poll and the tone run on timers, and the E-STOP
// action calls the top bar's own e-stop.

import { auth, get, post } from "./api.js";
import { $, el } from "./util.js";

const POLL_MS = 1500;
const TONE_EVERY_MS = 2500;
export const MUTE_KEY = "genie.alerts_muted";

let ctx = null; // {estop, toast} from app.js
const current = new Map(); // id -> alert, as the server gave it last
const acknowledged = new Set(); // ids acknowledged while they hold
let muted = readMuted();
let audio = null; // the AudioContext, made on the first tone or gesture
let pollTimer = 0;
let polling = false;
let tones = 0;
const baseTitle = document.title;

function readMuted() {
  try {
    return localStorage.getItem(MUTE_KEY) === "true";
  } catch {
    return false;
  }
}

// --- polling ----------------------------------------------------------------------------------------------

/** Ask the server now (and then every POLL_MS again). */
export async function refresh() {
  if (polling) return;
  polling = true;
  clearTimeout(pollTimer);
  try {
    const body = await get("/api/alerts");
    if (body && Array.isArray(body.alerts)) update(body.alerts);
  } catch {
    /* unreachable or locked: keep what is shown (app.js says when the server is down) */
  } finally {
    polling = false;
    pollTimer = setTimeout(refresh, POLL_MS);
  }
}

/** The alerts that hold now: banners added, updated or removed to match. */
export function update(list) {
  const ids = new Set(list.map((a) => a.id));
  for (const id of Array.from(acknowledged)) if (!ids.has(id)) acknowledged.delete(id);
  const fresh = list.some((a) => !current.has(a.id));
  current.clear();
  for (const a of list) current.set(a.id, a);
  render();
  if (fresh && sounding()) tone(); // a new alert sounds at once, not at the next tick
}

// --- banners ----------------------------------------------------------------------------------------------

function render() {
  const box = $("#alert-banners");
  if (!box) return;
  const shown = new Map(Array.from(box.children).map((n) => [n.dataset.alertId, n]));
  let prev = null;
  for (const a of current.values()) {
    let node = shown.get(a.id);
    if (!node) node = banner(a);
    shown.delete(a.id);
    node.className = `banner alert ${a.level === "critical" ? "critical" : "warning"}`;
    node.querySelector(".alert-text").textContent = a.message;
    const acked = acknowledged.has(a.id);
    node.dataset.acked = acked ? "true" : "false";
    const ack = node.querySelector("[data-testid=alert-ack]");
    ack.disabled = acked;
    ack.textContent = acked ? "Acknowledged" : "Acknowledge";
    // keep the order the server gives (critical first) without rebuilding nodes a click may be on
    const want = prev ? prev.nextSibling : box.firstChild;
    if (node !== want) box.insertBefore(node, want);
    prev = node;
  }
  for (const stale of shown.values()) stale.remove();
  box.hidden = current.size === 0;
  const n = current.size;
  document.title = n ? `⚠ (${n}) ${baseTitle}` : baseTitle;
  document.body.dataset.alerts = String(n);
  renderSound();
}

function banner(a) {
  const action =
    a.action === "system_status"
      ? el("a", { class: "button", href: "/api/health", target: "_blank", rel: "noopener", testid: "alert-action" }, a.action_label)
      : el("button", { type: "button", testid: "alert-action", onclick: () => act(a.id) }, a.action_label);
  if (a.action === "estop") action.classList.add("estop-action");
  return el(
    "div",
    { role: "alert", testid: "alert", dataset: { alertId: a.id, kind: a.kind } },
    el("span", { class: "alert-icon", "aria-hidden": "true" }, "⚠"),
    el("span", { class: "alert-text", testid: "alert-message" }),
    action,
    el("button", { type: "button", class: "secondary small", testid: "alert-ack", onclick: () => acknowledge(a.id) }),
  );
}

/** Silence one alert; its banner stays while the condition holds. */
export function acknowledge(id) {
  if (!current.has(id)) return;
  acknowledged.add(id);
  render();
}

async function act(id) {
  const a = current.get(id);
  if (!a || !ctx) return;
  if (a.action === "estop") {
    ctx.estop();
    return;
  }
  if (auth.locked) {
    ctx.toast("controls are locked: enter the token first", "error");
    return;
  }
  try {
    if (a.action === "pause_run") {
      await post(`/api/runs/${a.run_id}/pause`);
      ctx.toast(`run ${a.run_id} paused`, "ok");
    } else if (a.action === "start_intervention") {
      let who = "operator";
      try {
        who = localStorage.getItem("genie.operator") || who;
      } catch {
        /* ignore */
      }
      await post(`/api/runs/${a.run_id}/interventions`, { reason: "the robot asked for an intervention", who });
      ctx.toast("intervention started: teleop with W A S D / arrows", "ok");
      window.location.hash = `#/runs/${a.run_id}`;
    }
  } catch (err) {
    ctx.toast(`${a.action_label} failed: ${err.detail || err.message}`, "error");
  }
  refresh();
}

// --- sound ------------------------------------------------------------------------------------------------

function sounding() {
  if (muted) return false;
  for (const id of current.keys()) if (!acknowledged.has(id)) return true;
  return false;
}

function renderSound() {
  const state = !current.size ? "none" : muted ? "muted" : sounding() ? "on" : "acknowledged";
  document.body.dataset.alertSound = state;
  const btn = $("#alert-mute");
  if (!btn) return;
  btn.setAttribute("aria-pressed", muted ? "true" : "false");
  btn.textContent = muted ? "♪ alert sound muted" : "♪ alert sound on";
  btn.title = muted ? "Alert sound is off (kept in this browser): click to turn it on" : "Click to mute the alert sound";
  btn.classList.toggle("warn", muted);
}

function setMuted(value) {
  muted = value;
  try {
    localStorage.setItem(MUTE_KEY, value ? "true" : "false");
  } catch {
    /* ignore */
  }
  renderSound();
}

/** The AudioContext; browsers start it suspended until a user gesture, so each gesture resumes it. */
function audioContext() {
  const Ctx = window.AudioContext || window.webkitAudioContext;
  if (!Ctx) return null;
  if (!audio) {
    try {
      audio = new Ctx();
    } catch {
      return null;
    }
  }
  if (audio.state === "suspended") audio.resume().catch(() => {});
  return audio;
}

/** Two short beeps (three, higher, for a critical alert): loud enough to hear across a tent. */
function tone() {
  const ac = audioContext();
  if (!ac) return;
  const critical = Array.from(current.values()).some((a) => a.level === "critical" && !acknowledged.has(a.id));
  const [freq, count] = critical ? [988, 3] : [740, 2];
  const t0 = ac.currentTime + 0.02;
  for (let i = 0; i < count; i++) {
    const start = t0 + i * 0.22;
    const osc = ac.createOscillator();
    const gain = ac.createGain();
    osc.type = "square";
    osc.frequency.setValueAtTime(freq, start);
    gain.gain.setValueAtTime(0.0001, start);
    gain.gain.exponentialRampToValueAtTime(0.25, start + 0.01);
    gain.gain.exponentialRampToValueAtTime(0.0001, start + 0.16);
    osc.connect(gain).connect(ac.destination);
    osc.start(start);
    osc.stop(start + 0.18);
  }
  tones += 1;
  document.body.dataset.alertTones = String(tones);
}

// --- start ------------------------------------------------------------------------------------------------

/** Once, at start: the mute switch, the gesture that unlocks audio, the tone timer and the first poll. */
export function init(appCtx) {
  ctx = appCtx;
  const btn = $("#alert-mute");
  if (btn) btn.addEventListener("click", () => setMuted(!muted));
  const unlock = () => {
    if (audio && audio.state === "suspended") audio.resume().catch(() => {});
  };
  window.addEventListener("pointerdown", unlock, { capture: true, passive: true });
  window.addEventListener("keydown", unlock, { capture: true, passive: true });
  window.addEventListener("storage", (ev) => {
    if (ev.key === MUTE_KEY) {
      muted = readMuted(); // another tab of this dashboard changed it
      renderSound();
    }
  });
  setInterval(() => {
    if (sounding()) tone();
  }, TONE_EVERY_MS);
  renderSound();
  refresh();
}
