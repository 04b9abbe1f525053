"""Shared test fixtures (where the real data lives: tests/real_data.py)."""

from __future__ import annotations

import os

import pytest


@pytest.fixture(autouse=True, scope="session")
def _private_bank_cache(tmp_path_factory) -> None:
    """Tests build path banks into their own cache, never the user's ~/.cache/genie."""
    os.environ["GENIE_CACHE_DIR"] = str(tmp_path_factory.mktemp("genie-cache"))
