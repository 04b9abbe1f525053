"""Evaluate perception or whole missions.

perception: IoU per source, condition and split tag for the default model, the fixed-trapezoid prior,
the classical model and SAM-TP (with a checkpoint) side by side, inside the BEV too where the camera is
known; JSON report, Markdown table and a PNG grid of the worst frames.
missions: the bundled scenario suite, or N generated worlds per scenario family (--families campus city
--worlds 10 --split dev), in the simulator (faster than real time) for several strategies and control
modes; a table (checkpoints, score, interventions, collisions, flips, time) and, per family, means over
worlds with 95 % bootstrap intervals and paired comparisons, as JSON + Markdown + PNG. Dev seeds
(0-999) are for tuning, test seeds (100000-100999) for the report only. Each run is added to
<out>/missions/runs.jsonl as it finishes, and the same command again (after Ctrl-C, a crash or a lost
node) runs only the runs that are missing. --ray [HEAD:6379] spreads the runs over a Ray cluster, one
task each (docs/evaluation.md#on-a-ray-cluster).
planner: path-selection accuracy of every strategy, our re-implementation of the authors' planner and
(--authors-code) their own code, on the same seeded map families and real frames' BEVs with
hand-labelled arms; intervals and paired differences (docs/planner.md)."""

from __future__ import annotations

import argparse
import os
from pathlib import Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("what", choices=["perception", "missions", "planner"], help="what to evaluate")
    parser.add_argument("--data", type=Path, help="perception: dataset folder (docs/perception.md)")
    parser.add_argument(
        "--split", default=None,
        help="perception: dataset split name, or 'all' (default test); missions: the seed split of the "
        "--families worlds, dev (seeds 0-999, for tuning; default) or test (100000-100999, for the report only); "
        "planner: the map families' seed split, dev (default) or test",
    )  # fmt: skip
    parser.add_argument("--checkpoint", default=None, help="SAM-TP checkpoint (default $GENIE_SAMTP_CHECKPOINT)")
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--precision", choices=["fp32", "bf16", "fp16"], default="fp32")
    parser.add_argument(
        "--models",
        nargs="*",
        default=["ground", "trapezoid", "classical"],
        help="perception: models to compare (ground = the default, trapezoid = the fixed prior, classical = "
        "the hand-written cue model); SAM-TP is added first when a checkpoint is given",
    )
    parser.add_argument("--threshold", type=float, default=0.5, help="traversability > threshold = mask")
    parser.add_argument("--worst", type=int, default=8, help="rows in the worst-cases grid")
    parser.add_argument("--out", type=Path, default=Path("out/eval"))
    parser.add_argument("--allow-pickle", action="store_true")
    missions = parser.add_argument_group("missions")
    missions.add_argument(
        "--scenarios", nargs="*",
        help="bundled scenario names, files or generated worlds (campus@17); default: all bundled ones, or none "
        "with --families",
    )  # fmt: skip
    missions.add_argument(
        "--families", nargs="*", default=None, choices=["campus", "park", "city"],
        help="scenario families to draw generated worlds from (docs/evaluation.md#scenario-families)",
    )  # fmt: skip
    missions.add_argument(
        "--worlds", type=int, default=10, metavar="N",
        help="generated worlds per family: the first N seeds of --split (default 10)",
    )  # fmt: skip
    missions.add_argument(
        "--world-seeds", type=int, nargs="*", default=None, metavar="SEED",
        help="these world seeds of each family instead of the first --worlds (each must be in --split)",
    )  # fmt: skip
    missions.add_argument(
        "--seeds", type=int, nargs="*", help="world seeds of the --scenarios (default: each scenario's own)"
    )
    missions.add_argument("--strategies", nargs="*", default=["fusion", "no_fusion", "kmeans_only", "euclidean"])
    missions.add_argument("--controls", nargs="*", default=["continuous", "stop-and-go"], help="for fusion")
    missions.add_argument(
        "--ablation-controls", nargs="*", default=["continuous"], help="control modes for the other strategies"
    )
    missions.add_argument(
        "--jobs", type=int, default=2,
        help="runs at once, one process each (default 2); with --ray and no address, the local Ray's size",
    )  # fmt: skip
    missions.add_argument(
        "--ray", nargs="?", const="", default=None, metavar="ADDRESS",
        help="one Ray task per run: on the cluster whose head is ADDRESS (HOST[:6379], or auto; `ray start --head` "
        "there), or, with no ADDRESS, on a Ray started here with --jobs x --cpus-per-run CPUs",
    )  # fmt: skip
    missions.add_argument(
        "--cpus-per-run", type=int, default=None, metavar="N",
        help="CPUs a run takes and torch/BLAS threads it may use (Ray: default 1; --jobs above 1: an equal "
        "share of this machine's cores)",
    )  # fmt: skip
    missions.add_argument(
        "--resume", action=argparse.BooleanOptionalAction, default=True,
        help="skip the runs <out>/missions/runs.jsonl already holds for the same options and code (default); "
        "--no-resume empties it and runs everything",
    )  # fmt: skip
    missions.add_argument(
        "--camera-scale",
        type=float,
        default=0.5,
        help="render the simulated front camera at this fraction of its resolution (speed; default 0.5)",
    )
    missions.add_argument(
        "--perceptions",
        nargs="*",
        default=["classical"],
        help="classical (default), ground, trapezoid, samtp, ground-truth",
    )
    missions.add_argument("--time-limit", type=float, default=None, help="seconds of simulated time per run")
    missions.add_argument(
        "--perception-latency", type=float, nargs="*", default=[0.0], metavar="S",
        help="run each perception with its cycles delivering S simulated seconds late (rows <perception>@<S>s; "
        "default 0 only; give 0 1.5 for both)",
    )  # fmt: skip

    from genie.commands import eval_planner

    eval_planner.add_arguments(parser)


