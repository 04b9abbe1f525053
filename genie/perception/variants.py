"""What each SAM-TP fine-tuning variant trains (the paper's D1 / D2 / E6 / full); everything else is frozen.

- always: the learned prompt (``sam_prompt_encoder.*``) — it is new, nothing else can stand in for it;
- ``D1``: + the last block of the decoder's two-way transformer (``sam_mask_decoder.transformer.layers.1``);
- ``D2``: + the whole mask decoder (``sam_mask_decoder.*``, including conv_s0/conv_s1 and the heads);
- ``E6``: + the last 6 of the 12 Hiera blocks (``image_encoder.trunk.blocks.6``–``11``), the FPN neck
  and ``no_mem_embed`` (everything after block 5);
- ``full``: + the whole image encoder.

The memory-only tensors the released format carries stay frozen in every variant.
"""

from __future__ import annotations

from pathlib import Path

from torch import nn

from genie.perception.checkpoint import read_state_dict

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


def trainable_summary(state_dict_path: Path) -> dict[str, int]:
    """Tensor counts per variant for a checkpoint (handy for docs and checks)."""
    sd = read_state_dict(state_dict_path)
    return {v: sum(is_trainable(k, v) for k in sd) for v in VARIANTS}
