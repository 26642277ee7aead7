"""Block ``inference``: how a trained detector is run on a frame, and the settings a model file carries.

One block for every caller: evaluate and the trials score the detector with it, the ``finetune`` stage
writes it into ``models/final.pt`` (the released model), ``autograsp export model`` copies it into the ONNX
file's metadata, and :meth:`autograsp.model.predict.Detector.predict` and ``autograsp predict`` use the
model's own settings unless an argument or a flag overrides one. So a model is run the way it was evaluated,
with nothing retyped (``autograsp predict --model M --show-settings`` prints them).

A model file without the block (written before it existed, or ``models/detector.pt``, the training stage's
weights) loads with :data:`LEGACY`, the API's defaults before the block, and says so once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Literal

from autograsp.config.core import Block, ParamsError

CHECKPOINT_KEY = "inference"
"""The key of the settings dict in a checkpoint written by the finetune stage."""

ONNX_KEY = "autograsp.inference"
"""The ONNX metadata key of the settings (JSON), beside the detector config's."""


@dataclass(frozen=True)
class InferenceParams(Block):
    """How the detector runs on a frame (:meth:`autograsp.model.predict.Detector.predict_with_info` says what
    each does). Lengths in metres, scores in [0, 1]."""

    BLOCK = "inference"
    view: Literal["frame", "centre"] = "frame"  # frame: the whole frame in tiles at the trained metric scale | centre
    view_scales: tuple[float, ...] = (1.0,)  # view frame: multiples of the trained metres per view pixel looked at
    covered_rise_m: float = 0.015  # drop a candidate whose object has something this much nearer on it; 0: off
    covered_scan_m: float = 0.5  # ... looked for this far along the object from the grasp centre, m
    covered_end: Literal["fall", "support"] = "fall"  # the object ends where the depth falls 3 cm | also on its support
    workspace: Literal["frame", "support"] = "frame"  # grasps over the whole frame | over the support's footprint
    score_threshold: float = 0.3  # grasps at or above this score
    nms_iou: float = 0.3  # rotated NMS: a candidate overlapping a better one more than this is dropped
    top_k: int = 10  # at most this many grasps, best first

    def validate(self) -> None:
        if not self.view_scales or not all(math.isfinite(s) and s > 0 for s in self.view_scales):
            raise ValueError(f"view_scales: one or more positive factors, got {list(self.view_scales)}")
        if not (math.isfinite(self.covered_rise_m) and self.covered_rise_m >= 0):
            raise ValueError(f"covered_rise_m: 0 (off) or a positive rise in metres, got {self.covered_rise_m!r}")
        if not (math.isfinite(self.covered_scan_m) and self.covered_scan_m > 0):
            raise ValueError(f"covered_scan_m: a positive length in metres, got {self.covered_scan_m!r}")
        if not 0 <= self.score_threshold <= 1:
            raise ValueError(f"score_threshold: a score in [0, 1], got {self.score_threshold!r}")
        if not 0 < self.nms_iou <= 1:
            raise ValueError(f"nms_iou: an overlap in (0, 1], got {self.nms_iou!r}")
        if self.top_k < 1:
            raise ValueError(f"top_k: at least 1, got {self.top_k!r}")

    def overridden(self, **kw) -> "InferenceParams":
        """These settings with each keyword that is not None laid over them (an API argument, a CLI flag),
        checked like params.yaml (ParamsError names the key)."""
        given = {k: v for k, v in kw.items() if v is not None}
        if not given:
            return self
        unknown = sorted(set(given) - {f.name for f in fields(self)})
        if unknown:
            raise TypeError(f"unknown inference setting(s): {', '.join(unknown)}")
        if "view_scales" in given:
            given["view_scales"] = [float(s) for s in given["view_scales"]]
        return InferenceParams.from_dict({**self.to_dict(), **given})


LEGACY = InferenceParams(view="centre")
"""The settings of a model file that carries none: the API's defaults before the block (the centre
``crop_px`` square, the depth-fall end, the whole frame, one scale, threshold 0.3, NMS 0.3, top 10)."""


def settings_from(value, source: str) -> InferenceParams:
    """A model file's stored settings (a dict, or None where it has none) -> InferenceParams; None gives
    :data:`LEGACY`. Raises ParamsError naming ``source`` and the key for a dict that is not a valid block."""
    if value is None:
        return LEGACY
    if not isinstance(value, dict):
        raise ParamsError(f"{source}: inference settings must be a mapping, found {type(value).__name__}")
    try:
        return InferenceParams.from_dict(value)
    except ParamsError as e:
        raise ParamsError(f"{source}: {e}") from e
