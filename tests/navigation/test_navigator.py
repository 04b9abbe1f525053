"""The navigator loop against a scripted fake rover: every exit path ends with a stop, and the checkpoint
protocol (start-mission gating, 400 "too far", stop before the final report)."""

from __future__ import annotations

import asyncio
import math

import numpy as np
import pytest

from genie.geometry.robots import get_profile
from genie.navigation import Navigator, NavigatorConfig, Target
from tests.navigation.fakes import (
    ORIGIN,
    PROFILE,
    Boom,
    EdgeAhead,
    FakeClock,
    FakeRover,
    OpenGround,
    PinnedRover,
    Wall,
    WalledRover,
    assert_ends_stopped,
    make,
    run,
)


def test_completes_stops_before_final_report_and_starts_gated_mission():
    nav, rover, _ = make(rover_kw={"checkpoints_enu": ((0.0, 8.0), (6.0, 14.0))})
    r = run(nav)
    assert r.status == "completed" and r.checkpoints_reached == 2 and r.sdk_mission
    assert any(e["event"] == "mission_started" for e in r.events)
    # the last command that got through before the final report was a stop, and the robot was not moving
    final_report = rover.reports[-1]
    before = [c for c in rover.controls if c[0] <= final_report]
    assert before[-1][1:] == (0.0, 0.0)
    assert r.stopped_before_final_report and r.stop_sent
    assert rover.v == 0.0
    # the navigator kept streaming commands at ~10 Hz while moving
    times = [t for t, lin, _ in rover.controls if lin > 0]
    assert len(times) > 20 and np.median(np.diff(times)) == pytest.approx(0.1, abs=0.02)


def test_too_far_keeps_approaching_and_learns_the_radius():
    nav, rover, _ = make(rover_kw={"checkpoints_enu": ((0.0, 15.0),)}, checkpoint_radius_m=15.0)
    rover.too_far_first = 1
    r = run(nav)
    assert r.status == "completed"
    too_far = [e for e in r.events if e["event"] == "checkpoint_too_far"]
    assert too_far and nav.radius_known == 6.0
    first_refusal = rover.reports[0]
    assert any(lin > 0 for t, lin, _ in rover.controls if t > first_refusal)  # drove on after the 400
    assert_ends_stopped(rover)


def test_local_mission_when_sdk_has_none():
    target = Target(1, *ORIGIN.to_latlon(0.0, 8.0), radius_m=3.0)
    clock = FakeClock()
    rover = FakeRover(clock, gated=False, sdk_mission=False)
    nav = Navigator(rover, OpenGround(), PROFILE, NavigatorConfig(time_limit_s=60), targets=[target], clock=clock)
    r = run(nav)
    assert r.status == "completed" and not r.sdk_mission and rover.reports == []
    assert math.hypot(rover.x, rover.y - 8.0) < 3.0
    assert_ends_stopped(rover)


def test_cancel_ends_stopped():
    nav, rover, clock = make(rover_kw={"checkpoints_enu": ((0.0, 80.0),)})

    async def go():
        task = asyncio.create_task(nav.run())
        while clock.t < 5.0:
            await asyncio.sleep(0)
        assert rover.v > 0  # it was driving
        nav.cancel()
        return await task

    r = asyncio.run(go())
    assert r.status == "cancelled"
    assert_ends_stopped(rover)


def test_task_cancellation_ends_stopped():
    nav, rover, clock = make(rover_kw={"checkpoints_enu": ((0.0, 80.0),)})

    async def go():
        task = asyncio.create_task(nav.run())
        while clock.t < 5.0:
            await asyncio.sleep(0)
        task.cancel()
        with pytest.raises(asyncio.CancelledError):
            await task

    asyncio.run(go())
    assert nav.result.status == "cancelled"
    assert_ends_stopped(rover)


def test_exception_in_perception_ends_stopped():
    nav, rover, _ = make(model=Boom())
    r = run(nav)
    assert r.status == "error" and "perception crashed" in r.message
    assert_ends_stopped(rover)


