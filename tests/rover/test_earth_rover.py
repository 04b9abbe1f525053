"""EarthRoverClient against the simulator served by uvicorn over real HTTP on a loopback port."""

from __future__ import annotations

import asyncio
import socket

import httpx
import pytest

from genie.rover import EarthRoverClient, MissionNotStarted, Rover, RoverError, RoverUnavailable
from genie.sim.server import ServerThread
from tests.sim_helpers import exact_sim


@pytest.fixture(scope="module")
def server():
    with ServerThread(exact_sim(), host="127.0.0.1", port=0) as srv:
        yield srv


def test_client_full_mission_over_http(server):
    async def run() -> None:
        sim_http = httpx.AsyncClient(base_url=server.url)

        async def sim_step(seconds: float) -> dict:
            return (await sim_http.post("/sim/step", json={"seconds": seconds})).json()

        async def teleport(e: float, n: float) -> None:
            await sim_http.post("/sim/teleport", json={"east_m": e, "north_m": n, "heading_deg": 0})

        async with EarthRoverClient(server.url, timeout_s=10) as rover:
            assert isinstance(rover, Rover)
            with pytest.raises(MissionNotStarted):
                await rover.telemetry()
            cps = await rover.start_mission()
            assert [c.sequence for c in cps.checkpoints] == [1, 2] and cps.next.sequence == 1
            assert isinstance(cps.checkpoints[0].latitude, float)
            assert await rover.telemetry() is None  # no telemetry yet: {}
            await rover.control(0.8, 0.0, lamp=1)
            await sim_step(1.5)
            tel = await rover.telemetry()
            assert tel is not None and tel.has_fix and tel.lamp == 1 and tel.speed > 0.3
            frame = await rover.frame()
            assert frame is not None and frame.image.shape == (576, 1024, 3) and frame.timestamp > 1e9
            with pytest.raises(RoverError) as err:
                await rover.frame("rear")
            assert err.value.status == 404
            res = await rover.checkpoint_reached()
            assert res.reached is False and res.distance_m == pytest.approx(19.0, abs=1.5)
            iid = await rover.intervention_start()
            assert len(iid) == 36
            await rover.intervention_end()
            with pytest.raises(RoverError) as err:
                await rover.intervention_end()
            assert err.value.status == 400 and err.value.detail == "No active intervention found"
            await teleport(0.0, 19.0)
            await sim_step(1.5)
            res = await rover.checkpoint_reached()
            assert res.reached and res.next_checkpoint_sequence == 2 and not res.mission_completed
            assert (await rover.checkpoints()).latest_scanned_checkpoint == 1
            await rover.stop()  # stop first, then report the final checkpoint
            await teleport(10.0, 20.0)
            await sim_step(1.5)
            res = await rover.checkpoint_reached()
            assert res.reached and res.mission_completed
            with pytest.raises(MissionNotStarted):
                await rover.control(0.0, 0.0)
            rides = await rover.missions_history()
            assert rides[-1]["success"] is True
            assert (await rover.status())["browser_ready"] is True
        await sim_http.aclose()

    asyncio.run(run())


def test_frame_none_on_503(server):
    async def run() -> None:
        async with httpx.AsyncClient(base_url=server.url) as h, EarthRoverClient(server.url) as rover:
            await h.post("/sim/reset")
            await rover.start_mission()
            await h.post("/sim/step", json={"seconds": 0.5})
            await h.post("/sim/faults", json={"kind": "frames_503", "duration_s": 2})
            assert await rover.frame() is None

    asyncio.run(run())


def test_unreachable_rover_raises_after_retries():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]  # closed again: nothing listens there

    async def run() -> None:
        async with EarthRoverClient(f"http://127.0.0.1:{port}", timeout_s=1, retries=1, backoff_s=0.01) as rover:
            with pytest.raises(RoverUnavailable):
                await rover.telemetry()

    asyncio.run(run())
