// Mission editor (#/missions/new, #/missions/{id}/edit): draw a mission on the map — click to add a
// checkpoint, drag one to move it, reorder / delete / rename / set its radius in the list — with the
// mission's name and rules, then save it (POST /api/missions/new, PUT /api/missions/{id}), export it in the
// five formats (GET /api/missions/{id}/export?format=), or start from the checkpoints a rover's SDK
// reports (POST /api/missions/import-rover). The server checks everything the file readers check; its
// error is shown as it is.

import { ApiError, api, auth, config, downloadWithAuth, get, onAuthChange } from "../api.js";
import { EnuMap, enuToLatLon, latLonToEnu } from "../map.js";
import { localTileUrl } from "../tiles.js";
import { $, clear, el } from "../util.js";

const FORMATS = [
  ["yaml", "YAML", ".yaml"],
  ["gpx", "GPX", ".gpx"],
  ["qgc-plan", "QGC .plan", ".plan"],
  ["csv", "CSV", ".csv"],
  ["sdk-json", "SDK JSON", ".json"],
];
const HIT_PX = 12; // a press this close to a checkpoint grabs it
const DIGITS = 8; // degrees kept for a placed checkpoint: ~1 mm

let app = null;
let map = null;
let root = null;
let state = null; // {id, name, description, radius_m, points, rules, time_limit_s, scenario, cps, origin}
let selected = null;
let dirty = false;
let dragging = null;

function blank(origin) {
  return {
    id: null,
    name: "",
    description: "",
    radius_m: 15,
    points: 1,
    rules: "erc",
    time_limit_s: null,
    scenario: null,
    cps: [],
    origin,
  };
}

function fromMission(m) {
  return {
    id: m.id,
    name: m.name,
    description: m.description || "",
    radius_m: m.radius_m,
    points: m.points,
    rules: m.rules,
    time_limit_s: m.time_limit_s,
    scenario: m.scenario,
    cps: (m.checkpoints || []).map((c) => ({
      lat: c.lat,
      lon: c.lon,
      name: c.name || "",
      radius_m: c.radius_m ?? null,
    })),
    origin: m.origin || (m.checkpoints && m.checkpoints[0]) || { lat: 0, lon: 0 },
  };
}

/** The file name the server gives an export (missions.writers.export_filename). */
function exportName(name, ext) {
  const stem = (name || "")
    .normalize("NFKD")
    .replace(/[^\x20-\x7e]/g, "")
    .replace(/[^A-Za-z0-9]+/g, "_")
    .replace(/^_+|_+$/g, "")
    .toLowerCase()
    .slice(0, 80);
  return (stem || "mission") + ext;
}

const round = (v) => Number(v.toFixed(DIGITS));

function field(label, node) {
  return el("label", {}, label, node);
}

/** An input whose id is also its test id. */
function input(id, attrs = {}) {
  return el("input", { id, testid: id, ...attrs });
}

function smallButton(text, title, testid, onclick, extra = "") {
  return el("button", { type: "button", class: `secondary small ${extra}`.trim(), title, testid, onclick }, text);
}

