"""Lamp-lit night frames: only the robot's own beam shows the ground, so what lies beyond the lit cone, on its
dim rim, or under the lamp's glint on wet ground is unknown rather than an obstacle at the robot's feet."""

from __future__ import annotations

import cv2
import numpy as np

from genie.perception.classical.config import ClassicalConfig
from genie.perception.classical.region import holes


def is_night(lab: np.ndarray, c: ClassicalConfig) -> bool:
    return c.night_l > 0 and float(np.median(lab[..., 0])) < c.night_l


def unlit(lab: np.ndarray, seed: np.ndarray, c: ClassicalConfig) -> np.ndarray:
    """Outside the lit ground's convex hull (less its dim rim): beyond the cone, rain and sensor noise lift
    the dark above ``dark_l``, but ground far dimmer than the lit seed is unseen, not seen to be an obstacle;
    a dark obstacle standing in the cone is inside the hull and stays an obstacle."""
    local = cv2.GaussianBlur(lab[..., 0], (0, 0), c.night_sigma_px)
    lit = (local >= c.night_rel * float(np.median(lab[..., 0][seed]))).astype(np.uint8)
    _n, labels = cv2.connectedComponents(lit | seed.astype(np.uint8), connectivity=8)
    ids = np.unique(labels[seed])
    pts = cv2.findNonZero(np.isin(labels, ids[ids > 0]).astype(np.uint8))
    cone = np.zeros_like(lit)
    if pts is not None:
        cv2.fillConvexPoly(cone, cv2.convexHull(pts), 1)
    if c.night_rim > 0:
        # the rim of the beam, where the light falls off, is too dim to judge: without this the
        # path at the lamp's edge (and beside the robot, below the beam) reads as a wall
        k = max(3, round(c.night_rim * lab.shape[1]) | 1)
        cone = cv2.erode(cone, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k)))
    return cone == 0


def glints(region: np.ndarray, light: np.ndarray, seed: np.ndarray, c: ClassicalConfig) -> np.ndarray:
    """Non-region far brighter than the ground under the robot: at night, the lamp's own reflection on
    wet ground (a hole half a metre ahead) and the beam's hot spot a few metres out (reaching into
    the region from its far edge). Their colour is the lamp's, not the ground's, so they read as an
    obstacle on every frame; they are unknown instead (the map has seen that ground from farther
    away, before the glint moved onto it). A dark obstacle in the beam stays an obstacle."""
    bright = float(np.median(light[seed])) + c.night_glint_dl
    # the hot spot where the beam meets the ground reaches into the region from its far edge
    out = (region == 0) & (light >= bright)
    labels, _stats, hole = holes(region)
    glint = [k for k in np.flatnonzero(hole) if float(np.median(light[labels == k])) >= bright]
    return out | np.isin(labels, glint) if glint else out
