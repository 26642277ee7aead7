"""The pure per-pair work of the labeller: one pair's mask and statistics, its camera motion, its grasp
rectangles and spine. Arrays in, arrays and dicts out; the loops over recordings, with their file
reading and writing, are in ``label/batch.py``.

Depth in metres (0 = no reading), pixel coordinates (x right, y down), areas in px and cm^2.
"""

from __future__ import annotations


import cv2
import numpy as np

from autograsp.config import DiffParams, GraspParams, RefineParams
from autograsp.io.images import BadInput
from autograsp.label.diff import pair_change
from autograsp.label.proposals import grasp_rects, jaw_px_from_depth, mask_hole, rim_rects
from autograsp.label.refine import RefinedMask, refine_mask
from autograsp.label.spine import Spine, fit_spine


MARGIN_M = 0.02  # metres around the mask's bounding box that still count as 'near the mask'


def px_area_cm2(depth_m, fx: float, fy: float | None = None):
    """Area (cm^2) that one pixel covers at depth ``depth_m`` (m): (z / fx) (z / fy) for focal lengths in px.

    ``fy`` None means square pixels (fy = fx); then the value is bit for bit (z / fx)^2.
    """
    z = np.asarray(depth_m, np.float64)
    return (z / fx) * (z / (fx if fy is None else fy)) * 1e4


def margin_px(depth_m: float, fx: float, fy: float | None = None) -> tuple[int, int]:
    """``MARGIN_M`` in px at ``depth_m`` (m) along x and y, for focal lengths ``fx``, ``fy`` (px; None: fx)."""
    z = max(depth_m, 1e-6)
    return int(round(MARGIN_M * fx / z)), int(round(MARGIN_M * (fx if fy is None else fy) / z))


def _median_valid(d: np.ndarray) -> float:
    v = d[d > 0]
    return float(np.median(v)) if len(v) else 0.0


MOVED_TOL_M = 0.01  # a moved surface is 'found again' where its depth agrees to this, m (after a common offset)
MOVED_NEW_SHARE = 0.2  # ... and on at least this share of the component's pixels where the after frame changed
MOVED_SAMPLES = 4000  # at most this many of a component's pixels are compared at each shift


