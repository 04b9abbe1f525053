"""Dressing a world with obstacles: street furniture along the paths, trees, pedestrians, a ring of buildings.

Every placement draws from the world's one generator, in a fixed order, so the same seed always
dresses the same world.
"""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np

from genie.sim import materials as M
from genie.sim.path_graph import Graph
from genie.sim.world import World

_PED_COLOURS = [(180, 40, 40), (40, 70, 160), (220, 200, 60), (30, 30, 30), (230, 230, 230), (90, 140, 80)]


def points_along(
    pts: np.ndarray, spacing: float, rng: np.random.Generator, jitter: float = 0.3
) -> Iterator[tuple[float, float, float]]:
    """Points (x, y, tangent yaw) every ~spacing metres along a polyline."""
    seg = np.diff(pts, axis=0)
    lens = np.linalg.norm(seg, axis=1)
    cum = np.concatenate([[0], np.cumsum(lens)])
    total = cum[-1]
    s = spacing * (0.5 + rng.random() * 0.5)
    while s < total - 1.0:
        k = min(np.searchsorted(cum, s) - 1, len(seg) - 1)
        k = max(k, 0)
        f = (s - cum[k]) / max(lens[k], 1e-9)
        p = pts[k] + f * seg[k]
        yield float(p[0]), float(p[1]), math.atan2(seg[k][1], seg[k][0])
        s += spacing * (1 + jitter * (rng.random() * 2 - 1))


def dress_path(world: World, rng: np.random.Generator, pts: np.ndarray, width: float, clutter: float) -> None:
    """Poles, benches, bins and bikes beside a path; with clutter > 0 some stand on its edge."""
    for x, y, yaw in points_along(pts, 18.0 / max(clutter, 0.2), rng):
        side = 1 if rng.random() < 0.5 else -1
        nx, ny = -math.sin(yaw) * side, math.cos(yaw) * side
        kind = rng.choice(["pole", "pole", "bench", "bin", "bike", "bollard"])
        off = width / 2 + 0.45
        if rng.random() < 0.25 * clutter:
            off = width / 2 - 0.35  # on the path's edge: something to avoid
        ox, oy = x + nx * off, y + ny * off
        if kind == "pole":
            world.cylinders.add(ox, oy, 0.06, 3.5 + rng.random(), (90, 92, 96), "pole")
        elif kind == "bin":
            world.cylinders.add(ox, oy, 0.28, 0.9, (40, 90, 55) if rng.random() < 0.5 else (70, 70, 72), "bin")
        elif kind == "bollard":
            world.cylinders.add(ox, oy, 0.09, 0.8, (50, 50, 52), "bollard")
        elif kind == "bench":
            bx, by = x + nx * (off + 0.1), y + ny * (off + 0.1)
            world.boxes.add(bx, by, 1.7, 0.5, yaw, 0.45, (120, 82, 50), "bench")
            world.boxes.add(bx + nx * 0.22, by + ny * 0.22, 1.7, 0.08, yaw, 0.85, (110, 75, 45), "bench")
        else:
            colour = tuple(int(c) for c in rng.integers(20, 200, 3))
            world.boxes.add(ox, oy, 1.7, 0.07, yaw + rng.normal(0, 0.2), 1.0, colour, "bike")


def scatter_trees(world: World, rng: np.random.Generator, n: int, on: tuple[int, ...] = (M.GRASS,)) -> None:
    x0, x1, y0, y1 = world.extent
    placed = 0
    for _ in range(n * 6):
        if placed >= n:
            break
        x, y = rng.uniform(x0 + 3, x1 - 3), rng.uniform(y0 + 3, y1 - 3)
        # keep 1.5 m off any path so trunks don't stand on the walkway
        near = world.material_at(np.array([x, x + 1.5, x - 1.5, x, x]), np.array([y, y, y, y + 1.5, y - 1.5]))
        if not np.all(np.isin(near, on)):
            continue
        h = 2.0 + rng.random() * 2.0
        world.cylinders.add(x, y, 0.12 + rng.random() * 0.12, h + 0.8, (82, 62, 44), "trunk")
        g = int(rng.integers(70, 120))
        world.spheres.add(x, y, h + 1.4, 1.4 + rng.random() * 1.2, (40, g, 38))
        placed += 1


def scatter_pedestrians(world: World, rng: np.random.Generator, graph: Graph, n: int) -> None:
    edges = [e for e in graph.edges if e[3] in (M.PAVED, M.SIDEWALK, M.GRAVEL, M.PLAZA, M.DIRT)]
    for _ in range(n if edges else 0):
        _i, _j, width, _m, pts = edges[int(rng.integers(len(edges)))]
        k = int(rng.integers(len(pts) - 1))
        a, b = pts[k], pts[min(len(pts) - 1, k + max(1, len(pts) // 3))]
        if np.linalg.norm(b - a) < 4:
            continue
        d = (b - a) / np.linalg.norm(b - a)
        lat = np.array([-d[1], d[0]]) * rng.uniform(-0.3, 0.3) * width
        colour = _PED_COLOURS[int(rng.integers(len(_PED_COLOURS)))]
        world.pedestrians.add(tuple(a + lat), tuple(b + lat), rng.uniform(0.8, 1.4), rng.uniform(0, 100), colour)


def buildings_ring(world: World, rng: np.random.Generator, margin: float) -> None:
    """A ring of buildings near the map edge so the horizon is not empty grass."""
    x0, x1, y0, y1 = world.extent
    for side in range(4):
        pos = (x0 if side < 2 else y0) + margin
        end = (x1 if side < 2 else y1) - margin
        while pos < end:
            length = rng.uniform(15, 35)
            depth = rng.uniform(10, 16)
            h = rng.uniform(7, 20)
            c = int(rng.integers(120, 190))
            colour = (c, int(c * rng.uniform(0.8, 0.95)), int(c * rng.uniform(0.7, 0.9)))
            cx = pos + length / 2
            if side == 0:
                world.boxes.add(cx, y0 + margin / 2, length, depth, 0, h, colour, "building")
            elif side == 1:
                world.boxes.add(cx, y1 - margin / 2, length, depth, 0, h, colour, "building")
            elif side == 2:
                world.boxes.add(x0 + margin / 2, cx, length, depth, math.pi / 2, h, colour, "building")
            else:
                world.boxes.add(x1 - margin / 2, cx, length, depth, math.pi / 2, h, colour, "building")
            pos += length + rng.uniform(3, 10)


def street_trees(world: World, rng: np.random.Generator, paths: list[tuple[np.ndarray, float]]) -> None:
    """Street trees in the kerbside band of the city's sidewalks."""
    for pts, w in paths:
        for x, y, yaw in points_along(pts, 30.0, rng):
            side = 1 if rng.random() < 0.5 else -1
            off = w / 2 - 0.45
            tx, ty = x - math.sin(yaw) * side * off, y + math.cos(yaw) * side * off
            if world.material_at(tx, ty) == M.SIDEWALK:
                world.cylinders.add(tx, ty, 0.15, 3.0, (82, 62, 44), "trunk")
                world.spheres.add(tx, ty, 4.4, 1.8, (45, 100, 40))
