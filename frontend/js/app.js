// Entry point: hash router (#/missions, #/runs/{id}, #/live, #/history, #/compare?runs=…), the token, banners,
// the always-visible emergency stop and the keyboard shortcuts.

import { auth, checkAuth, config, get, loadConfig, onAuthChange, post, setToken, takeTokenFromUrl } from "./api.js";
import * as alerts from "./alerts.js";
import * as compare from "./pages/compare.js";
import * as datasets from "./pages/datasets.js";
import * as history from "./pages/history.js";
import * as label from "./pages/label.js";
import * as editor from "./pages/mission_editor.js";
import * as missions from "./pages/missions.js";
import * as run from "./pages/run/index.js";
import { $, $$, toast, typingTarget } from "./util.js";

const VIEWS = {
  missions: "#view-missions",
  editor: "#view-editor",
  run: "#view-run",
  history: "#view-history",
  compare: "#view-compare",
};
const PAGES = { missions, editor, run, history, compare };
Object.assign(VIEWS, { label: "#view-label", datasets: "#view-datasets" }); // labelling frames from runs
Object.assign(PAGES, { label, datasets });

const state = {
  page: null,
  currentRunId: null,
  currentRover: null,
  rovers: [],
  serverUp: null,
};

// --- banners (several sources can speak at once) -------------------------------------------------------

const banners = new Map(); // source -> {text, kind, timer}

function setBanner(source, text, kind = "error", ms = 0) {
  const prev = banners.get(source);
  if (prev && prev.timer) clearTimeout(prev.timer);
  if (!text) banners.delete(source);
  else {
    const entry = { text, kind, timer: 0 };
    if (ms) entry.timer = setTimeout(() => setBanner(source, null), ms);
    banners.set(source, entry);
  }
  const node = $("#conn-banner");
  const list = Array.from(banners.values());
  if (!list.length) {
    node.hidden = true;
    node.textContent = "";
    node.dataset.kind = "";
    return;
  }
  const worst = list.find((b) => b.kind === "error") || list[0];
  node.hidden = false;
  node.textContent = list.map((b) => b.text).join("  ·  ");
  node.className = `banner ${worst.kind}`;
  node.dataset.kind = worst.kind;
  node.dataset.sources = Array.from(banners.keys()).join(" ");
}

const appCtx = {
  toast,
  setBanner,
  refreshAlerts: () => alerts.refresh(),
  setCurrentRun(id, rover, runObj) {
    state.currentRunId = id;
    if (rover) state.currentRover = rover;
    if (runObj && runObj.rover) state.currentRover = runObj.rover;
  },
};

// --- auth UI ---------------------------------------------------------------------------------------------

function renderAuth() {
  const pill = $("#auth-state");
  const banner = $("#locked-banner");
  const labels = {
    ok: ["controls unlocked", "ok"],
    open: ["no token needed", "ok"],
    missing: ["locked: no token", "bad"],
    invalid: ["locked: token rejected", "bad"],
    unknown: ["token not checked", "warn"],
  };
  const [text, kind] = labels[auth.state] || labels.unknown;
  pill.textContent = text;
  pill.dataset.state = auth.state;
  pill.className = `pill auth-pill ${kind}`;
  document.body.classList.toggle("locked", auth.locked);
  document.body.dataset.auth = auth.state;
  if (auth.locked) {
    banner.hidden = false;
    banner.textContent = "";
    const why =
      auth.state === "invalid"
        ? "The server rejected the saved token."
        : auth.state === "missing"
          ? "No access token."
          : "The token could not be checked (server unreachable?).";
    banner.append(
      `🔒 Controls are locked. ${why} You can watch, but not upload, start, steer or stop runs. `,
      Object.assign(document.createElement("button"), {
        type: "button",
        className: "small",
        textContent: "Enter token",
        onclick: () => openTokenPanel(),
      }),
    );
    banner.dataset.state = auth.state;
  } else {
    banner.hidden = true;
  }
}

function openTokenPanel(focus = true) {
  const panel = $("#token-panel");
  panel.hidden = false;
  $("#token-input").value = auth.token || "";
  let tile = "";
  let enabled = true;
  try {
    tile = localStorage.getItem("genie.tile_url") || "";
    enabled = localStorage.getItem("genie.tile_enabled") !== "false";
  } catch {
    /* ignore */
  }
  $("#tile-input").value = tile;
  $("#tile-input").placeholder = config().tile_url || "https://tile.example.org/{z}/{x}/{y}.png";
  $("#tile-enabled").checked = enabled;
  if (focus) $("#token-input").focus();
}