def _missions(args: argparse.Namespace) -> int:
    from genie.evaluation.ray_runner import RayUnavailable
    from genie.sim.world_seeds import SplitError

    try:
        result = _evaluate(args)
    except (RayUnavailable, SplitError) as exc:
        print(f"genie eval missions: {exc}")
        return 1
    except KeyboardInterrupt:
        log = args.out / "missions" / "runs.jsonl"
        print(f"\ngenie eval missions: interrupted; the finished runs are in {log}, and the same command runs the rest")
        return 130
    for path in result.get("files", {}).values():
        print(f"wrote {path}")
    if result.get("errors"):
        n = len(result["errors"])
        print(
            f"genie eval missions: {n} run(s) failed; their errors are in {result['files']['runs']} and "
            "missions.md, and the same command runs them again"
        )
        return 1
    return 0


def _evaluate(args: argparse.Namespace) -> dict:
    """The suite the arguments ask for (genie.evaluation.suite.evaluate_missions)."""
    from genie.evaluation.options import RunOptions
    from genie.evaluation.suite import evaluate_missions

    return evaluate_missions(
        scenarios=args.scenarios,
        seeds=args.seeds or (None,),
        strategies=args.strategies,
        controls=args.controls,
        perceptions=args.perceptions,
        out_dir=args.out / "missions",
        time_limit_s=args.time_limit,
        ablation_controls=args.ablation_controls,
        jobs=args.jobs,
        base=RunOptions(camera_scale=args.camera_scale, samtp_checkpoint=args.checkpoint),
        latencies=args.perception_latency,
        resume=args.resume,
        ray=args.ray is not None,
        ray_address=args.ray or None,
        cpus_per_run=args.cpus_per_run,
        families=args.families,
        worlds=args.worlds,
        split=args.split or "dev",
        world_seeds=args.world_seeds,
    )


def _perception_models(args: argparse.Namespace) -> dict:
    """The models to compare, in report order: SAM-TP when a checkpoint is given, then ``--models``."""
    from genie.perception.factory import build_model

    models = {}
    ckpt = args.checkpoint or os.environ.get("GENIE_SAMTP_CHECKPOINT")
    if ckpt:
        from genie.perception.samtp import SamTP

        models["samtp"] = SamTP.from_checkpoint(
            ckpt, args.device, precision=args.precision, allow_pickle=args.allow_pickle
        )
    for name in args.models:
        if name != "samtp":
            models[name] = build_model(name)
    return models


def run(args: argparse.Namespace) -> int:
    if args.what == "missions":
        return _missions(args)
    if args.what == "planner":
        from genie.commands import eval_planner

        args.split = args.split or "dev"
        return eval_planner.run(args)
    if args.data is None:
        raise SystemExit("genie eval perception: --data DATASET_FOLDER is required")
    from genie.perception.data import split_samples
    from genie.perception.evaluate import evaluate, markdown_table, plot_groups, worst_cases_grid, write_report

    args.split = args.split or "test"
    samples = split_samples(args.data, args.split)
    models = _perception_models(args)
    if not models:
        raise SystemExit("genie eval perception: no model to evaluate (give --models or a SAM-TP checkpoint)")
    print(f"evaluating {', '.join(models)} on {len(samples)} frame(s) of {args.data} [{args.split}]")
    result = evaluate(models, samples, threshold=args.threshold, progress=True)
    result["data"], result["split"] = str(args.data), args.split
    result["checkpoint"] = args.checkpoint or os.environ.get("GENIE_SAMTP_CHECKPOINT")
    report = write_report(result, args.out / "eval_perception.json")
    table = markdown_table(result)
    md = args.out / "eval_perception.md"
    md.write_text(f"# Perception on {args.data} [{args.split}]\n\n" + table)
    grid = worst_cases_grid(result, samples, models, args.out / "eval_perception_worst.png", k=args.worst)
    plot = plot_groups(result, args.out / "eval_perception.png", f"{args.data} [{args.split}]")
    print(table)
    print(f"wrote {report}, {md}, {plot} and {grid}")
    return 0
