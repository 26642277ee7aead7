"""Dense grasp rectangles along a spine (the seed's third step).

Centres lie on the spine, denser near the mask's centre of mass; the closing axis is the spine's
normal; the opening h is the chord across the mask along that normal, plus a margin. A chord that runs
off the image measures only the visible part of the object (``grasps.border``).
"""

from __future__ import annotations

from statistics import NormalDist

import cv2
import numpy as np

from autograsp.core import rect as R
from autograsp.label.spine import Spine
from autograsp.core.exact import dot2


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


def chord(
    mask: np.ndarray, centres: np.ndarray, normal: np.ndarray, step: float = 0.5, max_px: float | None = None
) -> tuple[np.ndarray, np.ndarray]:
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


#: stations along the spine's interior whose chords give the border fill
ROBUST_STATIONS = 21

#: a chord end within this of the image's outermost pixel centres (px) ran off the frame
BORDER_PX = 1.5

#: border fill: fewest stations with a whole chord (neither end off the frame) to take the width from
MIN_WHOLE_STATIONS = 3


def reaches_border(
    centres: np.ndarray, normal: np.ndarray, plus: np.ndarray, minus: np.ndarray, shape, tol: float = BORDER_PX
) -> np.ndarray:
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
    H, W = shape[:2]
    out = np.zeros(len(centres), bool)
    for sign, dist in ((1.0, plus), (-1.0, minus)):
        end = centres + sign * np.asarray(dist, float)[:, None] * normal[None, :]
        out |= (end[:, 0] < tol) | (end[:, 0] > W - 1 - tol) | (end[:, 1] < tol) | (end[:, 1] > H - 1 - tol)
    return out


def grasp_rects(
    mask: np.ndarray,
    spine: Spine,
    n: int,
    spread: float,
    end_margin: float,
    open_margin: float,
    jaw_px,
    border: str = "keep",
    return_dropped: bool = False,
):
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
    border : str
        What a chord that runs off the image (:func:`reaches_border`: the object goes on beyond the frame)
        gives (``grasps.border``). ``keep`` (the seed's): its visible width. ``fill``: at least the median
        width of the spine's stations whose chords lie wholly in the frame, when there are at least
        ``MIN_WHOLE_STATIONS`` (of ``ROBUST_STATIONS`` between the end margins), else the centre is dropped.
        ``drop``: the centre is dropped.
    return_dropped : bool
        Also return how many centres were dropped at the border.

    Returns
    -------
    rects : (N, 5) float64 ndarray
        ``x, y, theta, w, h`` (px, degrees; :mod:`autograsp.core.rect`), N <= n: centres outside the mask (and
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
    if border not in ("keep", "fill", "drop"):
        raise ValueError(f"grasps.border {border!r}: unknown (keep | fill | drop)")
    rects, dropped = _grasp_rects(mask, spine, n, spread, end_margin, open_margin, jaw_px, border)
    return (rects, dropped) if return_dropped else rects


def _grasp_rects(mask, spine, n, spread, end_margin, open_margin, jaw_px, border):
    d = spine.direction
    nrm = np.array([-d[1], d[0]])
    bx, by, bw, bh = cv2.boundingRect(mask)
    mom = cv2.moments(mask[by : by + bh, bx : bx + bw], binaryImage=True)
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
    if clipped.any():
        ts = np.linspace(end_margin, 1 - end_margin, ROBUST_STATIONS) * spine.length
        st = spine.p0[None] + ts[:, None] * d[None]
        st = st[on_mask(mask, st)]
        sp_, sm_ = chord(mask, st, nrm, max_px=reach)
        whole = sp_ + sm_
        if border != "keep":
            whole = whole[~reaches_border(st, nrm, sp_, sm_, mask.shape)]
    keep = np.ones(len(c), bool)
    if clipped.any():
        if border == "fill" and len(whole) >= MIN_WHOLE_STATIONS:
            width = np.where(clipped, np.maximum(width, float(np.median(whole))), width)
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
            patch = depth_m[max(y - win, 0) : y + win + 1, max(x - win, 0) : x + win + 1]
            p = patch[patch > 0]
            z = float(np.median(p)) if len(p) else z_mask
            out.append(jaw_width_m * fx / z if z > 0 else np.nan)
        return np.array(out)

    return f


HOLE_SHARE = 0.15  # an enclosed hole of at least this share of the filled mask makes the mask hollow (a bowl)
RIM_RAYS = 72  # rays from the hole's centroid across the ring (every 5 degrees)
RIM_NARROW = 1.5  # rim centres only where the ring is at most this x its 5th-percentile width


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
        hole = mask_hole(mask[y0 : y1 + 2, x0 : x1 + 2])
        if hole is None:
            return None
        full = np.zeros(mask.shape, bool)
        full[y0 : y0 + hole.shape[0], x0 : x0 + hole.shape[1]] = hole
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