def test_lost_link_ends_with_a_stop_attempt():
    nav, rover, _ = make(rover_kw={"checkpoints_enu": ((0.0, 80.0),)}, link_timeout_s=3.0)
    rover.fail_after = 4.0
    r = run(nav)
    assert r.status == "lost_link"
    assert_ends_stopped(rover)  # attempted (the link is down; the SDK's watchdog is the backstop)


def test_stale_frames_hold_then_end_stopped():
    nav, rover, _ = make(rover_kw={"checkpoints_enu": ((0.0, 80.0),)}, stale_frame_abort_s=6.0)
    rover.freeze_frames_after = 4.0
    r = run(nav)
    assert r.status == "stale_frames"
    held = [c for c in rover.controls if 4.0 + nav.cfg.exits.stale_frame_stop_s + 0.3 < c[0]]
    assert held and all(c[1:] == (0.0, 0.0) for c in held)  # held still while frames were stale
    assert_ends_stopped(rover)


def test_time_limit_ends_stopped():
    nav, rover, _ = make(rover_kw={"checkpoints_enu": ((0.0, 80.0),)}, time_limit_s=6.0)
    r = run(nav)
    assert r.status == "timeout" and r.checkpoints_reached == 0
    assert_ends_stopped(rover)


def test_flip_ends_stopped():
    nav, rover, _ = make(rover_kw={"checkpoints_enu": ((0.0, 80.0),)})
    rover.flipped = True
    r = run(nav)
    assert r.status == "flipped" and r.flipped
    assert_ends_stopped(rover)


def test_collision_guard_and_stuck_without_operator_ends_stopped():
    nav, rover, _ = make(model=Wall(), time_limit_s=400.0)
    r = run(nav)
    assert r.status == "stuck" and r.interventions_requested == 1
    assert r.guard_stops >= 1 and r.recoveries >= 2
    assert all(lin <= 0.0 for _, lin, _ in rover.controls)  # never drove into the wall
    kinds = [e.get("behaviour") for e in r.events if e["event"] == "stuck"]
    assert kinds[0] == "scan" and "backtrack" in kinds and "branch" in kinds
    assert_ends_stopped(rover)


@pytest.mark.parametrize("stuck_margin", [1.0, 4.0])
def test_stuck_inside_the_radius_reports_the_checkpoint_there(stuck_margin):
    # 12 m from a 15 m checkpoint and nowhere to go: inside the circle, so take it (not only 4 m inside)
    nav, rover, _ = make(
        model=Wall(), time_limit_s=200.0, rover_kw={"checkpoints_enu": ((0.0, 12.0),)},
        checkpoint_radius_m=15.0, checkpoint_stuck_margin_m=stuck_margin,
    )  # fmt: skip
    rover.accept_m = 15.0
    r = run(nav)
    if stuck_margin == 1.0:
        assert r.status == "completed" and r.recoveries >= 1 and len(rover.reports) == 1
    else:  # reporting 4 m inside only: never reported, stuck
        assert r.status == "stuck" and rover.reports == []
    assert all(lin <= 0.0 for _, lin, _ in rover.controls)
    assert_ends_stopped(rover)


@pytest.mark.slow
def test_operator_intervention_callback_resumes():
    calls = []

    async def operator(info: dict) -> bool:
        calls.append(info)
        nav.model = OpenGround()  # the operator cleared the way
        return True

    nav, rover, _ = make(model=Wall(), time_limit_s=400.0, rover_kw={"checkpoints_enu": ((0.0, 8.0),)})
    nav.on_intervention = operator
    r = run(nav)
    assert calls and r.status == "completed"
    assert_ends_stopped(rover)


def test_hold_sends_stops_and_release_drives_again():
    nav, rover, clock = make(rover_kw={"checkpoints_enu": ((0.0, 80.0),)})

    async def go():
        task = asyncio.create_task(nav.run())
        while clock.t < 5.0:
            await asyncio.sleep(0)
        assert rover.v > 0
        nav.hold("paused")
        t_hold = clock.t
        while clock.t < t_hold + 3.0:
            await asyncio.sleep(0)
        held = [(lin, ang) for t, lin, ang in rover.controls if t > t_hold + 0.05]
        y_held = rover.y
        nav.release()
        t_rel = clock.t
        while clock.t < t_rel + 3.0:
            await asyncio.sleep(0)
        nav.cancel()
        return await task, held, y_held, t_rel

    r, held, y_held, t_rel = asyncio.run(go())
    assert held and all(c == (0.0, 0.0) for c in held)  # every tick while held was a stop
    assert any(lin > 0 for t, lin, _ in rover.controls if t > t_rel)  # drove again after release
    assert rover.y > y_held
    kinds = [e["event"] for e in r.events]
    assert "hold" in kinds and "release" in kinds
    assert_ends_stopped(rover)


