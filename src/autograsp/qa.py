"""Automatic quality checks of label pairs, each with a named reason, plus a person's reject list.

A pair is kept when no reason applies. Every threshold is scale-free: areas and lengths in cm (through the
mask's depth and fx), shares of the valid frame, camera motion in pixels of registration, depth change in
multiples of the noise measured on the pair (``diff.method: adaptive``). Reasons:

- ``unreadable``: a frame of the pair could not be read, or has no valid depth (the message is in pairs.error)
- ``mask_too_small`` / ``mask_too_large``: refined mask area outside [``min_area_cm2``, ``max_area_cm2``]
  (nothing removed / not one object)
- ``multiple_objects``: more than ``max_large_components`` components of at least
  ``refine.large_component_cm2``, or the largest holds less than ``min_largest_share`` of the change (two
  objects taken)
- ``camera_moved``: the registration of what did not change finds a motion above ``max_motion_px``
  (unless ``correct_motion`` warped it away, up to ``max_correct_px``)
- ``scene_disturbed``: change of either sign beyond the noise on more than ``max_outside_change`` of the
  valid frame away from the mask (the pile resettled, a hand left something)
- ``depth_shrank``: more than ``max_shrunk_cm2`` came closer beyond the noise (something added or moved)
- ``skeleton_short``: spine shorter than ``min_spine_cm``
- ``not_elongated``: with ``objects: logs`` only, spine length over median opening below ``min_elongation``
  (a shape prior of logs; ``objects: any``, the default, keeps boxes and bowls)
- ``opening_outlier``: the pair's median opening h more than ``max_opening_dev`` (relative) from its
  sequence's median
- ``no_grasps``: no rectangle could be placed
- ``manual: <text>``: listed in qa/rejects.csv by a person (:mod:`autograsp.io.rejects`, ``autograsp review``)
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from autograsp.config import QAParams

REASONS = ("unreadable", "mask_too_small", "mask_too_large", "multiple_objects", "camera_moved", "scene_disturbed",
           "depth_shrank", "skeleton_short", "not_elongated", "opening_outlier", "no_grasps")


def qa_reasons(pairs: pd.DataFrame, spines: pd.DataFrame, cfg: QAParams, rejects: dict[str, str] | None = None
               ) -> pd.DataFrame:
    """The QA verdict of every pair.

    Parameters
    ----------
    pairs : pandas.DataFrame
        The PAIRS table (:data:`autograsp.io.schemas.PAIRS`): areas in px, shares in [0, 1], ``error``
        '' for a readable pair.
    spines : pandas.DataFrame
        The SPINES table (:data:`autograsp.io.schemas.SPINES`); a pair without a row has no spine (its
        spine length, elongation and rectangle count read as 0).
    cfg : autograsp.config.QAParams
        The ``qa`` params (thresholds in px, shares and ratios as named there).
    rejects : dict of str to str, optional
        pair_id -> reason: a person's rejects (``qa/rejects.csv``, :func:`autograsp.io.rejects.read_rejects`);
        each adds ``manual: <reason>`` to the automatic reasons. None: no rejects.

    Returns
    -------
    pandas.DataFrame
        The QA table (:data:`autograsp.io.schemas.QA`), one row per pair in the order of ``pairs``:
        ``pair_id`` (str), ``keep`` (bool, no reason applies), ``reasons`` (str, ';'-joined names of
        :data:`REASONS` in that order then the manual one, '' when kept). Pure: reads no file.
    """
    rejects = rejects or {}
    df = pairs.merge(spines, on="pair_id", how="left")
    df["h_median_px"] = df["h_median_px"].astype(float)
    seq_med = df.groupby(["split", "sequence"])["h_median_px"].transform("median")
    rows = []
    for r, smed in zip(df.itertuples(index=False), seq_med):
        why = []
        if r.error:
            why.append("unreadable")
        else:
            big_enough = r.area_cm2 >= cfg.min_area_cm2
            if not big_enough:
                why.append("mask_too_small")
            if r.area_cm2 > cfg.max_area_cm2:
                why.append("mask_too_large")
            if big_enough and (r.n_large_components > cfg.max_large_components
                               or r.largest_share < cfg.min_largest_share):
                why.append("multiple_objects")
            if r.motion_px > cfg.max_motion_px and not r.motion_corrected:
                why.append("camera_moved")
            if r.outside_change_share > cfg.max_outside_change:
                why.append("scene_disturbed")
            if r.shrunk_cm2 > cfg.max_shrunk_cm2:
                why.append("depth_shrank")
            if big_enough:
                n_rects = 0 if pd.isna(r.n_rects) else int(r.n_rects)
                spine_cm = r.spine_length_cm if not pd.isna(r.spine_length_cm) else 0.0
                if spine_cm < cfg.min_spine_cm:
                    why.append("skeleton_short")
                elif cfg.objects == "logs" and (r.elongation if not pd.isna(r.elongation) else 0) < cfg.min_elongation:
                    why.append("not_elongated")
                if n_rects == 0:
                    why.append("no_grasps")
                elif smed and np.isfinite(smed) and abs(r.h_median_px / smed - 1) > cfg.max_opening_dev:
                    why.append("opening_outlier")
        if r.pair_id in rejects:
            why.append(f"manual: {rejects[r.pair_id]}")
        rows.append(dict(pair_id=r.pair_id, keep=not why, reasons=";".join(why)))
    return pd.DataFrame(rows, columns=["pair_id", "keep", "reasons"])


def fault_scores(pairs: pd.DataFrame, qa: pd.DataFrame, bad_iou: float) -> dict:
    """QA scored against simulation truth.

    ``qa_fault_recall``: share of pairs with an injected fault that QA rejects. ``qa_false_reject_rate``:
    share of clean pairs (no injected fault and a mask IoU with the truth of at least ``bad_iou``) that
    QA rejects. Pairs with no fault but a bad mask (the pile resettled a lot) are counted apart: rejecting
    them is right, keeping them is a miss.

    Parameters
    ----------
    pairs : pandas.DataFrame
        The PAIRS table; ``truth_fault`` ('' unknown, 'none' or the fault's name) and ``truth_iou`` (float,
        NaN unknown) are read. Pairs without truth are left out.
    qa : pandas.DataFrame
        The QA table of :func:`qa_reasons`.
    bad_iou : float
        A no-fault pair whose mask IoU is below this is a bad mask, not a clean pair (``qa.bad_iou``).

    Returns
    -------
    dict
        ``qa_faults`` (int), ``qa_fault_recall`` and ``qa_false_reject_rate`` (float in [0, 1], NaN when
        there is nothing to count), ``qa_per_fault`` (fault name -> ``{"n", "rejected"}``),
        ``qa_clean_pairs``, ``qa_bad_mask_pairs``, ``qa_bad_mask_rejected`` (int).
    """
    df = pairs[["pair_id", "truth_fault", "truth_iou"]].merge(qa, on="pair_id")
    df = df[df["truth_fault"] != ""]
    fault = df[df["truth_fault"] != "none"]
    nofault = df[df["truth_fault"] == "none"]
    clean = nofault[nofault["truth_iou"] >= bad_iou]
    natural = nofault[~(nofault["truth_iou"] >= bad_iou)]
    per = {f: dict(n=int(len(g)), rejected=int((~g["keep"]).sum())) for f, g in fault.groupby("truth_fault")}
    return dict(
        qa_faults=int(len(fault)),
        qa_fault_recall=float((~fault["keep"]).mean()) if len(fault) else float("nan"),
        qa_false_reject_rate=float((~clean["keep"]).mean()) if len(clean) else float("nan"),
        qa_per_fault=per,
        qa_clean_pairs=int(len(clean)),
        qa_bad_mask_pairs=int(len(natural)),
        qa_bad_mask_rejected=int((~natural["keep"]).sum()),
    )
