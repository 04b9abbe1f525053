// The embedded Rerun web viewer of a run (GET /api/runs/{id}/viewer) in a panel: an iframe, a link to
// open it in a new tab and a close button. The live page and History both open it.

import { get } from "./api.js";
import { clear, el } from "./util.js";

export async function openViewer(runId, panel) {
  clear(panel);
  panel.hidden = false;
  panel.append(el("p", { class: "muted" }, "asking the server for the viewer…"));
  let url = null;
  try {
    const res = await get(`/api/runs/${runId}/viewer`);
    url = res && res.url;
  } catch (err) {
    clear(panel).append(el("p", { class: "error-text", dataset: { testid: "viewer-error" } }, `Rerun viewer: ${err.detail || err.message}`));
    return;
  }
  clear(panel);
  if (!url) {
    panel.append(el("p", { class: "error-text", dataset: { testid: "viewer-error" } }, "The server has no Rerun viewer for this run."));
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
    el("iframe", { src: url, title: `Rerun viewer, run ${runId}`, dataset: { testid: "viewer-frame" }, allow: "fullscreen" }),
  );
}
