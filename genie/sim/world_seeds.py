"""World names and seed splits: which seeds are for tuning (dev) and which only for the report (test).

A generated world is named ``<family>@<seed>`` (``campus@17``): the name alone rebuilds it, so a run can
be repeated, resumed or sent to another machine by name. Dev and test seeds are disjoint ranges, so that
a figure measured on test worlds was not tuned on them; asking for a seed outside its split fails.
"""

from __future__ import annotations

import re

#: seeds to tune on: look at these worlds as often as needed
DEV_SEEDS = range(0, 1000)
#: seeds for the report only: disjoint from the dev seeds, run once a change is settled
TEST_SEEDS = range(100_000, 101_000)
SPLITS: dict[str, range] = {"dev": DEV_SEEDS, "test": TEST_SEEDS}

_NAME = re.compile(r"^([a-z][a-z0-9_]*)@(\d+)$")


class SplitError(ValueError):
    """A seed outside its split, an unknown split, or more worlds than the split holds."""


def split_of(seed: int) -> str:
    """The split a seed belongs to."""
    for name, seeds in SPLITS.items():
        if seed in seeds:
            return name
    raise SplitError(f"seed {seed} is in no split: dev is {_span(DEV_SEEDS)}, test is {_span(TEST_SEEDS)}")


def check_split(seed: int, split: str) -> None:
    """Fail unless ``seed`` is one of ``split``'s seeds: a test world must never be tuned on, nor a dev
    world reported as a test result."""
    if split not in SPLITS:
        raise SplitError(f"unknown split {split!r}; known: {', '.join(SPLITS)}")
    if seed not in SPLITS[split]:
        raise SplitError(f"seed {seed} is not a {split} seed ({split} is {_span(SPLITS[split])})")


def split_seeds(split: str, n: int, first: int = 0) -> list[int]:
    """``n`` seeds of ``split``, starting at its ``first``-th: the worlds a sweep of that split runs."""
    if split not in SPLITS:
        raise SplitError(f"unknown split {split!r}; known: {', '.join(SPLITS)}")
    seeds = SPLITS[split]
    if n < 0 or first < 0 or first + n > len(seeds):
        raise SplitError(f"the {split} split holds {len(seeds)} seeds ({_span(seeds)}); asked for {first}+{n}")
    return list(seeds[first : first + n])


def world_name(family: str, seed: int) -> str:
    return f"{family}@{seed}"


def parse_world_name(name: str) -> tuple[str, int] | None:
    """``campus@17`` → ``("campus", 17)``; None for anything else (a scenario name or file)."""
    m = _NAME.match(name)
    return (m.group(1), int(m.group(2))) if m else None


def _span(seeds: range) -> str:
    return f"{seeds.start}–{seeds.stop - 1}"
