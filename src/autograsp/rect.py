"""Oriented grasp rectangles as arrays.

A rectangle set is a float64 array of shape (N, 5): ``x, y, theta, w, h``.

- ``x, y``: centre in pixels (x right, y down, origin at the top-left pixel's centre).
- ``theta``: angle of the gripper's closing axis, degrees, measured from +x toward +y, wrapped to [-90, 90).
- ``h``: extent along the closing axis (the opening), pixels.
- ``w``: extent along the jaws (a gripper parameter), pixels.

Cornell 4-corner form: corners ``p0..p3`` with p0->p1 along the closing axis (length h) and p1->p2
along the jaws (length w).
"""

from __future__ import annotations

import warnings
from pathlib import Path

import cv2
import numpy as np

COLUMNS = ("x", "y", "theta", "w", "h")


def as_rects(a) -> np.ndarray:
    """Coerce to an (N, 5) float64 array."""
    r = np.asarray(a, dtype=np.float64)
    if r.size == 0:
        return np.zeros((0, 5))
    return r.reshape(-1, 5)


def wrap_angle(theta_deg):
    """Wrap angles in degrees to [-90, 90) (a grasp axis is a line, not a direction)."""
    t = np.mod(np.asarray(theta_deg, dtype=np.float64) + 90.0, 180.0) - 90.0
    # float round-off can give exactly 90.0 for inputs just below -90
    return np.where(t >= 90.0, t - 180.0, t)


def angle_diff(a_deg, b_deg):
    """Smallest difference between two axis angles in degrees, in [0, 90]."""
    d = np.abs(np.mod(np.asarray(a_deg) - np.asarray(b_deg) + 90.0, 180.0) - 90.0)
    return d


def to_corners(rects) -> np.ndarray:
    """(N, 5) rectangles -> (N, 4, 2) corners in the Cornell order."""
    r = as_rects(rects)
    t = np.deg2rad(r[:, 2])
    a = np.stack([np.cos(t), np.sin(t)], axis=1)  # closing axis
    b = np.stack([-np.sin(t), np.cos(t)], axis=1)  # jaw axis
    c = r[:, :2]
    hh = (r[:, 4] / 2)[:, None]
    hw = (r[:, 3] / 2)[:, None]
    p0 = c - a * hh - b * hw
    p1 = c + a * hh - b * hw
    p2 = c + a * hh + b * hw
    p3 = c - a * hh + b * hw
    return np.stack([p0, p1, p2, p3], axis=1)


def from_corners(corners) -> np.ndarray:
    """(N, 4, 2) corners in the Cornell order -> (N, 5) rectangles.

    Uses both pairs of opposite edges, so slightly non-rectangular quadrilaterals (hand labels) are
    averaged rather than read from one edge.
    """
    q = np.asarray(corners, dtype=np.float64).reshape(-1, 4, 2)
    c = q.mean(axis=1)
    e01 = q[:, 1] - q[:, 0]
    e32 = q[:, 2] - q[:, 3]
    e12 = q[:, 2] - q[:, 1]
    e03 = q[:, 3] - q[:, 0]
    closing = (e01 + e32) / 2
    h = (np.linalg.norm(e01, axis=1) + np.linalg.norm(e32, axis=1)) / 2
    w = (np.linalg.norm(e12, axis=1) + np.linalg.norm(e03, axis=1)) / 2
    theta = wrap_angle(np.rad2deg(np.arctan2(closing[:, 1], closing[:, 0])))
    return np.stack([c[:, 0], c[:, 1], theta, w, h], axis=1)


# --- Cornell text -------------------------------------------------------------------------------


def write_cornell(path, rects) -> None:
    """Write rectangles as Cornell text: 4 lines ``x y`` per rectangle, corners in order."""
    q = to_corners(rects)
    lines = [f"{x:.3f} {y:.3f}" for quad in q for x, y in quad]
    Path(path).write_text("\n".join(lines) + ("\n" if lines else ""))


def read_cornell(path) -> np.ndarray:
    """Read a Cornell 4-corner file into (N, 5) rectangles.

    Accepts the files of the field's tools: whitespace-separated ``x y`` per line, 4 lines per
    rectangle, blank lines ignored. A rectangle with a NaN coordinate is skipped with a warning, as is
    a trailing incomplete group of lines.
    """
    path = Path(path)
    pts = []
    for n, line in enumerate(path.read_text().splitlines(), 1):
        parts = line.split()
        if not parts:
            continue
        if len(parts) < 2:
            raise ValueError(f"{path}:{n}: expected 'x y', got {line!r}")
        try:
            pts.append((float(parts[0]), float(parts[1])))
        except ValueError as e:
            raise ValueError(f"{path}:{n}: not a number in {line!r}") from e
    if len(pts) % 4:
        warnings.warn(f"{path}: {len(pts)} points is not a multiple of 4; last {len(pts) % 4} ignored")
        pts = pts[: len(pts) - len(pts) % 4]
    if not pts:
        return np.zeros((0, 5))
    q = np.asarray(pts).reshape(-1, 4, 2)
    bad = np.isnan(q).any(axis=(1, 2))
    if bad.any():
        warnings.warn(f"{path}: skipped {int(bad.sum())} rectangle(s) with NaN coordinates")
        q = q[~bad]
    return from_corners(q) if len(q) else np.zeros((0, 5))


# --- Angle classes and axis boxes (Chu et al. 2018) ------------------------------------------------