def moved_away(
    before: np.ndarray,
    after: np.ndarray,
    comp: np.ndarray,
    max_px: int,
    match: float = 0.5,
    tol_m: float = MOVED_TOL_M,
    max_off_m: float = 0.04,
) -> tuple[float, float, int, int]:
    """Whether the after frame shows a component's before-surface again, moved by at most ``max_px``.

    A neighbour that rolls or slides when a log is taken leaves a second component of change: the strip it
    uncovered. The surface that lay there before (the neighbour's edge) is still there in the after frame, a
    little further on and perhaps a little lower, *where the after frame changed*; a second object taken is
    gone, and what lies below or beside it was there before too. Each shift (dx, dy) with
    0 < |(dx, dy)| <= ``max_px`` is tried, on a 2 px grid and then +-1 px around the best, with two shares of
    the component's pixels:

    - ``found``: its before-depth, moved by the shift, agrees with the after-depth to ``tol_m`` after their
      median offset, which must be at most ``max_off_m`` (the neighbour may lie a little lower; a surface far
      below is not the same one);
    - ``new``: of those, the ones that land where the after frame differs from the before frame by more than
      ``tol_m`` (the surface moved *there*; a log that lay there all along does not count).

    The best shift is the one with the most ``new`` among those with ``found >= match`` (else the most
    ``found``). Pixels without a reading, or moved off the frame, count against both. A surface whose
    relief (10th to 90th percentile of its depth) is below ``tol_m`` is flat: it would be found on anything
    flat (a box taken from a table), so it is never found (0, 0).

    Parameters
    ----------
    before, after : (H, W) float32 ndarray
        Depth in metres, 0 = no reading.
    comp : (H, W) bool ndarray
        The component's pixels.
    max_px : int
        The largest move tried, px (``refine.moved_max_m`` at the pair's depth).
    match : float
        ``found`` a shift needs to be preferred by ``new`` (``refine.moved_match``).
    tol_m : float
        Agreement of the depths, m.
    max_off_m : float
        The largest depth offset of the moved surface, m (``refine.moved_max_m``).

    Returns
    -------
    found, new : float
        The best shift's two shares, in [0, 1].
    dx, dy : int
        That shift, px (after = before moved by it).

    Examples
    --------
    A log (a half-cylinder of radius 10 px, 1 mm a px) rolled 6 px right and 5 mm lower: the strip it
    uncovered is found again, where the frame changed, at (6, 0). Taken away instead, what lies below is 1 cm
    farther than the log's top, beyond an offset of 5 mm: not found.

    >>> x = np.arange(60.0); bump = np.sqrt(np.clip(100 - (x - 25) ** 2, 0, None)) * 1e-3
    >>> z = np.tile(1 - bump, (40, 1)).astype(np.float32)
    >>> za = np.tile(1.005 - np.roll(bump, 6), (40, 1)).astype(np.float32); za[:, :14] = 1; za[:, 38:] = 1
    >>> comp = (za - z) > 0.004
    >>> found, new, dx, dy = moved_away(z, za, comp, 10, tol_m=0.001, max_off_m=0.005)
    >>> found > 0.9, new > 0.5, (dx, dy)
    (True, True, (6, 0))
    >>> gone = np.ones_like(z)
    >>> moved_away(z, gone, (gone - z) > 0.004, 10, tol_m=0.001, max_off_m=0.005)[:2]
    (0.0, 0.0)
    """
    H, W = before.shape
    ys, xs = np.nonzero(comp)
    if max_px < 1 or len(ys) == 0:
        return 0.0, 0.0, 0, 0
    if len(ys) > MOVED_SAMPLES:  # an even subsample, the same for a given component
        keep = np.linspace(0, len(ys) - 1, MOVED_SAMPLES).round().astype(np.int64)
        ys, xs = ys[keep], xs[keep]
    zb = before[ys, xs].astype(np.float32)
    read = zb[zb > 0]
    if len(read) == 0 or float(np.percentile(read, 90) - np.percentile(read, 10)) < tol_m:
        return 0.0, 0.0, 0, 0  # flatter than the tolerance: found 'again' on anything flat, so it says nothing

    def shares(shifts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        y2, x2 = ys[None, :] + shifts[:, 1:2], xs[None, :] + shifts[:, 0:1]
        inside = (y2 >= 0) & (y2 < H) & (x2 >= 0) & (x2 < W)
        y2, x2 = np.clip(y2, 0, H - 1), np.clip(x2, 0, W - 1)
        za, zb2 = after[y2, x2], before[y2, x2]
        ok = inside & (za > 0) & (zb[None, :] > 0)
        r = np.where(ok, za - zb[None, :], np.nan)
        with np.errstate(all="ignore"):
            off = np.nanmedian(r, axis=1, keepdims=True)
            found = ok & (np.abs(r - off) < tol_m) & (np.abs(off) <= max_off_m)
        new = found & (zb2 > 0) & (np.abs(za - zb2) > tol_m)
        return found.sum(axis=1) / len(ys), new.sum(axis=1) / len(ys)

    def best_of(shifts):
        f, n = shares(shifts)
        i = int(np.argmax(np.where(f >= match, 1.0 + n, f)))  # any shift with found >= match beats the rest
        return f[i], n[i], shifts[i]

    g = np.arange(-max_px, max_px + 1)
    grid = np.stack(np.meshgrid(g, g, indexing="xy"), -1).reshape(-1, 2)
    r2 = (grid**2).sum(1)
    grid = grid[(r2 > 0) & (r2 <= max_px * max_px)]
    coarse = grid[(grid[:, 0] % 2 == 0) & (grid[:, 1] % 2 == 0)]
    _, _, b = best_of(coarse if len(coarse) else grid)
    near = b[None, :] + np.stack(np.meshgrid([-1, 0, 1], [-1, 0, 1], indexing="xy"), -1).reshape(-1, 2)
    rn2 = (near**2).sum(1)
    f, n, s = best_of(near[(rn2 > 0) & (rn2 <= max_px * max_px)])
    return float(f), float(n), int(s[0]), int(s[1])


def settled_components(
    rm: RefinedMask,
    delta_m: np.ndarray,
    valid: np.ndarray,
    large_px: int,
    depth_ratio: float,
    rgb_ratio: float = 0.0,
    rgb_before: np.ndarray | None = None,
    rgb_after: np.ndarray | None = None,
    before: np.ndarray | None = None,
    after: np.ndarray | None = None,
    moved_px: int = 0,
    moved_match: float = 0.5,
    moved_off_m: float = 0.04,
) -> tuple[int, float, int]:
    """The large components of a refined change that are a neighbour that settled or moved, not a second object.

    When a log is taken, a neighbour it held may slide or drop a little: its old place changes too, as a
    second large component, and QA read it as two removals (``multiple_objects``). The two differ in what
    the change is. A removed object's depth grows by its own thickness (the surface falls back to what lay
    below) and its colour changes (something else shows); a neighbour that settled is still there: its
    depth grows by the centimetre or two it moved and its colour barely changes.

    Parameters
    ----------
    rm : RefinedMask
        :func:`autograsp.label.refine.refine_mask` of the pair (``refined``: every component).
    delta_m : (H, W) float ndarray
        after - before depth, m (:attr:`autograsp.label.change.Change.delta_m`).
    valid : (H, W) bool ndarray
        Both frames have a reading.
    large_px : int
        Area (px) from which a component is large (``refine.large_component_cm2`` at the pair's depth).
    depth_ratio : float
        A large component whose median depth change is below this x the kept component's has settled
        (``refine.settle_depth_ratio``); 0 turns the test off.
    rgb_ratio : float
        ... and, with both colour frames given, whose median colour change (sum of the absolute RGB
        differences, 0-765) is below this x the kept component's (``refine.settle_rgb_ratio``).
    rgb_before, rgb_after : (H, W, 3) uint8 ndarray, optional
        The colour frames; without them only the depth is judged.
    before, after : (H, W) float32 ndarray, optional
        The depth frames (m), for the moved test: a large component that did not settle but whose
        before-surface the after frame shows again, moved by at most ``moved_px``, on at least
        ``moved_match`` of its pixels and on ``MOVED_NEW_SHARE`` of them where the after frame changed
        (:func:`moved_away`), is a neighbour that rolled or slid.
    moved_px : int
        ``refine.moved_max_m`` in px at the pair's depth; 0 turns the moved test off.
    moved_match : float
        ``refine.moved_match``.
    moved_off_m : float
        The largest depth offset of a moved neighbour, m (``refine.moved_max_m``).

    Returns
    -------
    n_large : int
        Large components that are objects taken (the kept one included): ``rm.n_large_components`` less
        the settled ones.
    largest_share : float
        The kept component's share of the refined change without the settled components.
    n_settled : int
        Large components taken for a neighbour that settled or moved.

    Examples
    --------
    A removed log (depth +6 cm) and a neighbour 2 cm lower, both large: one object taken, one settled.

    >>> from autograsp.label.refine import refine_mask
    >>> delta = np.zeros((40, 60), np.float32); delta[5:15, 5:50] = 0.06; delta[25:35, 5:50] = 0.02
    >>> rm = refine_mask(delta > 0.01, 1, 1, 0.0, 100)
    >>> rm.n_large_components, settled_components(rm, delta, np.ones((40, 60), bool), 100, 0.4)
    (2, (1, 1.0, 1))
    """
    moved = moved_px > 0 and before is not None and after is not None
    if (depth_ratio <= 0 and not moved) or rm.n_large_components <= 1 or rm.area_px == 0:
        return rm.n_large_components, rm.largest_share, 0
    n, lab, st, _ = cv2.connectedComponentsWithStats(rm.refined, connectivity=8)
    kept = int(np.bincount(lab[rm.mask > 0]).argmax())
    colour = None
    if rgb_ratio > 0 and rgb_before is not None and rgb_after is not None:
        colour = np.abs(rgb_after.astype(np.int16) - rgb_before.astype(np.int16)).sum(axis=2)

    def change_of(i):
        m = lab == i
        v = m & valid
        dz = float(np.median(delta_m[v])) if v.any() else 0.0
        return dz, (float(np.median(colour[m])) if colour is not None else 0.0)

    dz0, c0 = change_of(kept)
    areas = st[1:, cv2.CC_STAT_AREA].astype(np.int64)
    settled = []
    for i in range(1, n):
        if i == kept or areas[i - 1] < large_px:
            continue
        dz, c = change_of(i)
        if depth_ratio > 0 and dz < depth_ratio * dz0 and (colour is None or c < rgb_ratio * c0):
            settled.append(i)
        elif moved:
            found, new, _, _ = moved_away(before, after, lab == i, moved_px, moved_match, max_off_m=moved_off_m)
            if found >= moved_match and new >= MOVED_NEW_SHARE:
                settled.append(i)
    total = int(areas.sum() - sum(areas[i - 1] for i in settled))
    return rm.n_large_components - len(settled), float(areas[kept - 1] / max(total, 1)), len(settled)


def mask_pair(
    before: np.ndarray,
    after: np.ndarray,
    diff: DiffParams,
    refine: RefineParams,
    fx: float,
    fy: float | None = None,
    change=None,
    rgb_before: np.ndarray | None = None,
    rgb_after: np.ndarray | None = None,
) -> tuple[RefinedMask, dict]:
    """The removed object's mask of one pair and the pair's statistics.

    Parameters
    ----------
    before, after : (H, W) float32 ndarray
        Depth in metres (0 = no reading) of frames k and k + 1.
    diff : autograsp.config.DiffParams
    refine : autograsp.config.RefineParams
        The ``diff`` and ``refine`` params.
    fx, fy : float
        Focal lengths, px: turn pixel areas into cm^2 at the depth they lie at (fy None: square pixels).
    change : tuple, optional
        ``label.diff.pair_change(before, after, diff)`` when the caller has computed it already.
    rgb_before, rgb_after : (H, W, 3) uint8 ndarray, optional
        The colour frames, for :func:`settled_components` (without them it judges the depth alone).

    Returns
    -------
    mask : RefinedMask
        :func:`autograsp.label.refine.refine_mask` of the grown pixels.
    stats : dict
        The PAIRS columns ``area_px`` ... ``quantum_m`` (:data:`autograsp.io.schemas.PAIRS`): areas in px and
        cm^2, bbox in px, shares in [0, 1] of the pixels with a reading in both frames (change that
        ``fill_unknown`` decided on pixels without one is not counted), depths and noise in metres.
    """
    if not np.any(before > 0):
        raise BadInput("no valid depth reading in the frame before")
    ch, noise, _ = change if change is not None else pair_change(before, after, diff)
    z_ref = _median_valid(before)
    large_px = max(int(round(refine.large_component_cm2 / px_area_cm2(z_ref, fx, fy))), 1)
    rm = refine_mask(
        ch.grew,
        refine.open_px,
        refine.close_px,
        refine.sigma,
        large_px,
        unread=((before <= 0) & (after > 0)) if refine.join_unread else None,
    )
    moved_px = int(round(refine.moved_max_m * fx / max(z_ref, 1e-6)))
    n_large, largest_share, n_settled = settled_components(
        rm,
        ch.delta_m,
        ch.valid,
        large_px,
        refine.settle_depth_ratio,
        refine.settle_rgb_ratio,
        rgb_before,
        rgb_after,
        before,
        after,
        moved_px,
        refine.moved_match,
        refine.moved_max_m,
    )
    n_valid = max(int(np.count_nonzero(ch.valid)), 1)
    # depth that came closer: an erosion drops single-pixel noise before counting; area in cm^2 at its depth
    shrunk = cv2.erode(ch.shrank.view(np.uint8), np.ones((3, 3), np.uint8)) > 0
    if refine.shrunk_min_width_m > 0:  # not the slivers a neighbour's slide leaves along its edges
        w_px = int(round(refine.shrunk_min_width_m * fx / max(z_ref, 1e-6)))
        if w_px > 1:
            k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (w_px, w_px))
            shrunk = cv2.morphologyEx(shrunk.view(np.uint8), cv2.MORPH_OPEN, k) > 0
    shrunk_cm2 = float(px_area_cm2(before[shrunk], fx, fy).sum())
    # change of either sign away from the mask: everything outside its bounding box grown by MARGIN_M
    x0, y0, x1, y1 = rm.bbox
    anychange = (ch.grew | ch.shrank) & ch.valid  # read pixels only, as the denominators
    n_any, n_in, n_valid_in, dmean, z_mask, area_cm2 = int(np.count_nonzero(anychange)), 0, 0, 0.0, z_ref, 0.0
    if rm.area_px:
        H, W = before.shape
        mx, my = margin_px(z_ref, fx, fy)
        ys, xs = slice(max(y0 - my, 0), min(y1 + my + 1, H)), slice(max(x0 - mx, 0), min(x1 + mx + 1, W))
        n_in = int(np.count_nonzero(anychange[ys, xs]))
        n_valid_in = int(np.count_nonzero(ch.valid[ys, xs]))
        crop = rm.mask[y0 : y1 + 1, x0 : x1 + 1] > 0
        sel = crop & ch.valid[y0 : y1 + 1, x0 : x1 + 1]
        dmean = float(ch.delta_m[y0 : y1 + 1, x0 : x1 + 1][sel].mean()) if sel.any() else 0.0
        zb = before[y0 : y1 + 1, x0 : x1 + 1][crop]
        z_mask = _median_valid(zb) or z_ref
        area_cm2 = float(rm.area_px * px_area_cm2(z_mask, fx, fy))
    stats = dict(
        area_px=rm.area_px,
        area_cm2=area_cm2,
        z_median_m=z_mask,
        bbox_x0=x0,
        bbox_y0=y0,
        bbox_x1=x1,
        bbox_y1=y1,
        n_components=rm.n_components,
        n_large_components=n_large,
        largest_share=largest_share,
        n_settled=n_settled,
        mean_depth_change_m=dmean,
        changed_share=float(np.count_nonzero(ch.grew & ch.valid) / n_valid),
        shrunk_share=float(np.count_nonzero(shrunk) / n_valid),
        shrunk_cm2=shrunk_cm2,
        outside_change_share=float((n_any - n_in) / max(n_valid - n_valid_in, 1)),
        noise_sigma_m=float(noise.sigma(np.array([z_ref]))[0]) if noise is not None else float("nan"),
        quantum_m=float(noise.quantum_m) if noise is not None else float("nan"),
    )
    return rm, stats


