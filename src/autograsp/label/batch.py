"""Labelling over recordings: the I/O edge around the pure per-pair functions of ``label/pair.py``.

Work is split by sequence (each depth frame is decoded once and shared by its two pairs), sequences go
to worker processes, and results are merged in sequence order, so outputs do not depend on the number
of workers. The masks step, the costly one, splits a sequence further into runs of ``MASK_CHUNK_PAIRS``
consecutive pairs (the frame between two runs is decoded by both), so one new recording is labelled by
every worker, not by one; each run is cached on its own (``label/memo.py``). The labelling chain's steps (``label/steps.py``: the masks and grasps stages,
``autograsp label`` and the benches) run these.

Tables: ``data/pairs.parquet`` (:data:`autograsp.io.schemas.PAIRS`), ``data/grasps.parquet``
(:data:`~autograsp.io.schemas.GRASPS`) and ``data/spines.parquet`` (:data:`~autograsp.io.schemas.SPINES`).
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pandas as pd

from autograsp.core import rect as R
from autograsp.config import DiffParams, GraspParams, RefineParams
from autograsp.io import schemas
from autograsp.io.atomic import write_bytes_atomic
from autograsp.io.images import BadInput, encode_png, read_depth, read_rgb
from autograsp.io.truth import TruthCache, pair_truth
from autograsp.core.keys import pair_id
from autograsp.label import memo
from autograsp.label.diff import pair_change
from autograsp.label.pair import grasp_pair, label_pair

FRAME_FILES = ("rgb_path", "depth_path", "seg_path", "objects_path", "steps_path")  # what the masks step reads
CHANGE_SUFFIX = ".change.png"  # beside each mask: the pair's depth change (PAIRS change_path)

#: pairs per masks job: a sequence of 11 frames (10 pairs) is two jobs, so adding one recording keeps two
#: workers busy; a run boundary costs one more decoding of one frame
MASK_CHUNK_PAIRS = 5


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
                    raise BadInput(
                        f"{f.rgb_path}: size {cur_rgb.shape[1::-1]} differs from {f.depth_path} {cur.shape[::-1]}"
                    )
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
    return dict(
        pair_id=pair_id(b.split, b.sequence, b.frame),
        split=b.split,
        sequence=b.sequence,
        frame_before=int(b.frame),
        frame_after=int(f.frame),
        rgb_path=b.rgb_path,
        depth_before_path=b.depth_path,
        depth_after_path=f.depth_path,
        method=diff.method,
    )


def masks_for_sequence(args, cached_only: bool = False) -> list[dict] | None:
    """Masks of every consecutive pair in one sequence; writes ``mask_dir/<pair_id>.png`` and the pair's depth
    change ``mask_dir/<pair_id>.change.png`` (propagation reads it instead of measuring the change again).

    Parameters
    ----------
    args : tuple
        ``(root, seq_frames, diff, refine, mask_dir)``: the repository root (paths in the table are
        relative to it), the FRAMES rows of one sequence, the ``diff`` and ``refine`` params, and
        the folder of the mask PNGs (0/255 uint8). One tuple so a process pool can map it.
    cached_only : bool
        Return the memo's hit (its PNGs written) or None, computing nothing (:func:`memo.map_cached`).

    Returns
    -------
    list of dict
        One PAIRS row per consecutive pair, in frame order; an unreadable pair has ``error`` set and no
        mask.
    """
    root, seq_frames, diff, refine, mask_dir = args
    root, mask_dir = Path(root), Path(mask_dir)
    key = memo.step_key("masks", root, [seq_frames], {0: FRAME_FILES}, (diff, refine))
    hit = memo.load("masks", key)
    if hit is not None:  # the rows as computed, their mask_path for this mask_dir
        for name, data in hit["masks"].items():
            write_bytes_atomic(mask_dir / name, data)
        return [
            {
                **r,
                "mask_path": _rel(mask_dir / f"{r['pair_id']}.png", root),
                "change_path": _rel(mask_dir / f"{r['pair_id']}{CHANGE_SUFFIX}", root),
            }
            if r["mask_path"]
            else r
            for r in hit["rows"]
        ]
    if cached_only:
        return None
    truth = TruthCache(root)
    rows, pngs = [], {}
    for b, f, before, after, err, rgbs in _depth_pairs(root, seq_frames, with_rgb=True):
        base = _pair_base(b, f, diff)
        if not err and not np.any(before > 0):
            err = f"{b.depth_path}: no valid depth reading"
        if err:
            rows.append({**base, "mask_path": "", "error": err})
            continue
        change = pair_change(before, after, diff)
        rm, stats, mstats = label_pair(
            before, after, rgbs[0], rgbs[1], diff, refine, float(b.fx), float(b.fy), change=change
        )
        name, cname = f"{base['pair_id']}.png", f"{base['pair_id']}{CHANGE_SUFFIX}"
        pngs[name] = encode_png(rm.mask * 255)
        pngs[cname] = encode_png((change[0].grew | change[0].shrank).view(np.uint8) * np.uint8(255))
        for n in (name, cname):
            write_bytes_atomic(mask_dir / n, pngs[n])
        rows.append(
            {
                **base,
                "mask_path": _rel(mask_dir / name, root),
                "change_path": _rel(mask_dir / cname, root),
                **stats,
                **mstats,
                "error": "",
                **pair_truth(truth, b, rm.mask),
            }
        )
    memo.store("masks", key, {"rows": rows, "masks": pngs})
    return rows


def grasps_for_sequence(args, cached_only: bool = False) -> tuple[list[dict], list[dict]] | None:
    """Rectangles and spine stats for every pair (with a mask) of one sequence.

    Parameters
    ----------
    args : tuple
        ``(root, seq_pairs, (fx, depth_scale_m, depth_offset_m), grasps)``: the repository root, the PAIRS rows of one
        sequence, its focal length (px; 0: no intrinsics, ``grasps.jaw_width_px`` is used) and
        depth scale (m per unit), and the ``grasps`` params.
    cached_only : bool
        Return the memo's hit or None, computing nothing (:func:`memo.map_cached`).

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
    key = memo.step_key(
        "grasps",
        root,
        [seq_pairs],
        {0: ("mask_path", "depth_before_path")},
        (grasps,),
        tuple(fx_by_seq),
        content_only=("mask_path", "change_path"),
    )
    hit = memo.load("grasps", key)
    if hit is not None or cached_only:
        return hit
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
        rect_rows += (
            R.to_frame(
                rects,
                pair_id=p.pair_id,
                split=p.split,
                sequence=p.sequence,
                frame=p.frame_before,
                removal_index=p.frame_after,
                rgb_path=p.rgb_path,
            )
            .assign(source="auto", removal_rank=0)
            .to_dict("records")
        )
    memo.store("grasps", key, (rect_rows, spine_rows))
    return rect_rows, spine_rows


