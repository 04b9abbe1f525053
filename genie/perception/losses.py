"""The fine-tuning loss: BCE + Dice on all four mask tokens (token 0 counts as much as the mean of tokens
1..3, which are the stability fallback) plus an MSE on the IoU head, so every trainable tensor gets a gradient."""

from __future__ import annotations

import torch
import torch.nn.functional as F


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
