"""Blocks ``diff``, ``refine``, ``grasps``: the automatic labels (``label/``; stages masks,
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
    settle_depth_ratio: float = 0.4  # another large component whose depth grew by less than this x the kept one's ...
    settle_rgb_ratio: float = 0.5  # ... and whose colour changed by less than this x the kept one's: a neighbour
    #   that settled (it is still there, lower), not a second object; 0: off
    join_unread: bool = True  # pieces joined only through pixels unread before, read after, are one object
    moved_max_m: float = 0.04  # another large component whose before-surface is found again in the after
    moved_match: float = 0.5  #   frame, moved by at most this (m; 0: off), on this share of its pixels:
    #   a neighbour that rolled or slid, not a second object; keep it below
    #   the thinnest object's thickness (the sim's logs: 4.25 cm)
    shrunk_min_width_m: float = 0.01  # depth that came closer counts for qa.max_shrunk_cm2 only where it is at
    #   least this wide (m at its depth): a neighbour that slid a few mm leaves
    #   a sliver along its edge, something that came lies there whole; 0: off

    def validate(self) -> None:
        if self.shrunk_min_width_m < 0:
            raise ValueError(f"shrunk_min_width_m {self.shrunk_min_width_m} must be >= 0")
        if self.settle_depth_ratio < 0 or self.settle_rgb_ratio < 0:
            raise ValueError(
                f"settle_depth_ratio {self.settle_depth_ratio} and settle_rgb_ratio "
                f"{self.settle_rgb_ratio} must be >= 0"
            )
        if self.moved_max_m < 0 or not 0 < self.moved_match <= 1:
            raise ValueError(
                f"moved_max_m {self.moved_max_m} must be >= 0 and moved_match {self.moved_match} in (0, 1]"
            )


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
    propagate: bool = True  # also label earlier frames where the log was provably free (label/propagate.py)
    propagate_margin_m: float = 0.013  # guard band around the mask that must not change either, m at its depth
    propagate_noise_px: int = 4  # opening (px) that drops sensor noise from each pair's depth change
    propagate_bumps: bool = True  # also across a pair whose camera moved, by its registered motion
    propagate_guard: Literal["any", "beside"] = (
        "beside"  # beside: a neighbour taken away beside the log does not stop it
    )
    propagate_above_m: float = 0.005  # beside: ... unless it lay higher than the log's adjacent surface by this, m
    border: Literal["keep", "fill", "drop"] = "fill"  # a chord off the frame: fill from whole chords | drop | keep
    hollow: Literal["rim", "off"] = "rim"  # a mask with an enclosed hole (a bowl, a cup): rim grasps | spine ones
    ablate: Literal["none", "axis", "opening", "centres", "qa"] = (
        "none"  # swap one part for the truth (label/ablate.py)
    )

    def validate(self) -> None:
        if not 0 < self.skeleton_scale <= 1:
            raise ValueError(f"skeleton_scale {self.skeleton_scale} must be in (0, 1]")
        if self.propagate_margin_m < 0 or self.propagate_noise_px < 0:
            raise ValueError(
                f"propagate_margin_m {self.propagate_margin_m} and propagate_noise_px "
                f"{self.propagate_noise_px} must be >= 0"
            )
