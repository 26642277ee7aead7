"""Objective validity of a grasp candidate against simulation truth (docs/design.md section 5).

A candidate is valid when its centre lies on a log that no other log rests on, its closing axis is
within ``max_angle_deg`` of the log's normal in the image, and its opening h is between ``min_open``
and ``max_open`` times the log's apparent diameter at that point. The same function scores the auto
labels (qa) and the detector's candidates (evaluate), with the one ``validity`` params block.

Objects of any other shape (``kind`` in the truth table: boxes, cylinders, bowls; ``sim.objects: mixed``)
are judged by the same three bounds through their truth geometry (:func:`autograsp.judge.shapes.grasp_geometry`):
the width between the jaws' two contacts (any shape) in place of the diameter, the angle between the
closing axis and each contact's normal (antipodal) in place of the angle to the log's normal, and one rule
more, ``blocked``: another part of the same object inside the open jaws (a bowl taken in its hollow).
For a log the geometry gives the log rule's numbers (``tests/test_shapes.py`` compares them), and logs keep
the log rule, so verdicts on log piles are those of before.

The truth it reads (a frame's instance ids and its rows of ``truth/objects.parquet``) is loaded by
:mod:`autograsp.io.truth`; this module only computes.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from autograsp.core import rect as R
from autograsp.judge.shapes import grasp_geometry, pose_in_camera, shape_of

RULES = ("off_log", "log_covered", "angle", "too_small", "too_big")
#: the rule only a non-log object can break (reported only where the truth has such objects)
SHAPE_RULES = RULES + ("blocked",)


def rules_of(fail) -> tuple[str, ...]:
    """The failure names to report for a column of ``fail`` values: :data:`RULES`, and ``blocked`` too
    where some candidate broke it (a mixed pile), so that a log pile's reports keep their keys."""
    return SHAPE_RULES if "blocked" in set(fail) else RULES


def apparent_diameter_px(log: pd.Series, x: float, y: float, fx: float) -> float:
    """Apparent diameter (px) of a log at image point (x, y): radius and depth interpolated along the
    projected axis at the point's position on it.

    Parameters
    ----------
    log : pandas.Series
        One row of ``truth/objects.parquet``: ``u0_px, v0_px, u1_px, v1_px`` (projected axis end points,
        px), ``z0_cam_m, z1_cam_m`` (their camera depths, m), ``radius0_m, radius1_m`` (end radii, m).
    x, y : float
        The image point, px; projected onto the axis and clamped to its ends.
    fx : float
        Focal length, px.

    Returns
    -------
    float
        ``2 r fx / z`` px, with r and z linearly interpolated at the point's position along the axis.
    """
    p0 = np.array([log["u0_px"], log["v0_px"]])
    p1 = np.array([log["u1_px"], log["v1_px"]])
    d = p1 - p0
    t = float(np.clip(((np.array([x, y]) - p0) @ d) / max(d @ d, 1e-9), 0, 1))
    z = log["z0_cam_m"] + t * (log["z1_cam_m"] - log["z0_cam_m"])
    r = log["radius0_m"] + t * (log["radius1_m"] - log["radius0_m"])
    return float(2 * r * fx / z)


