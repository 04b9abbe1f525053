"""The SDK's ``map`` view: a north-up top-down picture of the world around the rover.

Drawn from the world's materials and obstacles (not rendered through a camera), with the route, the
numbered checkpoints and an arrow for the rover's pose, as the SDK's map screenshot shows them.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from genie.sim import materials as M
from genie.sim.dynamics import RobotState
from genie.sim.world import World


def map_view(w: World, s: RobotState, width: int = 1024, height: int = 576, m_per_px: float = 0.1) -> np.ndarray:
    """North-up top-down map around the robot with the route and checkpoints."""
    xs = s.x + (np.arange(width) - width / 2) * m_per_px
    ys = s.y - (np.arange(height) - height / 2) * m_per_px
    mat = w.material_at(xs[None, :], ys[:, None])
    img = M.MEAN_RGB[mat].astype(np.uint8)

    def px(p: np.ndarray) -> np.ndarray:
        p = np.asarray(p, float).reshape(-1, 2)
        return np.stack([(p[:, 0] - s.x) / m_per_px + width / 2, -(p[:, 1] - s.y) / m_per_px + height / 2], 1).astype(
            np.int32
        )

    for x, y, r, *_ in w.cylinders.data:
        cv2.circle(img, tuple(px([x, y])[0]), max(1, int(r / m_per_px)), (40, 40, 40), -1)
    if len(w.route_xy):
        cv2.polylines(img, [px(w.route_xy)], False, (250, 200, 40), 1, cv2.LINE_AA)
    for k, (x, y) in enumerate(w.checkpoints_xy):
        cv2.circle(img, tuple(px([x, y])[0]), 6, (230, 40, 40), 2, cv2.LINE_AA)
        cv2.putText(img, str(k + 1), tuple(px([x, y])[0] + 8), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (230, 40, 40), 1)
    tip = px([s.x + 1.2 * math.cos(s.yaw), s.y + 1.2 * math.sin(s.yaw)])[0]
    cv2.arrowedLine(img, tuple(px([s.x, s.y])[0]), tuple(tip), (20, 90, 230), 3, cv2.LINE_AA, tipLength=0.4)
    return img
