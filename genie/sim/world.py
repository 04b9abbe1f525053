"""A simulated outdoor world: a ground-material raster in a local ENU frame plus upright obstacles.

The ground is a raster (``material[iy, ix]``, row index growing northwards) because every camera pixel,
every dynamics step and every ground-truth query asks "what surface is at (east, north)?" and a gather
answers that for a whole frame at once. Upright things are few analytic primitives (vertical cylinders,
oriented boxes, spheres) so they can be ray-cast exactly and tested for collisions cheaply. Pedestrians
walk back and forth on fixed segments: their position is a pure function of time, which keeps frames
and ground truth repeatable without storing their state.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np

from genie.geometry.geo import LocalFrame
from genie.sim import materials as M

#: obstacle kinds (for colours, dataset statistics and the map view)
KINDS = ("pole", "bin", "bench", "bike", "wall", "building", "hedge", "trunk", "canopy", "bollard", "pedestrian")

#: objects whose bottom is above this (m) do not block the robot (tree canopies)
_BLOCK_BELOW_M = 0.5


@dataclass
class Cylinders:
    """Vertical cylinders: columns x, y, radius, z0, height (metres); rgb and kind per row."""

    data: np.ndarray = field(default_factory=lambda: np.zeros((0, 5)))
    rgb: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), np.float32))
    kind: list[str] = field(default_factory=list)

    def add(self, x: float, y: float, r: float, h: float, rgb: tuple[int, int, int], kind: str, z0: float = 0.0):
        self.data = np.vstack([self.data, [x, y, r, z0, h]])
        self.rgb = np.vstack([self.rgb, np.asarray(rgb, np.float32)[None]])
        self.kind.append(kind)

    def __len__(self) -> int:
        return len(self.data)


@dataclass
class Boxes:
    """Oriented boxes: columns x, y, half_length, half_width, yaw, z0, height."""

    data: np.ndarray = field(default_factory=lambda: np.zeros((0, 7)))
    rgb: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), np.float32))
    kind: list[str] = field(default_factory=list)

    def add(
        self,
        x: float,
        y: float,
        length: float,
        width: float,
        yaw: float,
        h: float,
        rgb: tuple[int, int, int],
        kind: str,
        z0: float = 0.0,
    ):
        self.data = np.vstack([self.data, [x, y, length / 2, width / 2, yaw, z0, h]])
        self.rgb = np.vstack([self.rgb, np.asarray(rgb, np.float32)[None]])
        self.kind.append(kind)

    def __len__(self) -> int:
        return len(self.data)


@dataclass
class Spheres:
    """Spheres (tree canopies): columns x, y, z, radius."""

    data: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))
    rgb: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), np.float32))
    kind: list[str] = field(default_factory=list)

    def add(self, x: float, y: float, z: float, r: float, rgb: tuple[int, int, int], kind: str = "canopy"):
        self.data = np.vstack([self.data, [x, y, z, r]])
        self.rgb = np.vstack([self.rgb, np.asarray(rgb, np.float32)[None]])
        self.kind.append(kind)

    def __len__(self) -> int:
        return len(self.data)


@dataclass
class Pedestrians:
    """People walking to and fro between two points: columns ax, ay, bx, by, speed, phase (s)."""

    data: np.ndarray = field(default_factory=lambda: np.zeros((0, 6)))
    rgb: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), np.float32))
    radius_m: float = 0.25
    height_m: float = 1.7
    _length: tuple[np.ndarray, np.ndarray] | None = field(default=None, repr=False)  #: (data, each walk's length)

    def add(self, a: tuple[float, float], b: tuple[float, float], speed: float, phase: float, rgb) -> None:
        self.data = np.vstack([self.data, [a[0], a[1], b[0], b[1], speed, phase]])
        self.rgb = np.vstack([self.rgb, np.asarray(rgb, np.float32)[None]])

    def __len__(self) -> int:
        return len(self.data)

    def positions(self, t: float) -> np.ndarray:
        """(N, 2) positions at simulation time ``t`` (seconds since the world started)."""
        if len(self.data) == 0:
            return np.zeros((0, 2))
        a, b = self.data[:, 0:2], self.data[:, 2:4]
        if self._length is None or self._length[0] is not self.data:  # asked every 20 ms step: walks are fixed
            self._length = (self.data, np.maximum(np.linalg.norm(b - a, axis=1), 1e-6))
        length = self._length[1]
        s = (t + self.data[:, 5]) * self.data[:, 4] / length  # segment lengths walked
        f = np.abs((s % 2.0) - 1.0)  # triangle wave 1 → 0 → 1
        return b + (a - b) * f[:, None]


@dataclass
class World:
    """Ground raster + obstacles + the mission route, in a local ENU frame about ``frame``'s origin."""

    material: np.ndarray  #: (ny, nx) uint8 material ids; row iy covers north y0 + iy·res
    resolution_m: float
    x0: float  #: east of the raster's first column edge
    y0: float  #: north of the raster's first row edge
    frame: LocalFrame
    cylinders: Cylinders = field(default_factory=Cylinders)
    boxes: Boxes = field(default_factory=Boxes)
    spheres: Spheres = field(default_factory=Spheres)
    pedestrians: Pedestrians = field(default_factory=Pedestrians)
    shadow: np.ndarray | None = None  #: (ny, nx) uint8 0..255 shadow strength, set by the generator
    start_xy: tuple[float, float] = (0.0, 0.0)
    start_yaw: float = 0.0
    route_xy: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))  #: polyline the mission follows
    checkpoints_xy: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    background: int = M.GRASS
    name: str = "world"
    seed: int = 0
    #: (N_MATERIALS, 3) daylight mean colour per material, where the world's differ from the table's
    ground_rgb: np.ndarray | None = None
    _blocked: np.ndarray | None = field(default=None, repr=False)
    #: (the obstacle array it was taken from, its blocking rows)
    _blocking_cyl: tuple[np.ndarray, np.ndarray] | None = field(default=None, repr=False)
    _blocking_box: tuple[np.ndarray, np.ndarray] | None = field(default=None, repr=False)

    # -- raster indexing -------------------------------------------------------------------------

    @property
    def shape(self) -> tuple[int, int]:
        return self.material.shape  # type: ignore[return-value]

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """(east_min, east_max, north_min, north_max)."""
        ny, nx = self.shape
        return (self.x0, self.x0 + nx * self.resolution_m, self.y0, self.y0 + ny * self.resolution_m)

    def cell(self, x: np.ndarray | float, y: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """ENU metres → clipped integer (iy, ix); points outside map to the border (background)."""
        ny, nx = self.shape
        ix = np.clip(((np.asarray(x) - self.x0) / self.resolution_m).astype(np.int64), 0, nx - 1)
        iy = np.clip(((np.asarray(y) - self.y0) / self.resolution_m).astype(np.int64), 0, ny - 1)
        return iy, ix

    def to_cell_float(self, x: float, y: float) -> tuple[float, float]:
        return ((y - self.y0) / self.resolution_m, (x - self.x0) / self.resolution_m)

    def material_at(self, x: np.ndarray | float, y: np.ndarray | float) -> np.ndarray:
        if isinstance(x, float) and isinstance(y, float) and math.isfinite(x) and math.isfinite(y):
            # one point (the dynamics asks twice a 20 ms step): the same truncation and clip as :meth:`cell`,
            # without numpy's per-call cost on scalars
            ny, nx = self.shape
            ix = min(max(int((x - self.x0) / self.resolution_m), 0), nx - 1)
            iy = min(max(int((y - self.y0) / self.resolution_m), 0), ny - 1)
            return self.material[iy, ix]
        iy, ix = self.cell(x, y)
        return self.material[iy, ix]

    # -- obstacles -------------------------------------------------------------------------------

    def blocking_cylinders(self) -> np.ndarray:
        """The cylinders a robot can hit (cached: the collision test asks every 20 ms step)."""
        c = self.cylinders.data
        if self._blocking_cyl is None or self._blocking_cyl[0] is not c:
            self._blocking_cyl = (c, c[c[:, 3] < _BLOCK_BELOW_M] if len(c) else c)
        return self._blocking_cyl[1]

    def blocking_boxes(self) -> np.ndarray:
        """The boxes a robot can hit (cached as the cylinders are)."""
        b = self.boxes.data
        if self._blocking_box is None or self._blocking_box[0] is not b:
            self._blocking_box = (b, b[b[:, 5] < _BLOCK_BELOW_M] if len(b) else b)
        return self._blocking_box[1]

    def blocked(self) -> np.ndarray:
        """(ny, nx) uint8 1 where a static obstacle stands on the ground (cached)."""
        if self._blocked is None:
            out = np.zeros(self.shape, np.uint8)
            res = self.resolution_m
            for x, y, r, _z0, _h in self.blocking_cylinders():
                iy, ix = self.to_cell_float(x, y)
                cv2.circle(out, (round(ix), round(iy)), max(1, round(r / res)), 1, -1)
            for x, y, hl, hw, yaw, _z0, _h in self.blocking_boxes():
                corners = box_corners(x, y, hl, hw, yaw)
                pts = np.stack([(corners[:, 0] - self.x0) / res, (corners[:, 1] - self.y0) / res], axis=1)
                cv2.fillConvexPoly(out, np.rint(pts).astype(np.int32), 1)
            self._blocked = out
        return self._blocked

    def invalidate(self) -> None:
        """Call after editing obstacles or materials by hand (``add`` needs no call: it makes new arrays)."""
        self._blocked = None
        self._blocking_cyl = self._blocking_box = self.pedestrians._length = None

    def collides(self, x: float, y: float, yaw: float, length: float, width: float, t: float) -> bool:
        """Does a robot footprint (oriented rectangle) at (x, y, yaw) touch an obstacle at time ``t``?"""
        reach = math.hypot(length, width) / 2
        c, s = math.cos(yaw), math.sin(yaw)
        # sample points on the footprint outline and its centre line
        u = np.array([1, 1, 1, 0, -1, -1, -1, 0, 0.5, -0.5, 0.5, -0.5, 0]) * (length / 2)
        v = np.array([1, 0, -1, -1, -1, 0, 1, 1, 1, 1, -1, -1, 0]) * (width / 2)
        px, py = x + c * u - s * v, y + s * u + c * v
        cyl = self.blocking_cylinders()
        peds = self.pedestrians.positions(t)
        if len(peds):
            ped = np.column_stack([peds, np.full(len(peds), self.pedestrians.radius_m), np.zeros((len(peds), 2))])
            cyl = np.vstack([cyl, ped]) if len(cyl) else ped
        if len(cyl):
            near = np.hypot(cyl[:, 0] - x, cyl[:, 1] - y) < reach + cyl[:, 2] + 0.05
            for cx, cy, r, *_ in cyl[near]:
                # exact: distance from the circle centre to the rectangle, in the robot's frame
                lu = c * (cx - x) + s * (cy - y)
                lv = -s * (cx - x) + c * (cy - y)
                if math.hypot(max(abs(lu) - length / 2, 0.0), max(abs(lv) - width / 2, 0.0)) < r:
                    return True
        box = self.blocking_boxes()
        if len(box):
            near = np.hypot(box[:, 0] - x, box[:, 1] - y) < reach + np.hypot(box[:, 2], box[:, 3]) + 0.05
            for bx, by, hl, hw, byaw, *_ in box[near]:
                bc, bs = math.cos(byaw), math.sin(byaw)
                lu = bc * (px - bx) + bs * (py - by)
                lv = -bs * (px - bx) + bc * (py - by)
                if np.any((np.abs(lu) <= hl) & (np.abs(lv) <= hw)):
                    return True
                # box corners inside the robot (a box narrower than the sampling)
                corners = box_corners(bx, by, hl, hw, byaw)
                ru = c * (corners[:, 0] - x) + s * (corners[:, 1] - y)
                rv = -s * (corners[:, 0] - x) + c * (corners[:, 1] - y)
                if np.any((np.abs(ru) <= length / 2) & (np.abs(rv) <= width / 2)):
                    return True
        return False

    # -- ground truth support --------------------------------------------------------------------

    def traversable(self) -> np.ndarray:
        """(ny, nx) uint8 1 on drivable ground with no static obstacle on it."""
        return (M.DRIVABLE[self.material] & (self.blocked() == 0)).astype(np.uint8)

    def reachable_window(
        self, x: float, y: float, radius_m: float, t: float, seed_radius_m: float = 0.45
    ) -> tuple[np.ndarray, int, int]:
        """Cells of drivable ground connected to the robot at (x, y) within a square window.

        "Connected to the robot" starts from every drivable cell within ``seed_radius_m`` of its centre,
        so a robot with a wheel on the grass still reaches the path beside it. Connectivity is
        4-neighbour (a diagonal chink between two blocked cells is not a way through); pedestrians at
        time ``t`` block too. Returns (mask uint8, iy0, ix0) with the
        window's first cell, so world cell (iy, ix) is ``mask[iy - iy0, ix - ix0]``.
        """
        ny, nx = self.shape
        res = self.resolution_m
        cy, cx = self.to_cell_float(x, y)
        rc = int(math.ceil(radius_m / res))
        iy0, iy1 = max(0, int(cy) - rc), min(ny, int(cy) + rc + 1)
        ix0, ix1 = max(0, int(cx) - rc), min(nx, int(cx) + rc + 1)
        trav = M.DRIVABLE[self.material[iy0:iy1, ix0:ix1]] & (self.blocked()[iy0:iy1, ix0:ix1] == 0)
        trav = trav.astype(np.uint8)
        for px, py in self.pedestrians.positions(t):
            pcy, pcx = self.to_cell_float(px, py)
            cv2.circle(trav, (round(pcx - ix0), round(pcy - iy0)), round(self.pedestrians.radius_m / res), 0, -1)
        _n, labels = cv2.connectedComponents(trav, connectivity=4)
        seed = np.zeros_like(trav)
        cv2.circle(seed, (round(cx - ix0), round(cy - iy0)), max(1, round(seed_radius_m / res)), 1, -1)
        ids = np.unique(labels[(seed > 0) & (trav > 0)])
        ids = ids[ids > 0]
        mask = np.isin(labels, ids).astype(np.uint8) if len(ids) else np.zeros_like(trav)
        return mask, iy0, ix0


def box_corners(x: float, y: float, hl: float, hw: float, yaw: float) -> np.ndarray:
    """(4, 2) corners of an oriented box, counter-clockwise."""
    c, s = math.cos(yaw), math.sin(yaw)
    u = np.array([hl, -hl, -hl, hl])
    v = np.array([hw, hw, -hw, -hw])
    return np.stack([x + c * u - s * v, y + s * u + c * v], axis=1)


def empty_world(
    size_m: tuple[float, float] = (60.0, 60.0),
    resolution_m: float = 0.05,
    material: int = M.PAVED,
    origin: tuple[float, float] = (51.5007, -0.1246),
    name: str = "hand-built",
) -> World:
    """A flat world of one material centred on the ENU origin, to build test worlds by hand."""
    nx, ny = round(size_m[0] / resolution_m), round(size_m[1] / resolution_m)
    return World(
        material=np.full((ny, nx), material, np.uint8),
        resolution_m=resolution_m,
        x0=-size_m[0] / 2,
        y0=-size_m[1] / 2,
        frame=LocalFrame(*origin),
        name=name,
    )


def paint_rect(world: World, x0: float, y0: float, x1: float, y1: float, material: int) -> None:
    """Fill an axis-aligned ENU rectangle with a material (hand-built worlds, tests)."""
    (iy0, ix0), (iy1, ix1) = world.cell(min(x0, x1), min(y0, y1)), world.cell(max(x0, x1), max(y0, y1))
    world.material[int(iy0) : int(iy1) + 1, int(ix0) : int(ix1) + 1] = material
    world.invalidate()
