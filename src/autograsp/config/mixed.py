"""Block ``sim.mixed``: what ``sim.objects: mixed`` piles hold (``sim/record.py build_pile``): boxes
(parcels and flat parts), cylinders standing and lying, bowls and cups, and logs, sized so that the
trials' parallel-jaw gripper (85 mm stroke) can take each across some closing axis."""

from __future__ import annotations

from dataclasses import dataclass

from autograsp.config.core import Block


@dataclass(frozen=True)
class MixedParams(Block):
    """A mixed pile's objects. Shares are the probability of each kind per object (normalised); ranges are
    uniform. Lengths in metres."""

    BLOCK = "sim.mixed"

    objects_min: int = 8  # objects per pile (uniform integer range)
    objects_max: int = 11
    share_box: float = 0.35
    share_cylinder: float = 0.25
    share_bowl: float = 0.15
    share_log: float = 0.25
    box_narrow_m: tuple[float, float] = (0.03, 0.06)  # the side a gripper closes across
    box_long_m: tuple[float, float] = (0.07, 0.16)
    box_height_m: tuple[float, float] = (0.015, 0.07)  # flat parts at the low end, parcels at the top
    cylinder_radius_m: tuple[float, float] = (0.015, 0.03)
    cylinder_length_m: tuple[float, float] = (0.06, 0.16)
    upright_share: float = 0.4  # cylinders standing on an end
    bowl_rim_radius_m: tuple[float, float] = (0.035, 0.065)
    bowl_height_m: tuple[float, float] = (0.03, 0.09)  # a cup when taller than its rim is wide
    bowl_flare: tuple[float, float] = (0.65, 0.95)  # bottom radius / rim radius
    wall_m: tuple[float, float] = (0.004, 0.007)

    def validate(self) -> None:
        if not 1 <= self.objects_min <= self.objects_max:
            raise ValueError(f"objects_min {self.objects_min} and objects_max {self.objects_max}: need 1 <= min <= max")
        shares = (self.share_box, self.share_cylinder, self.share_bowl, self.share_log)
        if min(shares) < 0 or sum(shares) <= 0:
            raise ValueError("the shares must be >= 0 and not all 0")
