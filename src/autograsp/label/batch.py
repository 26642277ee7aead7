"""Labelling over recordings: the I/O edge around the pure per-pair functions.

Work is split by sequence (each depth frame is decoded once and shared by its two pairs), sequences go
to worker processes, and results are merged in sequence order, so outputs do not depend on the number
of workers. The masks and grasps stages and ``autograsp label`` run these same functions.

Tables: ``data/pairs.parquet`` (:data:`autograsp.io.schemas.PAIRS`), ``data/grasps.parquet``
(:data:`~autograsp.io.schemas.GRASPS`) and ``data/spines.parquet`` (:data:`~autograsp.io.schemas.SPINES`).
"""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import cv2
import numpy as np
import pandas as pd

from autograsp import rect as R
from autograsp.config import DiffParams, GraspParams, MotionParams, RefineParams
from autograsp.io import schemas
from autograsp.io.images import BadInput, read_depth, read_rgb, write_png
from autograsp.io.truth import TruthCache, pair_truth
from autograsp.keys import pair_id
from autograsp.label.diff import pair_change
from autograsp.label.proposals import grasp_rects, jaw_px_from_depth
from autograsp.label.refine import RefinedMask, refine_mask
from autograsp.label.spine import fit_spine


# --- per pair, pure --------------------------------------------------------------------------------


MARGIN_M = 0.02  # metres around the mask's bounding box that still count as 'near the mask'


def px_area_cm2(depth_m, fx: float):
    """Area (cm^2) that one pixel covers at depth ``depth_m`` (m) for focal length ``fx`` (px)."""
    return (np.asarray(depth_m, np.float64) / fx) ** 2 * 1e4


def _median_valid(d: np.ndarray) -> float:
    v = d[d > 0]
    return float(np.median(v)) if len(v) else 0.0


