"""Labelling frames from a run in Debian's Chromium against a real ``genie serve`` on the simulator.

Flow: a short run keeps its frames → from its history page, "Label frames" → frame 1: the proposal
accepted (A) and saved (Enter) → frame 2: brush, eraser, undo / redo, zoom, marked, saved → frame 3:
polygon and eraser, saved → the labelled set passes ``check_dataset`` and is listed with 3 images →
fine-tuned for a few steps with the loss curve drawn. Screenshots: docs/images/label_frames.png and
docs/images/labelled_sets.png.
"""

from __future__ import annotations

import time

import pytest

from genie.perception.data import check_dataset
from tests.browser.conftest import REPO, UI_TIMEOUT_MS, Server
from tests.browser.test_dashboard import get_json, open_dashboard, poll, start_run_via_api, tid, upload_via_api

pytestmark = [pytest.mark.browser, pytest.mark.slow]

IMAGES = REPO / "docs" / "images"


def ground(page) -> float:
    return float(page.get_attribute(tid("label-canvas"), "data-ground") or 0)


def wait_frame(page, index: int) -> None:
    page.wait_for_selector(tid("label-canvas", f"[data-frame='{index}'][data-ready=true]"), timeout=UI_TIMEOUT_MS)


def stroke(page, points: list[tuple[float, float]]) -> None:
    """A mouse stroke through points given as fractions of the canvas's box."""
    box = page.locator(tid("label-canvas")).bounding_box()
    assert box is not None
    xy = [(box["x"] + fx * box["width"], box["y"] + fy * box["height"]) for fx, fy in points]
    page.mouse.move(*xy[0])
    page.mouse.down()
    for x, y in xy[1:]:
        page.mouse.move(x, y, steps=6)
    page.mouse.up()


def click_at(page, fx: float, fy: float) -> None:
    box = page.locator(tid("label-canvas")).bounding_box()
    assert box is not None
    page.mouse.click(box["x"] + fx * box["width"], box["y"] + fy * box["height"])


def save_and_wait(page, count: int) -> None:
    page.keyboard.press("Enter")
    page.wait_for_selector(tid("label-canvas", f"[data-saved=true][data-saved-count='{count}']"))


