"""The conditions an operator must not miss, computed in one place for ``/api/alerts`` and ``/api/health``.

Each alert names its reason and the one action that answers it, so the page can show a banner with that
button and sound a tone until someone acknowledges it. The list is rebuilt from in-memory state on each
request (no database query, no network, no lock held across I/O): polling it can never delay a stop.

Conditions:

* ``intervention_request``: the navigator asks for an operator (recovery exhausted) and no intervention is
  active yet → ``start_intervention``;
* ``link_lost``: a run is paused because the rover stopped answering, and it does not answer yet → ``estop``;
* ``database``: database writes fail (they are retried) or the SQLite file is missing → ``system_status``;
* ``stale_camera``: a running run's newest camera frame is older than ``GENIE_ALERT_STALE_CAMERA_S``
  → ``pause_run``.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING, Any

from backend.core.db import sqlite_path

if TYPE_CHECKING:
    from backend.core.settings import Settings
    from backend.services.run.manager import RunManager
    from backend.services.run.supervisor import RunSupervisor

#: the action each kind of alert offers, with its button label
ACTIONS = {
    "intervention_request": ("start_intervention", "Start intervention"),
    "link_lost": ("estop", "E-STOP"),
    "database": ("system_status", "System status"),
    "stale_camera": ("pause_run", "Pause run"),
}
#: critical: the rover may be unattended or uncontrolled; warning: the operator should act soon
LEVELS = {"intervention_request": "critical", "link_lost": "critical", "database": "warning", "stale_camera": "warning"}


def database_problems(settings: Settings, manager: RunManager) -> list[str]:
    """Why the database is degraded (empty when it is fine): the file gone, or writes failing."""
    problems = []
    path = sqlite_path(settings.db_url)
    if path is not None and not path.exists():
        problems.append(f"database: the file {path} is missing (deleted while the server ran); restore it")
    writer = manager.writer
    if writer.degraded is not None:
        problems.append(f"database: writes failing ({writer.degraded}); {writer.backlog} waiting, retried")
    return problems


def _alert(kind: str, message: str, sup: RunSupervisor | None = None, **extra: Any) -> dict[str, Any]:
    action, label = ACTIONS[kind]
    run_id = sup.run_id if sup is not None else None
    return {
        "id": f"{kind}:{run_id}" if run_id is not None else kind,
        "kind": kind,
        "level": LEVELS[kind],
        "message": message,
        "run_id": run_id,
        "rover": sup.rover.id if sup is not None else None,
        "action": action,
        "action_label": label,
        **extra,
    }


def camera_age_s(sup: RunSupervisor, now: float) -> float | None:
    """The age of the run's newest camera frame now: its age when reported plus the time since (telemetry
    stops when frames stop, so a camera that died keeps ageing). None before the first report."""
    last = sup.last_frame_age
    if last is None:
        return None
    age, at = last
    return age + max(0.0, now - at)


def run_alerts(sup: RunSupervisor, stale_camera_s: float, now: float) -> list[dict[str, Any]]:
    """One active run's alerts."""
    out: list[dict[str, Any]] = []
    state = sup.state
    if sup.robot_request_pending and state.intervention_id is None and sup.status in ("running", "paused"):
        cp = sup.robot_request_info.get("checkpoint")
        where = f" on the way to checkpoint {cp}" if cp is not None else ""
        out.append(_alert("intervention_request", f"Run {sup.run_id}: the robot asks for an intervention{where}", sup))
    if sup.status == "paused" and state.pause_reason == "link_lost" and not state.link_back:
        out.append(
            _alert(
                "link_lost",
                f"Run {sup.run_id}: lost the link to rover {sup.rover.id}; the run is paused and stops are being sent",
                sup,
            )
        )
    if sup.status == "running":
        age = camera_age_s(sup, now)
        if age is not None and age > stale_camera_s:
            out.append(
                _alert(
                    "stale_camera",
                    f"Run {sup.run_id}: the camera frame is {age:.1f} s old (limit {stale_camera_s:g} s); "
                    "the robot is driving blind",
                    sup,
                    age_s=round(age, 1),
                )
            )
    return out


def current_alerts(settings: Settings, manager: RunManager, now: float | None = None) -> list[dict[str, Any]]:
    """Every alert that holds now, most urgent first (critical before warning, then by run)."""
    now = time.monotonic() if now is None else now
    out: list[dict[str, Any]] = []
    problems = database_problems(settings, manager)
    if problems:
        reasons = "; ".join(p.removeprefix("database: ") for p in problems)
        out.append(_alert("database", f"Database degraded: {reasons}", problems=problems))
    for _run_id, sup in sorted(dict(manager.active).items()):
        out.extend(run_alerts(sup, settings.alert_stale_camera_s, now))
    out.sort(key=lambda a: 0 if a["level"] == "critical" else 1)
    return out
