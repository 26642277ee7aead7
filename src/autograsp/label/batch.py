"""Labelling over recordings: the I/O edge around the pure per-pair functions.

Work is split by sequence (each depth frame is decoded once and shared by its two pairs), sequences go
to worker processes, and results are merged in sequence order, so outputs do not depend on the number
of workers.

Tables written by the stages (paths relative to the repository root):

``data/pairs.parquet`` (masks stage), one row per consecutive frame pair:
    pair_id (``<split>/<seq>/<frame_before:04d>``), split, sequence, frame_before, frame_after,
    rgb_path (frame before), depth_before_path, depth_after_path, mask_path, method,
    area_px, bbox_x0/y0/x1/y1 (px, inclusive), n_components, n_large_components, largest_share,
    mean_depth_change_m, changed_share (raw grown pixels / valid pixels), shrunk_share (pixels that came
    closer, after an opening, / valid pixels), outside_change_share (raw change of either sign away from
    the mask's bounding box grown by 15 px / valid pixels there), error (why the pair could not be processed, else ""),
    and with simulation truth: truth_removed (logs removed), truth_fault, truth_iou.
``data/grasps.parquet`` (grasps stage), one row per rectangle: pair_id, split, sequence, frame (the RGB
    frame before the removal the label belongs to), removal_index (= frame_after: the k-th removal),
    rgb_path, x, y (px), theta (deg), w, h (px), source ("auto").
``data/spines.parquet`` (grasps stage), one row per pair: pair_id, spine_x0/y0/x1/y1 (px),
    spine_length_px, skeleton_px, n_rects, h_median_px, elongation (spine length / median h).
"""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import cv2
import numpy as np
import pandas as pd

from autograsp.io.images import BadInput, read_depth, write_png
from autograsp.label.diff import depth_change_metric, depth_change_paper
from autograsp.label.proposals import grasp_rects, jaw_px_from_depth
from autograsp.label.refine import refine_mask
from autograsp.label.spine import fit_spine


def pair_id(split: str, seq: str, frame: int) -> str:
    return f"{split}/{seq}/{frame:04d}"


# --- per pair, pure --------------------------------------------------------------------------------


MARGIN = 15  # px around the mask's bounding box that still counts as 'near the mask'


def mask_pair(before: np.ndarray, after: np.ndarray, diff: dict, refine: dict):
    """Depth pair (metres) -> (RefinedMask, stats dict). ``diff``/``refine``: the params blocks."""
    if diff.get("method", "metric") == "paper":
        ch = depth_change_paper(before, after, diff.get("paper_threshold", 8))
    else:
        ch = depth_change_metric(before, after, diff.get("min_m", 0.004), diff.get("a", 0.004),
                                 diff.get("b", 0.0), diff.get("c", 0.0))
    rm = refine_mask(ch.grew, refine.get("open_px", 5), refine.get("close_px", 7), refine.get("sigma", 1.0),
                     refine.get("large_component_px", 400))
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


def grasp_pair(mask: np.ndarray, bbox, depth_before: np.ndarray | None, fx: float | None, grasps: dict):
    """Mask -> (rects (N, 5), spine stats dict). ``grasps``: the params block."""
    sp = fit_spine(mask, bbox, scale=grasps.get("skeleton_scale", 1.0))
    empty = dict(spine_x0=np.nan, spine_y0=np.nan, spine_x1=np.nan, spine_y1=np.nan, spine_length_px=0.0,
                 skeleton_px=0, n_rects=0, h_median_px=np.nan, elongation=0.0)
    if sp is None:
        return np.zeros((0, 5)), empty
    if depth_before is not None and fx:
        jaw = jaw_px_from_depth(depth_before, mask, grasps.get("jaw_width_m", 0.02), fx)
    else:
        jaw = float(grasps.get("jaw_width_px", 12))
    rects = grasp_rects(mask, sp, grasps.get("per_object", 10), grasps.get("spread", 0.2),
                        grasps.get("end_margin", 0.1), grasps.get("open_margin", 0.15), jaw)
    rects = rects[np.isfinite(rects).all(axis=1)]
    hmed = float(np.median(rects[:, 4])) if len(rects) else np.nan
    return rects, dict(spine_x0=sp.p0[0], spine_y0=sp.p0[1], spine_x1=sp.p1[0], spine_y1=sp.p1[1],
                       spine_length_px=sp.length, skeleton_px=sp.skeleton_px, n_rects=len(rects),
                       h_median_px=hmed, elongation=sp.length / hmed if hmed and hmed > 0 else 0.0)


