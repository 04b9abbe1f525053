// Missions: upload (drag-and-drop or picker, the server's validation error next to the file), list,
// checkpoint preview on the map, start a run.

import { ApiError, api, auth, config, downloadWithAuth, get, onAuthChange, post } from "../api.js";
import { EnuMap, missionCheckpoints } from "../map.js";
import { localTileUrl } from "../tiles.js";
import { $, clear, el, num, when } from "../util.js";

let map = null;
let missions = [];
let rovers = [];
let selectedId = null;
let visible = false;
let uploadSeq = 0;

function fmtBytes(n) {
  return n >= 1048576 ? `${(n / 1048576).toFixed(1)} MB` : n >= 1024 ? `${(n / 1024).toFixed(0)} kB` : `${n} B`;
}

export function init(app) {
  map = new EnuMap($("#mission-map"));
  const input = $("#upload-input");
  const drop = $("#upload-drop");
  input.addEventListener("change", () => {
    uploadFiles(Array.from(input.files || []));
    input.value = "";
  });
  drop.addEventListener("dragenter", (ev) => {
    ev.preventDefault();
    drop.classList.add("over");
  });
  drop.addEventListener("dragover", (ev) => {
    ev.preventDefault();
    if (ev.dataTransfer) ev.dataTransfer.dropEffect = "copy";
    drop.classList.add("over");
  });
  drop.addEventListener("dragleave", (ev) => {
    if (!drop.contains(ev.relatedTarget)) drop.classList.remove("over");
  });
  drop.addEventListener("drop", (ev) => {
    ev.preventDefault();
    drop.classList.remove("over");
    const files = Array.from((ev.dataTransfer && ev.dataTransfer.files) || []);
    if (files.length) uploadFiles(files);
  });
  drop.addEventListener("keydown", (ev) => {
    if (ev.key === "Enter") input.click();
  });
  // a file dropped outside the zone must not make the browser navigate away from the dashboard
  window.addEventListener("dragover", (ev) => ev.preventDefault());
  window.addEventListener("drop", (ev) => ev.preventDefault());

  $("#start-form").addEventListener("submit", (ev) => {
    ev.preventDefault();
    startRun(app);
  });
  $("#btn-delete-mission").addEventListener("click", deleteMission);
  $("#mission-file").addEventListener("click", (ev) => {
    const cfg = config();
    if (cfg.public_read === false && selectedId !== null) {
      ev.preventDefault();
      const m = missions.find((x) => x.id === selectedId);
      downloadWithAuth(`/api/missions/${selectedId}/file`, (m && m.filename) || `mission_${selectedId}`).catch((err) =>
        app.toast(`download failed: ${err.detail || err.message}`, "error"),
      );
    }
  });
  onAuthChange(() => updateControls());
}

export function fillSelects() {
  const cfg = config();
  const fill = (sel, values, pick) => {
    const node = $(sel);
    const prev = node.value;
    clear(node);
    for (const v of values) node.append(el("option", { value: v }, v));
    if (values.includes(prev)) node.value = prev;
    else if (values.includes(pick)) node.value = pick;
  };
  fill("#run-strategy", cfg.strategies || ["fusion"], "fusion");
  fill("#run-control", cfg.controls || ["continuous"], "continuous");
  fill("#run-perception", cfg.perceptions || ["classical"], cfg.perceptions ? cfg.perceptions[0] : "classical");
  if (cfg.formats && cfg.formats.length) $("#upload-formats").textContent = `formats: ${cfg.formats.join(", ")}`;
}

function fillRovers() {
  const node = $("#run-rover");
  const prev = node.value;
  clear(node);
  for (const r of rovers) {
    const busy = r.active_run_id ? ` — busy (run ${r.active_run_id})` : "";
    const off = r.connected === false ? " — not connected" : "";
    node.append(el("option", { value: r.id }, `${r.name || r.id} (${r.kind || r.id})${busy}${off}`));
  }
  if (!rovers.length) node.append(el("option", { value: "sim" }, "sim"));
  if (rovers.some((r) => r.id === prev)) node.value = prev;
}

export async function show(params) {
  visible = true;
  fillSelects();
  const want = params.id !== undefined ? Number(params.id) : null;
  await refresh();
  if (want !== null && Number.isFinite(want)) select(want);
  else if (selectedId === null && missions.length) select(missions[0].id, false);
  else select(selectedId, false);
  map.invalidate();
}

