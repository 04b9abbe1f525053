"""A run's score from what the database holds, with the rule file's breakdown and per-checkpoint credit.

Uses :func:`missions.scoring.score_run`, the same function as ``genie mission run``, so a run scores the
same in the server and on the command line.
"""

from __future__ import annotations

from typing import Any

from missions import load_rules, score_run


def run_score(
    *,
    rules_name: str,
    points: int,
    checkpoints_total: int,
    reached_times_s: list[float],
    interventions: int,
    flipped: bool,
    elapsed_s: float,
    time_limit_s: float | None,
) -> dict[str, Any]:
    rules = load_rules(rules_name)
    total = max(1, checkpoints_total)
    reached = min(len(reached_times_s), total)
    limit = time_limit_s if time_limit_s is not None else rules.time_limit_s
    sb = score_run(
        rules,
        points,
        total,
        reached,
        interventions=interventions,
        flipped=flipped,
        elapsed_s=elapsed_s,
        reached_times_s=reached_times_s,
        time_limit_s=limit,
    )
    per_cp = points / total if rules.partial_credit == "per_checkpoint" else 0.0
    per_checkpoint = []
    for i in range(total):
        t = reached_times_s[i] if i < len(reached_times_s) else None
        ok = t is not None and (limit is None or rules.late_checkpoints_count or t <= limit)
        per_checkpoint.append({"sequence": i + 1, "reached": t is not None, "credit": per_cp if ok else 0.0, "t_s": t})
    penalty = -sum(i["value"] for i in sb.items if i["rule"] == "interventions")
    return {
        "score": sb.score,
        "max_score": sb.max_score,
        "normalized": sb.normalized,
        "checkpoints_reached": sb.checkpoints_reached,
        "checkpoints_total": sb.checkpoints_total,
        "interventions": sb.interventions,
        "penalty": penalty,
        "flipped": sb.flipped,
        "timed_out": sb.timed_out,
        "rules": sb.rules,
        "items": sb.items,
        "lines": sb.lines(),
        "per_checkpoint": per_checkpoint,
    }