def angle_class(theta_deg, bins: int) -> np.ndarray:
    """Angle class in ``0..bins-1`` of equal bins over [-90, 90) (class 0 starts at -90 degrees)."""
    t = wrap_angle(theta_deg)
    k = np.floor((t + 90.0) / (180.0 / bins)).astype(np.int64)
    return np.clip(k, 0, bins - 1)


def class_angle(k, bins: int) -> np.ndarray:
    """Centre angle (degrees) of angle class ``k``."""
    return -90.0 + (np.asarray(k, dtype=np.float64) + 0.5) * (180.0 / bins)


def to_axis_boxes(rects, bins: int) -> tuple[np.ndarray, np.ndarray]:
    """Rectangles -> (axis-aligned boxes ``x1, y1, x2, y2``, angle classes).

    The box is the rectangle rotated back to theta = 0: its x extent is h (the opening) and its
    y extent is w (the jaws), as in Chu et al.'s formulation.
    """
    r = as_rects(rects)
    boxes = np.stack(
        [r[:, 0] - r[:, 4] / 2, r[:, 1] - r[:, 3] / 2, r[:, 0] + r[:, 4] / 2, r[:, 1] + r[:, 3] / 2], axis=1
    )
    return boxes, angle_class(r[:, 2], bins)


def from_axis_boxes(boxes, classes, bins: int) -> np.ndarray:
    """Inverse of :func:`to_axis_boxes` with theta at the class centre."""
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    x = (b[:, 0] + b[:, 2]) / 2
    y = (b[:, 1] + b[:, 3]) / 2
    h = b[:, 2] - b[:, 0]
    w = b[:, 3] - b[:, 1]
    return np.stack([x, y, class_angle(classes, bins), w, h], axis=1)


# --- Exact rotated IoU -------------------------------------------------------------------------


def _cv_rect(r):
    # OpenCV's RotatedRect: (centre, (width, height), angle in degrees); its width runs along `angle`.
    return ((float(r[0]), float(r[1])), (float(r[4]), float(r[3])), float(r[2]))


def rotated_iou(a, b) -> float:
    """Exact IoU of two rectangles (x, y, theta, w, h) via OpenCV's polygon intersection."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    area_a = a[3] * a[4]
    area_b = b[3] * b[4]
    if area_a <= 0 or area_b <= 0:
        return 0.0
    kind, pts = cv2.rotatedRectangleIntersection(_cv_rect(a), _cv_rect(b))
    if kind == cv2.INTERSECT_NONE or pts is None or len(pts) < 3:
        return 0.0
    hull = cv2.convexHull(pts.astype(np.float32))
    inter = float(cv2.contourArea(hull))
    if kind == cv2.INTERSECT_FULL:  # one inside the other: OpenCV returns the inner rectangle
        inter = min(inter, area_a, area_b)
    union = area_a + area_b - inter
    return float(inter / union) if union > 0 else 0.0


def iou_matrix(a, b) -> np.ndarray:
    """(len(a), len(b)) matrix of exact rotated IoUs, skipping pairs whose centres are too far apart."""
    a = as_rects(a)
    b = as_rects(b)
    out = np.zeros((len(a), len(b)))
    if len(a) == 0 or len(b) == 0:
        return out
    ra = np.hypot(a[:, 3], a[:, 4]) / 2
    rb = np.hypot(b[:, 3], b[:, 4]) / 2
    d = np.hypot(a[:, None, 0] - b[None, :, 0], a[:, None, 1] - b[None, :, 1])
    near = d < (ra[:, None] + rb[None, :])
    for i, j in zip(*np.nonzero(near)):
        out[i, j] = rotated_iou(a[i], b[j])
    return out


def rect_matches(pred, ref, iou_thresh: float = 0.25, angle_thresh_deg: float = 30.0) -> np.ndarray:
    """For each predicted rectangle, whether some reference rectangle matches it
    (rotated IoU > ``iou_thresh`` and axis angle difference < ``angle_thresh_deg``)."""
    p = as_rects(pred)
    r = as_rects(ref)
    if len(p) == 0 or len(r) == 0:
        return np.zeros(len(p), dtype=bool)
    iou = iou_matrix(p, r)
    ang = angle_diff(p[:, None, 2], r[None, :, 2])
    return ((iou > iou_thresh) & (ang < angle_thresh_deg)).any(axis=1)


def normal_angle(axis_angle_deg):
    """Angle (degrees, [-90, 90)) of the normal to a line at ``axis_angle_deg``."""
    return wrap_angle(np.asarray(axis_angle_deg) + 90.0)


__all__ = [
    "COLUMNS", "as_rects", "wrap_angle", "angle_diff", "to_corners", "from_corners", "write_cornell",
    "read_cornell", "angle_class", "class_angle", "to_axis_boxes", "from_axis_boxes", "rotated_iou",
    "iou_matrix", "rect_matches", "normal_angle", "rotated_nms",
]


def rotated_nms(rects, scores, iou_thresh: float = 0.3) -> np.ndarray:
    """Indices kept by greedy non-maximum suppression with exact rotated IoU, highest score first."""
    r = as_rects(rects)
    order = np.argsort(-np.asarray(scores, float), kind="stable")
    iou = iou_matrix(r, r)
    keep, dead = [], np.zeros(len(r), bool)
    for i in order:
        if dead[i]:
            continue
        keep.append(i)
        dead |= iou[i] > iou_thresh
    return np.array(keep, dtype=np.int64)
