"""Labelling a run's kept frames: marks, proposal masks, and labelled sets in the project's dataset
format (docs/perception.md), so ``genie dataset check``, ``genie train-ground --data SET`` and
``genie distill SET`` take a set as it is.

A set lives in ``<data_dir>/labels/<name>/``: ``images/<id>.jpg`` (the kept frame, byte for byte),
``masks/<id>.png`` (0 / 255), ``metadata.jsonl`` (provenance: run, frame time, robot, camera profile, the
proposal's model) and ``splits/dev.txt`` + ``splits/test.txt`` (one in ten frames, by a hash of its id,
goes to test: a frame keeps its split when it is labelled again, and train-ground trains on dev).
"""

from __future__ import annotations

import io
import json
import os
import re
import threading
import zlib
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from PIL import Image

from backend.services.run.frame_store import read_index, read_info

SET_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_-]{0,63}$")
SPLITS = ("dev", "test")
_lock = threading.Lock()  #: one writer at a time per server for a set's metadata and splits
_models: dict[str, Any] = {}
_model_lock = threading.Lock()


class LabelError(ValueError):
    """A request that cannot be done as asked; ``status`` is the HTTP status to answer with."""

    def __init__(self, message: str, status: int = 422) -> None:
        super().__init__(message)
        self.status = status


# -- a run's frames ---------------------------------------------------------------------------------------


def frames_dir(data_dir: Path, run_id: int) -> Path:
    return data_dir / "runs" / str(run_id) / "frames"


def frame_id(run_id: int, index: int) -> str:
    """A labelled frame's id in a set: the same frame is the same id in every set."""
    return f"run{run_id}_{index:06d}"


def run_frames(data_dir: Path, run_id: int, in_set: str | None = None) -> dict[str, Any]:
    """``{"frames": [{"index", "t", "marked", "labelled", "w", "h"}], "info": ..., "marked": [...]}``;
    ``labelled``: the frame has a label in ``in_set``."""
    folder = frames_dir(data_dir, run_id)
    marks = set(read_marks(folder))
    done: set[str] = set()
    if in_set:
        masks = set_dir(data_dir, in_set) / "masks"
        done = {p.stem for p in masks.glob(f"run{run_id}_*.png")} if masks.is_dir() else set()
    frames = [
        {
            "index": int(r["i"]),
            "t": float(r["t"]),
            "w": r.get("w"),
            "h": r.get("h"),
            "marked": int(r["i"]) in marks,
            "labelled": frame_id(run_id, int(r["i"])) in done,
        }
        for r in read_index(folder)
    ]
    return {"run_id": run_id, "frames": frames, "info": read_info(folder), "marked": sorted(marks)}


def label_mask(data_dir: Path, name: str, run_id: int, index: int) -> Path:
    """The saved mask of a run's frame in a set (to edit it again)."""
    path = set_dir(data_dir, name, must_exist=True) / "masks" / f"{frame_id(run_id, index)}.png"
    if not path.is_file():
        raise LabelError(f"frame {index} of run {run_id} has no label in set {name!r}", 404)
    return path


def frame_record(data_dir: Path, run_id: int, index: int) -> tuple[dict[str, Any], Path]:
    folder = frames_dir(data_dir, run_id)
    recs = read_index(folder)
    if not recs:
        raise LabelError(f"run {run_id} has no kept frames", 404)
    if not 0 <= index < len(recs) or int(recs[index]["i"]) != index:
        raise LabelError(f"run {run_id} has no frame {index} (frames 0..{len(recs) - 1})", 404)
    path = folder / str(recs[index]["file"])
    if not path.is_file() or path.parent != folder:
        raise LabelError(f"run {run_id}: frame {index} is missing on disk", 404)
    return recs[index], path


def read_marks(folder: Path) -> list[int]:
    try:
        return [int(i) for i in json.loads((folder / "marks.json").read_text())]
    except (OSError, ValueError, TypeError):
        return []


