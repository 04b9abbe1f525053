"""A training-free traversability model: ground that looks like the ground just in front of the robot
and is connected to it.

Why this design: the paper's label is "ground directly reachable from the robot", so the seed is a
patch at the bottom centre (where the wheels are about to go) and only the region grown from the seed
counts. Similarity to the seed is a Mahalanobis distance over

* chroma (CIE Lab a, b): the most reliable cue; surfaces differ in colour far more than lighting
  changes it, and the seed's own spread (plus a small floor) sets the tolerance;
* lightness, weakly weighted and measured against a *local* illumination estimate (a heavy blur of L
  divided out), so perspective brightening of the same pavement, shadows, glare and the fall-off of a
  lamp at night do not read as a change of surface;
* local texture (standard deviation of L), weakly weighted.

Features are smoothed before comparison so that the grain of asphalt or paving does not break the
region into speckle, and the seed statistics are robust (the farthest fifth of the seed pixels are
dropped and the model refitted) so a seed that clips a kerb or grass edge still describes the path.
The grown region is closed and its small holes are filled; the output is soft: ``>= 0.5`` inside the
region (rising with similarity), ``< 0.5`` outside. Pixels too dark to judge (at night, beyond the lamp's
cone and in its fall-off at the image's lower corners; in a night frame everything outside the lit
ground's convex hull) are NaN, "unknown", not "obstacle": the BEV leaves them unobserved and the
planner treats them as unseen ground instead of a wall at the robot's feet. The model remembers the
walkway (the typical seed of recent frames): on a zebra crossing ground like it counts too (the far
kerb leads to it), and when the seed has left it for the verge while it is still in view, the path is
preferred over what is only like the seed. It needs no weights, runs in a few ms at working
resolution, and is the default model when no SAM-TP checkpoint is configured (and a baseline in
evaluation).

Layout: :mod:`.config` holds every tuned number, each cue has its module (:mod:`.features` and :mod:`.seed`
for the similarity, :mod:`.walkway` for the memory between frames, :mod:`.exposure` for dark, clipped and
sun-washed pixels, :mod:`.night`, :mod:`.zebra`, :mod:`.region` for the growing), and :mod:`.model` runs them
in order.
"""

from genie.perception.classical.config import ClassicalConfig
from genie.perception.classical.model import ClassicalTraversability

__all__ = ["ClassicalConfig", "ClassicalTraversability"]
