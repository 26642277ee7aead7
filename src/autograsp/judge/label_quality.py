"""Label-quality metrics (reports/labels.json), measured against simulation truth where there is some."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd

from autograsp.core import rect as R
from autograsp.config import ValidityParams
from autograsp.io.truth import TruthCache
from autograsp.qa import fault_scores
from autograsp.judge.validity import rules_of, validity_of


def label_validity(grasps: pd.DataFrame, frames: pd.DataFrame, root, validity: ValidityParams) -> pd.DataFrame:
    """Validity (:func:`autograsp.judge.validity.grasp_validity`) of every rectangle of ``grasps`` (columns split,
    sequence, frame, x..h) whose frame has truth; the rectangles with the validity columns added, and
    ``kind`` (the object under the centre, '' off any) on a mixed pile. Frames without truth (real
    recordings) are left out."""
    truth = TruthCache(root)
    fr = frames.set_index(["split", "sequence", "frame"])
    out = []
    for (split, seq, frame), g in grasps.groupby(["split", "sequence", "frame"], sort=True):
        f = fr.loc[(split, seq, frame)].copy()
        f["frame"] = frame
        if not truth.has_truth(f):
            continue
        objs = truth.objects(f)
        v = validity_of(R.from_frame(g), truth.seg(f), objs, f["fx"], validity, truth.camera_if_shapes(f, objs))
        if objs is not None and "kind" in objs:  # a mixed pile: which kind each rectangle sits on
            v["kind"] = v["log_id"].map(dict(zip(objs["log_id"], objs["kind"]))).fillna("").astype(str)
        out.append(pd.concat([g.reset_index(drop=True), v], axis=1))
    return pd.concat(out, ignore_index=True) if out else pd.DataFrame()


def labelled_objects(g: pd.DataFrame, seg: np.ndarray) -> dict:
    """{object id: source pair} of one frame's rectangles ``g``: per source pair, the truth id most of its
    centres fall on (``seg``: the frame's (H, W) instance ids; 0 = no object)."""
    out = {}
    H, W = seg.shape
    for pid, gp in g.groupby("pair_id", sort=True):
        xi = np.clip(np.round(gp["x"].to_numpy(float)).astype(int), 0, W - 1)
        yi = np.clip(np.round(gp["y"].to_numpy(float)).astype(int), 0, H - 1)
        ids, counts = np.unique(seg[yi, xi], return_counts=True)
        out[int(ids[np.argmax(counts)])] = pid
    return out


def free_log_recall(grasps: pd.DataFrame, frames: pd.DataFrame, root, min_px: int = 200) -> dict:
    """How many of the free visible objects of each frame carry a label (the detector learns every
    unlabelled region as background, so a free object without a label teaches it that it is no grasp).

    A *free visible* object of a frame: truth ``free`` (nothing rests on it) and at least ``min_px`` visible
    pixels; it is *labelled* when the rectangles of one source pair on that frame have most of their centres
    on it (:func:`labelled_objects`). ``grasps``: the labels to count (e.g. those of QA-kept pairs).

    Returns
    -------
    dict: ``free_log_recall`` (labelled / free visible, NaN without truth), ``free_logs`` (free visible
    objects over all frames with truth), ``free_log_recall_by_split`` ({split: recall}).
    """
    truth = TruthCache(root)
    g_by = {k: g for k, g in grasps.groupby(["split", "sequence", "frame"], sort=False)}
    n, hit = {}, {}
    for f in frames.itertuples(index=False):
        if not truth.has_truth(f):
            continue
        objs = truth.objects(f)
        free = objs[objs["free"] & (objs["visible_px"] >= min_px)] if objs is not None else None
        if free is None or not len(free):
            continue
        g = g_by.get((f.split, f.sequence, int(f.frame)))
        got = labelled_objects(g, truth.seg(f)) if g is not None and len(g) else {}
        n[f.split] = n.get(f.split, 0) + len(free)
        hit[f.split] = hit.get(f.split, 0) + int(free["log_id"].astype(int).isin(list(got)).sum())
    total = sum(n.values())
    return {
        "free_log_recall": sum(hit.values()) / total if total else float("nan"),
        "free_logs": int(total),
        "free_log_recall_by_split": {k: hit[k] / n[k] for k in sorted(n)},
    }


def labels_metrics(pairs, qa, grasps, manual, frames, root, validity: ValidityParams, bad_iou: float) -> dict:
    """reports/labels.json: pairs kept, mask IoU with the truth (median, 10th percentile), the auto labels'
    valid rate and failure shares, their free-object recall (:func:`free_log_recall`), the manual labels'
    valid rate, QA recall/false rejects on faults."""
    kept = pairs.merge(qa, on="pair_id")
    kept = kept[kept["keep"]]
    iou = kept["truth_iou"].dropna()
    auto = grasps[grasps["pair_id"].isin(kept["pair_id"])]
    va = label_validity(auto, frames, root, validity)
    m = {
        "pairs": int(len(pairs)),
        "kept": int(len(kept)),
        "method": str(pairs["method"].iloc[0]) if len(pairs) else "",
        "mask_iou_median": float(iou.median()) if len(iou) else float("nan"),
        "mask_iou_p10": float(iou.quantile(0.10)) if len(iou) else float("nan"),
        "auto_rects": int(len(auto)),
        "label_valid_rate": float(va["valid"].mean()) if len(va) else float("nan"),
        "label_fail_share": {k: float((va["fail"] == k).mean()) for k in rules_of(va["fail"])} if len(va) else {},
        **(
            {"label_valid_by_kind": {k: float(g["valid"].mean()) for k, g in va.groupby("kind") if k}}
            if "kind" in va
            else {}
        ),
        **free_log_recall(auto, frames, root),
    }
    if len(manual):
        man = manual[manual["split"] == "train"]
        vm = label_validity(man, frames, root, validity)
        m["manual_label_valid_rate"] = float(vm["valid"].mean()) if len(vm) else float("nan")
    m.update(fault_scores(pairs, qa, bad_iou))
    has_truth = bool((pairs["truth_fault"] != "").any()) if len(pairs) else False
    return null_with_reasons(m, has_truth)


#: Why a labels.json number is null, by key: with no simulation truth at all, and with some.
_NO_TRUTH = "no simulation truth (truth/ absent)"
_WHY = {
    "mask_iou_median": "no QA-kept pair with a true mask",
    "mask_iou_p10": "no QA-kept pair with a true mask",
    "label_valid_rate": "no QA-kept auto label on a frame with truth",
    "free_log_recall": "no free visible object on a frame with truth",
    "manual_label_valid_rate": "no manual label on a train frame with truth",
    "qa_fault_recall": "no pair with an injected fault",
    "qa_false_reject_rate": "no clean pair (no fault, mask IoU >= qa.bad_iou)",
}


def null_with_reasons(m: dict, has_truth: bool) -> dict:
    """``m`` with every non-finite number turned into ``None`` and a sibling ``<key>_reason`` saying why.

    The result is strict JSON (``json.dumps(allow_nan=False)`` passes), as ``reports/metrics.json`` is.

    >>> null_with_reasons({"label_valid_rate": float("nan"), "pairs": 3}, has_truth=False)["label_valid_rate_reason"]
    'no simulation truth (truth/ absent)'
    """
    out = dict(m)
    for k, v in m.items():
        if isinstance(v, float) and not math.isfinite(v):
            out[k] = None
            out[f"{k}_reason"] = _WHY.get(k, "nothing to measure") if has_truth else _NO_TRUTH
    json.dumps(out, allow_nan=False)
    return out


def summary_line(m: dict) -> str:
    """One log line of labels.json's headline numbers (null ones as 'n/a')."""
    f = lambda k, fmt: "n/a" if m.get(k) is None else format(m[k], fmt)  # noqa: E731
    return (
        f"kept {m['kept']} of {m['pairs']} pairs; mask IoU median {f('mask_iou_median', '.3f')}; label valid "
        f"rate {f('label_valid_rate', '.3f')}; fault recall {f('qa_fault_recall', '.2f')}, false rejects "
        f"{f('qa_false_reject_rate', '.3f')}"
    )
