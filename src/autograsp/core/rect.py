"""Oriented grasp rectangles as arrays.

A rectangle set is a float64 array of shape (N, 5): ``x, y, theta, w, h``.

- ``x, y``: centre in pixels (x right, y down, origin at the top-left pixel's centre).
- ``theta``: angle of the gripper's closing axis, degrees, measured from +x toward +y, wrapped to [-90, 90).
- ``h``: extent along the closing axis (the opening), pixels.
- ``w``: extent along the jaws (a gripper parameter), pixels.

Cornell 4-corner form: corners ``p0..p3`` with p0->p1 along the closing axis (length h) and p1->p2
along the jaws (length w).

How these names map to GG-CNN's, Jacquard's, Cornell's and torchvision's: ``docs/design.md``, glossary.

>>> to_corners([[10, 20, 0, 4, 6]])  # theta 0: the closing axis (h = 6) runs along +x
array([[[ 7., 18.],
        [13., 18.],
        [13., 22.],
        [ 7., 22.]]])
"""

from __future__ import annotations

import numpy as np

COLUMNS = ("x", "y", "theta", "w", "h")


def from_frame(df) -> np.ndarray:
    """The ``x, y, theta, w, h`` columns of a DataFrame as an (N, 5) float64 array (:data:`COLUMNS`).

    Parameters
    ----------
    df : pandas.DataFrame
        Any table with the columns of :data:`COLUMNS` (others are ignored).

    Returns
    -------
    (N, 5) float64 ndarray
        ``x, y, theta, w, h`` (px, px, degrees, px, px), in the table's row order; (0, 5) when empty.

    >>> import pandas as pd
    >>> from_frame(pd.DataFrame(dict(pair_id=["a"], x=[1.0], y=[2.0], theta=[0.0], w=[3.0], h=[4.0])))
    array([[1., 2., 0., 3., 4.]])
    """
    if len(df) == 0:
        return np.zeros((0, 5))
    return df[list(COLUMNS)].to_numpy(dtype=np.float64)


def to_frame(rects, **columns):
    """(N, 5) rectangles -> a DataFrame with the other ``columns`` (scalars or length-N) first, then
    :data:`COLUMNS`.

    Parameters
    ----------
    rects : array_like, (N, 5) or (5,)
        ``x, y, theta, w, h`` (px, degrees); anything :func:`as_rects` accepts.
    **columns : scalar or sequence of length N
        Other columns; a scalar is repeated on every row.

    Returns
    -------
    pandas.DataFrame
        N rows: ``columns`` in the order given, then ``x, y, theta, w, h`` as float64.

    >>> to_frame([[1, 2, 0, 3, 4]], pair_id="a").columns.tolist()
    ['pair_id', 'x', 'y', 'theta', 'w', 'h']
    """
    import pandas as pd

    r = as_rects(rects)
    df = pd.DataFrame({k: (v if np.ndim(v) else [v] * len(r)) for k, v in columns.items()}, index=range(len(r)))
    for i, c in enumerate(COLUMNS):
        df[c] = r[:, i]
    return df


def as_rects(a) -> np.ndarray:
    """Coerce to an (N, 5) float64 array.

    Parameters
    ----------
    a : array_like
        One rectangle (5,), N rectangles (N, 5), or anything with 5 N numbers; empty gives (0, 5).

    Returns
    -------
    (N, 5) float64 ndarray
        A new array unless ``a`` already is one of that dtype.

    >>> as_rects([1, 2, 3, 4, 5])
    array([[1., 2., 3., 4., 5.]])
    >>> as_rects([]).shape
    (0, 5)
    """
    r = np.asarray(a, dtype=np.float64)
    if r.size == 0:
        return np.zeros((0, 5))
    return r.reshape(-1, 5)


def wrap_angle(theta_deg):
    """Wrap angles in degrees to [-90, 90) (a grasp axis is a line, not a direction).

    Parameters
    ----------
    theta_deg : float or array_like
        Angles in degrees, any range.

    Returns
    -------
    float64 ndarray, the shape of ``theta_deg``
        The same axes, in [-90, 90): +90 becomes -90.

    >>> wrap_angle([90.0, -90.0, 135.0, -100.0, 179.5])
    array([-90. , -90. , -45. ,  80. ,  -0.5])
    >>> float(wrap_angle(270.0))
    -90.0
    """
    t = np.mod(np.asarray(theta_deg, dtype=np.float64) + 90.0, 180.0) - 90.0
    # float round-off can give exactly 90.0 for inputs just below -90
    return np.where(t >= 90.0, t - 180.0, t)


