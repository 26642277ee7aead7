"""The grasp policies of the trials: what a policy sees of a scene (``View``) and the rectangle it
picks: the detector's top-1 candidate, the oracle (the frame's manual label) and the naive highest-point
baseline. Pure functions of the view: no physics here (:mod:`autograsp.trials.execution` runs them)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import cv2
import numpy as np

from autograsp.core import rect as R
from autograsp.config import TrialsParams
from autograsp.io.camera import Camera


POLICIES = ("detector", "oracle", "naive")


@dataclass(frozen=True)
class View:
    """What a policy sees of one scene.

    Attributes
    ----------
    rgb : ndarray (H, W, 3) uint8
    depth_m : ndarray (H, W) float32
        Depth in metres, 0 = no reading.
    camera : Camera
        Intrinsics of ``rgb``.
    T_world_camera : ndarray (4, 4)
        Camera pose in the world (OpenCV camera frame).
    manual : ndarray (M, 5)
        Manual label rectangles of the frame (px); (0, 5) where there are none (re-rendered scenes).
    """

    rgb: np.ndarray
    depth_m: np.ndarray
    camera: Camera
    T_world_camera: np.ndarray
    manual: np.ndarray


#: a policy: View -> (rectangle (5,) in px or None, score or NaN)
Policy = Callable[[View], tuple[np.ndarray | None, float]]


def oracle_grasp(manual: np.ndarray) -> np.ndarray | None:
    """The truth's grasp: of a frame's manual rectangles (M, 5) the middle one (M // 2), None when M = 0.

    The simulated expert labels the log taken next with rectangles spread along its visible axis
    (``sim.record.manual_rects``), so the middle one is the grasp nearest the log's middle.

    >>> oracle_grasp(np.array([[1., 1, 0, 2, 3], [5., 5, 0, 2, 3], [9., 9, 0, 2, 3]]))[:2]
    array([5., 5.])
    """
    m = R.as_rects(manual)
    return m[len(m) // 2].copy() if len(m) else None


def height_map(depth_m: np.ndarray, camera: Camera, T_world_camera: np.ndarray) -> np.ndarray:
    """World height (z, m) of every pixel's 3-D point, -inf where there is no reading.

    Parameters
    ----------
    depth_m : ndarray (H, W) float
        Depth in metres, 0 = no reading.
    camera : Camera
        Intrinsics (px).
    T_world_camera : ndarray (4, 4)
        Camera pose in the world.

    Returns
    -------
    ndarray (H, W) float64
    """
    d = np.asarray(depth_m, np.float64)
    H, W = d.shape
    v, u = np.mgrid[0:H, 0:W]
    P = camera.backproject(u, v, d)
    T = np.asarray(T_world_camera, float)
    z = P @ T[2, :3] + T[2, 3]
    return np.where(d > 0, z, -np.inf)


def naive_grasp(
    depth_m: np.ndarray,
    camera: Camera,
    T_world_camera: np.ndarray,
    opening_m: float,
    jaw_m: float,
    window_px: int,
    band_m: float,
) -> np.ndarray | None:
    """The naive baseline's rectangle: at the highest point, closing across the high region's long axis.

    Parameters
    ----------
    depth_m : ndarray (H, W) float
        Depth in metres (0 = no reading); a 5x5 median filter removes single flying pixels first.
    camera : Camera
    T_world_camera : ndarray (4, 4)
    opening_m : float
        Opening (m), converted to pixels at the point's depth: ``h = opening_m * fx / z``.
    jaw_m : float
        Jaw extent (m): ``w = jaw_m * fx / z``.
    window_px : int
        Radius (px) of the neighbourhood of the highest point that is searched for its region.
    band_m : float
        The region: the connected pixels of the neighbourhood within ``band_m`` below the highest point.

    Returns
    -------
    ndarray (5,) or None
        ``x, y, theta, w, h`` (px, deg); theta is normal to the principal direction of the region (the
        log's axis, where the region is a strip along a log's top). None without any depth reading.
    """
    d = cv2.medianBlur(np.asarray(depth_m, np.float32), 5)
    hm = height_map(d, camera, T_world_camera)
    if not np.isfinite(hm).any():
        return None
    iy, ix = np.unravel_index(int(np.argmax(hm)), hm.shape)
    H, W = hm.shape
    y0, y1, x0, x1 = (
        max(iy - window_px, 0),
        min(iy + window_px + 1, H),
        max(ix - window_px, 0),
        min(ix + window_px + 1, W),
    )
    sub = hm[y0:y1, x0:x1]
    yy, xx = np.mgrid[y0:y1, x0:x1]
    near = (sub >= hm[iy, ix] - band_m) & ((yy - iy) ** 2 + (xx - ix) ** 2 <= window_px**2)
    _, lab = cv2.connectedComponents(near.astype(np.uint8), connectivity=8)
    region = lab == lab[iy - y0, ix - x0]
    xs, ys = xx[region].astype(float), yy[region].astype(float)
    axis_deg = 0.0
    if len(xs) >= 3:
        evals, evecs = np.linalg.eigh(np.cov(np.stack([xs, ys])))
        vx, vy = evecs[:, int(np.argmax(evals))]
        axis_deg = float(np.rad2deg(np.arctan2(vy, vx)))
    z = float(d[iy, ix])
    f = camera.fx / z
    return np.array([float(ix), float(iy), float(R.normal_angle(axis_deg)), jaw_m * f, opening_m * f])


BLOB_MIN_HEIGHT_M = 0.01
"""m: a pixel stands on the support when it lies at least this far above the fitted plane (1 cm: above a
structured-light or stereo sensor's noise at 0.5-1 m, below the thinnest object the simulation draws)."""

BLOB_MIN_AREA_M2 = 4e-4
"""m²: a blob of at least 2 x 2 cm seen from above (smaller: noise, a flying-pixel seam, a marker's cap)."""


def blob_grasps(
    depth_m: np.ndarray, camera: Camera, jaw_m: float, open_margin: float = 0.3, top_k: int = 10
) -> np.ndarray:
    """A detector-free baseline: one grasp across the shorter extent of each blob standing on the support.

    The support is the plane fitted to the frame (:func:`autograsp.scene.height.height_map`) and its footprint
    (:func:`autograsp.scene.workspace.footprint_of_height`: a table top, a bin's floor); a blob is a connected region
    of the footprint at least :data:`BLOB_MIN_HEIGHT_M` above the plane, of at least :data:`BLOB_MIN_AREA_M2` at
    its median depth, not cut by the frame's border. Its grasp: the centre of its minimum-area rectangle, closing along the rectangle's shorter side,
    opening ``h`` = that side x (1 + ``open_margin``), jaw extent ``w`` = ``jaw_m`` at the blob's depth. What a
    trained detector adds on real frames is measured against this (``bench/realframes.py``).

    Parameters
    ----------
    depth_m : (H, W) float
        Depth in metres, 0 or NaN = no reading.
    camera : Camera
        Its intrinsics (px).
    jaw_m : float
        Jaw extent, m.

    Returns
    -------
    (N, 5) float ndarray, N <= ``top_k``
        ``x, y, theta, w, h`` (px, deg), the tallest blobs first; empty without a support plane or a blob.
    """
    from autograsp.scene.height import height_map as support_heights
    from autograsp.scene.workspace import footprint_of_height

    d = np.nan_to_num(np.asarray(depth_m, np.float32), nan=0.0)
    h = support_heights(d, camera.fx, camera.fy, camera.cx, camera.cy)
    if h is None:
        return np.zeros((0, 5))
    fg = (np.nan_to_num(h, nan=0.0) >= BLOB_MIN_HEIGHT_M) & footprint_of_height(h)
    fg = cv2.morphologyEx(fg.astype(np.uint8), cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
    n, labels = cv2.connectedComponents(fg, connectivity=8)
    found = []
    for k in range(1, n):
        ys, xs = np.nonzero(labels == k)
        z = float(np.median(d[ys, xs][d[ys, xs] > 0])) if np.any(d[ys, xs] > 0) else 0.0
        if z <= 0 or len(xs) * (z / camera.fx) * (z / camera.fy) < BLOB_MIN_AREA_M2:
            continue
        if xs.min() == 0 or ys.min() == 0 or xs.max() == fg.shape[1] - 1 or ys.max() == fg.shape[0] - 1:
            continue  # cut by the frame: its extent is not seen
        (cx, cy), (a, b), ang = cv2.minAreaRect(np.stack([xs, ys], 1).astype(np.float32))
        axis = ang if a <= b else ang + 90.0  # OpenCV: side ``a`` runs along ``ang``; close along the shorter
        found.append(
            (
                float(np.nanmax(h[ys, xs])),
                [cx, cy, float(R.wrap_angle(axis)), jaw_m * camera.fx / z, min(a, b) * (1 + open_margin)],
            )
        )
    found.sort(key=lambda t: -t[0])
    return np.array([g for _, g in found[:top_k]], float).reshape(-1, 5)


def detector_policy(detector, score_threshold: float) -> Policy:
    """The detector's top-1 candidate at or above ``score_threshold`` (``Detector.predict`` with ``top_k=1``),
    run with the detector's own settings (``detector.settings``: over the whole frame at the trained metric
    scale with view ``frame``, the rendered camera's intrinsics giving the scale, or its centre square with
    ``centre``; the ridge scan, workspace, view scales and lead as :meth:`Detector.predict`'s); (None, NaN)
    without one."""
    frame = detector.settings.view == "frame"

    def policy(view: View):
        cam = view.camera if frame else None
        dets = detector.predict(
            view.rgb, view.depth_m, cam, score_threshold=score_threshold, top_k=1, workspace=None if frame else "frame"
        )
        if not dets:
            return None, float("nan")
        g = dets[0]
        return np.array([g[c] for c in R.COLUMNS], float), float(g["score"])

    return policy


def make_policies(names, tp: TrialsParams, detector=None) -> dict[str, Policy]:
    """The named policies. ``detector`` (a ``model.predict.Detector``) is needed for ``"detector"``."""
    g = tp.gripper
    out: dict[str, Policy] = {}
    for name in names:
        if name == "detector":
            if detector is None:
                raise ValueError("policy 'detector' needs a detector")
            out[name] = detector_policy(detector, tp.score_threshold)
        elif name == "oracle":
            out[name] = lambda v: (oracle_grasp(v.manual), float("nan"))
        elif name == "naive":
            out[name] = lambda v: (
                naive_grasp(
                    v.depth_m,
                    v.camera,
                    v.T_world_camera,
                    tp.naive_open_frac * g.max_opening_m,
                    g.finger_width_m,
                    tp.naive_window_px,
                    tp.naive_band_m,
                ),
                float("nan"),
            )
        else:
            raise ValueError(f"unknown policy {name!r} (known: {', '.join(POLICIES)})")
    return out


__all__ = [
    "POLICIES",
    "View",
    "Policy",
    "oracle_grasp",
    "height_map",
    "naive_grasp",
    "blob_grasps",
    "detector_policy",
    "make_policies",
]
