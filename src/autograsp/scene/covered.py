"""Whether something lies on the object a grasp candidate is on, from the depth alone: the ridge scan.

A log (or any object) that another one rests on cannot be lifted first, but a detector that judges a few
centimetres around the grasp sees a covered log as free wherever the other log does not cross it. The depth
frame says more: follow the object's own surface from the grasp centre along the object's axis (normal to
the closing axis, both ways) until it ends, where the depth falls back to what lies below. An object resting
on it shows on the way as a surface suddenly nearer to the camera. So a candidate is *covered* when, before
its object ends, the depth comes nearer than the surface just behind by more than ``rise_m`` for ``persist``
samples in a row (one flying pixel does not count).

Conventions: depth in metres, 0 or NaN = no reading (skipped); rectangles ``x, y, theta, w, h`` in px and
degrees (theta: the closing axis, from +x toward +y), so the object's axis is theta + 90 degrees. Samples
every pixel, nearest neighbour. The reference surface at a sample is the median of the readings of the
``window`` samples before it (the ridge may slope: a tilted or tapered log, an oblique camera).

**A thin object** (``height``, the ``inference.covered_end: support`` param): an object thinner than ``fall_m`` never
falls back by that much, so its scan runs on over the support to whatever lies next along the line (another
object, a bin's wall) and meets a rise that is not on it. Given the height of every reading above the support
plane (:func:`autograsp.scene.height.height_map`), the object also ends where its height drops below ``end_share`` of
the height at the grasp centre for ``persist`` samples in a row: the scan has reached what it lies on. A log
with another one across it stays above that share until the other log, so what it catches stays caught.

Measured on the default data's 571 test candidates of the default detector (``evaluate`` on every test
frame, the d435 profile): 32 of its 44 candidates on a covered log are covered by this test, 1 of its 525
valid ones (docs/results.md).
"""

from __future__ import annotations

import warnings

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view


def ridge_rise(
    depth: np.ndarray,
    rects: np.ndarray,
    max_len_px: float,
    fall_m: float = 0.03,
    persist: int = 3,
    window: int = 9,
    height: np.ndarray | None = None,
    end_share: float = 0.5,
) -> np.ndarray:
    """How much nearer than the object's surface the first thing on it lies, per candidate (0: nothing).

    Parameters
    ----------
    depth : (H, W) float
        Depth, m (0 or NaN = no reading).
    rects : (N, 5) float
        Candidates ``x, y, theta, w, h`` (px, degrees).
    max_len_px : float
        How far to scan from the centre each way, px (the longest object's length at the scene's depth).
    fall_m : float
        The object ends where the depth falls farther than the reference by more than this, m.
    persist : int
        A rise counts when this many samples in a row are nearer than the reference by the same amount.
    window : int
        Samples (px) behind each one whose median readings make its reference.
    height : (H, W) float, optional
        Height of each reading above the support, m (NaN = unknown), as :func:`autograsp.scene.height.height_map`
        gives it. With it, the object also ends where the height stays below ``end_share`` times the centre's
        (the median over the first ``window`` readings) for ``persist`` samples; None: only ``fall_m`` ends it.
    end_share : float
        See ``height``.

    Returns
    -------
    (N,) float64: per candidate, the largest rise (m) held over ``persist`` samples in a row before its
    object ends or the scan leaves the frame, either way; 0 where the surface never came nearer.

    Examples
    --------
    A log at 0.90 m along x, another lying across it 6 cm nearer at x 70..80; a candidate at x 30 closing
    along y (theta 90) scans along x: it meets the other log; one on a free log beside it does not.

    >>> z = np.full((60, 120), 1.0); z[10:20, 5:110] = 0.90; z[5:25, 70:80] = 0.84; z[40:50, 5:110] = 0.9
    >>> ridge_rise(z, np.array([[30, 15, 90, 5, 14], [30, 45, 90, 5, 14]], float), 100).round(3).tolist()
    [0.06, 0.0]

    A 1.5 cm-thin handle on a table at 0.80 m (x 10..50) ends where it meets the table; a box 6 cm high stands
    beyond it (x 70..90). By depth alone the scan never sees the handle end (it falls by 1.5 cm, not 3) and
    meets the box; with the height above the table it stops at the handle's end:

    >>> z = np.full((40, 100), 0.80); z[15:25, 10:50] = 0.785; z[10:30, 70:90] = 0.74
    >>> h = 0.80 - z; r = np.array([[30, 20, 90, 5, 12]], float)
    >>> ridge_rise(z, r, 80).round(3).tolist(), ridge_rise(z, r, 80, height=h).round(3).tolist()
    ([0.06], [0.0])
    """
    rects = np.asarray(rects, float).reshape(-1, 5)
    if not len(rects):
        return np.zeros(0)
    z = np.asarray(depth, float)
    H, W = z.shape
    t = np.arange(int(np.ceil(max_len_px)) + 1, dtype=float)
    ang = np.deg2rad(rects[:, 2] + 90.0)
    u = np.stack([np.cos(ang), np.sin(ang)], 1)  # (N, 2) along the object
    out = np.zeros(len(rects))
    for sign in (1.0, -1.0):
        xi = np.round(rects[:, 0:1] + sign * u[:, 0:1] * t[None]).astype(int)  # (N, S)
        yi = np.round(rects[:, 1:2] + sign * u[:, 1:2] * t[None]).astype(int)
        inside = (xi >= 0) & (xi < W) & (yi >= 0) & (yi < H)
        n_in = np.where(inside.all(axis=1), len(t), np.argmin(inside, axis=1))  # until the frame's edge
        vals = z[np.clip(yi, 0, H - 1), np.clip(xi, 0, W - 1)]
        ok = (np.arange(len(t))[None] < n_in[:, None]) & (vals > 0)  # the readings along the way
        order = np.argsort(~ok, axis=1, kind="stable")  # each row's readings first, in order
        hv = None
        if height is not None:
            hv = np.asarray(height, float)[np.clip(yi, 0, H - 1), np.clip(xi, 0, W - 1)]
            hv = np.take_along_axis(np.where(ok, hv, np.nan), order, 1)
        out = np.maximum(
            out, _rise_rows(np.take_along_axis(vals, order, 1), ok.sum(axis=1), fall_m, persist, window, hv, end_share)
        )
    return out


