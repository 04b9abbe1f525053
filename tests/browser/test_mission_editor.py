"""The mission editor (``#/missions/new``) in Debian's Chromium against a real ``genie serve``: draw a mission
on the map (click to add, drag to move, rename, radius per checkpoint, reorder, delete), save it, export it in
all five formats from the page, upload each file through the missions page's picker and get the same
checkpoints back; then import the simulator's checkpoints as a new mission. The editor's screenshot is
written to docs/images/mission_editor.png."""

from __future__ import annotations

import httpx
import pytest

from tests.browser.conftest import REPO, Server, screenshot
from tests.browser.test_dashboard import get_json, open_dashboard, tid

pytestmark = [pytest.mark.browser, pytest.mark.slow]

#: the campus loop's first corner: the simulator's world
CENTRE = (51.49845403, -0.17424602)
#: what each format carries back (besides latitude, longitude and order)
CARRIES = {
    "yaml": {"names", "radii", "mission_name"},
    "gpx": {"names", "radii", "mission_name"},
    "qgc-plan": {"radii"},
    "csv": {"names", "radii"},
    "sdk-json": {"names"},
}
EXT = {"yaml": ".yaml", "gpx": ".gpx", "qgc-plan": ".plan", "csv": ".csv", "sdk-json": ".json"}


def rows(page) -> list[dict]:
    """The editor's checkpoint list as the page shows it."""
    return page.eval_on_selector_all(
        "[data-testid=editor-cp]",
        """trs => trs.map(tr => {
             const v = k => tr.querySelector(`input[data-key=${k}]`).value;
             return {name: v('name'), lat: Number(v('lat')), lon: Number(v('lon')),
                     radius_m: v('radius_m') === '' ? null : Number(v('radius_m'))};
           })""",
    )


