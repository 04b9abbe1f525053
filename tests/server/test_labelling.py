"""Labelling frames from runs: the frame store's budget and that it never blocks, and the API from a
real run on the simulator to a labelled set that ``check_dataset`` accepts and a fine-tune job's loss."""

from __future__ import annotations

import base64
import io
import json
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from backend.services.labels import reachable
from backend.services.run import frame_store as fs
from genie.perception.data import check_dataset, split_samples
from tests.server.conftest import LiveServer


def _noise(h: int = 120, w: int = 160, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).integers(0, 255, (h, w, 3), dtype=np.uint8)  # JPEG-hostile: big frames


def _drain(store: fs.FrameStore, timeout_s: float = 10.0) -> None:
    deadline = time.monotonic() + timeout_s
    while store.q.unfinished_tasks and not store.q.empty() and time.monotonic() < deadline:
        time.sleep(0.005)
    time.sleep(0.05)


def test_stride_thins_then_stops() -> None:
    assert fs.stride_for(0, 100) == 1
    assert fs.stride_for(49, 100) == 1
    assert fs.stride_for(50, 100) == 2
    assert fs.stride_for(80, 100) == 4
    assert fs.stride_for(100, 100) is None


def test_frame_store_keeps_to_its_budget(tmp_path: Path) -> None:
    told: list[dict] = []
    budget = fs.FrameBudget(max_bytes=60_000, width=160)
    store = fs.FrameStore(tmp_path / "frames", budget, {"robot": "sim", "profile": "p"}, on_budget=told.append)
    store.start()
    for i in range(200):
        while store.q.full():  # the test waits; the control loop never does (next test)
            time.sleep(0.002)
        store.offer(i * 0.2, _noise(seed=i))
    _drain(store)
    store.close()
    recs = fs.read_index(tmp_path / "frames")
    info = fs.read_info(tmp_path / "frames")
    total = sum((tmp_path / "frames" / r["file"]).stat().st_size for r in recs)
    assert total <= budget.max_bytes and total == info["bytes"]
    assert info["budget_reached"] is True and info["stride"] > 1 and info["thinned"] > 0
    assert [r["i"] for r in recs] == list(range(len(recs))) and recs[0]["w"] == 160
    assert {d["frames"] for d in told} == {"thinned", "stopped"}
    with Image.open(tmp_path / "frames" / recs[0]["file"]) as im:
        assert im.size == (160, 120)