# --- per sequence, with I/O -------------------------------------------------------------------------


class _Truth:
    """Simulation truth of one sequence (None-safe: absent truth gives NaN/empty answers)."""

    def __init__(self, root: Path, seq_frames: pd.DataFrame):
        op = seq_frames["objects_path"].iloc[0] if "objects_path" in seq_frames else ""
        sp = seq_frames["steps_path"].iloc[0] if "steps_path" in seq_frames else ""
        self.objects = pd.read_parquet(root / op) if op else None
        self.steps = pd.read_parquet(root / sp).set_index("frame") if sp else None
        self.seg = dict(zip(seq_frames["frame"], seq_frames.get("seg_path", [""] * len(seq_frames))))
        self.root = root

    def pair(self, k: int, mask: np.ndarray) -> dict:
        if self.objects is None:
            return dict(truth_removed=-1, truth_fault="", truth_iou=np.nan)
        o = self.objects
        removed = o[(o["frame"] == k) & (o["removal_frame"] == k + 1)]["log_id"].to_numpy()
        fault = str(self.steps.loc[k + 1, "fault"]) if self.steps is not None and k + 1 in self.steps.index else ""
        iou = np.nan
        if self.seg.get(k):
            seg = cv2.imread(str(self.root / self.seg[k]), cv2.IMREAD_UNCHANGED)
            true = np.isin(seg, removed) if len(removed) else np.zeros(seg.shape, bool)
            m = mask > 0
            union = np.count_nonzero(true | m)
            iou = float(np.count_nonzero(true & m) / union) if union else np.nan
        return dict(truth_removed=int(len(removed)), truth_fault=fault, truth_iou=iou)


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


def _pair_base(b, f, diff: dict) -> dict:
    return dict(pair_id=pair_id(b.split, b.sequence, b.frame), split=b.split, sequence=b.sequence,
                frame_before=int(b.frame), frame_after=int(f.frame), rgb_path=b.rgb_path,
                depth_before_path=b.depth_path, depth_after_path=f.depth_path, method=diff.get("method", "metric"))


def masks_for_sequence(args) -> list[dict]:
    """Masks of every consecutive pair in one sequence; writes ``mask_dir/<pair_id>.png``."""
    root, seq_frames, diff, refine, mask_dir = args
    root, mask_dir = Path(root), Path(mask_dir)
    truth = _Truth(root, seq_frames.sort_values("frame"))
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
                     **truth.pair(int(b.frame), rm.mask)})
    return rows


def grasps_for_sequence(args) -> tuple[list[dict], list[dict]]:
    """Rectangles and spine stats for every pair (with a mask) of one sequence."""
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
        for r in rects:
            rect_rows.append(dict(pair_id=p.pair_id, split=p.split, sequence=p.sequence, frame=p.frame_before,
                                  removal_index=p.frame_after, rgb_path=p.rgb_path, x=r[0], y=r[1],
                                  theta=r[2], w=r[3], h=r[4], source="auto"))
    return rect_rows, spine_rows


