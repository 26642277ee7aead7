"""Block ``qa``: the thresholds of the named QA reasons (``qa.py``, stage qa)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from autograsp.config.core import Block


@dataclass(frozen=True)
class QAParams(Block):
    """Thresholds of the named QA reasons (qa.py). Areas and lengths are metric (through the depth and fx),
    shares are of the frame's valid pixels, camera motion is in pixels of registration: none depends on the
    image size or on one sensor's noise."""

    BLOCK = "qa"
    objects: Literal["any", "logs"] = "any"
    min_area_cm2: float = 10.0
    max_area_cm2: float = 2500.0
    max_large_components: int = 1
    min_largest_share: float = 0.75
    max_motion_px: float = 0.7
    max_motion_fit_px: float = 3.5
    max_outside_change: float = 0.1
    max_shrunk_cm2: float = 30.0
    min_spine_cm: float = 3.0
    min_elongation: float = 1.3
    max_opening_dev: float = 0.6
    bad_iou: float = 0.7