export function hide() {
  visible = false;
}

export async function refresh() {
  const [ms, rs] = await Promise.allSettled([get("/api/missions"), get("/api/rovers")]);
  if (ms.status === "fulfilled" && Array.isArray(ms.value)) missions = ms.value;
  if (rs.status === "fulfilled" && Array.isArray(rs.value)) rovers = rs.value;
  renderList();
  fillRovers();
  updateControls();
}

function renderList() {
  const body = clear($("#mission-rows"));
  for (const m of missions) {
    const row = el(
      "tr",
      {
        class: m.id === selectedId ? "selected" : "",
        tabindex: "0",
        dataset: { testid: "mission-row", missionId: m.id },
        onclick: () => {
          window.location.hash = `#/missions/${m.id}`;
        },
        onkeydown: (ev) => {
          if (ev.key === "Enter") window.location.hash = `#/missions/${m.id}`;
        },
      },
      el("td", {}, el("b", {}, m.name), m.description ? el("div", { class: "muted small" }, m.description) : null),
      el("td", {}, m.format || "–"),
      el("td", {}, (m.checkpoints || []).length),
      el("td", {}, m.points ?? "–"),
      el("td", {}, m.runs ?? 0),
      el("td", { class: "small" }, when(m.created_at)),
    );
    body.append(row);
  }
  $("#mission-empty").hidden = missions.length > 0;
}

function select(id, scroll = true) {
  const m = missions.find((x) => x.id === id);
  selectedId = m ? m.id : null;
  for (const row of document.querySelectorAll("#mission-rows tr")) {
    row.classList.toggle("selected", Number(row.dataset.missionId) === selectedId);
    if (scroll && Number(row.dataset.missionId) === selectedId) row.scrollIntoView({ block: "nearest" });
  }
  const title = $("#mission-title");
  const meta = $("#mission-meta");
  const list = clear($("#mission-cps"));
  const file = $("#mission-file");
  const edit = $("#mission-edit");
  edit.hidden = !m;
  $("#btn-delete-mission").hidden = !m;
  $("#start-error").textContent = "";
  if (!m) {
    title.textContent = "Mission preview";
    meta.textContent = missions.length ? "Select a mission to preview its checkpoints." : "Upload a mission to begin.";
    file.hidden = true;
    map.set({ checkpoints: [], origin: null, trajectory: [], robot: null });
    map.fit();
    updateControls();
    return;
  }
  title.textContent = m.name;
  const parts = [
    `${(m.checkpoints || []).length} checkpoints`,
    `${m.points} pt${m.points === 1 ? "" : "s"}`,
    `radius ${num(m.radius_m, 0, " m")}`,
    `rules ${m.rules}`,
    m.time_limit_s ? `limit ${Math.round(m.time_limit_s / 60)} min` : null,
    m.scenario ? `scenario ${m.scenario}` : null,
    `${m.filename} (${m.format})`,
  ];
  meta.textContent = parts.filter(Boolean).join(" · ");
  (m.checkpoints || []).forEach((cp, i) => {
    const enu = (m.checkpoints_enu || [])[i];
    list.append(
      el(
        "li",
        { dataset: { testid: "mission-cp" } },
        el("b", {}, cp.name || `CP${cp.sequence}`),
        ` ${num(cp.lat, 6)}, ${num(cp.lon, 6)}`,
        enu ? el("span", { class: "muted" }, ` · E ${num(enu[0], 0)} m, N ${num(enu[1], 0)} m`) : null,
      ),
    );
  });
  file.hidden = false;
  edit.href = `#/missions/${m.id}/edit`;
  file.href = `/api/missions/${m.id}/file`;
  file.setAttribute("download", m.filename || "");
  const cfg = config();
  map.setTileUrl(localTileUrl(cfg));
  map.set({ checkpoints: missionCheckpoints(m), origin: m.origin, trajectory: [], robot: null, gps: [], path: null });
  requestAnimationFrame(() => map.fit());
  updateControls();
}

export function applyTiles() {
  if (map) map.setTileUrl(localTileUrl(config()));
}

