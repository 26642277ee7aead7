"""A depth sensor's noise measured from two frames of a static scene: the one estimator of the project.

A static part of the scene seen twice differs only by the sensor's noise, so the robust spread of the
frame difference ``after - before`` (the MAD, 1.4826 x the median absolute deviation, for a normal
distribution its sigma), divided by sqrt(2), is the noise sigma of one frame. Two models use it:

- :func:`estimate_noise`: sigma(z) in bins of depth, sigma-clipped, less the quantisation variance, and
  the depth quantum (the labeller's change threshold, ``label/noise.py``; ``autograsp calibrate``);
- :func:`noise_scale_z2`: one scale ``s`` of ``sigma(z) = s z^2`` (stereo noise grows with the square of
  the distance), one median over all pixels: cheap enough per frame for the keyframe selection of a
  stream (``io/keyframes.py``).

Depth in metres, 0 (or non-finite) = no reading, everywhere; such pixels never count.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

MAD_TO_SIGMA = 1.4826  #: sigma of a normal distribution / its median absolute deviation


def valid_both(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(H, W) bool: both depth images have a finite reading (> 0) there."""
    return (a > 0) & (b > 0) & np.isfinite(a) & np.isfinite(b)


def mad_sigma(x: np.ndarray, centre: float = 0.0) -> float:
    """Robust sigma of the values ``x``: ``MAD_TO_SIGMA * median(|x - centre|)``.

    >>> mad_sigma(np.array([-2.0, -1.0, 0.0, 1.0, 2.0]))
    1.4826
    """
    return MAD_TO_SIGMA * float(np.median(np.abs(x - centre)))


def noise_scale_z2(a: np.ndarray, b: np.ndarray) -> float | None:
    """Robust noise scale ``s`` (1/m, ``sigma(z) = s * z**2``) of one frame from two frames of a static scene.

    ``1.4826 * median(|a - b| / z**2) / sqrt(2)`` over the pixels valid in both (z: the nearer of the two
    readings); the median ignores up to half of the pixels changing (an arm in view). None when no pixel
    is valid in both.

    Examples
    --------
    >>> a = np.full((2, 2), 0.5); b = a + np.array([[0.001, -0.001], [0.001, -0.001]])
    >>> round(noise_scale_z2(a, b), 6)  # 1.4826 * 0.001 / 0.5**2 / sqrt(2) = 0.004193, more: z = 0.499 on half
    0.004202
    """
    a = np.asarray(a, np.float64)
    b = np.asarray(b, np.float64)
    valid = valid_both(a, b)
    if not valid.any():
        return None
    z = np.minimum(a[valid], b[valid])
    return float(mad_sigma(np.abs(a[valid] - b[valid]) / (z * z)) / np.sqrt(2.0))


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
        A = np.stack([np.ones_like(self.bins_z), self.bins_z**2], 1) * w[:, None]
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


def _median(x: np.ndarray) -> float:
    """``np.median`` of a 1-d array, without its checks (the labeller takes thousands per second)."""
    n = x.size
    k = n // 2
    if n % 2:
        return float(np.partition(x, k)[k])
    p = np.partition(x, (k - 1, k))
    return float((p[k - 1] + p[k]) / 2.0)


def robust_sigma_diff(d: np.ndarray, quantum: float) -> float:
    """Sigma of the difference of two readings: sigma-clipped standard deviation, started from the MAD
    (floored at one quantum: quantised differences often have a MAD of 0)."""
    med = _median(d)
    s = max(MAD_TO_SIGMA * _median(np.abs(d - med)), quantum, 1e-6)
    for _ in range(3):
        kept = d[np.abs(d - med) <= 4.0 * s]
        if kept.size < 2:
            break
        med = float(kept.mean())
        s = float(kept.std())
    return s


def estimate_noise(
    before: np.ndarray,
    after: np.ndarray,
    static: np.ndarray | None = None,
    *,
    bin_m: float = 0.05,
    min_pixels: int = 500,
    quantum_m: float | None = None,
) -> NoiseEstimate:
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
    ok = valid_both(b, a)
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
    # the bins as contiguous runs: a stable sort keeps each bin's values in their order, so every statistic is
    # the one of ``d[idx == i]``, bit for bit, without a pass over all values per bin
    order = np.argsort(idx, kind="stable")
    z_s, d_s = z[order], d[order]
    bins, start, n_in = np.unique(idx[order], return_index=True, return_counts=True)
    centres, sig, counts = [], [], []
    for s0, n_b in zip(start[n_in >= min_pixels], n_in[n_in >= min_pixels]):
        centres.append(_median(z_s[s0 : s0 + n_b]))
        sig.append(robust_sigma_diff(d_s[s0 : s0 + n_b], q))
        counts.append(int(n_b))
    if not centres:
        centres, sig, counts = [float(np.median(z))], [robust_sigma_diff(d, q)], [len(z)]
    s_diff = np.asarray(sig)
    sigma = np.sqrt(np.maximum(s_diff**2 / 2.0 - q * q / 12.0, 0.0))
    return NoiseEstimate(np.asarray(centres), sigma, q, np.asarray(counts, np.int64))
