"""The route over the remembered map: around what is known to be blocked, along what is known to be free,
through dead ends never, and None when the known map walls the goal off."""

from __future__ import annotations

import math

import numpy as np

from genie.navigation.mapping.local_map import LocalMap
from genie.navigation.mapping.route import Route, RouteConfig, RoutePlanner


def paint(
    m: LocalMap, x0: float, y0: float, x1: float, y1: float, value: float, weight: float = 3.0, range_m: float = 2.0
) -> None:
    """Pretend the camera saw [x0, x1] × [y0, y1] with this traversability ``weight`` times, from ``range_m``."""
    ix0, iy0 = m.cell(x0, y0)
    ix1, iy1 = m.cell(x1, y1)
    m.trav_sum[iy0 : iy1 + 1, ix0 : ix1 + 1] = value * weight
    m.count[iy0 : iy1 + 1, ix0 : ix1 + 1] = weight
    m.nearest[iy0 : iy1 + 1, ix0 : ix1 + 1] = range_m


def new_map() -> LocalMap:
    return LocalMap(size_m=120.0, resolution_m=0.5)


def test_open_ground_gives_the_straight_line():
    route = RoutePlanner().plan(new_map(), (0.0, 0.0), (0.0, 30.0))
    assert route is not None
    assert math.isclose(route.length_m, 30.0, rel_tol=0.03)
    assert route.unknown_fraction > 0.9
    assert np.max(np.abs(route.path_xy[:, 0])) < 1.0


def test_goes_around_a_seen_wall_through_its_gap():
    m = new_map()
    paint(m, -30.0, 10.0, 20.0, 11.0, 0.0)  # a wall across the way, open beyond x = 20
    route = RoutePlanner().plan(m, (0.0, 0.0), (0.0, 30.0))
    assert route is not None
    assert route.length_m > 45.0  # out to the gap and back: much longer than the 30 m line
    crossing = route.path_xy[np.argmin(np.abs(route.path_xy[:, 1] - 10.5))]
    assert crossing[0] > 20.0  # it crosses the wall's line only past its end
    # and never on a blocked cell
    on_wall = (np.abs(route.path_xy[:, 1] - 10.5) < 0.5) & (route.path_xy[:, 0] < 20.0)
    assert not on_wall.any()


def test_prefers_a_seen_path_over_unknown_ground_for_a_modest_detour():
    m = new_map()
    # a known free path that bends out 6 m and back; everything else unseen
    paint(m, -0.5, 0.0, 0.5, 8.0, 1.0)
    paint(m, -0.5, 8.0, 6.5, 9.0, 1.0)
    paint(m, 5.5, 8.0, 6.5, 22.0, 1.0)
    paint(m, -0.5, 21.0, 6.5, 22.0, 1.0)
    paint(m, -0.5, 21.0, 0.5, 30.0, 1.0)
    route = RoutePlanner().plan(m, (0.0, 0.0), (0.0, 30.0))
    assert route is not None
    mid = route.path_xy[np.argmin(np.abs(route.path_xy[:, 1] - 15.0))]
    assert mid[0] > 5.0  # along the known path, not straight through the unseen middle
    assert route.unknown_fraction < 0.2
    # a far more expensive unknown makes no difference; a cheap one takes the short cut
    cheap = RoutePlanner(RouteConfig(unknown_cost=1.05)).plan(m, (0.0, 0.0), (0.0, 30.0))
    assert cheap is not None and abs(cheap.path_xy[np.argmin(np.abs(cheap.path_xy[:, 1] - 15.0))][0]) < 1.0


def test_dead_ends_are_impassable_and_the_trail_is_free():
    m = new_map()
    paint(m, -30.0, 10.0, 30.0, 11.0, 0.0)  # a seen wall the whole width of the window ...
    m.mark_dead_end(40.0, 10.5, 8.0)  # ... and a dead end where it ends on the right
    assert RoutePlanner(RouteConfig(margin_m=12.0, walled_cost=None)).plan(m, (0.0, 0.0), (0.0, 30.0)) is None
    # having driven through the wall (the camera was wrong there) opens it
    for y in np.arange(0.0, 14.0, 0.6):
        m.visit(0.0, float(y))
    route = RoutePlanner(RouteConfig(margin_m=12.0)).plan(m, (0.0, 0.0), (0.0, 30.0))
    assert route is not None and route.length_m < 32.0


def test_walled_off_the_route_still_follows_known_paths_and_crosses_the_thinnest_wall():
    """A known path leads east then north to the goal, but its last stretch is painted shut (2 m, seen
    close) and the ground all round reads blocked: no open route. The fallback crosses the 2 m strip at
    the end of the path rather than the 8 m of blocked ground straight toward the goal."""
    m = new_map()
    paint(m, -20.0, -2.0, 20.0, 40.0, 0.0)  # everything seen blocked ...
    paint(m, -0.5, -0.5, 12.5, 0.5, 1.0)  # ... but a path east
    paint(m, 11.5, -0.5, 12.5, 20.0, 1.0)  # ... and north
    paint(m, 11.5, 20.0, 12.5, 22.0, 0.0)  # shut for 2 m
    paint(m, -0.5, 22.0, 12.5, 23.0, 1.0)  # then open west to the goal
    paint(m, -0.5, 23.0, 0.5, 30.0, 1.0)
    walled = RoutePlanner(RouteConfig(margin_m=12.0)).plan(m, (0.0, 0.0), (0.0, 30.0))
    assert walled is None  # off by default
    route = RoutePlanner(RouteConfig(margin_m=12.0, walled_cost=40.0)).plan(m, (0.0, 0.0), (0.0, 30.0))
    assert route is not None
    assert route.length_m > 50.0  # round by the known path (east 12, north 23, west 12, north 7) ...
    mid = route.path_xy[np.argmin(np.abs(route.path_xy[:, 1] - 10.0))]
    assert mid[0] > 11.0  # ... not straight across the blocked middle
    # dead ends stay closed even then
    m.mark_dead_end(12.0, 21.0, 2.5)
    around = RoutePlanner(RouteConfig(margin_m=12.0, walled_cost=40.0)).plan(m, (0.0, 0.0), (0.0, 30.0))
    assert around is None or not (np.hypot(around.path_xy[:, 0] - 12.0, around.path_xy[:, 1] - 21.0) < 2.0).any()