function initTokenPanel() {
  const panel = $("#token-panel");
  $("#auth-state").addEventListener("click", () => {
    if (panel.hidden) openTokenPanel();
    else panel.hidden = true;
  });
  panel.addEventListener("submit", async (ev) => {
    ev.preventDefault();
    const msg = $("#token-message");
    const value = $("#token-input").value.trim();
    try {
      localStorage.setItem("genie.tile_url", $("#tile-input").value.trim());
      localStorage.setItem("genie.tile_enabled", $("#tile-enabled").checked ? "true" : "false");
    } catch {
      /* ignore */
    }
    missions.applyTiles();
    msg.textContent = "checking…";
    const result = await setToken(value || null);
    msg.textContent =
      result === "ok" || result === "open"
        ? "Token accepted: controls unlocked."
        : result === "invalid"
          ? "The server rejected this token."
          : result === "missing"
            ? "No token saved."
            : "Could not reach the server to check the token.";
    if (result === "ok") setTimeout(() => (panel.hidden = true), 800);
  });
  $("#token-clear").addEventListener("click", async () => {
    $("#token-input").value = "";
    await setToken(null);
    $("#token-message").textContent = "Token forgotten.";
  });
}

// --- server health and rovers ----------------------------------------------------------------------------

async function pollHealth() {
  const pill = $("#server-state");
  try {
    const h = await get("/api/health");
    const degraded = h.status === "degraded";
    pill.textContent = `server ${h.status || "ok"}${h.database ? ` · ${h.database}` : ""}`;
    pill.className = degraded ? "pill warn" : "pill ok";
    pill.dataset.state = degraded ? "degraded" : "up";
    pill.title = (h.problems || []).join("\n");
    // while degraded the banner (with its sound) is alerts.js's; this one only says when it is over
    if (!degraded && state.degraded) {
      setBanner("health", "Database writable again.", "ok", 3000);
    }
    state.degraded = degraded;
    if (state.serverUp === false) {
      setBanner("server", "Server reachable again.", "ok", 3000);
      await loadConfig(true);
      if (auth.state === "unknown") checkAuth();
    }
    state.serverUp = true;
    try {
      const rovers = await get("/api/rovers");
      if (Array.isArray(rovers)) {
        state.rovers = rovers;
        missions.setRovers(rovers);
      }
    } catch {
      /* keep the old list */
    }
  } catch {
    pill.textContent = "server unreachable";
    pill.className = "pill bad";
    pill.dataset.state = "down";
    state.serverUp = false;
    setBanner("server", "Server unreachable — retrying every few seconds…", "error");
  }
}

// --- emergency stop --------------------------------------------------------------------------------------

async function estop() {
  const btn = $("#estop");
  btn.classList.add("fired");
  setTimeout(() => btn.classList.remove("fired"), 600);
  run.releaseTeleop();
  run.sendEstopOverControl();
  const targets = new Set();
  const cur = state.page === "run" ? run.currentRun() : null;
  if (cur && cur.rover) targets.add(cur.rover);
  else if (state.currentRover && state.page === "run") targets.add(state.currentRover);
  for (const r of state.rovers) if (r.active_run_id) targets.add(r.id);
  if (!targets.size) for (const r of state.rovers) targets.add(r.id);
  if (!targets.size) targets.add("sim");
  const results = await Promise.allSettled(
    Array.from(targets).map((id) => post(`/api/rovers/${encodeURIComponent(id)}/estop`, {})),
  );
  const names = Array.from(targets);
  const failed = results
    .map((r, i) => (r.status === "rejected" ? `${names[i]}: ${r.reason.detail || r.reason.message}` : null))
    .filter(Boolean);
  btn.dataset.last = failed.length ? "failed" : "sent";
  btn.dataset.count = String((Number(btn.dataset.count) || 0) + 1);
  if (failed.length) {
    toast(`E-STOP failed — ${failed.join("; ")}${auth.locked ? " (controls are locked: paste the token)" : ""}`, "error", 10000);
  } else {
    toast(`E-STOP sent to ${names.join(", ")}`, "ok");
  }
  pollHealth();
}