def mask_pair(before: np.ndarray, after: np.ndarray, diff: DiffParams, refine: RefineParams, fx: float,
              change=None) -> tuple[RefinedMask, dict]:
    """The removed object's mask of one pair and the pair's statistics.

    Parameters
    ----------
    before, after : (H, W) float32 ndarray
        Depth in metres (0 = no reading) of frames k and k + 1 (``after`` already registered onto
        ``before`` when the camera moved and ``qa.correct_motion`` is on).
    diff : autograsp.config.DiffParams
    refine : autograsp.config.RefineParams
        The ``diff`` and ``refine`` params.
    fx : float
        Focal length, px: turns pixel areas into cm^2 at the depth they lie at.
    change : tuple, optional
        ``label.diff.pair_change(before, after, diff)`` when the caller has computed it already.

    Returns
    -------
    mask : RefinedMask
        :func:`autograsp.label.refine.refine_mask` of the grown pixels.
    stats : dict
        The PAIRS columns ``area_px`` ... ``quantum_m`` (:data:`autograsp.io.schemas.PAIRS`): areas in px and
        cm^2, bbox in px, shares in [0, 1], depths and noise in metres.
    """
    if not np.any(before > 0):
        raise BadInput("no valid depth reading in the frame before")
    ch, noise, _ = change if change is not None else pair_change(before, after, diff)
    z_ref = _median_valid(before)
    large_px = max(int(round(refine.large_component_cm2 / px_area_cm2(z_ref, fx))), 1)
    rm = refine_mask(ch.grew, refine.open_px, refine.close_px, refine.sigma, large_px)
    n_valid = max(int(np.count_nonzero(ch.valid)), 1)
    # depth that came closer: an erosion drops single-pixel noise before counting; area in cm^2 at its depth
    shrunk = cv2.erode(ch.shrank.view(np.uint8), np.ones((3, 3), np.uint8)) > 0
    shrunk_cm2 = float(px_area_cm2(before[shrunk], fx).sum())
    # change of either sign away from the mask: everything outside its bounding box grown by MARGIN_M
    x0, y0, x1, y1 = rm.bbox
    anychange = (ch.grew | ch.shrank)
    n_any, n_in, n_valid_in, dmean, z_mask, area_cm2 = int(np.count_nonzero(anychange)), 0, 0, 0.0, z_ref, 0.0
    if rm.area_px:
        H, W = before.shape
        m = int(round(MARGIN_M * fx / max(z_ref, 1e-6)))
        ys, xs = slice(max(y0 - m, 0), min(y1 + m + 1, H)), slice(max(x0 - m, 0), min(x1 + m + 1, W))
        n_in = int(np.count_nonzero(anychange[ys, xs]))
        n_valid_in = int(np.count_nonzero(ch.valid[ys, xs]))
        crop = rm.mask[y0:y1 + 1, x0:x1 + 1] > 0
        sel = crop & ch.valid[y0:y1 + 1, x0:x1 + 1]
        dmean = float(ch.delta_m[y0:y1 + 1, x0:x1 + 1][sel].mean()) if sel.any() else 0.0
        zb = before[y0:y1 + 1, x0:x1 + 1][crop]
        z_mask = _median_valid(zb) or z_ref
        area_cm2 = float(rm.area_px * px_area_cm2(z_mask, fx))
    stats = dict(
        area_px=rm.area_px, area_cm2=area_cm2, z_median_m=z_mask,
        bbox_x0=x0, bbox_y0=y0, bbox_x1=x1, bbox_y1=y1,
        n_components=rm.n_components, n_large_components=rm.n_large_components,
        largest_share=rm.largest_share, mean_depth_change_m=dmean,
        changed_share=float(np.count_nonzero(ch.grew) / n_valid), shrunk_share=float(np.count_nonzero(shrunk) / n_valid),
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


def register_pair(rgb_before, rgb_after, before, after, threshold, motion: MotionParams, exclude=None):
    """Camera motion between the two frames of a pair, by registration of what did not change
    (:func:`autograsp.label.motion.estimate_pair_motion`), verified on the depth; and, with ``motion.correct``
    and a verified motion of at most ``motion.max_correct_px``, the ``after`` depth warped onto ``before``
    (nearest neighbour).

    A registration always returns some motion, also where the scene gives it little to hold on to (an almost
    empty table, a large removal): a motion counts only when warping by it cuts the share of pixels whose
    depth disagrees beyond the noise by at least a quarter (a camera that also translates shows parallax that
    a 2-D motion leaves), away from the change (``exclude``, e.g. the removed object's mask grown
    by a margin). A still camera's registration jitter and a failed registration then read as 0 px.

    Returns
    -------
    (after depth to use, stats dict: motion_px (largest displacement of a pixel, 0 when not verified),
    motion_fit_px (what the registration found), motion_dx_px, motion_dy_px, motion_rot_deg, motion_corrected)
    """
    from autograsp.label.motion import estimate_pair_motion, warp_to

    thr = threshold if np.ndim(threshold) or np.isfinite(threshold) else 0.02
    mo = estimate_pair_motion(rgb_before, rgb_after, before, after, thr)
    H, W = before.shape
    fit = float(mo.max_displacement_px(W, H))
    keep = np.ones(before.shape, bool) if exclude is None else ~exclude
    warped = warp_to(after, mo, cv2.INTER_NEAREST)
    e_id, e_w = _mismatch(before, after, thr, keep), _mismatch(before, warped, thr, keep)
    verified = e_w < VERIFY_GAIN * e_id
    mpx = fit if verified else 0.0
    corrected = bool(motion.correct and verified and mpx <= motion.max_correct_px)
    return (warped if corrected else after), dict(
        motion_px=mpx, motion_fit_px=fit, motion_dx_px=float(mo.dx_px), motion_dy_px=float(mo.dy_px),
        motion_rot_deg=float(mo.rot_deg), motion_corrected=corrected)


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
    empty = dict(spine_x0=np.nan, spine_y0=np.nan, spine_x1=np.nan, spine_y1=np.nan, spine_length_px=0.0,
                 spine_length_cm=0.0, skeleton_px=0, n_rects=0, h_median_px=np.nan, elongation=0.0,
                 compact=False)
    if sp is None:
        return np.zeros((0, 5)), empty
    sp, compact = compact_spine(mask, sp)
    if depth_before is not None and fx:
        jaw = jaw_px_from_depth(depth_before, mask, grasps.jaw_width_m, fx)
    else:
        jaw = float(grasps.jaw_width_px)
    rects = grasp_rects(mask, sp, grasps.per_object, grasps.spread, grasps.end_margin, grasps.open_margin, jaw,
                        opening=grasps.opening)
    rects = rects[np.isfinite(rects).all(axis=1)]
    hmed = float(np.median(rects[:, 4])) if len(rects) else np.nan
    z = _median_valid(depth_before[mask > 0]) if depth_before is not None else 0.0
    length_cm = sp.length * z / fx * 100 if (z and fx) else float("nan")
    return rects, dict(spine_x0=sp.p0[0], spine_y0=sp.p0[1], spine_x1=sp.p1[0], spine_y1=sp.p1[1],
                       spine_length_px=sp.length, spine_length_cm=length_cm, skeleton_px=sp.skeleton_px,
                       n_rects=len(rects), h_median_px=hmed,
                       elongation=sp.length / hmed if hmed and hmed > 0 else 0.0, compact=compact)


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
    from autograsp.label.spine import Spine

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


# --- per sequence, with I/O -------------------------------------------------------------------------


def _depth(root: Path, row) -> np.ndarray:
    return read_depth(root / row.depth_path, row.depth_scale_m, row.depth_offset_m)


def _depth_pairs(root: Path, seq_frames: pd.DataFrame, with_rgb: bool = False):
    """Consecutive frame pairs of one sequence, each PNG decoded once: yields (frame row before, frame row
    after, depth before, depth after, error message or "", (rgb before, rgb after) or None)."""
    frames = list(seq_frames.sort_values("frame").itertuples(index=False))
    prev, prev_err, prev_rgb = None, "", None
    for i, f in enumerate(frames):
        cur_rgb = None
        try:
            cur, cur_err = _depth(root, f), ""
            if with_rgb:
                cur_rgb = read_rgb(root / f.rgb_path)
                if cur_rgb.shape[:2] != cur.shape:
                    raise BadInput(f"{f.rgb_path}: size {cur_rgb.shape[1::-1]} differs from {f.depth_path} "
                                   f"{cur.shape[::-1]}")
        except BadInput as e:
            cur, cur_err = None, str(e)
        if i > 0:
            b = frames[i - 1]
            err = prev_err or cur_err
            if not err and prev.shape != cur.shape:
                err = f"{f.depth_path}: size {cur.shape[::-1]} differs from {b.depth_path} {prev.shape[::-1]}"
            yield b, f, prev, cur, err, ((prev_rgb, cur_rgb) if with_rgb and not err else None)
        prev, prev_err, prev_rgb = cur, cur_err, cur_rgb


def _pair_base(b, f, diff: DiffParams) -> dict:
    return dict(pair_id=pair_id(b.split, b.sequence, b.frame), split=b.split, sequence=b.sequence,
                frame_before=int(b.frame), frame_after=int(f.frame), rgb_path=b.rgb_path,
                depth_before_path=b.depth_path, depth_after_path=f.depth_path, method=diff.method)


def masks_for_sequence(args) -> list[dict]:
    """Masks of every consecutive pair in one sequence; writes ``mask_dir/<pair_id>.png``.

    Parameters
    ----------
    args : tuple
        ``(root, seq_frames, diff, refine, motion, mask_dir)``: the repository root (paths in the table are
        relative to it), the FRAMES rows of one sequence, the ``diff``, ``refine`` and ``motion`` params, and
        the folder of the mask PNGs (0/255 uint8). One tuple so a process pool can map it.

    Returns
    -------
    list of dict
        One PAIRS row per consecutive pair, in frame order; an unreadable pair has ``error`` set and no
        mask.
    """
    root, seq_frames, diff, refine, motion, mask_dir = args
    root, mask_dir = Path(root), Path(mask_dir)
    truth = TruthCache(root)
    rows = []
    for b, f, before, after, err, rgbs in _depth_pairs(root, seq_frames, with_rgb=True):
        base = _pair_base(b, f, diff)
        if not err and not np.any(before > 0):
            err = f"{b.depth_path}: no valid depth reading"
        if err:
            rows.append({**base, "mask_path": "", "error": err})
            continue
        change = pair_change(before, after, diff)
        rm, stats = mask_pair(before, after, diff, refine, float(b.fx), change=change)
        margin = int(round(MARGIN_M * float(b.fx) / max(stats["z_median_m"], 1e-6)))
        ker = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * margin + 1,) * 2)
        exclude = cv2.dilate((rm.refined > 0).astype(np.uint8), ker) > 0
        after_used, mstats = register_pair(rgbs[0], rgbs[1], before, after, change[2], motion, exclude)
        if mstats["motion_corrected"]:
            change = pair_change(before, after_used, diff)
            rm, stats = mask_pair(before, after_used, diff, refine, float(b.fx), change=change)
        mpath = mask_dir / f"{base['pair_id']}.png"
        write_png(mpath, rm.mask * 255, compression=1)
        rows.append({**base, "mask_path": _rel(mpath, root), **stats, **mstats, "error": "",
                     **pair_truth(truth, b, rm.mask)})
    return rows


