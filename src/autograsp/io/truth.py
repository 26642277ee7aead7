"""Simulation truth of a recording (``truth/`` in the layout): the one module that reads it.

Real recordings have no truth: every accessor then answers "unknown" (None / NaN / empty) instead of
raising, so the qa, evaluate and labelling-report code paths are the same for both.

Files (written by :mod:`autograsp.sim.record`):
- ``truth/seg/NNNN.png``: uint16 instance ids of frame NNNN, 0 = ground.
- ``truth/objects.parquet``: one row per (frame, log present): log_id, pose, taper radii (m), projected axis
  end points (px) and their camera depths (m), apparent diameter, visible pixels, free, removal_frame.
- ``truth/steps.parquet``: one row per frame: the fault of the step that produced it.
"""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pandas as pd


class TruthCache:
    """Truth tables and masks of many frames, each file read once. Paths relative to ``root``."""

    def __init__(self, root):
        self.root = Path(root)
        self._tables: dict[str, pd.DataFrame] = {}
        self._poses: dict[Path, np.ndarray] = {}

    def _table(self, rel: str) -> pd.DataFrame | None:
        if not rel:
            return None
        if rel not in self._tables:
            self._tables[rel] = pd.read_parquet(self.root / rel)
        return self._tables[rel]

    def objects(self, frame_row) -> pd.DataFrame | None:
        """Rows of truth/objects.parquet for the frame of ``frame_row`` (a frames.parquet row), or None."""
        o = self._table(_get(frame_row, "objects_path"))
        return None if o is None else o[o["frame"] == int(_get(frame_row, "frame"))]

    def all_objects(self, frame_row) -> pd.DataFrame | None:
        return self._table(_get(frame_row, "objects_path"))

    def steps(self, frame_row) -> pd.DataFrame | None:
        s = self._table(_get(frame_row, "steps_path"))
        return None if s is None else s.set_index("frame")

    def seg(self, frame_row) -> np.ndarray | None:
        """uint16 (H, W) instance ids of the frame, or None without truth."""
        rel = _get(frame_row, "seg_path")
        if not rel:
            return None
        seg = cv2.imread(str(self.root / rel), cv2.IMREAD_UNCHANGED)
        if seg is None:
            raise FileNotFoundError(f"{self.root / rel}: unreadable truth segmentation")
        return seg

    def camera(self, frame_row):
        """``((fx, fy, cx, cy), T_world_camera)`` of the frame, as :func:`autograsp.judge.validity.grasp_validity`
        takes it for objects of any shape: the intrinsics of the FRAMES row, the pose from the sequence's
        camera.json, or ``truth/camera_poses.json`` where the camera was bumped. None without truth."""
        rel = _get(frame_row, "objects_path")
        if not rel:
            return None
        from autograsp.io.camera import read_camera

        seq = (self.root / rel).parent.parent
        if seq not in self._poses:
            self._poses[seq] = np.asarray(read_camera(seq / "camera.json").T_world_camera, float)
        T = read_camera_pose(seq, int(_get(frame_row, "frame")), self._poses[seq])
        intr = tuple(float(_get(frame_row, k)) for k in ("fx", "fy", "cx", "cy"))
        return intr, T

    def camera_if_shapes(self, frame_row, objects: pd.DataFrame | None):
        """:meth:`camera` where ``objects`` holds a non-log object (a mixed pile), else None (a log pile's
        validity needs only fx)."""
        if objects is None or "kind" not in objects or (objects["kind"] == "log").all():
            return None
        return self.camera(frame_row)

    def has_truth(self, frame_row) -> bool:
        return bool(_get(frame_row, "seg_path")) and bool(_get(frame_row, "objects_path"))


CAMERA_POSES = "truth/camera_poses.json"


