"""Keyframes of a pile being cleared: one depth frame per stable state of the scene.

A continuous recording (a ROS bag) shows the pile, an arm reaching in, the pile with one object fewer,
and so on. The recording layout of docs/design.md section 3 wants one frame per state: frame 0 the full
pile, frame k the pile after k removals. This module picks those frames from depth alone.

The rule
--------
Two depth images *differ* when more than ``min_changed_share`` of the pixels that have a reading in
both (0 = no reading, so holes that come and go never count) changed by more than
``max(change_thresh_m, noise_k * sqrt(2) * sigma(z))``, where ``sigma(z) = s * z**2`` is the sensor
noise at depth ``z`` (stereo depth noise grows with the square of the distance). The scale ``s``
(1/m) is estimated robustly from the data: for every pair of consecutive frames, ``1.4826 * median
|d_t - d_{t-1}| / z**2 / sqrt(2)`` over the pixels valid in both (the project's one noise estimator,
:func:`autograsp.io.depthnoise.noise_scale_z2`); ``s`` is the median of those values over the frames seen
so far, so frames with motion (an arm) do not inflate it.

A *still run* starts at some anchor frame and lasts while every later frame does not differ from the
anchor; the first frame that differs starts a new run. When a run has lasted ``settle_s`` seconds
(the first frame at or after ``t_anchor + settle_s``, give or take 1 microsecond), the scene is stable. That frame, the one at the
end of the settle window, becomes a keyframe if there is no keyframe yet, or if it differs from the
last keyframe (a lasting change: something was removed). An arm that crosses the view and leaves with
nothing removed gives a new still run equal to the last keyframe, hence no keyframe. A run yields at
most one keyframe.

The keyframe is a single sensor frame, not a median of the settled window: it keeps the sensor's
own noise and holes, like every other recording of the project, and the selection streams (one frame
in memory besides the anchor and the last keyframe).
"""

from __future__ import annotations

import numpy as np

from autograsp.io.depthnoise import noise_scale_z2, valid_both

#: Slack on ``settle_s`` so that float frame times (3.8 - 2.8 = 0.99999...) do not miss a frame.
_TIME_EPS_S = 1e-6

#: Defaults, defined once (the CLI and ``import_bag`` use these).
CHANGE_THRESH_M = 0.01
MIN_CHANGED_SHARE = 0.005
NOISE_K = 4.0


def changed_share(a: np.ndarray, b: np.ndarray, change_thresh_m: float, noise_k: float, noise_scale: float) -> float:
    """Share of the pixels valid in both depth images whose depth changed beyond noise.

    Parameters
    ----------
    a, b : (H, W) float array
        Depth in metres, 0 (or non-finite) = no reading.
    change_thresh_m : float
        Smallest change that counts, metres.
    noise_k : float
        How many noise sigmas of the difference a change must exceed.
    noise_scale : float
        ``s`` in ``sigma(z) = s * z**2`` (1/m): the per-frame depth noise of one image.

    Returns
    -------
    float
        In [0, 1]; 0 when no pixel is valid in both.

    Examples
    --------
    >>> a = np.full((4, 4), 0.7); b = a.copy(); b[0, :2] = 0.6; b[3, 3] = 0
    >>> changed_share(a, b, 0.01, 4.0, 0.002)
    0.13333333333333333
    """
    a = np.asarray(a, np.float64)
    b = np.asarray(b, np.float64)
    if a.shape != b.shape:
        raise ValueError(f"depth images differ in size: {a.shape} vs {b.shape}")
    valid = valid_both(a, b)
    n = int(valid.sum())
    if n == 0:
        return 0.0
    za, zb = a[valid], b[valid]
    z = np.minimum(za, zb)
    thresh = np.maximum(change_thresh_m, noise_k * np.sqrt(2.0) * noise_scale * z * z)
    return float(np.count_nonzero(np.abs(za - zb) > thresh)) / n


class KeyframeSelector:
    """Streaming keyframe selection (the rule in the module docstring); feed frames in time order.

    Parameters
    ----------
    settle_s : float
        Seconds the depth must stay unchanged before a state counts as stable (> 0).
    change_thresh_m : float
        Smallest per-pixel depth change that counts, metres (> 0).
    min_changed_share : float
        Share of the commonly valid pixels that must change for two frames to differ, in (0, 1).
    noise_k : float
        Per-pixel test: a change must also exceed ``noise_k`` sigmas of the frame difference.
    """

    def __init__(
        self,
        settle_s: float,
        change_thresh_m: float = CHANGE_THRESH_M,
        min_changed_share: float = MIN_CHANGED_SHARE,
        noise_k: float = NOISE_K,
    ):
        if not settle_s > 0:
            raise ValueError(f"settle_s must be positive, got {settle_s}")
        if not change_thresh_m > 0:
            raise ValueError(f"change_thresh_m must be positive, got {change_thresh_m}")
        if not 0 < min_changed_share < 1:
            raise ValueError(f"min_changed_share must be in (0, 1), got {min_changed_share}")
        if not noise_k >= 0:
            raise ValueError(f"noise_k must be >= 0, got {noise_k}")
        self.settle_s = float(settle_s)
        self.change_thresh_m = float(change_thresh_m)
        self.min_changed_share = float(min_changed_share)
        self.noise_k = float(noise_k)
        self._scales: list[float] = []
        self._prev: np.ndarray | None = None
        self._anchor: np.ndarray | None = None
        self._t_anchor = 0.0
        self._t_last: float | None = None
        self._run_used = False
        self.keyframe: np.ndarray | None = None  #: depth of the last keyframe, (H, W) float32 metres

    @property
    def noise_scale(self) -> float:
        """Current estimate of ``s`` (1/m) in ``sigma(z) = s * z**2``; 0 before two frames were seen."""
        return float(np.median(self._scales)) if self._scales else 0.0

    def _differ(self, a: np.ndarray, b: np.ndarray) -> bool:
        share = changed_share(a, b, self.change_thresh_m, self.noise_k, self.noise_scale)
        return share > self.min_changed_share

    def update(self, t: float, depth: np.ndarray) -> bool:
        """Take the next frame (time ``t`` seconds, depth (H, W) metres); True if it is a keyframe."""
        t = float(t)
        if self._t_last is not None and t < self._t_last:
            raise ValueError(f"frame times must not decrease ({t} s after {self._t_last} s)")
        self._t_last = t
        d = np.asarray(depth, np.float32)
        if self._prev is not None:
            if d.shape != self._prev.shape:
                raise ValueError(f"depth frame at {t} s has size {d.shape}, earlier ones {self._prev.shape}")
            s = noise_scale_z2(self._prev, d)
            if s is not None:
                self._scales.append(s)
        self._prev = d
        if self._anchor is None or self._differ(self._anchor, d):
            self._anchor, self._t_anchor, self._run_used = d, t, False
        if self._run_used or t - self._t_anchor < self.settle_s - _TIME_EPS_S:
            return False
        self._run_used = True
        if self.keyframe is not None and not self._differ(self.keyframe, d):
            return False
        self.keyframe = d
        return True
