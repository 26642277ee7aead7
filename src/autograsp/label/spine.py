"""The object's spine: Lee 1994 skeleton on the mask's bounding-box crop and a robust line segment."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from skimage.morphology import skeletonize

from autograsp.core.exact import dot2, norm2


@dataclass
class Spine:
    """A fitted spine: a line segment in full-frame pixels (x right, y down) and the skeleton it fits."""

    p0: np.ndarray  # (2,) segment start, pixels (x, y)
    p1: np.ndarray  # (2,) segment end
    skeleton_px: int  # number of skeleton pixels
    skeleton_xy: np.ndarray  # (K, 2) skeleton pixels (x, y), full-frame coordinates

    @property
    def length(self) -> float:
        return norm2(self.p1 - self.p0)

    @property
    def direction(self) -> np.ndarray:
        d = self.p1 - self.p0
        n = norm2(d)
        return d / n if n > 0 else np.array([1.0, 0.0])

    @property
    def angle_deg(self) -> float:
        """Spine angle from +x toward +y, degrees in [-90, 90)."""
        d = self.direction
        return float(np.mod(np.degrees(np.arctan2(d[1], d[0])) + 90, 180) - 90)


def fit_spine(mask: np.ndarray, bbox=None, pad: int = 2, scale: float = 1.0) -> Spine | None:
    """Skeletonize (Lee 1994) the mask inside its bounding box and fit a Huber line to the skeleton,
    clipped to the skeleton's extent along it. None for an empty mask.

    ``scale`` < 1 thins a resized crop (INTER_AREA, re-thresholded) and maps the skeleton back to
    full-resolution pixels: the line barely moves and the thinning, the costliest step, runs on
    ``scale^2`` of the pixels.

    Parameters
    ----------
    mask : (H, W) uint8 or bool ndarray
        Non-zero = the object.
    bbox : tuple of 4 int, optional
        (x0, y0, x1, y1) inclusive px of the mask (:attr:`RefinedMask.bbox`); computed when None; x0 < 0
        means an empty mask.
    pad : int
        Pixels added around the bounding box before thinning.
    scale : float
        In (0, 1]: the crop is thinned at this scale (``grasps.skeleton_scale``); crops whose short side
        would fall below 8 px are thinned at full resolution.

    Returns
    -------
    Spine or None
        ``p0``, ``p1``: (2,) float64 segment ends (x, y) px; ``skeleton_px`` (int); ``skeleton_xy``:
        (K, 2) float32 px. None for an empty mask. A blob too small to thin fits its own pixels.

    Examples
    --------
    >>> mask = np.zeros((40, 80), np.uint8); mask[15:25, 10:70] = 1  # a horizontal bar, 60 x 10 px
    >>> sp = fit_spine(mask)
    >>> round(sp.angle_deg, 6), bool(40 < sp.length < 60)
    (0.0, True)
    """
    if bbox is None:
        ys, xs = np.nonzero(mask)
        if len(xs) == 0:
            return None
        bbox = (xs.min(), ys.min(), xs.max(), ys.max())
    x0, y0, x1, y1 = bbox
    if x0 < 0:
        return None
    H, W = mask.shape
    x0, y0 = max(x0 - pad, 0), max(y0 - pad, 0)
    x1, y1 = min(x1 + pad, W - 1), min(y1 + pad, H - 1)
    crop = mask[y0 : y1 + 1, x0 : x1 + 1] > 0
    sx = sy = 1.0
    if scale < 1.0 and min(crop.shape) * scale >= 8:
        # the reduced size is rounded per side and passed explicitly, so OpenCV samples with exactly the
        # per-axis ratios the points are mapped back with (given fx/fy alone it samples at 1/scale, which is
        # not the ratio of the rounded sizes)
        size = (max(int(round(crop.shape[1] * scale)), 1), max(int(round(crop.shape[0] * scale)), 1))
        small = cv2.resize(crop.view(np.uint8), size, interpolation=cv2.INTER_AREA)
        sx, sy = crop.shape[1] / size[0], crop.shape[0] / size[1]
        thin = small > 0
    else:
        thin = crop
    sk = skeletonize(thin, method="lee")
    ys, xs = np.nonzero(sk)
    if len(xs) < 2:  # a blob too small to thin: fall back to the mask pixels
        ys, xs = np.nonzero(crop)
        sx = sy = 1.0
        if len(xs) < 2:
            return None
    # pixel centres of the small image map to (i + 0.5) * s - 0.5 in the crop, s per axis
    pts = np.stack([(xs + 0.5) * sx - 0.5 + x0, (ys + 0.5) * sy - 0.5 + y0], axis=1).astype(np.float32)
    vx, vy, cx, cy = cv2.fitLine(pts, cv2.DIST_HUBER, 0, 0.01, 0.01).ravel()
    d = np.array([vx, vy], np.float64)
    c = np.array([cx, cy], np.float64)
    t = dot2(pts - c, d)
    return Spine(c + t.min() * d, c + t.max() * d, int(len(xs)), pts)
