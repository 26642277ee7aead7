"""Typed parameters: one frozen dataclass per block of ``params.yaml``, the one source of defaults.

``Params.from_dict(yaml.safe_load(...))`` (or :func:`load_params`) checks every key: an unknown key, a
missing one, a value of the wrong type or an enum value not in its choices raises :class:`ParamsError`
naming the key (``qa.max_area_share: unknown key``). Library functions take these objects, never dicts
with fallbacks, and ``params.yaml`` equals the defaults written here key for key (a test checks it), so
a function called without params (the CLI, tests) computes exactly what the pipeline computes.

Units are in the field names (``_px``, ``_m``, ``_deg``, ``_share``) or in the comment beside them.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import yaml


class ParamsError(ValueError):
    """A params block that does not match its dataclass (the message names the key)."""


def _check(tp, value, key: str):
    """Convert/validate ``value`` against the annotation ``tp``; raise ParamsError naming ``key``."""
    origin = typing.get_origin(tp)
    if dataclasses.is_dataclass(tp):
        if isinstance(value, tp):
            return value
        if not isinstance(value, dict):
            raise ParamsError(f"{key}: expected a mapping, got {value!r}")
        return _from_dict(tp, value, key)
    if origin is Literal:
        choices = typing.get_args(tp)
        if value not in choices:
            raise ParamsError(f"{key}: {value!r} is not one of {', '.join(map(repr, choices))}")
        return value
    if origin in (typing.Union, types.UnionType):
        args = typing.get_args(tp)
        if value is None and type(None) in args:
            return None
        for a in args:
            if a is type(None):
                continue
            try:
                return _check(a, value, key)
            except ParamsError:
                pass
        raise ParamsError(f"{key}: {value!r} does not match {tp}")
    if origin is tuple:
        args = typing.get_args(tp)
        if not isinstance(value, (list, tuple)):
            raise ParamsError(f"{key}: expected a list, got {value!r}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_check(args[0], v, f"{key}[{i}]") for i, v in enumerate(value))
        if len(value) != len(args):
            raise ParamsError(f"{key}: expected {len(args)} values, got {len(value)}")
        return tuple(_check(a, v, f"{key}[{i}]") for i, (a, v) in enumerate(zip(args, value)))
    if origin is dict:
        if not isinstance(value, dict):
            raise ParamsError(f"{key}: expected a mapping, got {value!r}")
        return dict(value)
    if tp is bool:
        if not isinstance(value, bool):
            raise ParamsError(f"{key}: expected true or false, got {value!r}")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ParamsError(f"{key}: expected an integer, got {value!r}")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ParamsError(f"{key}: expected a number, got {value!r}")
        return float(value)
    if tp is str:
        if not isinstance(value, str):
            raise ParamsError(f"{key}: expected a string, got {value!r}")
        return value
    if tp is Any:
        return value
    raise TypeError(f"{key}: unsupported annotation {tp}")


def _from_dict(cls, d: dict, prefix: str = ""):
    hints = typing.get_type_hints(cls)
    names = [f.name for f in dataclasses.fields(cls)]
    unknown = sorted(set(d) - set(names))
    if unknown:
        raise ParamsError(f"{prefix + '.' if prefix else ''}{unknown[0]}: unknown key "
                          f"(known: {', '.join(names)})")
    kw = {}
    for f in dataclasses.fields(cls):
        key = f"{prefix}.{f.name}" if prefix else f.name
        if f.name not in d:
            raise ParamsError(f"{key}: missing")
        kw[f.name] = _check(hints[f.name], d[f.name], key)
    obj = cls(**kw)
    validate = getattr(obj, "validate", None)
    if validate is not None:
        try:
            validate()
        except ValueError as e:
            raise ParamsError(f"{prefix}: {e}") from e
    return obj


def to_dict(obj) -> dict:
    """A params dataclass -> plain dict (tuples as lists), the shape of params.yaml."""

    def conv(v):
        if dataclasses.is_dataclass(v):
            return {f.name: conv(getattr(v, f.name)) for f in dataclasses.fields(v)}
        if isinstance(v, (tuple, list)):
            return [conv(x) for x in v]
        if isinstance(v, dict):
            return {k: conv(x) for k, x in v.items()}
        return v

    return conv(obj)


class _Block:
    """Mixin: ``from_dict`` that rejects unknown keys and bad values, ``to_dict``, ``replace``."""

    @classmethod
    def from_dict(cls, d: dict, prefix: str = ""):
        return _from_dict(cls, d, prefix or getattr(cls, "BLOCK", ""))

    def to_dict(self) -> dict:
        return to_dict(self)

    def replace(self, **kw):
        return dataclasses.replace(self, **kw)


# --- simulation --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class FaultParams(_Block):
    """Per-step probabilities of injected faults (train split only; the test split has none)."""

    two_removed: float = 0.05
    nothing_removed: float = 0.05
    camera_bumped: float = 0.05


@dataclass(frozen=True)
class D435Params(_Block):
    """Active stereo (Intel RealSense D435-like): ``sim/sensor.py:apply_d435`` says where each number is from.

    sigma(z) = z^2 * subpixel_px / (fx * baseline_m) metres; occlusion band of fx * baseline_m *
    (1/z_near - 1/z_far) px on the left of each foreground edge (left imager is the reference)."""

    subpixel_px: float = 0.08         # RMS disparity error, px (Intel's D400 tuning guide: 0.05-0.1 px)
    baseline_m: float = 0.050         # stereo baseline, m (D435 datasheet)
    edge_jump_m: float = 0.01         # a 3x3 depth range above this is a depth edge, m
    flying_share: float = 0.3         # probability that an edge pixel mixes fg and bg depth
    edge_dropout: float = 0.25        # per-frame probability of a missing reading within edge_band_px of an edge
    edge_band_px: int = 2             # half-width of that edge zone, px
    lowtex_dropout: float = 0.01      # per-frame dropout on textureless pixels (local grey std < lowtex_std)
    lowtex_std: float = 2.0           # 8-bit grey levels, 5x5 std
    random_dropout: float = 0.002     # per-frame dropout anywhere


@dataclass(frozen=True)
class ToFParams(_Block):
    """Time of flight (Kinect v2-like): ``sim/sensor.py:apply_tof`` says where each number is from.

    sigma(z, albedo) = (sigma0_m + sigma2_per_m * z^2) / sqrt(max(albedo, 0.05) / 0.5) metres."""

    sigma0_m: float = 0.0013          # m: noise floor, nearly independent of depth
    sigma2_per_m: float = 0.0003      # m per m^2: the slight growth with depth
    edge_jump_m: float = 0.01         # a 3x3 depth range above this is a depth edge, m
    flying_share: float = 0.6         # probability that an edge pixel is a mixed (flying) pixel
    multipath_px: int = 2             # half-width of the edge zone blurred by multipath, px
    dark_albedo: float = 0.12         # mean RGB / 255 below which readings start to drop out
    dark_dropout: float = 0.6         # dropout probability at albedo 0 (linear up to dark_albedo)
    random_dropout: float = 0.001     # per-frame dropout anywhere


@dataclass(frozen=True)
class Normalised8Params(_Block):
    """Depth shipped as 8-bit values linear over [depth_min_m, depth_max_m] (io/depthcodec.py, ``linear8``);
    the sensor underneath is the ``d435`` profile."""

    depth_min_m: float = 0.5
    depth_max_m: float = 1.8          # 1.3 m over 255 steps: 5.1 mm per step

    def validate(self) -> None:
        if not 0 <= self.depth_min_m < self.depth_max_m:
            raise ValueError(f"normalised8: need 0 <= depth_min_m < depth_max_m, got "
                             f"{self.depth_min_m} and {self.depth_max_m}")


@dataclass(frozen=True)
class RGBDriftParams(_Block):
    """Per-frame exposure and white-balance drift of the RGB frames (every profile but ``ideal``)."""

    exposure_sigma: float = 0.015     # std of the per-frame gain on all channels (relative)
    white_balance_sigma: float = 0.008  # std of the per-frame gain of each channel (relative)


@dataclass(frozen=True)
class HeapParams(_Block):
    """``sim.pile: heap``, a heap of logs like the seed's Figure 2 (``sim/scene.py``, ``LogPile._heap_place``):
    more logs than the scatter's, each laid where a test drop shows it stays, preferably on other logs, so
    that most logs lie on another; a heap that collapsed while it was built is built again."""

    logs_min: int = 16                # logs per heap (uniform integer range)
    logs_max: int = 24
    spread_m: float = 0.2             # half-width of the square the spots' centres are drawn in, m
    reach_m: float = 0.3              # spots with an end farther out than this (m, horizontal) are taken last
    tries: int = 50                   # random spots drawn per log
    trials: int = 6                   # of those, the lowest on other logs test-dropped (and one on the ground)
    lift_m: float = 0.05              # a place on another log counts as this much lower than it is, m
    min_resting_share: float = 0.6    # a heap with fewer of its logs on another log collapsed: built again ...
    attempts: int = 3                 # ... up to this many times in all (the best one is kept)

    def validate(self) -> None:
        if not 1 <= self.logs_min <= self.logs_max:
            raise ValueError(f"heap: need 1 <= logs_min <= logs_max, got {self.logs_min} and {self.logs_max}")
        if self.spread_m <= 0 or self.reach_m <= 0 or not 1 <= self.trials <= self.tries or self.attempts < 1:
            raise ValueError(f"heap: need spread_m > 0, reach_m > 0, 1 <= trials <= tries and attempts >= 1, got "
                             f"{self.spread_m}, {self.reach_m}, {self.trials}, {self.tries} and {self.attempts}")
        if not 0 <= self.min_resting_share <= 1:
            raise ValueError(f"heap: min_resting_share {self.min_resting_share} must lie in [0, 1]")


@dataclass(frozen=True)
class SimParams(_Block):
    BLOCK = "sim"
    out_dir: str = "data/raw"
    train_sequences: int = 8
    test_sequences: int = 9
    pile: Literal["scatter", "heap"] = "scatter"  # scatter: logs_min..logs_max over spread_m; heap: sim.heap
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
    manual_logs: Literal["next", "free"] = "next"   # train split: the next log only | every visible free log
    sensor: Literal["d435", "tof", "normalised8", "ideal"] = "d435"
    noise_sigma0_m: float = 0.0012    # ideal: sigma(z) = sigma0 + k (z - 0.4)^2
    noise_k_per_m: float = 0.0019
    random_dropout: float = 0.003
    d435: D435Params = field(default_factory=D435Params)
    tof: ToFParams = field(default_factory=ToFParams)
    normalised8: Normalised8Params = field(default_factory=Normalised8Params)
    rgb_drift: RGBDriftParams = field(default_factory=RGBDriftParams)
    faults: FaultParams = field(default_factory=FaultParams)
    heap: HeapParams = field(default_factory=HeapParams)

    def validate(self) -> None:
        if self.logs_min > self.logs_max:
            raise ValueError(f"logs_min {self.logs_min} > logs_max {self.logs_max}")


@dataclass(frozen=True)
class IngestParams(_Block):
    BLOCK = "ingest"
    raw_dir: str = "data/raw"


# --- labelling -----------------------------------------------------------------------------------------


@dataclass(frozen=True)
class DiffParams(_Block):
    """Depth difference of a pair.

    ``adaptive`` (default): a pixel changed when ``|after - before| > k * sigma_diff(z) + quantum``, with the
    noise sigma(z) and the quantum measured on the pair itself (label/noise.py): one set of params for every
    sensor. ``metric``: depth grew by more than ``min_m + a z^2 + b z + c`` m (z in m). ``paper`` (the seed's):
    both depth images min-max normalised to 0-255, ``|I1 - I2| > paper_threshold``.
    """

    BLOCK = "diff"
    method: Literal["adaptive", "metric", "paper"] = "adaptive"
    k: float = 4.0
    min_m: float = 0.004
    a: float = 0.004
    b: float = 0.0
    c: float = 0.0
    paper_threshold: float = 8.0


@dataclass(frozen=True)
class RefineParams(_Block):
    """Refinement of the raw change. Kernel sizes and sigma are in pixels: they remove per-pixel speckle,
    which lives at the sensor's pixel scale whatever the resolution. Component size is metric."""

    BLOCK = "refine"
    open_px: int = 5
    close_px: int = 7
    sigma: float = 1.0
    large_component_cm2: float = 36.0


@dataclass(frozen=True)
class GraspParams(_Block):
    BLOCK = "grasps"
    per_object: int = 10
    spread: float = 0.2
    end_margin: float = 0.1
    open_margin: float = 0.3
    jaw_width_m: float = 0.04
    jaw_width_px: float = 12.0
    skeleton_scale: float = 0.5
    propagate: bool = True            # also label earlier frames where the log was provably free (label/propagate.py)
    propagate_margin_m: float = 0.013  # guard band around the mask that must not change either, m at its depth
    propagate_noise_px: int = 4       # opening (px) that drops sensor noise from each pair's depth change
    opening: Literal["chord", "robust"] = "chord"  # robust: no chord below the spine's median (notches)
    ablate: Literal["none", "axis", "opening", "centres", "qa"] = "none"  # swap one part for the truth (label/ablate.py)

    def validate(self) -> None:
        if not 0 < self.skeleton_scale <= 1:
            raise ValueError(f"skeleton_scale {self.skeleton_scale} must be in (0, 1]")
        if self.propagate_margin_m < 0 or self.propagate_noise_px < 0:
            raise ValueError(f"propagate_margin_m {self.propagate_margin_m} and propagate_noise_px "
                             f"{self.propagate_noise_px} must be >= 0")


@dataclass(frozen=True)
class MotionParams(_Block):
    """Camera motion between the two frames of a pair, found by registration (label/motion.py). With
    ``correct``, the masks stage warps the second frame onto the first when the motion is at most
    ``max_correct_px`` and labels the pair anyway (a bumped tripod no longer ends a recording); QA's
    ``camera_moved`` then only rejects what was not corrected."""

    BLOCK = "motion"
    correct: bool = False
    max_correct_px: float = 15.0


@dataclass(frozen=True)
class QAParams(_Block):
    """Thresholds of the named QA reasons (qa.py). Areas and lengths are metric (through the depth and fx),
    shares are of the frame's valid pixels, camera motion is in pixels of registration: none depends on the
    image size or on one sensor's noise."""

    BLOCK = "qa"
    objects: Literal["any", "logs"] = "any"
    min_area_cm2: float = 10.0
    max_area_cm2: float = 2500.0
    max_large_components: int = 1
    min_largest_share: float = 0.75
    max_motion_px: float = 0.7
    max_outside_change: float = 0.1
    max_shrunk_cm2: float = 30.0
    min_spine_cm: float = 3.0
    min_elongation: float = 1.3
    max_opening_dev: float = 0.6
    bad_iou: float = 0.7


@dataclass(frozen=True)
class ValidityParams(_Block):
    """What makes a grasp valid (judged with simulation truth): shared by the qa and evaluate stages."""

    BLOCK = "validity"
    max_angle_deg: float = 20.0
    min_open: float = 0.9
    max_open: float = 1.8


# --- learning -------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class AugmentParams(_Block):
    BLOCK = "augment"
    factor: int = 100
    size: int = 227
    crop_px: int = 480
    max_shift_px: float = 60.0
    shard_size: int = 1000
    with_depth: bool = True


@dataclass(frozen=True)
class ModelParams(_Block):
    BLOCK = "model"
    backbone: Literal["resnet18", "resnet50"] = "resnet18"
    backbone_weights: str = ""
    angle_bins: int = 19
    input: Literal["rgb", "rgd"] = "rgd"
    norm: Literal["batch", "group"] = "batch"   # the backbone's normalisation layers
    anchor_sizes: tuple[int, ...] = (8, 16, 24, 28)
    aspect_ratios: tuple[float, ...] = (0.5, 1.0, 2.0)
    rpn_pre_nms_train: int = 300
    rpn_post_nms_train: int = 150
    rpn_pre_nms_test: int = 300
    rpn_post_nms_test: int = 150
    roi_batch: int = 64
    roi_sampling: int = 1
    head_width: int = 256


@dataclass(frozen=True)
class TrainParams(_Block):
    BLOCK = "train"
    profile: str = "cpu"
    labels: Literal["auto", "manual"] = "auto"
    iterations: int = 1500
    batch_size: int = 4
    lr: float = 3e-4
    schedule: Literal["constant", "cosine"] = "cosine"
    warmup_steps: int = 100
    device: Literal["auto", "cpu", "cuda"] = "auto"
    checkpoint_every: int = 250
    threads: int = 2
    seed: int = 0                     # added to `seed` for this run only (init, sampling, image order): repeats


@dataclass(frozen=True)
class FinetuneParams(_Block):
    """Stage ``finetune``: the pre-trained (auto-label) model fine-tuned on the manual labels of a few train
    frames (model/finetune.py). Its own block, not ``train.*``: a change here reruns only finetune onwards."""

    BLOCK = "finetune"
    frames: int = 0                   # manually labelled train frames: 0 = no fine-tuning (a copy), -1 = all
    iterations: int = 300             # optimiser steps on those frames' augmented images
    lr: float = 1e-4                  # Adam, from the pre-trained weights
    schedule: Literal["constant", "cosine"] = "cosine"
    warmup_steps: int = 0

    def validate(self) -> None:
        if self.frames < -1 or self.iterations < 1 or self.lr <= 0 or self.warmup_steps < 0:
            raise ValueError("frames must be >= -1, iterations >= 1, lr > 0, warmup_steps >= 0")


@dataclass(frozen=True)
class EvaluateParams(_Block):
    BLOCK = "evaluate"
    score_threshold: float = 0.3
    nms_iou: float = 0.3
    top_k: int = 10
    rect_iou: float = 0.25
    rect_angle_deg: float = 30.0
    bootstrap: int = 1000             # resamples of the test images for the 95 % intervals (seeded by `seed`)
    free_rects_per_log: int = 5       # true rectangles per free log (rect_*_free), as the simulated manual labels


# --- grasp trials --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class GripperParams(_Block):
    """The simulated parallel-jaw gripper and its trial protocol (``sim/gripper.py`` says how each is used).

    Lengths in metres, forces in newtons, times in seconds. Defaults: a Robotiq 2F-85-sized hand (85 mm
    stroke, 22 mm pads) on an arm with a 150 N protective stop (a UR e-Series default)."""

    finger_length_m: float = 0.06     # palm face to fingertip, along the approach
    finger_width_m: float = 0.022     # pad extent across the closing axis: the jaw extent w
    finger_thickness_m: float = 0.01  # finger extent along the closing axis
    max_opening_m: float = 0.085      # stroke: largest gap between the pads
    force_n: float = 40.0             # force limit of each finger's motor
    lift_m: float = 0.15              # lift after closing
    hold_s: float = 1.0               # hold at the top before the outcome is read
    approach_clearance_m: float = 0.08  # the fingertips start this far before the surface point's depth
    depth_frac: float = 0.25          # fingertips stop this x opening beyond the grasp centre
    approach_speed_m_s: float = 0.1
    lift_speed_m_s: float = 0.1
    close_speed_m_s: float = 0.05
    finger_friction: float = 1.0      # Coulomb friction of the pads
    palm_height_m: float = 0.02
    arm_force_n: float = 500.0        # strength of the constraint that moves the palm
    success_rise_frac: float = 0.5    # lifted = rose by at least this x lift_m
    disturb_m: float = 0.02           # another log that moved farther than this is disturbed
    max_steps: int = 3000             # physics steps (1/240 s) per trial; beyond: failure "timeout"
    stop_force_n: float = 150.0       # guarded descent: stop when the contact force exceeds this
    approach: Literal["vertical", "ray"] = "vertical"  # straight down, or along the camera ray
    centre_depth_frac: float = 0.5    # grasp centre = visible surface point + this x opening along the ray

    def __post_init__(self):
        self.validate()

    def validate(self) -> None:
        positive = ("finger_length_m", "finger_width_m", "finger_thickness_m", "max_opening_m", "force_n",
                    "lift_m", "approach_speed_m_s", "lift_speed_m_s", "close_speed_m_s", "palm_height_m",
                    "arm_force_n", "disturb_m", "max_steps", "stop_force_n")
        bad = [k for k in positive if not getattr(self, k) > 0]
        if bad:
            raise ValueError(f"gripper: {', '.join(bad)} must be positive")
        if min(self.hold_s, self.approach_clearance_m, self.depth_frac, self.finger_friction,
               self.centre_depth_frac) < 0:
            raise ValueError("gripper: hold_s, approach_clearance_m, depth_frac, centre_depth_frac and "
                             "finger_friction must be >= 0")
        if not 0 < self.success_rise_frac <= 1:
            raise ValueError("gripper: success_rise_frac must lie in (0, 1]")
        if self.approach not in ("vertical", "ray"):
            raise ValueError(f"gripper: approach {self.approach!r} is not one of 'vertical', 'ray'")

    @property
    def tip_offset_m(self) -> float:
        """Distance from the palm centre to the fingertips along the approach axis (m)."""
        return self.palm_height_m / 2 + self.finger_length_m


@dataclass(frozen=True)
class TrialsParams(_Block):
    """Grasp trials on test scenes rebuilt from the truth (``trials.py``, stage ``trials``): every test
    frame tried gets one trial of each policy (detector, oracle, naive); the detector, and the naive
    baseline with ``clear_naive``, also clear ``clearing_piles`` piles."""

    BLOCK = "trials"
    max_frames: int = 20              # test frames tried, evenly spread over the test split's labelled frames
    clearing_piles: int = 2           # test piles cleared from their frame 0 (pick, re-render, predict, pick)
    clear_naive: bool = True          # the naive baseline clears them too (the oracle has no labels after a pick)
    max_failures: int = 3             # clearing stops after this many failed picks in a row
    max_picks_per_log: float = 1.5    # ... or after ceil(this x logs in the pile) picks
    score_threshold: float = 0.0      # detector: its top-1 candidate at or above this score
    nms_iou: float = 0.3              # detector: rotated NMS before taking the top one
    naive_window_px: int = 20         # naive: radius of the neighbourhood of the highest point
    naive_band_m: float = 0.01        # naive: pixels within this of the highest point's height form its region
    naive_open_frac: float = 0.9      # naive: opening = this x the gripper's stroke
    figure_trials: int = 4            # detector trials shown before/after in reports/figures/trials.png
    threads: int = 2                  # torch CPU threads of the detector
    gripper: GripperParams = field(default_factory=GripperParams)

    def validate(self) -> None:
        if min(self.max_frames, self.clearing_piles, self.figure_trials) < 0 or self.max_failures < 1 \
                or self.max_picks_per_log <= 0 or self.naive_window_px < 1 or self.threads < 1:
            raise ValueError("max_frames, clearing_piles, figure_trials must be >= 0; max_failures, "
                             "naive_window_px, threads >= 1; max_picks_per_log > 0")
        if not 0 < self.naive_open_frac <= 1 or self.naive_band_m <= 0:
            raise ValueError("naive_open_frac must lie in (0, 1] and naive_band_m be positive")


def _default_profiles() -> dict:
    return {"cpu": {}, "paper": {"backbone": "resnet50", "iterations": 50000, "batch_size": 8, "device": "cuda",
                                 "roi_batch": 128, "roi_sampling": 2, "rpn_pre_nms_train": 600,
                                 "rpn_post_nms_train": 300, "lr": 0.0001, "schedule": "constant",
                                 "warmup_steps": 0}}


@dataclass(frozen=True)
class Params(_Block):
    """The whole of params.yaml."""

    seed: int = 0
    workers: int = 2
    sim: SimParams = field(default_factory=SimParams)
    ingest: IngestParams = field(default_factory=IngestParams)
    diff: DiffParams = field(default_factory=DiffParams)
    refine: RefineParams = field(default_factory=RefineParams)
    motion: MotionParams = field(default_factory=MotionParams)
    grasps: GraspParams = field(default_factory=GraspParams)
    qa: QAParams = field(default_factory=QAParams)
    validity: ValidityParams = field(default_factory=ValidityParams)
    augment: AugmentParams = field(default_factory=AugmentParams)
    model: ModelParams = field(default_factory=ModelParams)
    train: TrainParams = field(default_factory=TrainParams)
    profiles: dict[str, dict] = field(default_factory=_default_profiles)
    finetune: FinetuneParams = field(default_factory=FinetuneParams)
    evaluate: EvaluateParams = field(default_factory=EvaluateParams)
    trials: TrialsParams = field(default_factory=TrialsParams)

    def validate(self) -> None:
        if self.train.profile not in self.profiles:
            raise ValueError(f"train.profile {self.train.profile!r} is not one of the profiles "
                             f"({', '.join(self.profiles)})")
        for name, prof in self.profiles.items():
            for k in prof:
                if k not in ModelParams.__dataclass_fields__ and k not in TrainParams.__dataclass_fields__:
                    raise ValueError(f"profiles.{name}.{k}: not a model.* or train.* key")

    def effective_model_train(self) -> tuple[ModelParams, TrainParams]:
        """model.* and train.* with the chosen profile's keys laid over them (checked like params.yaml)."""
        prof = self.profiles[self.train.profile]
        m = ModelParams.from_dict({**self.model.to_dict(), **{k: v for k, v in prof.items()
                                                              if k in ModelParams.__dataclass_fields__}})
        t = TrainParams.from_dict({**self.train.to_dict(), **{k: v for k, v in prof.items()
                                                              if k in TrainParams.__dataclass_fields__}})
        return m, t


def load_params(path="params.yaml") -> Params:
    """Read and check a params.yaml (ParamsError names the file and the key)."""
    path = Path(path)
    try:
        d = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as e:
        raise ParamsError(f"{path}: not valid YAML ({e})") from e
    try:
        return Params.from_dict(d)
    except ParamsError as e:
        raise ParamsError(f"{path}: {e}") from e
