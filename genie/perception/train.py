"""Fine-tuning SAM-TP as in the paper: variants D1 / D2 / E6 / full, Adam lr 1e-6, batch 20, 10 epochs.

The variants (:mod:`genie.perception.variants`) say what trains; the loss is :mod:`genie.perception.losses`;
the curve is drawn by :mod:`genie.viz.loss_curve`. Works on one CPU/GPU or under ``torchrun`` (DDP, one
process per GPU; docs/perception.md).
"""

from __future__ import annotations

import json
import logging
import math
import os
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import torch
import torch.nn.functional as F
from torch import nn

from genie.perception.checkpoint import load_into, save_checkpoint
from genie.perception.losses import samtp_loss
from genie.perception.samtp import SamTP
from genie.perception.variants import VARIANTS, apply_variant

__all__ = ["VARIANTS", "TrainConfig", "build_model", "train", "validate"]
from genie.viz.loss_curve import plot_loss_curve

if TYPE_CHECKING:
    from genie.perception.data import TraversabilityDataset

log = logging.getLogger(__name__)


@dataclass
class TrainConfig:
    data: Path
    out: Path = Path("out/train")
    variant: str = "full"
    init: Path | None = None  # a SAM-TP or plain SAM2.1 Hiera-tiny checkpoint
    epochs: int = 10
    batch_size: int = 20  # effective (global) batch
    micro_batch: int | None = None  # per process and step; smaller → gradient accumulation
    lr: float = 1e-6
    weight_decay: float = 0.0
    image_size: int = 1024
    device: str = "auto"
    amp: bool | None = None  # None: on for CUDA (bf16 where supported, else fp16 + scaler)
    workers: int = 2
    seed: int = 0
    resume: bool = False
    augment: bool = True
    train_split: str = "train"
    val_split: str | None = "val"
    max_steps: int | None = None  # optimizer steps, for smoke tests
    progress: bool = True
    allow_pickle: bool = False
    epoch_checkpoints: bool = True  # also keep epoch_NN.pt and best.pt (last.pt is always written)
    extra: dict[str, Any] = field(default_factory=dict)


def _dist() -> tuple[int, int, int]:
    return int(os.environ.get("WORLD_SIZE", 1)), int(os.environ.get("RANK", 0)), int(os.environ.get("LOCAL_RANK", 0))


def _device(cfg: TrainConfig, local_rank: int) -> torch.device:
    if cfg.device == "auto":
        return torch.device(f"cuda:{local_rank}" if torch.cuda.is_available() else "cpu")
    d = torch.device(cfg.device)
    return torch.device(f"cuda:{local_rank}") if d.type == "cuda" and d.index is None else d


def build_model(cfg: TrainConfig) -> SamTP:
    model = SamTP(image_size=cfg.image_size)
    if cfg.init is not None:
        kind = load_into(model, Path(cfg.init), allow_sam2=True, allow_pickle=cfg.allow_pickle)
        log.info("initialised from %s (%s)", cfg.init, kind)
    else:
        log.warning("no --init checkpoint: training from random weights (give a SAM2.1 Hiera-tiny or SAM-TP file)")
    return model


@torch.no_grad()
def validate(model: SamTP, loader: torch.utils.data.DataLoader, device: torch.device) -> float:
    """Mean per-image IoU at the training resolution (eval-mode mask choice)."""
    was = model.training
    model.eval()
    scores = []
    for batch in loader:
        masks, _ = model(batch["image"].to(device))
        up = F.interpolate(masks.float(), size=batch["mask"].shape[-2:], mode="bilinear", align_corners=False) > 0
        gt = batch["mask"].to(device) > 0.5
        inter = (up & gt).flatten(1).sum(1).float()
        union = (up | gt).flatten(1).sum(1).float()
        scores += torch.where(union > 0, inter / union.clamp(min=1), torch.ones_like(union)).tolist()
    model.train(was)
    return sum(scores) / max(len(scores), 1)