export function init(appCtx) {
  app = appCtx;
  root = $("#view-editor");
  const canvas = el("canvas", { id: "editor-map", class: "map", testid: "editor-map" });
  const rover = el("select", { id: "editor-rover", testid: "editor-rover" });
  root.append(
    el(
      "div",
      { class: "grid missions-grid" },
      el(
        "div",
        { class: "panel" },
        el("h2", { id: "editor-title", testid: "editor-title" }, "New mission"),
        el(
          "p",
          { class: "muted small" },
          "Click the map to add a checkpoint, drag a checkpoint to move it; drag the empty map to pan, wheel to zoom.",
        ),
        el("div", { class: "map-wrap" }, canvas),
        el(
          "div",
          { class: "row editor-centre" },
          field("Centre latitude", input("editor-centre-lat", { type: "number", step: "any" })),
          field("longitude", input("editor-centre-lon", { type: "number", step: "any" })),
          el("button", { type: "button", class: "secondary", id: "editor-centre-go", onclick: centreOn }, "Go"),
          el("button", { type: "button", class: "secondary", id: "editor-fit", onclick: () => map.fit() }, "Fit"),
        ),
      ),
      el(
        "div",
        { class: "panel" },
        el(
          "form",
          {
            id: "editor-form",
            testid: "editor-form",
            onsubmit: (ev) => {
              ev.preventDefault();
              save(false);
            },
          },
          el(
            "div",
            { class: "fields" },
            field("Name", el("input", { id: "editor-name", testid: "editor-name", maxlength: "200", required: true })),
            field("Rules", el("input", { id: "editor-rules", testid: "editor-rules", maxlength: "64" })),
            field(
              "Default radius (m)",
              el("input", { id: "editor-radius", testid: "editor-radius", type: "number", step: "any", min: "0" }),
            ),
            field("Points", input("editor-points", { type: "number", min: "1", max: "10" })),
            field(
              "Time limit (s)",
              input("editor-limit", { type: "number", step: "any", placeholder: "from the rules" }),
            ),
          ),
          field("Description", input("editor-description", { maxlength: "2000" })),
          el("h3", {}, "Checkpoints ", el("span", { class: "muted small", id: "editor-count" })),
          el(
            "div",
            { class: "table-wrap" },
            el(
              "table",
              { class: "list editor-cps", testid: "editor-cps" },
              el(
                "thead",
                {},
                el("tr", {}, ...["#", "Name", "Latitude", "Longitude", "Radius (m)", ""].map((h) => el("th", {}, h))),
              ),
              el("tbody", { id: "editor-rows" }),
            ),
          ),
          el("p", { class: "muted empty", id: "editor-empty" }, "No checkpoints yet: click the map."),
          el(
            "div",
            { class: "row" },
            el("button", { type: "submit", id: "editor-save", testid: "editor-save", "data-requires-auth": "" }, "Save"),
            el(
              "button",
              {
                type: "button",
                class: "secondary",
                id: "editor-save-new",
                testid: "editor-save-new",
                "data-requires-auth": "",
                onclick: () => save(true),
              },
              "Save as new",
            ),
            el("a", { class: "button secondary", id: "editor-back", href: "#/missions" }, "Back to missions"),
          ),
          el("p", { class: "muted small", id: "editor-state", testid: "editor-state" }),
          el("p", { class: "error-text", id: "editor-error", testid: "editor-error", role: "alert" }),
          el("h3", {}, "Export"),
          el(
            "div",
            { class: "row", id: "editor-exports" },
            ...FORMATS.map(([fmt, label, ext]) =>
              el(
                "button",
                {
                  type: "button",
                  class: "secondary",
                  testid: `editor-export-${fmt}`,
                  dataset: { format: fmt },
                  onclick: () => exportAs(fmt, ext),
                },
                label,
              ),
            ),
          ),
          el("h3", {}, "Import from rover"),
          el(
            "div",
            { class: "row" },
            rover,
            el(
              "button",
              {
                type: "button",
                class: "secondary",
                id: "editor-import",
                testid: "editor-import",
                "data-requires-auth": "",
                onclick: importFromRover,
              },
              "Import checkpoints",
            ),
          ),
          el(
            "p",
            { class: "muted small" },
            "Makes a new mission of the checkpoints the rover's SDK lists (GET /checkpoints-list; " +
              "an SDK lists them once its mission is started).",
          ),
        ),
      ),
    ),
  );
  map = new EnuMap(canvas, { edit: { down, move, up, click } });
  for (const [id, key, parse] of [
    ["#editor-name", "name", String],
    ["#editor-rules", "rules", String],
    ["#editor-description", "description", String],
    ["#editor-radius", "radius_m", Number],
    ["#editor-points", "points", Number],
    ["#editor-limit", "time_limit_s", (v) => (v === "" ? null : Number(v))],
  ]) {
    $(id).addEventListener("input", (ev) => {
      state[key] = parse(ev.target.value);
      if (key === "radius_m") draw();
      touch();
    });
  }
  onAuthChange(() => updateControls());
}

export async function show(params) {
  $("#editor-error").textContent = "";
  dirty = false;
  selected = null;
  map.setTileUrl(localTileUrl(config()));
  const fresh = params.id === undefined;
  const [rovers, list] = await Promise.allSettled([get("/api/rovers"), fresh ? get("/api/missions") : null]);
  fillRovers(rovers.status === "fulfilled" ? rovers.value : []);
  if (params.id !== undefined) {
    try {
      state = fromMission(await get(`/api/missions/${params.id}`));
    } catch (err) {
      state = blank({ lat: 0, lon: 0 });
      $("#editor-error").textContent = err.detail || err.message;
    }
  } else {
    // a new mission starts where the newest mission is (the simulator's world, usually)
    const ms = list.status === "fulfilled" && Array.isArray(list.value) ? list.value : [];
    state = blank(ms.length ? ms[0].origin : { lat: 0, lon: 0 });
  }
  fillForm();
  render();
  requestAnimationFrame(() => (state.cps.length ? map.fit() : centreAt(state.origin)));
}

export function hide() {
  dragging = null;
}