def test_label_frames_from_a_run_and_fine_tune(page, server: Server) -> None:
    mission = upload_via_api(server)
    rid = start_run_via_api(server, mission["id"])["id"]
    poll(lambda: len(get_json(server, f"/api/runs/{rid}/frames")["frames"]) >= 4, timeout=180, what="kept frames")
    with server.client() as c:
        assert c.post(f"/api/runs/{rid}/stop").status_code == 200

    open_dashboard(page, server, f"#/history/{rid}")
    page.wait_for_selector(tid("hist-label", f"[href='#/label/{rid}']"))
    page.click(tid("hist-label"))
    page.wait_for_selector("body[data-page=label][data-ready=true]")
    wait_frame(page, 0)
    page.locator(tid("label-canvas")).focus()

    # -- frame 1: the proposal as it is
    assert ground(page) == 0.0
    page.keyboard.press("a")
    page.wait_for_selector(tid("label-canvas", "[data-accepted=true]"))
    proposed = ground(page)
    assert proposed > 0.01
    save_and_wait(page, 1)

    # -- frame 2: refined with brush and eraser; undo / redo; zoom; marked
    page.keyboard.press("ArrowRight")
    wait_frame(page, 1)
    page.keyboard.press("a")
    page.wait_for_selector(tid("label-canvas", "[data-accepted=true]"))
    base = ground(page)
    page.keyboard.press("b")
    page.keyboard.press("]")
    page.keyboard.press("]")
    stroke(page, [(0.3, 0.2), (0.5, 0.25), (0.7, 0.2)])  # sky painted: more ground
    brushed = ground(page)
    assert brushed > base
    page.keyboard.press("e")
    stroke(page, [(0.2, 0.85), (0.5, 0.8), (0.8, 0.85)])  # near ground erased
    erased = ground(page)
    assert erased < brushed
    page.keyboard.press("Control+z")
    assert abs(ground(page) - brushed) < 1e-4
    page.keyboard.press("Control+Shift+z")
    assert abs(ground(page) - erased) < 1e-4
    zoom = float(page.get_attribute(tid("label-canvas"), "data-zoom"))
    page.mouse.wheel(0, -400)
    page.wait_for_function(
        "(z) => Number(document.querySelector('[data-testid=label-canvas]').dataset.zoom) > z * 1.2", arg=zoom
    )
    page.keyboard.press("m")
    page.wait_for_selector(tid("label-mark") + ":checked")
    assert page.get_attribute(tid("label-canvas"), "data-edited") == "true"
    save_and_wait(page, 2)

    # -- frame 3 (slider): polygon, then the eraser
    page.locator(tid("label-slider")).fill("2")
    wait_frame(page, 2)
    page.locator(tid("label-canvas")).focus()
    page.keyboard.press("p")
    for fx, fy in ((0.25, 0.95), (0.45, 0.55), (0.6, 0.55), (0.8, 0.95)):
        click_at(page, fx, fy)
    page.keyboard.press("Enter")  # closes the polygon
    page.wait_for_function("() => Number(document.querySelector('[data-testid=label-canvas]').dataset.ground) > 0.05")
    poly = ground(page)
    page.keyboard.press("e")
    stroke(page, [(0.5, 0.6), (0.5, 0.9)])
    assert ground(page) < poly
    save_and_wait(page, 3)

    # -- back to frame 2: its saved label comes back to edit (thresholded at 127 on the server)
    page.locator(tid("label-canvas")).focus()
    page.keyboard.press("ArrowLeft")
    wait_frame(page, 1)
    assert page.get_attribute(tid("label-canvas"), "data-labelled") == "true"
    assert abs(ground(page) - erased) < 0.02
    page.keyboard.press("ArrowRight")
    wait_frame(page, 2)
    IMAGES.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=str(IMAGES / "label_frames.png"))

    marked = get_json(server, f"/api/runs/{rid}/frames")["marked"]
    assert marked == [1]
    check = check_dataset(server.data_dir / "labels" / "runs")
    assert check["ok"], check["errors"]
    assert check["frames"] == 3 and sum(check["splits"].values()) == 3

    # -- the labelled set, fine-tuned for a few steps
    page.click(tid("nav-datasets"))
    page.wait_for_selector("body[data-page=datasets][data-ready=true]")
    row = page.locator(tid("set-row", "[data-set=runs]"))
    assert row.get_attribute("data-images") == "3"
    assert "dev" in row.locator(tid("set-splits")).inner_text()
    page.fill(tid("finetune-steps"), "5")
    row.locator(tid("set-finetune")).click()
    page.wait_for_selector(tid("finetune-panel", "[data-state=done]"), timeout=180_000)
    assert page.get_attribute(tid("loss-canvas"), "data-points") == "5"
    assert page.get_attribute(tid("finetune-progress"), "value") == "5"
    assert "loss" in page.inner_text(tid("finetune-state"))
    time.sleep(0.2)
    page.screenshot(path=str(IMAGES / "labelled_sets.png"))

    # -- both pages fit a tablet
    page.set_viewport_size({"width": 820, "height": 1180})
    for route, name in ((f"#/label/{rid}", "label"), ("#/datasets", "datasets")):
        page.evaluate("(r) => { location.hash = r; }", route)
        page.wait_for_selector(f"body[data-page={name}][data-ready=true]")
        overflow = page.evaluate("document.documentElement.scrollWidth - window.innerWidth")
        assert overflow <= 1, f"{route}: {overflow}px of horizontal overflow"
    assert not page.js_errors, page.js_errors
