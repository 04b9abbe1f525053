"""Compare runs in Debian's Chromium against a real ``genie serve``: two finished runs of the campus loop
(written to the server's database, as a run leaves them) are ticked on History and compared; the page
shows both trajectories with a legend, the score chart, the side-by-side table and the link that opens the
same comparison. A screenshot goes to docs/images/compare_runs.png."""

from __future__ import annotations

import pytest
from sqlmodel import create_engine

from tests.browser.conftest import REPO, Server, screenshot
from tests.browser.test_dashboard import get_json, open_dashboard, tid, upload_via_api
from tests.server.seed_runs import SeedRun, seed_run

pytestmark = [pytest.mark.browser, pytest.mark.slow]

EDITED = {
    "name": "Other loop",
    "radius_m": 10,
    "checkpoints": [{"lat": 51.49850, "lon": -0.17430, "name": "A"}, {"lat": 51.49900, "lon": -0.17430, "name": "B"}],
}


@pytest.fixture(scope="module")
def runs(server: Server) -> tuple[dict, int, int, int]:
    """The campus loop and two runs of it (A: all four checkpoints, with a recording; B: two, with an
    intervention, recoveries and a collision-guard stop), and run C of another mission."""
    if server.proc is None:
        pytest.skip("seeding runs needs the test's own server (GENIE_BROWSER_TEST_URL is set)")
    mission = upload_via_api(server)
    engine = create_engine(f"sqlite:///{server.data_dir}/genie.db")
    a = seed_run(
        engine, mission, SeedRun(reached_s=[60.0, 130.0, 210.0, 300.0], elapsed_s=305.0), recording_dir=server.data_dir
    )
    b = seed_run(
        engine,
        mission,
        SeedRun(
            reached_s=[75.0, 190.0],
            elapsed_s=400.0,
            interventions=[(120.0, 40.0)],
            recoveries=[(230.0, True), (330.0, False)],
            guard_stops=[225.0],
            offset_m=6.0,
            strategy="no_fusion",
            control="stop-and-go",
            status="stopped",
        ),
    )
    with server.client() as c:
        other = c.post("/api/missions/new", json=EDITED)
        assert other.status_code == 201, other.text
    cr = seed_run(engine, other.json(), SeedRun(reached_s=[30.0], elapsed_s=50.0))
    engine.dispose()
    return mission, a, b, cr


