"""Dense grasp rectangles along a spine (the seed's third step).

Centres lie on the spine, denser near the mask's centre of mass; the closing axis is the spine's
normal; the opening h is the chord across the mask along that normal, plus a margin. A chord that runs
off the image measures only the visible part of the object (``grasps.border``).
"""

from __future__ import annotations

from statistics import NormalDist

import cv2
import numpy as np

from autograsp import rect as R
from autograsp.label.spine import Spine
from autograsp.exact import dot2


def centre_positions(n: int, t_com: float, length: float, spread: float, end_margin: float) -> np.ndarray:
    """Arc-length positions (pixels from the spine start) of n centres: Gaussian quantiles around the
    centre of mass with std ``spread * length``, clipped to keep ``end_margin * length`` free at each end.
    Deterministic: no random draw.

    Parameters
    ----------
    n : int
        Number of centres (``grasps.per_object``).
    t_com : float
        Arc length (px) of the mask's centre of mass projected on the spine; clamped into the free range.
    length : float
        Spine length, px.
    spread : float
        Std of the positions as a share of ``length`` (``grasps.spread``).
    end_margin : float
        Share of ``length`` kept free at each end (``grasps.end_margin``).

    Returns
    -------
    (n,) float64 ndarray
        Positions in px, ascending; empty when ``n <= 0`` or the margins leave nothing.

    >>> centre_positions(5, 30.0, 60.0, 0.2, 0.1).round(2)
    array([14.62, 23.71, 30.  , 36.29, 45.38])
    """
    lo, hi = end_margin * length, (1 - end_margin) * length
    if n <= 0 or hi <= lo:
        return np.zeros(0)
    q = np.array([NormalDist().inv_cdf((i + 0.5) / n) for i in range(n)])
    return np.clip(np.clip(t_com, lo, hi) + spread * length * q, lo, hi)