def set_marks(data_dir: Path, run_id: int, indices: list[int], marked: bool) -> list[int]:
    """Mark (or unmark) frames for labelling; the marks live beside the frames."""
    folder = frames_dir(data_dir, run_id)
    n = len(read_index(folder))
    bad = [i for i in indices if not 0 <= i < n]
    if bad:
        raise LabelError(f"run {run_id} has no frame(s) {bad[:5]} (frames 0..{n - 1})", 404)
    with _lock:
        marks = set(read_marks(folder))
        marks = marks | set(indices) if marked else marks - set(indices)
        _write_atomic(folder / "marks.json", json.dumps(sorted(marks)).encode())
    return sorted(marks)


# -- proposals --------------------------------------------------------------------------------------------


def _model(perception: str, checkpoint: str | None) -> Any:
    """One model per name for the server (built on first use); SAM-TP only where a checkpoint is set."""
    from genie.perception.factory import build_model

    if perception not in ("classical", "ground", "trapezoid", "samtp"):
        perception = "classical"  # ground-truth needs the simulator's live labels: not there afterwards
    if perception == "samtp" and not checkpoint:
        perception = "classical"
    with _model_lock:
        if perception not in _models:
            _models[perception] = build_model(perception, checkpoint)
        return perception, _models[perception]


