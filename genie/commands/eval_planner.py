"""``genie eval planner``: path-selection accuracy per map family, every strategy on the same maps.

Synthetic families come from the split's seeds (``--split dev`` to tune, ``--split test`` once for the
report). On the dev split only (every real map was looked at while labelling it) the real families
join: the real-frame set's ground masks seen from above with hand-labelled arms
(``data/real_frames/bev_labels.json``), planned on the label itself and on a perception model's output,
and the authors' Stretch BEV with ``--stretch``. Their own code joins with ``--authors-code``.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

DEFAULT_PLANNERS = ["fusion", "no_fusion", "no_fusion_b0.5", "no_fusion_b2", "kmeans_only", "euclidean", "reference"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    g = parser.add_argument_group("planner")
    g.add_argument(
        "--map-families", nargs="*", default=None, help="synthetic map families (default: all; docs/planner.md)"
    )
    g.add_argument("--maps", type=int, default=40, help="planner: scenes per synthetic family (default 40)")
    g.add_argument(
        "--planners", nargs="*", default=None,
        help=f"planners to compare (default: {' '.join(DEFAULT_PLANNERS)}; no_fusion_bX = no_fusion at beta X; "
        "reference = our re-implementation of the authors' method; authors / authors_plain with --authors-code)",
    )  # fmt: skip
    g.add_argument("--real", type=Path, default=Path("data/real_frames"), help="real-frame folder with bev_labels.json")
    g.add_argument(
        "--real-maps", nargs="*", default=["label", "classical"],
        help="what the real maps are made of: label (the mask itself) and/or perception models' output",
    )  # fmt: skip
    g.add_argument("--stretch", type=Path, default=None, help="the authors' Stretch BEV (.npy traversability)")
    g.add_argument("--authors-code", type=Path, default=None, help="a checkout of jiaming-ai/GENIE-SAMTP")


def _planner(name: str, authors_code: Path | None) -> Any:
    from genie.planning import Planner, PlannerConfig
    from genie.planning.reference import ReferencePlanner, build_reference_bank

    if name.startswith("no_fusion_b"):
        return Planner(PlannerConfig(strategy="no_fusion", beta=float(name.removeprefix("no_fusion_b"))))
    if name in ("fusion", "no_fusion", "kmeans_only", "euclidean"):
        return Planner(PlannerConfig(strategy=name))
    if name == "reference":
        return _PerGrid(lambda rows, cols: ReferencePlanner(bank=build_reference_bank(rows, cols)))
    if name in ("authors", "authors_plain"):
        if authors_code is None:
            raise SystemExit(f"genie eval planner: planner {name!r} needs --authors-code DIR")
        from genie.bench.authors import AuthorsPlanner, load_authors_code

        return AuthorsPlanner(load_authors_code(authors_code), clustering=name == "authors")
    raise SystemExit(f"genie eval planner: unknown planner {name!r}")


class _PerGrid:
    """One reference planner per grid shape (its bank is in cells)."""

    def __init__(self, make) -> None:
        self._make = make
        self._by_shape: dict[tuple[int, int], Any] = {}

    def plan(self, trav: np.ndarray, goal, res: float):
        if trav.shape not in self._by_shape:
            self._by_shape[trav.shape] = self._make(*trav.shape)
        return self._by_shape[trav.shape].plan(trav, goal, res)


def _real_families(args: argparse.Namespace) -> dict[str, list]:
    from genie.perception.factory import build_model
    from genie.perception.frame_geometry import frame_camera
    from genie.planning.scenes.real_frames import LABELS_FILE, real_scenes

    if not (args.real / LABELS_FILE).exists():
        print(f"  no {args.real / LABELS_FILE}: real families left out")
        return {}
    out: dict[str, list] = {}
    for source in args.real_maps:
        predictor = None
        if source != "label":

            def predictor(sample, name=source):
                from genie.perception.data import read_rgb

                h, w = read_rgb(sample.image).shape[:2]
                cam = frame_camera(sample.meta, w, h)
                model = build_model(name, camera=cam[0] if cam else None, mount=cam[1] if cam else None)
                return model.predict

        for scene in real_scenes(args.real, source=source, predictor=predictor):
            fam = f"real_{source}:{scene.info['source']}:{scene.kind}"
            out.setdefault(fam, []).append(scene)
    return out


def _stretch_family(path: Path) -> dict[str, list]:
    """The authors' one real BEV (Stretch robot, 3 cm cells): the goal 3 m ahead, any drivable way right
    (the map has no second route to label)."""
    from genie.geometry.grid import GridSpec
    from genie.planning.scenes.real_frames import FrameLabel, arm_raster
    from genie.planning.scenes.scene import SyntheticScene

    raw = np.load(path).astype(np.float32)
    trav = np.where(raw < -0.5, np.nan, raw).astype(np.float32)
    arms = arm_raster(FrameLabel("stretch", "corridor", (), ()), trav, GridSpec.for_shape(trav.shape, 0.03))
    scenes = []
    for k, bearing in enumerate((-30.0, 0.0, 30.0)):
        b = math.radians(bearing)
        goal = (3.0 * math.sin(b), 3.0 * math.cos(b))
        scenes.append(
            SyntheticScene(
                name=f"stretch/g{k}", traversability=trav, resolution_m=0.03, goal_xy_m=goal, kind="corridor",
                arm_labels=arms, correct_arm=None, arm_bearings_rad=[], info={"family": "stretch"},
            )
        )  # fmt: skip
    return {"real_stretch": scenes}


def _failures(families: dict[str, list], hits: dict, planners: dict, path: Path, n: int = 16) -> Path:
    """A montage of the scenes the first planner got wrong (one or two per family first), with its paths."""
    from genie.planning.scenes import save_montage

    first = next(iter(planners))
    missed = [(f, i) for f, rows in hits.items() for i, ok in enumerate(rows[first]) if not ok]
    by_family: list[tuple[str, int]] = []
    for rnd in range(2):  # spread over families before taking a third from any
        by_family += [m for f in families for m in [x for x in missed if x[0] == f][rnd : rnd + 1]]
    shown = [families[f][i] for f, i in by_family[:n]]
    if not shown:
        return path
    p = planners[first]
    paths = [p.plan(s.traversability, s.goal_xy_m, s.resolution_m).path_xy_m for s in shown]
    return save_montage(shown, path, paths)


def run(args: argparse.Namespace) -> int:
    from genie.planning.evaluate import run_planners, summarise, write
    from genie.planning.scenes.families import FAMILIES, family_scenes

    if args.split not in ("dev", "test"):
        raise SystemExit("genie eval planner: --split must be dev (tuning) or test (the report, run once)")
    names = args.planners or DEFAULT_PLANNERS + (["authors"] if args.authors_code else [])
    planners = {n: _planner(n, args.authors_code) for n in names}
    fams = args.map_families if args.map_families is not None else list(FAMILIES)
    t0 = time.perf_counter()
    families = {f: family_scenes(f, args.maps, args.split) for f in fams}
    if args.split == "dev":
        families.update(_real_families(args))
        if args.stretch is not None:
            families.update(_stretch_family(args.stretch))
    else:  # every real map was looked at while labelling it: they are development data
        print("  test split: the real-frame and Stretch maps are development data and are left out")
    n = sum(len(v) for v in families.values())
    print(f"planning {n} scenes in {len(families)} families [{args.split}] with {', '.join(names)}")
    hits = run_planners(families, planners, progress=lambda f: print(f"  {f}: done"))
    result = {
        "split": args.split,
        "title": f"path-selection accuracy [{args.split}], {n} scenes",
        "planners": names,
        "summary": summarise(hits),
        "hits": hits,
        "scenes": {f: [s.name for s in v] for f, v in families.items()},
        "seconds": time.perf_counter() - t0,
    }
    files = write(result, args.out, names, stem=f"eval_planner_{args.split}")
    files.append(_failures(families, hits, planners, args.out / f"eval_planner_{args.split}_failures.png"))
    print(files[1].read_text())
    print("wrote " + ", ".join(str(f) for f in files))
    print(json.dumps({k: round(v["mean"], 3) for k, v in result["summary"]["all"].items()}))
    return 0
