"""Frames of a simulated world through a :mod:`genie.geometry.camera` model.

The robot drives on flat ground with a fixed camera mount, so in the robot frame every pixel's ray,
and where it meets the ground, never changes: those, and everything that depends only on them (texture
detail, haze, headlamp, the sky as a world-fixed panorama), are computed once per camera. A frame then
costs one 2-D rigid transform of the ground points, a few 1-D gathers (material, shadow, packed texels,
sky panorama) and a handful of fused shading passes; upright obstacles are ray-cast exactly, each only
inside the image bounding box of its own outline, and shaded only where they end up visible. The renderer
also returns what each pixel sees (sky / ground / obstacle) and where, which the ground truth needs.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import cv2
import numpy as np

from genie.geometry.camera import CameraModel
from genie.geometry.mount import CameraMount
from genie.sim import materials as M
from genie.sim.environment import Environment
from genie.sim.shadows import cast_shadows
from genie.sim.textures import TEXELS_PER_M, TILE, ground_textures, ground_textures_packed
from genie.sim.world import World

SKY, GROUND, OBSTACLE = 0, 1, 2
GROUND_MAX_M = 150.0
_VIEW_M = 70.0  #: obstacles farther than this are not drawn (they are hazed away anyway)
_MAX_OFF_AXIS = math.radians(100.0)
_PANO_AZ = 2048  #: sky panorama columns over 360° (power of two: azimuths wrap with a bit mask)
_PANO_FINE_DEG, _PANO_COARSE_DEG, _PANO_SPLIT_DEG = 0.04, 0.4, 15.0  #: panorama rows: fine near the skyline


@dataclass
class Frame:
    """One rendered frame and what every pixel sees."""

    rgb: np.ndarray  #: (H, W, 3) uint8
    kind: np.ndarray  #: (H, W) uint8 SKY / GROUND / OBSTACLE
    ground_xy: np.ndarray  #: (H, W, 2) float32 ENU ground point of GROUND pixels (NaN elsewhere)
    depth: np.ndarray  #: (H, W) float32 range along the ray (inf for sky)
    pose: tuple[float, float, float]
    t: float


@dataclass
class _Hits:
    """One primitive's ray-cast result, compacted to the pixels it won the depth test on."""

    k: int  #: index in the frame's primitive list (who owns a pixel at the end)
    idx: np.ndarray  #: flat pixel indices
    tt: np.ndarray  #: range along the ray
    z: np.ndarray  #: hit height
    n: np.ndarray  #: (m, 3) surface normals (robot frame), or for a box its (5, 3) face normals
    face: np.ndarray | None = None  #: box only: which face each pixel sees (row of ``n``)


