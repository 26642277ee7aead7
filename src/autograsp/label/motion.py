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

from autograsp.core.exact import affine_points, linear_points, mat2_vec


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
        moved = linear_points(corners - c, _rot(self.rot_deg)) + c + [self.dx_px, self.dy_px]
        return float(np.linalg.norm(moved - corners, axis=1).max())

    def matrix(self, width: int, height: int) -> np.ndarray:
        """2x3 float64 affine A with x' = A [x, y, 1]^T (frame a pixel -> frame b pixel)."""
        c = np.array([(width - 1) / 2, (height - 1) / 2])
        R = _rot(self.rot_deg)
        return np.hstack([R, (c + [self.dx_px, self.dy_px] - mat2_vec(R, c))[:, None]])


def _rot(deg: float) -> np.ndarray:
    t = np.deg2rad(deg)
    return np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]])


def _fill_holes(depth: np.ndarray, sigma: float = 3.0) -> np.ndarray:
    """Depth with holes (0) filled by the mean of their neighbourhood's readings (normalised convolution,
    a Gaussian of ``sigma`` px)."""
    d = np.asarray(depth, np.float32)
    ok = (d > 0).astype(np.float32)
    num = cv2.GaussianBlur(d * ok, (0, 0), sigma)
    den = cv2.GaussianBlur(ok, (0, 0), sigma)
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


def _features(rgb: np.ndarray, depth: np.ndarray, factor: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Grey level (float32) and clipped depth-gradient magnitude (float32) of one frame, at full resolution
    or reduced ``factor`` times (grey by area averaging, depth by nearest neighbour, so holes stay holes)."""
    rgb = np.asarray(rgb)
    grey = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY) if rgb.ndim == 3 else rgb
    depth = np.asarray(depth, np.float32)
    if factor > 1:
        size = _level_size(depth.shape, factor)
        grey = cv2.resize(grey, size, interpolation=cv2.INTER_AREA)
        depth = cv2.resize(depth, size, interpolation=cv2.INTER_NEAREST)
    grey = cv2.GaussianBlur(grey.astype(np.float32), (0, 0), 1.0)
    d = _fill_holes(depth, max(3.0 / factor, 1.0))
    gx = cv2.Sobel(d, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(d, cv2.CV_32F, 0, 1, ksize=3)
    g = np.hypot(gx, gy)
    top = float(np.percentile(g, 99)) if g.size else 0.0
    g = np.minimum(g, top) if top > 0 else g  # depth edges would dominate otherwise
    return grey, cv2.GaussianBlur(g, (0, 0), 1.0)


def _ecc(
    a: np.ndarray, b: np.ndarray, mask: np.ndarray, init: np.ndarray, iterations: int, eps: float
) -> tuple[np.ndarray, float] | None:
    warp = init.astype(np.float32).copy()
    crit = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, iterations, eps)
    try:
        cc, warp = cv2.findTransformECC(a, b, warp, cv2.MOTION_EUCLIDEAN, crit, mask.astype(np.uint8), 5)
    except cv2.error:
        return None
    return warp.astype(np.float64), float(cc)


def _level_size(shape, factor: int) -> tuple[int, int]:
    """(width, height) of pyramid level ``factor`` of an (H, W) frame."""
    H, W = shape[:2]
    return max(W // factor, 16), max(H // factor, 16)


def _warp_to_motion(warp: np.ndarray, width: int, height: int, scale: float = 1.0, score: float = 0.0) -> Motion:
    """An ECC warp (2x3, template -> input pixels) of a width x height level as a :class:`Motion`, its shift
    multiplied by ``scale`` (the level's reduction: the motion in full-resolution px; module docstring)."""
    c = np.array([(width - 1) / 2, (height - 1) / 2])
    R = warp[:, :2]
    rot = float(np.rad2deg(np.arctan2(R[1, 0], R[0, 0])))
    t = warp[:, 2] - c + mat2_vec(R, c)
    return Motion(float(t[0]) * scale, float(t[1]) * scale, rot, float(np.clip(score, 0.0, 1.0)))


def _motion_to_warp(m: Motion, width: int, height: int, scale: float = 1.0) -> np.ndarray:
    """Inverse of :func:`_warp_to_motion`: the 2x3 warp of a full-resolution motion on a level ``scale``
    times smaller."""
    return Motion(m.dx_px / scale, m.dy_px / scale, m.rot_deg, m.score).matrix(width, height)


class Pyramid:
    """The registration features (grey, depth gradient) of a pair at levels reduced 1, 2, 4 ... times, each
    computed once, when first asked for (:func:`coarse_shift`, :func:`estimate_motion_pyramid`)."""

    def __init__(self, rgb_a, rgb_b, depth_a, depth_b):
        H, W = np.asarray(depth_a).shape[:2]
        for name, im in (("rgb_b", rgb_b), ("depth_b", depth_b), ("rgb_a", rgb_a)):
            if np.asarray(im).shape[:2] != (H, W):
                raise ValueError(f"{name} is {np.asarray(im).shape[:2]}, depth_a {(H, W)}: frames differ in size")
        self.frames = (rgb_a, rgb_b, depth_a, depth_b)
        self.shape = (H, W)
        self._levels: dict[int, tuple] = {}

    def level(self, factor: int):
        """((grey_a, grad_a), (grey_b, grad_b), scale): the features at reduction ``factor`` and the exact
        ratio of the full width to the level's."""
        if factor not in self._levels:
            ra, rb, da, db = self.frames
            fa, fb = _features(ra, da, factor), _features(rb, db, factor)
            self._levels[factor] = (fa, fb, self.shape[1] / fa[0].shape[1])
        return self._levels[factor]

    def depth(self, factor: int, which: int) -> np.ndarray:
        """Depth of frame a (``which`` 0) or b (1) at reduction ``factor``, nearest neighbour (holes stay 0)."""
        d = np.asarray(self.frames[2 + which], np.float32)
        if factor == 1:
            return d
        return cv2.resize(d, _level_size(d.shape, factor), interpolation=cv2.INTER_NEAREST)


def _use_at(exclude: np.ndarray | None, size: tuple[int, int], grow_px: int = 0) -> np.ndarray:
    """Pixels of a level of ``size`` (w, h) that register: those none of whose full-resolution pixels is in
    ``exclude`` grown by ``grow_px`` full-resolution px (grown at the level, a disc of ``grow_px`` / the
    level's reduction, rounded up: the cost of a level, not of the frame)."""
    if exclude is None:
        return np.ones(size[::-1], bool)
    ex = cv2.resize(np.asarray(exclude, np.uint8), size, interpolation=cv2.INTER_AREA) > 0
    if grow_px > 0:
        r = int(np.ceil(grow_px * size[0] / exclude.shape[1]))
        ex = cv2.dilate(ex.view(np.uint8), cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1,) * 2)) > 0
    return ~ex


