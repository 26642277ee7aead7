"""Physical grasp trials in simulation: does a predicted grasp lift the log?

Each test frame's pile is rebuilt from its truth (``sim/rebuild.py``) and a grasp policy's top rectangle
is executed by the simulated parallel-jaw gripper (``sim/gripper.py``):

- ``detector``: this run's detector, its top-1 candidate on the recorded RGB (+ depth for ``rgd`` models);
- ``oracle``: the manual label of the frame (the expert's rectangle across the log taken next; of its
  rectangles the middle one), i.e. the truth: the gripper's ceiling;
- ``naive``: the highest point of the depth image (world height through ``T_world_camera``), closing
  axis normal to the principal direction of the high region around it, opening a fixed share of the
  stroke.

A rectangle (x, y, theta, w, h in pixels) goes to 3-D with ``grasp3d.grasp_3d`` (the frame's depth
and intrinsics), to the world with camera.json's ``T_world_camera`` (``gripper.camera_grasp_to_world``)
and to ``gripper.execute_grasp``. One fresh rebuild per trial, so every policy meets the same scene.

**Clearing** (the bin-clearing measure of Dex-Net and VPG): a test pile rebuilt from its frame 0 is
picked -> re-rendered -> predicted -> picked until it is empty, ``max_failures`` picks in a row failed,
or ``ceil(max_picks_per_log x logs)`` picks were made. A lifted log is taken out of the scene; the rest
settle. The re-rendered frames use the simulator's renderer and camera (``scene.LogPile.render`` through
``RebuiltPile``) with the recording's textures, and *clean* RGB and depth: no sensor noise, holes or
colour drift (the recording's sensor profile is a ``sim.*`` parameter of the run that made it, not
something a recording states, so it is not re-applied). ``clearance_rate``: share of the piles' logs
removed; ``picks_per_log``: picks made per log removed.

Outcome table (:data:`autograsp.io.schemas.TRIAL_OUTCOMES`): one row per trial, no wall-clock time, so
the same inputs and params give the same bytes (pybullet DIRECT and CPU inference are deterministic).


The package: :mod:`~autograsp.trials.policies` (what a policy sees and picks),
:mod:`~autograsp.trials.execution` (the frame trials, the clearing runs, the outcome table) and
:mod:`~autograsp.trials.summary` (reports/trials.json, the figure). Every public name is re-exported here.
"""

from autograsp.trials.execution import (
    attempt,
    clear_pile,
    clearing_policies,
    failure_kind,
    frame_trials,
    read_depth_m,
    run_trials,
    select_frames,
    target_of,
    why_no_trials,
)
from autograsp.trials.policies import (
    POLICIES,
    Policy,
    View,
    detector_policy,
    height_map,
    make_policies,
    naive_grasp,
    oracle_grasp,
)
from autograsp.trials.summary import FAILURES, summarise, trials_figure, write_summary_json

__all__ = [
    "POLICIES",
    "FAILURES",
    "View",
    "Policy",
    "oracle_grasp",
    "height_map",
    "naive_grasp",
    "detector_policy",
    "make_policies",
    "clearing_policies",
    "failure_kind",
    "target_of",
    "attempt",
    "read_depth_m",
    "why_no_trials",
    "select_frames",
    "frame_trials",
    "clear_pile",
    "run_trials",
    "summarise",
    "trials_figure",
    "write_summary_json",
]
