"""Ablation of the automatic labeller: swap one part of the auto labels for the simulation truth.

``grasps.ablate`` (issue 10) asks where the gap between auto and manual labels comes from. Each choice
replaces one part, keeps the rest automatic, and the detector is trained and evaluated the same way:

- ``none``: the auto labels as they are.
- ``axis``: the line fitted to the skeleton -> the log's true projected axis. Centres are projected onto
  it, theta is its normal, the opening is the mask's chord along that normal.
- ``opening``: the mask chord -> the log's true apparent diameter at each centre (taper and depth
  interpolated along the axis), times ``1 + grasps.open_margin`` as the chord is.
- ``centres``: the placement of centres around the centre of mass -> the manual labels' placement
  (:func:`autograsp.io.truth.visible_axis_positions`, as the simulator places them); theta and opening stay automatic
  (the spine's normal, the mask chord at those centres).
- ``qa``: the set of pairs QA keeps -> the true set (one log removed, no fault, mask IoU >= qa.bad_iou);
  applied by the qa stage (:func:`truth_keep`), the rectangles are untouched.

Every function needs simulation truth (``truth/`` of the recording, :mod:`autograsp.io.truth`); a pair
without truth raises :class:`ValueError` naming it. Angles in degrees (:mod:`autograsp.core.rect`), lengths px.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pandas as pd

from autograsp.core import rect as R
from autograsp.io.truth import TruthCache, visible_axis_positions
from autograsp.label.proposals import chord, on_mask
from autograsp.core.exact import dot2

ABLATIONS = ("none", "axis", "opening", "centres", "qa")


def _axis(log: dict):
    p0 = np.array([log["u0_px"], log["v0_px"]], float)
    p1 = np.array([log["u1_px"], log["v1_px"]], float)
    L = float(np.hypot(*(p1 - p0)))
    d = (p1 - p0) / L if L > 0 else np.array([1.0, 0.0])
    theta = float(R.normal_angle(log["axis_angle_deg"]))
    nrm = np.array([np.cos(np.radians(theta)), np.sin(np.radians(theta))])
    return p0, d, L, theta, nrm


def _chord_h(mask, c, nrm, open_margin):
    dp, dm = chord(mask, c, nrm, max_px=float(np.hypot(*mask.shape)))
    return (dp + dm) * (1 + open_margin)


def ablate_rects(
    rects: np.ndarray,
    what: str,
    mask: np.ndarray,
    log: dict,
    seg: np.ndarray | None,
    fx: float,
    open_margin: float,
    n: int,
) -> np.ndarray:
    """One pair's auto rectangles with one part swapped for the truth.

    Parameters
    ----------
    rects : (N, 5) float ndarray
        ``x, y, theta, w, h`` of the pair (px, degrees), as the labeller made them.
    what : str
        ``none`` | ``axis`` | ``opening`` | ``centres`` (``qa`` leaves rectangles alone).
    mask : (H, W) uint8 ndarray
        The pair's refined mask (non-zero = the removed log).
    log : dict
        The removed log's row of ``truth/objects.parquet`` in the frame before: ``u0_px, v0_px, u1_px,
        v1_px`` (projected axis ends, px), ``z0_cam_m, z1_cam_m`` (their camera depths, m),
        ``radius0_m, radius1_m`` (m), ``axis_angle_deg``, ``log_id``.
    seg : (H, W) uint16 ndarray or None
        True instance ids of the frame before (``centres`` needs it: where the log is visible).
    fx : float
        Focal length, px.
    open_margin : float
        ``grasps.open_margin``.
    n : int
        ``grasps.per_object``: centres placed by ``centres``.

    Returns
    -------
    (M, 5) float64 ndarray
        Rows whose centre falls outside the mask are dropped (as the labeller drops them).

    Examples
    --------
    A horizontal log 10 px across whose fitted spine came out 10 degrees off: ``axis`` restores theta.

    >>> mask = np.zeros((40, 80), np.uint8); mask[15:25, 10:70] = 1
    >>> log = dict(u0_px=10.0, v0_px=19.5, u1_px=69.0, v1_px=19.5, z0_cam_m=1.0, z1_cam_m=1.0,
    ...            radius0_m=0.005, radius1_m=0.005, axis_angle_deg=0.0, log_id=1)
    >>> auto = np.array([[40.0, 21.0, -80.0, 12.0, 13.2]])
    >>> ablate_rects(auto, "axis", mask, log, None, 1000.0, 0.3, 10).round(2)
    array([[ 40. ,  19.5, -90. ,  12. ,  13. ]])
    >>> ablate_rects(auto, "opening", mask, log, None, 1000.0, 0.3, 10)[:, 4].round(2)
    array([13.])
    """
    rects = np.asarray(rects, float).reshape(-1, 5)
    if what in ("none", "qa") or len(rects) == 0:
        return rects
    p0, d, L, theta, nrm = _axis(log)
    if what == "axis":
        t = dot2(rects[:, :2] - p0, d)
        c = p0[None] + t[:, None] * d[None]
        ok = on_mask(mask, c)
        c, w = c[ok], rects[ok, 3]
        h = _chord_h(mask, c, nrm, open_margin) if len(c) else np.zeros(0)
        return np.column_stack([c, np.full(len(c), theta), w, h]).reshape(-1, 5)
    if what == "opening":
        t = np.clip(dot2(rects[:, :2] - p0, d) / max(L, 1e-9), 0.0, 1.0)
        z = log["z0_cam_m"] + t * (log["z1_cam_m"] - log["z0_cam_m"])
        r = log["radius0_m"] + t * (log["radius1_m"] - log["radius0_m"])
        out = rects.copy()
        out[:, 4] = 2 * r * fx / z * (1 + open_margin)
        return out
    if what == "centres":
        if seg is None:
            raise ValueError("grasps.ablate centres: needs the true segmentation")
        pick = visible_axis_positions(log, seg, n)
        if pick is None:
            return rects
        c = p0[None] + pick[:, None] * (L * d)[None]
        c = c[on_mask(mask, c)]
        th = float(np.median(rects[:, 2]))
        an = np.array([np.cos(np.radians(th)), np.sin(np.radians(th))])
        h = _chord_h(mask, c, an, open_margin) if len(c) else np.zeros(0)
        return np.column_stack([c, np.full(len(c), th), np.full(len(c), float(np.median(rects[:, 3]))), h]).reshape(
            -1, 5
        )
    raise ValueError(f"grasps.ablate {what!r}: unknown ({' | '.join(ABLATIONS)})")


def _removed_log(truth: TruthCache, frame_row) -> dict | None:
    objs = truth.all_objects(frame_row)
    k = int(frame_row["frame"])
    rows = objs[(objs["frame"] == k) & (objs["removal_frame"] == k + 1)]
    return rows.iloc[0].to_dict() if len(rows) == 1 else None


def ablate_grasps(
    rects: pd.DataFrame, pairs: pd.DataFrame, frames: pd.DataFrame, root, what: str, open_margin: float, n: int
) -> pd.DataFrame:
    """The GRASPS table (rank-0 labels, before propagation) with ``what`` swapped for the truth.

    Pairs whose truth has not exactly one removed log (a fault: QA's business) keep their rectangles.

    Raises
    ------
    ValueError
        ``what`` is unknown, or a pair's recording has no simulation truth (the message names the pair).
    """
    if what not in ABLATIONS:
        raise ValueError(f"grasps.ablate {what!r}: unknown ({' | '.join(ABLATIONS)})")
    if what in ("none", "qa") or rects.empty:
        return rects
    root = Path(root)
    truth = TruthCache(root)
    fr = frames.set_index(["split", "sequence", "frame"])
    pr = pairs.set_index("pair_id")
    parts = []
    for pid, g in rects.groupby("pair_id", sort=False):
        p = pr.loc[pid]
        frow = fr.loc[(p.split, p.sequence, int(p.frame_before))].to_dict()
        frow["frame"] = int(p.frame_before)
        if not truth.has_truth(frow):
            raise ValueError(f"{pid}: grasps.ablate {what} needs simulation truth, this recording has none")
        log = _removed_log(truth, frow)
        if log is None:
            parts.append(g)
            continue
        mask = cv2.imread(str(root / p.mask_path), cv2.IMREAD_GRAYSCALE)
        seg = truth.seg(frow) if what == "centres" else None
        new = ablate_rects(R.from_frame(g), what, mask, log, seg, float(frow["fx"]), open_margin, n)
        base = g.iloc[[0] * len(new)].reset_index(drop=True)
        parts.append(
            R.to_frame(new, **{c: base[c].to_numpy() for c in g.columns if c not in R.COLUMNS}).reindex(
                columns=list(g.columns)
            )
        )
    return pd.concat(parts, ignore_index=True) if parts else rects


def truth_keep(qa: pd.DataFrame, pairs: pd.DataFrame, bad_iou: float) -> pd.DataFrame:
    """The QA table with the kept set replaced by the true one (``grasps.ablate: qa``): a pair is kept when
    one log was removed, no fault was injected and its mask IoU is at least ``bad_iou``; the others get the
    reason ``truth``.

    Raises
    ------
    ValueError
        A pair has no simulation truth (``truth_removed`` -1).
    """
    m = qa.merge(pairs[["pair_id", "truth_removed", "truth_fault", "truth_iou"]], on="pair_id", how="left")
    if (m["truth_removed"] < 0).any():
        raise ValueError(
            f"{m.loc[m['truth_removed'] < 0, 'pair_id'].iloc[0]}: grasps.ablate qa needs "
            f"simulation truth, this recording has none"
        )
    keep = (m["truth_removed"] == 1) & m["truth_fault"].isin(["none", ""]) & (m["truth_iou"] >= bad_iou)
    return qa.assign(keep=keep.to_numpy(), reasons=np.where(keep, "", "truth"))