function fillRovers(rovers) {
  const node = clear($("#editor-rover"));
  for (const r of Array.isArray(rovers) ? rovers : []) {
    node.append(el("option", { value: r.id }, `${r.name || r.id} (${r.id})`));
  }
  if (!node.options.length) node.append(el("option", { value: "sim" }, "sim"));
}

function fillForm() {
  $("#editor-title").textContent = state.id === null ? "New mission" : `Edit mission ${state.id}`;
  $("#editor-name").value = state.name;
  $("#editor-rules").value = state.rules;
  $("#editor-description").value = state.description;
  $("#editor-radius").value = state.radius_m;
  $("#editor-points").value = state.points;
  $("#editor-limit").value = state.time_limit_s ?? "";
  $("#editor-centre-lat").value = round(state.origin.lat);
  $("#editor-centre-lon").value = round(state.origin.lon);
}

function centreAt(origin) {
  map.center = latLonToEnu(state.origin, origin.lat, origin.lon);
  map.scale = 2;
  map.invalidate();
}

function centreOn() {
  const lat = Number($("#editor-centre-lat").value);
  const lon = Number($("#editor-centre-lon").value);
  if (!Number.isFinite(lat) || !Number.isFinite(lon) || Math.abs(lat) > 90 || Math.abs(lon) > 180) {
    $("#editor-error").textContent = "centre: latitude must be in [-90, 90] and longitude in [-180, 180]";
    return;
  }
  if (!state.cps.length) state.origin = { lat, lon }; // nothing placed yet: the map frame moves with it
  centreAt({ lat, lon });
}

// --- the map's edit handler -------------------------------------------------------------------------

function hit([e, n]) {
  const [x, y] = map.toPx(e, n);
  let best = null;
  let bestD = HIT_PX;
  state.cps.forEach((cp, i) => {
    const [cx, cy] = map.toPx(...latLonToEnu(state.origin, cp.lat, cp.lon));
    const d = Math.hypot(cx - x, cy - y);
    if (d <= bestD) {
      best = i;
      bestD = d;
    }
  });
  return best;
}

function down(at) {
  const i = hit(at);
  if (i === null) return false;
  selected = i;
  dragging = i;
  render();
  return true;
}

function move([e, n]) {
  if (dragging === null) return;
  const [lat, lon] = enuToLatLon(state.origin, e, n);
  Object.assign(state.cps[dragging], { lat: round(lat), lon: round(lon) });
  touch();
  draw();
  updateRow(dragging);
}

function up() {
  dragging = null;
  render();
}

function click([e, n]) {
  const [lat, lon] = enuToLatLon(state.origin, e, n);
  state.cps.push({ lat: round(lat), lon: round(lon), name: `CP${state.cps.length + 1}`, radius_m: null });
  selected = state.cps.length - 1;
  touch();
  render();
}

// --- the list ---------------------------------------------------------------------------------------

function moveCp(i, by) {
  const j = i + by;
  if (j < 0 || j >= state.cps.length) return;
  [state.cps[i], state.cps[j]] = [state.cps[j], state.cps[i]];
  selected = j;
  touch();
  render();
}

function deleteCp(i) {
  state.cps.splice(i, 1);
  selected = state.cps.length ? Math.min(i, state.cps.length - 1) : null;
  touch();
  render();
}

function cpInput(i, key, attrs) {
  const cp = state.cps[i];
  const value = key === "radius_m" ? (cp.radius_m ?? "") : cp[key];
  return el("input", {
    ...attrs,
    value: String(value),
    dataset: { testid: `cp-${key}`, key },
    onfocus: () => {
      if (selected !== i) {
        selected = i;
        draw();
        markSelected();
      }
    },
    oninput: (ev) => {
      const v = ev.target.value;
      if (key === "name") cp.name = v;
      else if (key === "radius_m") cp.radius_m = v === "" ? null : Number(v);
      else if (v !== "" && Number.isFinite(Number(v))) cp[key] = Number(v);
      touch();
      draw();
    },
  });
}

function render() {
  const body = clear($("#editor-rows"));
  state.cps.forEach((_cp, i) => {
    body.append(
      el(
        "tr",
        { class: i === selected ? "selected" : "", dataset: { testid: "editor-cp", index: i } },
        el("td", {}, String(i + 1)),
        el("td", {}, cpInput(i, "name", { maxlength: "200", size: "10" })),
        el("td", {}, cpInput(i, "lat", { type: "number", step: "any", class: "coord" })),
        el("td", {}, cpInput(i, "lon", { type: "number", step: "any", class: "coord" })),
        el("td", {}, cpInput(i, "radius_m", { type: "number", step: "any", class: "radius", placeholder: "default" })),
        el(
          "td",
          { class: "cp-actions" },
          smallButton("↑", "earlier", "cp-up", () => moveCp(i, -1)),
          smallButton("↓", "later", "cp-down", () => moveCp(i, 1)),
          smallButton("✕", "delete", "cp-delete", () => deleteCp(i), "danger"),
        ),
      ),
    );
  });
  $("#editor-empty").hidden = state.cps.length > 0;
  $("#editor-count").textContent = `(${state.cps.length})`;
  draw();
  updateControls();
}

