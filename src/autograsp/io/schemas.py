"""The tables of the pipeline: every column, its dtype kind and its meaning, in one place.

A schema maps a column name to ``(kind, meaning)``; kind is one of ``str``, ``int``, ``float``, ``bool``,
``bytes``, ``list`` (pyarrow lists) or ``any``. :func:`autograsp.io.tables.read_table` checks a file against
its schema (columns present, dtypes of the right kind) and names the file and the column when it does not
match; :func:`check_frame` does the same for a DataFrame about to be written.

Conventions: pixels x right, y down, origin at the top-left pixel's centre; rectangles ``x, y, theta, w, h``
as in :mod:`autograsp.core.rect`; paths relative to the repository root (or absolute); keys from
:mod:`autograsp.core.keys`.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pyarrow as pa

from autograsp.core.rect import COLUMNS as RECT

Schema = dict[str, tuple[str, str]]

_RECT: Schema = {
    "x": ("float", "centre x, px"),
    "y": ("float", "centre y, px"),
    "theta": ("float", "closing axis, degrees from +x toward +y, [-90, 90)"),
    "w": ("float", "jaw extent, px"),
    "h": ("float", "opening along the closing axis, px"),
}
assert tuple(_RECT) == RECT

#: data/frames.parquet (ingest): one row per frame.
FRAMES: Schema = {
    "split": ("str", "train | test"),
    "sequence": ("str", "sequence folder name"),
    "frame": ("int", "frame number, 0 = the full pile"),
    "rgb_path": ("str", "8-bit RGB PNG"),
    "depth_path": ("str", "uint16 depth PNG"),
    "width": ("int", "px"),
    "height": ("int", "px"),
    "fx": ("float", "px"),
    "fy": ("float", "px"),
    "cx": ("float", "px"),
    "cy": ("float", "px"),
    "depth_scale_m": ("float", "metres per depth unit"),
    "depth_offset_m": ("float", "metres added to every reading: 0, or depth_min_m of a linear8 encoding"),
    "seg_path": ("str", "truth instance ids, '' without truth"),
    "objects_path": ("str", "truth/objects.parquet, '' without truth"),
    "steps_path": ("str", "truth/steps.parquet, '' without truth"),
    "labels_manual_path": ("str", "Cornell file of the frame, '' without one"),
}

#: data/manual.parquet (ingest): one row per human (or simulated-human) label rectangle.
MANUAL: Schema = {"split": ("str", ""), "sequence": ("str", ""), "frame": ("int", "the labelled frame"), **_RECT}

#: data/pairs.parquet (masks): one row per consecutive frame pair.
PAIRS: Schema = {
    "pair_id": ("str", "keys.pair_id: <split>/<seq>/<frame_before:04d>"),
    "split": ("str", ""),
    "sequence": ("str", ""),
    "frame_before": ("int", ""),
    "frame_after": ("int", ""),
    "rgb_path": ("str", "RGB of the frame before (the labelled image)"),
    "depth_before_path": ("str", ""),
    "depth_after_path": ("str", ""),
    "mask_path": ("str", "refined mask PNG (0/255), '' when not processed"),
    "change_path": (
        "str",
        "the pair's depth change of either sign before any motion correction (PNG 0/255, "
        "label.diff.pair_change), which propagation reads; '' when not processed",
    ),
    "method": ("str", "diff.method"),
    "area_px": ("int", "refined mask area, -1 when not processed"),
    "area_cm2": ("float", "refined mask area in cm^2 at its median depth"),
    "z_median_m": ("float", "median depth of the frame before inside the mask, m"),
    "bbox_x0": ("int", "px, inclusive"),
    "bbox_y0": ("int", ""),
    "bbox_x1": ("int", ""),
    "bbox_y1": ("int", ""),
    "n_components": ("int", "components after refinement"),
    "n_large_components": ("int", "components of at least refine.large_component_cm2 (in px at the pair's depth)"),
    "largest_share": ("float", "share of the refined change in the kept component"),
    "n_settled": ("int", "large components taken for a neighbour that settled, not counted above (refine.settle_*)"),
    "mean_depth_change_m": ("float", "mean depth growth inside the mask, m"),
    "changed_share": ("float", "raw grown pixels / valid pixels"),
    "shrunk_share": ("float", "pixels that came closer (after an erosion) / valid pixels"),
    "shrunk_cm2": ("float", "area that came closer beyond the noise, cm^2"),
    "outside_change_share": ("float", "raw change of either sign away from the mask / valid pixels there"),
    "noise_sigma_m": ("float", "measured sensor noise at the frame's median depth, m (diff.method adaptive)"),
    "quantum_m": ("float", "measured depth quantum, m (diff.method adaptive)"),
    "motion_px": (
        "float",
        "camera motion by registration, verified on the depth: largest pixel displacement, "
        "px (0 when warping by it does not explain the depth)",
    ),
    "motion_fit_px": ("float", "what the registration found, verified or not, px"),
    "motion_dx_px": ("float", ""),
    "motion_dy_px": ("float", ""),
    "motion_rot_deg": ("float", ""),
    "motion_corrected": ("bool", "the after frame was warped onto the before frame (motion.correct)"),
    "error": ("str", "why the pair could not be processed, '' otherwise"),
    "truth_removed": ("int", "logs removed (simulation truth), -1 unknown"),
    "truth_fault": ("str", "injected fault (simulation truth), '' unknown"),
    "truth_iou": ("float", "mask IoU with the true visible mask, NaN unknown"),
}

#: data/grasps.parquet (grasps): one row per automatic label rectangle and labelled frame
#: (label/propagate.py copies a label back to earlier frames where its log was provably free).
GRASPS: Schema = {
    "pair_id": ("str", "the source pair: the removal the label was made from (its QA verdict applies)"),
    "split": ("str", ""),
    "sequence": ("str", ""),
    "frame": ("int", "the labelled RGB frame: the frame before the removal, or an earlier one"),
    "removal_index": ("int", "= frame_after of the source pair: the k-th removal"),
    "rgb_path": ("str", "RGB of the labelled frame"),
    **_RECT,
    "source": ("str", "auto"),
    "removal_rank": ("int", "0 = the log taken next; k - j for a label propagated from pair k to frame j"),
}

#: data/spines.parquet (grasps): one row per pair with a mask.
SPINES: Schema = {
    "pair_id": ("str", ""),
    "spine_x0": ("float", "px"),
    "spine_y0": ("float", "px"),
    "spine_x1": ("float", "px"),
    "spine_y1": ("float", "px"),
    "spine_length_px": ("float", ""),
    "spine_length_cm": ("float", "at the mask's median depth"),
    "skeleton_px": ("int", "skeleton pixels"),
    "n_rects": ("int", ""),
    "h_median_px": ("float", "median opening"),
    "elongation": ("float", "spine length / median opening"),
    "compact": ("bool", "compact mask: spine = long axis of its minimum-area rectangle"),
    "border_dropped": ("int", "centres without a rectangle: their chord ran off the frame (grasps.border)"),
    "rim": ("bool", "rim grasps of a hollow mask (a bowl, a cup: grasps.hollow rim), not grasps across a body"),
}

#: data/qa.parquet (qa): one row per pair.
QA: Schema = {
    "pair_id": ("str", ""),
    "keep": ("bool", "no reason applies"),
    "reasons": ("str", "';'-joined reason names, '' when kept"),
}

#: data/eval/candidates.parquet (evaluate): one row per detector candidate kept at the params' threshold.
CANDIDATES: Schema = {
    "frame_key": ("str", "keys.frame_key"),
    **_RECT,
    "score": ("float", ""),
    "angle_class": ("int", ""),
    "nms_rank": ("int", ""),
    "rank": ("int", "rank in its image after the score threshold"),
    "match": ("bool", "rectangle metric vs the manual labels"),
    "match_free": ("any", "rectangle metric vs every free log's true rectangles (NaN without truth)"),
    "log_id": ("int", "truth log under the centre"),
    "valid": ("any", "validity (NaN without truth)"),
    "fail": ("str", "first validity rule broken"),
}

#: data/trials.parquet (trials): one row per grasp trial (a frame trial, or one pick of a clearing run).
TRIAL_OUTCOMES: Schema = {
    "mode": ("str", "frame (one trial on a recorded test frame) | clearing (a pick of a clearing run)"),
    "policy": ("str", "detector | oracle | naive"),
    "frame_key": ("str", "keys.frame_key of the recorded frame (clearing: the pile's frame 0)"),
    "pick": ("int", "clearing: 0-based pick number; frame trials: -1"),
    "x": ("float", "grasp centre x, px (NaN without a grasp)"),
    "y": ("float", "centre y, px"),
    "theta": ("float", "closing axis, degrees from +x toward +y, [-90, 90)"),
    "w": ("float", "jaw extent, px"),
    "h": ("float", "opening along the closing axis, px"),
    "score": ("float", "detector score (NaN for oracle and naive)"),
    "n_logs": ("int", "logs in the scene before the trial"),
    "target_id": ("int", "truth log under the grasp centre, 0 = none (ground or no grasp)"),
    "target_free": ("bool", "that log has nothing resting on it (frame trials, from the truth)"),
    "rebuild_iou": ("float", "frame trials: smallest per-log IoU of the rebuilt scene's mask with the truth"),
    "success": ("bool", "a log was above the success height at the end of the hold"),
    "intended": ("bool", "success, and the lifted log is target_id"),
    "lifted_id": ("int", "the lifted log, -1 none"),
    "collision_on_approach": ("bool", "the descent was blocked before the grasp depth"),
    "collided_with": ("int", "what blocked it: a log id, 0 ground, -1 not blocked"),
    "slipped": ("bool", "up at the end of the lift, down at the end of the hold"),
    "n_disturbed": ("int", "other logs moved more than trials.gripper.disturb_m"),
    "disturbed": ("str", "their ids, comma-separated"),
    "n_steps": ("int", "physics steps of the trial (1/240 s)"),
    "failure": ("str", "'' on success, else one of FAILURES"),
    "reason": ("str", "the gripper's reason, or why no trial ran"),
    "opening_m": ("float", "opening commanded, m, after clipping to the stroke (NaN without a trial)"),
    "opening_clipped": ("bool", "the requested opening exceeded the stroke"),
}

#: data/augmented/<split>/shard-NNNNN.parquet (augment): one row per augmented image, a pyarrow schema (the
#: shards are written and streamed with pyarrow). image_id ``<frame key>#<variant>``; split; frame_key
#: ``<split>/<seq>/<frame:04d>``; source_pair; variant; rgb_png (8-bit RGB PNG of size x size, bytes);
#: depth_png (uint16 PNG, same scale as the source, 0 = no reading); auto_rects and manual_rects (lists of
#: [x, y, theta, w, h] in output pixels); transform (the 6 numbers of the 2x3 affine source -> output pixel
#: matrix, row-major, :mod:`autograsp.augment`); angle_deg; scale.
SHARD = pa.schema(
    [
        ("image_id", pa.string()),
        ("split", pa.string()),
        ("frame_key", pa.string()),
        ("source_pair", pa.string()),
        ("variant", pa.int32()),
        ("rgb_png", pa.binary()),
        ("depth_png", pa.binary()),
        ("auto_rects", pa.list_(pa.list_(pa.float64(), 5))),
        ("manual_rects", pa.list_(pa.list_(pa.float64(), 5))),
        ("transform", pa.list_(pa.float64(), 6)),
        ("angle_deg", pa.float64()),
        ("scale", pa.float64()),
    ]
)


_KINDS = {
    "str": lambda s: pd.api.types.is_string_dtype(s) or pd.api.types.is_object_dtype(s),
    "int": pd.api.types.is_integer_dtype,
    "float": lambda s: pd.api.types.is_float_dtype(s) or pd.api.types.is_integer_dtype(s),
    "bool": pd.api.types.is_bool_dtype,
    "bytes": pd.api.types.is_object_dtype,
    "list": pd.api.types.is_object_dtype,
    "any": lambda s: True,
}


class SchemaError(ValueError):
    """A table that does not match its schema (the message names the file and the column)."""


def check_frame(df: pd.DataFrame, schema: Schema, where: str) -> None:
    """Raise SchemaError naming ``where`` and the column when ``df`` lacks a column of ``schema`` or has
    one of another dtype kind. Extra columns are allowed (a table may carry more)."""
    missing = [c for c in schema if c not in df.columns]
    if missing:
        raise SchemaError(f"{where}: missing column(s) {', '.join(missing)}")
    if len(df) == 0:
        return
    for c, (kind, _) in schema.items():
        if not _KINDS[kind](df[c]):
            raise SchemaError(f"{where}: column {c!r} has dtype {df[c].dtype}, expected {kind}")


def empty(schema: Schema) -> pd.DataFrame:
    """An empty DataFrame with the schema's columns and dtypes."""
    dt = {
        "str": object,
        "int": np.int64,
        "float": np.float64,
        "bool": bool,
        "bytes": object,
        "list": object,
        "any": object,
    }
    return pd.DataFrame({c: pd.Series(dtype=dt[k]) for c, (k, _) in schema.items()})


def markdown(schema: Schema) -> str:
    """The schema as a markdown table (docs/design.md)."""
    rows = ["| column | kind | meaning |", "|---|---|---|"]
    rows += [f"| `{c}` | {k} | {m} |" for c, (k, m) in schema.items()]
    return "\n".join(rows)