def test_hold_with_override_passes_teleop_through_and_falls_back_to_stop():
    nav, rover, clock = make(rover_kw={"checkpoints_enu": ((0.0, 80.0),)})
    from genie.navigation.control.commands import Command

    teleop: list[Command | None] = [Command(0.3, 0.5, "teleop")]

    async def go():
        task = asyncio.create_task(nav.run())
        while clock.t < 2.0:
            await asyncio.sleep(0)
        nav.hold("intervention", lambda: teleop[0])
        t0 = clock.t
        while clock.t < t0 + 1.0:
            await asyncio.sleep(0)
        teleop[0] = None  # dead man: nothing fresh → stop
        t1 = clock.t
        while clock.t < t1 + 1.0:
            await asyncio.sleep(0)
        nav.cancel()
        return await task, t0, t1

    r, t0, t1 = asyncio.run(go())
    during = [(lin, ang) for t, lin, ang in rover.controls if t0 + 0.05 < t < t1]
    after = [(lin, ang) for t, lin, ang in rover.controls if t > t1 + 0.05]
    assert during and all(c == (0.3, 0.5) for c in during)
    assert after and all(c == (0.0, 0.0) for c in after)
    assert r.checkpoints_reached == 0
    assert_ends_stopped(rover)


def test_start_index_resumes_a_mission_file_run_after_the_reached_checkpoints():
    targets = [
        Target(1, *ORIGIN.to_latlon(0.0, 60.0), radius_m=3.0),
        Target(2, *ORIGIN.to_latlon(0.0, 8.0), radius_m=3.0),
    ]
    clock = FakeClock()
    rover = FakeRover(clock, gated=False, sdk_mission=False)
    cfg = NavigatorConfig(time_limit_s=60)
    nav = Navigator(rover, OpenGround(), PROFILE, cfg, targets=targets, clock=clock, start_index=1)
    r = run(nav)
    assert r.status == "completed" and r.checkpoints_reached == 2
    assert math.hypot(rover.x, rover.y - 8.0) < 3.0  # drove to the second checkpoint, not the first
    assert_ends_stopped(rover)


def test_a_failing_cycle_hook_does_not_end_the_run():
    nav, rover, _ = make(rover_kw={"checkpoints_enu": ((0.0, 8.0),)})

    def hook(_info):
        raise ValueError("viewer bug")

    nav.on_cycle = hook
    r = run(nav)
    assert r.status == "completed"
    assert [e["event"] for e in r.events].count("cycle_hook_failed") == 1
    assert_ends_stopped(rover)


def _walled_run(route_enabled: bool):
    """Checkpoint 30 m north behind a remembered wall (dead ends) from x = -30 to 10 m: the way round is
    past its east end, out of the BEV planner's ±4 m view from the straight line."""
    from genie.navigation.mapping.route import RouteConfig

    nav, rover, _ = make(
        rover_kw={"checkpoints_enu": ((0.0, 30.0),)},
        time_limit_s=150.0,
        route=RouteConfig(enabled=route_enabled),
    )

    def remember_wall(_info):
        if nav.map is not None and not nav.map.dead_ends:
            for x in np.arange(-30.0, 10.5, 1.5):
                nav.map.mark_dead_end(float(x), 14.0, 1.0)

    nav.on_cycle = remember_wall
    path = []
    orig = rover.telemetry

    async def traced():
        path.append((rover.x, rover.y))
        return await orig()

    rover.telemetry = traced
    return run(nav), rover, np.array(path)