def grasps_for_sequence(args) -> tuple[list[dict], list[dict]]:
    """Rectangles and spine stats for every pair (with a mask) of one sequence.

    Parameters
    ----------
    args : tuple
        ``(root, seq_pairs, (fx, depth_scale_m, depth_offset_m), grasps)``: the repository root, the PAIRS rows of one
        sequence, its focal length (px; 0: no intrinsics, ``grasps.jaw_width_px`` is used) and
        depth scale (m per unit), and the ``grasps`` params.

    Returns
    -------
    rect_rows, spine_rows : list of dict
        GRASPS rows and SPINES rows (:mod:`autograsp.io.schemas`), in frame order.

    Raises
    ------
    BadInput
        A mask PNG listed in the table cannot be read (the message names it).
    """
    root, seq_pairs, fx_by_seq, grasps = args
    root = Path(root)
    rect_rows, spine_rows = [], []
    for p in seq_pairs.sort_values("frame_before").itertuples(index=False):
        if not p.mask_path:
            continue
        mask = cv2.imread(str(root / p.mask_path), cv2.IMREAD_GRAYSCALE)
        if mask is None:
            raise BadInput(f"{p.mask_path}: unreadable mask PNG")
        fx, scale, offset = fx_by_seq
        depth = read_depth(root / p.depth_before_path, scale, offset) if fx else None
        bbox = (p.bbox_x0, p.bbox_y0, p.bbox_x1, p.bbox_y1)
        rects, st = grasp_pair(mask, bbox, depth, fx, grasps)
        spine_rows.append(dict(pair_id=p.pair_id, **st))
        rect_rows += R.to_frame(rects, pair_id=p.pair_id, split=p.split, sequence=p.sequence, frame=p.frame_before,
                                removal_index=p.frame_after, rgb_path=p.rgb_path).assign(
                                    source="auto", removal_rank=0).to_dict("records")
    return rect_rows, spine_rows


