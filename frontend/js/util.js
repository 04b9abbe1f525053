// Small DOM and formatting helpers shared by the pages.

export const $ = (sel, root = document) => root.querySelector(sel);
export const $$ = (sel, root = document) => Array.from(root.querySelectorAll(sel));

/** el("td", {class: "x", dataset: {id: 3}}, "text", childNode) */
export function el(tag, attrs = {}, ...children) {
  const node = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) {
    if (v === undefined || v === null || v === false) continue;
    if (k === "class") node.className = v;
    else if (k === "dataset") Object.assign(node.dataset, v);
    else if (k === "testid") node.dataset.testid = v;
    else if (k.startsWith("on") && typeof v === "function") node.addEventListener(k.slice(2), v);
    else if (k in node && typeof v !== "string") node[k] = v;
    else node.setAttribute(k, v === true ? "" : String(v));
  }
  for (const c of children.flat()) {
    if (c === undefined || c === null || c === false) continue;
    node.append(c instanceof Node ? c : document.createTextNode(String(c)));
  }
  return node;
}

export function clear(node) {
  while (node.firstChild) node.removeChild(node.firstChild);
  return node;
}

export function num(v, digits = 2, unit = "") {
  if (v === undefined || v === null || Number.isNaN(Number(v))) return "–";
  return `${Number(v).toFixed(digits)}${unit}`;
}

/** seconds -> "m:ss" (or "h:mm:ss") */
export function duration(s) {
  if (s === undefined || s === null || !Number.isFinite(Number(s))) return "–";
  const t = Math.max(0, Math.round(Number(s)));
  const h = Math.floor(t / 3600);
  const m = Math.floor((t % 3600) / 60);
  const sec = String(t % 60).padStart(2, "0");
  return h ? `${h}:${String(m).padStart(2, "0")}:${sec}` : `${m}:${sec}`;
}

export function when(iso) {
  if (!iso) return "–";
  const d = new Date(iso);
  if (Number.isNaN(d.getTime())) return String(iso);
  const today = new Date();
  const sameDay = d.toDateString() === today.toDateString();
  return sameDay ? d.toLocaleTimeString() : d.toLocaleString();
}

/** A compact "k=v k=v" summary of an event's data. */
export function summarize(data) {
  if (data === undefined || data === null) return "";
  if (typeof data !== "object") return String(data);
  return Object.entries(data)
    .filter(([, v]) => v !== null && v !== undefined && v !== "")
    .map(([k, v]) => {
      let s = typeof v === "number" ? (Number.isInteger(v) ? String(v) : v.toFixed(2)) : v;
      if (typeof s === "object") s = JSON.stringify(s);
      s = String(s);
      return `${k}=${s.length > 80 ? `${s.slice(0, 77)}…` : s}`;
    })
    .join(" ");
}

/** One line of an event log (live page and History), newest first by `data-event-id`. */
export function eventItem(ev) {
  const t = Number.isFinite(ev.t) ? duration(ev.t) : "";
  return el(
    "li",
    { class: `ev ev-${String(ev.kind).replace(/[^a-z0-9_-]/gi, "")}`, dataset: { testid: "event", kind: ev.kind, eventId: ev.id } },
    el("span", { class: "ev-t" }, t),
    el("span", { class: "ev-kind" }, ev.kind),
    el("span", { class: "ev-data" }, summarize(ev.data)),
  );
}

const ACTIVE = new Set(["starting", "running", "paused"]);
export const isActiveStatus = (status) => ACTIVE.has(status);

export function statusLabel(run) {
  if (!run) return "–";
  return run.reason ? `${run.status} (${run.reason})` : run.status;
}

export function setStatusPill(node, run) {
  node.textContent = statusLabel(run);
  node.dataset.status = run ? run.status : "";
  node.dataset.reason = run && run.reason ? run.reason : "";
}

let toastSeq = 0;
/** A short message in the corner; kind = "info" | "error" | "ok". */
export function toast(message, kind = "info", ms = 4000) {
  const box = document.getElementById("toasts");
  if (!box) return;
  const node = el("div", { class: `toast ${kind}`, dataset: { seq: ++toastSeq, testid: "toast" } }, message);
  box.append(node);
  while (box.children.length > 3) box.firstChild.remove();
  setTimeout(() => node.remove(), ms);
}

/** True while the user is typing in a text field (shortcuts stay out of the way). */
export function typingTarget(target) {
  if (!target || !(target instanceof Element)) return false;
  if (target.isContentEditable) return true;
  const tag = target.tagName;
  if (tag === "TEXTAREA" || tag === "SELECT") return true;
  if (tag !== "INPUT") return false;
  const type = (target.getAttribute("type") || "text").toLowerCase();
  return !["checkbox", "radio", "range", "button", "submit", "file"].includes(type);
}
