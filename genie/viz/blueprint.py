"""The layout a run's recording opens with: what a reviewer looks at, side by side on a laptop screen.

Left: the camera with the traversability mask over it, and the BEV cost map with the candidate, fused and
chosen paths. Middle: the map (GPS fixes with their σ, the filtered pose and its covariance, trajectory,
route, checkpoints). Right: telemetry, commands and per-stage timings as plots, and the event log. Every
view follows the same time cursor; ``mission_time`` is the timeline shown first.
"""

from __future__ import annotations

from typing import Any


def run_blueprint() -> Any:
    import rerun.blueprint as rrb

    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.Spatial2DView(name="camera + traversability", origin="/camera"),
                rrb.Spatial2DView(name="BEV + paths", origin="/bev"),
            ),
            rrb.Spatial2DView(name="map (ENU m)", origin="/map"),
            rrb.Vertical(
                rrb.Tabs(
                    rrb.TimeSeriesView(name="telemetry", origin="/telemetry"),
                    rrb.TimeSeriesView(name="commands", origin="/commands"),
                    rrb.TimeSeriesView(name="timings (ms)", origin="/timings"),
                ),
                rrb.TextLogView(name="events", origin="/events"),
                row_shares=[3, 2],
            ),
            column_shares=[2, 2, 2],
        ),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(timeline="mission_time", state="collapsed"),
    )