def test_offer_never_blocks_on_a_slow_writer(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    gate = threading.Event()
    real = fs.encode
    monkeypatch.setattr(fs, "encode", lambda *a: (gate.wait(5), real(*a))[1])
    store = fs.FrameStore(tmp_path / "f", fs.FrameBudget(), {})
    store.start()
    frame = _noise()
    t0 = time.perf_counter()
    for i in range(500):
        store.offer(i, frame)
    assert time.perf_counter() - t0 < 0.25
    assert store.dropped_busy >= 490
    gate.set()
    store.close()
    assert fs.read_info(tmp_path / "f")["dropped_busy"] == store.dropped_busy


def test_proposal_keeps_only_ground_reachable_from_the_robot() -> None:
    m = np.zeros((40, 40), bool)
    m[30:, 10:30] = True  # in front of the robot
    m[:10, :10] = True  # ground behind something: not reachable
    r = reachable(m)
    assert r[35, 20] and not r[5, 5]


def _png(mask: np.ndarray) -> str:
    buf = io.BytesIO()
    Image.fromarray(np.where(mask, 255, 0).astype(np.uint8)).save(buf, "PNG")
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode()


@pytest.mark.slow
def test_label_frames_of_a_run_and_fine_tune(server: LiveServer) -> None:
    _, run = server.start_run("label-me")
    rid = run["id"]
    deadline = time.monotonic() + 150  # the worker's first cycle needs its imports and the model: slow under load
    frames: list[dict] = []
    while len(frames) < 4 and time.monotonic() < deadline:
        time.sleep(0.5)
        frames = server.get(f"/api/runs/{rid}/frames").json()["frames"]
    assert server.post(f"/api/runs/{rid}/stop").status_code == 200
    listing = server.get(f"/api/runs/{rid}/frames").json()
    frames = listing["frames"]
    assert len(frames) >= 4, (listing, server.run(rid))
    assert listing["info"]["robot"] == "sim" and listing["info"]["budget_reached"] is False
    assert [f["index"] for f in frames] == list(range(len(frames)))
    assert all(b["t"] >= a["t"] for a, b in zip(frames, frames[1:], strict=False))

    img = server.get(f"/api/runs/{rid}/frames/1/image")
    assert img.status_code == 200 and img.headers["content-type"] == "image/jpeg"
    w, h = Image.open(io.BytesIO(img.content)).size
    assert w == server.settings.run_frames_width

    prop = server.get(f"/api/runs/{rid}/frames/1/proposal")
    assert prop.status_code == 200 and prop.headers["x-genie-model"] == "classical"
    pmask = np.array(Image.open(io.BytesIO(prop.content))) > 127
    assert pmask.shape == (h, w) and pmask.any(), "the classical model proposes no ground on frame 1"

    r = server.post(f"/api/runs/{rid}/frames/marks", json={"indices": [0, 1, 2]})
    assert r.status_code == 200 and r.json()["marked"] == [0, 1, 2]
    assert [f["marked"] for f in server.get(f"/api/runs/{rid}/frames").json()["frames"][:4]] == [1, 1, 1, 0]

    edited = pmask.copy()
    edited[: h // 3] = False
    for i, mask in enumerate((pmask, edited, edited)):
        body = {"run_id": rid, "index": i, "mask": _png(mask), "proposal": "classical", "edited": i > 0}
        r = server.post("/api/labels/campus/frames", json=body)
        assert r.status_code == 201, r.text
    # the same frame again replaces its label
    assert server.post("/api/labels/campus/frames", json={**body, "index": 2}).status_code == 201

    small = server.post("/api/labels/campus/frames", json={**body, "mask": _png(np.ones((4, 4), bool))})
    assert small.status_code == 422 and "the frame is" in small.json()["detail"]
    junk = server.post("/api/labels/campus/frames", json={**body, "mask": "not base64 at all!"})
    assert junk.status_code == 422 and "base64" in junk.json()["detail"]
    bad = server.post("/api/labels/-bad/frames", json=body)
    assert bad.status_code == 422 and "set name" in bad.json()["detail"]
    assert server.get(f"/api/runs/{rid}/frames/100000/image").status_code == 404

    root = server.settings.data_dir / "labels" / "campus"
    check = check_dataset(root)
    assert check["ok"], check["errors"]
    assert check["frames"] == 3 and sum(check["splits"].values()) == 3
    meta = [json.loads(line) for line in (root / "metadata.jsonl").read_text().splitlines()]
    assert {m["run_id"] for m in meta} == {rid} and {m["robot"] for m in meta} == {"sim"}
    assert all(m["profile"] and m["frame_t"] is not None for m in meta)
    assert split_samples(root, "all")

    flags = server.get(f"/api/runs/{rid}/frames", params={"set": "campus"}).json()["frames"]
    assert [f["labelled"] for f in flags[:4]] == [True, True, True, False]
    saved = server.get(f"/api/labels/campus/runs/{rid}/frames/1/mask")
    assert saved.status_code == 200 and (np.array(Image.open(io.BytesIO(saved.content))) > 127).sum() == edited.sum()
    assert server.get(f"/api/labels/campus/runs/{rid}/frames/3/mask").status_code == 404

    sets = server.get("/api/labels").json()
    assert [(s["name"], s["images"]) for s in sets] == [("campus", 3)] and sets[0]["ok"]

    job = server.post("/api/labels/campus/finetune", json={"steps": 3, "pixels_per_frame": 200})
    assert job.status_code == 202, job.text
    jid = job.json()["id"]
    busy = server.post("/api/labels/campus/finetune", json={"steps": 3})
    assert busy.status_code in (202, 409)  # 409 while the first still runs
    deadline = time.monotonic() + 120
    view = job.json()
    while view["state"] not in ("done", "failed", "cancelled") and time.monotonic() < deadline:
        time.sleep(0.5)
        view = server.get(f"/api/finetune/{jid}").json()
    assert view["state"] == "done", view
    assert view["step"] == 3 and len(view["loss"]) == 3 and all(x > 0 for x in view["loss"])
    assert Path(view["weights"]).is_file()

    long = server.post("/api/labels/campus/finetune", json={"steps": 500})
    assert long.status_code == 202, long.text
    long = long.json()
    stopped = server.post(f"/api/finetune/{long['id']}/cancel")
    assert stopped.status_code == 200 and stopped.json()["state"] == "cancelled"
    assert server.get(f"/api/finetune/{long['id']}").json()["state"] == "cancelled"


def test_label_api_says_what_is_wrong(fresh_server: LiveServer) -> None:
    s = fresh_server
    assert s.get("/api/runs/99/frames").status_code == 404
    assert "not found" in s.get("/api/labels/nope").json()["detail"]
    bad_name = s.get("/api/labels/..%2Fetc")
    assert bad_name.status_code in (404, 422)
    r = s.post("/api/labels/ok/frames", json={"run_id": 99, "index": 0, "mask": "AAAAAAAA"})
    assert r.status_code == 404 and "run 99" in r.json()["detail"]
    r = s.post("/api/labels/ok/frames", json={"run_id": 1, "index": -1, "mask": "x"})
    assert r.status_code == 422
    assert s.post("/api/labels/none/finetune", json={"steps": 2}).status_code == 404
    assert s.post("/api/labels/none/finetune", json={"steps": 0}).status_code == 422
    assert s.get("/api/finetune/5").status_code == 404
    assert s.post("/api/labels/x/frames", auth=False, json={}).status_code == 401
    assert s.get("/api/labels").json() == []
