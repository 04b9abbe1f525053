"""Fine-tuning SAM-TP as in the paper: variants D1 / D2 / E6 / full, Adam lr 1e-6, batch 20, 10 epochs.

What each variant trains (everything else is frozen, ``requires_grad=False``):

- always: the learned prompt (``sam_prompt_encoder.*``) — it is new, nothing else can stand in for it;
- ``D1``: + the last block of the decoder's two-way transformer (``sam_mask_decoder.transformer.layers.1``);
- ``D2``: + the whole mask decoder (``sam_mask_decoder.*``, including conv_s0/conv_s1 and the heads);
- ``E6``: + the last 6 of the 12 Hiera blocks (``image_encoder.trunk.blocks.6``–``11``), the FPN neck
  and ``no_mem_embed`` (everything after block 5);
- ``full``: + the whole image encoder.

The memory-only tensors the released format carries stay frozen in every variant. The loss is BCE +
Dice on all four mask tokens (token 0 counts as much as the mean of tokens 1..3, which are the
stability fallback) plus an MSE on the IoU head, so every trainable tensor gets a gradient.
Works on one CPU/GPU or under ``torchrun`` (DDP, one process per GPU; docs/perception.md).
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

from genie.perception.checkpoint import load_into, read_state_dict, save_checkpoint
from genie.perception.samtp import SamTP

if TYPE_CHECKING:
    from genie.perception.data import TraversabilityDataset

log = logging.getLogger(__name__)

VARIANTS = ("D1", "D2", "E6", "full")
FROZEN_ALWAYS = ("maskmem_tpos_enc", "no_mem_pos_enc", "no_obj_embed_spatial", "obj_ptr_tpos_proj.")
E6_FIRST_BLOCK = 6


def is_trainable(name: str, variant: str) -> bool:
    """Whether parameter ``name`` is trained in ``variant`` (the table in the module docstring)."""
    if variant not in VARIANTS:
        raise ValueError(f"variant must be one of {VARIANTS}, not {variant!r}")
    if name.startswith(FROZEN_ALWAYS):
        return False
    if name.startswith("sam_prompt_encoder."):
        return True
    if variant == "D1":
        return name.startswith("sam_mask_decoder.transformer.layers.1.")
    if name.startswith("sam_mask_decoder."):
        return True
    if variant == "D2":
        return False
    if variant == "full":
        return name.startswith("image_encoder.") or name == "no_mem_embed"
    if name.startswith("image_encoder.trunk.blocks."):
        return int(name.split(".")[3]) >= E6_FIRST_BLOCK
    return name.startswith("image_encoder.neck.") or name == "no_mem_embed"


def apply_variant(model: nn.Module, variant: str) -> list[str]:
    """Set ``requires_grad`` by variant; returns the trainable parameter names."""
    names = []
    for name, p in model.named_parameters():
        p.requires_grad_(is_trainable(name, variant))
        if p.requires_grad:
            names.append(name)
    return names


def dice_loss(logits: torch.Tensor, target: torch.Tensor, eps: float = 1.0) -> torch.Tensor:
    """1 − soft Dice per mask (…×H×W → …)."""
    p = logits.sigmoid().flatten(-2)
    t = target.flatten(-2)
    return 1 - (2 * (p * t).sum(-1) + eps) / (p.sum(-1) + t.sum(-1) + eps)


def samtp_loss(
    masks: torch.Tensor, iou_pred: torch.Tensor, target: torch.Tensor, iou_weight: float = 1.0
) -> tuple[torch.Tensor, dict[str, float]]:
    """masks B×4×h×w low-res logits, iou_pred B×4, target B×1×S×S in [0,1] → (loss, parts)."""
    up = F.interpolate(masks.float(), size=target.shape[-2:], mode="bilinear", align_corners=False)
    tgt = target.expand_as(up)
    bce = F.binary_cross_entropy_with_logits(up, tgt, reduction="none").mean((-2, -1))
    per_token = bce + dice_loss(up, tgt)  # B×4
    mask_loss = (per_token[:, 0] + per_token[:, 1:].mean(1)).mean()
    with torch.no_grad():
        pred, gt = up > 0, tgt > 0.5
        inter = (pred & gt).flatten(-2).sum(-1).float()
        union = (pred | gt).flatten(-2).sum(-1).float()
        actual = torch.where(union > 0, inter / union.clamp(min=1), torch.ones_like(union))
    iou_loss = F.mse_loss(iou_pred.float(), actual)
    loss = mask_loss + iou_weight * iou_loss
    parts = {"mask": float(mask_loss.detach()), "iou_head": float(iou_loss.detach()), "iou": float(actual[:, 0].mean())}
    return loss, parts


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


def _plot_curve(history: list[dict[str, Any]], steps: list[tuple[int, float]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 3.5))
    if steps:
        x, y = zip(*steps, strict=True)
        ax.plot(x, y, color="tab:blue", alpha=0.35, lw=1, label="train loss (step)")
        k = max(1, len(y) // 50)
        if k > 1:
            sm = [sum(y[max(0, i - k) : i + 1]) / len(y[max(0, i - k) : i + 1]) for i in range(len(y))]
            ax.plot(x, sm, color="tab:blue", lw=2, label="train loss (smoothed)")
    ax.set_xlabel("optimizer step")
    ax.set_ylabel("loss")
    vals = [(h["step"], h["val_iou"]) for h in history if h.get("val_iou") is not None]
    if vals:
        ax2 = ax.twinx()
        ax2.plot(*zip(*vals, strict=True), "o-", color="tab:green", label="val IoU")
        ax2.set_ylabel("val IoU")
        ax2.set_ylim(0, 1)
    ax.legend(loc="upper right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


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
    _plot_curve(history, progress.step_losses, cfg.out / "loss_curve.png")
    log.info("epoch %d: %s", epoch + 1, {k: v for k, v in rec.items() if k != "epoch"})
    return best


class _null:
    def __enter__(self) -> None:
        return None

    def __exit__(self, *a: object) -> None:
        return None


def _jsonable(d: dict[str, Any]) -> dict[str, Any]:
    return {k: (str(v) if isinstance(v, Path) else v) for k, v in d.items()}


def trainable_summary(state_dict_path: Path) -> dict[str, int]:
    """Tensor counts per variant for a checkpoint (handy for docs and checks)."""
    sd = read_state_dict(state_dict_path)
    return {v: sum(is_trainable(k, v) for k in sd) for v in VARIANTS}
