"""Blocks ``diff``, ``refine``, ``motion``, ``grasps``: the automatic labels (``label/``; stages masks,
grasps and qa)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from autograsp.config.core import Block


@dataclass(frozen=True)
class DiffParams(Block):
    """Depth difference of a pair.

    ``adaptive`` (default): a pixel changed when ``|after - before| > k * sigma_diff(z) + quantum``, with the
    noise sigma(z) and the quantum measured on the pair itself (label/noise.py): one set of params for every
    sensor. ``metric``: depth grew by more than ``min_m + a z^2 + b z + c`` m (z in m). ``paper`` (the seed's):
    both depth images min-max normalised to 0-255, ``|I1 - I2| > paper_threshold``.
    """

    BLOCK = "diff"
    method: Literal["adaptive", "metric", "paper"] = "adaptive"
    k: float = 4.0
    min_m: float = 0.004
    a: float = 0.004
    b: float = 0.0
    c: float = 0.0
    paper_threshold: float = 8.0


@dataclass(frozen=True)
class RefineParams(Block):
    """Refinement of the raw change. Kernel sizes and sigma are in pixels: they remove per-pixel speckle,
    which lives at the sensor's pixel scale whatever the resolution. Component size is metric."""

    BLOCK = "refine"
    open_px: int = 5
    close_px: int = 7
    sigma: float = 1.0
    large_component_cm2: float = 36.0
    settle_depth_ratio: float = 0.4   # another large component whose depth grew by less than this x the kept one's ...
    settle_rgb_ratio: float = 0.5     # ... and whose colour changed by less than this x the kept one's: a neighbour
                                      #   that settled (it is still there, lower), not a second object; 0: off
    join_unread: bool = True          # pieces joined only through pixels unread before, read after, are one object
    objects_per_pair: int = 1         # 2: a pair's mask holds the two largest large components that are objects
                                      #   (two taken at once), each labelled on its own; QA keeps such a pair
                                      #   only with qa.max_large_components: 2
    moved_max_m: float = 0.04         # another large component whose before-surface is found again in the after
    moved_match: float = 0.5          #   frame, moved by at most this (m; 0: off), on this share of its pixels:
                                      #   a neighbour that rolled or slid, not a second object; keep it below
                                      #   the thinnest object's thickness (the sim's logs: 4.25 cm)
    shrunk_min_width_m: float = 0.01  # depth that came closer counts for qa.max_shrunk_cm2 only where it is at
                                      #   least this wide (m at its depth): a neighbour that slid a few mm leaves
                                      #   a sliver along its edge, something that came lies there whole; 0: off

    def validate(self) -> None:
        if self.shrunk_min_width_m < 0:
            raise ValueError(f"shrunk_min_width_m {self.shrunk_min_width_m} must be >= 0")
        if self.settle_depth_ratio < 0 or self.settle_rgb_ratio < 0:
            raise ValueError(f"settle_depth_ratio {self.settle_depth_ratio} and settle_rgb_ratio "
                             f"{self.settle_rgb_ratio} must be >= 0")
        if self.objects_per_pair < 1:
            raise ValueError(f"objects_per_pair {self.objects_per_pair} must be >= 1")
        if self.moved_max_m < 0 or not 0 < self.moved_match <= 1:
            raise ValueError(f"moved_max_m {self.moved_max_m} must be >= 0 and moved_match {self.moved_match} "
                             "in (0, 1]")


@dataclass(frozen=True)
class GraspParams(Block):
    BLOCK = "grasps"
    per_object: int = 10
    spread: float = 0.2
    end_margin: float = 0.1
    open_margin: float = 0.3
    jaw_width_m: float = 0.04
    jaw_width_px: float = 12.0
    skeleton_scale: float = 0.5
    propagate: bool = True            # also label earlier frames where the log was provably free (label/propagate.py)
    propagate_margin_m: float = 0.013  # guard band around the mask that must not change either, m at its depth
    propagate_noise_px: int = 4       # opening (px) that drops sensor noise from each pair's depth change
    propagate_bumps: bool = True      # also across a pair whose camera moved, by its registered motion
    propagate_guard: Literal["any", "beside", "support"] = "beside"  # beside: a neighbour taken away beside the log does not stop it
    propagate_above_m: float = 0.005  # beside: ... unless it lay higher than the log's adjacent surface by this, m
    propagate_inside_m: float = 0.0  # support: ... unless it lay above the log's footprint, this far inside it, m
    propagate_band_above_m: float = 0.02  # support: ... or beside it, higher than its surface there by this, m
    propagate_clear_m: float = 0.08  # support: ... but by no more than this (higher, it lay on something else), m
    opening: Literal["chord", "robust"] = "chord"  # robust: no chord below the spine's median (notches)
    border: Literal["keep", "fill", "drop", "mirror"] = "fill"  # a chord off the frame: fill from whole chords | drop | keep
    hollow: Literal["rim", "off"] = "rim"  # a mask with an enclosed hole (a bowl, a cup): rim grasps | spine ones
    antipodal: Literal["none", "compact", "all"] = "none"  # grasps placed by the outline (label/proposals.py
    #   antipodal_rects) on compact masks | on every mask but a hollow one | none: spine or rectangle axis
    ablate: Literal["none", "axis", "opening", "centres", "qa"] = "none"  # swap one part for the truth (label/ablate.py)

    def validate(self) -> None:
        if not 0 < self.skeleton_scale <= 1:
            raise ValueError(f"skeleton_scale {self.skeleton_scale} must be in (0, 1]")
        if self.propagate_margin_m < 0 or self.propagate_noise_px < 0:
            raise ValueError(f"propagate_margin_m {self.propagate_margin_m} and propagate_noise_px "
                             f"{self.propagate_noise_px} must be >= 0")


@dataclass(frozen=True)
class MotionParams(Block):
    """Camera motion between the two frames of a pair, found by registration (label/motion.py). With
    ``correct``, the masks stage warps the second frame onto the first when the motion is at most
    ``max_correct_px`` and labels the pair anyway (a bumped tripod no longer ends a recording); QA's
    ``camera_moved`` then only rejects what was not corrected."""

    BLOCK = "motion"
    correct: bool = False
    max_correct_px: float = 15.0