def _rel(p: Path, root: Path) -> str:
    try:
        return str(p.resolve().relative_to(root.resolve()))
    except ValueError:
        return str(p)


def _map(fn, jobs, workers: int):
    if workers > 1 and len(jobs) > 1:
        with ProcessPoolExecutor(workers) as ex:
            return list(ex.map(fn, jobs))
    return [fn(j) for j in jobs]


def compute_masks(frames: pd.DataFrame, root, diff: DiffParams, refine: RefineParams, motion: MotionParams, mask_dir,
                  workers: int) -> pd.DataFrame:
    """Masks of every pair of ``frames`` (FRAMES table) -> the PAIRS table; writes ``mask_dir/<pair_id>.png``.

    A pair that cannot be read gets ``error`` set (and no mask); the others are processed.

    Parameters
    ----------
    frames : pandas.DataFrame
        The FRAMES table (:data:`autograsp.io.schemas.FRAMES`).
    root : str or Path
        The folder the table's paths are relative to (the repository root).
    diff : autograsp.config.DiffParams
    refine : autograsp.config.RefineParams
        The ``diff`` and ``refine`` params.
    mask_dir : str or Path
        Where the mask PNGs go (uint8, 0/255, one per processed pair).
    workers : int
        Worker processes (the ``workers`` param); the output does not depend on it.

    Returns
    -------
    pandas.DataFrame
        The PAIRS table, columns in schema order, sequences sorted, pairs in frame order; int columns
        -1 and str columns '' where a pair was not processed.
    """
    jobs = [(str(root), g, diff, refine, motion, str(mask_dir))
            for _, g in frames.groupby(["split", "sequence"], sort=True)]
    rows = [r for rs in _map(masks_for_sequence, jobs, workers) for r in rs]
    df = pd.DataFrame(rows).reindex(columns=list(schemas.PAIRS))
    ints = ["area_px", "bbox_x0", "bbox_y0", "bbox_x1", "bbox_y1", "n_components", "n_large_components",
            "truth_removed"]
    df[ints] = df[ints].fillna(-1).astype("int64")
    for c in ("mask_path", "error", "truth_fault"):
        df[c] = df[c].fillna("").astype(str)
    df["motion_corrected"] = df["motion_corrected"].fillna(False).astype(bool)
    return df


