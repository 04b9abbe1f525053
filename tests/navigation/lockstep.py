"""Short lock-step runs of every bundled scenario, reduced to what the rover saw and did.

Lock-step runs repeat exactly, so the command stream and trajectory of each run are a fingerprint of the
navigator's behaviour. The committed expectation (``lockstep_expected.json``) is regenerated only on
purpose — a change meant to alter behaviour — with::

    .venv/bin/python -m tests.navigation.lockstep

and the commit says why.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

EXPECTED = Path(__file__).with_name("lockstep_expected.json")
SIM_SECONDS = 60.0  #: simulated seconds per scenario: long enough for guard stops and recoveries to occur


def run_scenario(name: str, seconds: float = SIM_SECONDS) -> dict[str, Any]:
    """One lock-step run (classical perception, fusion, stop-and-go): its commands and trajectory."""
    from genie.evaluation.runner import RunOptions, run_mission
    from genie.evaluation.suite import mission_from_scenario
    from genie.rover.earth_rover import EarthRoverClient

    sent: list[list[float]] = []
    original = EarthRoverClient.control

    async def recording(self, linear: float, angular: float, lamp: int | None = None) -> None:
        sent.append([round(float(linear), 6), round(float(angular), 6), -1 if lamp is None else int(lamp)])
        await original(self, linear, angular, lamp)

    EarthRoverClient.control = recording  # type: ignore[method-assign]
    try:
        opts = RunOptions(perception="classical", strategy="fusion", control="stop-and-go", time_limit_s=seconds)
        record = run_mission(mission_from_scenario(name), opts)
    finally:
        EarthRoverClient.control = original  # type: ignore[method-assign]
    result = record["result"]
    return {
        "status": result["status"],
        "checkpoints_reached": result["checkpoints_reached"],
        "commands": sent,
        "trajectory": result["trajectory"],
        "events": [e["event"] for e in result["events"]],
    }


def scenarios() -> list[str]:
    from genie.sim.scenarios import bundled

    return sorted(bundled())


def main() -> None:
    names = sys.argv[1:] or scenarios()
    expected = json.loads(EXPECTED.read_text()) if EXPECTED.exists() else {}
    for name in names:
        expected[name] = run_scenario(name)
        print(f"{name}: {len(expected[name]['commands'])} commands, status {expected[name]['status']}", flush=True)
    EXPECTED.write_text(json.dumps(expected, separators=(",", ":")) + "\n")


if __name__ == "__main__":
    main()
