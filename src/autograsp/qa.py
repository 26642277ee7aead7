"""Automatic quality checks of label pairs, each with a named reason, plus a person's reject list.

A pair is kept when no reason applies. Every threshold is scale-free: areas and lengths in cm (through the
mask's depth and fx), shares of the valid frame, camera motion in pixels of registration, depth change in
multiples of the noise measured on the pair (``diff.method: adaptive``). The reasons are the rows of one
table, :data:`RULES` (name, the ``qa.*`` params it reads, its check); :data:`REASONS` lists their names:

- ``unreadable``: a frame of the pair could not be read, or has no valid depth (the message is in pairs.error)
- ``mask_too_small`` / ``mask_too_large``: refined mask area outside [``min_area_cm2``, ``max_area_cm2``]
  (nothing removed / not one object)
- ``multiple_objects``: more than ``max_large_components`` components of at least
  ``refine.large_component_cm2``, or the largest holds less than ``min_largest_share`` of the change (two
  objects taken); a large component that is a neighbour that settled (its depth grew by less than
  ``refine.settle_depth_ratio`` and its colour changed by less than ``refine.settle_rgb_ratio`` of the kept
  one's: ``label.pair.settled_components``) is not counted
- ``camera_moved``: the registration of what did not change finds a motion above ``max_motion_px`` (px),
  verified on the depth (unless the PAIRS table says it was warped away, ``motion_corrected``), or one
  above ``max_motion_fit_px`` that the depth did not verify (a bump that mostly translates shows parallax a
  2-D motion leaves; then only the change away from the mask told, and that depends on the noise: 13 % of
  the frame on one pair, 2 % with the same pair's noise added, ``bench/qa_stability.py``)
- ``scene_disturbed``: change of either sign beyond the noise on more than ``max_outside_change`` of the
  valid frame away from the mask (the pile resettled, a hand left something)
- ``depth_shrank``: more than ``max_shrunk_cm2`` came closer beyond the noise (something added or moved)
- ``skeleton_short``: spine shorter than ``min_spine_cm``
- ``not_elongated``: with ``objects: logs`` only, spine length over median opening below ``min_elongation``
  (a shape prior of logs; ``objects: any``, the default, keeps boxes and bowls)
- ``opening_outlier``: with ``objects: logs`` only, the pair's median opening h more than ``max_opening_dev``
  (relative) from the median of the other pairs of its sequence whose grasps are of the same kind (rim grasps of
  a hollow mask, or grasps across a body: SPINES ``rim``), when there are at least :data:`MIN_OTHER_PAIRS` of
  them (a prior of a pile of one kind of object: logs of similar widths; in a sequence of different things a
  bowl's rim grasps and a box's are both "outliers")
- ``no_grasps``: no rectangle could be placed (not counted where the only centres ran off the frame:
  the pair is right, the object is just cut by the image border, ``grasps.border``)
- ``manual: <text>``: listed in qa/rejects.csv by a person (:mod:`autograsp.io.rejects`, ``autograsp review``)
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
import pandas as pd

from autograsp.config import QAParams


@dataclass(frozen=True)
class Rule:
    """One named QA reason: ``check(row, cfg)`` is True when it applies to a pair.

    ``row`` is one pair's PAIRS row merged with its SPINES row, a pair without a spine reading 0 for
    ``n_rects``, ``spine_length_cm``, ``elongation`` and ``border_dropped`` and False for ``rim``, plus
    ``seq_h_median_px`` (the median opening of the other pairs of its sequence with grasps of its kind,
    :func:`others_median`; NaN with fewer than :data:`MIN_OTHER_PAIRS`); ``cfg`` the :class:`~autograsp.config.QAParams`. ``params`` names the ``qa.*`` keys it reads;
    ``alone`` rules, when they apply, are the only reason (no other rule is looked at).
    """

    name: str
    params: tuple
    check: Callable
    alone: bool = False


def _big(r, c) -> bool:  # the mask is large enough for its shape to be judged
    return r.area_cm2 >= c.min_area_cm2


def _moved(r, c) -> bool:  # the fit is from the colour frames: it does not move with millimetres of depth noise
    fit = getattr(r, "motion_fit_px", 0.0)
    return not r.motion_corrected and (
        r.motion_px > c.max_motion_px or bool(np.isfinite(fit) and fit > c.max_motion_fit_px)
    )


#: The fewest other pairs of a sequence, with grasps of the pair's kind, that ``opening_outlier`` compares a pair
#: with. Their median is the reference: of 3 or more it is one of their own openings, and one of them
#: being off itself (a second faulty pair) cannot move it outside the others' range; the median of 2 is their
#: mean, which one wrong pair moves anywhere, and with 1 the rule would only say the two differ, not which is off.
MIN_OTHER_PAIRS = 3


def _outlier(r, c) -> bool:
    m = r.seq_h_median_px  # the median opening of the sequence's other pairs of the same grasp kind (NaN: too few)
    return bool(c.objects == "logs" and m and np.isfinite(m) and abs(r.h_median_px / m - 1) > c.max_opening_dev)


def others_median(df: pd.DataFrame, value: str, by: list[str], min_others: int = MIN_OTHER_PAIRS) -> pd.Series:
    """Per row of ``df``, the median of ``value`` over the OTHER rows of its ``by`` group with a finite value
    (leave-one-out), NaN where fewer than ``min_others`` such rows are left. Pure; index of ``df``.

    >>> d = pd.DataFrame(dict(s=["a"] * 4 + ["b"] * 2, h=[10.0, 11.0, 12.0, 40.0, 9.6, 123.0]))
    >>> others_median(d, "h", ["s"]).round(1).tolist()
    [12.0, 12.0, 11.0, 11.0, nan, nan]
    """
    out = pd.Series(np.nan, index=df.index)
    for _, g in df.groupby(by, sort=False):
        v = g[value].to_numpy(float)
        ok = np.isfinite(v)
        for i, idx in enumerate(g.index):
            rest = v[ok & (np.arange(len(v)) != i)]
            if len(rest) >= min_others:
                out[idx] = float(np.median(rest))
    return out


#: The QA rules, in the order their names are reported. A new rule is a row here, its threshold in
#: config/qa.py and params.yaml, and its test.
RULES = (
    Rule("unreadable", (), lambda r, c: bool(r.error), alone=True),
    Rule("mask_too_small", ("min_area_cm2",), lambda r, c: not _big(r, c)),
    Rule("mask_too_large", ("max_area_cm2",), lambda r, c: r.area_cm2 > c.max_area_cm2),
    Rule(
        "multiple_objects",
        ("max_large_components", "min_largest_share"),
        lambda r, c: (
            _big(r, c) and (r.n_large_components > c.max_large_components or r.largest_share < c.min_largest_share)
        ),
    ),
    Rule("camera_moved", ("max_motion_px", "max_motion_fit_px"), _moved),
    Rule("scene_disturbed", ("max_outside_change",), lambda r, c: r.outside_change_share > c.max_outside_change),
    Rule("depth_shrank", ("max_shrunk_cm2",), lambda r, c: r.shrunk_cm2 > c.max_shrunk_cm2),
    Rule("skeleton_short", ("min_spine_cm",), lambda r, c: _big(r, c) and r.spine_length_cm < c.min_spine_cm),
    Rule(
        "not_elongated",
        ("objects", "min_elongation"),
        lambda r, c: (
            _big(r, c)
            and r.spine_length_cm >= c.min_spine_cm
            and c.objects == "logs"
            and r.elongation < c.min_elongation
        ),
    ),
    Rule(
        "opening_outlier", ("objects", "max_opening_dev"), lambda r, c: _big(r, c) and r.n_rects > 0 and _outlier(r, c)
    ),
    Rule("no_grasps", (), lambda r, c: _big(r, c) and r.n_rects == 0 and not r.border_dropped),
)
REASONS = tuple(rule.name for rule in RULES)


def pair_reasons(row, cfg: QAParams, rules=RULES) -> list[str]:
    """The names of the ``rules`` that apply to one prepared row (see :class:`Rule`), in table order."""
    out = []
    for rule in rules:
        if rule.check(row, cfg):
            if rule.alone:
                return [rule.name]
            out.append(rule.name)
    return out


def qa_reasons(
    pairs: pd.DataFrame, spines: pd.DataFrame, cfg: QAParams, rejects: dict[str, str] | None = None, rules=RULES
) -> pd.DataFrame:
    """The QA verdict of every pair.

    Parameters
    ----------
    pairs : pandas.DataFrame
        The PAIRS table (:data:`autograsp.io.schemas.PAIRS`): areas in px and cm^2, shares in [0, 1],
        ``error`` '' for a readable pair.
    spines : pandas.DataFrame
        The SPINES table (:data:`autograsp.io.schemas.SPINES`); a pair without a row has no spine (its
        spine length, elongation and rectangle count read as 0).
    cfg : autograsp.config.QAParams
        The ``qa`` params (areas in cm^2, lengths in cm, motion in px, shares and ratios as named there).
    rejects : dict of str to str, optional
        pair_id -> reason: a person's rejects (``qa/rejects.csv``, :func:`autograsp.io.rejects.read_rejects`);
        each adds ``manual: <reason>`` to the automatic reasons. None: no rejects.
    rules : tuple of Rule
        The rules applied (:data:`RULES`).

    Returns
    -------
    pandas.DataFrame
        The QA table (:data:`autograsp.io.schemas.QA`), one row per pair in the order of ``pairs``:
        ``pair_id`` (str), ``keep`` (bool, no reason applies), ``reasons`` (str, ';'-joined names of the
        rules that apply, in table order (:data:`REASONS`), then the manual one; '' when kept). Pure: reads
        no file.
    """
    rejects = rejects or {}
    df = pairs.merge(spines, on="pair_id", how="left")
    df["h_median_px"] = df["h_median_px"].astype(float)
    df["n_rects"] = df["n_rects"].fillna(0).astype(int)
    # a spines table from before the column (or a hand-made one) has no rim: every grasp went across a body
    df["rim"] = df["rim"].fillna(False).astype(bool) if "rim" in df else False
    df["seq_h_median_px"] = others_median(
        df.assign(h_median_px=df["h_median_px"].where(df["n_rects"] > 0)), "h_median_px", ["split", "sequence", "rim"]
    )
    # a spines table from before grasps.border (or a hand-made one) has no border_dropped: nothing was dropped
    df["border_dropped"] = df["border_dropped"].fillna(0).astype(int) if "border_dropped" in df else 0
    for col in ("spine_length_cm", "elongation"):
        df[col] = df[col].astype(float).fillna(0.0)
    rows = []
    for r in df.itertuples(index=False):
        why = pair_reasons(r, cfg, rules)
        if r.pair_id in rejects:
            why.append(f"manual: {rejects[r.pair_id]}")
        rows.append(dict(pair_id=r.pair_id, keep=not why, reasons=";".join(why)))
    return pd.DataFrame(rows, columns=["pair_id", "keep", "reasons"])


def fault_scores(pairs: pd.DataFrame, qa: pd.DataFrame, bad_iou: float) -> dict:
    """QA scored against simulation truth.

    ``qa_fault_recall``: share of pairs with an injected fault that QA rejects, or that the masks stage
    repaired into a mask with an IoU with the truth of at least ``bad_iou`` (its labels are right, so keeping it
    is no miss): a bump warped away (``motion_corrected``, in tables of the removed ``motion.correct``), or
    two objects taken at once
    kept with both large components (``n_large_components`` >= 2).
    ``qa_false_reject_rate``:
    share of clean pairs (no injected fault and a mask IoU with the truth of at least ``bad_iou``) that
    QA rejects. Pairs with no fault but a bad mask (the pile resettled a lot) are counted apart: rejecting
    them is right, keeping them is a miss.

    Parameters
    ----------
    pairs : pandas.DataFrame
        The PAIRS table; ``truth_fault`` ('' unknown, 'none' or the fault's name), ``truth_iou`` (float,
        NaN unknown) and, where present, ``motion_corrected`` (bool) and ``n_large_components`` are read. Pairs
        without truth are left out.
    qa : pandas.DataFrame
        The QA table of :func:`qa_reasons`.
    bad_iou : float
        A no-fault pair whose mask IoU is below this is a bad mask, not a clean pair (``qa.bad_iou``).

    Returns
    -------
    dict
        ``qa_faults`` (int), ``qa_fault_recall`` and ``qa_false_reject_rate`` (float in [0, 1], NaN when
        there is nothing to count), ``qa_per_fault`` (fault name -> ``{"n", "rejected", "repaired"}``),
        ``qa_clean_pairs``, ``qa_bad_mask_pairs``, ``qa_bad_mask_rejected`` (int).
    """
    extra = [c for c in ("motion_corrected", "n_large_components") if c in pairs]
    df = pairs[["pair_id", "truth_fault", "truth_iou"] + extra].merge(qa, on="pair_id")
    df = df[df["truth_fault"] != ""]
    corrected = df["motion_corrected"].astype(bool) if "motion_corrected" in df else pd.Series(False, df.index)
    both = df["n_large_components"] >= 2 if "n_large_components" in df else pd.Series(False, df.index)
    fixed = ((df["truth_fault"] == "camera_bumped") & corrected) | ((df["truth_fault"] == "two_removed") & both)
    df = df.assign(repaired=df["keep"] & fixed & (df["truth_iou"] >= bad_iou))
    fault = df[df["truth_fault"] != "none"]
    nofault = df[df["truth_fault"] == "none"]
    clean = nofault[nofault["truth_iou"] >= bad_iou]
    natural = nofault[~(nofault["truth_iou"] >= bad_iou)]
    per = {
        f: dict(n=int(len(g)), rejected=int((~g["keep"]).sum()), repaired=int(g["repaired"].sum()))
        for f, g in fault.groupby("truth_fault")
    }
    return dict(
        qa_faults=int(len(fault)),
        qa_fault_recall=float((~fault["keep"] | fault["repaired"]).mean()) if len(fault) else float("nan"),
        qa_false_reject_rate=float((~clean["keep"]).mean()) if len(clean) else float("nan"),
        qa_per_fault=per,
        qa_clean_pairs=int(len(clean)),
        qa_bad_mask_pairs=int(len(natural)),
        qa_bad_mask_rejected=int((~natural["keep"]).sum()),
    )


def kept_summary(pairs: pd.DataFrame, qa: pd.DataFrame, split: str = "train") -> dict:
    """What QA kept of one split: ``{"<split>_pairs": n, "<split>_kept": k, "<split>_reasons": {name: pairs}}``,
    the reasons counted over the split's rejected pairs (a pair counts once under each reason it has; a manual
    reject as ``manual``), sorted by name. Pure; for reports/labels.json and the stage log."""
    df = pairs[["pair_id", "split"]].merge(qa, on="pair_id")
    df = df[df["split"] == split]
    why: dict[str, int] = {}
    for reasons in df.loc[~df["keep"].astype(bool), "reasons"]:
        for name in {w.split(":")[0] for w in str(reasons).split(";") if w}:
            why[name] = why.get(name, 0) + 1
    return {
        f"{split}_pairs": int(len(df)),
        f"{split}_kept": int(df["keep"].astype(bool).sum()),
        f"{split}_reasons": dict(sorted(why.items())),
    }


def kept_line(summary: dict, split: str = "train") -> str:
    """One plain line of :func:`kept_summary`, e.g. 'QA kept 0 of 2 train pairs: reasons multiple_objects 1,
    opening_outlier 1'; with none kept it says what that means for the stages after QA.

    >>> kept_line({"train_pairs": 2, "train_kept": 0, "train_reasons": {"multiple_objects": 1, "no_grasps": 1}})
    'QA kept 0 of 2 train pairs: reasons multiple_objects 1, no_grasps 1 (no auto label to train on: the label figures are empty, train writes an untrained detector; see reports/qa/index.html or `autograsp label`)'
    """
    n, k, why = summary[f"{split}_pairs"], summary[f"{split}_kept"], summary[f"{split}_reasons"]
    line = f"QA kept {k} of {n} {split} pairs"
    if why:
        line += ": reasons " + ", ".join(f"{name} {c}" for name, c in why.items())
    if k == 0 and split == "train":
        line += (
            " (no auto label to train on: the label figures are empty, train writes an untrained detector; "
            "see reports/qa/index.html or `autograsp label`)"
        )
    return line