def angle_diff(a_deg, b_deg):
    """Smallest difference between two axis angles in degrees, in [0, 90].

    Parameters
    ----------
    a_deg, b_deg : float or array_like
        Axis angles in degrees, any range; broadcast against each other.

    Returns
    -------
    float64 ndarray, the broadcast shape
        The unsigned angle between the two lines, degrees in [0, 90] (89 and -89 differ by 2).

    >>> angle_diff([89.0, 10.0], [-89.0, 100.0])
    array([ 2., 90.])
    """
    d = np.abs(np.mod(np.asarray(a_deg) - np.asarray(b_deg) + 90.0, 180.0) - 90.0)
    return d


def to_corners(rects) -> np.ndarray:
    """(N, 5) rectangles -> (N, 4, 2) corners in the Cornell order.

    Parameters
    ----------
    rects : array_like, (N, 5)
        ``x, y, theta, w, h`` (px, degrees).

    Returns
    -------
    (N, 4, 2) float64 ndarray
        Corners ``p0..p3`` as (x, y) px: p0->p1 along the closing axis (length h), p1->p2 along the jaws
        (length w); with y down the order runs clockwise on screen.

    >>> to_corners([[0, 0, 90, 2, 4]]).round(6)  # theta 90: the closing axis runs down (+y)
    array([[[ 1., -2.],
            [ 1.,  2.],
            [-1.,  2.],
            [-1., -2.]]])
    """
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

    Parameters
    ----------
    corners : array_like, (N, 4, 2) or (4 N, 2)
        Corners ``p0..p3`` (x, y) px, p0->p1 along the closing axis.

    Returns
    -------
    (N, 5) float64 ndarray
        ``x, y, theta, w, h``: centre = mean of the corners, theta from the mean p0->p1 / p3->p2
        direction wrapped to [-90, 90), h = mean length of those two edges, w = mean of the other two.

    >>> r = [[12.5, 30.0, 30.0, 8.0, 20.0]]
    >>> bool(np.allclose(from_corners(to_corners(r)), r))
    True
    >>> from_corners([[7, 18], [13, 18], [13, 22], [7, 22]])
    array([[10., 20.,  0.,  4.,  6.]])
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


# --- Angle classes and axis boxes (Chu et al. 2018) ------------------------------------------------


def angle_class(theta_deg, bins: int) -> np.ndarray:
    """Angle class in ``0..bins-1`` of equal bins over [-90, 90) (class 0 starts at -90 degrees).

    Parameters
    ----------
    theta_deg : float or array_like
        Axis angles in degrees, any range (wrapped first, so +90 falls in class 0).
    bins : int
        Number of classes (``model.angle_bins``); each spans 180 / bins degrees.

    Returns
    -------
    int64 ndarray, the shape of ``theta_deg``
        Class indices in ``0..bins-1`` (the detector labels them ``class + 1``; 0 is its background).

    >>> angle_class([-90.0, -80.1, 0.0, 89.9, 90.0], 18)
    array([ 0,  0,  9, 17,  0])
    """
    t = wrap_angle(theta_deg)
    k = np.floor((t + 90.0) / (180.0 / bins)).astype(np.int64)
    return np.clip(k, 0, bins - 1)


def class_angle(k, bins: int) -> np.ndarray:
    """Centre angle (degrees) of angle class ``k``.

    Parameters
    ----------
    k : int or array_like of int
        Class indices in ``0..bins-1``.
    bins : int
        Number of classes over [-90, 90).

    Returns
    -------
    float64 ndarray, the shape of ``k``
        ``-90 + (k + 0.5) * 180 / bins`` degrees; ``angle_class(class_angle(k, bins), bins) == k``.

    >>> class_angle([0, 9, 17], 18)
    array([-85.,   5.,  85.])
    >>> angle_class(class_angle(np.arange(19), 19), 19).tolist() == list(range(19))
    True
    """
    return -90.0 + (np.asarray(k, dtype=np.float64) + 0.5) * (180.0 / bins)