@dataclass
class _Run:
    """What one training process sets up once and every epoch then uses."""

    world: int
    main: bool  # rank 0: the only process that validates and writes files
    device: torch.device
    micro: int  # per process and step
    accum: int  # micro-batches per optimizer step
    use_amp: bool
    amp_dtype: torch.dtype
    scaler: torch.amp.GradScaler
    model: SamTP
    net: nn.Module  # the model, or its DDP wrapper under torchrun
    trainable: list[str]
    params: list[nn.Parameter]
    optimizer: torch.optim.Optimizer


@dataclass
class _Data:
    """A run's loaders; the dataset and sampler are kept because each epoch sets theirs (augmentation, shuffle)."""

    dataset: TraversabilityDataset
    sampler: torch.utils.data.DistributedSampler | None  # under DDP only
    loader: torch.utils.data.DataLoader
    val_loader: torch.utils.data.DataLoader | None  # rank 0 only, and only when the split exists


@dataclass
class _Progress:
    """Where training stands; saved in last.pt and restored from it by ``resume``."""

    start_epoch: int = 0
    step: int = 0
    history: list[dict[str, Any]] = field(default_factory=list)
    step_losses: list[tuple[int, float]] = field(default_factory=list)


def train(cfg: TrainConfig) -> dict[str, Any]:
    """Run training; returns ``{"history", "checkpoint", "loss_curve", ...}``. Rank 0 writes the files."""
    world, rank, local_rank = _dist()
    device = _init_process(cfg, world, local_rank)
    cfg.out.mkdir(parents=True, exist_ok=True)
    run = _build_run(cfg, world, rank == 0, device)
    last = cfg.out / "last.pt"
    progress = _resume(cfg, run, last)
    if world > 1:
        # wrapped after resuming: DDP broadcasts rank 0's weights when it is built
        run.net = nn.parallel.DistributedDataParallel(
            run.model, device_ids=[device.index] if device.type == "cuda" else None
        )
    data = _loaders(cfg, run, rank)
    if run.main:
        _log_setup(cfg, run)
    _fit(cfg, run, progress, data, last)
    if world > 1:
        torch.distributed.barrier()
        torch.distributed.destroy_process_group()
    return {
        "history": progress.history,
        "step_losses": progress.step_losses,
        "checkpoint": str(last),
        "loss_curve": str(cfg.out / "loss_curve.png"),
        "trainable": run.trainable,
    }


def _init_process(cfg: TrainConfig, world: int, local_rank: int) -> torch.device:
    """This process's device, its process group under torchrun, and the seed every rank starts from."""
    device = _device(cfg, local_rank)
    if world > 1 and not torch.distributed.is_initialized():
        torch.distributed.init_process_group("nccl" if device.type == "cuda" else "gloo")
    if device.type == "cuda":
        torch.cuda.set_device(device)
    torch.manual_seed(cfg.seed)
    return device


def _build_run(cfg: TrainConfig, world: int, main: bool, device: torch.device) -> _Run:
    """Batch split, mixed precision, the model with its variant's parameters trainable, and Adam."""
    micro = cfg.micro_batch or max(1, math.ceil(cfg.batch_size / world))
    accum = max(1, math.ceil(cfg.batch_size / (micro * world)))
    use_amp = device.type == "cuda" if cfg.amp is None else cfg.amp
    amp_dtype = torch.bfloat16 if device.type != "cuda" or torch.cuda.is_bf16_supported() else torch.float16
    # only fp16 needs loss scaling; bf16 has fp32's range
    scaler = torch.amp.GradScaler("cuda", enabled=use_amp and amp_dtype == torch.float16)

    model = build_model(cfg)
    trainable = apply_variant(model, cfg.variant)
    model.to(device).train()
    params = [p for p in model.parameters() if p.requires_grad]
    optimizer = torch.optim.Adam(params, lr=cfg.lr, weight_decay=cfg.weight_decay)
    return _Run(
        world=world,
        main=main,
        device=device,
        micro=micro,
        accum=accum,
        use_amp=use_amp,
        amp_dtype=amp_dtype,
        scaler=scaler,
        model=model,
        net=model,
        trainable=trainable,
        params=params,
        optimizer=optimizer,
    )


