"""Depth difference of two consecutive frames: which pixels changed, in which direction.

Depth in metres, 0 = no reading. ``before`` is frame t (the object present), ``after`` frame t+1.
Removing an object makes the depth *grow* (the camera now sees what was under it).
"""

from __future__ import annotations

import cv2
import numpy as np

from autograsp.label.change import Change
from autograsp.label.noise import NOISE_STRIDE, depth_change_adaptive, estimate_pair_noise

__all__ = ["Change", "depth_change_metric", "depth_change_paper", "fill_unknown", "pair_change", "depth_change"]


def depth_change_metric(before: np.ndarray, after: np.ndarray, min_m: float, a: float, b: float, c: float) -> Change:
    """Metric difference: changed where |after - before| > min_m + a z^2 + b z + c (z = before, metres).

    Parameters
    ----------
    before, after : (H, W) float32 ndarray
        Depth in metres of frames k and k + 1, 0 = no reading.
    min_m, a, b, c : float
        The threshold's coefficients (m, 1/m, 1, m): ``diff.min_m``, ``diff.a``, ``diff.b``, ``diff.c``.

    Returns
    -------
    Change
        ``grew`` / ``shrank``: (H, W) bool, after - before above the threshold / below minus it;
        ``valid``: (H, W) bool, both frames have a reading; ``delta_m``: (H, W) float32, after - before
        in metres, 0 where not valid.

    Pixels where either frame has no reading (0) are ignored (EasyLabel's rule).

    Examples
    --------
    At z = 0.5 m the threshold is 0.004 + 0.004 * 0.25 = 5 mm: 2 cm farther grew, 1 cm closer shrank, and
    the pixel without a reading is neither.

    >>> before = np.full((3, 4), 0.5, np.float32)
    >>> after = before.copy(); after[1, 1:3] = 0.52; after[0, 0] = 0.49; after[2, 3] = 0
    >>> ch = depth_change_metric(before, after, 0.004, 0.004, 0.0, 0.0)
    >>> ch.grew.astype(int)
    array([[0, 0, 0, 0],
           [0, 1, 1, 0],
           [0, 0, 0, 0]])
    >>> ch.shrank.astype(int)
    array([[1, 0, 0, 0],
           [0, 0, 0, 0],
           [0, 0, 0, 0]])
    >>> int(ch.valid.sum()), ch.delta_m.dtype
    (11, dtype('float32'))
    """
    valid = (before > 0) & (after > 0)
    delta = np.subtract(after, before, dtype=np.float32)
    delta[~valid] = 0
    z = before.astype(np.float32, copy=False)
    thr = z * z
    thr *= np.float32(a)
    if b:
        thr += np.float32(b) * z
    thr += np.float32(min_m + c)
    grew = delta > thr
    grew &= valid
    np.negative(thr, out=thr)
    shrank = delta < thr
    shrank &= valid
    return Change(grew=grew, shrank=shrank, valid=valid, delta_m=delta)


def depth_change_paper(before: np.ndarray, after: np.ndarray, threshold: float) -> Change:
    """The seed's difference: each depth image min-max normalised to 0-255, then |I1 - I2| > threshold.

    The sign of I2 - I1 tells grew from shrank. Missing readings take part (they are 0 in both images),
    as in the seed; refinement removes the speckle they leave.

    Parameters
    ----------
    before, after : (H, W) float32 ndarray
        Depth in metres of frames k and k + 1, 0 = no reading.
    threshold : float
        On the 0-255 normalised difference (``diff.paper_threshold``), grey levels.

    Returns
    -------
    Change
        ``grew`` / ``shrank``: (H, W) bool, I2 - I1 above ``threshold`` / below ``-threshold``; ``valid``
        and ``delta_m`` (float32 metres) as in :func:`depth_change_metric`.
    """
    i1 = cv2.normalize(before, None, 0, 255, cv2.NORM_MINMAX, dtype=cv2.CV_32F)
    i2 = cv2.normalize(after, None, 0, 255, cv2.NORM_MINMAX, dtype=cv2.CV_32F)
    d = i2 - i1
    valid = (before > 0) & (after > 0)
    delta = np.where(valid, after - before, 0).astype(np.float32)
    return Change(grew=d > threshold, shrank=d < -threshold, valid=valid, delta_m=delta)


def fill_unknown(grew: np.ndarray, valid: np.ndarray, win: int = 7) -> np.ndarray:
    """Decide the pixels without a reading in either frame by a vote of their neighbours: a missing pixel
    counts as grown when more than half of the valid pixels in its ``win`` x ``win`` window grew.

    Active-stereo and ToF sensors lose readings in bands along edges and in flickering holes; left out, they
    cut the removed object's change into pieces that the opening and the largest-component rule then drop.
    """
    k = (win, win)
    n_valid = cv2.boxFilter(valid.astype(np.float32), -1, k, normalize=False)
    n_grew = cv2.boxFilter((grew & valid).astype(np.float32), -1, k, normalize=False)
    return grew | (~valid & (n_valid > 0) & (n_grew > 0.5 * n_valid))


def pair_change(before: np.ndarray, after: np.ndarray, p):
    """The change of a pair by the method of ``p`` (:class:`autograsp.config.DiffParams`).

    Returns
    -------
    (Change, NoiseEstimate or None, threshold)
        the change; the pair's measured noise (``adaptive`` only, on every :data:`NOISE_STRIDE`-th pixel);
        and ``threshold(z_before, z_after)``, the |delta| threshold in metres for two depth images (an
        array of their shape, float32, or a number; the ``paper`` method has none in metres: NaN). It is a
        function so that the whole map is computed only where a caller needs one (the registration of a
        pair that may have moved).
    """
    if p.method == "adaptive":
        noise = estimate_pair_noise(before, after, p.k, stride=NOISE_STRIDE)
        ch = depth_change_adaptive(before, after, p.k, noise=noise)
        ch = Change(grew=fill_unknown(ch.grew, ch.valid), shrank=ch.shrank, valid=ch.valid, delta_m=ch.delta_m)
        return ch, noise, lambda zb, za: noise.threshold_pair(zb, za, p.k).astype(np.float32)
    if p.method == "paper":
        return depth_change_paper(before, after, p.paper_threshold), None, lambda zb, za: float("nan")
    if p.method == "metric":

        def thr(zb, za):
            z = np.asarray(zb, np.float32)
            return np.float32(p.a) * z * z + np.float32(p.b) * z + np.float32(p.min_m + p.c)

        return depth_change_metric(before, after, p.min_m, p.a, p.b, p.c), None, thr
    raise ValueError(f"diff.method {p.method!r}: unknown")


def depth_change(before: np.ndarray, after: np.ndarray, p) -> Change:
    """The change of a pair by the method of ``p`` (:class:`autograsp.config.DiffParams`)."""
    return pair_change(before, after, p)[0]
