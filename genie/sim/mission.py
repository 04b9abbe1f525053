"""The SDK's mission side as the FrodoBots backend runs it: sessions, checkpoints, interventions, history.

Status codes and error bodies follow the SDK contract (facts file): mission gating with 400 "Call
/start-mission endpoint to start a mission", string-typed checkpoint coordinates, the nested
``checkpoints_list`` in the /start-mission reply, 400 with the distance when a checkpoint is too far,
and the session cleared after the final checkpoint.
"""

from __future__ import annotations

import datetime as dt
import uuid
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from genie.geometry.geo import distance_m

GATE_DETAIL = "Call /start-mission endpoint to start a mission"
BOT_NAME, BOT_SLUG = "GeNIE Sim Rover", "genie-sim-rover"


class SdkError(Exception):
    """An SDK HTTP error: ``{"detail": detail}`` with ``status``; ``plain`` bodies are sent as text."""

    def __init__(self, status: int, detail: Any, plain: bool = False) -> None:
        super().__init__(f"{status}: {detail}")
        self.status, self.detail, self.plain = status, detail, plain


def _iso(epoch: float | None) -> str | None:
    if epoch is None:
        return None
    return dt.datetime.fromtimestamp(epoch, tz=dt.UTC).isoformat()


@dataclass
class Ride:
    id: int
    start_time: float
    latest_scanned_checkpoint: int = 0
    end_time: float | None = None
    success: bool = False
    status: str = "in_progress"


@dataclass
class Intervention:
    id: str
    ride_id: int | None
    start_time: float
    lat: float | None
    lon: float | None
    end_time: float | None = None


@dataclass
class MissionBackend:
    """Mission state; ``slug`` None means no MISSION_SLUG (nothing gated, mission endpoints fail)."""

    slug: str | None
    checkpoints_latlon: list[tuple[float, float]]
    radius_m: float = 15.0
    rng: np.random.Generator = field(default_factory=lambda: np.random.default_rng(0))
    session: Ride | None = None
    rides: list[Ride] = field(default_factory=list)
    interventions: list[Intervention] = field(default_factory=list)

    # -- gating -----------------------------------------------------------------------------------

    @property
    def configured(self) -> bool:
        return self.slug is not None

    def gate(self) -> None:
        """Raise the SDK's 400 when a mission is configured and no session exists."""
        if self.configured and self.session is None:
            raise SdkError(400, GATE_DETAIL)

    def _require_env(self) -> None:
        if not self.configured:
            raise SdkError(400, "Missing required environment variables: MISSION_SLUG")

    # -- endpoints --------------------------------------------------------------------------------

    def missions(self) -> dict:
        if not self.configured:
            return {"missions": []}
        pts = self.checkpoints_latlon
        length = 0.0
        for (a, b), (c, d) in zip(pts, pts[1:], strict=False):
            length += float(distance_m(a, b, c, d))
        return {"missions": [{"slug": self.slug, "distance_in_m": round(length, 1), "checkpoints_count": len(pts)}]}

    def checkpoints_list(self) -> dict:
        if not self.configured:
            raise SdkError(500, "Failed to retrieve checkpoints list")
        self.gate()
        items = [
            {"id": 1000 + i, "sequence": i + 1, "latitude": f"{lat:.8f}", "longitude": f"{lon:.8f}"}
            for i, (lat, lon) in enumerate(self.checkpoints_latlon)
        ]
        latest = self.session.latest_scanned_checkpoint if self.session else 0
        return {"checkpoints_list": items, "latest_scanned_checkpoint": latest}

    def start(self, now: float) -> dict:
        self._require_env()
        if self.session is None:
            self.session = Ride(id=len(self.rides) + 1, start_time=now)
            self.rides.append(self.session)
        return {"message": "Mission started successfully", "checkpoints_list": self.checkpoints_list()}

    def checkpoint_reached(self, lat: float | None, lon: float | None, now: float, confirm_stop) -> dict:
        """``confirm_stop()`` delivers the SDK's own stop before the final checkpoint; False → 503."""
        if not self.configured:
            raise SdkError(500, "Failed to report checkpoint: MISSION_SLUG is not set")
        self.gate()
        if lat is None or lon is None:
            raise SdkError(400, "Missing latitude or longitude")
        ride = self.session
        assert ride is not None
        seq = ride.latest_scanned_checkpoint + 1
        if seq > len(self.checkpoints_latlon):
            raise SdkError(400, "All checkpoints already reached")
        clat, clon = self.checkpoints_latlon[seq - 1]
        d = float(distance_m(lat, lon, clat, clon))
        if d > self.radius_m:
            raise SdkError(
                400,
                {
                    "error": f"Bot is not within {self.radius_m:g} meters from the checkpoint",
                    "proximate_distance_to_checkpoint": round(d, 2),
                },
            )
        final = seq == len(self.checkpoints_latlon)
        if final and not confirm_stop():
            raise SdkError(503, "Cannot confirm the safety stop before completing the mission")
        ride.latest_scanned_checkpoint = seq
        if final:
            ride.success, ride.status, ride.end_time = True, "completed", now
            self.session = None
        return {
            "message": "Checkpoint reached successfully",
            "next_checkpoint_sequence": seq + 1,
            "mission_completed": final,
        }

    def end(self, now: float, confirm_stop) -> dict:
        self._require_env()
        if self.session is None:
            raise SdkError(503, "Cannot end the mission: no active mission session")
        if not confirm_stop():
            raise SdkError(503, "Cannot end the mission: the safety stop was not confirmed")
        self.session.status, self.session.end_time = "ended", now
        self.session = None
        return {"message": "Mission ended successfully"}

    def history(self) -> dict:
        return {
            "mission_rides": [
                {
                    "id": r.id,
                    "mission_slug": self.slug,
                    "success": r.success,
                    "latest_scanned_checkpoint": r.latest_scanned_checkpoint,
                    "status": r.status,
                    "start_time": _iso(r.start_time),
                    "end_time": _iso(r.end_time),
                }
                for r in self.rides
            ]
        }

    # -- interventions ----------------------------------------------------------------------------

    def _active(self) -> Intervention | None:
        return next((i for i in self.interventions if i.end_time is None), None)

    def intervention_start(self, lat: float | None, lon: float | None, now: float) -> dict:
        self.gate()
        if self._active() is not None:
            raise SdkError(400, "An intervention is already active")
        iid = str(uuid.UUID(int=int(self.rng.integers(0, 2**63)) << 64 | int(self.rng.integers(0, 2**63)), version=4))
        self.interventions.append(Intervention(iid, self.session.id if self.session else None, now, lat, lon))
        return {"message": "Intervention started successfully", "intervention_id": iid}

    def intervention_end(self, now: float) -> dict:
        self.gate()
        active = self._active()
        if active is None:
            raise SdkError(400, "No active intervention found")
        active.end_time = now
        return {"message": "Intervention ended successfully"}

    def intervention_history(self) -> dict:
        return {
            "interventions": [
                {
                    "ride_id": i.ride_id,
                    "start_time": _iso(i.start_time),
                    "end_time": _iso(i.end_time),
                    "mission_name": self.slug,
                    "mission_slug": self.slug,
                    "bot_name": BOT_NAME,
                    "bot_slug": BOT_SLUG,
                }
                for i in self.interventions
            ]
        }
