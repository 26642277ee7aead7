"""Camera motion between two frames, by registration over what did not change.

A bumped camera moves the whole static scene in the image; a removed object changes one region. The
motion is therefore measured by registering the frames over the pixels outside the change (the removed
object and a margin): OpenCV phase correlation (Hanning window) for the coarse shift, then ECC
(``cv2.findTransformECC``, ``MOTION_EUCLIDEAN``) for the sub-pixel shift and the rotation, on the grey
image and on the depth gradient, keeping the better of the two.

Motion convention: a scene point at pixel x in frame a appears in frame b at

    x' = R(rot_deg) (x - c) + c + (dx_px, dy_px),   c = ((W - 1) / 2, (H - 1) / 2)

pixels x right, y down, ``rot_deg`` from +x toward +y (clockwise on screen). :func:`warp_to` resamples
frame b at x' for every x: frame b seen from frame a's camera.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(frozen=True)
class Motion:
    """Image motion of the static scene from frame a to frame b (module docstring for the convention).

    Attributes
    ----------
    dx_px, dy_px : float
        Shift in px (x right, y down).
    rot_deg : float
        Rotation about the image centre in degrees, from +x toward +y.
    score : float
        Quality of the registration in [0, 1]: ECC's correlation coefficient over the static pixels (or the
        phase-correlation peak response when ECC did not converge). Below about 0.5 the motion is unreliable.
    """

    dx_px: float
    dy_px: float
    rot_deg: float
    score: float

    @property
    def shift_px(self) -> float:
        """Length of the shift in px."""
        return float(np.hypot(self.dx_px, self.dy_px))

    def max_displacement_px(self, width: int, height: int) -> float:
        """Largest displacement of any pixel of a width x height frame (shift plus rotation at the corners)."""
        c = np.array([(width - 1) / 2, (height - 1) / 2])
        corners = np.array([[0, 0], [width - 1, 0], [0, height - 1], [width - 1, height - 1]], float)
        moved = (corners - c) @ _rot(self.rot_deg).T + c + [self.dx_px, self.dy_px]
        return float(np.linalg.norm(moved - corners, axis=1).max())

    def matrix(self, width: int, height: int) -> np.ndarray:
        """2x3 float64 affine A with x' = A [x, y, 1]^T (frame a pixel -> frame b pixel)."""
        c = np.array([(width - 1) / 2, (height - 1) / 2])
        R = _rot(self.rot_deg)
        return np.hstack([R, (c + [self.dx_px, self.dy_px] - R @ c)[:, None]])


def _rot(deg: float) -> np.ndarray:
    t = np.deg2rad(deg)
    return np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]])


def _fill_holes(depth: np.ndarray) -> np.ndarray:
    """Depth with holes (0) filled by the mean of their neighbourhood's readings (normalised convolution)."""
    d = np.asarray(depth, np.float32)
    ok = (d > 0).astype(np.float32)
    num = cv2.GaussianBlur(d * ok, (0, 0), 3)
    den = cv2.GaussianBlur(ok, (0, 0), 3)
    fill = np.divide(num, den, out=np.zeros_like(num), where=den > 1e-3)
    return np.where(ok > 0, d, fill)


def _standardise(img: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Zero mean, unit spread over ``mask``; 0 outside it (so masked pixels carry no signal)."""
    v = img[mask]
    if v.size < 2 or float(v.std()) == 0:
        return np.zeros(img.shape, np.float32)
    out = ((img - v.mean()) / v.std()).astype(np.float32)
    out[~mask] = 0
    return out


def _features(rgb: np.ndarray, depth: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Grey level (float32) and clipped depth-gradient magnitude (float32) of one frame."""
    rgb = np.asarray(rgb)
    grey = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY) if rgb.ndim == 3 else rgb
    grey = cv2.GaussianBlur(grey.astype(np.float32), (0, 0), 1.0)
    d = _fill_holes(depth)
    gx = cv2.Sobel(d, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(d, cv2.CV_32F, 0, 1, ksize=3)
    g = np.hypot(gx, gy)
    top = float(np.percentile(g, 99)) if g.size else 0.0
    g = np.minimum(g, top) if top > 0 else g  # depth edges would dominate otherwise
    return grey, cv2.GaussianBlur(g, (0, 0), 1.0)


def _ecc(a: np.ndarray, b: np.ndarray, mask: np.ndarray, init: np.ndarray, iterations: int,
         eps: float) -> tuple[np.ndarray, float] | None:
    warp = init.astype(np.float32).copy()
    crit = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, iterations, eps)
    try:
        cc, warp = cv2.findTransformECC(a, b, warp, cv2.MOTION_EUCLIDEAN, crit, mask.astype(np.uint8), 5)
    except cv2.error:
        return None
    return warp.astype(np.float64), float(cc)


