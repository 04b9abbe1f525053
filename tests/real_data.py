"""Where the tests' real data lives: what the project ships, and what only sits in ``../shared`` beside it.

The corridor frame and its SAM-TP logits ship in ``genie/assets`` (the demo runs on them), so their tests
run in any clone. The authors' Stretch BEV carries no licence that lets the project redistribute it: it
stays in ``../shared/fixtures/real`` (or ``$GENIE_SHARED_FIXTURES``), and its tests skip where it is absent.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

REPO = Path(__file__).resolve().parents[1]
ASSETS = REPO / "genie" / "assets"
#: Facts the tests check against, shipped with the tests (see tests/facts/README.md).
FACTS = Path(__file__).resolve().parent / "facts"
#: The copy of those facts beside a checkout, when there is one (used only to check the shipped copy).
SHARED_FACTS = REPO.parent / "shared" / "facts"

STRETCH_SKIP = "needs ../shared/fixtures/real (the authors' Stretch BEV); not in a plain clone"


def shared_fixtures() -> Path:
    """``$GENIE_SHARED_FIXTURES``, else ``../shared/fixtures/real`` beside the checkout (CI lays it there)."""
    return Path(os.environ.get("GENIE_SHARED_FIXTURES", REPO.parent / "shared" / "fixtures" / "real"))


def shared_file(name: str, reason: str) -> Path:
    """A file from the shared real data; skips when it is absent.

    Fails instead when ``$GENIE_SHARED_FIXTURES`` is set: whoever set it expects these tests to run, and a
    wrong path should not pass as a quiet skip.
    """
    p = shared_fixtures() / name
    if not p.exists():
        if "GENIE_SHARED_FIXTURES" in os.environ:
            pytest.fail(f"{p} not found ($GENIE_SHARED_FIXTURES is set)")
        pytest.skip(reason)
    return p


def corridor_logits() -> np.ndarray:
    """The authors' released SAM-TP logits for the corridor frame (float32 512×512), as the project ships them."""
    return np.load(ASSETS / "corridor_samtp_logits.npy")


def corridor_rgb() -> np.ndarray:
    """The corridor frame's RGB pixels (512×512×3 uint8) decoded from the shipped JPEG.

    The tests that use it tolerate a different JPEG decoder's last-bit differences (IoU thresholds, or the
    pixels are not looked at), so they need no exact pixel dump.
    """
    return np.array(Image.open(ASSETS / "corridor.jpg").convert("RGB"))  # a writable copy, as np.load gives


def stretch_bev_raw() -> np.ndarray:
    """The authors' Stretch BEV traversability, 134×134 at 0.03 m, negative = unknown; skips where absent."""
    return np.load(shared_file("stretch_bev_traversability.npy", STRETCH_SKIP))


def stretch_bev_observed() -> np.ndarray:
    """Which cells of the Stretch BEV were observed; skips where absent."""
    return np.load(shared_file("stretch_bev_observed.npy", STRETCH_SKIP)).astype(bool)