def grasp_validity(
    rects,
    seg: np.ndarray,
    objects: pd.DataFrame,
    fx: float,
    max_angle_deg: float,
    min_open: float,
    max_open: float,
    camera=None,
) -> pd.DataFrame:
    """Objective validity of each rectangle against simulation truth.

    Parameters
    ----------
    rects : array_like, (N, 5)
        ``x, y, theta, w, h`` (px, degrees), in the frame's own pixels.
    seg : (H, W) uint16 ndarray
        Instance ids of the frame, 0 = ground (``truth/seg/NNNN.png``).
    objects : pandas.DataFrame
        That frame's rows of ``truth/objects.parquet`` (``log_id``, ``free``, ``axis_angle_deg`` and the
        columns :func:`apparent_diameter_px` reads).
    fx : float
        Focal length, px.
    max_angle_deg : float
        Largest angle (degrees) between the closing axis and the log's normal (``validity.max_angle_deg``).
    min_open, max_open : float
        Bounds of h / apparent diameter (``validity.min_open``, ``validity.max_open``), inclusive.
    camera : ((fx, fy, cx, cy), T_world_camera), optional
        The frame's intrinsics (px) and 4x4 pose (m); needed only when a candidate lies on an object
        whose ``kind`` is not ``log`` (judged by :func:`autograsp.judge.shapes.grasp_geometry`).

    Returns
    -------
    pandas.DataFrame
        N rows in the order of ``rects``: ``log_id`` (int, the log under the rounded centre, 0 = none),
        ``angle_err_deg`` (float, degrees in [0, 90], NaN off a log), ``open_ratio`` (float, h over the
        apparent diameter, NaN off a log), ``fail`` (str, the first rule of :data:`RULES` broken, '' when
        valid), ``valid`` (bool).

    Examples
    --------
    A horizontal free log 10 px across (r = 1 cm at 0.5 m, fx = 250 px): a vertical closing axis with
    h = 12 px is valid; along the log it breaks ``angle``; h = 25 px is ``too_big``; off the log, ``off_log``.

    >>> seg = np.zeros((40, 60), np.uint16); seg[15:25, 5:55] = 1
    >>> log = dict(log_id=1, free=True, axis_angle_deg=0.0, u0_px=5.0, v0_px=20.0, u1_px=55.0, v1_px=20.0,
    ...            z0_cam_m=0.5, z1_cam_m=0.5, radius0_m=0.01, radius1_m=0.01)
    >>> rects = [[30, 20, 90, 5, 12], [30, 20, 0, 5, 12], [30, 20, 90, 5, 25], [2, 2, 90, 5, 12]]
    >>> v = grasp_validity(rects, seg, pd.DataFrame([log]), 250.0, 20.0, 0.9, 1.8)
    >>> v[["log_id", "open_ratio", "fail", "valid"]]
       log_id  open_ratio     fail  valid
    0       1         1.2            True
    1       1         1.2    angle  False
    2       1         2.5  too_big  False
    3       0         NaN  off_log  False
    """
    r = R.as_rects(rects)
    by_id = objects.set_index("log_id")
    H, W = seg.shape
    rows = []
    for x, y, theta, w, h in r:
        xi, yi = int(round(x)), int(round(y))
        lid = int(seg[yi, xi]) if 0 <= xi < W and 0 <= yi < H else 0
        out = dict(log_id=lid, angle_err_deg=np.nan, open_ratio=np.nan, fail="")
        if lid == 0 or lid not in by_id.index:
            out["fail"] = "off_log"
        else:
            log = by_id.loc[lid]
            blocked = False
            if str(log.get("kind", "log")) == "log":
                out["angle_err_deg"] = float(R.angle_diff(theta, R.normal_angle(log["axis_angle_deg"])))
                out["open_ratio"] = float(h / apparent_diameter_px(log, x, y, fx))
            else:
                if camera is None:
                    raise ValueError(f"object {lid} is a {log['kind']}: its validity needs the frame's camera")
                g = grasp_geometry(shape_of(log), *pose_in_camera(log, camera[1]), camera[0], x, y, theta, h)
                out["angle_err_deg"] = g.angle_err_deg
                out["open_ratio"] = float(h / g.width_px) if g.width_px > 0 else np.nan
                blocked = g.blocked or not np.isfinite(out["open_ratio"])
            if not bool(log["free"]):
                out["fail"] = "log_covered"
            elif blocked:
                out["fail"] = "blocked"
            elif out["angle_err_deg"] > max_angle_deg:
                out["fail"] = "angle"
            elif out["open_ratio"] < min_open:
                out["fail"] = "too_small"
            elif out["open_ratio"] > max_open:
                out["fail"] = "too_big"
        out["valid"] = out["fail"] == ""
        rows.append(out)
    return pd.DataFrame(rows, columns=["log_id", "angle_err_deg", "open_ratio", "fail", "valid"])


def validity_of(rects, seg: np.ndarray, objects: pd.DataFrame, fx: float, p, camera=None) -> pd.DataFrame:
    """:func:`grasp_validity` with the ``validity`` params ``p`` (:class:`autograsp.config.ValidityParams`).

    Parameters
    ----------
    rects, seg, objects, fx, camera
        As in :func:`grasp_validity`.
    p : autograsp.config.ValidityParams
        ``max_angle_deg``, ``min_open``, ``max_open``.

    Returns
    -------
    pandas.DataFrame
        As :func:`grasp_validity`.
    """
    return grasp_validity(rects, seg, objects, fx, p.max_angle_deg, p.min_open, p.max_open, camera)