def _resume(cfg: TrainConfig, run: _Run, last: Path) -> _Progress:
    """With ``resume`` and a last.pt of the same variant: its weights, optimizer and progress."""
    if not (cfg.resume and last.exists()):
        return _Progress()
    ck = torch.load(last, map_location="cpu", weights_only=True)
    if ck.get("variant") != cfg.variant:
        raise ValueError(f"{last} was trained as {ck.get('variant')}, not {cfg.variant}")
    run.model.load_state_dict(ck["model"], strict=True)
    run.optimizer.load_state_dict(ck["optimizer"])
    progress = _Progress(
        start_epoch=int(ck["epoch"]) + 1,
        step=int(ck["step"]),
        history=list(ck.get("history", [])),
        step_losses=[tuple(x) for x in ck.get("step_losses", [])],
    )
    if run.main:
        log.info("resumed from %s: epoch %d, step %d", last, progress.start_epoch, progress.step)
    return progress


def _loaders(cfg: TrainConfig, run: _Run, rank: int) -> _Data:
    """The training and validation loaders; a missing validation split only skips validation."""
    from genie.perception.augment import Augment
    from genie.perception.data import TraversabilityDataset, read_split

    world, micro = run.world, run.micro
    ds = TraversabilityDataset(
        cfg.data, cfg.train_split, cfg.image_size, augment=Augment() if cfg.augment else None, seed=cfg.seed
    )
    sampler = torch.utils.data.DistributedSampler(ds, world, rank, shuffle=True, seed=cfg.seed) if world > 1 else None
    gen = torch.Generator().manual_seed(cfg.seed)
    loader = torch.utils.data.DataLoader(
        ds,
        batch_size=micro,
        shuffle=sampler is None,
        sampler=sampler,
        num_workers=cfg.workers,
        drop_last=False,
        generator=gen,
        pin_memory=run.device.type == "cuda",
        persistent_workers=False,
    )
    val_loader = None
    if run.main and cfg.val_split:
        try:
            read_split(cfg.data, cfg.val_split)
            vds = TraversabilityDataset(cfg.data, cfg.val_split, cfg.image_size)
            val_loader = torch.utils.data.DataLoader(vds, batch_size=micro, num_workers=cfg.workers)
        except FileNotFoundError:
            log.info("no %s split: skipping validation", cfg.val_split)
    return _Data(ds, sampler, loader, val_loader)


def _log_setup(cfg: TrainConfig, run: _Run) -> None:
    """One line saying what is trained and how the batch is split."""
    n_train = sum(p.numel() for p in run.params)
    log.info(
        "variant %s: %d tensors / %.2f M parameters trainable; batch %d = %d micro × %d accum × %d proc; lr %g; %s%s",
        cfg.variant,
        len(run.trainable),
        n_train / 1e6,
        run.micro * run.accum * run.world,
        run.micro,
        run.accum,
        run.world,
        cfg.lr,
        run.device,
        f", AMP {str(run.amp_dtype).removeprefix('torch.')}" if run.use_amp else "",
    )


def _fit(cfg: TrainConfig, run: _Run, progress: _Progress, data: _Data, last: Path) -> None:
    """The epochs from ``progress.start_epoch`` on, each followed by rank 0's validation and files."""
    t0 = time.time()
    # the best score so far, so a resumed run only replaces best.pt with a better epoch
    best = max(
        [h["val_iou"] if h.get("val_iou") is not None else -(h["train_loss"] or 0.0) for h in progress.history],
        default=-math.inf,
    )
    for epoch in range(progress.start_epoch, cfg.epochs):
        data.dataset.set_epoch(epoch)
        if data.sampler is not None:
            data.sampler.set_epoch(epoch)
        done = _train_epoch(cfg, run, progress, data.loader, epoch)
        step_losses = progress.step_losses
        rec: dict[str, Any] = {
            "epoch": epoch,
            "step": progress.step,
            "train_loss": step_losses[-1][1] if step_losses else None,
        }
        if run.main:
            best = _end_epoch(cfg, run, progress, rec, data.val_loader, last, t0, best)
        if done:
            break


