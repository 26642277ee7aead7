"""The depth sensor's noise, measured from a pair of frames, and a change detector that uses it.

A static part of the scene seen twice differs only by the sensor's noise: the frame difference
``after - before`` of those pixels, in bins of depth, gives the noise sigma(z) of one frame, and the
distinct depth values give the sensor's quantum (1 mm for a RealSense at ``depth_scale_m`` 0.001, 5.1 mm
for 8-bit depth over 1.3 m). A pixel then changed when

    |after - before| > k * sqrt(sigma(z_before)^2 + sigma(z_after)^2) + quantum

i.e. ``k`` standard deviations of the difference's noise (``diff.k``), plus one quantum so that a single
quantisation step never counts as a change. Depth in metres, 0 = no reading, everywhere.

The removed object is a small share of a frame: medians and sigma-clipped spreads ignore it, and the pair
estimate runs twice, the second time without the pixels the first one found changed.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from autograsp.label.diff import Change

_MAD_TO_SIGMA = 1.4826  # sigma of a normal distribution / its median absolute deviation


@dataclass(frozen=True)
class NoiseEstimate:
    """Noise of one depth frame as a function of depth, and the depth quantum.

    Attributes
    ----------
    bins_z : ndarray, shape (B,), float64
        Centres of the depth bins that had enough static pixels, metres, increasing (B >= 1).
    sigma_z : ndarray, shape (B,), float64
        Noise (standard deviation) of one frame's depth at ``bins_z``, metres.
    quantum_m : float
        The depth step of the sensor's values, metres (0 for continuous depth).
    n_pixels : ndarray, shape (B,), int64
        Static pixels that went into each bin.
    """

    bins_z: np.ndarray
    sigma_z: np.ndarray
    quantum_m: float
    n_pixels: np.ndarray

    def sigma(self, z) -> np.ndarray:
        """sigma at depth ``z`` (metres, any shape): linear between bin centres, constant beyond them."""
        return np.interp(np.asarray(z, np.float64), self.bins_z, self.sigma_z)

    def threshold(self, z, k: float) -> np.ndarray:
        """|delta| above this (metres) is a change at depth ``z`` when both frames are near ``z``:
        ``k * sqrt(2) * sigma(z) + quantum_m``."""
        return k * np.sqrt(2.0) * self.sigma(z) + self.quantum_m

    def threshold_pair(self, z_before, z_after, k: float) -> np.ndarray:
        """|delta| above this (metres) is a change between readings ``z_before`` and ``z_after``:
        ``k * sqrt(sigma(z_before)^2 + sigma(z_after)^2) + quantum_m``."""
        return k * np.hypot(self.sigma(z_before), self.sigma(z_after)) + self.quantum_m

    def fit_quadratic(self) -> tuple[float, float]:
        """Least-squares ``sigma(z) = s0 + s2 z^2`` over the bins (weighted by pixel count): (s0, s2) in
        metres and metres per m^2. One bin gives (sigma, 0)."""
        if len(self.bins_z) < 2:
            return float(self.sigma_z[0]), 0.0
        w = np.sqrt(self.n_pixels.astype(np.float64))
        A = np.stack([np.ones_like(self.bins_z), self.bins_z ** 2], 1) * w[:, None]
        s0, s2 = np.linalg.lstsq(A, self.sigma_z * w, rcond=None)[0]
        return float(s0), float(s2)


def depth_quantum(depth_m: np.ndarray, *, trim: float = 0.01) -> float:
    """The depth step of a frame's values, metres: the median gap between consecutive distinct depths in
    the frame's dense range.

    Parameters
    ----------
    depth_m : ndarray, shape (H, W), float
        Depth in metres, 0 = no reading (ignored). Several frames may be stacked: any shape works.
    trim : float
        Share of the readings cut at each end of the depth range before looking at the gaps: stray values
        (flying pixels, far outliers) leave big, rare gaps there.

    Returns
    -------
    float
        The quantum in metres; a tiny value (about the range / number of readings) for continuous depth.
        0 if fewer than two distinct depths.

    Examples
    --------
    >>> z = np.round(np.random.default_rng(0).normal(1.0, 0.004, 5000) / 0.001) * 0.001
    >>> round(depth_quantum(z), 6)
    0.001
    """
    z = np.asarray(depth_m, np.float64)
    z = z[z > 0]
    if z.size < 2:
        return 0.0
    lo, hi = np.quantile(z, [trim, 1 - trim])
    u, c = np.unique(z[(z >= lo) & (z <= hi)], return_counts=True)
    if u.size < 2:
        u, c = np.unique(z, return_counts=True)
        if u.size < 2:
            return 0.0
    # a value the sensor can produce is shared by many pixels; stray ones (continuous outliers) by one:
    # keep the values held by at least a tenth of the count a typical pixel's value has
    cs = np.sort(c)
    typical = cs[np.searchsorted(np.cumsum(cs), c.sum() / 2)]  # the count-weighted median count
    keep = c >= 0.1 * typical
    if keep.sum() >= 2:
        u = u[keep]
    return float(np.median(np.diff(u)))


def _robust_sigma_diff(d: np.ndarray, quantum: float) -> float:
    """Sigma of the difference of two readings: sigma-clipped standard deviation, started from the MAD
    (floored at one quantum: quantised differences often have a MAD of 0)."""
    med = float(np.median(d))
    s = max(_MAD_TO_SIGMA * float(np.median(np.abs(d - med))), quantum, 1e-6)
    for _ in range(3):
        keep = np.abs(d - med) <= 4.0 * s
        if keep.sum() < 2:
            break
        med = float(np.mean(d[keep]))
        s = float(np.std(d[keep]))
    return s


def estimate_noise(before: np.ndarray, after: np.ndarray, static: np.ndarray | None = None, *,
                   bin_m: float = 0.05, min_pixels: int = 500, quantum_m: float | None = None) -> NoiseEstimate:
    """Noise sigma(z) of one frame from two frames of a static scene (or its static pixels).

    Parameters
    ----------
    before, after : ndarray, shape (H, W), float
        Depth in metres, 0 = no reading; registered to each other.
    static : ndarray, shape (H, W), bool, optional
        Pixels known not to have changed; None: all (the robust statistics reject a small changed share).
    bin_m : float
        Width of the depth bins, metres.
    min_pixels : int
        A bin needs at least this many static pixels with a reading in both frames.
    quantum_m : float, optional
        The depth quantum if known; None measures it with :func:`depth_quantum` on both frames.

    Returns
    -------
    NoiseEstimate
        Per-bin sigma of one frame: the clipped spread of the difference / sqrt(2), less the quantisation
        variance q^2 / 12 of each frame (Sheppard's correction), floored at 0. If no bin has
        ``min_pixels`` pixels, one bin over all of them.

    Raises
    ------
    ValueError
        Shapes differ, or fewer than 50 static pixels with a reading in both frames.
    """
    b = np.asarray(before, np.float64)
    a = np.asarray(after, np.float64)
    if b.shape != a.shape:
        raise ValueError(f"before {b.shape} and after {a.shape} differ in shape")
    ok = (b > 0) & (a > 0) & np.isfinite(b) & np.isfinite(a)
    if static is not None:
        ok &= np.asarray(static, bool)
    n = int(ok.sum())
    if n < 50:
        raise ValueError(f"only {n} static pixels with a reading in both frames: cannot measure the noise")
    q = depth_quantum(np.stack([b, a])) if quantum_m is None else float(quantum_m)
    # bin by the mean of the two readings: for independent noise it is uncorrelated with their difference,
    # so a bin at the edge of the depth range does not select pixels by their noise
    z = 0.5 * (b[ok] + a[ok])
    d = a[ok] - b[ok]
    idx = np.floor(z / bin_m).astype(np.int64)
    centres, sig, counts = [], [], []
    bins, n_in = np.unique(idx, return_counts=True)
    for i in bins[n_in >= min_pixels]:
        g = idx == i
        centres.append(float(np.median(z[g])))
        sig.append(_robust_sigma_diff(d[g], q))
        counts.append(int(g.sum()))
    if not centres:
        centres, sig, counts = [float(np.median(z))], [_robust_sigma_diff(d, q)], [len(z)]
    s_diff = np.asarray(sig)
    sigma = np.sqrt(np.maximum(s_diff ** 2 / 2.0 - q * q / 12.0, 0.0))
    return NoiseEstimate(np.asarray(centres), sigma, q, np.asarray(counts, np.int64))


def estimate_pair_noise(before: np.ndarray, after: np.ndarray, k: float, *, bin_m: float = 0.05,
                        min_pixels: int = 500, exclude_px: int = 5) -> NoiseEstimate:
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
    """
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
        return estimate_noise(before, after, ~changed, bin_m=bin_m, min_pixels=min_pixels,
                              quantum_m=first.quantum_m)
    except ValueError:  # nearly everything changed: keep the first pass
        return first


def _changed(before, after, est: NoiseEstimate, k: float) -> np.ndarray:
    valid = (before > 0) & (after > 0)
    thr = est.threshold_pair(before, after, k)
    return valid & (np.abs(np.subtract(after, before, dtype=np.float64)) > thr)


def depth_change_adaptive(before: np.ndarray, after: np.ndarray, k: float, *, bin_m: float = 0.05,
                          min_pixels: int = 500, exclude_px: int = 5,
                          noise: NoiseEstimate | None = None) -> Change:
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

    Returns
    -------
    Change
        ``grew`` / ``shrank``: depth grew / shrank beyond the threshold; ``valid``: both readings present;
        ``delta_m``: after - before (float32, 0 where not valid).
    """
    if noise is None:
        noise = estimate_pair_noise(before, after, k, bin_m=bin_m, min_pixels=min_pixels, exclude_px=exclude_px)
    valid = (before > 0) & (after > 0)
    delta = np.subtract(after, before, dtype=np.float32)
    delta[~valid] = 0
    thr = noise.threshold_pair(before, after, k).astype(np.float32)
    return Change(grew=valid & (delta > thr), shrank=valid & (delta < -thr), valid=valid, delta_m=delta)