function markSelected() {
  for (const row of document.querySelectorAll("#editor-rows tr")) {
    row.classList.toggle("selected", Number(row.dataset.index) === selected);
  }
}

function updateRow(i) {
  const row = document.querySelector(`#editor-rows tr[data-index="${i}"]`);
  if (!row) return;
  for (const key of ["lat", "lon"]) {
    const input = row.querySelector(`input[data-key="${key}"]`);
    if (input && document.activeElement !== input) input.value = String(state.cps[i][key]);
  }
}

function draw() {
  map.set({
    origin: state.origin,
    checkpoints: state.cps.map((cp, i) => {
      const [e, n] = latLonToEnu(state.origin, cp.lat, cp.lon);
      const label = `${i + 1}. ${cp.name || `CP${i + 1}`}`;
      return { e, n, r: cp.radius_m ?? state.radius_m ?? 0, name: label, target: i === selected };
    }),
    trajectory: [],
    robot: null,
    gps: [],
    path: null,
    route: null,
  });
}

function touch() {
  dirty = true;
  updateControls();
}

function updateControls() {
  if (!state) return;
  const locked = auth.locked;
  const lockNote = locked ? "locked: needs a valid token" : "";
  $("#editor-save").disabled = locked || !state.cps.length;
  $("#editor-save").textContent = state.id === null ? "Save" : "Save changes";
  $("#editor-save-new").hidden = state.id === null;
  $("#editor-save-new").disabled = locked || !state.cps.length;
  $("#editor-import").disabled = locked;
  for (const b of document.querySelectorAll("#editor-exports button")) {
    b.disabled = state.id === null || dirty;
    if (state.id === null) b.title = "save the mission first";
    else b.title = dirty ? "save the changes first" : `download as ${b.textContent}`;
  }
  let note = state.id === null ? "Not saved yet." : `Mission ${state.id}: saved.`;
  if (state.id !== null && dirty) note = `Mission ${state.id}: unsaved changes.`;
  $("#editor-state").textContent = lockNote || note;
}

// --- server -----------------------------------------------------------------------------------------

function body() {
  return {
    name: state.name,
    description: state.description,
    radius_m: state.radius_m,
    points: state.points,
    rules: state.rules,
    time_limit_s: state.time_limit_s,
    scenario: state.scenario,
    checkpoints: state.cps.map((cp) => ({
      lat: cp.lat,
      lon: cp.lon,
      name: cp.name,
      radius_m: cp.radius_m === null || cp.radius_m === undefined ? null : cp.radius_m,
    })),
  };
}

async function save(asNew) {
  const errBox = $("#editor-error");
  errBox.textContent = "";
  const creating = asNew || state.id === null;
  try {
    const m = creating
      ? await api("POST", "/api/missions/new", body())
      : await api("PUT", `/api/missions/${state.id}`, body());
    const keepOrigin = state.origin;
    state = fromMission(m);
    state.origin = keepOrigin; // the view stays where it is
    dirty = false;
    app.toast(`mission ${m.id} saved: “${m.name}”, ${m.checkpoints.length} checkpoints`, "ok");
    if (creating) window.location.hash = `#/missions/${m.id}/edit`;
    else {
      fillForm();
      render();
    }
  } catch (err) {
    errBox.textContent = err instanceof ApiError ? err.detail : String(err);
  }
}

async function exportAs(fmt, ext) {
  if (state.id === null) return;
  try {
    await downloadWithAuth(`/api/missions/${state.id}/export?format=${fmt}`, exportName(state.name, ext));
  } catch (err) {
    $("#editor-error").textContent = `export failed: ${err.detail || err.message}`;
  }
}

async function importFromRover() {
  const errBox = $("#editor-error");
  errBox.textContent = "";
  const btn = $("#editor-import");
  btn.disabled = true;
  try {
    const rover = $("#editor-rover").value || "sim";
    const m = await api("POST", "/api/missions/import-rover", { rover }, { timeoutMs: 30000 });
    app.toast(`imported ${m.checkpoints.length} checkpoints as mission ${m.id}`, "ok");
    window.location.hash = `#/missions/${m.id}/edit`;
  } catch (err) {
    errBox.textContent = err instanceof ApiError ? err.detail : String(err);
  } finally {
    updateControls();
  }
}
