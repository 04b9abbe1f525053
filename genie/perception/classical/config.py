"""Every tuned number of the classical model in one frozen place, so an experiment or a test changes one
field and the model reads them all from here. Lightness and chroma levels are on OpenCV's 8-bit Lab scale
(L in 0..255, a and b offset by 128); sizes in px are at working resolution (``work_width``)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class ClassicalConfig:
    # --- working frame and seed
    work_width: int = 256  # processing width in px (aspect kept)
    seed_width: float = 0.3  # seed patch: fraction of the width, centred
    seed_height: float = 0.12  # ... and of the height, at the bottom
    # --- features (what a pixel is compared to the seed by)
    l_weight: float = 0.05  # lightness counts far less than chroma (perspective, shadows, lamp fall-off)
    illum_sigma: float = 0.05  # > 0: divide L by a blur of this sigma (fraction of work width) first
    illum_offset_l: float = 8.0  # added to L and to its blur before their log ratio, so near-black pixels stay finite
    chroma_norm: float = 150.0  # > 0: chroma scaled by this / max(L, chroma_min_l) (lamp tint grows with brightness)
    chroma_min_l: float = 40.0
    chroma_l_sigma_px: float = 2.0  # the L that chroma is normalised by is blurred by this sigma (px)
    texture_sigma_px: float = 2.0  # texture is the std of L in a Gaussian window of this sigma (px)
    texture_weight: float = 0.2
    blur_sigma: float = 1.5
    # --- seed similarity
    threshold: float = 2.2  # distance (in seed standard deviations) at which similarity is 0.5
    sim_slope: float = 3.0  # logistic steepness per threshold of distance: similarity 0.95 at distance 0, 0.05 at 2×
    floor: tuple[float, float, float, float] = (2.0, 2.0, 2.0, 2.0)  # std floor per feature (L, a, b, tex)
    trim: float = 0.2  # fraction of the seed pixels dropped as outliers before the refit
    trim_min_px: int = 20  # a seed of this many pixels or fewer is fitted once: too few to tell outliers
    # --- region
    close_px: int = 5  # morphological closing of the grown region at working resolution
    hole_frac: float = 0.02  # holes of the region smaller than this fraction of the image are filled
    outside_gain: float = 0.45  # outside the region the output is similarity × this: below 0.5, the region's floor
    # --- exposure (dark, clipped and sun-washed pixels)
    light_sigma_px: float = 1.5  # blur (sigma, px) of the L the dark, clipped, sun, glint and walkway tests judge
    dark_l: float = 14.0  # outside the region, pixels darker than this (8-bit Lab L, blurred) are NaN; 0 = off
    glare_l: float = 248.0  # outside the region, pixels this bright (over-exposed, clipped) are NaN; 0 = off
    sun_radius: float = 0.35  # ... and near a clipped sun (share of the width), pixels much brighter than
    sun_dl: float = 25.0  # ... the seed (by this much lightness) are NaN too: washed out by the bloom
    sun_sky: float = 0.4  # the sun is looked for in this top share of the image height (the sky)
    sun_min_area: float = 0.002  # a clipped blob smaller than this share of the image is a few white pixels, no sun
    #: clipped blobs are grown by a kernel this wide (share of the width: 2.5 % each side) before their
    #: border is judged: the blob's fringe (blurred features, texture) is neither clipped nor like the seed
    clip_grow: float = 0.05
    clip_join_share: float = 0.6  # a clipped blob joins the region when more of its border than this is region
    # --- night
    night_l: float = 45.0  # a frame whose median lightness is below this is a lamp-lit night frame; 0 = off
    night_rel: float = 0.4  # ... where pixels dimmer than this share of the seed's lightness are unknown
    night_sigma_px: float = 3.0  # ... (L blurred by this sigma, px, so rain and noise do not speckle the cone)
    night_rim: float = 0.04  # ... and so is a rim this wide (share of the image width) inside the lit hull
    night_glint_dl: float = 40.0  # ... and non-region this much brighter than the seed (the lamp's
    # reflection and hot spot on wet ground: white, lamp-tinted blobs the robot's own light puts ahead); 0 = off
    # --- zebra crossings
    zebra: bool = True  # zebra crossings touching the region join it
    zebra_window: float = 0.12  # horizontal window for the stripe test, fraction of the working width
    #: the stripe test runs at these multiples of ``zebra_window``: stripes near the camera are several
    #: times wider than far ones
    zebra_scales: tuple[float, ...] = (1.0, 2.0, 4.0)
    zebra_min_window_px: int = 5  # the stripe window is at least this wide (odd), so far stripes still alternate in it
    zebra_sigma_px: float = 0.8  # L is blurred this little (sigma, px) before the stripe test: noise, not the stripes
    zebra_contrast: float = 70.0  # 8-bit L between paint and asphalt within the window, at least
    zebra_paint_l: float = 140.0  # the window's brightest pixel (and any paint pixel) is brighter than this
    zebra_asphalt_l: float = 120.0  # ... and its darkest darker than this: white paint on dark asphalt
    zebra_share_min: float = 0.2  # the share of the window brighter than its mid-level is between this
    zebra_share_max: float = 0.8  # ... and this: paint and asphalt alternate, neither fills the window
    zebra_chroma_max: float = 12.0  # paint and asphalt are neutral: chroma (a, b distance from grey) below this
    zebra_neutral_share: float = 0.9  # ... over more than this share of the window
    zebra_neutral_rows_px: int = 3  # ... and of this many rows
    zebra_close_rows_px: int = 3  # the stripe pixels are closed by a window this tall (and one stripe window wide)
    zebra_min_area: float = 0.002  # a crossing covers at least this share of the image (drops specks)
    zebra_min_aspect: float = 1.5  # ... and this many times wider than tall, seen from the kerb (drops poles, windows)
    zebra_value: float = 0.75  # traversability given to crossing pixels
    zebra_near: float = 0.3  # in this bottom fraction of the image the border may stand in for a stripe
    zebra_bridge: float = 0.05  # crossing pixels bridge a kerb gap this tall (fraction of the height)
    # --- walkway memory (state between frames)
    #: on a crossing, ground like the walkway the robot stepped off also counts (the far kerb leads to
    #: it); the model then keeps state between frames: call reset() between unrelated images
    walkway_memory: bool = True
    zebra_seed: float = 0.3  # the robot stands on a crossing when this share of the seed is crossing
    walkway_frames: int = 40  # the walkway is the typical seed of this many recent frames off crossings
    crossing_hold: int = 10  # frames the robot still counts as on the crossing after its seed left it
    #: off the walkway: a seed far (this many seed deviations, median) from the remembered walkway has
    #: left the path (a wheel on the grass verge); where the walkway is in view (at least ``off_visible``
    #: of the frame), ground like the seed but not like the walkway stays traversable but is worth at most
    #: ``off_value``, so the planner steers back onto the path; such seeds join the memory only after
    #: ``off_adopt`` frames in a row (the path really changed surface), in view of the old one or not
    off_walkway_d: float = 4.0
    off_visible: float = 0.03
    off_value: float = 0.7
    off_adopt: int = 40
    #: ... and never when they are vegetation (Lab a* below this, 8-bit scale minus 128: grass is about
    #: -30, paving, dirt and gravel 0 to +8) or far darker than the walkway (below ``adopt_dark`` × its
    #: lightness: asphalt beside a pale sidewalk): a robot that drove off onto the grass or the road
    #: keeps looking for the path instead of taking what it stands on for it (0 = off)
    adopt_green_a: float = -12.0
    adopt_dark: float = 0.6
    #: on a crossing, ground like the seed (paint and asphalt) but neither like the walkway nor part of
    #: the crossing, and darker than ``crossing_dark`` × the walkway's lightness, is road beside it:
    #: worth at most this (an obstacle to the planner; 0.4 is the measured setting) while the stripes are
    #: seen under the robot, so a robot that turns on the crossing does not take the road for the way on;
    #: 1 = off, the default: on the scenario suite it won city_junctions and lost more on mini_city
    crossing_road_value: float = 1.0
    crossing_dark: float = 0.6