def _mismatch(before, after, threshold, keep) -> float:
    """Share of the pixels of ``keep`` valid in both frames whose depth differs by more than ``threshold``."""
    valid = keep & (before > 0) & (after > 0)
    n = int(np.count_nonzero(valid))
    if n == 0:
        return 0.0
    return float(np.count_nonzero(valid & (np.abs(after - before) > threshold)) / n)


VERIFY_GAIN = 0.75  # a registered motion must cut the depth mismatch away from the change by a quarter
UNSEEN_PX = 0.5  # a motion that moves no pixel by this much leaves a nearest-neighbour warp the identity
MIN_OVERLAP = 0.5  # a verified motion keeps at least this share of the read pixels in view
REGISTER_MARGIN_PX = 10  # the pair's change, grown by this (px), takes no part in the registration ...
MIN_STATIC_SHARE = 0.2  # ... unless less than this share of the frame is left (a moved camera changes every edge)


def register_pair(rgb_before, rgb_after, before, after, threshold, exclude=None, change=None):
    """Camera motion between the two frames of a pair, by registration of what did not change
    (:func:`autograsp.label.motion.estimate_motion_pyramid`), verified on the depth.

    A registration always returns some motion, also where the scene gives it little to hold on to (an almost
    empty table, a large removal): a motion counts only when warping by it cuts the share of pixels whose
    depth disagrees beyond the noise by at least a quarter (a camera that also translates shows parallax that
    a 2-D motion leaves), away from the change (``exclude``, e.g. the removed object's mask grown
    by a margin). A still camera's registration jitter and a failed registration then read as 0 px.

    Coarse to fine, for speed: the registration at a quarter of the frame's size comes first; a motion that
    moves no pixel by ``UNSEEN_PX`` there cannot be verified (the nearest-neighbour warp of a still camera's
    jitter is the identity, and cuts no mismatch), so the pair stops there with 0 px; the others (a tenth of
    the default data's pairs, and every bumped one) are registered at half size and verified at full
    resolution.

    Parameters
    ----------
    rgb_before, rgb_after : (H, W, 3) uint8 ndarray
    before, after : (H, W) float32 ndarray
        Depth in metres, 0 = no reading.
    threshold : callable, float or ndarray
        |depth difference| above this is a change, metres: ``threshold(z_before, z_after)`` (the third value
        of :func:`autograsp.label.diff.pair_change`), or a number or an (H, W) map.
    exclude : (H, W) bool ndarray, optional
        The removed object and a margin: no part of the registration or the verification.
    change : autograsp.label.change.Change, optional
        The pair's change (``before`` to ``after`` at ``threshold``): its mismatch at rest comes free, and
        all of it, grown by ``REGISTER_MARGIN_PX``, takes no part in the registration instead of ``exclude``
        (unless less than ``MIN_STATIC_SHARE`` of the frame is left).

    Returns
    -------
    stats dict: motion_px (largest displacement of a pixel, 0 when not verified), motion_fit_px (what the
    registration found), motion_dx_px, motion_dy_px, motion_rot_deg, motion_corrected (False: the PAIRS column
    of the removed ``motion.correct``)
    """
    from autograsp.label.motion import Pyramid, _use_at, estimate_motion_pyramid, pyramid_levels, warp_to

    def thr_fn(zb, za):  # the paper method has no threshold in metres: 2 cm
        t = threshold(zb, za) if callable(threshold) else threshold
        return t if np.ndim(t) or np.isfinite(t) else 0.02

    H, W = before.shape
    keep = np.ones(before.shape, bool) if exclude is None else ~exclude
    pyr = Pyramid(rgb_before, rgb_after, before, after)
    levels = pyramid_levels(W)
    reg_exclude, grow = exclude, 0
    if change is not None:  # anything else that changed (a neighbour that rolled) would bias it too
        moved = (change.grew | change.shrank) & change.valid  # the removed object's change included
        fa = pyr.level(levels[0])[0][0]  # the static share as the coarsest level sees it, the change grown there
        if _use_at(moved, fa.shape[::-1], REGISTER_MARGIN_PX).mean() >= MIN_STATIC_SHARE:
            reg_exclude, grow = moved, REGISTER_MARGIN_PX  # else a moved camera changed everything: the mask only
    mo = estimate_motion_pyramid(
        pyr, reg_exclude, levels=levels, iterations=(30, 20, 10)[-len(levels) :], stop_px=UNSEEN_PX, grow_px=grow
    )
    fit = float(mo.max_displacement_px(W, H))
    warped, verified = after, False
    if fit >= UNSEEN_PX:
        if change is not None:
            n_keep = int(np.count_nonzero(change.valid & keep))
            moved = (change.grew | change.shrank) & change.valid & keep
            e_id = float(np.count_nonzero(moved) / n_keep) if n_keep else 0.0
        else:
            e_id = _mismatch(before, after, thr_fn(before, after), keep)
        warped = warp_to(after, mo, cv2.INTER_NEAREST)
        e_w = _mismatch(before, warped, thr_fn(before, warped), keep)
        # a motion that warps most of the frame out of view leaves few pixels to disagree on: not a proof
        overlap = np.count_nonzero(keep & (before > 0) & (warped > 0)) / max(
            np.count_nonzero(keep & (before > 0) & (after > 0)), 1
        )
        verified = e_w < VERIFY_GAIN * e_id and overlap >= MIN_OVERLAP
    mpx = fit if verified else 0.0
    return dict(
        motion_px=mpx,
        motion_fit_px=fit,
        motion_dx_px=float(mo.dx_px),
        motion_dy_px=float(mo.dy_px),
        motion_rot_deg=float(mo.rot_deg),
        motion_corrected=False,
    )