function updateControls() {
  const btn = $("#btn-start-run");
  btn.disabled = auth.locked || selectedId === null;
  btn.title = auth.locked ? "locked: needs a valid token" : selectedId === null ? "select a mission" : "start a run";
  $("#btn-delete-mission").disabled = auth.locked;
  $("#upload-input").disabled = auth.locked;
  $("#upload-drop").classList.toggle("locked", auth.locked);
}

async function uploadFiles(files) {
  const list = $("#upload-list");
  let lastOk = null;
  const limit = config().max_upload_bytes;
  for (const f of files) {
    const id = ++uploadSeq;
    const status = el("span", { class: "upload-status", dataset: { testid: "upload-status" } }, "uploading…");
    const error = el("span", { class: "upload-error", dataset: { testid: "upload-error" }, role: "alert" });
    const item = el(
      "li",
      { class: "upload-item pending", dataset: { testid: "upload-item", file: f.name, seq: id } },
      el("span", { class: "upload-name", dataset: { testid: "upload-name" } }, f.name),
      el("span", { class: "muted small" }, fmtBytes(f.size)),
      status,
      error,
    );
    list.prepend(item);
    while (list.children.length > 12) list.lastChild.remove();
    const fail = (msg) => {
      item.classList.remove("pending");
      item.classList.add("error");
      item.dataset.state = "error";
      status.textContent = "rejected";
      error.textContent = msg;
    };
    if (auth.locked) {
      fail("not uploaded: controls are locked (paste a valid token)");
      continue;
    }
    if (limit && f.size > limit) {
      fail(`${f.name}: the file is ${fmtBytes(f.size)}, the server accepts at most ${fmtBytes(limit)}`);
      continue;
    }
    const form = new FormData();
    form.append("file", f, f.name);
    try {
      const m = await api("POST", "/api/missions", form, { timeoutMs: 60000 });
      item.classList.remove("pending");
      item.classList.add("ok");
      item.dataset.state = "ok";
      status.textContent = `added: “${m.name}”, ${(m.checkpoints || []).length} checkpoints`;
      lastOk = m;
    } catch (err) {
      const detail = err instanceof ApiError ? err.detail : String(err);
      fail(err.status === 413 ? `${detail || "the file is too large"} (HTTP 413)` : detail);
    }
  }
  if (lastOk) {
    // the router shows the new mission (refreshing the list)
    if (window.location.hash === `#/missions/${lastOk.id}`) await show({ id: lastOk.id });
    else window.location.hash = `#/missions/${lastOk.id}`;
  }
}

async function startRun(app) {
  const errBox = $("#start-error");
  errBox.textContent = "";
  if (selectedId === null) return;
  const body = {
    mission_id: selectedId,
    rover: $("#run-rover").value || "sim",
    strategy: $("#run-strategy").value,
    control: $("#run-control").value,
    perception: $("#run-perception").value,
  };
  const btn = $("#btn-start-run");
  btn.disabled = true;
  btn.textContent = "Starting…";
  try {
    const run = await post("/api/runs", body);
    app.toast(`run ${run.id} started on ${run.rover}`, "ok");
    window.location.hash = `#/runs/${run.id}`;
  } catch (err) {
    let msg = err.detail || err.message;
    if (err.status === 409) {
      const r = rovers.find((x) => x.id === body.rover);
      if (r && r.active_run_id) {
        errBox.append(`${msg} `, el("a", { href: `#/runs/${r.active_run_id}` }, `open run ${r.active_run_id}`));
        msg = null;
      }
    }
    if (msg) errBox.textContent = msg;
    refresh();
  } finally {
    btn.textContent = "Start run";
    updateControls();
  }
}

async function deleteMission() {
  if (selectedId === null) return;
  const m = missions.find((x) => x.id === selectedId);
  if (!window.confirm(`Delete mission “${m ? m.name : selectedId}”?`)) return;
  try {
    await api("DELETE", `/api/missions/${selectedId}`);
    selectedId = null;
    window.location.hash = "#/missions";
    await refresh();
    select(missions.length ? missions[0].id : null);
  } catch (err) {
    $("#start-error").textContent = err.detail || err.message;
  }
}

export function getRovers() {
  return rovers;
}

export function setRovers(list) {
  rovers = list;
  if (visible) fillRovers();
}
