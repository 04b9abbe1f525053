"""The renderer's fast paths against the straightforward computation they replace.

Ground truth must not move at all: obstacle silhouettes (``kind``), depth, ground points and the
traversability mask are compared exactly with a ray cast over the whole frame (no bounding boxes).
Colours may differ by rounding only: ground and sky are compared with the per-pixel formulas, effects
with the plain numpy chain.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from genie.geometry.robots import get_profile
from genie.sim import materials as M
from genie.sim.effects import Effects, FrameMotion
from genie.sim.environment import Environment
from genie.sim.groundtruth import traversability_mask
from genie.sim.render import GROUND, OBSTACLE, SKY, Renderer, _pattern
from genie.sim.textures import TEXELS_PER_M, TILE
from genie.sim.world import World, empty_world, paint_rect
from genie.sim.worldgen import generate

ZERO = get_profile("earth_rover_zero")
MINI = get_profile("earth_rover_mini")
NORTH = math.pi / 2


class FullFrameRenderer(Renderer):
    """Ray-casts every primitive over the whole image: the straightforward (slow) reference."""

    def _bboxes(self, prims):
        return [(0, self.camera.height, 0, self.camera.width)] * len(prims)


def cluttered_world() -> World:
    """Obstacles that stress bounding boxes: long oblique walls close by, a box around the camera, people."""
    w = empty_world((60, 60))
    paint_rect(w, -30, 8, 30, 9, M.GRASS)
    paint_rect(w, 2, 2, 4, 4, M.PUDDLE)
    w.boxes.add(0.0, 3.0, 30.0, 0.25, math.radians(35), 0.9, (150, 60, 50), "wall")
    w.boxes.add(-3.0, 2.0, 12.0, 0.3, math.radians(80), 2.5, (140, 130, 120), "wall")
    w.boxes.add(6.0, 12.0, 8.0, 6.0, math.radians(20), 12.0, (120, 110, 100), "building")
    w.boxes.add(0.0, 0.0, 1.0, 1.0, 0.0, 0.2, (90, 80, 70), "bench", z0=0.45)  # the camera is inside it
    w.boxes.add(1.5, 5.0, 1.2, 0.5, math.radians(-30), 0.5, (90, 60, 40), "bench")
    w.cylinders.add(0.4, 1.2, 0.05, 2.5, (60, 60, 60), "pole")
    w.cylinders.add(-1.0, 7.0, 0.3, 1.0, (40, 70, 40), "bin")
    w.spheres.add(-2.0, 9.0, 3.0, 1.5, (50, 90, 40))
    w.pedestrians.add((-4.0, 6.0), (4.0, 6.0), 1.2, 0.0, (120, 40, 40))
    w.invalidate()
    return w


def frames_equal_exactly(fast, slow) -> None:
    assert np.array_equal(fast.kind, slow.kind)
    assert np.array_equal(fast.depth, slow.depth)
    assert np.array_equal(fast.ground_xy, slow.ground_xy, equal_nan=True)


@pytest.mark.parametrize("profile", [ZERO, MINI], ids=["zero", "mini"])
def test_obstacle_bounding_boxes_never_clip_a_silhouette(profile):
    w = cluttered_world()
    env = Environment(12.0, "clear")
    fast = Renderer(w, profile.camera, profile.mount, env)
    slow = FullFrameRenderer(w, profile.camera, profile.mount, env)
    for yaw in np.linspace(0, 2 * math.pi, 7, endpoint=False):
        a, b = fast.render(0.0, 0.0, float(yaw), 1.0), slow.render(0.0, 0.0, float(yaw), 1.0)
        assert (a.kind == OBSTACLE).any()
        frames_equal_exactly(a, b)
        assert np.array_equal(traversability_mask(w, a), traversability_mask(w, b))


def test_generated_city_frames_match_full_frame_cast():
    w = generate("city", 3, size_m=120)
    env = Environment(18.0, "rain")
    fast = Renderer(w, ZERO.camera, ZERO.mount, env)
    slow = FullFrameRenderer(w, ZERO.camera, ZERO.mount, env)
    route = w.route_xy
    for i in np.linspace(0, len(route) - 2, 4).astype(int):
        x, y = (float(v) for v in route[i])
        yaw = float(np.arctan2(*(route[i + 1] - route[i])[::-1])) + 0.4
        a, b = fast.render(x, y, yaw, 2.0), slow.render(x, y, yaw, 2.0)
        frames_equal_exactly(a, b)
        assert np.array_equal(traversability_mask(w, a), traversability_mask(w, b))
        assert np.abs(a.rgb.astype(int) - b.rgb).max() <= 1  # same winner per pixel → same colour


def reference_ground(r: Renderer, x: float, y: float, yaw: float, lamp: bool) -> np.ndarray:
    """(N_ground, 3) float colours by the straightforward per-pixel formula."""
    w = r.world
    c, s = math.cos(yaw), math.sin(yaw)
    wx = x + c * r.gx - s * r.gy
    wy = y + s * r.gx + c * r.gy
    ny, nx = w.shape
    ix = np.clip(((wx - w.x0) * (1.0 / w.resolution_m)).astype(np.int32), 0, nx - 1)
    iy = np.clip(((wy - w.y0) * (1.0 / w.resolution_m)).astype(np.int32), 0, ny - 1)
    mat = w.material[iy, ix]
    tx = (wx * TEXELS_PER_M).astype(np.int32) & (TILE - 1)
    ty = (wy * TEXELS_PER_M).astype(np.int32) & (TILE - 1)
    tex = r.textures[(mat.astype(np.int32) * TILE + ty) * TILE + tx]
    col = r.mean_rgb[mat] + tex * r.detail
    light = r.ambient + r.direct * (1.0 - w.shadow[iy, ix] * (0.85 / 255.0))
    if lamp:
        light = light + r.lamp_g
    col = col * (light[:, None] * r.tint)
    wet = (mat == M.PUDDLE) | (mat == M.WATER)
    col[wet] = col[wet] * 0.55 + r.haze_rgb * 0.45 * (r.ambient + r.direct)
    col += (r.haze_rgb * (r.ambient + 0.6 * r.direct) - col) * r.haze_g
    return np.clip(col, 0, 255)


@pytest.mark.parametrize(
    ("hour", "weather", "lamp"), [(12.0, "clear", False), (23.0, "rain", True), (7.0, "fog", False)]
)
def test_ground_colours_match_the_per_pixel_formula(hour, weather, lamp):
    w = cluttered_world()
    r = Renderer(w, ZERO.camera, ZERO.mount, Environment(hour, weather))
    x, y, yaw = 0.3, -0.2, NORTH + 0.3
    f = r.render(x, y, yaw, 0.0, lamp=lamp)
    ref = reference_ground(r, x, y, yaw, lamp)
    got = f.rgb.reshape(-1, 3)[r.gidx].astype(float)
    visible = f.kind.ravel()[r.gidx] == GROUND
    err = np.abs(got - ref)[visible]
    assert err.max() <= 1.01  # rounding instead of truncation, a float32 light table


def test_sky_panorama_matches_the_per_pixel_formula():
    w = generate("city", 3, size_m=120)
    env = Environment(18.5, "clear")  # low sun: glow near the skyline
    r = Renderer(w, ZERO.camera, ZERO.mount, env)
    yaw = 1.234
    f = r.render(float(w.route_xy[0, 0]), float(w.route_xy[0, 1]), yaw)
    # straightforward: per pixel, from its own ray
    az = r.sky_az + yaw
    n = len(r.skyline)
    bins = ((az % (2 * math.pi)) * (n / (2 * math.pi))).astype(np.int32) % n
    sky = r.sky_base.copy()
    glow = np.clip(r.rays.reshape(-1, 3)[r.sidx] @ r._sun_robot(yaw), 0, 1) ** 24 * 90
    sky += glow[:, None]
    below = r.sky_el < r.skyline[bins]
    shade = r.haze_rgb * 0.55 * (0.4 + 0.6 * (r.ambient + r.direct))
    sky[below] = shade * (0.9 + 0.1 * np.sin(az[below] * 40.0))[:, None]
    ref = np.floor(np.clip(sky, 0, 255))
    is_sky = f.kind.ravel()[r.sidx] == SKY
    err = np.abs(f.rgb.reshape(-1, 3)[r.sidx].astype(float) - ref)[is_sky]
    assert err.mean() < 0.5
    assert (err.max(axis=1) <= 3).mean() > 0.99  # bins: only the skyline's edges may move by a pixel


def reference_surface(kind, base, z, tt, dx, dy):
    """The straightforward per-kind surface detail."""
    col = base.copy()
    if kind == "building":
        u = (dx * tt * 1.0 + dy * tt * 0.7) * 0.5
        win = ((z % 3.2) > 1.0) & ((z % 3.2) < 2.4) & ((u % 1.6) < 0.9) & (z > 1.2)
        col[win] = col[win] * 0.35 + np.array([40, 50, 65], np.float32)
    elif kind == "pedestrian":
        col[z < 0.8] = np.array([35, 38, 55], np.float32)
    elif kind == "canopy":
        n = np.sin(dx * tt * 9.0) * np.sin(dy * tt * 11.0) * np.sin(z * 13.0)
        col = col * (0.8 + 0.35 * n[..., None])
    elif kind == "wall":
        mortar = (z % 0.075) < 0.012
        col[mortar] = col[mortar] * 0.6 + 60
    elif kind == "pole":
        col = col * (0.9 + 0.1 * (z > 3.0))[..., None]
    return col


@pytest.mark.parametrize("kind", ["building", "pedestrian", "canopy", "wall", "pole", "bench"])
def test_surface_patterns_match_the_straightforward_detail(kind):
    rng = np.random.default_rng(1)
    m = 20000
    z = rng.uniform(0, 12, m).astype(np.float32)
    tt = rng.uniform(0.5, 40, m).astype(np.float32)
    dx, dy = (rng.uniform(-1, 1, m).astype(np.float32) for _ in range(2))
    base = np.broadcast_to(np.array([120, 100, 80], np.float32), (m, 3))
    ref = reference_surface(kind, base, z, tt, dx, dy)
    gain, sel, kept, added = _pattern(kind, z, tt, dx, dy)
    col = base.copy()
    if sel is not None:
        col[sel] = col[sel] * kept + added
    if gain is not None:
        col = col * gain[:, None]
    close = np.abs(col - ref).max(axis=1) < 0.01
    assert close.mean() > 0.999  # float32 floor-modulo may flip a pattern edge on a rare pixel


def test_rendering_is_deterministic():
    w = generate("park", 4, size_m=120)
    env = Environment(21.75, "rain")
    a = Renderer(w, MINI.camera, MINI.mount, env)
    b = Renderer(w, MINI.camera, MINI.mount, env)
    x, y = (float(v) for v in w.route_xy[1])
    fa, fb = a.render(x, y, 0.7, 3.0, lamp=True), b.render(x, y, 0.7, 3.0, lamp=True)
    assert np.array_equal(fa.rgb, fb.rgb) and np.array_equal(fa.kind, fb.kind)
    fx = MINI.camera.width, MINI.camera.height
    ea, eb = Effects(*fx, env, seed=3), Effects(*fx, env, seed=3)
    out = ea.apply(fa.rgb, 5, FrameMotion(1.0, 0.4), None)
    assert np.array_equal(out, eb.apply(fa.rgb, 5, FrameMotion(1.0, 0.4), None))
    assert not np.array_equal(out, ea.apply(fa.rgb, 6, FrameMotion(1.0, 0.4), None))


def reference_effects(fx: Effects, rgb, frame_index, motion, sun_px, drop_blur: bool = True) -> np.ndarray:
    """The plain numpy effects chain (full-resolution blurs, float temporaries, truncation)."""
    rng = np.random.default_rng(frame_index * 7919 + 17)
    img = rgb
    blur_px = int(min(25, abs(motion.w) * fx.fx / 30.0 + abs(motion.v) * 3.0))
    if blur_px >= 2:
        img = cv2.blur(img, (blur_px, 1 + blur_px // 6))
    f = img.astype(np.float32)
    env = fx.env
    if sun_px is not None or env.glare > 0:
        strength = env.glare + (0.6 if sun_px is not None and env.weather == "clear" else 0.0)
        if sun_px is not None:
            small = np.zeros((fx.h // 8, fx.w // 8), np.float32)
            cv2.circle(small, (int(sun_px[0] / 8), int(sun_px[1] / 8)), 3, 1.0, -1)
            bloom = cv2.resize(cv2.GaussianBlur(small, (0, 0), 9) * 9, (fx.w, fx.h), interpolation=cv2.INTER_LINEAR)
            f += (bloom * 255 * min(1.0, strength))[..., None] * np.array([1.0, 0.95, 0.8], np.float32)
            cx, cy = fx.w / 2, fx.h / 2
            ghosts = np.zeros((fx.h // 4, fx.w // 4), np.float32)
            for k, rad in ((0.5, 6), (-0.3, 10), (-0.8, 4)):
                gx, gy = int(cx + (sun_px[0] - cx) * k) // 4, int(cy + (sun_px[1] - cy) * k) // 4
                cv2.circle(ghosts, (gx, gy), rad, 1.0, -1, cv2.LINE_AA)
            ghosts = cv2.resize(cv2.GaussianBlur(ghosts, (0, 0), 1.5), (fx.w, fx.h))
            f += (ghosts * 45 * strength)[..., None] * np.array([0.9, 1.0, 0.8], np.float32)
        f = f * (1.0 + 0.35 * strength) + 25 * env.glare
    if fx.rain is not None:
        off = int(rng.integers(0, fx.h))
        f = f * 0.9 + (fx.rain[off : off + fx.h] * 70)[..., None]
        if drop_blur:
            blurred = cv2.GaussianBlur(f, (0, 0), 5)
            f = f * (1 - fx.drops) + blurred * fx.drops
    sigma = 3.0 + (9.0 if env.is_night else 0.0)
    ox, oy = int(rng.integers(0, 64)), int(rng.integers(0, 64))
    f += (fx.noise[oy : oy + fx.h, ox : ox + fx.w] * sigma)[..., None]
    f *= fx.vignette
    return np.clip(f, 0, 255).astype(np.uint8)


@pytest.mark.parametrize(
    ("hour", "weather", "glare"), [(12.0, "clear", 0.0), (22.5, "overcast", 0.4), (15.0, "rain", 0.0)]
)
def test_effects_match_the_plain_chain(hour, weather, glare):
    w = cluttered_world()
    env = Environment(hour, weather, glare)
    r = Renderer(w, ZERO.camera, ZERO.mount, env)
    rgb = r.render(0.0, 0.0, NORTH, 0.0).rgb
    fx = Effects(ZERO.camera.width, ZERO.camera.height, env, seed=2, fx_px=ZERO.camera.fx)
    motion = FrameMotion(1.0, 0.3)
    got = fx.apply(rgb, 4, motion, None).astype(int)
    if fx.rain is None:
        assert np.abs(got - reference_effects(fx, rgb, 4, motion, None)).max() <= 1
        return
    # outside the lens drops the chain is the same; inside, the drop blur is done at quarter resolution
    ref = reference_effects(fx, rgb, 4, motion, None).astype(int)
    dry = fx.drops[..., 0] == 0
    assert np.abs(got - ref)[dry].max() <= 1
    assert np.abs(got - ref)[~dry].mean() < 2.0
    covered = np.zeros_like(dry)
    for y0, y1, x0, x1 in fx._drop_boxes:
        covered[y0:y1, x0:x1] = True
    assert covered[~dry].all()


def test_sun_bloom_and_flare_match_the_plain_chain():
    env = Environment(7.25, "clear", 0.5)
    rgb = np.full((ZERO.camera.height, ZERO.camera.width, 3), 90, np.uint8)
    fx = Effects(ZERO.camera.width, ZERO.camera.height, env, seed=2, fx_px=ZERO.camera.fx)
    sun = (700.0, 120.0)
    got = fx.apply(rgb, 1, FrameMotion(), sun).astype(int)
    ref = reference_effects(fx, rgb, 1, FrameMotion(), sun).astype(int)
    assert got.mean() > rgb.mean() + 20  # over-exposed
    assert np.abs(got - ref).mean() < 1.0 and np.abs(got - ref).max() <= 6  # bloom resampled in two steps


def test_effects_look_the_same_at_half_resolution():
    """The suite renders cameras at half resolution to save time; the sun's bloom and the rain must cover
    the same share of the frame as at full resolution (they used to be sized in pixels, so half-resolution
    frames had a bloom of twice the relative size, 7 × the clipped pixels, and 3.5 × the rain)."""
    w, h = ZERO.camera.width, ZERO.camera.height
    stats = {}
    for s in (1.0, 0.5):
        sw, sh = int(w * s), int(h * s)
        sun = Effects(sw, sh, Environment(7.25, "clear", 0.5), seed=2, fx_px=ZERO.camera.fx * s)
        out = sun.apply(np.full((sh, sw, 3), 90, np.uint8), 1, FrameMotion(), (700.0 * s, 120.0 * s))
        rain = Effects(sw, sh, Environment(15.0, "rain", 0.0), seed=2, fx_px=ZERO.camera.fx * s)
        stats[s] = (out.mean(), (out.max(axis=2) >= 250).mean(), rain.rain.mean(), (rain.drops > 0.5).mean())
    full, half = stats[1.0], stats[0.5]
    assert abs(full[0] - half[0]) < 1.0  # mean brightness (measured 132.9 vs 132.9; 157.4 before)
    assert half[1] < 1.3 * full[1]  # clipped share (1.8 % vs 1.8 %; 12 % before)
    assert 0.7 < half[2] / full[2] < 1.4  # streak coverage (0.029 vs 0.029; 0.104 before)
    assert 0.5 < half[3] / full[3] < 2.0  # lens-drop coverage (3.3 % vs 3.5 %; 10.9 % before)
