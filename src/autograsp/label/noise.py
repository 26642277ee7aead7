"""The depth sensor's noise, measured on a removal pair's own static part, and a change detector that uses it.

The estimator is :func:`autograsp.io.depthnoise.estimate_noise` (re-exported here with
:class:`~autograsp.io.depthnoise.NoiseEstimate` and :func:`~autograsp.io.depthnoise.depth_quantum`): a static
part of the scene seen twice differs only by the sensor's noise: the frame difference
``after - before`` of those pixels, in bins of depth, gives the noise sigma(z) of one frame, and the
distinct depth values give the sensor's quantum (1 mm for a RealSense at ``depth_scale_m`` 0.001, 5.1 mm
for 8-bit depth over 1.3 m). A pixel then changed when

    |after - before| > k * sqrt(sigma(z_before)^2 + sigma(z_after)^2) + quantum

i.e. ``k`` standard deviations of the difference's noise (``diff.k``), plus one quantum so that a single
quantisation step never counts as a change. Depth in metres, 0 = no reading, everywhere.

The removed object is a small share of a frame: medians and sigma-clipped spreads ignore it, and the pair
estimate runs twice, the second time without the pixels the first one found changed.

Speed (``bench/label.py``): the pair's noise is measured on a regular grid of every ``NOISE_STRIDE``-th pixel
along x and y (1/16 of a frame: some 19 000 static pixels at 640x480, a few hundred per depth bin, so a bin's
sigma carries a relative sampling error of a few per cent), and the per-pixel threshold is evaluated only
where ``|after - before|`` exceeds its lowest possible value (k sqrt(2) min sigma + quantum): every other
pixel is unchanged whatever its depth. The second step is exact; the first changes the estimate by its
sampling error (``stride=1`` measures on every pixel, as ``autograsp calibrate`` does).
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from autograsp.io.depthnoise import NoiseEstimate, depth_quantum, estimate_noise
from autograsp.label.change import Change

__all__ = [
    "NoiseEstimate",
    "depth_quantum",
    "estimate_noise",
    "estimate_pair_noise",
    "depth_change_adaptive",
    "exceeds_threshold",
    "NOISE_STRIDE",
]

NOISE_STRIDE = 4  #: the labeller measures a pair's noise on every 4th pixel along x and y (module docstring)


def estimate_pair_noise(
    before: np.ndarray,
    after: np.ndarray,
    k: float,
    *,
    bin_m: float = 0.05,
    min_pixels: int = 500,
    exclude_px: int = 5,
    stride: int = 1,
) -> NoiseEstimate:
    """The noise of a removal pair from its own static part: estimate on every pixel, drop the pixels that
    estimate calls changed (grown by ``exclude_px`` px, to drop their edges too), estimate again.

    Parameters
    ----------
    before, after : ndarray, shape (H, W), float
        Depth in metres (frame t and t+1), 0 = no reading.
    k : float
        Multiple of the difference's noise that counts as a change (``diff.k``).
    bin_m, min_pixels
        As for :func:`estimate_noise`.
    exclude_px : int
        Radius (px) by which the first pass's change is grown before it is excluded.
    stride : int
        Measure on every ``stride``-th pixel along x and y (the labeller: :data:`NOISE_STRIDE`); ``min_pixels``
        and ``exclude_px`` stay in full-resolution pixels (a bin needs ``min_pixels / stride^2`` samples,
        at least 30).
    """
    if stride > 1:
        before, after = before[::stride, ::stride], after[::stride, ::stride]
        min_pixels = max(min_pixels // (stride * stride), 30)
        exclude_px = math.ceil(exclude_px / stride)
    first = estimate_noise(before, after, bin_m=bin_m, min_pixels=min_pixels)
    # A removed object is nearer than what it uncovers and may fill the nearest depth bins on its own, where
    # it would pass for noise. Noise does not fall with depth on any of our sensors: for this first pass take
    # each bin's sigma as at most that of every farther bin (the lower envelope from the far end).
    envelope = np.minimum.accumulate(first.sigma_z[::-1])[::-1]
    changed = _changed(before, after, NoiseEstimate(first.bins_z, envelope, first.quantum_m, first.n_pixels), k)
    if exclude_px > 0:
        ker = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * exclude_px + 1,) * 2)
        changed = cv2.dilate(changed.astype(np.uint8), ker) > 0
    try:
        return estimate_noise(before, after, ~changed, bin_m=bin_m, min_pixels=min_pixels, quantum_m=first.quantum_m)
    except ValueError:  # nearly everything changed: keep the first pass
        return first


def _changed(before, after, est: NoiseEstimate, k: float) -> np.ndarray:
    valid = (before > 0) & (after > 0)
    thr = est.threshold_pair(before, after, k)
    return valid & (np.abs(np.subtract(after, before, dtype=np.float64)) > thr)


def exceeds_threshold(
    noise: NoiseEstimate, before: np.ndarray, after: np.ndarray, delta: np.ndarray, valid: np.ndarray, k: float
) -> tuple[np.ndarray, np.ndarray]:
    """Where ``delta`` rose above / fell below ``noise.threshold_pair(before, after, k)`` (as float32), on
    ``valid`` pixels: (grew, shrank), (H, W) bool each.

    The same booleans as comparing with the whole threshold map, for the cost of the few pixels whose
    ``|delta|`` exceeds the threshold's lowest value ``k sqrt(2) min(sigma) + quantum`` (less a relative
    1e-6, more than float32 rounding): only those can exceed the threshold at their own depth.

    Parameters
    ----------
    noise : NoiseEstimate
    before, after : (H, W) float ndarray
        Depth in metres (the threshold's ``z_before`` and ``z_after``).
    delta : (H, W) float32 ndarray
        after - before, metres.
    valid : (H, W) bool ndarray
        Pixels that count (both frames read).
    k : float
        ``diff.k``.
    """
    lo = (k * math.sqrt(2.0) * float(np.min(noise.sigma_z)) + noise.quantum_m) * (1.0 - 1e-6)
    cand = np.abs(delta) > lo
    cand &= valid
    idx = np.flatnonzero(cand)
    grew = np.zeros(delta.shape, bool)
    shrank = np.zeros(delta.shape, bool)
    if len(idx):
        thr = noise.threshold_pair(before.ravel()[idx], after.ravel()[idx], k).astype(np.float32)
        d = delta.ravel()[idx]
        grew.ravel()[idx] = d > thr
        shrank.ravel()[idx] = d < -thr
    return grew, shrank


def depth_change_adaptive(
    before: np.ndarray,
    after: np.ndarray,
    k: float,
    *,
    bin_m: float = 0.05,
    min_pixels: int = 500,
    exclude_px: int = 5,
    noise: NoiseEstimate | None = None,
    stride: int = 1,
) -> Change:
    """Noise-adaptive depth difference: changed where |after - before| exceeds ``k`` times the noise of the
    difference measured on the pair itself, plus one quantum.

    Parameters
    ----------
    before, after : ndarray, shape (H, W), float
        Depth in metres of frame t (object present) and t+1, 0 = no reading (ignored, as in
        ``diff.depth_change_metric``).
    k : float
        Standard deviations of the difference's noise that count as a change (``diff.k``; 4 leaves about
        6e-5 of static pixels above the threshold for Gaussian noise).
    bin_m, min_pixels, exclude_px
        As for :func:`estimate_pair_noise`.
    noise : NoiseEstimate, optional
        A noise estimate to use instead of measuring it (from ``autograsp calibrate`` or an earlier call).
    stride : int
        As for :func:`estimate_pair_noise` (when ``noise`` is None).

    Returns
    -------
    Change
        ``grew`` / ``shrank``: depth grew / shrank beyond the threshold; ``valid``: both readings present;
        ``delta_m``: after - before (float32, 0 where not valid).
    """
    if noise is None:
        noise = estimate_pair_noise(
            before, after, k, bin_m=bin_m, min_pixels=min_pixels, exclude_px=exclude_px, stride=stride
        )
    valid = (before > 0) & (after > 0)
    delta = np.subtract(after, before, dtype=np.float32)
    delta[~valid] = 0
    grew, shrank = exceeds_threshold(noise, before, after, delta, valid, k)
    return Change(grew=grew, shrank=shrank, valid=valid, delta_m=delta)
