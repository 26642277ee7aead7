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

**Across a camera bump** (``bumps``, the ``grasps.propagate_bumps`` param): a pair whose camera moved has a
verified registered motion (the PAIRS ``motion_*`` columns, label/pair.py ``register_pair``). With it, that
pair's change is measured after warping its later depth onto the earlier one, and the log's guarded region
and rectangles are carried into the earlier frame's pixels by the inverse motion: the same proof, in the
earlier frame's coordinates. What the 2-D motion leaves (the parallax of a camera that also translated,
about a pixel per centimetre of height difference at the default bumps) is below the opening of
``noise_px`` or stops propagation; a region that leaves the frame by more than half stops it too. Without
``bumps`` (the default) a bumped pair changes every depth edge and stops propagation.

**A neighbour taken away beside the log** (``above_m``, the ``grasps.propagate_guard: beside`` param): a
change on the guard band alone stops propagation unless :func:`beside_only` finds that what left lay level
with the log's adjacent surface or below it (it lay beside the log), not higher (it rested on it). A change
on the mask itself always stops it.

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
from autograsp.label.motion import Motion, warp_to
from autograsp.core.exact import affine_points, compose_affine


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
    found = free_frames(region, changes, k)
    return found[-1][0] if found else k


def margin_px_at(margin_m: float, fx: float, depth_m, mask: np.ndarray) -> int:
    """The guard band in pixels: ``margin_m`` at the mask's median depth (m) for focal length ``fx`` (px)."""
    if depth_m is None:
        return 0
    z = depth_m[(mask > 0) & (depth_m > 0)]
    return int(round(margin_m * fx / float(np.median(z)))) if len(z) else 0