class Renderer:
    """Renders one camera (intrinsics + mount) in one world under one environment."""

    def __init__(self, world: World, camera: CameraModel, mount: CameraMount, env: Environment) -> None:
        self.world, self.camera, self.mount, self.env = world, camera, mount, env
        h, w = camera.height, camera.width
        d = mount.rays_to_robot(camera.rays()).astype(np.float32).reshape(-1, 3)
        d[~np.isfinite(d).all(axis=1)] = (0, 0, 1)
        self.rays = d.reshape(h, w, 3)
        # contiguous ray planes: obstacle tests slice them per bounding box (same values as ``rays``)
        self._rx, self._ry, self._rz = (np.ascontiguousarray(self.rays[..., i]) for i in range(3))
        with np.errstate(divide="ignore"):
            self._inv_rz = 1.0 / np.where(np.abs(self._rz) < 1e-9, 1e-9, self._rz)
        self._pix = np.arange(h * w, dtype=np.int32).reshape(h, w)
        self.origin = mount.translation_m().astype(np.float32)
        hit = d[:, 2] < -1e-4
        s = np.where(hit, -self.origin[2] / np.where(hit, d[:, 2], -1.0), np.inf)
        hit &= s < GROUND_MAX_M
        self.gidx = np.flatnonzero(hit)
        gs = s[self.gidx].astype(np.float32)
        self.gs = gs
        self.gx = (self.origin[0] + gs * d[self.gidx, 0]).astype(np.float32)
        self.gy = (self.origin[1] + gs * d[self.gidx, 1]).astype(np.float32)
        self.sidx = np.flatnonzero(~hit)
        ds = d[self.sidx]
        self.sky_el = np.arcsin(np.clip(ds[:, 2], -1, 1)).astype(np.float32)
        self.sky_az = np.arctan2(ds[:, 1], ds[:, 0]).astype(np.float32)
        self.depth0 = np.full(h * w, np.inf, np.float32)
        self.depth0[self.gidx] = gs
        self._kind0 = np.zeros(h * w, np.uint8)
        self._kind0[self.gidx] = GROUND
        # distance-dependent texture detail and haze, constant per pixel
        self.detail = np.clip(1.3 - gs / 10.0, 0.12, 1.0).astype(np.float32)[:, None]
        fog = env.fog_distance_m()
        self.haze_g = (1.0 - np.exp(-gs / fog)).astype(np.float32)[:, None]
        # headlamp: a forward cone, falling off with distance (robot frame, so constant per pixel)
        fwd = np.array([math.cos(mount.yaw_rad), math.sin(mount.yaw_rad), 0.0], np.float32)
        cosang = d[self.gidx] @ fwd
        self.lamp_g = (np.clip((cosang - 0.55) / 0.4, 0, 1) ** 1.5 * 2.2 / (1.0 + (gs / 3.5) ** 2)).astype(np.float32)
        self.textures = ground_textures().reshape(-1, 3)
        self.mean_rgb = M.MEAN_RGB if world.ground_rgb is None else world.ground_rgb
        self.ambient, self.direct, tint = env.light()
        self.tint = tint.astype(np.float32)
        zen, hor = env.sky_colours()
        self.zenith_rgb, self.horizon_rgb = zen, hor
        t = np.clip(self.sky_el / (math.pi / 2), 0, 1)[:, None] ** 0.6
        self.sky_base = (hor * (1 - t) + zen * t).astype(np.float32)
        self.haze_rgb = hor.astype(np.float32)
        sun = env.sun_dir_enu()
        self.sun_world = sun
        if world.shadow is None or getattr(world, "_shadow_env", None) != env:
            world.shadow = cast_shadows(world, env.sun_yaw_rad, env.sun_elevation_rad, env.shadow_strength())
            world._shadow_env = env  # type: ignore[attr-defined]
        self.skyline = _skyline(world.seed, world.boxes.kind.count("building") > 20)
        self.cam_fwd_robot = (mount.rotation_robot_from_camera() @ np.array([0, 0, 1.0])).astype(np.float32)
        self._init_ground_tables()
        self._init_sky_panorama()

    def _init_ground_tables(self) -> None:
        """Fold everything that is constant per pixel or per material into a few tables.

        Per ground pixel the colour is ``(mean[mat]·tint + dev·detail·tint) · L + haze``, with
        ``L = light[shadow] (+ lamp) · (1 − haze_g)``: a frame then needs one vector multiply-add per
        term instead of separate detail, light, tint and haze passes.
        """
        tint4 = np.append(self.tint, 0.0).astype(np.float32)
        self._tex32 = ground_textures_packed()
        self._detail4 = self.detail * tint4
        self._mean4 = np.zeros((256, 4), np.float32)  # indexed by any uint8 material id
        self._mean4[: len(self.mean_rgb), :3] = self.mean_rgb * self.tint
        self._one_minus_hg = (1.0 - self.haze_g[:, 0]).astype(np.float32)
        haze_col = np.append(self.haze_rgb * (self.ambient + 0.6 * self.direct), 0.0).astype(np.float32)
        # -0.5: the uint8 conversion below rounds, the straightforward renderer truncated
        self._haze_add4 = (self.haze_g * haze_col - 0.5).astype(np.float32)
        self._wet4 = np.append(self.haze_rgb * 0.45 * (self.ambient + self.direct), 0.0).astype(np.float32)
        self._wet_lut = np.zeros(256, bool)
        self._wet_lut[[M.PUDDLE, M.WATER]] = True
        self._light_lut = (self.ambient + self.direct * (1.0 - np.arange(256) * (0.85 / 255.0))).astype(np.float32)

    def _init_sky_panorama(self) -> None:
        """Sky, sun glow and distant skyline depend only on the world direction of a ray: tabulate them.

        Rows are elevation bins (fine near the horizon, where the skyline's edges are), columns world
        azimuth bins; a frame looks every sky pixel up with its fixed row and its azimuth shifted by yaw.
        """
        el_lo = float(self.sky_el.min()) if len(self.sky_el) else 0.0
        el_hi = float(self.sky_el.max()) if len(self.sky_el) else 0.0
        split = max(el_lo, math.radians(_PANO_SPLIT_DEG))
        fine, coarse = math.radians(_PANO_FINE_DEG), math.radians(_PANO_COARSE_DEG)
        edges = np.concatenate([np.arange(el_lo, split, fine), np.arange(split, el_hi + coarse, coarse)])
        centres = np.append((edges[:-1] + edges[1:]) / 2, edges[-1] + coarse / 2)
        rows = np.clip(np.searchsorted(edges, self.sky_el, side="right") - 1, 0, len(edges) - 1)
        self._sky_row = (rows * _PANO_AZ).astype(np.int32)
        self._sky_az_bins = (self.sky_az * (_PANO_AZ / (2 * math.pi)) + 4 * _PANO_AZ).astype(np.float32)
        az = (np.arange(_PANO_AZ) + 0.5) * (2 * math.pi / _PANO_AZ)
        el = centres[:, None]
        zen, hor = self.zenith_rgb, self.horizon_rgb
        t = (np.clip(el / (math.pi / 2), 0, 1) ** 0.6)[..., None]
        sky = np.broadcast_to(hor * (1 - t) + zen * t, (len(centres), _PANO_AZ, 3)).copy()
        if self.env.sun_elevation_rad > -0.05:
            e = self.sun_world
            cosang = np.cos(el) * (np.cos(az) * e[0] + np.sin(az) * e[1]) + np.sin(el) * e[2]
            sky += (np.clip(cosang, 0, 1) ** 24 * (90 if self.env.weather == "clear" else 25))[..., None]
        n = len(self.skyline)
        line = self.skyline[(az * (n / (2 * math.pi))).astype(np.int32) % n]
        below = np.broadcast_to(el < line[None, :], sky.shape[:2])
        shade = self.haze_rgb * 0.55 * (0.4 + 0.6 * (self.ambient + self.direct))
        band = np.broadcast_to(shade * (0.9 + 0.1 * np.sin(az * 40.0))[:, None], (len(centres), _PANO_AZ, 3))
        sky[below] = band[below]
        rgba = np.zeros((*sky.shape[:2], 4), np.uint8)
        rgba[..., :3] = np.clip(sky, 0, 255).astype(np.uint8)
        self._pano = rgba.view(np.uint32).ravel()

    # ---------------------------------------------------------------------------------------------

    def render(self, x: float, y: float, yaw: float, t: float = 0.0, lamp: bool = False) -> Frame:
        """The view from the robot at ENU (x, y) with heading ``yaw`` at world time ``t``."""
        cam_h, cam_w = self.camera.height, self.camera.width
        n = cam_h * cam_w
        img = np.empty(n, np.uint32)  # packed RGBA: every pass writes whole pixels with 1-D scatters
        wx, wy = self._ground(img, x, y, yaw, lamp)
        azb = self._sky_az_bins + np.float32((yaw % (2 * math.pi)) * (_PANO_AZ / (2 * math.pi)))
        sky_idx = azb.astype(np.int32)
        sky_idx &= _PANO_AZ - 1
        sky_idx += self._sky_row
        img[self.sidx] = np.take(self._pano, sky_idx)
        kind = self._kind0.copy()
        depth = self.depth0.copy()
        obst = self._obstacles(img, depth, x, y, yaw, t, lamp)
        kind[obst] = OBSTACLE
        rgb = cv2.cvtColor(img.view(np.uint8).reshape(cam_h, cam_w, 4), cv2.COLOR_RGBA2RGB)
        gxy = np.full((n, 2), np.nan, np.float32)
        pair = np.empty((len(wx), 2), np.float32)
        pair[:, 0], pair[:, 1] = wx, wy
        gxy.view(np.uint64).ravel()[self.gidx] = pair.view(np.uint64).ravel()  # one 8-byte scatter per pixel
        gxy[obst] = np.nan
        return Frame(
            rgb=rgb,
            kind=kind.reshape(cam_h, cam_w),
            ground_xy=gxy.reshape(cam_h, cam_w, 2),
            depth=depth.reshape(cam_h, cam_w),
            pose=(x, y, yaw),
            t=t,
        )

    def _ground(self, img: np.ndarray, x: float, y: float, yaw: float, lamp: bool) -> tuple[np.ndarray, np.ndarray]:
        """Shade every ground pixel into ``img``; returns their ENU points (as the ground truth sees them)."""
        w = self.world
        c, s = math.cos(yaw), math.sin(yaw)
        wx = x + c * self.gx - s * self.gy
        wy = y + s * self.gx + c * self.gy
        ny, nx = w.shape
        ix = ((wx - w.x0) * (1.0 / w.resolution_m)).astype(np.int32)
        iy = ((wy - w.y0) * (1.0 / w.resolution_m)).astype(np.int32)
        np.clip(ix, 0, nx - 1, out=ix)
        np.clip(iy, 0, ny - 1, out=iy)
        iy *= nx
        iy += ix
        cell = iy
        mat = np.take(w.material.ravel(), cell)
        tx = (wx * TEXELS_PER_M).astype(np.int32)
        tx &= TILE - 1
        ty = (wy * TEXELS_PER_M).astype(np.int32)
        ty &= TILE - 1
        tidx = mat.astype(np.int32)
        tidx *= TILE
        tidx += ty
        tidx *= TILE
        tidx += tx
        col = np.take(self._tex32, tidx).view(np.int8).reshape(-1, 4).astype(np.float32)
        col *= self._detail4
        col += np.take(self._mean4, mat, axis=0)
        if w.shadow is not None:
            light = np.take(self._light_lut, np.take(w.shadow.ravel(), cell))
        else:
            light = np.full(len(cell), self._light_lut[0], np.float32)
        if lamp:
            light += self.lamp_g
        light *= self._one_minus_hg
        # (N, 4) × (N, 1) broadcasts slowly in numpy; a 4-channel cv2 multiply is twice as fast
        cv2.multiply(col, cv2.merge([light, light, light, light]).reshape(-1, 4), dst=col)
        wet = np.flatnonzero(np.take(self._wet_lut, mat))
        if len(wet):
            col[wet] = col[wet] * 0.55 + self._wet4 * self._one_minus_hg[wet, None]
        img[self.gidx] = cv2.add(col, self._haze_add4, dtype=cv2.CV_8U).view(np.uint32).ravel()
        return wx, wy

    def sun_pixel(self, yaw: float) -> tuple[float, float] | None:
        """Where the sun is in the image (for glare), or None when it is not in view or down."""
        if self.env.sun_elevation_rad <= 0:
            return None
        p = self.mount.robot_to_camera((self._sun_robot(yaw) * 1e4 + self.origin)[None].astype(np.float64))
        uv, ok = self.camera.project(p)
        return (float(uv[0, 0]), float(uv[0, 1])) if ok[0] else None

    def _sun_robot(self, yaw: float) -> np.ndarray:
        c, s = math.cos(yaw), math.sin(yaw)
        e = self.sun_world
        return np.array([c * e[0] + s * e[1], -s * e[0] + c * e[1], e[2]], np.float32)

    # ---------------------------------------------------------------------------------------------

    def _primitives(self, x: float, y: float, yaw: float, t: float) -> list[tuple]:
        """Obstacles near enough to draw, in the robot frame: (type, params, rgb, kind), in world order."""
        w = self.world
        c, s = math.cos(yaw), math.sin(yaw)

        def to_robot(px: np.ndarray, py: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            dx, dy = px - x, py - y
            return c * dx + s * dy, -s * dx + c * dy

        prims: list[tuple] = []
        cyl = w.cylinders.data
        if len(cyl):
            rx, ry = to_robot(cyl[:, 0], cyl[:, 1])
            for k in np.flatnonzero(np.hypot(rx, ry) < _VIEW_M + cyl[:, 2]):
                r, z0, h = cyl[k, 2], cyl[k, 3], cyl[k, 4]
                prims.append(("cyl", (rx[k], ry[k], r, z0, h), w.cylinders.rgb[k], w.cylinders.kind[k]))
        peds = w.pedestrians.positions(t)
        if len(peds):
            rx, ry = to_robot(peds[:, 0], peds[:, 1])
            for k in np.flatnonzero(np.hypot(rx, ry) < _VIEW_M):
                prims.append(("cyl", (rx[k], ry[k], 0.22, 0.0, 1.45), w.pedestrians.rgb[k], "pedestrian"))
                prims.append(("sph", (rx[k], ry[k], 1.6, 0.13), np.array([205, 160, 130], np.float32), "head"))
        sph = w.spheres.data
        if len(sph):
            rx, ry = to_robot(sph[:, 0], sph[:, 1])
            for k in np.flatnonzero(np.hypot(rx, ry) < _VIEW_M + sph[:, 3]):
                prims.append(("sph", (rx[k], ry[k], sph[k, 2], sph[k, 3]), w.spheres.rgb[k], "canopy"))
        box = w.boxes.data
        if len(box):
            rx, ry = to_robot(box[:, 0], box[:, 1])
            reach = np.hypot(box[:, 2], box[:, 3])
            for k in np.flatnonzero(np.hypot(rx, ry) < _VIEW_M * 2 + reach):
                hl, hw, byaw, z0, h = box[k, 2:7]
                prims.append(("box", (rx[k], ry[k], hl, hw, byaw - yaw, z0, h), w.boxes.rgb[k], w.boxes.kind[k]))
        return prims

    def _in_view(self, typ: str, p: tuple) -> bool:
        """Cheap cull: not entirely outside the horizontal field of view, and not thinner than a pixel."""
        o, fwd = self.origin, self.cam_fwd_robot
        rel_x, rel_y = p[0] - o[0], p[1] - o[1]
        dist = math.hypot(rel_x, rel_y)
        size = _radius(typ, p)
        if dist > size + 0.5:
            cosang = (rel_x * fwd[0] + rel_y * fwd[1]) / dist
            if math.acos(max(-1.0, min(1.0, cosang))) - math.asin(min(1.0, size / dist)) > math.radians(80):
                return False
            if typ != "box" and size / dist < 0.0015:
                return False
        return True

    def _obstacles(
        self, img: np.ndarray, depth: np.ndarray, x: float, y: float, yaw: float, t: float, lamp: bool
    ) -> np.ndarray:
        """Ray-cast the obstacles into the depth buffer, then shade each one where it stayed in front.

        Returns the flat indices of obstacle pixels. Casting first and shading after means a pixel that
        several obstacles cover is shaded once, by the one that ends up in front.
        """
        prims = [pr for pr in self._primitives(x, y, yaw, t) if self._in_view(pr[0], pr[1])]
        if not prims:
            return np.zeros(0, np.int64)
        cam_h, cam_w = self.camera.height, self.camera.width
        depth2 = depth.reshape(cam_h, cam_w)
        owner = np.full(cam_h * cam_w, -1, np.int32)
        owner2 = owner.reshape(cam_h, cam_w)
        hits: list[_Hits] = []
        for k, ((typ, p, _rgb, _kind), bb) in enumerate(zip(prims, self._bboxes(prims), strict=True)):
            if bb is None:
                continue
            h = self._cast(k, typ, p, bb, depth2, owner2)
            if h is not None:
                hits.append(h)
        sun_r = self._sun_robot(yaw).astype(np.float32)
        inv_fog = np.float32(-1.0 / self.env.fog_distance_m())
        # colour = rgb·tint·s + haze·hz − 0.5 per channel (s: shade × clear air, hz: haze fraction; −0.5
        # because the conversion rounds where the straightforward renderer truncated): one cv2.transform
        affine = np.zeros((4, 5), np.float32)
        affine[:3, 3] = self.haze_rgb * (self.ambient + 0.6 * self.direct)
        affine[:3, 4] = -0.5
        amb, dr = np.float32(self.ambient), np.float32(self.direct * 1.2)
        shown = []
        for hit in hits:
            keep = owner[hit.idx] == hit.k
            if keep.all():
                idx, tt, z, face, n = hit.idx, hit.tt, hit.z, hit.face, hit.n
            elif keep.any():
                idx, tt, z = hit.idx[keep], hit.tt[keep], hit.z[keep]
                face = None if hit.face is None else hit.face[keep]
                n = hit.n if face is not None else hit.n[keep]
            else:
                continue
            _typ, _p, rgb, kname = prims[hit.k]
            m = len(idx)
            if face is not None:  # a box: shading is constant per face
                shade = np.take(amb + dr * np.clip(n @ sun_r, 0, 1) + 0.08 * n[:, 2], face)
            else:
                shade = amb + dr * np.clip(n @ sun_r, 0, 1) + 0.08 * n[:, 2]
            dx = dy = None
            if lamp or kname in _PATTERNED:
                dx, dy = self._rx.ravel()[idx], self._ry.ravel()[idx]
            if lamp:
                nn = n if face is None else np.take(n, face, axis=0)
                shade += np.clip(1.0 - tt / 6.0, 0, 1) ** 2 * 1.5 * np.clip(-(nn[:, 0] * dx + nn[:, 1] * dy), 0, 1)
            clear = np.exp(tt * inv_fog)  # 1 − haze
            shade *= clear
            gain, sel, kept, added = _pattern(kname, z, tt, dx, dy)
            if gain is not None:
                shade *= gain
            np.subtract(1.0, clear, out=clear)
            lit = cv2.merge([shade, shade, shade, clear])
            if sel is None:  # plain colour: fold it into the transform
                affine[0, 0], affine[1, 1], affine[2, 2] = rgb * self.tint
            else:
                col = np.empty((m, 4), np.float32)
                col[:] = np.append(rgb, 1.0)
                col[sel, :3] = col[sel, :3] * kept + added
                lit = cv2.multiply(col, lit.reshape(m, 4)).reshape(m, 1, 4)
                affine[0, 0], affine[1, 1], affine[2, 2] = self.tint
            img[idx] = cv2.convertScaleAbs(cv2.transform(lit, affine)).view(np.uint32).ravel()
            shown.append(idx)
        return np.concatenate(shown) if shown else np.zeros(0, np.int64)

    def _cast(
        self, k: int, typ: str, p: tuple, bb: tuple[int, int, int, int], depth2: np.ndarray, owner2: np.ndarray
    ) -> _Hits | None:
        """Exact ray-primitive intersection inside one bounding box; updates depth and owner there.

        The arithmetic (and its dtypes) is the straightforward renderer's, so silhouettes, and with
        them the ground-truth masks, are bit-for-bit the same.
        """
        o = self.origin
        v0, v1, u0, u1 = bb
        dx, dy, dz = self._rx[v0:v1, u0:u1], self._ry[v0:v1, u0:u1], self._rz[v0:v1, u0:u1]
        if typ == "cyl":
            px, py, r, z0, h = p
            ox, oy = o[0] - px, o[1] - py
            a = dx * dx + dy * dy + 1e-12
            b = dx * ox + dy * oy
            cc = ox * ox + oy * oy - r * r
            disc = b * b - a * cc
            with np.errstate(invalid="ignore"):
                tt = (-b - np.sqrt(disc)) / a
            z = o[2] + tt * dz
            hit = (disc > 0) & (tt > 0) & (z >= z0) & (z <= z0 + h)
        elif typ == "sph":
            px, py, pz, r = p
            ox, oy, oz = o[0] - px, o[1] - py, o[2] - pz
            b = dx * ox + dy * oy + dz * oz
            cc = ox * ox + oy * oy + oz * oz - r * r
            disc = b * b - cc
            with np.errstate(invalid="ignore"):
                tt = -b - np.sqrt(disc)
            hit = (disc > 0) & (tt > 0)
        else:
            px, py, hl, hw, byaw, z0, h = p
            cb, sb = math.cos(byaw), math.sin(byaw)
            ox, oy = o[0] - px, o[1] - py
            lox, loy = cb * ox + sb * oy, -sb * ox + cb * oy
            ldx, ldy = cb * dx + sb * dy, -sb * dx + cb * dy
            iz_ = self._inv_rz[v0:v1, u0:u1]
            with np.errstate(divide="ignore", invalid="ignore"):
                ix_ = 1.0 / np.where(np.abs(ldx) < 1e-9, 1e-9, ldx)
                iy_ = 1.0 / np.where(np.abs(ldy) < 1e-9, 1e-9, ldy)
                t1x, t2x = (-hl - lox) * ix_, (hl - lox) * ix_
                t1y, t2y = (-hw - loy) * iy_, (hw - loy) * iy_
                t1z, t2z = (z0 - o[2]) * iz_, (z0 + h - o[2]) * iz_
            nearx, neary = np.minimum(t1x, t2x), np.minimum(t1y, t2y)
            tt = np.maximum(np.maximum(nearx, neary), np.minimum(t1z, t2z))
            far = np.minimum(np.minimum(np.maximum(t1x, t2x), np.maximum(t1y, t2y)), np.maximum(t1z, t2z))
            hit = (tt < far) & (tt > 0)
        dblk = depth2[v0:v1, u0:u1]
        hit &= tt < dblk
        if not hit.any():
            return None
        tt_h = tt[hit]
        dblk[hit] = tt_h
        owner2[v0:v1, u0:u1][hit] = k
        idx = self._pix[v0:v1, u0:u1][hit]
        # shading needs no float64: the rest is float32 on the compacted hits
        f32 = np.float32
        t32 = tt_h.astype(f32)
        hdz = dz[hit]
        z = f32(o[2]) + t32 * hdz
        if typ == "box":
            # entry face: x slab, else y slab, else the top (as the straightforward renderer decides)
            axis_x = tt_h == nearx[hit]
            axis_y = (tt_h == neary[hit]) & ~axis_x
            face = np.zeros(len(tt_h), np.uint8)
            face[axis_x] = np.where(ldx[hit][axis_x] > 0, 1, 2)
            face[axis_y] = np.where(ldy[hit][axis_y] > 0, 3, 4)
            normals = np.array([[0, 0, 1], [-cb, -sb, 0], [cb, sb, 0], [sb, -cb, 0], [-sb, cb, 0]], f32)
            return _Hits(k, idx, t32, z, normals, face)
        hdx, hdy = dx[hit], dy[hit]
        n = np.empty((len(tt_h), 3), f32)
        n[:, 0] = (f32(ox) + t32 * hdx) / f32(r)
        n[:, 1] = (f32(oy) + t32 * hdy) / f32(r)
        n[:, 2] = 0.0 if typ == "cyl" else (f32(oz) + t32 * hdz) / f32(r)
        return _Hits(k, idx, t32, z, n)

    def _bboxes(self, prims: list[tuple]) -> list[tuple[int, int, int, int] | None]:
        """Image rows/cols that may show each primitive: its outline's edges, projected all at once.

        Boxes use their own (rotated) edges, not an axis-aligned box around them: a wall seen at 45°
        would otherwise be ray-cast over several times its area.
        """
        o = self.origin.astype(np.float64)
        lo, hi, pose, is_box = _outline_extents(prims)
        allp = _outline_points(lo, hi, pose)
        inside = _camera_inside(o, lo, hi, pose, is_box)
        in_front = _in_front_test(o, self.cam_fwd_robot.astype(np.float64))
        keep = in_front(allp)
        uv = np.full((*allp.shape[:2], 2), np.nan)
        if keep.any():
            uv[keep], _ = self.camera.project(self.mount.robot_to_camera(allp[keep]))
        ok = np.isfinite(uv).all(axis=-1)
        with np.errstate(invalid="ignore"):
            # per component: numpy reduces the middle axis of (P, S, 2) an order of magnitude slower
            lo_uv = np.stack([np.where(ok, uv[..., i], np.inf).min(axis=1) for i in (0, 1)], axis=1)
            hi_uv = np.stack([np.where(ok, uv[..., i], -np.inf).max(axis=1) for i in (0, 1)], axis=1)
        self._refine_outlines(in_front, keep, allp, uv, lo_uv, hi_uv, ok)
        return self._clip_to_image(inside, ok, lo_uv, hi_uv)

    def _refine_outlines(
        self,
        in_front: Callable[[np.ndarray], np.ndarray],
        keep: np.ndarray,
        allp: np.ndarray,
        uv: np.ndarray,
        lo_uv: np.ndarray,
        hi_uv: np.ndarray,
        ok: np.ndarray,
    ) -> None:
        """Widen ``lo_uv``/``hi_uv`` (and ``ok``) in place where the outline's samples miss its projection.

        Samples alone can miss the outline: fisheye bends a near edge between them, and an edge that
        leaves the projectable cone must still pull the box out to the image border. Refine both kinds of
        segment: the cone crossing is found by bisection (on the kept side), then every such segment and
        every long projected one gets points about every 8 px along it (the bend between them is then far
        below the 3 px margin).
        """
        n_prims = len(keep)
        e, pe, pu = keep.reshape(n_prims, 12, -1), allp.reshape(n_prims, 12, -1, 3), uv.reshape(n_prims, 12, -1, 2)
        ip, ie, js = np.nonzero(e[..., :-1] != e[..., 1:])
        a0, b0 = pe[ip, ie, js], pe[ip, ie, js + 1]
        flip = ~e[ip, ie, js]
        a0[flip], b0[flip] = b0[flip], a0[flip].copy()
        for _ in range(20):  # 1e-6 of the sample spacing
            mid = (a0 + b0) / 2
            k = in_front(mid)
            a0[k], b0[~k] = mid[k], mid[~k]
        b0 = np.where(flip[:, None], pe[ip, ie, js + 1], pe[ip, ie, js])  # the kept sample
        with np.errstate(invalid="ignore"):
            step = pu[..., 1:, :] - pu[..., :-1, :]
            chord = np.hypot(step[..., 0], step[..., 1])
        lp, le, ls = np.nonzero(chord > 16.0)
        seg_p = np.concatenate([ip, lp])
        seg_a = np.concatenate([a0, pe[lp, le, ls]])
        seg_b = np.concatenate([b0, pe[lp, le, ls + 1]])
        n_sub = np.concatenate([np.full(len(ip), 32), np.ceil(chord[lp, le, ls] / 8.0)]).astype(np.int64)
        if len(seg_p):
            n_sub = np.minimum(n_sub, 256)
            rep = np.repeat(np.arange(len(seg_p)), n_sub)
            t = (np.arange(len(rep)) - np.repeat(np.cumsum(n_sub) - n_sub, n_sub)) / np.repeat(n_sub, n_sub)
            q = seg_a[rep] + (seg_b[rep] - seg_a[rep]) * t[:, None]
            front = in_front(q)
            q, rep = q[front], rep[front]
            xuv, _ = self.camera.project(self.mount.robot_to_camera(q))
            fin = np.isfinite(xuv).all(axis=1)
            owner = seg_p[rep[fin]]
            np.minimum.at(lo_uv, owner, xuv[fin])
            np.maximum.at(hi_uv, owner, xuv[fin])
            ok[owner, 0] = True

    def _clip_to_image(
        self, inside: np.ndarray, ok: np.ndarray, lo_uv: np.ndarray, hi_uv: np.ndarray
    ) -> list[tuple[int, int, int, int] | None]:
        """Each primitive's (v0, v1, u0, u1) with a 3 px margin, clipped to the image; None when off it."""
        any_ok = ok.any(axis=1)
        cam_w, cam_h = self.camera.width, self.camera.height
        out: list[tuple[int, int, int, int] | None] = []
        for i in range(len(inside)):
            if inside[i]:
                out.append((0, cam_h, 0, cam_w))
                continue
            if not any_ok[i]:
                out.append(None)
                continue
            u0 = max(int(lo_uv[i, 0]) - 3, 0)
            u1 = min(int(hi_uv[i, 0]) + 4, cam_w)
            v0 = max(int(lo_uv[i, 1]) - 3, 0)
            v1 = min(int(hi_uv[i, 1]) + 4, cam_h)
            out.append(None if u0 >= u1 or v0 >= v1 else (v0, v1, u0, u1))
        return out

    def _bbox(self, typ: str, p: tuple) -> tuple[int, int, int, int] | None:
        """One primitive's image bounding box (see :meth:`_bboxes`)."""
        return self._bboxes([(typ, p, None, None)])[0]


def _unit_box_edges(n: int = 10) -> np.ndarray:
    t = np.linspace(0, 1, n)
    out = []
    for axis in range(3):
        others = [a for a in range(3) if a != axis]
        for bits in ((0, 0), (0, 1), (1, 0), (1, 1)):
            p = np.empty((n, 3))
            p[:, axis] = t
            for o, bit in zip(others, bits, strict=True):
                p[:, o] = bit
            out.append(p)
    return np.vstack(out)


_UNIT_EDGES_FINE = _unit_box_edges(16)  #: 12 box edges × 16 samples; long bent edges are refined further


def _outline_extents(prims: list[tuple]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per primitive: its extents (boxes in their own frame, others in the robot frame), pose and box flag."""
    n_prims = len(prims)
    lo, hi = np.zeros((n_prims, 3)), np.zeros((n_prims, 3))  # local (boxes) or robot-frame extents
    pose = np.zeros((n_prims, 3))  # boxes: centre x, y and yaw; others stay at identity
    is_box = np.zeros(n_prims, bool)
    for i, (typ, p, *_) in enumerate(prims):
        if typ == "box":
            px, py, hl, hw, byaw, z0, h = p
            lo[i], hi[i], pose[i], is_box[i] = (-hl, -hw, z0), (hl, hw, z0 + h), (px, py, byaw), True
        elif typ == "cyl":
            px, py, r, z0, h = p
            lo[i], hi[i] = (px - r, py - r, z0), (px + r, py + r, z0 + h)
        else:
            px, py, pz, r = p
            lo[i], hi[i] = (px - r, py - r, pz - r), (px + r, py + r, pz + r)
    return lo, hi, pose, is_box


def _outline_points(lo: np.ndarray, hi: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """Samples along the 12 edges of every primitive's extents, in the robot frame: (P, 12 × S, 3)."""
    loc = lo[:, None] + (hi - lo)[:, None] * _UNIT_EDGES_FINE  # (P, 12 edges × S samples, 3)
    cb, sb = np.cos(pose[:, 2:3]), np.sin(pose[:, 2:3])
    allp = np.empty_like(loc)
    allp[..., 0] = pose[:, 0:1] + cb * loc[..., 0] - sb * loc[..., 1]
    allp[..., 1] = pose[:, 1:2] + sb * loc[..., 0] + cb * loc[..., 1]
    allp[..., 2] = loc[..., 2]
    return allp


def _camera_inside(o: np.ndarray, lo: np.ndarray, hi: np.ndarray, pose: np.ndarray, is_box: np.ndarray) -> np.ndarray:
    """Whether the camera at ``o`` is inside each primitive's extents: it then sees the primitive everywhere."""
    n_prims = len(lo)
    cb, sb = np.cos(pose[:, 2:3]), np.sin(pose[:, 2:3])
    # boxes are tested in their own frame, where their extents are axis-aligned
    ox, oy = o[0] - pose[:, 0], o[1] - pose[:, 1]
    o_loc = np.stack(
        [
            np.where(is_box, cb[:, 0] * ox + sb[:, 0] * oy, o[0]),
            np.where(is_box, -sb[:, 0] * ox + cb[:, 0] * oy, o[1]),
            np.full(n_prims, o[2]),
        ],
        axis=1,
    )
    return np.all((o_loc >= lo) & (o_loc <= hi), axis=1)


def _in_front_test(o: np.ndarray, fwd: np.ndarray) -> Callable[[np.ndarray], np.ndarray]:
    """Whether points are within the projectable cone around the camera's forward axis."""
    cos_max = math.cos(_MAX_OFF_AXIS)

    def in_front(q: np.ndarray) -> np.ndarray:
        rel = q - o
        # norms spelled out: numpy reduces a length-3 last axis one row at a time
        rx, ry, rz = rel[..., 0], rel[..., 1], rel[..., 2]
        norm = np.sqrt(rx * rx + ry * ry + rz * rz)
        return (rx * fwd[0] + ry * fwd[1] + rz * fwd[2]) / np.maximum(norm, 1e-9) > cos_max

    return in_front


def _radius(typ: str, p: tuple) -> float:
    """Horizontal bounding radius of a primitive."""
    if typ == "box":
        return math.hypot(p[2], p[3])
    return p[2] if typ == "cyl" else p[3]


_PATTERNED = frozenset({"building", "pedestrian", "canopy", "wall", "pole"})  #: kinds with surface detail


def _pattern(
    kind: str, z: np.ndarray, tt: np.ndarray, dx: np.ndarray | None, dy: np.ndarray | None
) -> tuple[np.ndarray | None, np.ndarray | None, float, np.ndarray]:
    """Per-kind surface detail (building windows, clothing, leaf noise, mortar, pole bands), in a form the
    shader folds in cheaply: a brightness factor joins the per-pixel shade, recoloured pixels are few.

    Returns (brightness factor per pixel or None, pixels recoloured or None, how much of their colour
    they keep, RGB added to them). Modulo via floor: ``np.remainder`` is many times slower.
    """
    none = np.zeros(3, np.float32)
    if kind == "building":
        assert dx is not None and dy is not None
        u = (dx + dy * 0.7) * tt * 0.5
        zm = z - np.floor(z * np.float32(1 / 3.2)) * np.float32(3.2)
        um = u - np.floor(u * np.float32(1 / 1.6)) * np.float32(1.6)
        win = (zm > 1.0) & (zm < 2.4) & (um < 0.9) & (z > 1.2)
        return None, np.flatnonzero(win), 0.35, np.array([40, 50, 65], np.float32)
    if kind == "pedestrian":
        return None, np.flatnonzero(z < 0.8), 0.0, np.array([35, 38, 55], np.float32)
    if kind == "canopy":
        assert dx is not None and dy is not None
        n = np.sin(dx * tt * 9.0) * np.sin(dy * tt * 11.0) * np.sin(z * 13.0)
        return 0.8 + 0.35 * n, None, 1.0, none
    if kind == "wall":
        mortar = z - np.floor(z * np.float32(1 / 0.075)) * np.float32(0.075) < 0.012
        return None, np.flatnonzero(mortar), 0.6, np.full(3, 60, np.float32)
    if kind == "pole":
        return (0.9 + 0.1 * (z > 3.0)).astype(np.float32), None, 1.0, none
    return None, None, 1.0, none


def _skyline(seed: int, city: bool) -> np.ndarray:
    """Elevation (rad) of distant trees / buildings per azimuth bin (world-fixed, 0.25° bins)."""
    rng = np.random.default_rng(seed + 99)
    n = 1440
    base = np.convolve(rng.normal(0, 1, n + 40), np.ones(41) / 41, "valid")[:n]
    el = math.radians(1.5) + math.radians(1.2) * base + math.radians(0.4) * rng.random(n)
    k = 0
    while k < n:
        width = int(rng.integers(8, 60))
        if rng.random() < (0.6 if city else 0.25):
            el[k : k + width] = np.maximum(el[k : k + width], math.radians(rng.uniform(2.5, 7 if city else 4)))
        k += width + int(rng.integers(5, 60))
    return el.astype(np.float32)
