"""Procedural worlds from a seed: campus, park and city layouts built on a path graph.

Every layout is first a graph of path centrelines (nodes, edges with a width, a material and an
optional curved polyline) so that the mission route is a shortest path on that graph and its GPS
checkpoints are real places on walkable ground. The graph is then painted into the material raster
and dressed with obstacles along the paths. The same seed always gives the same world.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass, field

import cv2
import numpy as np

from genie.geometry.geo import LocalFrame
from genie.sim import materials as M
from genie.sim.world import World

LAYOUTS = ("campus", "park", "city")

_PED_COLOURS = [(180, 40, 40), (40, 70, 160), (220, 200, 60), (30, 30, 30), (230, 230, 230), (90, 140, 80)]


@dataclass
class Graph:
    """Path centrelines: nodes (x, y) and edges (i, j) with width, material and a polyline."""

    nodes: list[tuple[float, float]] = field(default_factory=list)
    edges: list[tuple[int, int, float, int, np.ndarray]] = field(default_factory=list)

    def node(self, x: float, y: float) -> int:
        self.nodes.append((float(x), float(y)))
        return len(self.nodes) - 1

    def edge(self, i: int, j: int, width: float, material: int, via: list | None = None, curve: float = 0.0) -> None:
        a, b = np.array(self.nodes[i]), np.array(self.nodes[j])
        if via:
            pts = np.vstack([a, np.asarray(via, float), b])
            pts = _spline(pts, 24 * len(pts))
        elif curve:
            mid = (a + b) / 2 + curve * np.array([-(b - a)[1], (b - a)[0]])
            pts = _spline(np.vstack([a, mid, b]), 40)
        else:
            pts = np.vstack([a, b])
        self.edges.append((i, j, float(width), int(material), pts))

    def degree(self) -> np.ndarray:
        d = np.zeros(len(self.nodes), int)
        for i, j, *_ in self.edges:
            d[i] += 1
            d[j] += 1
        return d

    def shortest(self, src: int, dst: int) -> np.ndarray:
        """Polyline of the shortest path from node ``src`` to node ``dst`` (Dijkstra on polyline lengths)."""
        adj: dict[int, list[tuple[float, int, np.ndarray]]] = {}
        for i, j, _w, _m, pts in self.edges:
            length = float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())
            adj.setdefault(i, []).append((length, j, pts))
            adj.setdefault(j, []).append((length, i, pts[::-1]))
        dist = {src: 0.0}
        prev: dict[int, tuple[int, np.ndarray]] = {}
        heap = [(0.0, src)]
        while heap:
            d, u = heapq.heappop(heap)
            if u == dst:
                break
            if d > dist.get(u, math.inf):
                continue
            for length, v, pts in adj.get(u, []):
                if d + length < dist.get(v, math.inf):
                    dist[v] = d + length
                    prev[v] = (u, pts)
                    heapq.heappush(heap, (d + length, v))
        if dst not in dist:
            raise ValueError(f"no path between nodes {src} and {dst}")
        parts, v = [], dst
        while v != src:
            u, pts = prev[v]
            parts.append(pts)
            v = u
        if not parts:
            return np.array([self.nodes[src]])
        return np.vstack([p if k == 0 else p[1:] for k, p in enumerate(reversed(parts))])


def _spline(pts: np.ndarray, n: int) -> np.ndarray:
    """Catmull-Rom through the points (ends clamped), n samples."""
    p = np.vstack([pts[0], pts, pts[-1]])
    out = []
    segs = len(pts) - 1
    for k in range(segs):
        p0, p1, p2, p3 = p[k], p[k + 1], p[k + 2], p[k + 3]
        for t in np.linspace(0, 1, max(2, n // segs), endpoint=k == segs - 1):
            t2, t3 = t * t, t * t * t
            out.append(
                0.5
                * ((2 * p1) + (-p0 + p2) * t + (2 * p0 - 5 * p1 + 4 * p2 - p3) * t2 + (-p0 + 3 * p1 - 3 * p2 + p3) * t3)
            )
    return np.asarray(out)


class _Painter:
    """Draws into a world's material raster in metres."""

    def __init__(self, world: World) -> None:
        self.w = world
        self.k = 1.0 / world.resolution_m

    def px(self, pts: np.ndarray) -> np.ndarray:
        pts = np.asarray(pts, float).reshape(-1, 2)
        return np.rint(np.stack([(pts[:, 0] - self.w.x0) * self.k, (pts[:, 1] - self.w.y0) * self.k], 1) * 16).astype(
            np.int32
        )

    def polyline(self, pts: np.ndarray, width: float, material: int) -> None:
        cv2.polylines(
            self.w.material, [self.px(pts)], False, int(material), max(1, round(width * self.k)), cv2.LINE_8, 4
        )
        for p in (pts[0], pts[-1]):  # round ends so junctions join cleanly
            self.disc(p, width / 2, material)

    def band(self, a, b, width: float, material: int) -> None:
        """A straight strip from a to b with square ends (a crosswalk, a painted stripe)."""
        a_, b_ = np.asarray(a, float), np.asarray(b, float)
        d = (b_ - a_) / max(float(np.linalg.norm(b_ - a_)), 1e-9)
        n = np.array([-d[1], d[0]]) * width / 2
        cv2.fillConvexPoly(
            self.w.material, self.px(np.array([a_ + n, b_ + n, b_ - n, a_ - n])), int(material), cv2.LINE_8, 4
        )

    def disc(self, c, r: float, material: int) -> None:
        cv2.circle(
            self.w.material,
            tuple(int(v) for v in self.px(c)[0]),
            max(1, round(r * self.k * 16)),
            int(material),
            -1,
            cv2.LINE_8,
            4,
        )

    def ellipse(self, c, axes: tuple[float, float], angle_deg: float, material: int) -> None:
        centre = tuple(int(v) for v in self.px(c)[0])
        ax = (max(1, round(axes[0] * self.k * 16)), max(1, round(axes[1] * self.k * 16)))
        cv2.ellipse(self.w.material, centre, ax, angle_deg, 0, 360, int(material), -1, cv2.LINE_8, 4)

    def rect(self, x0: float, y0: float, x1: float, y1: float, material: int) -> None:
        pts = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])
        cv2.fillConvexPoly(self.w.material, self.px(pts), int(material), cv2.LINE_8, 4)

    def blob(self, rng: np.random.Generator, c, r: float, material: int, where: np.ndarray | None = None) -> None:
        """An irregular patch (noise-thresholded disc); optionally only over given materials."""
        n = 48
        ang = np.linspace(0, 2 * np.pi, n, endpoint=False)
        rad = r * (1 + 0.35 * np.convolve(rng.normal(size=n + 6), np.ones(7) / 7, "valid")[:n] * 2.5)
        pts = np.stack([c[0] + rad * np.cos(ang), c[1] + rad * np.sin(ang)], 1)
        if where is None:
            cv2.fillPoly(self.w.material, [self.px(pts)], int(material), cv2.LINE_8, 4)
            return
        tmp = np.zeros_like(self.w.material)
        cv2.fillPoly(tmp, [self.px(pts)], 1, cv2.LINE_8, 4)
        sel = (tmp > 0) & np.isin(self.w.material, where)
        self.w.material[sel] = material


