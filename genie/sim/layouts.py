"""The three layouts' path graphs and ground: a campus loop, a park with a dead end, a city grid.

Each builder paints its paths and surfaces into the world, places what belongs to the layout itself
(buildings, the pond, crosswalks) and returns the graph with the waypoints the mission route visits.
"""

from __future__ import annotations

import math

import numpy as np

from genie.sim import materials as M
from genie.sim.dressing import buildings_ring
from genie.sim.painter import Painter
from genie.sim.path_graph import Graph
from genie.sim.world import World


def campus(world: World, rng: np.random.Generator, p: dict) -> tuple[Graph, list[int]]:
    g = Graph()
    s = world.extent[1] * 0.55
    hx, hy = s * rng.uniform(0.8, 1.0), s * rng.uniform(0.6, 0.8)
    corners = [g.node(-hx, -hy), g.node(hx, -hy), g.node(hx, hy), g.node(-hx, hy)]
    mids = [g.node(0, -hy), g.node(hx, 0), g.node(0, hy), g.node(-hx, 0)]
    ring = [corners[0], mids[0], corners[1], mids[1], corners[2], mids[2], corners[3], mids[3]]
    surface = p.get("surface", M.PAVED)
    for a, b in zip(ring, ring[1:] + ring[:1], strict=True):
        g.edge(a, b, 2.6, surface, curve=rng.uniform(-0.06, 0.06))
    plaza = g.node(rng.uniform(-5, 5), rng.uniform(-5, 5))
    for m in mids:  # spokes meet at the plaza: a multi-way junction
        g.edge(m, plaza, 2.2, surface, curve=rng.uniform(-0.1, 0.1))
    diag = g.node(-hx * 0.45, hy * 0.45)  # a Y junction off a spoke
    g.edge(corners[3], diag, 2.0, M.GRAVEL)
    g.edge(diag, plaza, 2.0, M.GRAVEL)
    dead_ends = int(p.get("dead_ends", 1))
    if dead_ends >= 1:
        spur_end = g.node(hx * 0.5, -hy * 0.35)  # a dead end
        g.edge(mids[1], spur_end, 2.0, M.PAVED, curve=0.1)
    for i in (0, 2)[: max(0, dead_ends - 1)]:  # more: from another side's middle, inward beside its spoke
        mx, my = g.nodes[mids[i]]
        cx, cy = g.nodes[corners[i]]
        end = g.node(0.5 * mx + 0.35 * (cx - mx), 0.5 * my + 0.35 * (cy - my))
        g.edge(mids[i], end, 2.0, surface, curve=rng.uniform(-0.1, 0.1))
    paint = Painter(world)
    for _i, _j, w, m, pts in g.edges:
        paint.polyline(pts, w, m)
    paint.disc(g.nodes[plaza], 7.0, M.PLAZA)
    for _ in range(int(6 * p["density"])):
        paint.blob(
            rng, (rng.uniform(-hx, hx), rng.uniform(-hy, hy)), rng.uniform(1.5, 3), M.MULCH, where=np.array([M.GRASS])
        )
    buildings_ring(world, rng, margin=22.0)
    waypoints = [corners[0], corners[1], corners[2], corners[3], corners[0]]
    return g, waypoints


def park(world: World, rng: np.random.Generator, p: dict) -> tuple[Graph, list[int]]:
    g = Graph()
    s = world.extent[1] * 0.7
    a = g.node(-s, -s * 0.6)
    b = g.node(-s * 0.2, -s * 0.5 + rng.uniform(-5, 5))
    c = g.node(s * 0.35, -s * 0.1)
    d = g.node(s * 0.1, s * 0.45)
    e = g.node(s * 0.75, s * 0.6)
    f = g.node(-s * 0.55, s * 0.35)
    j = lambda: [(rng.uniform(-1, 1) * 8, rng.uniform(-1, 1) * 8)]  # noqa: E731
    for u, v, w, m in [(a, b, 2.8, M.PAVED), (b, c, 2.8, M.PAVED), (c, d, 2.4, M.GRAVEL), (d, e, 2.4, M.PAVED)]:
        mid = (np.array(g.nodes[u]) + np.array(g.nodes[v])) / 2 + np.array(j()[0])
        g.edge(u, v, w, m, via=[tuple(mid)])
    g.edge(b, f, 1.8, M.DIRT, curve=0.15)
    g.edge(f, d, 1.8, M.DIRT, curve=-0.1)
    # the dead-end branch: leaves c toward e (the goal side) and stops at a pond's edge
    dead = g.node(s * 0.6, s * 0.2)
    g.edge(c, dead, 2.2, M.PAVED, curve=0.05)
    paint = Painter(world)
    pond_c = (s * 0.72, s * 0.32)
    paint.ellipse(pond_c, (10.5, 7.5), 20, M.DROP)
    paint.ellipse(pond_c, (9.5, 6.5), 20, M.WATER)
    for _i, _j, w, m, pts in g.edges:
        paint.polyline(pts, w, m)
    paint.ellipse(pond_c, (9.5, 6.5), 20, M.WATER)
    for _ in range(int(8 * p["puddles"])):
        _i, _j, _w, _m, pts = g.edges[int(rng.integers(len(g.edges)))]
        q = pts[int(rng.integers(len(pts)))]
        paint.blob(
            rng, q + rng.normal(0, 0.5, 2), rng.uniform(0.3, 0.8), M.PUDDLE, where=np.array([M.DIRT, M.GRAVEL, M.PAVED])
        )
    buildings_ring(world, rng, margin=16.0)
    return g, [a, b, c, d, e]


