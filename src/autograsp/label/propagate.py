"""Dense labels, order kept: each removed log's label copied back to the earlier frames where it was
provably free.

A log removed between frames k and k + 1 has the mask ``M_k`` of pair k (its visible region in frame k)
and the label rectangles of that pair. In an earlier frame j < k the same rectangles are a correct label
when the log was already free there and lay in the same place: that is proven when the depth on ``M_k``
dilated by ``margin_m`` (in px at its depth) did not change in any consecutive pair (i, i + 1), j <= i < k. Nothing was taken
off it (so nothing rested on it), it did not move, and nothing came to lie next to it.

"No change" is judged with the labeller's own depth difference (:func:`autograsp.label.diff.depth_change`
with the ``diff`` params), either sign, after a binary opening of ``noise_px`` that drops the isolated
pixels sensor noise leaves; pixels without a reading in either frame do not count as change. A pair whose
depth could not be read proves nothing: propagation stops there. What the opening hides is change thinner
than ``noise_px``: a log or the camera that moved by less than that, so a propagated label is at most about
``noise_px`` pixels off; larger camera motion changes every depth edge and stops propagation.

A propagated row keeps the ``pair_id`` and ``removal_index`` of its source pair (so a later QA verdict on
that pair applies to it) and gets the frame, ``rgb_path`` and ``removal_rank = k - j`` (positions in the
sequence) of the frame it labels; the rows of the source pair have ``removal_rank = 0``.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pandas as pd

from autograsp.config import DiffParams
from autograsp.io import schemas
from autograsp.io.images import BadInput, read_depth
from autograsp.label import memo
from autograsp.label.diff import depth_change


def _disk(size_px: int):
    return cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (size_px, size_px))


def change_mask(before: np.ndarray, after: np.ndarray, diff: DiffParams, noise_px: int) -> np.ndarray:
    """Where the depth of a pair changed, either sign, sensor noise removed.

    Parameters
    ----------
    before, after : (H, W) float32
        Depth (m, 0 = no reading) of two consecutive frames.
    diff : DiffParams
        The ``diff`` params: the labeller's change threshold.
    noise_px : int
        Side (px) of the elliptical opening applied to the change; 1 or less keeps every pixel.

    Returns
    -------
    (H, W) bool, True where the depth grew or shrank beyond the threshold.

    Examples
    --------
    >>> a = np.full((20, 20), 1.0, np.float32); b = a.copy(); b[5:10, 5:10] = 1.2; b[15, 15] = 1.2
    >>> int(change_mask(a, b, DiffParams(method="metric"), 3).sum())  # the 5 x 5 block stays, the lone pixel goes
    21
    """
    ch = depth_change(before, after, diff)
    m = (ch.grew | ch.shrank).astype(np.uint8)
    if noise_px > 1:
        m = cv2.morphologyEx(m, cv2.MORPH_OPEN, _disk(noise_px))
    return m.astype(bool)


def guarded_region(mask: np.ndarray, margin_px: int) -> np.ndarray:
    """The mask dilated by ``margin_px`` (an elliptical kernel of side 2 margin + 1): (H, W) bool."""
    m = (np.asarray(mask) > 0).astype(np.uint8)
    if margin_px > 0:
        m = cv2.dilate(m, _disk(2 * margin_px + 1))
    return m.astype(bool)


def earliest_free_frame(region: np.ndarray, changes: list, k: int) -> int:
    """The first position j <= k from which ``region`` stayed unchanged until position k.

    Parameters
    ----------
    region : (H, W) bool
        The guarded region of the log removed after position k.
    changes : list of (H, W) bool or None
        ``changes[i]``: change mask of the pair (i, i + 1); None where it is unknown (unreadable depth).
    k : int
        Position of the frame before the removal.

    Returns
    -------
    int j: positions j .. k - 1 may take the label (j = k: none).

    Examples
    --------
    >>> r = np.zeros((4, 4), bool); r[0, 0] = True
    >>> hit = np.zeros((4, 4), bool); hit[0, 0] = True
    >>> earliest_free_frame(r, [hit, np.zeros((4, 4), bool), np.zeros((4, 4), bool)], 3)
    1
    """
    j = k
    while j > 0:
        c = changes[j - 1]
        if c is None or np.any(c[region]):
            break
        j -= 1
    return j


def margin_px_at(margin_m: float, fx: float, depth_m, mask: np.ndarray) -> int:
    """The guard band in pixels: ``margin_m`` at the mask's median depth (m) for focal length ``fx`` (px)."""
    if depth_m is None:
        return 0
    z = depth_m[(mask > 0) & (depth_m > 0)]
    return int(round(margin_m * fx / float(np.median(z)))) if len(z) else 0