// --- keyboard shortcuts ------------------------------------------------------------------------------------

function initShortcuts() {
  window.addEventListener("keydown", (ev) => {
    if (ev.ctrlKey || ev.metaKey || ev.altKey) return;
    if (ev.code === "Escape") {
      ev.preventDefault();
      if (!ev.repeat) estop();
      return;
    }
    if (typingTarget(ev.target)) return;
    if (ev.code === "Space") {
      ev.preventDefault();
      if (!ev.repeat) estop();
      return;
    }
    if (state.page === "run" && run.keyDown(ev)) {
      ev.preventDefault();
      return;
    }
    if (ev.repeat) return;
    const nav = { Digit1: "#/missions", Digit2: "#/live", Digit3: "#/history" }[ev.code];
    if (nav) {
      ev.preventDefault();
      window.location.hash = nav;
    }
  });
  window.addEventListener("keyup", (ev) => {
    if (ev.code === "Space" && !typingTarget(ev.target)) ev.preventDefault();
    if (state.page === "run" && run.keyUp(ev)) ev.preventDefault();
  });
}

// --- router ------------------------------------------------------------------------------------------------

function parseRoute() {
  const h = (window.location.hash || "").replace(/^#\/?/, "");
  const parts = h.split(/[/?&]/).filter(Boolean);
  const [a, b] = parts;
  if (a === "runs" && b !== undefined && /^\d+$/.test(b)) return { page: "run", params: { id: Number(b) } };
  if (a === "live" || a === "runs") return { page: "run", params: { latest: true } };
  if (a === "label" && b && /^\d+$/.test(b)) return { page: "label", params: { id: Number(b) } };
  if (a === "datasets") return { page: "datasets", params: {} };
  if (a === "history") return { page: "history", params: b && /^\d+$/.test(b) ? { id: Number(b) } : {} };
  if (a === "compare") {
    const m = h.match(/[?&]runs=([^&]*)/);
    return { page: "compare", params: { runs: m ? m[1].replace(/%2C/gi, ",") : "" } };
  }
  if (a === "missions" && b === "new") return { page: "editor", params: {} };
  if (a === "missions" && b && /^\d+$/.test(b) && parts[2] === "edit") {
    return { page: "editor", params: { id: Number(b) } };
  }
  if (a === "missions" && b && /^\d+$/.test(b)) return { page: "missions", params: { id: Number(b) } };
  return { page: "missions", params: {} };
}

let routeSeq = 0;
async function route() {
  const seq = ++routeSeq;
  document.body.dataset.ready = "false";
  const { page, params } = parseRoute();
  if (state.page && state.page !== page) PAGES[state.page].hide();
  state.page = page;
  for (const [name, sel] of Object.entries(VIEWS)) $(sel).hidden = name !== page;
  for (const a of $$(".nav a")) {
    const r = a.dataset.route;
    const mine =
      r === page || (r === "live" && page === "run") || (r === "missions" && page === "editor") || (r === "history" && page === "compare") || (r === "history" && page === "label");
    a.classList.toggle("active", mine);
  }
  document.body.dataset.page = page;
  try {
    if (page === "run") {
      if (params.latest) await run.showLatest();
      else await run.show(params);
    } else {
      await PAGES[page].show(params);
    }
  } catch (err) {
    console.error(err);
    toast(`page error: ${err.message}`, "error");
  }
  if (seq === routeSeq) document.body.dataset.ready = "true";
}

// --- start -------------------------------------------------------------------------------------------------

async function start() {
  takeTokenFromUrl();
  onAuthChange(renderAuth);
  renderAuth();
  initTokenPanel();
  initShortcuts();
  $("#estop").addEventListener("click", () => estop());
  alerts.init({ estop, toast });
  missions.init(appCtx);
  editor.init(appCtx);
  run.init(appCtx);
  history.init(appCtx);
  label.init(appCtx);
  datasets.init(appCtx);
  compare.init(appCtx);
  window.addEventListener("hashchange", () => {
    // a link with #token=… opened in this tab: take the token, then route as usual
    if (/token=/.test(window.location.hash)) {
      takeTokenFromUrl();
      checkAuth();
    }
    route();
  });
  await loadConfig();
  missions.fillSelects();
  await checkAuth();
  await pollHealth();
  setInterval(pollHealth, 5000);
  await route();
}

start();