def reachable(mask: np.ndarray) -> np.ndarray:
    """Only the ground connected to the bottom centre of the frame (the dataset's label definition)."""
    m = mask.astype(np.uint8)
    n, lab = cv2.connectedComponents(m, connectivity=4)
    if n <= 1:
        return mask.astype(bool)
    h, w = m.shape
    seeds = np.unique(lab[h - max(1, h // 20) :, w // 4 : w - w // 4])
    seeds = seeds[seeds > 0]
    return np.isin(lab, seeds)


def proposal(jpeg: Path, perception: str, checkpoint: str | None) -> tuple[np.ndarray, str]:
    """The perception model's reachable ground on one kept frame (bool HxW) and the model's name."""
    with Image.open(jpeg) as im:
        rgb = np.array(im.convert("RGB"))
    name, model = _model(perception, checkpoint)
    with _model_lock:  # the classical model keeps a little state between frames: one caller at a time
        trav = np.asarray(model.predict(rgb), dtype=np.float32)
    return reachable(np.nan_to_num(trav, nan=0.0) >= 0.5), name


def png_mask(mask: np.ndarray) -> bytes:
    buf = io.BytesIO()
    Image.fromarray(np.where(mask, 255, 0).astype(np.uint8), "L").save(buf, "PNG")
    return buf.getvalue()


def decode_mask(data: bytes, size: tuple[int, int]) -> np.ndarray:
    """A browser's PNG mask (any mode; > 127 in its red or alpha channel = ground) as bool HxW of ``size``."""
    try:
        with Image.open(io.BytesIO(data)) as im:
            if im.format != "PNG":
                raise LabelError(f"mask is {im.format or 'not an image'}, not a PNG")
            if im.size != size:  # checked from the header, before a large image is decoded
                raise LabelError(f"mask is {im.size[0]}x{im.size[1]}, the frame is {size[0]}x{size[1]}")
            im.load()
            if im.mode in ("RGBA", "LA", "PA") or "transparency" in im.info:
                a = np.array(im.convert("RGBA"))
                return (a[..., 3] > 127) & (a[..., :3].max(axis=2) > 127)
            return np.array(im.convert("L")) > 127
    except LabelError:
        raise
    except Exception as exc:
        raise LabelError(f"mask is not a readable PNG: {exc}") from None


# -- labelled sets ----------------------------------------------------------------------------------------


def labels_root(data_dir: Path) -> Path:
    return data_dir / "labels"


def set_dir(data_dir: Path, name: str, must_exist: bool = False) -> Path:
    if not SET_NAME.match(name):
        raise LabelError(f"set name {name!r}: letters, digits, - and _ only, 1-64 characters, not starting with - or _")
    path = labels_root(data_dir) / name
    if must_exist and not (path / "images").is_dir():
        raise LabelError(f"labelled set {name!r} not found", 404)
    return path


def split_of(frame_id: str) -> str:
    return "test" if zlib.crc32(frame_id.encode()) % 10 == 0 else "dev"


def save_label(
    data_dir: Path,
    name: str,
    run_id: int,
    index: int,
    mask_png: bytes,
    extra: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Write one labelled frame into the set (replacing an earlier label of the same frame)."""
    root = set_dir(data_dir, name)
    rec, jpeg = frame_record(data_dir, run_id, index)
    with Image.open(jpeg) as im:
        size = im.size
    mask = decode_mask(mask_png, size)
    info = read_info(frames_dir(data_dir, run_id))
    fid = frame_id(run_id, index)
    meta = {
        "id": fid,
        "tag": "normal",
        "source": f"run-{run_id}",
        "run_id": run_id,
        "frame_index": index,
        "frame_t": rec.get("t"),
        "robot": info.get("robot"),
        "profile": info.get("profile"),
        "camera": "front",
        "scenario": info.get("scenario"),
        "run_perception": info.get("perception"),
        "labelled_at": datetime.now(UTC).isoformat(timespec="seconds"),
        "positive_fraction": round(float(mask.mean()), 4),
        **{k: v for k, v in (extra or {}).items() if k not in ("id", "tag")},
    }
    with _lock:
        for d in ("images", "masks", "splits"):
            (root / d).mkdir(parents=True, exist_ok=True)
        _write_atomic(root / "images" / f"{fid}.jpg", jpeg.read_bytes())
        _write_atomic(root / "masks" / f"{fid}.png", png_mask(mask))
        records = _read_records(root)
        records[fid] = meta
        _write_atomic(root / "metadata.jsonl", "".join(json.dumps(r) + "\n" for r in records.values()).encode())
        split = split_of(fid)
        for s in SPLITS:
            ids = _read_split(root, s)
            ids = ids | {fid} if s == split else ids - {fid}
            _write_atomic(root / "splits" / f"{s}.txt", "".join(f"{i}\n" for i in sorted(ids)).encode())
    return {"set": name, "id": fid, "split": split, "positive_fraction": meta["positive_fraction"]}


def list_sets(data_dir: Path) -> list[dict[str, Any]]:
    root = labels_root(data_dir)
    if not root.is_dir():
        return []
    return [describe(p) for p in sorted(root.iterdir()) if (p / "images").is_dir() and SET_NAME.match(p.name)]


def describe(path: Path) -> dict[str, Any]:
    """Name, image count, split sizes and whether ``genie dataset check`` would pass (quick form)."""
    from genie.perception.data import check_dataset

    try:
        c = check_dataset(path, full=False)
    except Exception as exc:
        return {"name": path.name, "images": 0, "splits": {}, "ok": False, "errors": [str(exc)]}
    runs = sorted({r.get("run_id") for r in _read_records(path).values() if r.get("run_id") is not None})
    return {
        "name": path.name,
        "images": c["frames"],
        "splits": c["splits"],
        "runs": runs,
        "ok": c["ok"],
        "errors": c["errors"][:5],
    }


def _read_records(root: Path) -> dict[str, dict[str, Any]]:
    from genie.perception.data import read_metadata

    try:
        return read_metadata(root)
    except ValueError:
        return {}


def _read_split(root: Path, split: str) -> set[str]:
    path = root / "splits" / f"{split}.txt"
    if not path.is_file():
        return set()
    return {s.strip() for s in path.read_text().splitlines() if s.strip() and not s.startswith("#")}


def _write_atomic(path: Path, data: bytes) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_bytes(data)
    os.replace(tmp, path)
