"""The path graph every layout is built on: centrelines as nodes and edges, with their widths and materials.

The mission route is a shortest path on this graph, so its checkpoints are real places on walkable
ground; curved edges are Catmull-Rom polylines through the given points.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass, field

import numpy as np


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
