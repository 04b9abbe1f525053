"""The figures as the reader gets them: percentile summaries, the printed table and ``bench_server.png``.

Kept apart from the measurements so the table can be rebuilt from a saved ``bench_server.json``.
"""

from __future__ import annotations

import statistics
from pathlib import Path

PHASES = ("api_single_client", "api_idle", "api_during_run")  #: the API phases, in table and plot order


def _pct(a: list[float], q: float) -> float:
    s = sorted(a)
    if not s:
        return float("nan")
    k = (len(s) - 1) * q / 100.0
    lo, hi = int(k), min(int(k) + 1, len(s) - 1)
    return s[lo] + (s[hi] - s[lo]) * (k - lo)


def summary(ms: list[float]) -> dict[str, float]:
    if not ms:
        return {"n": 0}
    return {
        "n": len(ms),
        "p50_ms": round(_pct(ms, 50), 2),
        "p90_ms": round(_pct(ms, 90), 2),
        "p99_ms": round(_pct(ms, 99), 2),
        "max_ms": round(max(ms), 2),
        "mean_ms": round(statistics.fmean(ms), 2),
    }


def table(result: dict) -> str:
    from genie.bench.stats import table as fmt

    rows = []
    for phase in PHASES:
        r = result[phase]
        for key in ("GET /api/runs", "GET /api/missions/{id}"):
            s = r[key]
            rows.append(
                (
                    phase.replace("api_", ""),
                    key,
                    str(s["n"]),
                    f"{s['p50_ms']:.1f}",
                    f"{s['p99_ms']:.1f}",
                    f"{r['throughput_rps']:.0f}",
                )
            )
    out = fmt(rows, ("API", "endpoint", "n", "p50 ms", "p99 ms", "req/s (all)"))
    frows = []
    for name in ("camera", "bev"):
        f = result["frames"][name]
        for w in ("quiet", "under_api_load"):
            s = f[w]
            if s.get("n"):
                frows.append((name, w, str(s["n"]), f"{s['p50_ms']:.1f}", f"{s['p99_ms']:.1f}", str(f["superseded"])))
    out += "\n\n" + fmt(frows, ("frame → WebSocket", "window", "n", "p50 ms", "p99 ms", "superseded (all)"))
    e = result.get("estop")
    if e:
        lat, up = e["estop_to_stop"], e["uploads"]
        erows = [
            ("commands/s to the rover, idle", f"{e['command_rate_idle_per_s']:.2f}"),
            ("commands/s under load (8 pollers + 1 MiB uploads)", f"{e['command_rate_under_load_per_s']:.2f}"),
            ("ratio load / idle", f"{e['command_rate_ratio']}"),
            (
                f"e-stop → stop at the rover, n={lat.get('n', 0)}",
                f"p50 {lat.get('p50_ms')} ms, p99 {lat.get('p99_ms')} ms",
            ),
            (f"1 MiB uploads answered, n={up['n']}", f"p50 {up['answer'].get('p50_ms')} ms, statuses {up['statuses']}"),
        ]
        out += "\n\n" + fmt(erows, ("e-stop under load", "figure"))
    return out


def plot(result: dict, path: Path, cam_quiet: list[float], cam_load: list[float]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4))
    names, p50, p99 = [], [], []
    for phase in PHASES:
        for key in ("GET /api/runs", "GET /api/missions/{id}"):
            names.append(f"{phase.replace('api_', '')}\n{key.replace('GET ', '')}")
            p50.append(result[phase][key]["p50_ms"])
            p99.append(result[phase][key]["p99_ms"])
    y = range(len(names))
    a.barh([i + 0.2 for i in y], p99, height=0.4, color="tab:gray", label="p99")
    a.barh([i - 0.2 for i in y], p50, height=0.4, color="tab:blue", label="p50")
    a.set_yticks(list(y), names)
    a.set_xlabel(f"ms per request (1, then {result['api_idle']['clients']} concurrent clients)")
    a.legend()
    for data, label in ((cam_quiet, "quiet"), (cam_load, "under API load")):
        if data:
            s = sorted(data)
            b.plot(s, [(i + 1) / len(s) for i in range(len(s))], label=f"{label} (n={len(s)})")
    b.set_xlabel("camera frame: publish → WebSocket client (ms)")
    b.set_ylabel("fraction of frames")
    b.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