def _rel(p: Path, root: Path) -> str:
    try:
        return str(p.resolve().relative_to(root.resolve()))
    except ValueError:
        return str(p)


def pair_runs(seq_frames: pd.DataFrame, size: int = MASK_CHUNK_PAIRS) -> list[pd.DataFrame]:
    """The frames of one sequence in runs of ``size`` consecutive pairs: frames 0..size, size..2 size, ...
    (consecutive runs share their boundary frame, so every pair lies in exactly one run). A sequence of one
    frame is one run (it has no pair, but its frame is still read and reported)."""
    f = seq_frames.sort_values("frame")
    n_pairs = max(len(f) - 1, 0)
    if n_pairs <= size:
        return [f]
    return [f.iloc[i : i + size + 1] for i in range(0, n_pairs, size)]


def _map(fn, jobs, workers: int):
    return memo.map_cached(fn, jobs, workers)


def compute_masks(
    frames: pd.DataFrame, root, diff: DiffParams, refine: RefineParams, mask_dir, workers: int
) -> pd.DataFrame:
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
    jobs = [
        (str(root), run, diff, refine, str(mask_dir))
        for _, g in frames.groupby(["split", "sequence"], sort=True)
        for run in pair_runs(g, MASK_CHUNK_PAIRS)
    ]
    rows = [r for rs in _map(masks_for_sequence, jobs, workers) for r in rs]
    df = pd.DataFrame(rows).reindex(columns=list(schemas.PAIRS))
    ints = [
        "area_px",
        "bbox_x0",
        "bbox_y0",
        "bbox_x1",
        "bbox_y1",
        "n_components",
        "n_large_components",
        "n_settled",
        "truth_removed",
    ]
    df[ints] = df[ints].fillna(-1).astype("int64")
    for c in ("mask_path", "change_path", "error", "truth_fault"):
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
    cams = frames.groupby(["split", "sequence"]).agg(
        fx=("fx", "first"), scale=("depth_scale_m", "first"), offset=("depth_offset_m", "first")
    )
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
