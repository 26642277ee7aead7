"""A grasp rectangle in pixels to a grasp in metres, in the camera frame (no torch: the trials and the CLI use it
without the detector)."""

from __future__ import annotations

import numpy as np

from autograsp.io.camera import Camera


def grasp_3d(g: np.ndarray, depth_m: np.ndarray, cam: Camera, win: int = 3) -> dict | None:
    """3-D centre (m, camera frame: x right, y down, z forward), unit closing axis and opening (m) of a grasp
    (x, y, theta, w, h in source pixels), from the median valid depth around its centre. None without a
    reading or with a zero opening (h = 0)."""
    x, y, theta, w, h = g
    H, W = depth_m.shape
    xi, yi = int(round(x)), int(round(y))
    patch = depth_m[max(yi - win, 0) : yi + win + 1, max(xi - win, 0) : xi + win + 1]
    v = patch[patch > 0]
    if len(v) == 0:
        return None
    z = float(np.median(v))
    t = np.deg2rad(theta)
    a = np.array([np.cos(t), np.sin(t)]) * h / 2
    p0, p1 = cam.backproject(x - a[0], y - a[1], z), cam.backproject(x + a[0], y + a[1], z)
    axis = p1 - p0
    opening = float(np.linalg.norm(axis))
    if not opening > 0:  # a zero opening has no closing axis (a pixel-wise detector may predict h = 0)
        return None
    return {"center_m": cam.backproject(x, y, z).tolist(), "axis": (axis / opening).tolist(), "opening_m": opening}
