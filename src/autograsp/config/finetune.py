"""Block ``finetune``: the pre-trained model fine-tuned on a few frames' manual labels (stage finetune)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from autograsp.config.core import Block


@dataclass(frozen=True)
class FinetuneParams(Block):
    """Stage ``finetune``: the pre-trained (auto-label) model fine-tuned on the manual labels of a few train
    frames (model/finetune.py). Its own block, not ``train.*``: a change here reruns only finetune onwards."""

    BLOCK = "finetune"
    frames: int = 0  # manually labelled train frames: 0 = no fine-tuning (a copy), -1 = all
    iterations: int = 300  # optimiser steps on those frames' augmented images
    lr: float = 1e-4  # Adam, from the pre-trained weights
    schedule: Literal["constant", "cosine"] = "cosine"
    warmup_steps: int = 0

    def validate(self) -> None:
        if self.frames < -1 or self.iterations < 1 or self.lr <= 0 or self.warmup_steps < 0:
            raise ValueError("frames must be >= -1, iterations >= 1, lr > 0, warmup_steps >= 0")
