"""View transforms: a crop of a frame, rotated, shifted and resized to the network's square input, and the
rectangles moved with it exactly (training's augmentation, evaluate and ``Detector.predict`` share them).

A transform is a 2x3 affine matrix M mapping source pixels (x right, y down, origin at the top-left pixel's
centre) to output pixels: ``dst = s R(a) (src - c - t) + (size - 1) / 2``, with c the source centre, t the
shift (px), a the rotation (degrees, from +x toward +y) and s = size / side, with side the crop's side in source
px. A rectangle's theta becomes theta + a; w and h scale by s.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from autograsp.core import rect as R
from autograsp.core.exact import affine_points, mat2_vec


@dataclass(frozen=True)
class Transform:
    M: np.ndarray  # (2, 3)
    angle_deg: float
    scale: float

    def inverse(self) -> np.ndarray:
        return cv2.invertAffineTransform(self.M)


def make_transform(
    width: int, height: int, size: int, crop_px: float, angle_deg: float = 0.0, shift_px=(0.0, 0.0)
) -> Transform:
    s = size / crop_px
    a = np.deg2rad(angle_deg)
    Rm = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    c = np.array([(width - 1) / 2, (height - 1) / 2]) + np.asarray(shift_px, float)
    A = s * Rm
    b = (size - 1) / 2 - mat2_vec(A, c)
    return Transform(np.hstack([A, b[:, None]]), float(angle_deg), float(s))


def centre_transform(width: int, height: int, size: int, crop_px: int) -> Transform:
    """The transform used at test time and by predict(): centre crop, no rotation."""
    return make_transform(width, height, size, crop_px)


def random_transform(
    rng: np.random.Generator,
    width: int,
    height: int,
    size: int,
    crop_px: int,
    max_shift_px: float,
    zoom: tuple[float, float] = (1.0, 1.0),
) -> Transform:
    """A training view: rotation uniform over the full circle, shift (px) uniform in +-``max_shift_px`` per axis,
    and a crop side of ``crop_px`` x a factor drawn log-uniformly in ``zoom`` (min, max): below 1 a finer pixel
    scale than ``crop_px`` gives. The zoom is drawn after the rotation and shift, and only when ``zoom`` is not
    (1, 1), so the default's views are the ones it drew before the zoom existed.

    >>> rng = lambda: np.random.default_rng(3)
    >>> a, b = random_transform(rng(), 640, 480, 227, 480, 60), random_transform(rng(), 640, 480, 227, 480, 60, (0.5, 1))
    >>> a.angle_deg == b.angle_deg, round(a.scale, 4), bool(a.scale < b.scale <= a.scale / 0.5)
    (True, 0.4729, True)
    """
    angle, shift = rng.uniform(0, 360), rng.uniform(-max_shift_px, max_shift_px, 2)
    lo, hi = zoom
    side = float(crop_px) if lo == hi == 1.0 else crop_px * float(np.exp(rng.uniform(np.log(lo), np.log(hi))))
    return make_transform(width, height, size, side, angle, shift)


def warp_image(img: np.ndarray, tf: Transform, size: int, nearest: bool = False) -> np.ndarray:
    """Warp into size x size; outside the source is 0 (black RGB, no depth reading)."""
    return cv2.warpAffine(
        img,
        tf.M,
        (size, size),
        flags=cv2.INTER_NEAREST if nearest else cv2.INTER_LINEAR,
        borderMode=cv2.BORDER_CONSTANT,
        borderValue=0,
    )


def warp_rects(rects, tf: Transform, size: int | None = None) -> np.ndarray:
    """Move rectangles with the transform. With ``size``, drop those whose centre leaves [0, size)."""
    r = R.as_rects(rects).copy()
    if len(r) == 0:
        return r
    c = affine_points(r[:, :2], tf.M)
    out = np.stack(
        [c[:, 0], c[:, 1], R.wrap_angle(r[:, 2] + tf.angle_deg), r[:, 3] * tf.scale, r[:, 4] * tf.scale], axis=1
    )
    if size is not None:
        keep = (out[:, 0] >= -0.5) & (out[:, 0] < size - 0.5) & (out[:, 1] >= -0.5) & (out[:, 1] < size - 0.5)
        out = out[keep]
    return out


def unwarp_rects(rects, tf: Transform) -> np.ndarray:
    """Rectangles in output pixels back to source pixels."""
    r = R.as_rects(rects).copy()
    if len(r) == 0:
        return r
    Mi = tf.inverse()
    c = affine_points(r[:, :2], Mi)
    return np.stack(
        [c[:, 0], c[:, 1], R.wrap_angle(r[:, 2] - tf.angle_deg), r[:, 3] / tf.scale, r[:, 4] / tf.scale], axis=1
    )
