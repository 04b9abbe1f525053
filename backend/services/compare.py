"""Runs side by side: what ``GET /api/runs/compare`` shows, computed from what a run stores.

A run keeps its trajectory on its row, its checkpoint times as ``CheckpointEvent`` rows, its interventions
as ``Intervention`` rows and the navigator's and operator's events (``stuck``, ``recovery_end``,
``collision_guard``, ``intervention_start``) in the event log, all in mission time. The score over time is
the scorer run again at every moment the score can change (a checkpoint reached, an intervention started),
so each line of the chart ends at the run's stored score.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from backend.models import CheckpointEvent, Intervention, Mission, Run, RunEvent
from backend.services.scoring import run_score
from genie.geometry.geo import LocalFrame

#: at most this many runs in one comparison (the chart and the table stay readable)
MAX_COMPARE = 6
#: a trajectory sent for the overlay is thinned to about this many points (the distance uses all of them)
MAX_OVERLAY_POINTS = 1500


def parse_ids(raw: Sequence[str]) -> list[int]:
    """``ids=1,2`` or ``ids=1&ids=2`` → ``[1, 2]``; a ``ValueError`` says what is wrong (the route's 422)."""
    ids: list[int] = []
    for item in raw:
        for part in item.split(","):
            part = part.strip()
            if not part:
                continue
            if not (part.isascii() and part.isdigit()) or not 1 <= int(part) < 2**63:
                raise ValueError(f"ids: {part[:40]!r} is not a run id")
            ids.append(int(part))
    seen: set[int] = set()
    for i in ids:
        if i in seen:
            raise ValueError(f"ids: run {i} is listed twice")
        seen.add(i)
    if len(ids) < 2:
        raise ValueError(f"ids: give two or more runs to compare (got {len(ids)})")
    if len(ids) > MAX_COMPARE:
        raise ValueError(f"ids: at most {MAX_COMPARE} runs at once (got {len(ids)})")
    return ids


def path_length_m(points: Sequence[Sequence[float]]) -> float:
    """Distance driven along ``[t, east, north, ...]`` points."""
    total = 0.0
    for a, b in zip(points, points[1:], strict=False):
        total += math.hypot(b[1] - a[1], b[2] - a[2])
    return total


def thin(points: list[list[float]], keep: int = MAX_OVERLAY_POINTS) -> list[list[float]]:
    """Every n-th point (first and last kept): enough for a line on a map."""
    if len(points) <= keep:
        return points
    step = math.ceil(len(points) / keep)
    out = points[::step]
    if out[-1] is not points[-1]:
        out.append(points[-1])
    return out


def reframe(points: list[list[float]], src: tuple[float, float], dst: tuple[float, float]) -> list[list[float]]:
    """Trajectory points ``[t, e, n, ...]`` from one mission's ENU frame into another's (different missions
    have different origins; the overlay draws every run in the first run's frame)."""
    if src == dst or not points:
        return points
    a, b = LocalFrame(*src), LocalFrame(*dst)
    out = []
    for p in points:
        lat, lon = a.to_latlon(p[1], p[2])
        e, n = b.to_enu(lat, lon)
        out.append([p[0], round(float(e), 2), round(float(n), 2), *p[3:]])
    return out


def score_timeline(
    mission: Mission, reached_times_s: list[float], intervention_times_s: list[float], elapsed_s: float,
    final_score: float | None, flipped: bool,
) -> list[list[float]]:  # fmt: skip
    """``[[t_s, score], ...]``: the score from 0 s to the run's end, one point each time it changes."""
    cps = sorted(reached_times_s)
    ivs = sorted(intervention_times_s)
    moments = sorted({0.0, *cps, *ivs})
    out: list[list[float]] = []
    for t in moments:
        if t > elapsed_s:
            break
        sc = run_score(
            rules_name=mission.rules,
            points=mission.points,
            checkpoints_total=len(mission.checkpoints),
            reached_times_s=[c for c in cps if c <= t],
            interventions=sum(1 for i in ivs if i <= t),
            flipped=False,
            elapsed_s=t,
            time_limit_s=mission.time_limit_s,
        )
        out.append([round(t, 2), round(float(sc["score"]), 4)])
    end = round(float(final_score), 4) if final_score is not None else (out[-1][1] if out else 0.0)
    if flipped and final_score is None:
        end = 0.0
    out.append([round(elapsed_s, 2), end])
    return out


def _seconds(a: Any, b: Any) -> float | None:
    if a is None or b is None:
        return None
    if (a.tzinfo is None) != (b.tzinfo is None):
        a, b = a.replace(tzinfo=None), b.replace(tzinfo=None)
    return max(0.0, (b - a).total_seconds())


def compare_entry(
    run: Run,
    mission: Mission,
    trajectory: list[list[float]],
    checkpoints: list[CheckpointEvent],
    interventions: list[Intervention],
    events: list[RunEvent],
    elapsed_s: float,
    score: dict | None,
) -> dict[str, Any]:
    """One run's column of the comparison (its trajectory in its own mission's frame)."""
    total = len(mission.checkpoints)
    times: list[float | None] = [None] * total
    for c in sorted(checkpoints, key=lambda c: c.mission_time_s):
        if 1 <= c.sequence <= total and times[c.sequence - 1] is None:
            times[c.sequence - 1] = round(c.mission_time_s, 2)
    if not any(t is not None for t in times) and score:  # older runs: the score's per-checkpoint times
        for p in score.get("per_checkpoint") or []:
            seq = int(p.get("sequence", 0))
            if 1 <= seq <= total and p.get("t_s") is not None:
                times[seq - 1] = round(float(p["t_s"]), 2)

    iv_event_t = {int(e.data.get("id")): e.t for e in events if e.kind == "intervention_start" and e.data.get("id")}
    iv_items = []
    for iv in interventions:
        t = iv_event_t.get(int(iv.id))  # type: ignore[arg-type]
        if t is None:  # no event: its wall-clock offset from the run's start, within the run
            off = _seconds(run.started_at, iv.started_at)
            t = min(off, elapsed_s) if off is not None else None
        iv_items.append(
            {
                "t_s": round(t, 2) if t is not None else None,
                "duration_s": round(d, 2) if (d := _seconds(iv.started_at, iv.ended_at)) is not None else None,
                "reason": iv.reason,
                "requested_by_robot": iv.requested_by_robot,
            }
        )
    recoveries = []
    for e in events:
        if e.kind == "stuck":
            d = e.data
            recoveries.append({"t_s": e.t, "reason": d.get("reason"), "behaviour": d.get("behaviour"), "ok": None})
        elif e.kind == "recovery_end":
            for r in reversed(recoveries):
                if r["ok"] is None and r["behaviour"] == e.data.get("behaviour"):
                    r["ok"] = bool(e.data.get("ok"))
                    break
    guard_t = [e.t for e in events if e.kind == "collision_guard"]

    final = float(score["score"]) if score else None
    timeline = score_timeline(
        mission,
        [t for t in times if t is not None],
        [i["t_s"] for i in iv_items if i["t_s"] is not None],
        elapsed_s,
        final,
        run.flipped,
    )
    return {
        "run_id": int(run.id),  # type: ignore[arg-type]
        "mission_id": run.mission_id,
        "trajectory": [[round(p[0], 2), round(p[1], 2), round(p[2], 2)] for p in thin(trajectory)],
        "distance_m": round(path_length_m(trajectory), 2),
        "duration_s": round(elapsed_s, 2),
        "checkpoint_times_s": times,
        "score_timeline": timeline,
        "final_score": final,
        "max_score": float(score["max_score"]) if score else float(mission.points),
        "interventions": {
            "count": len(iv_items),
            "total_s": round(sum(i["duration_s"] or 0.0 for i in iv_items), 2),
            "items": iv_items,
        },
        "recoveries": {
            "count": len(recoveries),
            "succeeded": sum(1 for r in recoveries if r["ok"]),
            "items": recoveries,
        },
        "collision_guard_stops": {"count": len(guard_t), "t_s": guard_t},
    }