def grown_region(mask: np.ndarray, mx: int, my: int) -> np.ndarray:
    """``mask`` dilated by an ellipse of half-axes ``mx``, ``my`` px: (H, W) bool. The dilation runs on the
    bounding box of the mask's pixels grown by the margin: the same result as on the whole frame, for the
    cost of a crop."""
    ker = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * mx + 1, 2 * my + 1))
    m = mask.astype(np.uint8)
    pts = cv2.findNonZero(m)
    out = np.zeros(m.shape, bool)
    if pts is None:
        return out
    H, W = m.shape
    x, y, w, h = cv2.boundingRect(pts)
    ys, xs = slice(max(y - my, 0), min(y + h + my, H)), slice(max(x - mx, 0), min(x + w + mx, W))
    out[ys, xs] = cv2.dilate(m[ys, xs], ker, borderType=cv2.BORDER_CONSTANT, borderValue=0) > 0
    return out


def label_pair(
    before: np.ndarray,
    after: np.ndarray,
    rgb_before: np.ndarray,
    rgb_after: np.ndarray,
    diff: DiffParams,
    refine: RefineParams,
    fx: float,
    fy: float | None = None,
    change=None,
):
    """One pair labelled from its arrays: the change, the mask and the camera motion verified away from the
    mask (grown by MARGIN_M at its depth).

    Parameters
    ----------
    before, after : (H, W) float32 ndarray
        Depth in metres of frames k and k + 1, 0 = no reading; ``before`` has at least one reading.
    rgb_before, rgb_after : (H, W, 3) uint8 ndarray
        The colour frames (the registration uses them).
    diff, refine : autograsp.config.DiffParams, RefineParams
        The ``diff`` and ``refine`` params.
    fx, fy : float
        Focal lengths, px (fy None: square pixels).
    change : tuple, optional
        ``label.diff.pair_change(before, after, diff)`` when the caller has computed it already.

    Returns
    -------
    mask : RefinedMask
        As :func:`mask_pair`.
    stats : dict
        The mask's PAIRS columns (:func:`mask_pair`).
    motion_stats : dict
        The motion PAIRS columns (:func:`register_pair`).
    """
    change = pair_change(before, after, diff) if change is None else change
    rm, stats = mask_pair(
        before, after, diff, refine, fx, fy, change=change, rgb_before=rgb_before, rgb_after=rgb_after
    )
    mx, my = margin_px(stats["z_median_m"], fx, fy)
    exclude = grown_region(rm.refined > 0, mx, my)
    mstats = register_pair(rgb_before, rgb_after, before, after, change[2], exclude, change[0])
    return rm, stats, mstats