def test_pick_two_runs_on_history_and_compare_them(page, server: Server, runs) -> None:
    _, a, b, c = runs
    open_dashboard(page, server, "#/history")
    for rid in (a, b, c):
        page.wait_for_selector(tid("history-row", f"[data-run-id='{rid}']"))
    compare = page.locator(tid("history-compare"))
    assert compare.is_disabled()

    # -- one run is not enough; a run of another mission compares too, and the note says so
    page.check(tid("history-pick", f"[data-run-id='{a}']"))
    assert compare.is_disabled() and "one more" in page.inner_text(tid("history-compare-note"))
    assert page.evaluate("location.hash") == "#/history"  # ticking does not open the run
    page.check(tid("history-pick", f"[data-run-id='{c}']"))
    assert compare.is_enabled()
    assert page.get_attribute(tid("history-compare-note"), "data-state") == "different-missions"
    page.uncheck(tid("history-pick", f"[data-run-id='{c}']"))
    page.check(tid("history-pick", f"[data-run-id='{b}']"))
    assert compare.is_enabled() and compare.inner_text() == "Compare 2"
    assert page.get_attribute(tid("history-compare-note"), "data-state") == "same-mission"
    screenshot(page, "history_compare_picks")

    compare.click()
    page.wait_for_function(f"location.hash === '#/compare?runs={a},{b}'")
    page.wait_for_selector(tid("view-compare") + ":visible")
    page.wait_for_selector(tid("compare-legend-item", f"[data-run-id='{b}']"))

    # -- the overlay: one legend line per run, in distinct colours; the map and the chart drew both
    items = page.locator(tid("compare-legend-item"))
    assert items.count() == 2
    assert [items.nth(i).get_attribute("data-run-id") for i in range(2)] == [str(a), str(b)]
    colors = {items.nth(i).get_attribute("data-color") for i in range(2)}
    assert len(colors) == 2
    assert "no_fusion" in items.nth(1).inner_text() and "stop-and-go" in items.nth(1).inner_text()
    page.wait_for_function("Number(document.querySelector('[data-testid=compare-chart]').dataset.series) === 2")
    assert int(page.get_attribute(tid("compare-map"), "data-drawn") or 0) > 0
    assert "Campus loop" in page.inner_text(tid("compare-meta")) and page.is_hidden(tid("compare-note"))

    # -- the table: a row per metric, a column per run
    def cells(metric: str) -> list[str]:
        return page.locator(tid("compare-row", f"[data-metric='{metric}'] td")).all_inner_texts()

    api = get_json(server, f"/api/runs/compare?ids={a},{b}")
    sa, sb = (r["final_score"] for r in api["runs"])
    assert cells("score") == [f"{sa:.2f} / 1", f"{sb:.2f} / 1"]
    assert cells("checkpoints") == ["4/4", "2/4"]
    assert cells("cp1") == ["1:00", "1:15"] and cells("cp4") == ["5:00", "–"]
    assert cells("interventions") == ["0", "1"] and cells("intervention_time") == ["0:00", "0:40"]
    assert cells("recoveries") == ["0", "2 (1 succeeded)"] and cells("collisions") == ["0", "1"]
    assert cells("duration") == ["5:05", "6:40"]
    assert cells("strategy") == ["fusion", "no_fusion"] and cells("control") == ["continuous", "stop-and-go"]
    assert cells("perception") == ["classical", "classical"]
    assert cells("distance")[0].endswith(" m") and cells("recording") == ["yes", "none"]
    assert page.locator(tid("compare-row", "[data-metric='score'] td.best")).get_attribute("data-run-id") == str(a)
    labels = page.locator(tid("compare-row") + " th").all_inner_texts()
    assert "CP1 reached at" in labels and "Final score" in labels

    # -- the viewer: run B has no recording, and the viewer is off on this server: both said, nothing breaks
    state = page.inner_text(tid("compare-viewer-state"))
    assert f"Run {b} has no recording" in state, state
    page.click(tid("compare-viewer-open"))
    page.wait_for_selector(tid("viewer-error"))
    assert "off" in page.inner_text(tid("viewer-error"))

    # -- the link: the address and the link on the page name the runs
    link = page.get_attribute(tid("compare-link"), "href")
    assert link == f"#/compare?runs={a},{b}"
    assert page.input_value(tid("compare-link-input")) == f"{server.base_url}/{link}"
    page.click(tid("compare-viewer-open"))  # closed again for the picture
    page.set_viewport_size({"width": 1366, "height": 1280})  # the whole page, top bar where it belongs
    page.evaluate("window.scrollTo(0, 0)")
    page.wait_for_timeout(500)
    shot = screenshot(page, "compare_runs")
    docs = REPO / "docs" / "images" / "compare_runs.png"
    page.screenshot(path=str(docs))
    assert shot.stat().st_size > 10_000 and docs.stat().st_size > 10_000
    assert not page.js_errors, page.js_errors


def test_the_link_opens_the_same_comparison(page, server: Server, runs) -> None:
    _, a, b, c = runs
    open_dashboard(page, server, f"#/compare?runs={b},{c}")
    page.wait_for_selector(tid("compare-legend-item", f"[data-run-id='{c}']"))
    assert page.locator(tid("compare-legend-item")).count() == 2
    assert page.is_visible(tid("compare-note"))  # two missions: said
    assert "different missions" in page.inner_text(tid("compare-note"))
    assert page.get_attribute(tid("nav-history"), "class") == "active"
    # a link with one run: the server's reason, no table
    page.evaluate(f"location.hash = '#/compare?runs={a}'")
    page.wait_for_selector(tid("compare-error"))
    assert "two or more" in page.inner_text(tid("compare-error"))
    assert page.is_hidden("#compare-content")
    # the page fits a tablet
    page.set_viewport_size({"width": 820, "height": 1180})
    page.evaluate(f"location.hash = '#/compare?runs={a},{b},{c}'")
    page.wait_for_selector(tid("compare-legend-item", f"[data-run-id='{c}']"))
    page.wait_for_function("document.body.dataset.ready === 'true'")
    assert page.evaluate("document.documentElement.scrollWidth - window.innerWidth") <= 1
    assert page.locator(tid("compare-col")).count() == 3
    screenshot(page, "tablet_compare")
    assert not page.js_errors, page.js_errors
