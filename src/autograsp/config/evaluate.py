"""Block ``evaluate``: detection metrics on the test split (stage evaluate)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from autograsp.config.core import Block


@dataclass(frozen=True)
class EvaluateParams(Block):
    BLOCK = "evaluate"
    score_threshold: float = 0.3
    nms_iou: float = 0.3
    top_k: int = 10
    rect_iou: float = 0.25
    rect_angle_deg: float = 30.0
    bootstrap: int = 1000             # resamples of the test images for the 95 % intervals (seeded by `seed`)
    free_rects_per_log: int = 5       # true rectangles per free log (rect_*_free), as the simulated manual labels
    view: Literal["frame", "centre"] = "frame"  # frame: the whole test frame in tiles at the trained metric scale
    covered_rise_m: float = 0.015     # drop a candidate whose object has something on it this much nearer (covered.py); 0: off
    covered_scan_m: float = 0.5       # ... looked for this far along the object from the grasp centre, m
    covered_end: Literal["fall", "support"] = "fall"  # the object ends where the depth falls 3 cm | also on its support
    workspace: Literal["frame", "support"] = "frame"  # grasps sought over the whole frame | the support's footprint
    view_scales: tuple[float, ...] = (1.0,)  # view: frame: multiples of the trained metres per view pixel looked at
    lead_scale: float = 0.0           # the first grasp from the looks at this view scale or coarser when they have one; 0: by score

    def validate(self) -> None:
        if not self.view_scales or min(self.view_scales) <= 0:
            raise ValueError(f"view_scales: one or more positive factors, got {list(self.view_scales)}")
        if not self.lead_scale >= 0:
            raise ValueError(f"lead_scale: 0 (off) or a positive view scale, got {self.lead_scale!r}")