def _compose(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The 2x3 affine of ``a`` after ``b`` (x -> a(b(x)))."""
    return compose_affine(a, b)


def moved_rects(g: pd.DataFrame, T: np.ndarray, width: int, height: int) -> pd.DataFrame:
    """Rectangles carried by the rigid 2-D motion ``T`` (2x3, px -> px): centres mapped, theta turned by the
    motion's rotation and wrapped to [-90, 90) degrees, w and h kept; rows whose centre leaves the
    ``width`` x ``height`` frame dropped.

    Examples
    --------
    A turn by 2 degrees and a shift of (3, 1) px; the second centre leaves the 100 x 50 frame (x = 101.8):

    >>> g = pd.DataFrame(dict(x=[10.0, 99.0], y=[20.0, 5.0], theta=[-89.0, 0.0], w=[4.0, 4.0], h=[9.0, 9.0]))
    >>> T = np.array([[np.cos(np.radians(2)), -np.sin(np.radians(2)), 3.0], [np.sin(np.radians(2)), np.cos(np.radians(2)), 1.0]])
    >>> r = moved_rects(g, T, 100, 50); [round(float(v), 2) for v in (r.x.iloc[0], r.y.iloc[0], r.theta.iloc[0])], len(r)
    ([12.3, 21.34, -87.0], 1)
    """
    xy = affine_points(np.c_[g["x"].to_numpy(float), g["y"].to_numpy(float)], T)
    rot = float(np.degrees(np.arctan2(T[1, 0], T[0, 0])))
    theta = (g["theta"].to_numpy(float) + rot + 90.0) % 180.0 - 90.0
    out = g.assign(x=xy[:, 0], y=xy[:, 1], theta=theta)
    inside = (xy[:, 0] >= 0) & (xy[:, 0] <= width - 1) & (xy[:, 1] >= 0) & (xy[:, 1] <= height - 1)
    return out[inside]


def _moved_region(region: np.ndarray, T: np.ndarray) -> np.ndarray:
    """``region`` (bool, frame k's pixels) in the pixels T maps frame k to (nearest neighbour)."""
    H, W = region.shape
    return (
        cv2.warpAffine(
            region.astype(np.uint8), T, (W, H), flags=cv2.INTER_NEAREST, borderMode=cv2.BORDER_CONSTANT, borderValue=0
        )
        > 0
    )


def beside_only(
    change: np.ndarray,
    mask: np.ndarray,
    band: np.ndarray,
    before: np.ndarray,
    after: np.ndarray,
    margin_px: int,
    above_m: float,
) -> bool:
    """Whether a pair's change on a log's guard band is a neighbour taken away *beside* the log, not from on it.

    A neighbour that rested on the log lay higher than the log's own surface next to it; one that lay beside
    it, on the ground or on the same log below, lay level with that surface or lower. So the change is beside
    only when nothing changed on the log's mask, the depth grew on most changed pixels of the band (something
    left; where the depth shrank something came), and the median depth there before the pair was not nearer to
    the camera than the median depth of the log's mask within ``margin_px`` of it by more than ``above_m``.

    Parameters
    ----------
    change : (H, W) bool
        The pair's change (:func:`change_mask`), in the pixels of its earlier frame.
    mask, band : (H, W) bool
        The log's mask and its guarded region (:func:`guarded_region`) in the same pixels.
    before, after : (H, W) float32 or None
        Depth (m, 0 = no reading) of the pair's two frames in those pixels; None: not known (not beside).
    margin_px : int
        The guard band's width, px.
    above_m : float
        How much nearer than the log's adjacent surface the neighbour may have lain, m.

    Examples
    --------
    >>> z = np.full((30, 40), 0.90, np.float32); log = np.zeros((30, 40), bool); log[10:20, 5:20] = True
    >>> z[log] = 0.86; band = guarded_region(log, 4); ch = np.zeros_like(log); ch[10:20, 21:24] = True
    >>> after = z.copy(); after[ch] = 0.95
    >>> beside = z.copy(); beside[ch] = 0.87     # a neighbour level with the log: taken away beside it
    >>> on_it = z.copy(); on_it[ch] = 0.84       # 2 cm nearer: it rested on the log
    >>> beside_only(ch, log, band, beside, after, 4, 0.005), beside_only(ch, log, band, on_it, after, 4, 0.005)
    (True, False)
    """
    if before is None or after is None or np.any(change & mask):
        return False
    cc = change & band
    zb, za = before[cc], after[cc]
    ok = (zb > 0) & (za > 0)
    if not ok.any() or np.mean(za[ok] > zb[ok]) < 0.5:
        return False
    near = mask & guarded_region(cc, margin_px) & (before > 0)
    if not near.any():
        return False
    return bool(np.median(zb[ok]) - np.median(before[near]) >= -above_m)


def free_frames(
    region: np.ndarray,
    changes: list,
    k: int,
    motions: list | None = None,
    min_in_view: float = 0.5,
    mask: np.ndarray | None = None,
    depths: list | None = None,
    margin_px: int = 0,
    above_m: float | None = None,
) -> list:
    """The frames j < k from which ``region`` stayed unchanged until position k, each with the motion that
    carries frame k's pixels into frame j's (:func:`earliest_free_frame`, across camera motion, and past a
    neighbour taken away beside the log).

    Parameters
    ----------
    region, changes, k : as :func:`earliest_free_frame`; ``changes[i]`` of a moved pair is in frame i's
        pixels (the later depth warped onto the earlier one).
    motions : list of Motion or None, optional
        ``motions[i]``: the camera motion of pair (i, i + 1) (frame i -> frame i + 1 pixels), None where the
        camera stood still. None: no pair moved.
    min_in_view : float
        Propagation stops where less than this share of the region stays in the frame.
    mask, depths, margin_px, above_m : optional
        With ``above_m`` set, a change on the guard band that :func:`beside_only` calls a neighbour taken
        away beside the log does not stop propagation; ``mask`` is the log's mask (frame k's pixels),
        ``depths`` the sequence's depth frames, ``margin_px`` the band's width. None: any change stops it.

    Returns
    -------
    list of (j, T): T the 2x3 affine from frame k's pixels to frame j's (None: the identity); j descending.
    """
    out, T, reg, j = [], None, region, k
    n0 = max(int(np.count_nonzero(region)), 1)
    H, W = region.shape
    while j > 0:
        mo = motions[j - 1] if motions is not None else None
        if mo is not None:
            step = cv2.invertAffineTransform(mo.matrix(W, H))  # frame j -> frame j - 1 pixels
            T = step if T is None else _compose(step, T)
            reg = _moved_region(region, T)
            if np.count_nonzero(reg) < min_in_view * n0:
                break
        c = changes[j - 1]
        if c is None:
            break
        if np.any(c[reg]):
            if above_m is None or mask is None or depths is None:
                break
            before, after = depths[j - 1], depths[j]
            if after is not None and mo is not None:
                after = warp_to(after, mo, cv2.INTER_NEAREST)
            m_j = mask if T is None else _moved_region(mask, T)
            if not beside_only(c, m_j, reg, before, after, margin_px, above_m):
                break
        j -= 1
        out.append((j, T))
    return out


def propagate_sequence(
    rects: pd.DataFrame,
    masks: dict,
    depths: list,
    frame_rows: list,
    diff: DiffParams,
    margin_m: float,
    noise_px: int,
    changes: list | None = None,
    motions: list | None = None,
    above_m: float | None = None,
) -> pd.DataFrame:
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
        array), else None: computed here from ``depths``. Not used where ``motions[i]`` is set.
    motions : list of Motion or None, optional
        ``motions[i]``: the verified camera motion of pair (i, i + 1) to propagate across (module
        docstring), None where the camera stood still; that pair's change is measured here, on its later
        depth warped onto the earlier one. None: no motion is crossed (a bumped pair stops propagation).
    above_m : float, optional
        The guard band's test (:func:`beside_only`), m; None: any change on it stops propagation.

    Returns
    -------
    DataFrame of the propagated rows only (GRASPS columns), sorted by (pair_id, frame).
    """
    pos = {int(f["frame"]): i for i, f in enumerate(frame_rows)}
    known = changes if changes is not None else [None] * max(len(depths) - 1, 0)
    moves = motions if motions is not None else [None] * len(known)
    changes = []
    for a, b, c, mo in zip(depths[:-1], depths[1:], known, moves):
        ok = a is not None and b is not None and a.shape == b.shape
        if mo is not None:
            c = change_mask(a, warp_to(b, mo, cv2.INTER_NEAREST), diff, noise_px) if ok else None
            changes.append(c)
            continue
        changes.append(c if c is not None else change_mask(a, b, diff, noise_px) if ok else None)
    out = []
    for pid, g in rects.groupby("pair_id", sort=True):
        k = pos[int(g["frame"].iloc[0])]
        m = masks.get(pid)
        if m is None or k == 0:
            continue
        mpx = margin_px_at(margin_m, float(frame_rows[k]["fx"]), depths[k], m)
        region = guarded_region(m, mpx)
        if changes[k - 1] is not None and region.shape != changes[k - 1].shape:
            continue
        H, W = region.shape
        found = free_frames(region, changes, k, motions, mask=m > 0, depths=depths, margin_px=mpx, above_m=above_m)
        for j, T in sorted(found, key=lambda jt: jt[0]):
            fr = frame_rows[j]
            gj = g if T is None else moved_rects(g, T, W, H)
            if len(gj):
                out.append(gj.assign(frame=int(fr["frame"]), rgb_path=fr["rgb_path"], removal_rank=k - j))
    cols = list(schemas.GRASPS)
    if not out:
        return schemas.empty(schemas.GRASPS)
    return pd.concat(out, ignore_index=True)[cols].sort_values(["pair_id", "frame"], kind="stable")


def _sequence_job(args, cached_only: bool = False) -> pd.DataFrame | None:
    """The propagated rows of one sequence (``args``: what :func:`propagate_labels` packs), through the memo;
    with ``cached_only`` the memo's hit or None (:func:`autograsp.label.memo.map_cached`)."""
    root, rects, seq_pairs, seq_frames, diff, margin_m, noise_px, bumps, above_m = args
    root = Path(root)
    key = memo.step_key(
        "propagate",
        root,
        [rects, seq_pairs, seq_frames],
        {1: ("mask_path", "change_path"), 2: ("depth_path",)},
        (diff, margin_m, noise_px, bumps, above_m),
        content_only=("mask_path", "change_path"),
    )
    hit = memo.load("propagate", key)
    if hit is not None or cached_only:
        return hit
    out = _sequence_rows(root, rects, seq_pairs, seq_frames, diff, margin_m, noise_px, bumps, above_m)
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


def pair_motions(seq_pairs: pd.DataFrame, frame_numbers) -> list:
    """``motions[i]`` for the pair (i, i + 1) of a sequence whose frames are ``frame_numbers`` (in order): its
    verified camera motion (PAIRS ``motion_px`` > 0: ``motion_dx_px``, ``motion_dy_px``, ``motion_rot_deg``),
    else None."""
    pos = {int(f): i for i, f in enumerate(frame_numbers)}
    out = [None] * max(len(pos) - 1, 0)
    if "motion_px" not in seq_pairs.columns:
        return out
    for p in seq_pairs.itertuples(index=False):
        i = pos.get(int(p.frame_before))
        if i is not None and i < len(out) and float(p.motion_px) > 0:
            out[i] = Motion(float(p.motion_dx_px), float(p.motion_dy_px), float(p.motion_rot_deg), 0.0)
    return out


def _sequence_rows(
    root: Path,
    rects,
    seq_pairs,
    seq_frames,
    diff,
    margin_m,
    noise_px,
    bumps: bool = False,
    above_m: float | None = None,
) -> pd.DataFrame:
    """The propagated rows of one sequence from its files: each pair's change from the masks step's PNG
    where the PAIRS row has one (``change_path``; the same array :func:`change_mask` computes), else from
    the depth; the depth itself only where a label's guard band needs its scale, with ``bumps`` on both
    frames of a pair whose camera moved, and with ``above_m`` (:func:`beside_only`) every frame."""
    frames = seq_frames.sort_values("frame")
    stored = {}
    if "change_path" in seq_pairs.columns:
        stored = {
            int(p.frame_before): p.change_path
            for p in seq_pairs.itertuples(index=False)
            if isinstance(p.change_path, str) and p.change_path
        }
    flist = list(frames.itertuples(index=False))
    labelled = set(rects["frame"].astype(int))
    need_depth = {i for i, f in enumerate(flist) if int(f.frame) in labelled or above_m is not None}
    motions = pair_motions(seq_pairs, [f.frame for f in flist]) if bumps else None
    for i, f in enumerate(flist[:-1]):
        if int(f.frame) not in stored or (motions is not None and motions[i] is not None):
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
    changes = [
        _read_change(root, stored[int(f.frame)], noise_px) if int(f.frame) in stored else None for f in flist[:-1]
    ]
    rows = [dict(frame=int(f.frame), rgb_path=f.rgb_path, fx=float(f.fx)) for f in flist]
    if motions is not None and not any(m is not None for m in motions):
        motions = None  # no bump: the path without motion (the same rows)
    return propagate_sequence(
        rects, masks, depths, rows, diff, margin_m, noise_px, changes=changes, motions=motions, above_m=above_m
    )


def propagate_labels(
    grasps: pd.DataFrame,
    pairs: pd.DataFrame,
    frames: pd.DataFrame,
    root,
    diff: DiffParams,
    margin_m: float,
    noise_px: int,
    workers: int,
    bumps: bool = False,
    above_m: float | None = None,
) -> pd.DataFrame:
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
    bumps : bool
        Propagate across pairs whose camera moved, by their registered motion (module docstring).
    above_m : float, optional
        Propagate past a neighbour taken away beside the log (:func:`beside_only` with this height, m);
        None: any change on the guard band stops propagation.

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
        jobs.append((str(root), r, sp, sf, diff, margin_m, noise_px, bumps, above_m))
    extra = [e for e in memo.map_cached(_sequence_job, jobs, workers) if len(e)]
    out = pd.concat([g, *extra], ignore_index=True) if extra else g.reset_index(drop=True)
    out["removal_rank"] = out["removal_rank"].astype(np.int64)
    out["frame"] = out["frame"].astype(np.int64)
    return out.sort_values(["split", "sequence", "frame", "removal_rank", "pair_id"], kind="stable").reset_index(
        drop=True
    )


def labels_per_frame(grasps: pd.DataFrame) -> pd.DataFrame:
    """Per labelled frame: rectangles and distinct source pairs (logs), by removal rank 0 and all ranks.

    Returns a DataFrame with columns split, sequence, frame, rects, logs, rects_rank0, logs_rank0."""
    key = ["split", "sequence", "frame"]
    r0 = grasps[grasps["removal_rank"] == 0]
    a = grasps.groupby(key).agg(rects=("x", "size"), logs=("pair_id", "nunique"))
    b = r0.groupby(key).agg(rects_rank0=("x", "size"), logs_rank0=("pair_id", "nunique"))
    return a.join(b, how="left").fillna(0).astype(np.int64).reset_index()
