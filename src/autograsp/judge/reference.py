"""Reference rectangles from the simulation truth that need the camera: an upright round object (a standing
cylinder, a bowl or cup) is taken from above by its top, as the simulated person labels it (``sim/record.py
manual_rects``) and as ``evaluate`` scores a candidate against every free object (``match_free``).

Pure numpy: the camera enters as a projection function (:func:`projector` from a frame's intrinsics and
pose, or ``SimCamera.project``), so the evaluation needs no simulator."""

from __future__ import annotations

import numpy as np

from autograsp.core import rect as R


def projector(intr, T_world_camera):
    """World points (N, 3) m -> (pixels (N, 2), camera-frame depth z (N,) m) for intrinsics ``(fx, fy, cx,
    cy)`` px and the 4x4 ``T_world_camera`` (OpenCV camera axes: x right, y down, z forward), as
    ``SimCamera.project``."""
    fx, fy, cx, cy = (float(v) for v in intr)
    T = np.asarray(T_world_camera, float)
    Rm, t = T[:3, :3], T[:3, 3]

    def project(pts_world):
        pc = (np.asarray(pts_world, float).reshape(-1, 3) - t) @ Rm
        z = pc[:, 2]
        return np.stack([fx * pc[:, 0] / z + cx, fy * pc[:, 1] / z + cy], axis=1), z

    return project


def upright_round(row) -> bool:
    """Whether an object is taken from above by its top: a bowl or cup, or a standing cylinder (axis within
    about 45 degrees of the vertical)."""
    get = row.get if hasattr(row, "get") else (lambda k, d=None: getattr(row, k, d))
    kind = str(get("kind", "log"))
    return kind == "bowl" or (kind == "cylinder" and abs(float(get("axis_z"))) > 0.7)


def top_rects(row, ids: np.ndarray, project, fx: float, n: int, jaw_width_m: float, open_factor: float) -> np.ndarray:
    """Reference rectangles of an upright round object from the truth row: a standing cylinder across its
    top's centre at ``n`` closing angles (opening = its diameter), a bowl or cup by its rim at ``n`` points
    around it (closing axis radial, opening = the wall), each x ``open_factor``; only where ``ids`` shows the
    object at the centre.

    Parameters
    ----------
    row : mapping
        The object's truth row (objects.parquet: pose, axis, ``kind``, radii, ``shape_length_m``, ``wall_m``).
    ids : (H, W) int
        The frame's truth instance ids.
    project : callable
        World points (N, 3) m -> (pixels (N, 2), camera depth z (N,) m): :func:`projector`, or a
        ``SimCamera.project``.
    fx : float
        Focal length, px.
    n : int
        Rectangles per object.
    jaw_width_m, open_factor : float
        Jaw extent (m) and opening / true width.

    Returns
    -------
    (K, 5) float64 ``x, y, theta, w, h`` (px, degrees), K <= n.
    """
    axis = np.array([row["axis_x"], row["axis_y"], row["axis_z"]], float)
    if axis[2] < 0:
        axis = -axis
    length = float(row.get("shape_length_m", row["length_m"]))
    r_top = float(max(row["radius0_m"], row["radius1_m"])) if row.get("kind") == "bowl" else float(row["radius1_m"])
    centre = np.array([row["x_m"], row["y_m"], row["z_m"]], float) + axis * length / 2
    e1 = np.cross(axis, [0.0, 1.0, 0.0] if abs(axis[0]) > 0.9 else [1.0, 0.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(axis, e1)
    lid = int(row["log_id"])
    H, W = ids.shape
    out = []
    for k in range(n):
        a = 2 * np.pi * (k + 0.5) / n
        radial = np.cos(a) * e1 + np.sin(a) * e2
        if row.get("kind") == "bowl":
            wall = float(row["wall_m"])
            pts = np.stack(
                [centre + radial * (r_top - wall / 2), centre + radial * (r_top - wall), centre + radial * r_top]
            )
            (uv, z) = project(pts)
            d = uv[2] - uv[1]
            theta = float(R.wrap_angle(np.rad2deg(np.arctan2(d[1], d[0]))))
            width_px = wall * fx / z[0]
        else:
            (uv, z) = project(centre[None])
            theta = float(R.wrap_angle(180.0 * k / n))
            width_px = 2 * r_top * fx / z[0]
        u, v = uv[0]
        ui, vi = int(round(u)), int(round(v))
        if not (0 <= ui < W and 0 <= vi < H) or ids[vi, ui] != lid:
            continue
        out.append([u, v, theta, jaw_width_m * fx / z[0], width_px * open_factor])
    return np.asarray(out, float).reshape(-1, 5)