def read_camera_pose(seq_dir, frame: int, default: np.ndarray) -> np.ndarray:
    """The 4x4 T_world_camera of ``frame`` of a simulated sequence: from ``truth/camera_poses.json`` when the
    sequence has one (its camera was bumped), else ``default`` (camera.json's). BadInput names the file when
    it is unreadable or lacks the frame."""
    from autograsp.io.images import BadInput

    path = Path(seq_dir) / CAMERA_POSES
    if not path.is_file():
        return default
    try:
        poses = {int(f["frame"]): f["T_world_camera"] for f in json.loads(path.read_text(encoding="utf-8"))["frames"]}
        T = np.asarray(poses[int(frame)], float)
    except (ValueError, KeyError, TypeError) as e:
        raise BadInput(f"{path}: no usable pose of frame {frame} ({e!r})") from e
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise BadInput(f"{path}: the pose of frame {frame} must be a finite 4x4 matrix")
    return T


def _get(row, name: str):
    v = row[name] if isinstance(row, (dict, pd.Series)) else getattr(row, name)
    return "" if v is None or (isinstance(v, float) and np.isnan(v)) else v


def pair_truth(truth: TruthCache, frame_before_row, mask: np.ndarray) -> dict:
    """Truth of the pair (frame k, k+1): logs removed, the injected fault, IoU of ``mask`` with the true
    visible mask of the removed log(s) in frame k. Without truth: -1, "", NaN."""
    objs = truth.all_objects(frame_before_row)
    if objs is None:
        return dict(truth_removed=-1, truth_fault="", truth_iou=np.nan)
    k = int(_get(frame_before_row, "frame"))
    removed = objs[(objs["frame"] == k) & (objs["removal_frame"] == k + 1)]["log_id"].to_numpy()
    steps = truth.steps(frame_before_row)
    fault = str(steps.loc[k + 1, "fault"]) if steps is not None and k + 1 in steps.index else ""
    iou = np.nan
    seg = truth.seg(frame_before_row)
    if seg is not None:
        true = np.isin(seg, removed) if len(removed) else np.zeros(seg.shape, bool)
        m = mask > 0
        union = np.count_nonzero(true | m)
        iou = float(np.count_nonzero(true & m) / union) if union else np.nan
    return dict(truth_removed=int(len(removed)), truth_fault=fault, truth_iou=iou)


#: where along a log's visible axis the manual labels sit: these quantiles of its visible samples
MANUAL_QUANTILES = (0.15, 0.85)


def visible_axis_positions(log, ids: np.ndarray, n: int) -> np.ndarray | None:
    """Positions (shares 0..1 from end 0) of ``n`` labels along a log's projected axis, as the simulated
    person places them: 61 samples over 0.05..0.95 of the axis from (``u0_px``, ``v0_px``) to (``u1_px``,
    ``v1_px``), the ones where ``ids`` shows this log (``log_id``), then ``MANUAL_QUANTILES`` of those.

    Returns None when fewer than 3 samples are visible (the log is hidden: no labels).

    >>> ids = np.zeros((10, 100), np.uint16); ids[:, 50:] = 7
    >>> t = visible_axis_positions(dict(u0_px=0.0, v0_px=5.0, u1_px=99.0, v1_px=5.0, log_id=7), ids, 3)
    >>> bool(t.min() > 0.5), len(t)
    (True, 3)
    """
    p0 = np.array([log["u0_px"], log["v0_px"]])
    p1 = np.array([log["u1_px"], log["v1_px"]])
    ts = np.linspace(0.05, 0.95, 61)
    pts = p0[None] + ts[:, None] * (p1 - p0)[None]
    H, W = ids.shape
    ui, vi = np.round(pts[:, 0]).astype(int), np.round(pts[:, 1]).astype(int)
    inside = (ui >= 0) & (ui < W) & (vi >= 0) & (vi < H)
    vis = np.zeros(len(ts), bool)
    vis[inside] = ids[vi[inside], ui[inside]] == log["log_id"]
    if vis.sum() < 3:
        return None
    return np.quantile(ts[vis], np.linspace(*MANUAL_QUANTILES, n))