def propagate_sequence(rects: pd.DataFrame, masks: dict, depths: list, frame_rows: list, diff: DiffParams,
                       margin_m: float, noise_px: int, changes: list | None = None) -> pd.DataFrame:
    """Propagated rows of one sequence (pure: arrays in, rows out).

    Parameters
    ----------
    rects : DataFrame
        The sequence's GRASPS rows (removal_rank 0), any order.
    masks : dict
        pair_id -> (H, W) uint8 mask of that pair (non-zero = the removed log).
    depths : list of (H, W) float32 or None
        Depth (m) of the sequence's frames in order; None where unreadable.
    frame_rows : list of dict
        The sequence's frames in the same order, each with ``frame``, ``rgb_path`` and ``fx`` (px).
    diff, noise_px : see :func:`change_mask`.
    margin_m : float
        Guard band around the removed log's mask (m, at its depth: :func:`margin_px_at`), see
        :func:`guarded_region`.
    changes : list, optional
        ``changes[i]``: the change mask of the pair (i, i + 1) when known already (:func:`change_mask`'s
        array), else None: computed here from ``depths``.

    Returns
    -------
    DataFrame of the propagated rows only (GRASPS columns), sorted by (pair_id, frame).
    """
    pos = {int(f["frame"]): i for i, f in enumerate(frame_rows)}
    known = changes if changes is not None else [None] * max(len(depths) - 1, 0)
    changes = []
    for a, b, c in zip(depths[:-1], depths[1:], known):
        ok = a is not None and b is not None and a.shape == b.shape
        changes.append(c if c is not None else change_mask(a, b, diff, noise_px) if ok else None)
    out = []
    for pid, g in rects.groupby("pair_id", sort=True):
        k = pos[int(g["frame"].iloc[0])]
        m = masks.get(pid)
        if m is None or k == 0:
            continue
        region = guarded_region(m, margin_px_at(margin_m, float(frame_rows[k]["fx"]), depths[k], m))
        if changes[k - 1] is not None and region.shape != changes[k - 1].shape:
            continue
        for j in range(earliest_free_frame(region, changes, k), k):
            fr = frame_rows[j]
            out.append(g.assign(frame=int(fr["frame"]), rgb_path=fr["rgb_path"], removal_rank=k - j))
    cols = list(schemas.GRASPS)
    if not out:
        return schemas.empty(schemas.GRASPS)
    return pd.concat(out, ignore_index=True)[cols].sort_values(["pair_id", "frame"], kind="stable")


def _sequence_job(args, cached_only: bool = False) -> pd.DataFrame | None:
    """The propagated rows of one sequence (``args``: what :func:`propagate_labels` packs), through the memo;
    with ``cached_only`` the memo's hit or None (:func:`autograsp.label.memo.map_cached`)."""
    root, rects, seq_pairs, seq_frames, diff, margin_m, noise_px = args
    root = Path(root)
    key = memo.step_key("propagate", root, [rects, seq_pairs, seq_frames],
                        {1: ("mask_path", "change_path"), 2: ("depth_path",)}, (diff, margin_m, noise_px),
                        content_only=("mask_path", "change_path"))
    hit = memo.load("propagate", key)
    if hit is not None or cached_only:
        return hit
    out = _sequence_rows(root, rects, seq_pairs, seq_frames, diff, margin_m, noise_px)
    memo.store("propagate", key, out)
    return out


def _read_change(root: Path, rel: str, noise_px: int) -> np.ndarray:
    """A pair's stored change (the masks step's ``change_path``) as :func:`change_mask` gives it."""
    m = cv2.imread(str(root / rel), cv2.IMREAD_GRAYSCALE)
    if m is None:
        raise BadInput(f"{root / rel}: unreadable change PNG")
    m = (m > 0).astype(np.uint8)
    if noise_px > 1:
        m = cv2.morphologyEx(m, cv2.MORPH_OPEN, _disk(noise_px))
    return m.astype(bool)