def to_axis_boxes(rects, bins: int) -> tuple[np.ndarray, np.ndarray]:
    """Rectangles -> (axis-aligned boxes ``x1, y1, x2, y2``, angle classes).

    The box is the rectangle rotated back to theta = 0: its x extent is h (the opening) and its
    y extent is w (the jaws), as in Chu et al.'s formulation. In torchvision's terms the box width is
    our h, its height our w, so an anchor aspect ratio (height / width) is w / h.

    Parameters
    ----------
    rects : array_like, (N, 5)
        ``x, y, theta, w, h`` (px, degrees).
    bins : int
        Number of angle classes (``model.angle_bins``).

    Returns
    -------
    boxes : (N, 4) float64 ndarray
        ``x1, y1, x2, y2`` px (torchvision's box format): ``x -+ h/2``, ``y -+ w/2``.
    classes : (N,) int64 ndarray
        :func:`angle_class` of theta.

    >>> boxes, classes = to_axis_boxes([[50, 40, 30, 10, 20]], 18)
    >>> boxes
    array([[40., 35., 60., 45.]])
    >>> classes
    array([12])
    """
    r = as_rects(rects)
    boxes = np.stack(
        [r[:, 0] - r[:, 4] / 2, r[:, 1] - r[:, 3] / 2, r[:, 0] + r[:, 4] / 2, r[:, 1] + r[:, 3] / 2], axis=1
    )
    return boxes, angle_class(r[:, 2], bins)


def from_axis_boxes(boxes, classes, bins: int) -> np.ndarray:
    """Inverse of :func:`to_axis_boxes` with theta at the class centre.

    Parameters
    ----------
    boxes : array_like, (N, 4)
        ``x1, y1, x2, y2`` px.
    classes : array_like of int, (N,)
        Angle classes in ``0..bins-1`` (the detector's label minus 1).
    bins : int
        Number of angle classes.

    Returns
    -------
    (N, 5) float64 ndarray
        ``x, y, theta, w, h``: centre of the box, theta = :func:`class_angle`, h = x2 - x1, w = y2 - y1.

    >>> from_axis_boxes([[40, 35, 60, 45]], [12], 18)
    array([[50., 40., 35., 10., 20.]])
    """
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    x = (b[:, 0] + b[:, 2]) / 2
    y = (b[:, 1] + b[:, 3]) / 2
    h = b[:, 2] - b[:, 0]
    w = b[:, 3] - b[:, 1]
    return np.stack([x, y, class_angle(classes, bins), w, h], axis=1)


# --- Exact rotated IoU -------------------------------------------------------------------------


def _polygons(r: np.ndarray):
    import shapely

    return shapely.polygons(to_corners(r))


def rotated_iou(a, b) -> float:
    """Exact IoU of two rotated rectangles (float64 polygon intersection with shapely/GEOS).

    Parameters
    ----------
    a, b : array_like, (5,)
        One rectangle each, ``x, y, theta, w, h`` (px, degrees).

    Returns
    -------
    float
        Intersection area over union area, in [0, 1]; 0 when either has w or h <= 0.

    >>> round(rotated_iou([0, 0, 0, 2, 2], [1, 0, 0, 2, 2]), 6)
    0.333333
    >>> round(rotated_iou([0, 0, 0, 2, 2], [0, 0, 90, 2, 2]), 12)
    1.0
    """
    return float(iou_matrix([a], [b])[0, 0])


def iou_matrix(a, b) -> np.ndarray:
    """(len(a), len(b)) matrix of exact rotated IoUs (shapely, float64), skipping pairs whose centres are
    too far apart to overlap. Rectangles with w or h <= 0 have IoU 0 with everything.

    Parameters
    ----------
    a : array_like, (N, 5)
    b : array_like, (M, 5)
        Rectangles ``x, y, theta, w, h`` (px, degrees).

    Returns
    -------
    (N, M) float64 ndarray
        :func:`rotated_iou` of every pair, in [0, 1].

    >>> iou_matrix([[0, 0, 0, 10, 10]], [[5, 0, 0, 10, 10], [100, 0, 0, 10, 10]]).round(3)
    array([[0.333, 0.   ]])
    """
    import shapely

    a = as_rects(a)
    b = as_rects(b)
    out = np.zeros((len(a), len(b)))
    if len(a) == 0 or len(b) == 0:
        return out
    ra = np.hypot(a[:, 3], a[:, 4]) / 2
    rb = np.hypot(b[:, 3], b[:, 4]) / 2
    d = np.hypot(a[:, None, 0] - b[None, :, 0], a[:, None, 1] - b[None, :, 1])
    ok_a = (a[:, 3] > 0) & (a[:, 4] > 0)
    ok_b = (b[:, 3] > 0) & (b[:, 4] > 0)
    near = (d < (ra[:, None] + rb[None, :])) & ok_a[:, None] & ok_b[None, :]
    i, j = np.nonzero(near)
    if len(i) == 0:
        return out
    pa, pb = _polygons(a), _polygons(b)
    inter = shapely.area(shapely.intersection(pa[i], pb[j]))
    area_a, area_b = a[:, 3] * a[:, 4], b[:, 3] * b[:, 4]
    union = area_a[i] + area_b[j] - inter
    out[i, j] = np.where(union > 0, inter / np.maximum(union, 1e-300), 0.0)
    return out