def test_draw_save_export_reimport(page, server: Server, tmp_path) -> None:
    open_dashboard(page, server, "#/missions/new")
    page.wait_for_selector(tid("view-editor"))
    assert page.text_content(tid("editor-title")) == "New mission"
    # nothing to export before the mission is saved
    assert page.is_disabled(tid("editor-export-gpx"))

    page.fill(tid("editor-centre-lat"), str(CENTRE[0]))
    page.fill(tid("editor-centre-lon"), str(CENTRE[1]))
    page.click("#editor-centre-go")
    box = page.locator(tid("editor-map")).bounding_box()
    assert box and box["width"] > 300 and box["height"] > 300
    cx, cy = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    # -- four clicks: four checkpoints (2 px per metre: 100 px = 50 m)
    clicks = [(cx, cy), (cx + 120, cy), (cx + 120, cy - 100), (cx - 60, cy - 120)]
    for x, y in clicks:
        page.mouse.click(x, y)
    page.wait_for_function("document.querySelectorAll('[data-testid=editor-cp]').length === 4")
    placed = rows(page)
    assert [r["name"] for r in placed] == ["CP1", "CP2", "CP3", "CP4"]
    assert placed[0]["lat"] == pytest.approx(CENTRE[0], abs=2e-5) and placed[0]["lon"] == pytest.approx(
        CENTRE[1], abs=3e-5
    )
    assert placed[1]["lon"] > placed[0]["lon"] and placed[2]["lat"] > placed[1]["lat"]  # east, then north

    # -- drag the second checkpoint 60 px south: it moves, nothing is added
    page.mouse.move(*clicks[1])
    page.mouse.down()
    page.mouse.move(clicks[1][0], clicks[1][1] + 30, steps=4)
    page.mouse.move(clicks[1][0], clicks[1][1] + 60, steps=4)
    page.mouse.up()
    moved = rows(page)
    assert len(moved) == 4
    assert moved[1]["lat"] < placed[1]["lat"] - 1e-4 and moved[1]["lon"] == pytest.approx(placed[1]["lon"], abs=1e-6)
    assert moved[0] == placed[0] and moved[2] == placed[2]

    # -- names, radii, reorder, delete, mission fields
    cps = page.locator(tid("editor-cp"))
    cps.nth(0).locator("input[data-key=radius_m]").fill("5")
    cps.nth(1).locator("input[data-key=name]").fill('Gate, "B" <2> & ü')
    cps.nth(2).locator("input[data-key=radius_m]").fill("9.5")
    cps.nth(3).locator(tid("cp-delete")).click()
    cps.nth(1).locator(tid("cp-down")).click()  # gate after CP3
    page.fill(tid("editor-name"), "Drawn campus")
    page.fill(tid("editor-radius"), "7")
    page.fill(tid("editor-description"), "three corners, drawn")
    want = rows(page)
    assert [r["name"] for r in want] == ["CP1", "CP3", 'Gate, "B" <2> & ü']
    assert [r["radius_m"] for r in want] == [5.0, 9.5, None]

    # -- save: the server has exactly what the page shows
    page.click(tid("editor-save"))
    page.wait_for_function("/^#\\/missions\\/\\d+\\/edit$/.test(location.hash)")
    page.wait_for_selector(tid("editor-state") + ":has-text('saved.')")
    mission_id = int(page.evaluate("location.hash").split("/")[2])
    m = get_json(server, f"/api/missions/{mission_id}")
    assert m["name"] == "Drawn campus" and m["radius_m"] == 7.0 and m["description"] == "three corners, drawn"
    got = [{"name": c["name"], "lat": c["lat"], "lon": c["lon"], "radius_m": c["radius_m"]} for c in m["checkpoints"]]
    assert got == want
    assert rows(page) == want  # reloaded from the server
    page.wait_for_timeout(300)  # the map's redraw after the reload
    shot = screenshot(page, "mission_editor")
    docs = REPO / "docs" / "images" / "mission_editor.png"
    page.screenshot(path=str(docs))
    assert shot.stat().st_size > 10_000 and docs.stat().st_size > 10_000

    # -- export in all five formats from the page; each file, uploaded through the picker, reads back the same
    files = {}
    for fmt in CARRIES:
        assert page.is_enabled(tid(f"editor-export-{fmt}"))
        with page.expect_download() as dl:
            page.click(tid(f"editor-export-{fmt}"))
        d = dl.value
        assert d.suggested_filename == "drawn_campus" + EXT[fmt]
        path = tmp_path / d.suggested_filename
        d.save_as(str(path))
        files[fmt] = path
    open_dashboard(page, server, "#/missions")
    for fmt, path in files.items():
        before = {x["id"] for x in get_json(server, "/api/missions")}
        page.set_input_files(tid("upload-input"), str(path))
        item = page.locator(tid("upload-item")).first
        page.wait_for_function(
            "(f) => { const i = document.querySelector('[data-testid=upload-item]');"
            " return i && i.dataset.file === f && i.dataset.state === 'ok'; }",
            arg=path.name,
        )
        assert "3 checkpoints" in item.text_content()
        new = [x for x in get_json(server, "/api/missions") if x["id"] not in before]
        assert len(new) == 1, new
        back = new[0]
        assert back["format"] == fmt
        assert [(c["lat"], c["lon"]) for c in back["checkpoints"]] == [(c["lat"], c["lon"]) for c in want], fmt
        radii = [c["radius_m"] if c["radius_m"] is not None else back["radius_m"] for c in back["checkpoints"]]
        want_radii = [c["radius_m"] if c["radius_m"] is not None else 7.0 for c in want]
        assert radii == (want_radii if "radii" in CARRIES[fmt] else [15.0, 15.0, 15.0]), fmt
        if "names" in CARRIES[fmt]:
            assert [c["name"] for c in back["checkpoints"]] == [c["name"] for c in want], fmt
        assert back["name"] == ("Drawn campus" if "mission_name" in CARRIES[fmt] else "drawn_campus"), fmt
    page.wait_for_selector(tid("mission-edit"))

    # -- import the simulator's checkpoints as a new mission, opened in the editor
    sim = next(r for r in get_json(server, "/api/rovers") if r["id"] == "sim")
    assert sim["url"], sim
    assert httpx.post(f"{sim['url']}/start-mission", timeout=30).status_code == 200
    listed = httpx.get(f"{sim['url']}/checkpoints-list", timeout=30).json()["checkpoints_list"]
    open_dashboard(page, server, f"#/missions/{mission_id}/edit")
    page.select_option(tid("editor-rover"), "sim")
    page.click(tid("editor-import"))
    page.wait_for_function(f"location.hash !== '#/missions/{mission_id}/edit' && /\\/edit$/.test(location.hash)")
    page.wait_for_function(f"document.querySelectorAll('[data-testid=editor-cp]').length === {len(listed)}")
    imported = rows(page)
    for r, item in zip(imported, listed, strict=True):
        assert r["lat"] == pytest.approx(float(item["latitude"]), abs=1e-8)
        assert r["lon"] == pytest.approx(float(item["longitude"]), abs=1e-8)
    assert not page.js_errors, page.js_errors


def test_editor_shows_the_servers_error_and_locks_without_a_token(browser, server: Server) -> None:
    page = browser.pages[0] if browser.pages else browser.new_page()
    errors: list[str] = []
    page.on("pageerror", lambda exc: errors.append(str(exc)))
    open_dashboard(page, server, "#/missions/new")
    page.fill(tid("editor-centre-lat"), str(CENTRE[0]))
    page.fill(tid("editor-centre-lon"), str(CENTRE[1]))
    page.click("#editor-centre-go")
    box = page.locator(tid("editor-map")).bounding_box()
    page.mouse.click(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
    page.wait_for_selector(tid("editor-cp"))
    before = len(get_json(server, "/api/missions"))
    # a radius the readers refuse: the server's message, naming the checkpoint, and nothing stored
    page.locator(tid("editor-cp")).first.locator("input[data-key=radius_m]").fill("900")
    page.fill(tid("editor-name"), "too wide")
    page.click(tid("editor-save"))
    page.wait_for_selector(tid("editor-error") + ":has-text('checkpoints[0].radius_m')")
    assert "(0, 500]" in page.text_content(tid("editor-error"))
    assert len(get_json(server, "/api/missions")) == before
    assert page.evaluate("location.hash") == "#/missions/new"
    # without a token: saving and importing are locked
    page.evaluate("localStorage.removeItem('genie.token')")
    page.reload()
    page.wait_for_selector("body[data-ready=true]")
    page.wait_for_selector(tid("editor-state") + ":has-text('locked')")
    assert page.is_disabled(tid("editor-import"))
    assert not errors, errors