# ---------------------------------------------------------------------------------------------------
# dressing: obstacles along paths


def _along(pts: np.ndarray, spacing: float, rng: np.random.Generator, jitter: float = 0.3):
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


def _dress_path(world: World, rng: np.random.Generator, pts: np.ndarray, width: float, clutter: float) -> None:
    """Poles, benches, bins and bikes beside a path; with clutter > 0 some stand on its edge."""
    for x, y, yaw in _along(pts, 18.0 / max(clutter, 0.2), rng):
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


def _trees(world: World, rng: np.random.Generator, n: int, on: tuple[int, ...] = (M.GRASS,)) -> None:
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


def _pedestrians(world: World, rng: np.random.Generator, graph: Graph, n: int) -> None:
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


def _buildings_ring(world: World, rng: np.random.Generator, margin: float) -> None:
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


# ---------------------------------------------------------------------------------------------------
# layouts


def _new_world(size_m: float, resolution_m: float, background: int, origin: tuple[float, float], name: str, seed: int):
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


def _campus(world: World, rng: np.random.Generator, p: dict) -> tuple[Graph, list[int]]:
    g = Graph()
    s = world.extent[1] * 0.55
    hx, hy = s * rng.uniform(0.8, 1.0), s * rng.uniform(0.6, 0.8)
    corners = [g.node(-hx, -hy), g.node(hx, -hy), g.node(hx, hy), g.node(-hx, hy)]
    mids = [g.node(0, -hy), g.node(hx, 0), g.node(0, hy), g.node(-hx, 0)]
    ring = [corners[0], mids[0], corners[1], mids[1], corners[2], mids[2], corners[3], mids[3]]
    for a, b in zip(ring, ring[1:] + ring[:1], strict=True):
        g.edge(a, b, 2.6, M.PAVED, curve=rng.uniform(-0.06, 0.06))
    plaza = g.node(rng.uniform(-5, 5), rng.uniform(-5, 5))
    for m in mids:  # spokes meet at the plaza: a multi-way junction
        g.edge(m, plaza, 2.2, M.PAVED, curve=rng.uniform(-0.1, 0.1))
    diag = g.node(-hx * 0.45, hy * 0.45)  # a Y junction off a spoke
    g.edge(corners[3], diag, 2.0, M.GRAVEL)
    g.edge(diag, plaza, 2.0, M.GRAVEL)
    spur_end = g.node(hx * 0.5, -hy * 0.35)  # a dead end
    g.edge(mids[1], spur_end, 2.0, M.PAVED, curve=0.1)
    paint = _Painter(world)
    for _i, _j, w, m, pts in g.edges:
        paint.polyline(pts, w, m)
    paint.disc(g.nodes[plaza], 7.0, M.PLAZA)
    for _ in range(int(6 * p["density"])):
        paint.blob(
            rng, (rng.uniform(-hx, hx), rng.uniform(-hy, hy)), rng.uniform(1.5, 3), M.MULCH, where=np.array([M.GRASS])
        )
    _buildings_ring(world, rng, margin=22.0)
    waypoints = [corners[0], corners[1], corners[2], corners[3], corners[0]]
    return g, waypoints