def city(world: World, rng: np.random.Generator, p: dict) -> tuple[Graph, list[int]]:
    g = Graph()
    ext = world.extent[1]
    road_h, curb, walk = 3.5, 0.2, 3.0
    xs = [-ext + 12.0]
    while xs[-1] < ext - 40:
        xs.append(xs[-1] + rng.uniform(40, 60))
    ys = list(xs)
    paint = Painter(world)
    world.material[:] = M.ROAD
    nx, ny = len(xs) - 1, len(ys) - 1
    d = road_h + curb + walk / 2
    corner: dict[tuple[int, int, int], int] = {}
    n_closed = max(1, int(nx * p.get("closed_streets", 0.5)))
    closed = {(int(rng.integers(1, nx)), int(rng.integers(0, ny))) for _ in range(n_closed)}  # T junctions
    for bi in range(1, nx):  # a street closed along its whole length would cut the city in two: reopen one
        if all((bi, bj) in closed for bj in range(ny)):
            closed.discard((bi, ny - 1))
    for bi in range(nx):
        for bj in range(ny):
            x0, x1, y0, y1 = xs[bi], xs[bi + 1], ys[bj], ys[bj + 1]
            paint.rect(x0 + road_h, y0 + road_h, x1 - road_h, y1 - road_h, M.CURB)
            paint.rect(x0 + road_h + curb, y0 + road_h + curb, x1 - road_h - curb, y1 - road_h - curb, M.SIDEWALK)
            inner = (x0 + d + walk / 2, y0 + d + walk / 2, x1 - d - walk / 2, y1 - d - walk / 2)
            yard = rng.uniform(0, 4) if rng.random() < 0.5 else 0.0
            if yard:
                paint.rect(*inner, M.GRASS)
            h = rng.uniform(8, 24)
            c = int(rng.integers(110, 200))
            colour = (c, int(c * rng.uniform(0.75, 0.95)), int(c * rng.uniform(0.65, 0.9)))
            bw, bh = inner[2] - inner[0] - 2 * yard, inner[3] - inner[1] - 2 * yard
            world.boxes.add((inner[0] + inner[2]) / 2, (inner[1] + inner[3]) / 2, bw, bh, 0.0, h, colour, "building")
            ids = [g.node(x0 + d, y0 + d), g.node(x1 - d, y0 + d), g.node(x1 - d, y1 - d), g.node(x0 + d, y1 - d)]
            for k in range(4):
                corner[(bi, bj, k)] = ids[k]
                g.edge(ids[k], ids[(k + 1) % 4], walk, M.SIDEWALK)
    for bi, bj in closed:  # close the road between block (bi-1, bj) and (bi, bj): a building fills it
        x = xs[bi]
        paint.rect(x - road_h, ys[bj] + road_h, x + road_h, ys[bj + 1] - road_h, M.SIDEWALK)
        world.boxes.add(
            x,
            (ys[bj] + ys[bj + 1]) / 2,
            ys[bj + 1] - ys[bj] - 2 * (road_h + walk + 0.5),
            2 * road_h + 1,
            math.pi / 2,
            10,
            (150, 140, 130),
            "building",
        )
    # crosswalks: join facing corners of neighbouring blocks across each road at each junction
    for bi in range(nx):
        for bj in range(ny):
            if bi + 1 < nx:  # across the vertical road at x = xs[bi+1]
                for kk, (ka, kb) in enumerate([(1, 0), (2, 3)]):
                    if (bi + 1, bj) in closed:
                        continue
                    y = ys[bj] + d if kk == 0 else ys[bj + 1] - d
                    _crosswalk(paint, (xs[bi + 1] - road_h - curb, y), (xs[bi + 1] + road_h + curb, y), walk)
                    g.edge(corner[(bi, bj, ka)], corner[(bi + 1, bj, kb)], walk, M.CROSSWALK)
            if bj + 1 < ny:
                for kk, (ka, kb) in enumerate([(3, 0), (2, 1)]):
                    x = xs[bi] + d if kk == 0 else xs[bi + 1] - d
                    _crosswalk(paint, (x, ys[bj + 1] - road_h - curb), (x, ys[bj + 1] + road_h + curb), walk)
                    g.edge(corner[(bi, bj, ka)], corner[(bi, bj + 1, kb)], walk, M.CROSSWALK)
    # route: from the south-west block across the city to the north-east one, through many junctions
    start = corner[(0, 0, 0)]
    mid = corner[(nx // 2, ny // 2, 2)]
    end = corner[(nx - 1, ny - 1, 2)]
    other = corner[(nx - 1, 0, 1)]
    return g, [start, other, mid, end]


def _crosswalk(paint: Painter, a: tuple[float, float], b: tuple[float, float], width: float) -> None:
    a_, b_ = np.array(a), np.array(b)
    paint.band(a_, b_, width, M.CROSSWALK)  # square ends: a round cap would lie on the sidewalk
    direction = (b_ - a_) / np.linalg.norm(b_ - a_)
    normal = np.array([-direction[1], direction[0]])
    for k in np.arange(-width / 2 + 0.25, width / 2, 0.9):  # stripes along the crossing direction
        paint.band(a_ + normal * k + direction * 0.4, b_ + normal * k - direction * 0.4, 0.45, M.PAINT)
        # the curb is cut where the crosswalk meets the sidewalk (a ramp), drawn as sidewalk
    for end in (a_, b_):
        paint.polyline(np.vstack([end - normal * width / 2, end + normal * width / 2]), 0.5, M.SIDEWALK)