def label_sequence(args) -> tuple[list[dict], list[dict]]:
    """Masks and rectangles of one sequence in one pass, each depth PNG decoded once (the CLI, benches).

    ``args`` = (root, seq_frames, diff, refine, grasps, mask_dir or None). Returns (pair rows with the
    spine stats, rectangle rows). No simulation truth is read.
    """
    root, seq_frames, diff, refine, grasps, mask_dir = args
    root = Path(root)
    pairs, rects = [], []
    for b, f, before, after, err in _depth_pairs(root, seq_frames):
        base = _pair_base(b, f, diff)
        if err:
            pairs.append({**base, "error": err})
            continue
        rm, stats = mask_pair(before, after, diff, refine)
        if mask_dir is not None:
            write_png(Path(mask_dir) / f"{base['pair_id']}.png", rm.mask * 255, compression=1)
        r, st = grasp_pair(rm.mask, rm.bbox, before, float(b.fx), grasps)
        pairs.append({**base, **stats, **st, "error": ""})
        rects += [dict(pair_id=base["pair_id"], frame=int(b.frame), removal_index=int(f.frame), x=g[0], y=g[1],
                       theta=g[2], w=g[3], h=g[4]) for g in r]
    return pairs, rects


def label_frames(frames: pd.DataFrame, root, diff: dict, refine: dict, grasps: dict, mask_dir=None,
                 workers: int = 2) -> tuple[pd.DataFrame, pd.DataFrame]:
    """:func:`label_sequence` over every sequence of ``frames``, sequences spread over worker processes."""
    jobs = [(str(root), g, diff, refine, grasps, mask_dir) for _, g in frames.groupby(["split", "sequence"], sort=True)]
    out = _map(label_sequence, jobs, workers)
    return pd.DataFrame([p for ps, _ in out for p in ps]), pd.DataFrame([r for _, rs in out for r in rs])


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


PAIR_COLUMNS = ["pair_id", "split", "sequence", "frame_before", "frame_after", "rgb_path", "depth_before_path",
                "depth_after_path", "mask_path", "method", "area_px", "bbox_x0", "bbox_y0", "bbox_x1", "bbox_y1",
                "n_components", "n_large_components", "largest_share", "mean_depth_change_m", "changed_share",
                "shrunk_share", "outside_change_share", "error", "truth_removed", "truth_fault", "truth_iou"]
RECT_COLUMNS = ["pair_id", "split", "sequence", "frame", "removal_index", "rgb_path", "x", "y", "theta", "w", "h",
                "source"]


def compute_masks(frames: pd.DataFrame, root, diff: dict, refine: dict, mask_dir, workers: int = 2) -> pd.DataFrame:
    jobs = [(str(root), g, diff, refine, str(mask_dir)) for _, g in frames.groupby(["split", "sequence"], sort=True)]
    rows = [r for rs in _map(masks_for_sequence, jobs, workers) for r in rs]
    df = pd.DataFrame(rows).reindex(columns=PAIR_COLUMNS)
    ints = ["area_px", "bbox_x0", "bbox_y0", "bbox_x1", "bbox_y1", "n_components", "n_large_components",
            "truth_removed"]
    df[ints] = df[ints].fillna(-1).astype("int64")
    for c in ("mask_path", "error", "truth_fault"):
        df[c] = df[c].fillna("").astype(str)
    return df


def compute_grasps(pairs: pd.DataFrame, frames: pd.DataFrame, root, grasps: dict, workers: int = 2):
    cams = frames.groupby(["split", "sequence"]).agg(fx=("fx", "first"), scale=("depth_scale_m", "first"))
    jobs = []
    for (split, seq), g in pairs.groupby(["split", "sequence"], sort=True):
        c = cams.loc[(split, seq)]
        jobs.append((str(root), g, (float(c.fx), float(c.scale)), grasps))
    out = _map(grasps_for_sequence, jobs, workers)
    rects = pd.DataFrame([r for rs, _ in out for r in rs]).reindex(columns=RECT_COLUMNS)
    spines = pd.DataFrame([s for _, ss in out for s in ss])
    if rects.empty:
        rects = rects.astype({"frame": "int64", "removal_index": "int64"})
    return rects, spines