def _park(world: World, rng: np.random.Generator, p: dict) -> tuple[Graph, list[int]]:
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
    paint = _Painter(world)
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
    _buildings_ring(world, rng, margin=16.0)
    return g, [a, b, c, d, e]


def _city(world: World, rng: np.random.Generator, p: dict) -> tuple[Graph, list[int]]:
    g = Graph()
    ext = world.extent[1]
    road_h, curb, walk = 3.5, 0.2, 3.0
    xs = [-ext + 12.0]
    while xs[-1] < ext - 40:
        xs.append(xs[-1] + rng.uniform(40, 60))
    ys = list(xs)
    paint = _Painter(world)
    world.material[:] = M.ROAD
    nx, ny = len(xs) - 1, len(ys) - 1
    d = road_h + curb + walk / 2
    corner: dict[tuple[int, int, int], int] = {}
    closed = {(int(rng.integers(1, nx)), int(rng.integers(0, ny))) for _ in range(max(1, nx // 2))}  # T junctions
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


def _crosswalk(paint: _Painter, a: tuple[float, float], b: tuple[float, float], width: float) -> None:
    a_, b_ = np.array(a), np.array(b)
    paint.band(a_, b_, width, M.CROSSWALK)  # square ends: a round cap would lie on the sidewalk
    direction = (b_ - a_) / np.linalg.norm(b_ - a_)
    normal = np.array([-direction[1], direction[0]])
    for k in np.arange(-width / 2 + 0.25, width / 2, 0.9):  # stripes along the crossing direction
        paint.band(a_ + normal * k + direction * 0.4, b_ + normal * k - direction * 0.4, 0.45, M.PAINT)
        # the curb is cut where the crosswalk meets the sidewalk (a ramp), drawn as sidewalk
    for end in (a_, b_):
        paint.polyline(np.vstack([end - normal * width / 2, end + normal * width / 2]), 0.5, M.SIDEWALK)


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
) -> World:
    """Build a world. ``clutter`` scales obstacles by the paths (and how many stand on their edges)."""
    if layout not in LAYOUTS:
        raise ValueError(f"unknown layout {layout!r}; known: {', '.join(LAYOUTS)}")
    rng = np.random.default_rng(seed)
    world = _new_world(size_m, resolution_m, M.GRASS, origin, name or f"{layout}-{seed}", seed)
    params = {"density": density, "puddles": puddles}
    graph, waypoints = {"campus": _campus, "park": _park, "city": _city}[layout](world, rng, params)
    for pts, w in _paths_for_dressing(graph):
        _dress_path(world, rng, pts, w, clutter)
    if layout != "city":
        _trees(world, rng, trees)
    else:
        for pts, w in _paths_for_dressing(graph):  # street trees in the kerbside band
            for x, y, yaw in _along(pts, 30.0, rng):
                side = 1 if rng.random() < 0.5 else -1
                off = w / 2 - 0.45
                tx, ty = x - math.sin(yaw) * side * off, y + math.cos(yaw) * side * off
                if world.material_at(tx, ty) == M.SIDEWALK:
                    world.cylinders.add(tx, ty, 0.15, 3.0, (82, 62, 44), "trunk")
                    world.spheres.add(tx, ty, 4.4, 1.8, (45, 100, 40))
    _pedestrians(world, rng, graph, pedestrians)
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


def cast_shadows(world: World, sun_azimuth_rad: float, sun_elevation_rad: float, strength: float = 1.0) -> np.ndarray:
    """Shadow raster (uint8 0..255) for a sun direction (azimuth as ENU yaw, elevation above the horizon)."""
    out = np.zeros(world.shape, np.uint8)
    if sun_elevation_rad <= math.radians(2) or strength <= 0:
        return out
    k = 1.0 / world.resolution_m
    away = np.array([-math.cos(sun_azimuth_rad), -math.sin(sun_azimuth_rad)])
    per_m = min(1.0 / math.tan(sun_elevation_rad), 8.0)
    val = int(255 * min(1.0, strength))

    def px(pts: np.ndarray) -> np.ndarray:
        return np.rint(np.stack([(pts[:, 0] - world.x0) * k, (pts[:, 1] - world.y0) * k], 1)).astype(np.int32)

    for x, y, r, z0, h in world.cylinders.data:
        a = np.array([x, y]) + away * per_m * z0
        b = np.array([x, y]) + away * per_m * (z0 + h)
        p = px(np.vstack([a, b]))
        cv2.line(out, tuple(p[0]), tuple(p[1]), val, max(1, round(2 * r * k)))
    from genie.sim.world import box_corners

    for x, y, hl, hw, yaw, z0, h in world.boxes.data:
        base = box_corners(x, y, hl, hw, yaw)
        pts = np.vstack([base + away * per_m * z0, base + away * per_m * (z0 + h)])
        cv2.fillConvexPoly(out, cv2.convexHull(px(pts).reshape(-1, 1, 2)), val)
    for x, y, z, r in world.spheres.data:
        c = np.array([x, y]) + away * per_m * z
        p = px(c[None])[0]
        ax = (max(1, round(r * k * (1 + 0.5 * min(per_m, 3)))), max(1, round(r * k)))
        cv2.ellipse(out, tuple(p), ax, math.degrees(math.atan2(away[1], away[0])), 0, 360, int(val * 0.85), -1)
    return cv2.GaussianBlur(out, (0, 0), 0.12 * k)
