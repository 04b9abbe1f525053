"""Procedural worlds from a seed: campus, park and city layouts built on a path graph.

Every layout is first a graph of path centrelines (nodes, edges with a width, a material and an
optional curved polyline) so that the mission route is a shortest path on that graph and its GPS
checkpoints are real places on walkable ground. The graph is then painted into the material raster
and dressed with obstacles along the paths. The same seed always gives the same world.
"""

from __future__ import annotations

import math

import numpy as np

from genie.geometry.geo import LocalFrame
from genie.sim import materials as M
from genie.sim.dressing import dress_path, scatter_pedestrians, scatter_trees, street_trees
from genie.sim.layouts import campus, city, park
from genie.sim.path_graph import Graph
from genie.sim.shadows import cast_shadows
from genie.sim.world import World

__all__ = ["LAYOUTS", "Graph", "cast_shadows", "generate"]

LAYOUTS = ("campus", "park", "city")


def _new_world(
    size_m: float, resolution_m: float, background: int, origin: tuple[float, float], name: str, seed: int
) -> World:
    n = round(size_m / resolution_m)
    return World(
        material=np.full((n, n), background, np.uint8),
        resolution_m=resolution_m,
        x0=-size_m / 2,
        y0=-size_m / 2,
        frame=LocalFrame(*origin),
        background=background,
        name=name,
        seed=seed,
    )


def _paths_for_dressing(graph: Graph) -> list[tuple[np.ndarray, float]]:
    return [(pts, w) for _i, _j, w, m, pts in graph.edges if m not in (M.CROSSWALK,)]


def generate(
    layout: str,
    seed: int,
    size_m: float = 200.0,
    resolution_m: float = 0.05,
    origin: tuple[float, float] = (51.4988, -0.1749),
    pedestrians: int = 6,
    clutter: float = 1.0,
    density: float = 1.0,
    puddles: float = 1.0,
    trees: int = 60,
    n_checkpoints: int | None = None,
    name: str | None = None,
    layout_params: dict | None = None,
) -> World:
    """Build a world. ``clutter`` scales obstacles by the paths (and how many stand on their edges);
    ``layout_params`` are the layout's own knobs (``dead_ends``, ``closed_streets``, ``surface``), whose
    defaults give the worlds built without them."""
    if layout not in LAYOUTS:
        raise ValueError(f"unknown layout {layout!r}; known: {', '.join(LAYOUTS)}")
    rng = np.random.default_rng(seed)
    world = _new_world(size_m, resolution_m, M.GRASS, origin, name or f"{layout}-{seed}", seed)
    params = {"density": density, "puddles": puddles, **(layout_params or {})}
    graph, waypoints = {"campus": campus, "park": park, "city": city}[layout](world, rng, params)
    for pts, w in _paths_for_dressing(graph):
        dress_path(world, rng, pts, w, clutter)
    if layout != "city":
        scatter_trees(world, rng, trees)
    else:
        street_trees(world, rng, _paths_for_dressing(graph))
    scatter_pedestrians(world, rng, graph, pedestrians)
    _clear_route_start(world, graph, waypoints)
    route = np.vstack(
        [
            graph.shortest(a, b) if k == 0 else graph.shortest(a, b)[1:]
            for k, (a, b) in enumerate(zip(waypoints[:-1], waypoints[1:], strict=True))
        ]
    )
    world.route_xy = route
    world.checkpoints_xy = _checkpoints(route, np.array([graph.nodes[i] for i in waypoints[1:]]), n_checkpoints)
    world.start_xy = tuple(route[0])
    ahead = route[min(len(route) - 1, _index_at(route, 3.0))]
    world.start_yaw = math.atan2(ahead[1] - route[0][1], ahead[0] - route[0][0])
    world.graph = graph  # type: ignore[attr-defined]
    world.invalidate()
    return world


def _index_at(route: np.ndarray, dist: float) -> int:
    cum = np.concatenate([[0], np.cumsum(np.linalg.norm(np.diff(route, axis=0), axis=1))])
    return int(np.searchsorted(cum, dist))


def _checkpoints(route: np.ndarray, waypoint_xy: np.ndarray, n: int | None) -> np.ndarray:
    """The waypoints themselves, or ``n`` points spread evenly along the route (the last at its end)."""
    if n is None or n == len(waypoint_xy):
        return waypoint_xy
    cum = np.concatenate([[0], np.cumsum(np.linalg.norm(np.diff(route, axis=0), axis=1))])
    targets = cum[-1] * np.arange(1, n + 1) / n
    return np.array([route[min(len(route) - 1, int(np.searchsorted(cum, t)))] for t in targets])


def _clear_route_start(world: World, graph: Graph, waypoints: list[int]) -> None:
    """No obstacle within 2 m of the start: a mission must not begin in a collision."""
    sx, sy = graph.nodes[waypoints[0]]
    c = world.cylinders
    if len(c):
        keep = np.hypot(c.data[:, 0] - sx, c.data[:, 1] - sy) > 2.0 + c.data[:, 2]
        c.data, c.rgb, c.kind = c.data[keep], c.rgb[keep], [k for k, f in zip(c.kind, keep, strict=True) if f]
    b = world.boxes
    if len(b):
        keep = (np.hypot(b.data[:, 0] - sx, b.data[:, 1] - sy) > 2.5 + np.hypot(b.data[:, 2], b.data[:, 3])) | (
            np.array([k == "building" for k in b.kind])
        )
        b.data, b.rgb, b.kind = b.data[keep], b.rgb[keep], [k for k, f in zip(b.kind, keep, strict=True) if f]
    # nor on a puddle (a random puddle spot can be the start node itself): the first path's surface there
    start = waypoints[0]
    surface = next((m for i, j, _w, m, _pts in graph.edges if start in (i, j)), None)
    if surface is not None:
        r, res = 3.0, world.resolution_m
        (iy0, ix0), (iy1, ix1) = world.cell(sx - r, sy - r), world.cell(sx + r, sy + r)
        yy, xx = np.mgrid[int(iy0) : int(iy1) + 1, int(ix0) : int(ix1) + 1]
        near = np.hypot(world.x0 + (xx + 0.5) * res - sx, world.y0 + (yy + 0.5) * res - sy) <= r
        patch = world.material[int(iy0) : int(iy1) + 1, int(ix0) : int(ix1) + 1]
        patch[near & (patch == M.PUDDLE)] = surface