def _train_epoch(
    cfg: TrainConfig, run: _Run, progress: _Progress, loader: torch.utils.data.DataLoader, epoch: int
) -> bool:
    """One pass over ``loader``, stepping every ``accum`` micro-batches; True once ``max_steps`` is reached.

    Under DDP the micro-batches between steps skip the gradient all-reduce (``no_sync``); the last
    micro-batch of the epoch always steps, even when fewer than ``accum`` were accumulated.
    """
    from tqdm import tqdm

    net, optimizer, scaler, device, accum = run.net, run.optimizer, run.scaler, run.device, run.accum
    bar = tqdm(loader, desc=f"epoch {epoch + 1}/{cfg.epochs}", disable=not (run.main and cfg.progress))
    optimizer.zero_grad(set_to_none=True)
    running: list[float] = []
    n_micro = len(loader)
    for i, batch in enumerate(bar):
        images = batch["image"].to(device, non_blocking=True)
        target = batch["mask"].to(device, non_blocking=True)
        boundary = (i + 1) % accum == 0 or i + 1 == n_micro
        sync = net.no_sync() if (run.world > 1 and not boundary) else _null()
        with sync:
            with torch.autocast(device.type, dtype=run.amp_dtype, enabled=run.use_amp):
                masks, iou_pred = net(images, all_tokens=True)
            loss, parts = samtp_loss(masks, iou_pred, target)
            scaler.scale(loss / accum).backward()
        running.append(float(loss.detach()))
        if boundary:
            scaler.step(optimizer)
            scaler.update()
            optimizer.zero_grad(set_to_none=True)
            progress.step += 1
            progress.step_losses.append((progress.step, sum(running) / len(running)))
            running = []
            bar.set_postfix(loss=f"{progress.step_losses[-1][1]:.4f}", iou=f"{parts['iou']:.3f}")
            if cfg.max_steps is not None and progress.step >= cfg.max_steps:
                return True
    return False


def _end_epoch(
    cfg: TrainConfig,
    run: _Run,
    progress: _Progress,
    rec: dict[str, Any],
    val_loader: torch.utils.data.DataLoader | None,
    last: Path,
    t0: float,
    best: float,
) -> float:
    """Rank 0 after an epoch: validate, then write last.pt, epoch/best checkpoints, history.json and the
    loss curve, and log the epoch; returns the best score so far (val IoU, else −train loss)."""
    model, history = run.model, progress.history
    rec["val_iou"] = validate(model, val_loader, run.device) if val_loader is not None else None
    rec["seconds"] = time.time() - t0
    history.append(rec)
    extra = {
        "optimizer": run.optimizer.state_dict(),
        "epoch": rec["epoch"],
        "step": progress.step,
        "variant": cfg.variant,
        "history": history,
        "step_losses": [list(x) for x in progress.step_losses],
    }
    save_checkpoint(model, last, **extra)
    score = rec["val_iou"] if rec["val_iou"] is not None else -rec["train_loss"]
    epoch = rec["epoch"]
    if cfg.epoch_checkpoints:
        save_checkpoint(model, cfg.out / f"epoch_{epoch + 1:02d}.pt", epoch=epoch, variant=cfg.variant)
    if cfg.epoch_checkpoints and score > best:
        best = score
        save_checkpoint(model, cfg.out / "best.pt", epoch=epoch, variant=cfg.variant)
    (cfg.out / "history.json").write_text(json.dumps({"config": _jsonable(asdict(cfg)), "history": history}, indent=2))
    plot_loss_curve(history, progress.step_losses, cfg.out / "loss_curve.png")
    log.info("epoch %d: %s", epoch + 1, {k: v for k, v in rec.items() if k != "epoch"})
    return best


class _null:
    def __enter__(self) -> None:
        return None

    def __exit__(self, *a: object) -> None:
        return None


def _jsonable(d: dict[str, Any]) -> dict[str, Any]:
    return {k: (str(v) if isinstance(v, Path) else v) for k, v in d.items()}
