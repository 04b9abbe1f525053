// The embedded Rerun web viewer of a run (GET /api/runs/{id}/viewer) in a panel: an iframe, a link to
// open it in a new tab and a close button. The live page and History open it; the comparison opens
// several runs' recordings together (GET /api/runs/compare/viewer).

import { get } from "./api.js";
import { clear, el } from "./util.js";

export async function openViewer(runId, panel) {
  return openViewerAt(`/api/runs/${runId}/viewer`, panel, `Rerun viewer, run ${runId}`);
}

/** The viewer a `ViewerOut` route names (one run, or several runs' recordings together) in `panel`. */
export async function openViewerAt(path, panel, title) {
  clear(panel);
  panel.hidden = false;
  panel.append(el("p", { class: "muted" }, "asking the server for the viewer…"));
  let url = null;
  let reason = "";
  try {
    const res = await get(path);
    url = res && res.url;
    reason = (res && res.reason) || "";
  } catch (err) {
    clear(panel).append(el("p", { class: "error-text", dataset: { testid: "viewer-error" } }, `Rerun viewer: ${err.detail || err.message}`));
    return;
  }
  clear(panel);
  if (!url) {
    const why = reason ? `: ${reason}` : " for this run.";
    panel.append(el("p", { class: "error-text", dataset: { testid: "viewer-error" } }, `The server has no Rerun viewer${why}`));
    return;
  }
  panel.append(
    el(
      "p",
      { class: "row" },
      el("b", {}, "Rerun viewer"),
      el("a", { href: url, target: "_blank", rel: "noopener", dataset: { testid: "viewer-link" } }, "open in a new tab ↗"),
      el("button", { type: "button", class: "small secondary", onclick: () => ((panel.hidden = true), clear(panel)) }, "close"),
    ),
    el("iframe", { src: url, title, dataset: { testid: "viewer-frame" }, allow: "fullscreen" }),
  );
}