def estimate_motion(rgb_a: np.ndarray, rgb_b: np.ndarray, depth_a: np.ndarray, depth_b: np.ndarray,
                    exclude_mask: np.ndarray | None = None, *, margin_px: int = 10, iterations: int = 100,
                    eps: float = 1e-6) -> Motion:
    """The camera's image motion from frame a to frame b over the pixels that did not change.

    Parameters
    ----------
    rgb_a, rgb_b : ndarray, shape (H, W, 3), uint8
        Colour frames (RGB order); greyscale (H, W) also works.
    depth_a, depth_b : ndarray, shape (H, W), float
        Depth in metres, 0 = no reading.
    exclude_mask : ndarray, shape (H, W), bool, optional
        What changed (the removed object's region, in either frame); it and ``margin_px`` around it take
        no part. None: every pixel.
    margin_px : int
        Growth of ``exclude_mask`` in px (the removed object's shadow and edge pixels).
    iterations, eps
        ECC's stopping criteria.

    Returns
    -------
    Motion
        dx, dy (px), rotation (degrees) and score (ECC correlation in [0, 1]).

    Raises
    ------
    ValueError
        Frames of different sizes, or fewer than 1 % of the pixels left to register on.
    """
    H, W = np.asarray(depth_a).shape[:2]
    for name, im in (("rgb_b", rgb_b), ("depth_b", depth_b), ("rgb_a", rgb_a)):
        if np.asarray(im).shape[:2] != (H, W):
            raise ValueError(f"{name} is {np.asarray(im).shape[:2]}, depth_a {(H, W)}: frames differ in size")
    use = np.ones((H, W), bool)
    if exclude_mask is not None:
        ex = np.asarray(exclude_mask, bool)
        if margin_px > 0:
            ker = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * margin_px + 1,) * 2)
            ex = cv2.dilate(ex.astype(np.uint8), ker) > 0
        use &= ~ex
    if use.sum() < 0.01 * H * W:
        raise ValueError(f"only {int(use.sum())} of {H * W} pixels left outside the change: cannot register")
    ga, da = _features(rgb_a, depth_a)
    gb, db = _features(rgb_b, depth_b)
    window = cv2.createHanningWindow((W, H), cv2.CV_32F)
    c = np.array([(W - 1) / 2, (H - 1) / 2])
    best: tuple[np.ndarray, float] | None = None
    fallback = None
    for fa, fb in ((ga, gb), (da, db)):
        sa, sb = _standardise(fa, use), _standardise(fb, use)
        (sx, sy), response = cv2.phaseCorrelate(sa.astype(np.float64), sb.astype(np.float64), window.astype(np.float64))
        init = np.array([[1, 0, sx], [0, 1, sy]], np.float64)
        if fallback is None or response > fallback[1]:
            fallback = (init, float(response))
        # ECC's mask is on the template (frame a); pixels excluded there are excluded everywhere
        res = _ecc(sa, sb, use, init, iterations, eps)
        if res is not None and (best is None or res[1] > best[1]):
            best = res
    warp, score = best if best is not None else fallback
    R = warp[:, :2]
    rot = float(np.rad2deg(np.arctan2(R[1, 0], R[0, 0])))
    t = warp[:, 2] - c + R @ c
    return Motion(float(t[0]), float(t[1]), rot, float(np.clip(score, 0.0, 1.0)))


def warp_to(frame: np.ndarray, motion: Motion, interpolation: int = cv2.INTER_LINEAR) -> np.ndarray:
    """Frame b resampled onto frame a's pixels: out(x) = frame(x') (module docstring), 0 outside frame b.

    Parameters
    ----------
    frame : ndarray, shape (H, W) or (H, W, C)
        Frame b (RGB, depth or a mask); the dtype is kept.
    motion : Motion
        From :func:`estimate_motion` (frame a -> frame b).
    interpolation : int
        OpenCV flag; use ``cv2.INTER_NEAREST`` for depth (no blend of foreground and background, holes
        stay 0) and masks.
    """
    frame = np.asarray(frame)
    H, W = frame.shape[:2]
    A = motion.matrix(W, H)
    return cv2.warpAffine(frame, A, (W, H), flags=interpolation | cv2.WARP_INVERSE_MAP,
                          borderMode=cv2.BORDER_CONSTANT, borderValue=0)


def estimate_pair_motion(rgb_a: np.ndarray, rgb_b: np.ndarray, depth_a: np.ndarray, depth_b: np.ndarray,
                         change_threshold_m, *, margin_px: int = 10, min_static_share: float = 0.2) -> Motion:
    """Camera motion of a removal pair without knowing in advance what changed.

    Register the whole frame (the static scene dominates it), warp frame b back, take as changed what still
    differs by more than ``change_threshold_m``, and register again without it (grown by ``margin_px``).
    A moved camera changes most of the raw depth difference, so the change cannot be found before the
    motion is known; a removed object or a log that rolled a little would bias a registration that kept it.

    Parameters
    ----------
    rgb_a, rgb_b : ndarray, shape (H, W, 3), uint8
    depth_a, depth_b : ndarray, shape (H, W), float
        Metres, 0 = no reading.
    change_threshold_m : float or ndarray, shape (H, W)
        |depth difference| above this is a change, metres (e.g. ``NoiseEstimate.threshold_pair``).
    margin_px : int
        Growth of the change before it is excluded, px.
    min_static_share : float
        If less than this share of the frame is left outside the change, the first registration stands.

    Returns
    -------
    Motion
    """
    first = estimate_motion(rgb_a, rgb_b, depth_a, depth_b, None)
    back = warp_to(depth_b, first, cv2.INTER_NEAREST)
    a = np.asarray(depth_a, np.float32)
    changed = (a > 0) & (back > 0) & (np.abs(back - a) > change_threshold_m)
    if margin_px > 0:
        ker = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * margin_px + 1,) * 2)
        changed = cv2.dilate(changed.astype(np.uint8), ker) > 0
    if (~changed).mean() < min_static_share:
        return first
    return estimate_motion(rgb_a, rgb_b, depth_a, depth_b, changed, margin_px=0)
