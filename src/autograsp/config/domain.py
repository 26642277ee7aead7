"""Block ``sim.domain``: domain randomisation of the simulated recordings (``sim/domain.py``), so that a
detector trained on simulation meets real cameras: per pile the camera's height, tilt and focal length, the
support's colour, the objects' colours, the light, a tray with walls around the pile, and the sensor profile."""

from __future__ import annotations

from dataclasses import dataclass

from autograsp.config.core import Block
from autograsp.config.sensor import SENSORS

#: surround blocks drawn per pile (a fixed count, so the draws do not depend on how many are used)
MAX_SURROUND = 12


@dataclass(frozen=True)
class DomainParams(Block):
    """What one randomised pile draws (``sim/domain.py draw_look``), uniform in each range, from its own
    stream (``rng_for(seed, split, sequence, "domain")``), so the pile's objects and their textures are drawn
    as without it. Off by default: the default recordings are byte-identical to those before it.

    Angles in degrees, lengths in metres, colours in HSV (each in [0, 1])."""

    BLOCK = "sim.domain"

    randomise: bool = False  # draw a look per pile (False: the fixed camera, soil, palettes, light)
    height_m: tuple[float, float] = (0.45, 1.0)  # the camera's height above the support
    tilt_deg: tuple[float, float] = (0.0, 35.0)  # its optical axis from the vertical (any azimuth)
    target_jitter_m: float = 0.05  # where it looks: the pile's centre +- this in x and y
    fx_scale: tuple[float, float] = (0.85, 1.15)  # focal length (fx = fy) x this
    plain_ground_share: float = 0.6  # a plain support of any hue (painted, plastic) instead of the soil
    ground_saturation: tuple[float, float] = (0.05, 0.85)
    ground_value: tuple[float, float] = (0.25, 0.9)
    any_colour_share: float = 0.6  # an object other than a log of any hue instead of its kind's palette
    ambient: tuple[float, float] = (0.3, 0.6)  # pybullet's light coefficients (the fixed look: 0.45, 0.6)
    diffuse: tuple[float, float] = (0.4, 0.8)
    gain: tuple[float, float] = (0.8, 1.25)  # overall brightness (the fixed look: 1.25)
    tray_share: float = 0.5  # piles set in a tray (a bin): four walls around the drop square
    tray_margin_m: tuple[float, float] = (0.14, 0.24)  # wall distance beyond sim.spread_m
    tray_height_m: tuple[float, float] = (0.05, 0.15)
    sensors: tuple[str, ...] = ()  # each pile's sensor profile drawn from these (empty: sim.sensor)
    surround_share: float = 0.0  # piles with raised surroundings: static blocks of any hue beyond the tray's
    #   place (the next bin, a shelf, a book), background in the truth (0: none)
    surround_blocks: tuple[int, int] = (3, 8)  # how many
    surround_size_m: tuple[float, float] = (0.06, 0.3)  # each side of a block's top
    surround_height_m: tuple[float, float] = (0.05, 0.3)
    surround_reach_m: tuple[float, float] = (0.0, 0.3)  # its near side beyond the tray's walls (drawn with no tray too)

    def validate(self) -> None:
        pairs = dict(
            height_m=self.height_m,
            tilt_deg=self.tilt_deg,
            fx_scale=self.fx_scale,
            ground_saturation=self.ground_saturation,
            ground_value=self.ground_value,
            ambient=self.ambient,
            diffuse=self.diffuse,
            gain=self.gain,
            tray_margin_m=self.tray_margin_m,
            tray_height_m=self.tray_height_m,
            surround_blocks=self.surround_blocks,
            surround_size_m=self.surround_size_m,
            surround_height_m=self.surround_height_m,
            surround_reach_m=self.surround_reach_m,
        )
        for name, (lo, hi) in pairs.items():
            if lo > hi or lo < 0:
                raise ValueError(f"{name}: {[lo, hi]}: need 0 <= low <= high")
        if self.height_m[0] <= 0.1:
            raise ValueError(f"height_m: {list(self.height_m)}: the camera must be above 0.1 m")
        if self.tilt_deg[1] >= 70:
            raise ValueError(f"tilt_deg: {list(self.tilt_deg)}: keep the tilt below 70 degrees")
        bad = [s for s in self.sensors if s not in SENSORS]
        if bad:
            raise ValueError(f"sensors: {bad} not among the profiles {', '.join(SENSORS)}")
        if self.surround_blocks[1] > MAX_SURROUND:
            raise ValueError(f"surround_blocks: {list(self.surround_blocks)}: at most {MAX_SURROUND}")
        for name in ("plain_ground_share", "any_colour_share", "tray_share", "surround_share"):
            if not 0 <= getattr(self, name) <= 1:
                raise ValueError(f"{name}: {getattr(self, name)} must lie in [0, 1]")