@pytest.mark.slow
def test_the_route_over_the_remembered_map_leads_round_a_wall_the_bev_cannot_see_past():
    r, rover, path = _walled_run(True)
    assert r.status == "completed", r.message
    assert r.recoveries == 0
    crossing = path[np.argmin(np.abs(path[:, 1] - 14.0))]
    assert crossing[0] > 10.0  # it passed the wall's line beyond its end
    assert_ends_stopped(rover)
    # without the route the same navigator meets the wall head-on and has to recover (or never arrives)
    r2, _, _ = _walled_run(False)
    # measured: 1 recovery and 82 s against none and 67 s with the route
    assert r2.status != "completed" or (r2.recoveries > r.recoveries and r2.elapsed_s > 1.1 * r.elapsed_s)


@pytest.mark.slow
def test_a_stall_against_what_the_camera_missed_is_a_collision_and_recovery_goes_round():
    clock = FakeClock()
    rover = WalledRover(clock, checkpoints_enu=((0.0, 10.0),))
    nav = Navigator(rover, OpenGround(), PROFILE, NavigatorConfig(time_limit_s=240.0), clock=clock)
    events = []
    nav.on_event = lambda e: events.append(e) if isinstance(e, dict) else None
    res = run(nav)
    stalls = [e for e in res.events if e["event"] == "stall"]
    assert stalls and res.stalls >= 1
    first = next(e for e in res.events if e["event"] == "stuck")
    assert first["reason"] == "collision"
    assert stalls[0]["north_m"] > 3.5  # the obstacle is remembered just ahead of the wall contact
    assert res.status == "completed", (res.status, res.message, [e["event"] for e in res.events][-12:])
    assert_ends_stopped(rover)


@pytest.mark.slow
@pytest.mark.parametrize("backoff_m", [0.4, 0.0])
def test_a_robot_pinned_against_a_post_backs_off_before_it_turns(backoff_m):
    clock = FakeClock()
    rover = PinnedRover(clock, checkpoints_enu=((0.0, -10.0),))  # behind: it turns in place first
    cfg = NavigatorConfig(time_limit_s=120.0).with_overrides({"backoff_m": backoff_m})
    res = run(Navigator(rover, OpenGround(), PROFILE, cfg, clock=clock))
    stalls = [e for e in res.events if e["event"] == "stall"]
    if backoff_m == 0.0:  # no back-off: every turn is refused, the robot never leaves the post
        assert res.status != "completed" and math.hypot(rover.x, rover.y) < 0.25
        return
    assert stalls and stalls[0]["turning"]  # a refused turn, not a drive, gave it away
    assert res.status == "completed", (res.status, res.message, [e["event"] for e in res.events][-12:])
    reversed_first = [c for c in rover.controls if c[1] < 0]
    assert reversed_first and reversed_first[0][0] < 30.0  # it backed off within seconds, not after scans
    assert_ends_stopped(rover)


@pytest.mark.parametrize("mode", ["stop-and-go", "continuous"])
def test_under_the_collision_guard_the_robot_may_turn_toward_the_open_way_but_not_drive(mode):
    from genie.navigation.control.commands import ControlConfig

    clock = FakeClock()
    rover = FakeRover(clock, checkpoints_enu=((-6.0, 12.0),))
    cfg = NavigatorConfig(time_limit_s=120.0, control=ControlConfig(mode=mode))
    nav = Navigator(rover, EdgeAhead(rover), PROFILE, cfg, clock=clock)
    r = run(nav)
    assert r.guard_stops >= 1
    assert r.status == "completed", (r.status, r.message)
    # it turned out of the guard at once (held still, it waited 30 s for the no-progress detector and
    # a scan, each time the guard came back): 13 m in well under a minute
    first_move = next(t for t, lin, _ in rover.controls if lin > 0)
    assert first_move < 10.0 and r.reached_times_s[0] < 45.0, r.reached_times_s
    turns = [e for e in rover.controls if e[1] == 0.0 and e[2] != 0.0 and e[0] < first_move]
    assert turns and turns[0][2] > 0  # toward the open side (left)
    assert_ends_stopped(rover)


