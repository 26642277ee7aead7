"""Block ``evaluate``: detection metrics on the test split (stage evaluate). How the detector runs on a frame
is the model's own ``inference`` block (:mod:`autograsp.config.inference`), not this one's."""

from __future__ import annotations

from dataclasses import dataclass
from autograsp.config.core import Block


@dataclass(frozen=True)
class EvaluateParams(Block):
    BLOCK = "evaluate"
    rect_iou: float = 0.25
    rect_angle_deg: float = 30.0
    bootstrap: int = 1000  # resamples of the test images for the 95 % intervals (seeded by `seed`)
    free_rects_per_log: int = 5  # true rectangles per free log (rect_*_free), as the simulated manual labels