def rect_matches(pred, ref, iou_thresh: float = 0.25, angle_thresh_deg: float = 30.0) -> np.ndarray:
    """For each predicted rectangle, whether some reference rectangle matches it
    (rotated IoU > ``iou_thresh`` and axis angle difference < ``angle_thresh_deg``).

    Parameters
    ----------
    pred : array_like, (N, 5)
    ref : array_like, (M, 5)
        Rectangles ``x, y, theta, w, h`` (px, degrees).
    iou_thresh : float
        Exclusive IoU bound (``evaluate.rect_iou``).
    angle_thresh_deg : float
        Exclusive bound on :func:`angle_diff`, degrees (``evaluate.rect_angle_deg``).

    Returns
    -------
    (N,) bool ndarray
        The rectangle metric of the field per prediction; all False when ``ref`` is empty.

    >>> rect_matches([[0, 0, 89, 10, 20], [0, 0, 0, 10, 20]], [[0, 0, -89, 10, 20]])  # 89 vs -89: 2 degrees
    array([ True, False])
    """
    p = as_rects(pred)
    r = as_rects(ref)
    if len(p) == 0 or len(r) == 0:
        return np.zeros(len(p), dtype=bool)
    iou = iou_matrix(p, r)
    ang = angle_diff(p[:, None, 2], r[None, :, 2])
    return ((iou > iou_thresh) & (ang < angle_thresh_deg)).any(axis=1)


def normal_angle(axis_angle_deg):
    """Angle (degrees, [-90, 90)) of the normal to a line at ``axis_angle_deg``.

    Parameters
    ----------
    axis_angle_deg : float or array_like
        Line angles in degrees, any range.

    Returns
    -------
    float64 ndarray, the shape of the input
        ``wrap_angle(axis_angle_deg + 90)``.

    >>> normal_angle([0.0, 45.0, -30.0])
    array([-90., -45.,  60.])
    """
    return wrap_angle(np.asarray(axis_angle_deg) + 90.0)


__all__ = [
    "COLUMNS",
    "from_frame",
    "to_frame",
    "as_rects",
    "wrap_angle",
    "angle_diff",
    "to_corners",
    "from_corners",
    "angle_class",
    "class_angle",
    "to_axis_boxes",
    "from_axis_boxes",
    "rotated_iou",
    "iou_matrix",
    "rect_matches",
    "normal_angle",
    "rotated_nms",
    "select_candidates",
]


def rotated_nms(rects, scores, iou_thresh: float = 0.3) -> np.ndarray:
    """Indices kept by greedy non-maximum suppression with exact rotated IoU, highest score first.

    Parameters
    ----------
    rects : array_like, (N, 5)
        ``x, y, theta, w, h`` (px, degrees).
    scores : array_like, (N,)
        Higher is better; ties keep the earlier row.
    iou_thresh : float
        A rectangle whose IoU with a kept one exceeds this is suppressed (``inference.nms_iou``).

    Returns
    -------
    (K,) int64 ndarray
        Row indices kept, best score first.

    >>> rotated_nms([[0, 0, 0, 10, 20], [1, 0, 0, 10, 20], [50, 0, 0, 10, 20]], [0.5, 0.9, 0.1])
    array([1, 2])
    """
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


def select_candidates(rects, scores, score_threshold: float, nms_iou: float, top_k: int) -> np.ndarray:
    """Indices of the detections kept: score >= ``score_threshold``, rotated NMS at ``nms_iou``, the best ``top_k``.

    The one selection rule of ``Detector.predict``, evaluate and the trials (``inference.score_threshold``,
    ``inference.nms_iou``, ``inference.top_k`` or the trials' own). Returns (K,) int64 row indices into
    ``rects``, best score first.

    >>> select_candidates([[0, 0, 0, 10, 20], [1, 0, 0, 10, 20], [50, 0, 0, 10, 20]], [0.5, 0.9, 0.1], 0.3, 0.3, 10)
    array([1])
    """
    scores = np.asarray(scores, float)
    idx = np.nonzero(scores >= score_threshold)[0]
    if len(idx) == 0:
        return idx.astype(np.int64)
    keep = rotated_nms(as_rects(rects)[idx], scores[idx], nms_iou)
    return idx[keep][:top_k].astype(np.int64)
