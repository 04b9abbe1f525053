"""SAM-TP inference speed: eager fp32 on the CPU is the baseline; faster variants count only when their
mask agrees with it (IoU ≥ 0.99). Variants are timed in interleaved rounds (shared, noisy machines)."""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch

from genie.bench.stats import summary
from genie.perception.metrics import iou

IOU_MIN = 0.99


def _frame() -> tuple[np.ndarray, str]:
    p = Path(__file__).resolve().parents[1] / "assets" / "corridor.jpg"  # shipped with the package
    if p.exists():
        from PIL import Image

        return np.asarray(Image.open(p).convert("RGB")), "real corridor frame 512×512 (resized to 1024×1024)"
    rng = np.random.default_rng(0)
    return rng.integers(0, 256, (576, 1024, 3), dtype=np.uint8), "random 1024×576 frame"


def _model(checkpoint: str | None) -> tuple[Any, str]:
    from genie.perception.samtp import SamTP

    if checkpoint:
        return SamTP.from_checkpoint(checkpoint, "cpu"), f"checkpoint {checkpoint}"
    m = SamTP().eval()
    g = torch.Generator().manual_seed(7)
    with torch.no_grad():
        for p in m.parameters():
            p.add_(torch.randn(p.shape, generator=g) * 0.05)
    return m, "seeded random weights (no GENIE_SAMTP_CHECKPOINT): masks are noise-like, a harsh agreement test"


def run(
    repeats: int = 5,
    checkpoint: str | None = None,
    compile: bool = False,
    onnx: bool = True,
    threads: int | None = None,
) -> dict[str, Any]:
    """Time each variant's ``predict_logits`` (pre + network + post) on one frame."""
    from genie.perception.samtp import SamTP

    if threads:
        torch.set_num_threads(threads)
    rgb, frame_note = _frame()
    model, model_note = _model(checkpoint or os.environ.get("GENIE_SAMTP_CHECKPOINT"))
    state = model.state_dict()

    def samtp(**opts: Any) -> Callable[[np.ndarray], np.ndarray]:
        m = SamTP().eval()
        m.load_state_dict(state)
        m.configure(**opts)
        return m.predict_logits

    variants: dict[str, Callable[[], Callable[[np.ndarray], np.ndarray]]] = {
        "eager fp32": lambda: model.predict_logits,
        "eager bf16 autocast": lambda: samtp(precision="bf16"),
        "channels-last fp32": lambda: samtp(channels_last=True),
    }
    if compile:
        variants["torch.compile fp32"] = lambda: samtp(compile=True)
    notes: dict[str, str] = {}
    if onnx:
        try:
            import onnxruntime  # noqa: F401

            from genie.perception.onnx_runtime import SamTPOnnx

            variants["onnxruntime fp32"] = lambda: SamTPOnnx.from_samtp(model, threads=threads).predict_logits
        except ImportError:
            notes["onnxruntime fp32"] = "onnxruntime not installed"
    fns, setup_s, outputs = {}, {}, {}
    for name, make in variants.items():
        t0 = time.perf_counter()
        fn = make()
        outputs[name] = fn(rgb)  # warm-up (compilation / export happen here)
        setup_s[name] = time.perf_counter() - t0
        fns[name] = fn
    times: dict[str, list[float]] = {n: [] for n in fns}
    for _ in range(repeats):
        for name, fn in fns.items():
            t0 = time.perf_counter()
            fn(rgb)
            times[name].append((time.perf_counter() - t0) * 1000)
    base = outputs["eager fp32"]
    cases: dict[str, Any] = {}
    for name in fns:
        s = summary(times[name])
        agree = iou(outputs[name] > 0, base > 0)
        cases[name] = {
            **s,
            "setup_s": setup_s[name],
            "mask_iou_vs_eager": agree,
            "max_abs_dlogit": float(np.abs(outputs[name] - base).max()),
            "speedup_median": summary(times["eager fp32"])["median_ms"] / s["median_ms"],
            "speedup_paired": float(np.median(np.array(times["eager fp32"]) / np.array(times[name]))),
            "speedup_min": float(min(times["eager fp32"]) / min(times[name])),  # least-contended runs
            "accepted": agree >= IOU_MIN,
        }
    ok = [n for n, c in cases.items() if c["accepted"]]
    best = min(ok, key=lambda n: cases[n]["median_ms"])
    return {
        "frame": frame_note,
        "model": model_note,
        "threads": torch.get_num_threads(),
        "repeats": repeats,
        "iou_min": IOU_MIN,
        "cases": cases,
        "not_run": notes,
        "best": best,
        "gpu": gpu_run(state, rgb, repeats) if torch.cuda.is_available() else "no GPU on this machine",
    }


def gpu_run(state: dict[str, torch.Tensor], rgb: np.ndarray, repeats: int) -> dict[str, Any]:
    """fp32 / bf16 / compiled on CUDA; Hz counts pre + network + post (synchronised)."""
    from genie.perception.samtp import SamTP

    out: dict[str, Any] = {"device": torch.cuda.get_device_name(0)}
    base = None
    for name, opts in {
        "fp32": {},
        "bf16": {"precision": "bf16"},
        "compile bf16": {"precision": "bf16", "compile": True},
    }.items():
        m = SamTP().eval()
        m.load_state_dict(state)
        m.to("cuda").configure(**opts)
        y = m.predict_logits(rgb)
        base = y if base is None else base
        ts = []
        for _ in range(max(20, repeats * 4)):
            torch.cuda.synchronize()
            t0 = time.perf_counter()
            m.predict_logits(rgb)
            torch.cuda.synchronize()
            ts.append((time.perf_counter() - t0) * 1000)
        s = summary(ts)
        out[name] = {**s, "hz": 1000 / s["median_ms"], "mask_iou_vs_fp32": iou(y > 0, base > 0)}
    return out