def chord(mask: np.ndarray, centres: np.ndarray, normal: np.ndarray, step: float = 0.5,
          max_px: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Distances (px) from each centre to the mask boundary along +normal and -normal.

    Parameters
    ----------
    mask : (H, W) ndarray
        Non-zero = the object.
    centres : (N, 2) float ndarray
        (x, y) px.
    normal : (2,) float ndarray
        Unit direction (x, y) to march along.
    step : float
        Sampling step, px; the boundary is placed half a step before the first sample outside.
    max_px : float, optional
        Longest march, px (default: the image diagonal).

    Returns
    -------
    plus, minus : (N,) float64 ndarray
        Distances in px along +normal and -normal.

    >>> mask = np.zeros((40, 80), np.uint8); mask[15:25, 10:70] = 1  # rows 15..24
    >>> chord(mask, np.array([[40.0, 20.0]]), np.array([0.0, 1.0]))
    (array([4.75]), array([5.25]))
    """
    H, W = mask.shape
    if max_px is None:
        max_px = float(np.hypot(H, W))
    s = np.arange(step, max_px, step)
    out = []
    for sign in (1.0, -1.0):
        pts = centres[:, None, :] + sign * s[None, :, None] * normal[None, None, :]
        xi = np.round(pts[..., 0]).astype(np.int64)
        yi = np.round(pts[..., 1]).astype(np.int64)
        inside = (xi >= 0) & (xi < W) & (yi >= 0) & (yi < H)
        val = np.zeros(xi.shape, bool)
        val[inside] = mask[yi[inside], xi[inside]] > 0
        # first sample outside the mask; the boundary lies half a step before it
        first_out = np.where((~val).any(axis=1), np.argmax(~val, axis=1), len(s) - 1)
        out.append(s[first_out] - step / 2)
    return out[0], out[1]


#: stations along the spine's interior whose chords give the robust opening's floor and the border fill
ROBUST_STATIONS = 21

#: a chord end within this of the image's outermost pixel centres (px) ran off the frame
BORDER_PX = 1.5

#: border fill: fewest stations with a whole chord (neither end off the frame) to take the width from
MIN_WHOLE_STATIONS = 3


def reaches_border(centres: np.ndarray, normal: np.ndarray, plus: np.ndarray, minus: np.ndarray, shape,
                   tol: float = BORDER_PX) -> np.ndarray:
    """Which chords end at the image border: the mask goes on beyond the frame, so the chord is the width
    of the visible part only, not of the object.

    Parameters
    ----------
    centres : (N, 2) float ndarray
        (x, y) px.
    normal : (2,) float ndarray
        Unit direction of the chords.
    plus, minus : (N,) float ndarray
        Distances (px) to the mask boundary along +normal and -normal (:func:`chord`).
    shape : tuple
        (H, W) of the image.
    tol : float
        An end within this (px) of the outermost pixel centres (0 and W - 1, 0 and H - 1) is at the border.

    Returns
    -------
    (N,) bool ndarray

    >>> mask = np.zeros((40, 80), np.uint8); mask[30:40, 10:70] = 1  # a bar cut by the bottom edge
    >>> c = np.array([[40.0, 35.0]]); n = np.array([0.0, 1.0])
    >>> reaches_border(c, n, *chord(mask, c, n), mask.shape)
    array([ True])
    """
    plus_cut, minus_cut = _ends_at_border(centres, normal, plus, minus, shape, tol)
    return plus_cut | minus_cut


def _ends_at_border(centres, normal, plus, minus, shape, tol: float = BORDER_PX):
    """(N,) bool each: whether the chord's +normal end and its -normal end lie at the image border."""
    H, W = shape[:2]
    out = []
    for sign, dist in ((1.0, plus), (-1.0, minus)):
        end = centres + sign * np.asarray(dist, float)[:, None] * normal[None, :]
        out.append((end[:, 0] < tol) | (end[:, 0] > W - 1 - tol) | (end[:, 1] < tol) | (end[:, 1] > H - 1 - tol))
    return out[0], out[1]


#: mirror: the nearest reading must lie this far (px) from either end of the visible chord, ...
MIRROR_END_PX = 2.0
#: ... and the readings beyond it, toward the border, this much farther (m): the far side is seen falling away
MIRROR_FALL_M = 0.002


def mirror_chords(depth_m: np.ndarray, centres: np.ndarray, normal: np.ndarray, plus: np.ndarray,
                  minus: np.ndarray, fx: float, tol: float = BORDER_PX) -> tuple[np.ndarray, np.ndarray]:
    """Where a chord runs off the frame at one end: the object's width and middle from its depth, mirrored.

    A roughly round object's cross-section is symmetric about the ray through its axis, so the visible
    chord's reading nearest the camera *by range* (distance along the ray, not z, which an off-centre pixel
    tilts; the vertex of a parabola fitted over a window symmetric about it, :func:`_ridge`) marks the middle; the width is twice its distance from the chord's end inside the frame.
    ``fill`` needs whole chords elsewhere on the spine; this needs only the object's near side in view.

    Parameters
    ----------
    depth_m : (H, W) float ndarray
        Depth of the frame before, metres (0 = no reading).
    centres, normal, plus, minus : as for :func:`reaches_border`
    fx : float
        Focal length, px (the principal point is taken at the image centre).
    tol : float
        As for :func:`reaches_border`.

    Returns
    -------
    width : (N,) float ndarray
        Mirrored width (px), at least the visible chord; NaN where the chord is not cut at exactly one end, or
        its nearest reading lies within ``MIRROR_END_PX`` of an end, or the readings beyond it do not fall
        away by ``MIRROR_FALL_M`` (the middle may lie beyond the frame).
    middle : (N, 2) float ndarray
        The mirrored middle (x, y) px (NaN with the width).

    A log 29 px across (rows -4..24), its axis along x at row 10, its range symmetric about the axis:

    >>> H, W = 60, 80
    >>> v, u = np.mgrid[0:H, 0:W].astype(float)
    >>> ray = np.sqrt(1 + ((u - 39.5) / 600) ** 2 + ((v - 29.5) / 600) ** 2)   # range / z of each pixel
    >>> rng = np.where(np.abs(v - 10) < 15, 1.0 - 0.05 * np.sqrt(np.clip(1 - ((v - 10) / 15) ** 2, 0, 1)), 1.2)
    >>> d = rng / ray
    >>> c = np.array([[40.0, 12.0]]); n = np.array([0.0, 1.0])
    >>> width, middle = mirror_chords(d, c, n, np.array([12.5]), np.array([12.0]), 600.0)
    >>> round(float(width[0]), 1), middle[0].round(1).tolist()   # 24.5 px cut at the top: 29 across, middle row 10
    (29.0, [40.0, 10.0])
    """
    H, W = depth_m.shape[:2]
    cx, cy = (W - 1) / 2, (H - 1) / 2
    n = len(centres)
    width, middle = np.full(n, np.nan), np.full((n, 2), np.nan)
    plus_cut, minus_cut = _ends_at_border(centres, normal, plus, minus, depth_m.shape, tol)
    for i in range(n):
        if plus_cut[i] == minus_cut[i]:  # whole, or cut at both ends
            continue
        ends = [centres[i] + plus[i] * normal, centres[i] - minus[i] * normal]
        inner, outer = (ends[1], ends[0]) if plus_cut[i] else (ends[0], ends[1])
        length = float(np.hypot(*(outer - inner)))
        if length < 2 * MIRROR_END_PX + 2:
            continue
        u = (outer - inner) / length
        t = np.arange(0.5, length, 1.0)  # inside the visible chord, 1 px apart
        pts = inner[None] + t[:, None] * u[None]
        xi = np.clip(np.floor(pts[:, 0] + 0.5).astype(int), 0, W - 1)
        yi = np.clip(np.floor(pts[:, 1] + 0.5).astype(int), 0, H - 1)
        z = np.asarray(depth_m[yi, xi], float)
        ray_range = np.where(z > 0, z * np.sqrt(1 + ((xi - cx) / fx) ** 2 + ((yi - cy) / fx) ** 2), np.nan)
        ok = np.isfinite(ray_range)
        ok[:1] = ok[-1:] = False  # the chord's outermost samples mix the object with what lies behind it
        if ok.sum() < 5:
            continue
        tm = _ridge(t[ok], ray_range[ok])
        if tm is None or tm < MIRROR_END_PX or tm > length - MIRROR_END_PX:
            continue
        beyond = ray_range[ok][t[ok] > tm + 1]
        if len(beyond) < 2 or float(np.median(beyond[-3:])) - _range_at(t[ok], ray_range[ok], tm) < MIRROR_FALL_M:
            continue
        width[i] = max(2 * tm, length)
        middle[i] = inner + tm * u
    return width, middle


def _range_at(t: np.ndarray, r: np.ndarray, at: float, half: float = 2.0) -> float:
    """The median range of the samples within ``half`` px of ``at``."""
    near = np.abs(t - at) <= half
    return float(np.median(r[near])) if near.any() else float(np.median(r))


def _ridge(t: np.ndarray, r: np.ndarray, iterations: int = 4) -> float | None:
    """Where a range profile along a chord comes nearest the camera (px along it): the vertex of a parabola
    fitted over a window symmetric about the last estimate (so the longer side does not pull it), started at
    the 5-sample running median's minimum; None where the profile bends the wrong way (no near side)."""
    smooth = np.array([np.median(r[max(0, j - 2): j + 3]) for j in range(len(r))])
    tm = float(t[int(np.argmin(smooth))])
    for _ in range(iterations):
        w = min(tm - t[0], t[-1] - tm)
        sel = np.abs(t - tm) <= w
        if sel.sum() < 5:
            return tm
        a, b, _ = np.polyfit(t[sel] - tm, r[sel], 2)
        if a <= 0:
            return None
        step = -b / (2 * a)
        tm = float(np.clip(tm + step, t[0], t[-1]))
        if abs(step) < 0.25:
            break
    return tm


def grasp_rects(mask: np.ndarray, spine: Spine, n: int, spread: float, end_margin: float, open_margin: float,
                jaw_px, opening: str = "chord", border: str = "keep", return_dropped: bool = False,
                depth_m: np.ndarray | None = None, fx: float | None = None):
    """Dense grasp rectangles along the spine of a mask.

    Parameters
    ----------
    mask : (H, W) uint8 ndarray
        1 = the object.
    spine : Spine
        Its fitted spine (px), :func:`autograsp.label.spine.fit_spine`.
    n : int
        Rectangles to place (``grasps.per_object``).
    spread : float
        Std of the centres along the spine, share of its length (``grasps.spread``).
    end_margin : float
        Share of the spine kept free of centres at each end (``grasps.end_margin``).
    open_margin : float
        h = chord across the mask along the normal x (1 + open_margin) (``grasps.open_margin``).
    jaw_px : float or callable
        The jaw extent w in px: a number, or a function of the (N, 2) centres giving one per centre
        (e.g. :func:`jaw_px_from_depth`, a metric jaw width converted with the local depth).
    opening : str
        ``chord`` (the seed's): each centre's own chord. ``robust``: each centre's chord, but at least the
        median chord of ``ROBUST_STATIONS`` stations along the spine between the end margins, so a notch
        (where another log covered part of this one, or a hole in the depth) does not shrink the opening
        below the log's width (``grasps.opening``).
    border : str
        What a chord that runs off the image (:func:`reaches_border`: the object goes on beyond the frame)
        gives (``grasps.border``). ``keep`` (the seed's): its visible width. ``fill``: at least the median
        width of the spine's stations whose chords lie wholly in the frame, when there are at least
        ``MIN_WHOLE_STATIONS``, else the centre is dropped. ``drop``: the centre is dropped. With ``robust``
        and a border other than ``keep``, the robust floor is the median of the whole chords only.
        ``mirror``: as ``fill``, and where it would drop the centre, :func:`mirror_chords` (the width and
        middle from the depth) with ``depth_m`` and ``fx``; dropped where that gives none.
    return_dropped : bool
        Also return how many centres were dropped at the border.
    depth_m, fx : (H, W) float ndarray (metres) and float (px), optional
        The frame before and its focal length, for ``border="mirror"`` (without them it is ``fill``).

    Returns
    -------
    rects : (N, 5) float64 ndarray
        ``x, y, theta, w, h`` (px, degrees; :mod:`autograsp.rect`), N <= n: centres outside the mask (and
        those ``border`` drops) are dropped. theta is the spine's normal wrapped to [-90, 90); w may be NaN
        where ``jaw_px`` gives no value (the caller drops those rows).
    dropped : int
        Only with ``return_dropped``: centres dropped at the border.

    Examples
    --------
    A horizontal bar 10 px across: vertical closing axes (theta -90) with h = 10 px x 1.3.

    >>> from autograsp.label.spine import fit_spine
    >>> mask = np.zeros((40, 80), np.uint8); mask[15:25, 10:70] = 1
    >>> r = grasp_rects(mask, fit_spine(mask), 3, 0.2, 0.1, 0.3, 12.0)
    >>> r[:, 2:].round(6)
    array([[-90.,  12.,  13.],
           [-90.,  12.,  13.],
           [-90.,  12.,  13.]])
    """
    if opening not in ("chord", "robust"):
        raise ValueError(f"grasps.opening {opening!r}: unknown (chord | robust)")
    if border not in ("keep", "fill", "drop", "mirror"):
        raise ValueError(f"grasps.border {border!r}: unknown (keep | fill | drop | mirror)")
    mirror = (depth_m, fx) if border == "mirror" and depth_m is not None and fx else None
    rects, dropped = _grasp_rects(mask, spine, n, spread, end_margin, open_margin, jaw_px, opening,
                                  "fill" if border == "mirror" else border, mirror)
    return (rects, dropped) if return_dropped else rects


def _grasp_rects(mask, spine, n, spread, end_margin, open_margin, jaw_px, opening, border, mirror=None):
    d = spine.direction
    nrm = np.array([-d[1], d[0]])
    bx, by, bw, bh = cv2.boundingRect(mask)
    mom = cv2.moments(mask[by:by + bh, bx:bx + bw], binaryImage=True)
    empty = np.zeros((0, 5))
    if mom["m00"] == 0:
        return empty, 0
    com = np.array([bx + mom["m10"] / mom["m00"], by + mom["m01"] / mom["m00"]])
    t_com = float(dot2(com - spine.p0, d))
    t = centre_positions(n, t_com, spine.length, spread, end_margin)
    if len(t) == 0:
        return empty, 0
    c = spine.p0[None] + t[:, None] * d[None]
    c = c[on_mask(mask, c)]
    if len(c) == 0:
        return empty, 0
    reach = float(np.hypot(bw, bh)) + 2
    dp, dm = chord(mask, c, nrm, max_px=reach)
    width = dp + dm
    clipped = reaches_border(c, nrm, dp, dm, mask.shape) if border != "keep" else np.zeros(len(c), bool)
    whole = np.zeros(0)  # the stations' widths (only their whole chords where the border is not kept)
    if opening == "robust" or clipped.any():
        ts = np.linspace(end_margin, 1 - end_margin, ROBUST_STATIONS) * spine.length
        st = spine.p0[None] + ts[:, None] * d[None]
        st = st[on_mask(mask, st)]
        sp_, sm_ = chord(mask, st, nrm, max_px=reach)
        whole = sp_ + sm_
        if border != "keep":
            whole = whole[~reaches_border(st, nrm, sp_, sm_, mask.shape)]
    if opening == "robust" and len(whole):
        width = np.maximum(width, float(np.median(whole)))
    keep = np.ones(len(c), bool)
    if clipped.any():
        if border == "fill" and len(whole) >= MIN_WHOLE_STATIONS:
            width = np.where(clipped, np.maximum(width, float(np.median(whole))), width)
        elif mirror is not None:
            mw, mid = mirror_chords(mirror[0], c, nrm, dp, dm, mirror[1])
            got = clipped & np.isfinite(mw)
            c = np.where(got[:, None], mid, c)
            width = np.where(got, mw, width)
            keep = ~clipped | got
        else:
            keep = ~clipped
    c, width = c[keep], width[keep]
    dropped = int(np.count_nonzero(~keep))
    if len(c) == 0:
        return empty, dropped
    h = width * (1 + open_margin)
    w = np.broadcast_to(np.asarray(jaw_px(c) if callable(jaw_px) else jaw_px, float), (len(c),))
    theta = np.full(len(c), float(R.wrap_angle(np.degrees(np.arctan2(nrm[1], nrm[0])))))
    return np.stack([c[:, 0], c[:, 1], theta, w, h], axis=1), dropped


def on_mask(mask: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Which (x, y) px points fall on the mask (rounded to the nearest pixel; outside the image: False)."""
    pi = np.round(pts).astype(int)
    H, W = mask.shape
    ok = (pi[:, 0] >= 0) & (pi[:, 0] < W) & (pi[:, 1] >= 0) & (pi[:, 1] < H)
    ok[ok] = mask[pi[ok, 1], pi[ok, 0]] > 0
    return ok


def jaw_px_from_depth(depth_m: np.ndarray, mask: np.ndarray, jaw_width_m: float, fx: float, win: int = 3):
    """A function giving w in pixels per centre: jaw_width_m * fx / z, z the median valid depth in a
    (2 win + 1)^2 window at the centre, or the mask's median depth when the window has no reading.

    Parameters
    ----------
    depth_m : (H, W) float ndarray
        Depth in metres of the frame before the removal, 0 = no reading.
    mask : (H, W) ndarray
        Non-zero = the object.
    jaw_width_m : float
        Jaw extent, metres (``grasps.jaw_width_m``).
    fx : float
        Focal length, px.
    win : int
        Half-size of the depth window, px.

    Returns
    -------
    callable
        ``f(centres)``: (N, 2) (x, y) px -> (N,) float64 w in px, NaN where no depth is known.

    >>> depth = np.full((20, 20), 0.5); mask = np.ones((20, 20), np.uint8)
    >>> jaw_px_from_depth(depth, mask, 0.04, 500.0)(np.array([[10.0, 10.0]]))
    array([40.])
    """
    H, W = depth_m.shape
    vals = depth_m[(mask > 0) & (depth_m > 0)]
    z_mask = float(np.median(vals)) if len(vals) else 0.0

    def f(centres):
        out = []
        for x, y in np.round(centres).astype(int):
            patch = depth_m[max(y - win, 0):y + win + 1, max(x - win, 0):x + win + 1]
            p = patch[patch > 0]
            z = float(np.median(p)) if len(p) else z_mask
            out.append(jaw_width_m * fx / z if z > 0 else np.nan)
        return np.array(out)

    return f


HOLE_SHARE = 0.15  # an enclosed hole of at least this share of the filled mask makes the mask hollow (a bowl)
RIM_RAYS = 72      # rays from the hole's centroid across the ring (every 5 degrees)
RIM_NARROW = 1.5   # rim centres only where the ring is at most this x its 5th-percentile width


def mask_hole(mask: np.ndarray, bbox=None) -> np.ndarray | None:
    """The largest hole the mask encloses, when it holds at least ``HOLE_SHARE`` of the filled mask, else
    None. A bowl or cup taken away from above leaves a ring: its inner bottom lies a wall's thickness above
    what is under it, so the depth there barely changes. ``bbox`` (x0, y0, x1, y1 inclusive px of the
    mask, :attr:`RefinedMask.bbox`) limits the work to the mask's box (4.2 ms -> 0.5 ms for a log on a
    640x480 frame); the hole is returned in full-frame coordinates either way.

    >>> ring = np.zeros((60, 60), np.uint8); ring[10:50, 10:50] = 1; ring[18:42, 18:42] = 0
    >>> int(mask_hole(ring).sum()), mask_hole(np.pad(np.ones((20, 40), np.uint8), 5)) is None
    (576, True)
    >>> bool((mask_hole(ring, (10, 10, 49, 49)) == mask_hole(ring)).all())
    True
    """
    if bbox is not None and bbox[0] >= 0:
        x0, y0, x1, y1 = (int(v) for v in bbox)
        x0, y0 = max(x0 - 1, 0), max(y0 - 1, 0)
        hole = mask_hole(mask[y0:y1 + 2, x0:x1 + 2])
        if hole is None:
            return None
        full = np.zeros(mask.shape, bool)
        full[y0:y0 + hole.shape[0], x0:x0 + hole.shape[1]] = hole
        return full
    m = (mask > 0).astype(np.uint8)
    contours, hier = cv2.findContours(m, cv2.RETR_CCOMP, cv2.CHAIN_APPROX_NONE)
    if hier is None:
        return None
    filled = np.zeros_like(m)
    cv2.drawContours(filled, [c for c, h in zip(contours, hier[0]) if h[3] < 0], -1, 1, -1)
    n, lab, stats, _ = cv2.connectedComponentsWithStats(filled & (1 - m), connectivity=8)
    if n < 2:
        return None
    k = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    if stats[k, cv2.CC_STAT_AREA] < HOLE_SHARE * int(filled.sum()):
        return None
    return lab == k


def rim_rects(mask: np.ndarray, hole: np.ndarray, n: int, open_margin: float, jaw_px) -> np.ndarray:
    """Grasps on the rim of a hollow mask (:func:`mask_hole`), closing radially (one jaw inside, one
    outside).

    ``RIM_RAYS`` rays from the hole's centroid cross the ring; where the ring is seen edge-on it is the wall
    itself, elsewhere it also shows a face of the wall (the outer one on the near side, the inner one on the
    far side of an oblique view), and a centre midway across it would sit on that face, not on the rim. So
    the centres are the midpoints of the rays whose ring is narrowest: at most ``n``, each no wider than
    ``RIM_NARROW`` x the 5th percentile of all the rays' widths. h = that 5th percentile: the narrowest
    ring already holds the wall plus a pixel or two of its faces, so ``open_margin`` is not added (it
    would open the jaws past twice the wall; measured on simulated bowls, docs/results.md).

    Returns (N, 5) ``x, y, theta, w, h`` (px, degrees), N <= n.

    A ring 8 px wide (radii 12 and 20): n grasps with h about 8.

    >>> ring = cv2.circle(np.zeros((60, 60), np.uint8), (30, 30), 20, 1, -1)
    >>> ring = cv2.circle(ring, (30, 30), 11, 0, -1)
    >>> r = rim_rects(ring, mask_hole(ring), 8, 0.3, 6.0)
    >>> len(r), bool(7 < np.median(r[:, 4]) < 10)
    (8, True)
    """
    ys, xs = np.nonzero(hole)
    c0 = np.array([xs.mean(), ys.mean()])
    H, W = mask.shape
    steps = np.arange(0.0, float(np.hypot(H, W)), 0.5)
    found = []
    for k in range(RIM_RAYS):
        a = 2 * np.pi * (k + 0.5) / RIM_RAYS
        d = np.array([np.cos(a), np.sin(a)])
        pts = np.round(c0[None] + steps[:, None] * d[None]).astype(int)
        ok = (pts[:, 0] >= 0) & (pts[:, 0] < W) & (pts[:, 1] >= 0) & (pts[:, 1] < H)
        on = np.zeros(len(steps), bool)
        on[ok] = mask[pts[ok, 1], pts[ok, 0]] > 0
        idx = np.flatnonzero(on)
        if len(idx) == 0:
            continue
        i_in = idx[0]
        gaps = np.flatnonzero(~on[i_in:])
        i_out = i_in + (gaps[0] if len(gaps) else len(on) - i_in)
        r_in, r_out = steps[i_in], steps[i_out - 1] + 0.5
        found.append((r_out - r_in, k, a, c0 + (r_in + r_out) / 2 * d))
    if not found:
        return np.zeros((0, 5))
    wall = float(np.percentile([f[0] for f in found], 5))
    narrow = sorted((f for f in found if f[0] <= RIM_NARROW * wall), key=lambda f: (f[0], f[1]))[:n]
    narrow.sort(key=lambda f: f[1])  # around the ring, for a stable order
    c = np.array([f[3] for f in narrow])
    w = np.broadcast_to(np.asarray(jaw_px(c) if callable(jaw_px) else jaw_px, float), (len(c),))
    theta = np.array([float(R.wrap_angle(np.degrees(f[2]))) for f in narrow])
    return np.stack([c[:, 0], c[:, 1], theta, w, np.full(len(c), wall)], axis=1)


ANTIPODAL_ANGLES = 12        # closing angles tried per centre (15 degree steps)
ANTIPODAL_TOL_DEG = 15.0     # both ends' outline normals within this of the closing axis
ANTIPODAL_CENTRES = 240      # centres tried, nearest the mask's centroid first (every second row and column)
ANTIPODAL_SPACING_PX = 3.0   # accepted centres at least this far apart
ANTIPODAL_SIGMA_PX = 1.5     # Gaussian on the mask before its gradient gives the outline's normals
JAW_CLEAR_PX = 2.0           # a jaw's path is checked from this far beyond the contact
ANTIPODAL_MAX_RATIO = 1.5    # runs longer than this x the median of the centres' narrowest runs are dropped


def antipodal_rects(mask: np.ndarray, n: int, open_margin: float, jaw_px, bbox=None) -> np.ndarray:
    """Grasps placed by the outline, for masks a spine says little about (irregular or compact objects):
    where the two jaws would meet the outline squarely and close on nothing else.

    Centres are tried nearest the mask's centroid first (``ANTIPODAL_CENTRES`` of the pixels on every second
    row and column). At each, for each of ``ANTIPODAL_ANGLES`` closing axes, the run of the mask through the
    centre along the axis (:func:`chord`) gives the two contacts; the outline's normals there (the gradient
    of the mask blurred by ``ANTIPODAL_SIGMA_PX``) must lie within ``ANTIPODAL_TOL_DEG`` of the axis, and no
    part of the mask may lie where a jaw closes, between ``h / 2`` from the run's middle and the run's end,
    over the jaw's extent w (it would land on it). Of the axes that pass, the narrowest run wins (a person
    takes an object across its narrow side), and a centre whose narrowest run is more than
    ``ANTIPODAL_MAX_RATIO`` x the median of all centres' is dropped (it would close along the object). The
    rectangle is centred on the run's middle with h = the run x (1 + ``open_margin``). At most ``n``
    rectangles, ``ANTIPODAL_SPACING_PX`` apart.

    Parameters
    ----------
    mask : (H, W) uint8 ndarray
        1 = the object.
    n : int
        Rectangles to place (``grasps.per_object``).
    open_margin : float
        h = the run across the mask x (1 + open_margin).
    jaw_px : float or callable
        Jaw extent w in px, or a function of the (N, 2) centres (:func:`jaw_px_from_depth`).
    bbox : tuple of 4 int, optional
        (x0, y0, x1, y1) inclusive px of the mask: the work stays in its box.

    Returns
    -------
    (N, 5) float64 ``x, y, theta, w, h`` (px, degrees), N <= n.

    Examples
    --------
    A plus-shaped mask of 10-px bars: at the middle the jaws could only close along a whole bar (a diagonal
    would land them on the arms), so the grasps close across the arms (h = 10 x 1.3), squarely (theta 0
    or -90):

    >>> m = np.zeros((80, 80), np.uint8); m[35:45, 10:70] = 1; m[10:70, 35:45] = 1
    >>> r = antipodal_rects(m, 4, 0.3, 8.0)
    >>> len(r), sorted({float(t) for t in r[:, 2]}), r[:, 4].round(1).tolist()
    (4, [-90.0, 0.0], [13.0, 13.0, 13.0, 13.0])
    """
    H, W = mask.shape
    if bbox is None or int(bbox[0]) < 0:
        x, y, w_, h_ = cv2.boundingRect((mask > 0).astype(np.uint8))
        if w_ == 0:
            return np.zeros((0, 5))
        bbox = (x, y, x + w_ - 1, y + h_ - 1)
    pad = 4
    x0, y0 = max(int(bbox[0]) - pad, 0), max(int(bbox[1]) - pad, 0)
    x1, y1 = min(int(bbox[2]) + pad, W - 1), min(int(bbox[3]) + pad, H - 1)
    crop = (mask[y0:y1 + 1, x0:x1 + 1] > 0).astype(np.uint8)
    ys, xs = np.nonzero(crop)
    if len(xs) < 4:
        return np.zeros((0, 5))
    blur = cv2.GaussianBlur(crop.astype(np.float32), (0, 0), ANTIPODAL_SIGMA_PX)
    gy, gx = np.gradient(blur)
    cx, cy = xs.mean(), ys.mean()
    keep = (xs % 2 == 0) & (ys % 2 == 0)
    gxs, gys = xs[keep], ys[keep]
    order = np.lexsort((gxs, gys, (gxs - cx) ** 2 + (gys - cy) ** 2))[:ANTIPODAL_CENTRES]
    cand = np.stack([gxs[order], gys[order]], 1).astype(float)
    reach = float(np.hypot(*crop.shape)) + 2
    Hc, Wc = crop.shape
    w_c = np.broadcast_to(np.asarray(jaw_px(cand + (x0, y0)) if callable(jaw_px) else jaw_px, float), (len(cand),))
    w_c = np.where(np.isfinite(w_c), w_c, 0.0)
    best_err = np.full(len(cand), np.inf)
    best = np.zeros((len(cand), 4))  # theta, middle x, middle y, run
    cos_tol = np.cos(np.radians(ANTIPODAL_TOL_DEG))
    for k in range(ANTIPODAL_ANGLES):
        th = np.pi * k / ANTIPODAL_ANGLES
        d = np.array([np.cos(th), np.sin(th)])
        dp, dm = chord(crop, cand, d, max_px=reach)
        ends = (cand + dp[:, None] * d[None], cand - dm[:, None] * d[None])
        cos_end = []
        for e, sgn in zip(ends, (1.0, -1.0)):
            xi = np.clip(np.round(e[:, 0]).astype(int), 0, Wc - 1)
            yi = np.clip(np.round(e[:, 1]).astype(int), 0, Hc - 1)
            g = -np.stack([gx[yi, xi], gy[yi, xi]], 1)  # outward
            gn = np.hypot(g[:, 0], g[:, 1])
            cos_end.append(np.where(gn > 1e-9, sgn * (g[:, 0] * d[0] + g[:, 1] * d[1]) / np.maximum(gn, 1e-9), -1.0))
        cmin = np.minimum(cos_end[0], cos_end[1])
        run = dp + dm
        mid = cand + ((dp - dm) / 2)[:, None] * d[None]
        # nothing of the mask where each jaw closes: from half the opening to the run's end, over the jaw's
        # extent (from JAW_CLEAR_PX off the contact: the pixels of an oblique edge lie within a pixel of it)
        half = run * (1 + open_margin) / 2
        nrm = np.array([-d[1], d[0]])
        clear = np.ones(len(cand), bool)
        for sgn in (1.0, -1.0):
            for f in np.linspace(0.0, 1.0, 8):
                s_ = run / 2 + JAW_CLEAR_PX + f * np.maximum(half - run / 2 - JAW_CLEAR_PX, 0.0)
                for t in np.linspace(-0.5, 0.5, 5):
                    p = mid + sgn * s_[:, None] * d[None] + (t * w_c)[:, None] * nrm[None]
                    xi, yi = np.round(p[:, 0]).astype(int), np.round(p[:, 1]).astype(int)
                    inside = (xi >= 0) & (xi < Wc) & (yi >= 0) & (yi < Hc)
                    hit = np.zeros(len(cand), bool)
                    hit[inside] = crop[yi[inside], xi[inside]] > 0
                    clear &= ~hit
        err = np.where((cmin >= cos_tol) & clear, run - 1e-3 * cmin, np.inf)
        better = err < best_err - 1e-12
        best_err = np.where(better, err, best_err)
        best[better] = np.stack([np.full(len(cand), np.degrees(th)), mid[:, 0], mid[:, 1], run], 1)[better]
    ok = np.isfinite(best_err)
    if ok.any():  # a run much longer than the object's usual width is a grasp along it (the L's arm): none
        ok &= best[:, 3] <= ANTIPODAL_MAX_RATIO * float(np.median(best[ok, 3]))
    out: list[np.ndarray] = []
    for i in np.flatnonzero(ok):
        c = best[i, 1:3] + (x0, y0)
        if any((c[0] - o[0]) ** 2 + (c[1] - o[1]) ** 2 < ANTIPODAL_SPACING_PX ** 2 for o in out):
            continue
        out.append(np.array([c[0], c[1], float(R.wrap_angle(best[i, 0])), 0.0, best[i, 3] * (1 + open_margin)]))
        if len(out) == n:
            break
    if not out:
        return np.zeros((0, 5))
    r = np.stack(out)
    r[:, 3] = np.broadcast_to(np.asarray(jaw_px(r[:, :2]) if callable(jaw_px) else jaw_px, float), (len(r),))
    return r
