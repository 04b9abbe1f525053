"""BEV + planning on real data: the authors' SAM-TP output for a real corridor (shipped), and their Stretch BEV
(only in ../shared beside the checkout: those tests skip in a plain clone)."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from genie.geometry.bev import BevProjector
from genie.geometry.camera import PinholeCamera
from genie.geometry.grid import GridSpec
from genie.geometry.mount import CameraMount
from genie.perception import logits_to_traversability
from genie.planning import Planner
from tests.real_data import (
    ASSETS,
    FACTS,
    SHARED_FACTS,
    corridor_logits,
    corridor_rgb,
    shared_file,
    stretch_bev_observed,
    stretch_bev_raw,
)

# The corridor frame's camera is not published: a level 90° pinhole 1.2 m up fits its geometry
# (vanishing point at the image centre, floor from ~1.2 m to ~6 m ahead).
CAMERA = PinholeCamera(512, 512, fx=256.0, fy=256.0, cx=255.5, cy=255.5)
MOUNT = CameraMount(height_m=1.2, pitch_rad=0.0)


def test_shipped_copies_match_the_shared_real_data():
    """The corridor data and the checkpoint key facts ship as copies; beside ../shared they must still agree."""
    why = "needs ../shared/fixtures/real to compare the shipped copies with; not in a plain clone"
    for name in ("corridor.jpg", "corridor_samtp_logits.npy"):
        assert (ASSETS / name).read_bytes() == shared_file(name, why).read_bytes(), name
    # a JPEG decoder may differ in the last bit from the one that made the pixel dump
    dump = np.load(shared_file("corridor_rgb.npy", why)).astype(np.int16)
    assert np.abs(corridor_rgb().astype(np.int16) - dump).mean() < 1.0
    keys = SHARED_FACTS / "samtp_checkpoint_keys.tsv"
    if keys.exists():
        assert (FACTS / keys.name).read_text() == keys.read_text()


def test_logits_to_traversability_is_the_sigmoid():
    logits = corridor_logits()
    t = logits_to_traversability(logits)
    assert t.dtype == np.float32 and t.shape == (512, 512)
    assert np.allclose(t, 1.0 / (1.0 + np.exp(-logits.astype(np.float64))), atol=1e-6)
    assert logits_to_traversability(np.array([-1000.0, 1000.0])).tolist() == [0.0, 1.0]  # no overflow
    assert ((t > 0.5) == (logits > 0)).all()


def test_real_corridor_path_stays_on_the_corridor_and_heads_forward():
    trav = logits_to_traversability(corridor_logits())
    bev = BevProjector(CAMERA, MOUNT).project(trav)
    plan = Planner().plan(bev.values, (0.0, 30.0), bev.resolution_m)
    assert plan.ok, plan.reason
    path = plan.path_xy_m
    assert path[-1, 1] > 4.0  # goes well down the corridor
    assert abs(math.degrees(plan.heading_at(1.0))) < 10.0
    assert abs(math.degrees(math.atan2(path[-1, 0], path[-1, 1]))) < 15.0
    # every observed cell under the path is floor (the mask says traversable)
    r, c = bev.grid.xy_to_cell(path[:, 0], path[:, 1])
    under = bev.values[np.rint(r).astype(int), np.rint(c).astype(int)]
    seen = np.isfinite(under)
    assert seen.mean() > 0.7
    assert (under[seen] > 0.5).all()
    # and the path drawn back into the image lies on pixels SAM-TP marked traversable
    uv, valid = BevProjector(CAMERA, MOUNT).image_points(path)
    px = np.rint(uv[valid]).astype(int)
    assert (trav[px[:, 1], px[:, 0]] > 0.5).mean() > 0.95


def stretch_bev() -> np.ndarray:
    """The Stretch BEV with unobserved cells as NaN (the planner's convention); skips where absent."""
    t = stretch_bev_raw().astype(np.float32)
    observed = stretch_bev_observed()
    return np.where(observed & (t >= 0), np.clip(t, 0, 1), np.nan).astype(np.float32)


@pytest.mark.parametrize("goal", [(0.0, 10.0), (-3.0, 5.0), (3.0, 5.0)])
def test_real_stretch_bev_mostly_unobserved_gives_a_sensible_plan(goal):
    bev = stretch_bev()
    assert np.isnan(bev).mean() > 0.9  # really mostly unknown
    grid = GridSpec.for_shape(bev.shape, 0.03)
    plan = Planner().plan(bev, goal, grid.resolution_m)
    assert plan.ok, plan.reason
    path = plan.path_xy_m
    assert path[-1, 1] > 1.5  # goes forward, beyond the observed patch's near edge
    r, c = grid.xy_to_cell(path[:, 0], path[:, 1])
    under = bev[np.rint(r).astype(int), np.rint(c).astype(int)]
    if np.isfinite(under).any():
        assert np.nanmin(under) > 0.3  # never across what it saw as blocked
    if goal[0] == 0.0:
        assert np.isfinite(under).mean() > 0.2  # straight ahead: through the floor it actually saw
        assert abs(math.degrees(plan.heading_at(1.0))) < 15.0
    else:
        assert np.sign(path[-1, 0]) == np.sign(goal[0])  # toward the goal's side


def test_real_stretch_bev_resized_to_the_planner_grid():
    bev = stretch_bev()
    big = cv2.resize(np.nan_to_num(bev, nan=-1.0), (240, 240), interpolation=cv2.INTER_NEAREST)
    big = np.where(big < 0, np.nan, big).astype(np.float32)
    plan = Planner().plan(big, (0.0, 10.0), 134 * 0.03 / 240)
    assert plan.ok and plan.path_xy_m[-1, 1] > 1.5
