"""Fine-tuning: each variant trains exactly its parameters (seen through gradients), a few steps overfit
two tiny images, resume continues, the CLI and torchrun (DDP, gloo on CPU) work."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys

import pytest
import torch

from genie.cli import main
from genie.perception.checkpoint import read_state_dict
from genie.perception.losses import samtp_loss
from genie.perception.samtp import SamTP
from genie.perception.train import TrainConfig, train
from genie.perception.variants import VARIANTS, apply_variant
from tests.samtp_helpers import randomize_, write_dataset

MEMORY_ONLY = {"maskmem_tpos_enc", "no_mem_pos_enc", "no_obj_embed_spatial", "obj_ptr_tpos_proj.weight"}
MEMORY_ONLY |= {"obj_ptr_tpos_proj.bias"}


def _expected(variant: str, names: list[str]) -> set[str]:
    """The paper's variants written out by hand, independently of genie.perception.train."""
    prompt = {n for n in names if n.startswith("sam_prompt_encoder.")}
    decoder = {n for n in names if n.startswith("sam_mask_decoder.")}
    last_block = {n for n in decoder if n.startswith("sam_mask_decoder.transformer.layers.1.")}
    late = {n for n in names for b in range(6, 12) if n.startswith(f"image_encoder.trunk.blocks.{b}.")}
    neck = {n for n in names if n.startswith("image_encoder.neck.")}
    encoder = {n for n in names if n.startswith("image_encoder.")}
    return {
        "D1": prompt | last_block,
        "D2": prompt | decoder,
        "E6": prompt | decoder | late | neck | {"no_mem_embed"},
        "full": prompt | decoder | encoder | {"no_mem_embed"},
    }[variant]


@pytest.fixture(scope="module")
def tiny_model() -> SamTP:
    return randomize_(SamTP(image_size=128), seed=1)


@pytest.mark.parametrize("variant", VARIANTS)
def test_each_variant_trains_exactly_its_parameters(variant, tiny_model):
    m = tiny_model
    names = [n for n, _ in m.named_parameters()]
    expected = _expected(variant, names)
    assert not expected & MEMORY_ONLY
    assert set(apply_variant(m, variant)) == expected
    m.train()
    m.zero_grad(set_to_none=True)
    g = torch.Generator().manual_seed(0)
    x = torch.randn(2, 3, 128, 128, generator=g)
    y = (torch.rand(2, 1, 128, 128, generator=g) > 0.5).float()
    masks, iou = m(x, all_tokens=True)
    assert masks.shape == (2, 4, 32, 32) and iou.shape == (2, 4)
    samtp_loss(masks, iou, y)[0].backward()
    with_grad = {n for n, p in m.named_parameters() if p.grad is not None and p.grad.abs().sum() > 0}
    no_grad = {n for n, p in m.named_parameters() if p.grad is None}
    assert with_grad == expected  # every trained tensor gets a gradient ...
    assert no_grad == set(names) - expected  # ... and no frozen one does
    counts = {"D1": 47, "D2": 135, "E6": 218, "full": 298}
    assert len(expected) == counts[variant]


def _tiny_dataset(tmp_path):
    root = write_dataset(tmp_path / "ds", n=2, size=(48, 64))
    (root / "splits").mkdir()
    (root / "splits" / "train.txt").write_text("f000\nf001\n")
    (root / "splits" / "val.txt").write_text("f000\nf001\n")
    return root


@pytest.mark.slow
def test_a_few_steps_overfit_two_tiny_images_and_resume_continues(tmp_path):
    root = _tiny_dataset(tmp_path)
    cfg = TrainConfig(
        data=root, out=tmp_path / "out", variant="D2", image_size=128, epochs=5, batch_size=2, lr=1e-3,
        workers=0, augment=False, progress=False, epoch_checkpoints=False,
    )  # fmt: skip
    r = train(cfg)
    h = r["history"]
    assert len(h) == 5 and h[-1]["step"] == 5
    cfg.epochs, cfg.resume = 9, True
    h = train(cfg)["history"]
    assert [x["epoch"] for x in h] == list(range(9)) and h[-1]["step"] == 9  # continued, not restarted
    assert h[-1]["train_loss"] < 0.5 * h[0]["train_loss"]  # loss falls
    assert h[-1]["val_iou"] > max(0.85, h[0]["val_iou"] + 0.2)  # IoU rises
    ck = torch.load(tmp_path / "out" / "last.pt", map_location="cpu", weights_only=True)
    assert {"model", "optimizer", "epoch", "step", "variant", "history"} <= set(ck) and ck["variant"] == "D2"
    assert len(read_state_dict(tmp_path / "out" / "last.pt")) == 303
    assert (tmp_path / "out" / "loss_curve.png").stat().st_size > 5000
    assert json.loads((tmp_path / "out" / "history.json").read_text())["config"]["lr"] == 1e-3
    cfg.variant = "full"
    with pytest.raises(ValueError, match="trained as D2"):
        train(cfg)


def test_train_command_smoke(tmp_path, capsys):
    root = _tiny_dataset(tmp_path)
    out = tmp_path / "cli"
    args = ["train", "--data", str(root), "--out", str(out), "--variant", "D1", "--image-size", "64"]
    args += ["--epochs", "1", "--batch-size", "2", "--micro-batch", "1", "--workers", "0", "--no-progress"]
    assert main([*args, "--no-epoch-checkpoints"]) == 0
    ck = torch.load(out / "last.pt", map_location="cpu", weights_only=True)
    assert ck["step"] == 1  # 2 micro-batches of 1 accumulated into one step of 2
    assert (out / "loss_curve.png").exists() and not (out / "epoch_01.pt").exists()


@pytest.mark.slow
def test_torchrun_ddp_two_processes_on_cpu(tmp_path):
    torchrun = shutil.which("torchrun", path=os.path.dirname(sys.executable))
    if torchrun is None:
        pytest.skip("torchrun not installed")
    root = _tiny_dataset(tmp_path)
    out = tmp_path / "ddp"
    cmd = [torchrun, "--standalone", "--nproc_per_node", "2", "-m", "genie.cli", "train", "--data", str(root)]
    cmd += ["--out", str(out), "--variant", "D1", "--image-size", "64", "--epochs", "1", "--batch-size", "2"]
    cmd += ["--workers", "0", "--no-progress", "--no-epoch-checkpoints", "--device", "cpu"]
    env = dict(os.environ, OMP_NUM_THREADS="1")
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=240, env=env)
    assert p.returncode == 0, p.stderr[-3000:]
    assert "1 micro × 1 accum × 2 proc" in p.stderr
    ck = torch.load(out / "last.pt", map_location="cpu", weights_only=True)
    assert ck["step"] == 1 and len(ck["model"]) == 303
