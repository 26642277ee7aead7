"""Blocks ``trials`` and ``trials.gripper``: grasp trials by a simulated gripper (``trials.py``,
``sim/gripper.py``; stage trials)."""

from __future__ import annotations

from dataclasses import dataclass, field

from autograsp.config.core import Block


@dataclass(frozen=True)
class GripperParams(Block):
    """The simulated parallel-jaw gripper and its trial protocol (``sim/gripper.py`` says how each is used).

    Lengths in metres, forces in newtons, times in seconds. Defaults: a Robotiq 2F-85-sized hand (85 mm
    stroke, 22 mm pads) on an arm with a 150 N protective stop (a UR e-Series default)."""

    BLOCK = "trials.gripper"

    finger_length_m: float = 0.06  # palm face to fingertip, along the approach
    finger_width_m: float = 0.022  # pad extent across the closing axis: the jaw extent w
    finger_thickness_m: float = 0.01  # finger extent along the closing axis
    max_opening_m: float = 0.085  # stroke: largest gap between the pads
    force_n: float = 40.0  # force limit of each finger's motor
    lift_m: float = 0.15  # lift after closing
    hold_s: float = 1.0  # hold at the top before the outcome is read
    approach_clearance_m: float = 0.08  # the fingertips start this far before the surface point's depth
    depth_frac: float = 0.25  # fingertips stop this x opening beyond the grasp centre
    approach_speed_m_s: float = 0.1
    lift_speed_m_s: float = 0.1
    close_speed_m_s: float = 0.05
    finger_friction: float = 1.0  # Coulomb friction of the pads
    palm_height_m: float = 0.02
    arm_force_n: float = 500.0  # strength of the constraint that moves the palm
    success_rise_frac: float = 0.5  # lifted = rose by at least this x lift_m
    disturb_m: float = 0.02  # another log that moved farther than this is disturbed
    max_steps: int = 3000  # physics steps (1/240 s) per trial; beyond: failure "timeout"
    stop_force_n: float = 150.0  # guarded descent: stop when the contact force exceeds this
    centre_depth_frac: float = 0.5  # grasp centre = visible surface point + this x opening along the ray

    def __post_init__(self):
        self.validate()

    def validate(self) -> None:
        """Refuse values the types allow but the protocol does not (messages name the keys, see core)."""
        positive = (
            "finger_length_m",
            "finger_width_m",
            "finger_thickness_m",
            "max_opening_m",
            "force_n",
            "lift_m",
            "approach_speed_m_s",
            "lift_speed_m_s",
            "close_speed_m_s",
            "palm_height_m",
            "arm_force_n",
            "disturb_m",
            "max_steps",
            "stop_force_n",
        )
        bad = [k for k in positive if not getattr(self, k) > 0]
        if bad:
            raise ValueError(f"{', '.join(bad)}: must be positive")
        nonneg = ("hold_s", "approach_clearance_m", "depth_frac", "finger_friction", "centre_depth_frac")
        bad = [k for k in nonneg if getattr(self, k) < 0]
        if bad:
            raise ValueError(f"{', '.join(bad)}: must be >= 0")
        if not 0 < self.success_rise_frac <= 1:
            raise ValueError(f"success_rise_frac: {self.success_rise_frac} must lie in (0, 1]")

    @property
    def tip_offset_m(self) -> float:
        """Distance from the palm centre to the fingertips along the approach axis (m)."""
        return self.palm_height_m / 2 + self.finger_length_m


@dataclass(frozen=True)
class TrialsParams(Block):
    """Grasp trials on test scenes rebuilt from the truth (``trials.py``, stage ``trials``): every test
    frame tried gets one trial of each policy (detector, oracle, naive); the detector, and the naive
    baseline with ``clear_naive``, also clear ``clearing_piles`` piles."""

    BLOCK = "trials"
    max_frames: int = 1000  # test frames tried (at most; evenly spread): every labelled test frame
    clearing_piles: int = 100  # test piles cleared from their frame 0 (at most): every test pile
    clear_naive: bool = True  # the naive baseline clears them too (the oracle has no labels after a pick)
    max_failures: int = 3  # clearing stops after this many failed picks in a row
    max_picks_per_log: float = 1.5  # ... or after ceil(this x logs in the pile) picks
    score_threshold: float = 0.0  # detector: its top-1 candidate at or above this score (the rest of how it
    #   runs: the model's inference settings)
    naive_window_px: int = 20  # naive: radius of the neighbourhood of the highest point
    naive_band_m: float = 0.01  # naive: pixels within this of the highest point's height form its region
    naive_open_frac: float = 0.9  # naive: opening = this x the gripper's stroke
    figure_trials: int = 4  # detector trials shown before/after in reports/figures/trials.png
    threads: int = 2  # torch CPU threads of the detector (in each clearing worker too)
    workers: int = 2  # processes for the trials' physics and the clearing runs (same outcomes)
    gripper: GripperParams = field(default_factory=GripperParams)

    def validate(self) -> None:
        if (
            min(self.max_frames, self.clearing_piles, self.figure_trials) < 0
            or self.max_failures < 1
            or self.max_picks_per_log <= 0
            or self.naive_window_px < 1
            or self.threads < 1
            or self.workers < 1
        ):
            raise ValueError(
                "max_frames, clearing_piles, figure_trials must be >= 0; max_failures, "
                "naive_window_px, threads, workers >= 1; max_picks_per_log > 0"
            )
        if not 0 <= self.score_threshold <= 1:
            raise ValueError(f"score_threshold: a score in [0, 1], got {self.score_threshold!r}")
        if not 0 < self.naive_open_frac <= 1 or self.naive_band_m <= 0:
            raise ValueError("naive_open_frac must lie in (0, 1] and naive_band_m be positive")
