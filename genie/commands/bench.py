"""Benchmarks: planner (ours vs the authors' method, same maps), BEV projection, simulator FPS, SAM-TP,
the ground model against its 30 ms budget, lock-step mission throughput (simulated seconds per CPU second).

Prints a short table and writes <out>/bench_<name>.json and a PNG plot next to it. Quote medians
and ratios; these machines are shared and noisy.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

BUILTIN = ["planner", "bev", "sim", "perception", "ground", "lockstep"]
#: what ``all`` runs: lockstep drives whole missions for minutes, so it runs only when named
ALL = [n for n in BUILTIN if n != "lockstep"]


def plugin_benchmarks() -> dict[str, str]:
    """``genie.benchmarks`` entry points (name -> module), e.g. ``server`` from the mission-control package.

    A plugin module has ``run(out_dir, repeats=...) -> dict``: it prints its own table and may write PNGs
    into ``out_dir``; ``genie bench`` writes the returned figures to ``bench_<name>.json``. Not part of ``all``.
    """
    from importlib.metadata import entry_points

    return {ep.name: ep.value for ep in entry_points(group="genie.benchmarks") if ep.name not in BUILTIN}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    plugins = list(plugin_benchmarks())
    extra = f"; also: {', '.join(plugins)}" if plugins else ""
    parser.add_argument(
        "what", choices=[*BUILTIN, "all", *plugins], help=f"which benchmark (all = {', '.join(ALL)}{extra})"
    )
    parser.add_argument("--out", type=Path, default=Path("out/bench"), help="folder for JSON and PNG")
    parser.add_argument("--maps", type=int, default=60, help="planner: number of synthetic maps")
    parser.add_argument("--repeats", type=int, default=5, help="timed runs per map / frame batch / lockstep mission")
    parser.add_argument("--seed", type=int, default=2026, help="planner: map seed")
    parser.add_argument(
        "--authors-code", type=Path, default=None, metavar="DIR",
        help="planner: a checkout of github.com/jiaming-ai/GENIE-SAMTP, to time the authors' own planner beside ours",
    )  # fmt: skip
    parser.add_argument("--checkpoint", default=None, help="perception: SAM-TP file (default $GENIE_SAMTP_CHECKPOINT)")
    parser.add_argument("--compile", action="store_true", help="perception: also time torch.compile (slow to build)")
    parser.add_argument("--seconds", type=float, default=120.0, help="lockstep: simulated seconds per mission")
    parser.add_argument(
        "--scenarios", nargs="+", default=["01_campus_loop"], metavar="NAME",
        help="lockstep: bundled scenarios (or family@seed worlds) to drive",
    )  # fmt: skip
    parser.add_argument(
        "--camera-scale", type=float, default=0.5, help="lockstep: front camera resolution, as genie eval missions"
    )
    parser.add_argument(
        "--loopback", action="store_true",
        help="lockstep: also time the same missions with the simulator served on a loopback port",
    )  # fmt: skip


def _planner(args: argparse.Namespace) -> dict:
    from genie.bench import planner
    from genie.bench.stats import table

    print(f"planner: {args.maps} maps (junctions + dead ends), {args.repeats} runs each (reference: fewer)")
    r = planner.run(n_maps=args.maps, repeats=args.repeats, seed=args.seed, authors_code=args.authors_code)
    r["example_pictures"] = planner.save_examples(planner.benchmark_scenes(args.maps, args.seed), args.out)
    rows = [(k, f"{v['median_ms']:.2f}", f"{v['p90_ms']:.2f}") for k, v in r["plan_ms"].items()]
    print(table(rows, ("plan time", "median ms", "p90 ms")))
    print(
        "CPU time of the planning thread (median ms): "
        + ", ".join(f"{k} {v['median_ms']:.2f}" for k, v in r["plan_cpu_ms"].items())
    )
    print(
        f"speed-up (median of per-map ratios, default bank): {r['speedup_median_paired']:.1f}x; "
        f"at the authors' bank size: {r['speedup_277_vs_reference']:.1f}x"
    )
    if "speedup_vs_authors_code_median_paired" in r:
        print(
            f"speed-up against the authors' own code (same maps, same run): "
            f"{r['speedup_vs_authors_code_median_paired']:.1f}x with their bank passed in "
            f"({r['speedup_vs_authors_code_cpu_median_paired']:.1f}x in CPU time), "
            f"{r['speedup_vs_authors_code_default_call']:.0f}x against their default call (bank sampled every call)"
        )
    print("stages (median ms): " + ", ".join(f"{k} {v:.2f}" for k, v in r["stage_median_ms"].items()))
    print(
        f"bank build: ours {r['bank_build_ms']['ours']['median_ms']:.1f} ms ({r['bank_paths']['ours']} paths; "
        f"{r['bank_build_ms']['ours_from_disk_cache']['median_ms']:.1f} ms from the disk cache), "
        f"reference {r['bank_build_ms']['reference']['median_ms']:.1f} ms ({r['bank_paths']['reference']} paths)"
    )
    kinds = sorted(next(iter(r["accuracy_by_kind"].values())))
    rows = [
        (k, f"{v:.3f}", *(f"{r['accuracy_by_kind'][k][kind]:.3f}" for kind in kinds)) for k, v in r["accuracy"].items()
    ]
    print(table(rows, ("path selection", "accuracy", *kinds)))
    return r


def _bev(args: argparse.Namespace) -> dict:
    from genie.bench import bev
    from genie.bench.stats import table

    r = bev.run(repeats=max(10, args.repeats * 10))
    rows = [
        (
            name,
            f"{c['ours']['median_ms']:.2f}",
            f"{c['ours']['p90_ms']:.2f}",
            f"{c['reference_forward_projection']['median_ms']:.1f}",
            f"{c['speedup_median']:.0f}x",
        )
        for name, c in r["cases"].items()
    ]
    print(table(rows, ("BEV projection", "median ms", "p90 ms", "reference ms", "speed-up")))
    return r


def _sim(args: argparse.Namespace) -> dict:
    from genie.bench import sim
    from genie.bench.stats import table

    r = sim.run(frames=max(8, args.repeats * 4))
    rows = [
        (
            name,
            f"{c['frame_ms']['median_ms']:.1f}",
            f"{c['fps_median']:.1f}",
            f"{c['fps_cpu_median']:.1f}",
            " / ".join(f"{v:.0f}" for v in c["stage_median_ms"].values()),
        )
        for name, c in r["cases"].items()
    ]
    print(
        table(rows, ("sim 1024x576, 1 core, effects+JPEG", "median ms", "FPS", "FPS (CPU time)", "render/fx/jpeg ms"))
    )
    print(f"median FPS over scenarios: {r['fps_median_all']:.1f} (target {r['target_fps']:.0f})")
    return r


def _perception(args: argparse.Namespace) -> dict:
    from genie.bench import perception
    from genie.bench.stats import table

    r = perception.run(repeats=args.repeats, checkpoint=args.checkpoint, compile=args.compile)
    print(f"SAM-TP on CPU ({r['threads']} threads), {r['frame']}; {r['model']}")
    rows = [
        (
            n,
            f"{c['median_ms']:.0f}",
            f"{c['min_ms']:.0f}",
            f"{c['speedup_paired']:.2f}x",
            f"{c['mask_iou_vs_eager']:.4f}",
            f"{c['max_abs_dlogit']:.1e}",
            "yes" if c["accepted"] else "no (IoU)",
        )
        for n, c in r["cases"].items()
    ]
    print(table(rows, ("variant", "median ms", "min ms", "speed-up", "mask IoU", "max |dlogit|", "kept")))
    print(f"fastest accepted: {r['best']}; GPU: {r['gpu'] if isinstance(r['gpu'], str) else 'see JSON'}")
    return r


def _ground(args: argparse.Namespace) -> dict:
    from genie.bench import ground
    from genie.bench.stats import table

    r = ground.run(repeats=args.repeats)
    rows = [
        (size, n, f"{c[n]['median_ms']:.1f}", f"{c[n]['p90_ms']:.1f}")
        for size, c in r["cases"].items()
        for n in ("ground", "classical", "trapezoid")
    ]
    print(table(rows, ("frame", "model (1 core)", "median ms", "p90 ms")))
    for size, c in r["cases"].items():
        print(f"{size}: ground / classical per frame (median of paired ratios) {c['ground_vs_classical']:.2f}")
    print(f"ground model within {r['budget_ms']:.0f} ms: {'yes' if r['within_budget'] else 'NO'}")
    return r


def _lockstep(args: argparse.Namespace) -> dict:
    from genie.bench import lockstep
    from genie.bench.stats import table

    print(
        f"lockstep: {args.seconds:g} s simulated, {args.repeats} runs per scenario, classical + fusion + "
        f"stop-and-go, camera scale {args.camera_scale:g}, one thread, no recording"
    )
    transports = ("auto", "loopback") if args.loopback else ("auto",)
    r = lockstep.run(
        seconds=args.seconds, scenarios=tuple(args.scenarios), runs=args.repeats, camera_scale=args.camera_scale,
        transports=transports,
    )  # fmt: skip
    rows = [
        (
            f"{name} ({tr})",
            f"{c['loop_x_cpu_median']:.2f}",
            f"{c['loop_x_wall_median']:.2f}",
            f"{c['x_cpu_median']:.2f}",
            f"{c['setup_cpu_s_median']:.1f}",
        )
        for tr, cases in r["transports"].items()
        for name, c in cases.items()
    ]
    print(table(rows, ("mission (SDK transport)", "x CPU (loop)", "x wall (loop)", "x CPU (whole run)", "setup CPU s")))
    first = next(iter(next(iter(r["transports"].values())).values()))
    rows = [
        (k, f"{v * 1e3 / args.seconds:.1f}", f"{first['stage_share'][k] * 100:.1f}")
        for k, v in first["stage_cpu_s_median"].items()
    ]
    print(table(rows, ("stage (first scenario, in process)", "CPU ms per simulated s", "share %")))
    print(
        f"median over scenarios: {r['loop_x_cpu_median_all']:.2f}x real time per CPU second in the loop, "
        f"{r['x_cpu_median_all']:.2f}x with setup (target {r['target_x']:.0f}x)"
    )
    return r


def _plot(name: str, result: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if name == "lockstep":
        fig, a = plt.subplots(figsize=(8, 4))
        cases = result["transports"]["auto"]
        n = len(cases)
        h = 0.8 / n
        stages = list(next(iter(cases.values()))["stage_share"])
        for i, (scenario, c) in enumerate(cases.items()):
            y = [k + (i - (n - 1) / 2) * h for k in range(len(stages))]
            a.barh(y, [100 * c["stage_share"].get(s, 0.0) for s in stages], height=h, label=scenario)
        a.set_yticks(range(len(stages)), stages, fontsize=8)
        a.invert_yaxis()
        a.set_xlabel("share of the loop's CPU time (%)")
        a.set_title(
            f"lock-step mission, {result['sim_seconds']:g} s simulated: {result['loop_x_cpu_median_all']:.2f}x real "
            f"time per CPU second (target {result['target_x']:.0f}x)",
            fontsize=9,
        )
        if n > 1:
            a.legend(fontsize=8)
    elif name == "sim":
        fig, a = plt.subplots(figsize=(7, 3.5))
        names = list(result["cases"])
        a.barh(names, [result["cases"][n]["fps_median"] for n in names], color="tab:blue")
        a.axvline(result["target_fps"], color="tab:red", linestyle="--", label="target")
        a.set_xlabel("frames per second (1024x576, one core, effects + JPEG)")
        a.legend()
    elif name == "planner":
        fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4))
        st = {k: v for k, v in result["stage_median_ms"].items() if k != "total"}
        a.barh(list(st), list(st.values()), color="tab:blue")
        a.set_xlabel("median ms per plan")
        a.set_title(f"planner stages (total {result['stage_median_ms']['total']:.2f} ms)")
        acc = result["accuracy"]
        b.bar(list(acc), list(acc.values()), color=["tab:green"] + ["tab:gray"] * (len(acc) - 2) + ["tab:red"])
        b.set_ylim(0, 1)
        b.set_ylabel("path-selection accuracy")
        b.set_title(f"{result['maps']['n']} maps: " + ", ".join(f"{n} {k}" for k, n in result["maps"]["kinds"].items()))
        b.tick_params(axis="x", rotation=20)
    elif name == "ground":
        fig, a = plt.subplots(figsize=(7, 3.5))
        labels, ms = [], []
        for size, c in result["cases"].items():
            for n in ("ground", "classical", "trapezoid"):
                labels.append(f"{n} {size}")
                ms.append(c[n]["median_ms"])
        a.barh(labels, ms, color="tab:blue")
        a.axvline(result["budget_ms"], color="tab:red", linestyle="--", label="budget")
        a.set_xlabel("median ms per frame, one core")
        a.legend()
    elif name == "perception":
        fig, a = plt.subplots(figsize=(7, 3.5))
        names = list(result["cases"])
        ms = [result["cases"][n]["median_ms"] for n in names]
        colors = [
            "tab:gray" if n == "eager fp32" else ("tab:blue" if result["cases"][n]["accepted"] else "tab:red")
            for n in names
        ]
        a.barh(names, ms, color=colors)
        a.set_xlabel("median ms per frame (CPU, pre + network + post)")
        a.set_title("SAM-TP inference (red: mask IoU < 0.99 vs eager fp32)")
    else:
        fig, a = plt.subplots(figsize=(7, 3.5))
        names = list(result["cases"])
        ours = [result["cases"][n]["ours"]["median_ms"] for n in names]
        ref = [result["cases"][n]["reference_forward_projection"]["median_ms"] for n in names]
        y = range(len(names))
        a.barh([i + 0.2 for i in y], ref, height=0.4, label="per-frame forward projection", color="tab:gray")
        a.barh([i - 0.2 for i in y], ours, height=0.4, label="precomputed sparse projector", color="tab:blue")
        a.set_yticks(list(y), names)
        a.set_xscale("log")
        a.set_xlabel("median ms per frame (log)")
        a.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _plugin(name: str, args: argparse.Namespace) -> int:
    import importlib

    module = importlib.import_module(plugin_benchmarks()[name])
    result = module.run(args.out, repeats=args.repeats)
    path = args.out / f"bench_{name}.json"
    path.write_text(json.dumps(result, indent=2, default=str))
    print(f"wrote {path}" + (f" and {result['plot']}" if result.get("plot") else ""))
    return 0


def run(args: argparse.Namespace) -> int:
    args.out.mkdir(parents=True, exist_ok=True)
    if args.what not in BUILTIN and args.what != "all":
        return _plugin(args.what, args)
    todo = ALL if args.what == "all" else [args.what]
    runners = {
        "planner": _planner, "bev": _bev, "sim": _sim, "perception": _perception, "ground": _ground,
        "lockstep": _lockstep,
    }  # fmt: skip
    for name in todo:
        result = runners[name](args)
        path = args.out / f"bench_{name}.json"
        path.write_text(json.dumps(result, indent=2))
        _plot(name, result, path.with_suffix(".png"))
        print(f"wrote {path} and {path.with_suffix('.png')}")
    return 0
