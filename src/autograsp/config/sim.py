"""Block ``sim``: the simulated recordings (stage simulate; evaluate reads ``sim.jaw_width_m`` and
``sim.manual_open_factor``), with its fault probabilities; its sensor, heap, mixed and domain sub-blocks live in
:mod:`autograsp.config.sensor`, :mod:`autograsp.config.heap`, :mod:`autograsp.config.mixed` and
:mod:`autograsp.config.domain`."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from autograsp.config.core import Block
from autograsp.config.domain import DomainParams
from autograsp.config.heap import HeapParams
from autograsp.config.mixed import MixedParams
from autograsp.config.sensor import SENSORS, RGBDriftParams, SensorBlocks


@dataclass(frozen=True)
class FaultParams(Block):
    """Per-step probabilities of injected faults (train split only; the test split has none)."""

    BLOCK = "sim.faults"

    two_removed: float = 0.05
    nothing_removed: float = 0.05
    camera_bumped: float = 0.05


@dataclass(frozen=True)
class SimParams(SensorBlocks, Block):
    BLOCK = "sim"
    out_dir: str = "data/raw"
    train_sequences: int = 8
    test_sequences: int = 9
    pile: Literal["scatter", "heap"] = "scatter"  # scatter: logs_min..logs_max over spread_m; heap: sim.heap
    objects: Literal["logs", "mixed"] = "logs"  # logs | mixed: boxes, cylinders, bowls and cups, logs (sim.mixed)
    logs_min: int = 9
    logs_max: int = 12
    radius_m: tuple[float, float] = (0.025, 0.042)
    length_m: tuple[float, float] = (0.22, 0.40)
    taper: float = 0.15
    spread_m: float = 0.11
    depth_scale_m: float = 0.001
    train_eye: tuple[float, float, float] = (0.0, -0.30, 0.95)
    test_eye: tuple[float, float, float] = (0.28, 0.20, 0.88)
    jaw_width_m: float = 0.04
    manual_open_factor: float = 1.3
    manual_logs: Literal["next", "free"] = "next"  # train split: the next log only | every visible free log
    sensor: Literal[SENSORS] = "d435"  # noqa: F821 (a tuple: Literal of its values)
    noise_sigma0_m: float = 0.0012  # ideal: sigma(z) = sigma0 + k (z - 0.4)^2
    noise_k_per_m: float = 0.0019
    random_dropout: float = 0.003
    rgb_drift: RGBDriftParams = field(default_factory=RGBDriftParams)
    faults: FaultParams = field(default_factory=FaultParams)
    heap: HeapParams = field(default_factory=HeapParams)
    mixed: MixedParams = field(default_factory=MixedParams)
    domain: DomainParams = field(default_factory=DomainParams)

    def validate(self) -> None:
        if self.logs_min > self.logs_max:
            raise ValueError(f"logs_min {self.logs_min} > logs_max {self.logs_max}")
        if self.objects == "mixed" and self.pile == "heap":
            raise ValueError("objects mixed: only the scatter pile is built (sim.pile heap lays logs)")
