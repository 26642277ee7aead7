"""Block ``validity``: what makes a grasp valid against the simulation truth (stages qa and evaluate)."""

from __future__ import annotations

from dataclasses import dataclass

from autograsp.config.core import Block


@dataclass(frozen=True)
class ValidityParams(Block):
    """What makes a grasp valid (judged with simulation truth): shared by the qa and evaluate stages."""

    BLOCK = "validity"
    max_angle_deg: float = 20.0
    min_open: float = 0.9
    max_open: float = 1.8