def compute_grasps(pairs: pd.DataFrame, frames: pd.DataFrame, root, grasps: GraspParams, workers: int):
    """Rectangles and spines of every pair with a mask -> (GRASPS table, SPINES table).

    Parameters
    ----------
    pairs : pandas.DataFrame
        The PAIRS table of :func:`compute_masks`.
    frames : pandas.DataFrame
        The FRAMES table (for each sequence's ``fx`` and ``depth_scale_m``).
    root : str or Path
        The folder the tables' paths are relative to.
    grasps : autograsp.config.GraspParams
        The ``grasps`` params.
    workers : int
        Worker processes; the output does not depend on it.

    Returns
    -------
    rects : pandas.DataFrame
        The GRASPS table (:data:`autograsp.io.schemas.GRASPS`), rectangles in px and degrees.
    spines : pandas.DataFrame
        The SPINES table (:data:`autograsp.io.schemas.SPINES`).
    """
    cams = frames.groupby(["split", "sequence"]).agg(fx=("fx", "first"), scale=("depth_scale_m", "first"),
                                                     offset=("depth_offset_m", "first"))
    jobs = []
    for (split, seq), g in pairs.groupby(["split", "sequence"], sort=True):
        c = cams.loc[(split, seq)]
        jobs.append((str(root), g, (float(c.fx), float(c.scale), float(c.offset)), grasps))
    out = _map(grasps_for_sequence, jobs, workers)
    rects = pd.DataFrame([r for rs, _ in out for r in rs]).reindex(columns=list(schemas.GRASPS))
    spines = pd.DataFrame([s for _, ss in out for s in ss]).reindex(columns=list(schemas.SPINES))
    if rects.empty:
        rects = schemas.empty(schemas.GRASPS)
    if spines.empty:
        spines = schemas.empty(schemas.SPINES)
    return rects, spines