def grasp_pair(mask: np.ndarray, bbox, depth_before: np.ndarray | None, fx: float | None, grasps: GraspParams):
    """Grasp rectangles of one mask and its spine statistics.

    Parameters
    ----------
    mask : (H, W) uint8 ndarray
        1 = the removed object.
    bbox : tuple of 4 int or None
        (x0, y0, x1, y1) inclusive px of the mask; None computes it.
    depth_before : (H, W) float32 ndarray or None
        Depth in metres of the frame before, to convert ``grasps.jaw_width_m`` to px; None (or no ``fx``)
        uses ``grasps.jaw_width_px``.
    fx : float or None
        Focal length, px.
    grasps : autograsp.config.GraspParams
        The ``grasps`` params.

    Returns
    -------
    rects : (N, 5) float64 ndarray
        ``x, y, theta, w, h`` (px, degrees), rows with a non-finite value dropped; (0, 5) without a spine.
    spine : dict
        The SPINES columns but ``pair_id`` (:data:`autograsp.io.schemas.SPINES`), lengths in px.
    """
    sp = fit_spine(mask, bbox, scale=grasps.skeleton_scale)
    empty = dict(
        spine_x0=np.nan,
        spine_y0=np.nan,
        spine_x1=np.nan,
        spine_y1=np.nan,
        spine_length_px=0.0,
        spine_length_cm=0.0,
        skeleton_px=0,
        n_rects=0,
        h_median_px=np.nan,
        elongation=0.0,
        compact=False,
        border_dropped=0,
        rim=False,
    )
    if sp is None:
        return np.zeros((0, 5)), empty
    sp, compact = compact_spine(mask, sp)
    if depth_before is not None and fx:
        jaw = jaw_px_from_depth(depth_before, mask, grasps.jaw_width_m, fx)
    else:
        jaw = float(grasps.jaw_width_px)
    hole = mask_hole(mask, bbox) if grasps.hollow == "rim" else None
    if hole is not None:  # a bowl or cup: by its rim, not across its hollow
        rects, dropped = rim_rects(mask, hole, grasps.per_object, grasps.open_margin, jaw), 0
    else:
        rects, dropped = grasp_rects(
            mask,
            sp,
            grasps.per_object,
            grasps.spread,
            grasps.end_margin,
            grasps.open_margin,
            jaw,
            border=grasps.border,
            return_dropped=True,
        )
    rects = rects[np.isfinite(rects).all(axis=1)]
    hmed = float(np.median(rects[:, 4])) if len(rects) else np.nan
    z = _median_valid(depth_before[mask > 0]) if depth_before is not None else 0.0
    length_cm = sp.length * z / fx * 100 if (z and fx) else float("nan")
    return rects, dict(
        spine_x0=sp.p0[0],
        spine_y0=sp.p0[1],
        spine_x1=sp.p1[0],
        spine_y1=sp.p1[1],
        spine_length_px=sp.length,
        spine_length_cm=length_cm,
        skeleton_px=sp.skeleton_px,
        n_rects=len(rects),
        h_median_px=hmed,
        elongation=sp.length / hmed if hmed and hmed > 0 else 0.0,
        compact=compact,
        border_dropped=dropped,
        rim=hole is not None,
    )


COMPACT_ASPECT = 1.5  # a mask whose minimum-area rectangle is less elongated than this is compact


def compact_spine(mask: np.ndarray, spine):
    """For a compact mask (a box, a bowl: its minimum-area rectangle's sides within COMPACT_ASPECT of each
    other, or a skeleton line shorter than the object is wide) the Lee skeleton is a cross, a point or a stub
    and its line fit says little: use the rectangle's long axis instead, so the grasps close across the
    shorter extent. Elongated masks (logs) keep their spine.

    Returns
    -------
    (Spine, bool compact)
    """
    pts = cv2.findNonZero(mask.astype(np.uint8))
    if pts is None or len(pts) < 5:
        return spine, False
    (cx, cy), (w, h), ang = cv2.minAreaRect(pts)
    if min(w, h) <= 0 or (max(w, h) / min(w, h) >= COMPACT_ASPECT and spine.length >= min(w, h)):
        return spine, False
    t = np.deg2rad(ang if w >= h else ang + 90.0)
    d = np.array([np.cos(t), np.sin(t)])
    half = max(w, h) / 2
    c = np.array([cx, cy])
    return Spine(c - half * d, c + half * d, spine.skeleton_px, spine.skeleton_xy), True
