"""The support under a pile, in 3-D: its plane fitted to a depth frame, and whether something rested on a log.

A depth change beside a log or in front of it (seen obliquely, a neighbour on the ground hides the log's near
side) proves nothing about the log; one that rested on it made it covered. Depth along the camera's ray cannot
tell the two apart on an oblique camera: a neighbour on the ground in front of the log reads nearer than the
log's surface. Height above the support and position along it can: a thing resting on the log lay *above*
the log's footprint on the support, higher than the log there; a neighbour beside it or in front of it lay
beside the footprint, since two bodies on the ground cannot overlap in plan view.

Conventions: camera frame x right, y down, z forward (m); a plane is ``(n, d)`` with unit normal ``n``
towards the camera and height ``h(X) = n . X + d`` (m, positive on the camera's side); plan coordinates are
two orthonormal axes of the plane (m). Depth arrays are (H, W) float32 in metres, 0 = no reading.
"""

from __future__ import annotations

import cv2
import numpy as np

from autograsp.plane import backproject, fit_plane  # noqa: F401  (re-exported: the support's plane)


def plan_axes(n: np.ndarray) -> np.ndarray:
    """Two orthonormal axes (2, 3) of the plane with normal ``n``: plan coordinates are ``X @ axes.T``."""
    ref = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = np.cross(n, ref)
    e1 /= np.linalg.norm(e1)
    return np.stack([e1, np.cross(n, e1)])


def rested_on(left: np.ndarray, before: np.ndarray, log: np.ndarray, after: np.ndarray, fx: float, fy: float,
              cx: float, cy: float, plane: tuple[np.ndarray, float], above_m: float, inside_m: float,
              cell_m: float = 0.0025, min_px: int = 20) -> bool:
    """Whether what left a region lay on a log: above the inside of its footprint, higher than the log there.

    Parameters
    ----------
    left : (H, W) bool
        The pixels where something was before and is no longer (the depth grew).
    before : (H, W) float32
        Depth before the change, m (0 = no reading): on ``left`` it reads what left.
    log : (H, W) bool
        The log's visible pixels after the change (its mask: the part that was hidden included).
    after : (H, W) float32
        Depth after the change in the same pixels, m: on ``log`` it reads the log.
    fx, fy, cx, cy : float
        Intrinsics, px.
    plane : (n, d)
        The support (:func:`fit_plane`).
    above_m : float
        What left must lie higher than the log's top at that place by more than this, m.
    inside_m : float
        ... and at least this far inside the log's footprint (its plan view on the support, from its visible
        points), m, so that a neighbour touching the log's side, which reaches over the footprint's edge
        by a few millimetres, is not taken for one lying on it.
    cell_m : float
        Plan grid cell, m.
    min_px : int
        Pixels of what left that must pass both tests.

    Returns
    -------
    bool: True when at least ``min_px`` pixels of what left lay over the log (it rested on it).

    Examples
    --------
    Top-down camera 1 m above the ground; a 6 cm-high "log" strip and a neighbour 8 cm high beside it (did not
    rest on it), then the same neighbour lying across it (it did):

    >>> z = np.full((100, 100), 1.0, np.float32); log = np.zeros((100, 100), bool); log[30:70, 20:40] = True
    >>> z[log] = 0.94; beside = np.zeros_like(log); beside[30:70, 40:55] = True
    >>> zb = z.copy(); zb[beside] = 0.92; K = (500.0, 500.0, 50.0, 50.0); ground = fit_plane(z, *K)
    >>> rested_on(beside, zb, log, z, *K, ground, 0.005, 0.004)
    False
    >>> across = np.zeros_like(log); across[45:55, 10:50] = True; zb = z.copy(); zb[across] = 0.90
    >>> rested_on(across, zb, log, z, *K, ground, 0.005, 0.004)
    True
    """
    n, d = plane
    Q = backproject(after, log, fx, fy, cx, cy)
    P = backproject(before, left, fx, fy, cx, cy)
    if len(Q) == 0 or len(P) < min_px:
        return False
    axes = plan_axes(n)
    q, p = Q @ axes.T, P @ axes.T
    hq, hp = Q @ n + d, P @ n + d
    lo = q.min(axis=0) - 2 * cell_m
    shape = tuple((np.ceil((q.max(axis=0) + 2 * cell_m - lo) / cell_m)).astype(int) + 1)
    qi = np.floor((q - lo) / cell_m).astype(int)
    top = np.full(shape, -np.inf, np.float32)
    np.maximum.at(top, (qi[:, 0], qi[:, 1]), hq.astype(np.float32))
    seen = np.isfinite(top).astype(np.uint8)
    k3 = np.ones((3, 3), np.uint8)
    foot = cv2.morphologyEx(seen, cv2.MORPH_CLOSE, k3, iterations=2)
    r = int(round(inside_m / cell_m))
    if r > 0:
        foot = cv2.erode(foot, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1)),
                         borderValue=0)
    top = cv2.dilate(np.where(np.isfinite(top), top, -1e3).astype(np.float32), k3, iterations=2)
    pi = np.floor((p - lo) / cell_m).astype(int)
    inside = (pi[:, 0] >= 0) & (pi[:, 1] >= 0) & (pi[:, 0] < shape[0]) & (pi[:, 1] < shape[1])
    pi, hp = pi[inside], hp[inside]
    over = foot[pi[:, 0], pi[:, 1]] > 0
    higher = hp > top[pi[:, 0], pi[:, 1]] + above_m
    return int(np.count_nonzero(over & higher)) >= min_px
