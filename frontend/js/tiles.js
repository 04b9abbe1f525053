// The basemap tile URL the maps use: the one set in the token form (kept in localStorage), else the
// server's `tile_url` from GET /api/config; none when the form's checkbox turned tiles off.

export function localTileUrl(cfg) {
  let enabled = true;
  let override = "";
  try {
    override = localStorage.getItem("genie.tile_url") || "";
    enabled = localStorage.getItem("genie.tile_enabled") !== "false";
  } catch {
    /* ignore */
  }
  if (!enabled) return null;
  return override || cfg.tile_url || null;
}
