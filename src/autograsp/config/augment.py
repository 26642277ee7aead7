"""Block ``augment``: the augmented training shards (stage augment; train, finetune and evaluate read
the shards and the detector's input size from it)."""

from __future__ import annotations

from dataclasses import dataclass

from autograsp.config.core import Block


@dataclass(frozen=True)
class AugmentParams(Block):
    BLOCK = "augment"
    factor: int = 100
    size: int = 227
    crop_px: int = 480
    max_shift_px: float = 60.0
    shard_size: int = 1000
    with_depth: bool = True
    workspace_share: float = 0.0  # train views blanked outside a random box around their labels (as predict's
    #   workspace: support shows the network a bin's floor box and black beyond)
    zoom: tuple[float, float] = (1.0, 1.0)  # train views cut as crop_px x a factor drawn log-uniformly in this range:
    #   below 1 a finer scale (objects larger in the view); (1, 1): crop_px only
    cleared_views: int = 0  # views of each train sequence's cleared frame (its last: the pile taken away),
    #   trained as background (no grasp); 0: none (augment.py cleared_jobs)

    def validate(self) -> None:
        if not 0.0 <= self.workspace_share <= 1.0:
            raise ValueError(f"workspace_share: a share in [0, 1], got {self.workspace_share}")
        if self.cleared_views < 0:
            raise ValueError(f"cleared_views: views per cleared frame, 0 or more, got {self.cleared_views}")
        lo, hi = self.zoom
        if not 0.0 < lo <= hi:
            raise ValueError(f"zoom: [min, max] crop factors with 0 < min <= max, got {list(self.zoom)}")