def test_route_geometry_helpers():
    r = Route(np.array([[0.0, 0.0], [0.0, 10.0], [10.0, 10.0]]), 20.0, 0.0)
    assert r.progress_of((0.5, 9.0)) == 10.0
    assert r.ahead_of((0.5, 9.0), 10.0) == (10.0, 10.0)
    # a route that dips round something first: the point 5 m along it is only 3.9 m from the robot,
    # beside it; the goal is the first point past that which is 5 m away too
    dip = np.array([[0.0, 0.0], [0.0, -2.0], [3.0, -2.0], [3.0, 0.0], [20.0, 0.0]])
    dense = np.concatenate([np.linspace(a, b, 21)[:-1] for a, b in zip(dip[:-1], dip[1:], strict=True)] + [dip[-1:]])
    dipped = Route(dense, 24.0, 0.0)
    gx, gy = dipped.ahead_of((0.0, 0.5), 5.0)
    assert gy == 0.0 and 4.9 < gx < 6.0 and math.hypot(gx, gy - 0.5) >= 5.0
    assert dipped.ahead_of((19.0, 0.0), 5.0) == (20.0, 0.0)  # near the end: the goal itself
    assert r.point_at(100.0) == (10.0, 10.0)
    assert math.isclose(r.remaining_m((0.1, 0.1)), 20.0)


def test_keeps_the_previous_route_until_it_is_blocked_or_clearly_worse():
    m = new_map()
    paint(m, -30.0, 10.0, 30.0, 11.0, 0.0)
    paint(m, 3.0, 10.0, 5.0, 11.0, 1.0)  # a gap a little to the side
    planner = RoutePlanner()

    def crossing_x(route: Route) -> float:
        return float(route.path_xy[np.argmin(np.abs(route.path_xy[:, 1] - 10.5))][0])

    first = planner.plan(m, (0.0, 0.0), (0.0, 30.0))
    assert first is not None and 2.5 < crossing_x(first) < 5.5
    # a gap opens straight ahead: a few per cent shorter, not worth turning for
    paint(m, -1.0, 10.0, 1.0, 11.0, 1.0)
    assert abs(crossing_x(planner.plan(m, (0.0, 1.0), (0.0, 30.0)))) < 1.0  # the best, planned afresh
    kept = planner.plan(m, (0.0, 1.0), (0.0, 30.0), previous=first)
    assert kept is not None and 2.5 < crossing_x(kept) < 5.5
    # the side gap closes: the route moves to the straight one
    paint(m, 3.0, 10.0, 5.0, 11.0, 0.0)
    moved = planner.plan(m, (0.0, 1.0), (0.0, 30.0), previous=kept)
    assert moved is not None and abs(crossing_x(moved)) < 1.0
    # a route to another goal is never kept
    other = planner.plan(m, (0.0, 1.0), (20.0, 30.0), previous=moved)
    assert other is not None and math.hypot(*(other.path_xy[-1] - (20.0, 30.0))) < 1e-6


def test_a_wall_seen_only_from_afar_is_dear_not_closed_until_seen_close():
    """The BEV's far rows (and a lamp's fading cone at night) can paint a narrow path shut; that is a
    price to pay, and a close view makes it a wall."""
    m = new_map()
    paint(m, -30.0, 10.0, 30.0, 11.0, 0.0, range_m=7.0)  # blocked across the whole window, seen from 7 m
    route = RoutePlanner(RouteConfig(margin_m=12.0)).plan(m, (0.0, 0.0), (0.0, 30.0))
    assert route is not None and route.length_m < 32.0  # straight through the far-seen "wall"
    paint(m, -30.0, 10.0, 30.0, 11.0, 0.0, range_m=2.0)  # now seen from 2 m: a wall
    assert RoutePlanner(RouteConfig(margin_m=12.0, walled_cost=None)).plan(m, (0.0, 0.0), (0.0, 30.0)) is None
    # with a gap to the side, the far-seen wall still costs enough to prefer a seen-free gap nearby
    m2 = new_map()
    paint(m2, -30.0, 10.0, 30.0, 11.0, 0.0, range_m=7.0)
    paint(m2, 3.0, 10.0, 5.0, 11.0, 1.0, range_m=7.0)
    via = RoutePlanner().plan(m2, (0.0, 0.0), (0.0, 30.0))
    assert via is not None
    assert 2.5 < float(via.path_xy[np.argmin(np.abs(via.path_xy[:, 1] - 10.5))][0]) < 5.5
