"""The wall cue: traversable surfaces that rise above the horizon are walls, open ground stays open."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from genie.geometry.bev import BevProjector
from genie.geometry.grid import GridSpec
from genie.perception.classical import ClassicalTraversability
from genie.perception.wall_cue import WallCue
from genie.sim.scenarios import bundled, load_scenario
from genie.sim.simulator import Simulator
from tests.sim_helpers import sim_frames

SIZE = (256, 144)


def _parts(name: str) -> tuple[Simulator, WallCue, BevProjector]:
    sim = Simulator(load_scenario(bundled()[name]))
    cam = sim.profile.camera.scaled(*SIZE)
    return sim, WallCue(cam, sim.profile.mount), BevProjector(cam, sim.profile.mount, GridSpec(120, 120, 8.0 / 120))


def _small(img: np.ndarray) -> np.ndarray:
    return cv2.resize(img, SIZE, interpolation=cv2.INTER_AREA)


def _ahead(bev: np.ndarray, near_m: float, far_m: float) -> float:
    """Mean traversability of the BEV's centre columns between two distances ahead."""
    res = 8.0 / 120
    return float(np.nanmean(bev[120 - round(far_m / res) : 120 - round(near_m / res), 55:65]))


def test_a_pale_facade_the_classical_model_calls_ground_becomes_a_wall():
    sim, cue, proj = _parts("07_mini_city")
    # facing east at a pale building whose west face stands at x = -66.9, 6.1 m ahead
    frame = sim.renderer("front").render(-73.0, -95.0, 0.0, 10.0, lamp=False)
    trav = _small(ClassicalTraversability().predict(frame.rgb))
    before = proj.project(trav).values
    after = proj.project(cue.apply(_small(frame.rgb), trav)).values
    assert _ahead(before, 6.5, 7.5) > 0.8  # the failure: ground behind the facade's foot looks open
    assert _ahead(after, 6.5, 7.5) < 0.35
    assert _ahead(after, 1.0, 4.0) > 0.9  # the pavement in front of it is untouched


@pytest.mark.parametrize("name", ["01_campus_loop", "02_park_dead_end", "06_glare_park"])
def test_open_ground_under_the_sky_stays_open(name):
    _sim, cue, proj = _parts(name)
    model = ClassicalTraversability()
    for rgb, gt in sim_frames(name, 4, seed=5):
        model.reset()
        trav = _small(model.predict(rgb))
        b0 = proj.project(trav).values
        b1 = proj.project(cue.apply(_small(rgb), trav)).values
        ground = (b0 >= 0.5) & (proj.project(_small(gt.astype(np.float32))).values >= 0.5)
        assert ((b1 < 0.5) & ground).sum() <= 0.01 * ground.sum()


def test_unknown_sky_is_no_evidence_and_sizes_must_match():
    sim, cue, _proj = _parts("07_mini_city")
    frame = sim.renderer("front").render(-73.0, -95.0, math.radians(0.0), 10.0, lamp=False)
    trav = _small(ClassicalTraversability().predict(frame.rgb))
    trav[cue.band] = np.nan  # nothing known above the horizon: no upright surface to follow down
    assert not cue.walls(_small(frame.rgb), trav).any()
    with pytest.raises(ValueError, match="wall cue expects 256x144"):
        cue.apply(frame.rgb, np.zeros(frame.rgb.shape[:2], np.float32))
