"""Traversability datasets: ``check`` a folder, write seeded ``split`` files, or ``export --from-sim`` frames
with ground-truth masks rendered by the simulator (in the same folder format, see genie/perception/data.py)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="action", metavar="ACTION")
    ck = sub.add_parser("check", help="report counts and every problem in a dataset folder (exit 1 on errors)")
    ck.add_argument("root", type=Path)
    sp = sub.add_parser("split", help="write splits/<name>.txt, stratified by tag, seeded")
    sp.add_argument("root", type=Path)
    sp.add_argument("--ratios", default="train=0.8,val=0.1,test=0.1", help="name=fraction,...")
    sp.add_argument("--seed", type=int, default=0)
    sp.add_argument("--overwrite", action="store_true")
    ex = sub.add_parser("export", help="render a dataset with the simulator (images/, masks/, meta/, splits/)")
    ex.add_argument("--from-sim", action="store_true", required=True, help="render it with the simulator")
    ex.add_argument("--out", type=Path, default=Path("data/sim_dataset"), help="output folder")
    ex.add_argument("--scenarios", nargs="*", help="scenario files or bundled names (default: all bundled)")
    ex.add_argument("--frames", type=int, default=20, help="frames per scenario")
    ex.add_argument("--seed", type=int, default=0, help="pose sampling seed")


def _check(args: argparse.Namespace) -> int:
    from genie.perception.data import check_dataset

    r = check_dataset(args.root)
    print(json.dumps({k: v for k, v in r.items() if k not in ("errors", "warnings")}, indent=1))
    for w in r["warnings"][:20]:
        print(f"warning: {w}")
    for e in r["errors"][:50]:
        print(f"error: {e}")
    return 0 if r["ok"] else 1


def _split(args: argparse.Namespace) -> int:
    from genie.perception.data import make_splits

    try:
        ratios = {k.strip(): float(v) for k, v in (p.split("=") for p in args.ratios.split(",") if p.strip())}
    except ValueError:
        print(f"genie dataset split: --ratios must look like train=0.8,val=0.1,test=0.1, got {args.ratios!r}")
        return 2
    try:
        result = make_splits(args.root, ratios, seed=args.seed, overwrite=args.overwrite)
    except (FileExistsError, ValueError) as exc:
        print(f"genie dataset split: {exc}")
        return 2
    print(", ".join(f"{k} {len(v)}" for k, v in result.items()))
    return 0


def _export(args: argparse.Namespace) -> int:
    from genie.sim.catalog import resolve_scenario
    from genie.sim.dataset import export
    from genie.sim.scenarios import ScenarioError, bundled

    try:
        scenarios = [resolve_scenario(n) for n in (args.scenarios or list(bundled()))]
    except ScenarioError as exc:
        print(f"genie dataset: {exc}")
        return 2

    def bar(done: int, total: int) -> None:
        n = int(30 * done / total)
        sys.stdout.write(f"\r[{'#' * n}{'.' * (30 - n)}] {done}/{total} frames")
        sys.stdout.flush()

    counts = export(scenarios, args.out, args.frames, args.seed, progress=bar)
    print(f"\nwrote {args.out}: " + ", ".join(f"{k} {v}" for k, v in counts.items()))
    print(f"contact sheet: {args.out / 'contact_sheet.png'}")
    return 0


def run(args: argparse.Namespace) -> int:
    action = getattr(args, "action", None)
    if action is None:
        print("usage: genie dataset {check ROOT | split ROOT [--ratios ...] | export --from-sim [--out DIR]}")
        return 2
    return {"check": _check, "split": _split, "export": _export}[action](args)
