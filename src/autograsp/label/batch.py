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
from autograsp.config import DiffParams, GraspParams, RefineParams
from autograsp.io import schemas
from autograsp.io.images import BadInput, read_depth, write_png
from autograsp.io.truth import TruthCache, pair_truth
from autograsp.keys import pair_id
from autograsp.label.diff import Change, depth_change
from autograsp.label.proposals import grasp_rects, jaw_px_from_depth
from autograsp.label.refine import RefinedMask, refine_mask
from autograsp.label.spine import fit_spine


# --- per pair, pure --------------------------------------------------------------------------------


MARGIN = 15  # px around the mask's bounding box that still counts as 'near the mask'


def mask_pair(before: np.ndarray, after: np.ndarray, diff: DiffParams, refine: RefineParams,
              change: Change | None = None) -> tuple[RefinedMask, dict]:
    """The removed object's mask of one pair and the pair's statistics.

    Parameters
    ----------
    before, after : (H, W) float32 ndarray
        Depth in metres (0 = no reading) of frames k and k + 1.
    diff : autograsp.config.DiffParams
    refine : autograsp.config.RefineParams
        The ``diff`` and ``refine`` params.
    change : Change, optional
        The raw change, when the caller has computed it already (else :func:`depth_change`).

    Returns
    -------
    mask : RefinedMask
        :func:`autograsp.label.refine.refine_mask` of the grown pixels.
    stats : dict
        The PAIRS columns ``area_px`` ... ``outside_change_share`` (:data:`autograsp.io.schemas.PAIRS`):
        areas and bbox in px, shares in [0, 1], ``mean_depth_change_m`` in metres.
    """
    ch = change if change is not None else depth_change(before, after, diff)
    rm = refine_mask(ch.grew, refine.open_px, refine.close_px, refine.sigma, refine.large_component_px)
    n_valid = max(int(np.count_nonzero(ch.valid)), 1)
    # depth that came closer: an erosion drops single-pixel noise before counting
    shrunk = np.count_nonzero(cv2.erode(ch.shrank.view(np.uint8), np.ones((3, 3), np.uint8)))
    # change of either sign away from the mask: everything outside its bounding box grown by MARGIN px
    x0, y0, x1, y1 = rm.bbox
    anychange = (ch.grew | ch.shrank)
    n_any, n_in, n_valid_in, dmean = int(np.count_nonzero(anychange)), 0, 0, 0.0
    if rm.area_px:
        H, W = before.shape
        ys, xs = slice(max(y0 - MARGIN, 0), min(y1 + MARGIN + 1, H)), slice(max(x0 - MARGIN, 0), min(x1 + MARGIN + 1, W))
        n_in = int(np.count_nonzero(anychange[ys, xs]))
        n_valid_in = int(np.count_nonzero(ch.valid[ys, xs]))
        sel = (rm.mask[y0:y1 + 1, x0:x1 + 1] > 0) & ch.valid[y0:y1 + 1, x0:x1 + 1]
        dmean = float(ch.delta_m[y0:y1 + 1, x0:x1 + 1][sel].mean()) if sel.any() else 0.0
    stats = dict(
        area_px=rm.area_px, bbox_x0=x0, bbox_y0=y0, bbox_x1=x1, bbox_y1=y1,
        n_components=rm.n_components, n_large_components=rm.n_large_components,
        largest_share=rm.largest_share, mean_depth_change_m=dmean,
        changed_share=float(np.count_nonzero(ch.grew) / n_valid), shrunk_share=float(shrunk / n_valid),
        outside_change_share=float((n_any - n_in) / max(n_valid - n_valid_in, 1)),
    )
    return rm, stats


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
                 skeleton_px=0, n_rects=0, h_median_px=np.nan, elongation=0.0)
    if sp is None:
        return np.zeros((0, 5)), empty
    if depth_before is not None and fx:
        jaw = jaw_px_from_depth(depth_before, mask, grasps.jaw_width_m, fx)
    else:
        jaw = float(grasps.jaw_width_px)
    rects = grasp_rects(mask, sp, grasps.per_object, grasps.spread, grasps.end_margin, grasps.open_margin, jaw)
    rects = rects[np.isfinite(rects).all(axis=1)]
    hmed = float(np.median(rects[:, 4])) if len(rects) else np.nan
    return rects, dict(spine_x0=sp.p0[0], spine_y0=sp.p0[1], spine_x1=sp.p1[0], spine_y1=sp.p1[1],
                       spine_length_px=sp.length, skeleton_px=sp.skeleton_px, n_rects=len(rects),
                       h_median_px=hmed, elongation=sp.length / hmed if hmed and hmed > 0 else 0.0)


# --- per sequence, with I/O -------------------------------------------------------------------------


def _depth(root: Path, row) -> np.ndarray:
    return read_depth(root / row.depth_path, row.depth_scale_m)