def _rise_rows(
    v: np.ndarray,
    n: np.ndarray,
    fall_m: float,
    persist: int,
    window: int,
    hv: np.ndarray | None = None,
    end_share: float = 0.5,
) -> np.ndarray:
    """:func:`ridge_rise` on scans of readings (m), one per row of ``v`` (N, S), centre first; row i holds
    ``n[i]`` readings (the rest is ignored); ``hv`` (N, S) their heights above the support (m, NaN unknown)
    or None. Returns (N,) float64."""
    N, S = v.shape
    j = np.arange(S)[None]
    # the median of the ``window`` readings before each (the centre's reading stands in before the start)
    pad = np.concatenate([np.repeat(v[:, :1], window, axis=1), v], axis=1)
    ref = np.partition(sliding_window_view(pad, window, axis=1)[:, :S], window // 2, axis=2)[..., window // 2]
    ends = ((v - ref) > fall_m) & (j < n[:, None])
    if hv is not None and S >= persist:  # ... or where it reaches what it lies on (a thin object's end)
        with np.errstate(all="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # a scan without any height: no such end
            h0 = np.nanmedian(hv[:, :window], axis=1)
            run = sliding_window_view(np.nan_to_num(hv, nan=np.inf), persist, axis=1).max(axis=2)
            low = np.zeros((N, S), bool)
            low[:, : S - persist + 1] = (run < end_share * h0[:, None]) & (h0[:, None] > 0)
        ends |= low & (j < (n - persist + 1)[:, None])
    stop = np.where(ends.any(axis=1), np.argmax(ends, axis=1), n)  # where the object ends
    # held over the run j .. j + persist - 1: the reference less the farthest of those readings (a run
    # that would pass the scan's end holds nothing)
    rise = np.full((N, S), -np.inf)
    if S >= persist:
        rise[:, : S - persist + 1] = ref[:, : S - persist + 1] - sliding_window_view(v, persist, axis=1).max(axis=2)
    rise[j >= (n - persist + 1)[:, None]] = -np.inf
    rise[:, 0] = -np.inf  # the centre has no reference
    best = np.where(j < stop[:, None], rise, -np.inf).max(axis=1)
    return np.where(n >= 2, np.maximum(best, 0.0), 0.0)


def covered(depth: np.ndarray, rects: np.ndarray, max_len_px: float, rise_m: float, **kw) -> np.ndarray:
    """(N,) bool: candidates whose object has something on it nearer by more than ``rise_m`` (m)
    (:func:`ridge_rise`); all False where ``rise_m`` <= 0 (the check is off)."""
    rects = np.asarray(rects, float).reshape(-1, 5)
    if rise_m <= 0 or not len(rects):
        return np.zeros(len(rects), bool)
    return ridge_rise(depth, rects, max_len_px, **kw) > rise_m
