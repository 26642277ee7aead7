"""Block ``sim.heap``: how ``sim.pile: heap`` builds a heap of logs (``sim/scene.py``; the trials' scene
rebuild imports it too, so it is a module of its own)."""

from __future__ import annotations

from dataclasses import dataclass

from autograsp.config.core import Block


@dataclass(frozen=True)
class HeapParams(Block):
    """``sim.pile: heap``, a heap of logs like the seed's Figure 2 (``sim/scene.py``, ``LogPile._heap_place``):
    more logs than the scatter's, each laid where a test drop shows it stays, preferably on other logs, so
    that most logs lie on another; a heap that collapsed while it was built is built again."""

    BLOCK = "sim.heap"

    logs_min: int = 16  # logs per heap (uniform integer range)
    logs_max: int = 24
    spread_m: float = 0.2  # half-width of the square the spots' centres are drawn in, m
    reach_m: float = 0.3  # spots with an end farther out than this (m, horizontal) are taken last
    tries: int = 50  # random spots drawn per log
    trials: int = 6  # of those, the lowest on other logs test-dropped (and one on the ground)
    lift_m: float = 0.05  # a place on another log counts as this much lower than it is, m
    min_resting_share: float = 0.6  # a heap with fewer of its logs on another log collapsed: built again ...
    attempts: int = 3  # ... up to this many times in all (the best one is kept)

    def validate(self) -> None:
        if not 1 <= self.logs_min <= self.logs_max:
            raise ValueError(f"heap: need 1 <= logs_min <= logs_max, got {self.logs_min} and {self.logs_max}")
        if self.spread_m <= 0 or self.reach_m <= 0 or not 1 <= self.trials <= self.tries or self.attempts < 1:
            raise ValueError(
                f"heap: need spread_m > 0, reach_m > 0, 1 <= trials <= tries and attempts >= 1, got "
                f"{self.spread_m}, {self.reach_m}, {self.trials}, {self.tries} and {self.attempts}"
            )
        if not 0 <= self.min_resting_share <= 1:
            raise ValueError(f"heap: min_resting_share {self.min_resting_share} must lie in [0, 1]")