def coarse_shift(pyr: Pyramid, factor: int = 4) -> Motion:
    """The image shift of the whole frame by phase correlation at reduction ``factor`` (grey and depth
    gradient; the one with the stronger peak), in full-resolution px; ``score`` is the peak's response.

    A few ten-thousand pixels and no iteration: the cheap first look at a pair that says whether the camera
    may have moved (the removed object vanishes rather than moves, and barely shifts the peak)."""
    fa, fb, scale = pyr.level(factor)
    h, w = fa[0].shape
    window = cv2.createHanningWindow((w, h), cv2.CV_64F)
    use = np.ones((h, w), bool)
    best = None
    for a, b in zip(fa, fb):
        (sx, sy), response = cv2.phaseCorrelate(
            _standardise(a, use).astype(np.float64), _standardise(b, use).astype(np.float64), window
        )
        if best is None or response > best[2]:
            best = (sx, sy, response)
    return Motion(best[0] * scale, best[1] * scale, 0.0, float(np.clip(best[2], 0.0, 1.0)))


def _register_level(
    pyr: Pyramid,
    factor: int,
    use_full: np.ndarray | None,
    init: Motion | None,
    iterations: int,
    eps: float,
    features=(0, 1),
    grow_px: int = 0,
) -> tuple[Motion, int] | None:
    """ECC at one level from ``init`` (None: phase correlation there), on the features named (0 grey,
    1 depth gradient), the better kept: (motion in full-resolution px, the feature) or None."""
    fa, fb, scale = pyr.level(factor)
    h, w = fa[0].shape
    use = _use_at(use_full, (w, h), grow_px)
    if use.sum() < 0.01 * h * w:
        return None
    best = None
    window = None
    for i in features:
        sa, sb = _standardise(fa[i], use), _standardise(fb[i], use)
        if init is None:
            if window is None:
                window = cv2.createHanningWindow((w, h), cv2.CV_64F)
            (sx, sy), _ = cv2.phaseCorrelate(sa.astype(np.float64), sb.astype(np.float64), window)
            warp0 = np.array([[1, 0, sx], [0, 1, sy]], np.float64)
        else:
            warp0 = _motion_to_warp(init, w, h, scale)
        res = _ecc(sa, sb, use, warp0, iterations, eps)
        if res is None or not _plausible(res[0], warp0, w, h):
            continue
        if best is None or res[1] > best[0].score:
            best = (_warp_to_motion(res[0], w, h, scale, res[1]), i)
    return best


