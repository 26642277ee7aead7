"""Where a robot looks for grasps in a frame: the support's footprint (a bin's floor, a table top).

At robot time a grasp whose centre lies on a bin's wall or rim, or on what stands around the bin, is never the
one to take. The frame says where its support is: the readings on its dominant plane (:func:`autograsp.scene.plane.
fit_plane`, the same RANSAC plane as the height channel). The footprint is the filled convex hull of the
largest connected region of those readings, plus every other region at least ``keep_share`` as large (a floor
that a long object cuts in two). Everything lying on the support lies inside it; a wall, a rim and the floor
of a neighbouring bin at another height do not.

Conventions: depth (H, W) float, metres, 0 or NaN = no reading; masks (H, W) bool; pixels x right, y down.
"""

from __future__ import annotations

import cv2
import numpy as np

from autograsp.scene.height import height_map

#: a reading within this distance of the fitted plane is on the support, m (``plane.fit_plane``'s inliers)
INLIER_M = 0.006
#: a region of support readings joins the footprint when at least this share of the largest one
KEEP_SHARE = 0.25


def support_footprint(
    depth_m: np.ndarray,
    fx: float,
    fy: float,
    cx: float,
    cy: float,
    inlier_m: float = INLIER_M,
    keep_share: float = KEEP_SHARE,
) -> np.ndarray | None:
    """The support's footprint in the image.

    Parameters
    ----------
    depth_m : (H, W) float ndarray
        Depth, metres (0 or NaN = no reading).
    fx, fy, cx, cy : float
        Pinhole intrinsics of the depth image, px.
    inlier_m : float
        A reading within this height of the fitted support plane is on the support, m.
    keep_share : float
        Connected regions (8-connected) of support readings at least this share of the largest region's area
        are part of the support; the footprint is their filled convex hull.

    Returns
    -------
    (H, W) bool ndarray, True over the footprint; None where no plane can be fitted (fewer than 100 readings).

    A floor 1 m below a camera looking straight down, with a 5 cm block on it and a 10 cm wall around it:
    the block is inside the footprint, the wall is not.

    >>> z = np.full((120, 160), 0.9, np.float32); z[10:110, 10:150] = 1.0; z[50:70, 60:90] = 0.95
    >>> fp = support_footprint(z, 100.0, 100.0, 80.0, 60.0)
    >>> bool(fp[60, 75]), bool(fp[5, 5]), bool(fp[12, 12])
    (True, False, True)
    """
    return footprint_of_height(height_map(depth_m, fx, fy, cx, cy), inlier_m, keep_share)


def footprint_of_height(
    h: np.ndarray | None, inlier_m: float = INLIER_M, keep_share: float = KEEP_SHARE
) -> np.ndarray | None:
    """:func:`support_footprint` of a height map already computed (:func:`autograsp.scene.height.height_map`'s result,
    m, NaN = no reading; None = no plane: returns None), so that a caller that needs the heights too fits the
    plane once.

    >>> h = np.zeros((20, 30), np.float32); h[:, :5] = 0.1; h[8:12, 12:18] = 0.04
    >>> fp = footprint_of_height(h); bool(fp[10, 15]), bool(fp[10, 2]), footprint_of_height(None) is None
    (True, False, True)
    """
    if h is None:
        return None
    on = (np.abs(np.nan_to_num(h, nan=np.inf)) < inlier_m).astype(np.uint8)
    n, lab, stats, _ = cv2.connectedComponentsWithStats(on, connectivity=8)
    if n < 2:
        return np.zeros(on.shape, bool)
    area = stats[1:, cv2.CC_STAT_AREA]
    keep = 1 + np.flatnonzero(area >= keep_share * area.max())
    pts = cv2.findNonZero(np.isin(lab, keep).astype(np.uint8))
    out = np.zeros(on.shape, np.uint8)
    cv2.fillConvexPoly(out, cv2.convexHull(pts), 1)
    return out > 0


def inside(footprint: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """Whether each point (N, 2) of pixel coordinates (x, y) lies on the footprint; a point outside the image
    is outside.

    >>> fp = np.zeros((4, 6), bool); fp[1:3, 2:5] = True
    >>> inside(fp, np.array([[3.2, 1.6], [0.0, 0.0], [9.0, 1.0]])).tolist()
    [True, False, False]
    """
    xy = np.round(np.asarray(xy, float).reshape(-1, 2)).astype(np.int64)
    H, W = footprint.shape
    ok = (xy[:, 0] >= 0) & (xy[:, 0] < W) & (xy[:, 1] >= 0) & (xy[:, 1] < H)
    out = np.zeros(len(xy), bool)
    out[ok] = footprint[xy[ok, 1], xy[ok, 0]]
    return out
