"""Blocks ``sim.d435``, ``sim.tof``, ``sim.normalised8``, ``sim.rgb_drift``: the simulated sensors' noise models
(``sim/sensor.py`` uses them; ``sim/record.py`` carries them into a recording's config).

The one list of sensor profiles is :data:`SENSORS`; :class:`SensorBlocks` holds each profile's params block and
is a base of both ``SimParams`` (params ``sim.<profile>``) and ``sim.record.SimConfig``. A new profile is
three files: its model and its ``sim.sensor.PROFILES`` entry, its name, params class and ``SensorBlocks``
field here, and its block in params.yaml (``sim/sensor.py`` checks at import that the two lists agree)."""

from __future__ import annotations

from dataclasses import dataclass, field

from autograsp.config.core import Block


@dataclass(frozen=True)
class D435Params(Block):
    """Active stereo (Intel RealSense D435-like): ``sim/sensor.py:apply_d435`` says where each number is from.

    sigma(z) = z^2 * subpixel_px / (fx * baseline_m) metres; occlusion band of fx * baseline_m *
    (1/z_near - 1/z_far) px on the left of each foreground edge (left imager is the reference)."""

    BLOCK = "sim.d435"

    subpixel_px: float = 0.08  # RMS disparity error, px (Intel's D400 tuning guide: 0.05-0.1 px)
    baseline_m: float = 0.050  # stereo baseline, m (D435 datasheet)
    edge_jump_m: float = 0.01  # a 3x3 depth range above this is a depth edge, m
    flying_share: float = 0.3  # probability that an edge pixel mixes fg and bg depth
    edge_dropout: float = 0.25  # per-frame probability of a missing reading within edge_band_px of an edge
    edge_band_px: int = 2  # half-width of that edge zone, px
    lowtex_dropout: float = 0.01  # per-frame dropout on textureless pixels (local grey std < lowtex_std)
    lowtex_std: float = 2.0  # 8-bit grey levels, 5x5 std
    random_dropout: float = 0.002  # per-frame dropout anywhere
    min_range_m: float = 0.28  # nearer than this: no reading (D435 datasheet Min-Z at 1280x720)


@dataclass(frozen=True)
class ToFParams(Block):
    """Time of flight (Kinect v2-like): ``sim/sensor.py:apply_tof`` says where each number is from.

    sigma(z, albedo) = (sigma0_m + sigma2_per_m * z^2) / sqrt(max(albedo, 0.05) / 0.5) metres."""

    BLOCK = "sim.tof"

    sigma0_m: float = 0.0013  # m: noise floor, nearly independent of depth
    sigma2_per_m: float = 0.0003  # m per m^2: the slight growth with depth
    edge_jump_m: float = 0.01  # a 3x3 depth range above this is a depth edge, m
    flying_share: float = 0.6  # probability that an edge pixel is a mixed (flying) pixel
    multipath_px: int = 2  # half-width of the edge zone blurred by multipath, px
    dark_albedo: float = 0.12  # mean RGB / 255 below which readings start to drop out
    dark_dropout: float = 0.6  # dropout probability at albedo 0 (linear up to dark_albedo)
    random_dropout: float = 0.001  # per-frame dropout anywhere
    min_range_m: float = 0.5  # nearer than this: no reading (Kinect v2's operating range starts at 0.5 m)


@dataclass(frozen=True)
class Normalised8Params(Block):
    """Depth shipped as 8-bit values linear over [depth_min_m, depth_max_m] (io/depthcodec.py, ``linear8``);
    the sensor underneath is the ``d435`` profile."""

    BLOCK = "sim.normalised8"

    depth_min_m: float = 0.5
    depth_max_m: float = 1.8  # 1.3 m over 255 steps: 5.1 mm per step

    def validate(self) -> None:
        if not 0 <= self.depth_min_m < self.depth_max_m:
            raise ValueError(
                f"depth_min_m, depth_max_m: need 0 <= depth_min_m < depth_max_m, got "
                f"{self.depth_min_m} and {self.depth_max_m}"
            )


@dataclass(frozen=True)
class RGBDriftParams(Block):
    """Per-frame exposure and white-balance drift of the RGB frames (every profile but ``ideal``)."""

    BLOCK = "sim.rgb_drift"

    exposure_sigma: float = 0.015  # std of the per-frame gain on all channels (relative)
    white_balance_sigma: float = 0.008  # std of the per-frame gain of each channel (relative)


#: ``sim.sensor``'s values: every simulated sensor profile (``sim.sensor.PROFILES`` has one entry each).
SENSORS = ("d435", "tof", "normalised8", "ideal")


@dataclass(frozen=True, kw_only=True)
class SensorBlocks:
    """The per-profile params blocks (``ideal`` has its own keys in ``sim``: ``noise_sigma0_m`` ...)."""

    d435: D435Params = field(default_factory=D435Params)
    tof: ToFParams = field(default_factory=ToFParams)
    normalised8: Normalised8Params = field(default_factory=Normalised8Params)