@pytest.mark.parametrize(
    ("profile", "heights", "cut_m"),
    [("earth_rover_mini", 32.0, 4.8), ("earth_rover_zero", 32.0, None), ("earth_rover_mini", None, None)],
)
def test_ground_too_far_ahead_for_a_low_camera_is_left_unobserved(profile, heights, cut_m):
    """The Mini's camera sits 0.15 m up: ground 5–8 m ahead lies within a few image rows of the horizon,
    and the classical model read the far road and the sidewalk past a crossing there as walls, which the
    map remembered and the route went round (onto the road). Beyond 32 camera heights the BEV is
    unobserved now: 4.8 m for the Mini, the whole 8 m BEV for the ERZ's 0.25 m camera."""
    clock = FakeClock()
    rover = FakeRover(clock, checkpoints_enu=((0.0, 8.0),))
    prof = get_profile(profile)
    nav = Navigator(
        rover, OpenGround(), prof, NavigatorConfig(time_limit_s=60.0, far_view_heights=heights), clock=clock
    )
    bevs = []
    nav.on_cycle = lambda info: bevs.append(info.bev)
    run(nav)
    g = nav.cfg.bev_grid
    xr, yf = g.cell_to_xy(*np.mgrid[0 : g.rows, 0 : g.cols])
    ahead = yf - prof.mount.x_m
    centre = np.abs(xr) < 0.5
    bev = bevs[0]
    assert np.isfinite(bev[centre & (ahead > 1.0) & (ahead < 4.5)]).mean() > 0.95
    far = np.isfinite(bev[centre & (ahead > 5.0) & (ahead < 7.5)]).mean()
    if cut_m is None:
        assert far > 0.95
    else:
        assert far == 0.0
        assert np.isnan(bev[ahead > cut_m + 0.01]).all()


class SlowGround(OpenGround):
    """Open ground, but every frame after the first takes ``delay_s`` to segment (a CPU-bound model)."""

    def __init__(self, delay_s: float) -> None:
        self.delay_s, self.calls = delay_s, 0

    def predict(self, rgb: np.ndarray) -> np.ndarray:
        import time

        self.calls += 1
        if self.calls > 1:
            time.sleep(self.delay_s)
        return super().predict(rgb)


def _gaps_while_driving(rover: FakeRover) -> list[float]:
    """Gaps between commands from the first drive command to the last command before the final stop."""
    ts = [t for t, _lin, _ang in rover.control_attempts]
    first = next(i for i, (_t, lin, _a) in enumerate(rover.control_attempts) if lin > 0)
    span = ts[first:-1]
    return [b - a for a, b in zip(span[:-1], span[1:], strict=True)]


@pytest.mark.slow
@pytest.mark.parametrize(("concurrent", "refresh"), [(False, None), (False, 0.5), (True, 0.5)])
def test_slow_perception_never_leaves_the_rover_without_a_command_for_long(concurrent, refresh):
    from genie.navigation import RealClock

    clock = RealClock()
    rover = FakeRover(clock, checkpoints_enu=((0.0, 60.0),))  # type: ignore[arg-type]
    cfg = NavigatorConfig(
        time_limit_s=6.0, command_refresh_s=refresh, command_hold_s=1.0, perceive_concurrently=concurrent
    )
    model = SlowGround(1.6)
    nav = Navigator(rover, model, PROFILE, cfg, clock=clock)
    r = run(nav)
    assert r.status == "timeout", r.message
    assert_ends_stopped(rover)
    gaps = _gaps_while_driving(rover)
    if refresh is None:  # the loop alone waits for the model: the rover goes without commands for > 1 s
        assert max(gaps) > 1.2, max(gaps)
        return
    if not concurrent:
        assert max(gaps) < 0.8, f"longest gap between commands {max(gaps):.2f} s"
        assert r.commands_refreshed > 0
        # a model slower than command_hold_s: the keeper's repeats end in stops, not in an old drive command
        assert len([c for c in rover.control_attempts if c[1] == 0.0 and c[2] == 0.0]) >= 2
        return
    # perception beside the loop: commands at the tick rate while the model works, planned on every frame
    assert max(gaps) < 0.35, f"longest gap between commands {max(gaps):.2f} s"
    assert r.commands_sent / r.elapsed_s > 6.0, (r.commands_sent, r.elapsed_s)
    assert model.calls >= 3 and r.plans >= 2