def _depth_pairs(root: Path, seq_frames: pd.DataFrame):
    """Consecutive frame pairs of one sequence, each depth PNG decoded once:
    yields (frame row before, frame row after, depth before, depth after, error message or "")."""
    frames = list(seq_frames.sort_values("frame").itertuples(index=False))
    prev, prev_err = None, ""
    for i, f in enumerate(frames):
        try:
            cur, cur_err = _depth(root, f), ""
        except BadInput as e:
            cur, cur_err = None, str(e)
        if i > 0:
            b = frames[i - 1]
            err = prev_err or cur_err
            if not err and prev.shape != cur.shape:
                err = f"{f.depth_path}: size {cur.shape[::-1]} differs from {b.depth_path} {prev.shape[::-1]}"
            yield b, f, prev, cur, err
        prev, prev_err = cur, cur_err


def _pair_base(b, f, diff: DiffParams) -> dict:
    return dict(pair_id=pair_id(b.split, b.sequence, b.frame), split=b.split, sequence=b.sequence,
                frame_before=int(b.frame), frame_after=int(f.frame), rgb_path=b.rgb_path,
                depth_before_path=b.depth_path, depth_after_path=f.depth_path, method=diff.method)


def masks_for_sequence(args) -> list[dict]:
    """Masks of every consecutive pair in one sequence; writes ``mask_dir/<pair_id>.png``.

    Parameters
    ----------
    args : tuple
        ``(root, seq_frames, diff, refine, mask_dir)``: the repository root (paths in the table are
        relative to it), the FRAMES rows of one sequence, the ``diff`` and ``refine`` params, and the
        folder of the mask PNGs (0/255 uint8). One tuple so a process pool can map it.

    Returns
    -------
    list of dict
        One PAIRS row per consecutive pair, in frame order; an unreadable pair has ``error`` set and no
        mask.
    """
    root, seq_frames, diff, refine, mask_dir = args
    root, mask_dir = Path(root), Path(mask_dir)
    truth = TruthCache(root)
    rows = []
    for b, f, before, after, err in _depth_pairs(root, seq_frames):
        base = _pair_base(b, f, diff)
        if err:
            rows.append({**base, "mask_path": "", "error": err})
            continue
        rm, stats = mask_pair(before, after, diff, refine)
        mpath = mask_dir / f"{base['pair_id']}.png"
        write_png(mpath, rm.mask * 255, compression=1)
        rows.append({**base, "mask_path": _rel(mpath, root), **stats, "error": "",
                     **pair_truth(truth, b, rm.mask)})
    return rows


def grasps_for_sequence(args) -> tuple[list[dict], list[dict]]:
    """Rectangles and spine stats for every pair (with a mask) of one sequence.

    Parameters
    ----------
    args : tuple
        ``(root, seq_pairs, (fx, depth_scale_m), grasps)``: the repository root, the PAIRS rows of one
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
        fx, scale = fx_by_seq
        depth = read_depth(root / p.depth_before_path, scale) if fx else None
        bbox = (p.bbox_x0, p.bbox_y0, p.bbox_x1, p.bbox_y1)
        rects, st = grasp_pair(mask, bbox, depth, fx, grasps)
        spine_rows.append(dict(pair_id=p.pair_id, **st))
        rect_rows += R.to_frame(rects, pair_id=p.pair_id, split=p.split, sequence=p.sequence, frame=p.frame_before,
                                removal_index=p.frame_after, rgb_path=p.rgb_path).assign(
                                    source="auto").to_dict("records")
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


def compute_masks(frames: pd.DataFrame, root, diff: DiffParams, refine: RefineParams, mask_dir,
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
    jobs = [(str(root), g, diff, refine, str(mask_dir)) for _, g in frames.groupby(["split", "sequence"], sort=True)]
    rows = [r for rs in _map(masks_for_sequence, jobs, workers) for r in rs]
    df = pd.DataFrame(rows).reindex(columns=list(schemas.PAIRS))
    ints = ["area_px", "bbox_x0", "bbox_y0", "bbox_x1", "bbox_y1", "n_components", "n_large_components",
            "truth_removed"]
    df[ints] = df[ints].fillna(-1).astype("int64")
    for c in ("mask_path", "error", "truth_fault"):
        df[c] = df[c].fillna("").astype(str)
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
    cams = frames.groupby(["split", "sequence"]).agg(fx=("fx", "first"), scale=("depth_scale_m", "first"))
    jobs = []
    for (split, seq), g in pairs.groupby(["split", "sequence"], sort=True):
        c = cams.loc[(split, seq)]
        jobs.append((str(root), g, (float(c.fx), float(c.scale)), grasps))
    out = _map(grasps_for_sequence, jobs, workers)
    rects = pd.DataFrame([r for rs, _ in out for r in rs]).reindex(columns=list(schemas.GRASPS))
    spines = pd.DataFrame([s for _, ss in out for s in ss]).reindex(columns=list(schemas.SPINES))
    if rects.empty:
        rects = schemas.empty(schemas.GRASPS)
    if spines.empty:
        spines = schemas.empty(schemas.SPINES)
    return rects, spines