MAX_ECC_STEP = 0.05  # ECC that moves the frame's corners by more than this share of its width from its start
# has run off (a scene with little texture at that level): its result is dropped


def _plausible(warp: np.ndarray, start: np.ndarray, w: int, h: int) -> bool:
    """Whether an ECC result stays near its start: no corner of the w x h level moved by more than
    ``MAX_ECC_STEP`` of the width (the start comes from the phase correlation or the coarser level)."""
    corners = np.array([[0, 0], [w - 1, 0], [0, h - 1], [w - 1, h - 1]], float)
    step = affine_points(corners, warp - start)
    return bool(np.isfinite(step).all() and np.abs(step).max() <= MAX_ECC_STEP * w)


def pyramid_levels(width: int, coarsest_px: int = 128) -> tuple[int, ...]:
    """The reductions to register at, coarse to fine: the coarsest leaves the frame at least ``coarsest_px``
    wide (4 for 640 px, 2 for 320 px, 1 below 256 px), then each half of the one before, down to the full
    resolution (1)."""
    f = 4
    while f > 1 and width // f < coarsest_px:
        f //= 2
    levels = [f]
    while levels[-1] > 1:
        levels.append(levels[-1] // 2)
    return tuple(levels)


def estimate_motion_pyramid(
    pyr: Pyramid,
    exclude_mask: np.ndarray | None = None,
    *,
    levels=(4, 2),
    iterations=(30, 20),
    eps: float = 1e-4,
    stop_px: float = 0.0,
    grow_px: int = 0,
) -> Motion:
    """The camera's image motion coarse to fine: the phase-correlation shift of the whole frame at the
    coarsest level (:func:`coarse_shift`), then ECC level by level, each from the level before, over the
    pixels outside ``exclude_mask`` (the whole frame where less than 1 % is left), on the grey image, or on the
    depth gradient where grey does not converge or correlates below 0.5 (a scene without texture).

    ECC at 1/4 of a 640x480 frame settles the motion to a few hundredths of a pixel of its level: a still
    camera reads below 0.5 px there (the median pair of the default data 0.05 px), where the finer levels
    would add nothing a nearest-neighbour warp could show.

    Parameters
    ----------
    pyr : Pyramid
        The pair's features.
    exclude_mask : (H, W) bool ndarray, optional
        What changed (the removed object and a margin), in full-resolution px ...
    grow_px : int
        ... grown by this many full-resolution px (at each level).
    levels, iterations
        Reductions from coarse to fine and ECC's iteration limit at each.
    eps : float
        ECC's convergence (change of the warp's parameters).
    stop_px : float
        Stop after a level whose motion moves no pixel by this much (px; 0: all levels).

    Returns
    -------
    Motion
        In full-resolution px; the coarse phase-correlation shift (score 0) when ECC fails at the first level.
    """
    mo = coarse_shift(pyr, levels[0])
    mo = Motion(mo.dx_px, mo.dy_px, 0.0, 0.0)
    H, W = pyr.shape
    feature = None
    for f, it in zip(levels, iterations):
        res = None
        for ex in (exclude_mask, None) if exclude_mask is not None else (None,):
            for feats in ((feature,),) if feature is not None else ((0,), (1,)):
                r = _register_level(pyr, f, ex, mo, it, eps, feats, grow_px if ex is not None else 0)
                if r is not None and (res is None or r[0].score > res[0].score):
                    res = r
                if res is not None and res[0].score >= 0.5:
                    break
            if res is not None:
                break
        if res is None:
            break
        mo, feature = res
        if mo.max_displacement_px(W, H) < stop_px:
            break
    return mo


def warp_to(frame: np.ndarray, motion: Motion, interpolation: int = cv2.INTER_LINEAR) -> np.ndarray:
    """Frame b resampled onto frame a's pixels: out(x) = frame(x') (module docstring), 0 outside frame b.

    Parameters
    ----------
    frame : ndarray, shape (H, W) or (H, W, C)
        Frame b (RGB, depth or a mask); the dtype is kept.
    motion : Motion
        From :func:`estimate_motion_pyramid` (frame a -> frame b).
    interpolation : int
        OpenCV flag; use ``cv2.INTER_NEAREST`` for depth (no blend of foreground and background, holes
        stay 0) and masks.
    """
    frame = np.asarray(frame)
    H, W = frame.shape[:2]
    A = motion.matrix(W, H)
    return cv2.warpAffine(
        frame, A, (W, H), flags=interpolation | cv2.WARP_INVERSE_MAP, borderMode=cv2.BORDER_CONSTANT, borderValue=0
    )