def _sequence_rows(root: Path, rects, seq_pairs, seq_frames, diff, margin_m, noise_px) -> pd.DataFrame:
    """The propagated rows of one sequence from its files: each pair's change from the masks step's PNG
    where the PAIRS row has one (``change_path``; the same array :func:`change_mask` computes), else from
    the depth; the depth itself only where a label's guard band needs its scale."""
    frames = seq_frames.sort_values("frame")
    stored = {}
    if "change_path" in seq_pairs.columns:
        stored = {int(p.frame_before): p.change_path for p in seq_pairs.itertuples(index=False)
                  if isinstance(p.change_path, str) and p.change_path}
    flist = list(frames.itertuples(index=False))
    labelled = set(rects["frame"].astype(int))
    need_depth = {i for i, f in enumerate(flist) if int(f.frame) in labelled}
    for i, f in enumerate(flist[:-1]):
        if int(f.frame) not in stored:
            need_depth |= {i, i + 1}
    depths = []
    for i, f in enumerate(flist):
        d = None
        if i in need_depth:
            try:
                d = read_depth(root / f.depth_path, f.depth_scale_m, f.depth_offset_m)
            except BadInput:
                d = None
        depths.append(d)
    masks = {}
    for p in seq_pairs[seq_pairs["pair_id"].isin(rects["pair_id"])].itertuples(index=False):
        m = cv2.imread(str(root / p.mask_path), cv2.IMREAD_GRAYSCALE) if p.mask_path else None
        if m is None:
            raise BadInput(f"{root / p.mask_path}: unreadable mask PNG of pair {p.pair_id}")
        masks[p.pair_id] = m
    changes = [_read_change(root, stored[int(f.frame)], noise_px) if int(f.frame) in stored else None
               for f in flist[:-1]]
    rows = [dict(frame=int(f.frame), rgb_path=f.rgb_path, fx=float(f.fx)) for f in flist]
    return propagate_sequence(rects, masks, depths, rows, diff, margin_m, noise_px, changes=changes)


def propagate_labels(grasps: pd.DataFrame, pairs: pd.DataFrame, frames: pd.DataFrame, root, diff: DiffParams,
                     margin_m: float, noise_px: int, workers: int) -> pd.DataFrame:
    """The GRASPS table with every label also given to the earlier frames where its log was provably free.

    Parameters
    ----------
    grasps : DataFrame
        GRASPS rows of the pairs' own frames, as :func:`autograsp.label.batch.compute_grasps` makes them;
        their ``removal_rank`` is set to 0 (a table with propagated rows already is refused).
    pairs, frames : DataFrame
        The PAIRS and FRAMES tables (mask and depth paths relative to ``root``).
    root : path-like
        Folder the tables' paths are relative to.
    diff : DiffParams
        The ``diff`` params (the change threshold).
    margin_m : float
        Guard band (m at the log's depth) around the removed log's mask that must stay unchanged too.
    noise_px : int
        Opening (px) that removes sensor noise from each pair's change.
    workers : int
        Worker processes (one sequence per job; the result does not depend on it).

    Returns
    -------
    DataFrame with the GRASPS columns: the input rows, then the propagated ones, sorted by
    (split, sequence, frame, removal_rank, pair_id); row order within a source pair kept.
    """
    if "removal_rank" in grasps.columns and (grasps["removal_rank"].fillna(0) != 0).any():
        raise ValueError("propagate_labels: the grasps table has propagated rows already (removal_rank > 0)")
    g = grasps.assign(removal_rank=0)[list(schemas.GRASPS)]
    jobs = []
    for (split, seq), r in g.groupby(["split", "sequence"], sort=True):
        sp = pairs[(pairs["split"] == split) & (pairs["sequence"] == seq)]
        sf = frames[(frames["split"] == split) & (frames["sequence"] == seq)]
        jobs.append((str(root), r, sp, sf, diff, margin_m, noise_px))
    extra = [e for e in memo.map_cached(_sequence_job, jobs, workers) if len(e)]
    out = pd.concat([g, *extra], ignore_index=True) if extra else g.reset_index(drop=True)
    out["removal_rank"] = out["removal_rank"].astype(np.int64)
    out["frame"] = out["frame"].astype(np.int64)
    return out.sort_values(["split", "sequence", "frame", "removal_rank", "pair_id"], kind="stable"
                           ).reset_index(drop=True)


def labels_per_frame(grasps: pd.DataFrame) -> pd.DataFrame:
    """Per labelled frame: rectangles and distinct source pairs (logs), by removal rank 0 and all ranks.

    Returns a DataFrame with columns split, sequence, frame, rects, logs, rects_rank0, logs_rank0."""
    key = ["split", "sequence", "frame"]
    r0 = grasps[grasps["removal_rank"] == 0]
    a = grasps.groupby(key).agg(rects=("x", "size"), logs=("pair_id", "nunique"))
    b = r0.groupby(key).agg(rects_rank0=("x", "size"), logs_rank0=("pair_id", "nunique"))
    return a.join(b, how="left").fillna(0).astype(np.int64).reset_index()
