"""Detector evaluation on the test frames: objective valid-grasp rate and the rectangle metric.

- ``valid_rate``: share of predicted candidates valid by :func:`autograsp.validity.grasp_validity` (the
  seed's Table 1, judged by the simulator's truth instead of a person), with the share failing each rule.
- the rectangle metric against the manual labels: a candidate matches when its exact rotated IoU with some
  reference rectangle is > ``rect_iou`` and the axis angles differ by < ``rect_angle_deg`` (the wrap at
  +-90 degrees included). ``rect_top1_accuracy``: share of images whose top-scoring candidate matches;
  ``rect_precision``: share of all candidates that match.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pandas as pd

from autograsp import rect as R
from autograsp.augment import Transform, unwarp_rects
from autograsp.config import EvaluateParams, ValidityParams
from autograsp.io.images import decode_png
from autograsp.io.truth import TruthCache
from autograsp.keys import keys_of, parse_key
from autograsp.validity import RULES, validity_of

THRESHOLDS = np.round(np.arange(0.05, 1.0, 0.05), 2)


def select(rects, scores, score_threshold: float, nms_iou: float, top_k: int) -> np.ndarray:
    """Indices of the candidates kept: score >= threshold, rotated NMS, at most top_k, best first."""
    idx = np.nonzero(np.asarray(scores) >= score_threshold)[0]
    if len(idx) == 0:
        return idx
    keep = R.rotated_nms(R.as_rects(rects)[idx], np.asarray(scores)[idx], nms_iou)
    return idx[keep][:top_k]


def score_candidates(cands: pd.DataFrame, frame_info: dict, root, ev: EvaluateParams,
                     validity: ValidityParams) -> pd.DataFrame:
    """Validity and rectangle-metric columns for candidates of many images (source-pixel rects).

    ``frame_info``: frame key -> dict(row = the FRAMES row, fx, manual = (M, 5) manual rects)."""
    truth = TruthCache(root)
    out = []
    for key, g in cands.groupby("frame_key", sort=True):
        info = frame_info[key]
        g = g.reset_index(drop=True)
        r = R.from_frame(g)
        if truth.has_truth(info["row"]):
            v = validity_of(r, truth.seg(info["row"]), truth.objects(info["row"]), info["fx"], validity)
        else:  # a real recording: no truth, only the rectangle metric
            v = pd.DataFrame(dict(log_id=-1, angle_err_deg=np.nan, open_ratio=np.nan, fail="no_truth", valid=np.nan),
                             index=range(len(g)))
        g["match"] = R.rect_matches(r, info["manual"], ev.rect_iou, ev.rect_angle_deg)
        out.append(pd.concat([g, v], axis=1))
    return pd.concat(out, ignore_index=True) if out else pd.DataFrame()


def summarise(scored: pd.DataFrame, n_images: int, label_source: str) -> dict:
    n = len(scored)
    top1 = scored[scored["rank"] == 0] if n else scored
    judged = scored[scored["fail"] != "no_truth"] if n else scored
    m = {
        "label_source": label_source, "n_test_images": int(n_images), "n_candidates": int(n),
        "valid_rate": float(judged["valid"].astype(float).mean()) if len(judged) else float("nan"),
        "rect_precision": float(scored["match"].mean()) if n else 0.0,
        "rect_top1_accuracy": float(top1["match"].sum() / n_images) if n_images else 0.0,
        "images_without_candidates": int(n_images - (scored["frame_key"].nunique() if n else 0)),
    }
    for rule in RULES:
        m[f"fail_{rule}"] = float((judged["fail"] == rule).mean()) if len(judged) else float("nan")
    return m


def evaluate(detector, test_table: pd.DataFrame, frames: pd.DataFrame, manual: pd.DataFrame, root,
             ev: EvaluateParams, validity: ValidityParams, label_source: str
             ) -> tuple[dict, pd.DataFrame, pd.DataFrame]:
    """Run the detector on every test image of the augmentation shards (centre transform) and score it.

    Returns (metrics, per-candidate table at the params' threshold, valid-rate-vs-threshold curve).
    """
    fr = frames.set_index(["split", "sequence", "frame"])
    man_by_key = dict(list(manual.groupby(keys_of(manual)))) if len(manual) else {}
    info = {}
    raw = []
    for row in test_table.itertuples(index=False):
        split, seq, f = parse_key(row.frame_key)
        fi = fr.loc[(split, seq, f)].copy()
        fi["frame"] = f
        man = man_by_key.get(row.frame_key, manual.iloc[:0])
        info[row.frame_key] = dict(row=fi, fx=float(fi["fx"]), manual=R.from_frame(man))
        rgb = cv2.cvtColor(decode_png(row.rgb_png), cv2.COLOR_BGR2RGB)
        dep = decode_png(row.depth_png) if detector.cfg.input == "rgd" else None
        rects, scores, cls = detector.predict_resized(rgb, dep)
        tf = Transform(np.asarray(row.transform, float).reshape(2, 3), row.angle_deg, row.scale)
        keep = select(rects, scores, min(THRESHOLDS.min(), ev.score_threshold), ev.nms_iou, 10 ** 6)
        full = unwarp_rects(rects[keep], tf)
        for k, (g, s, c) in enumerate(zip(full, scores[keep], cls[keep])):
            raw.append(dict(frame_key=row.frame_key, x=g[0], y=g[1], theta=g[2], w=g[3], h=g[4], score=float(s),
                            angle_class=int(c), nms_rank=k))
    allc = pd.DataFrame(raw, columns=["frame_key", "x", "y", "theta", "w", "h", "score", "angle_class", "nms_rank"])
    scored_all = (score_candidates(allc, info, root, ev, validity) if len(allc)
                  else allc.assign(valid=[], match=[], fail=[]))

    def at(th):
        s = scored_all[scored_all["score"] >= th].copy()
        s["rank"] = s.groupby("frame_key").cumcount()
        return s[s["rank"] < ev.top_k]

    chosen = at(ev.score_threshold)
    metrics = summarise(chosen, len(test_table), label_source)
    curve = pd.DataFrame([dict(threshold=float(t), **{k: summarise(at(t), len(test_table), label_source)[k]
                                                      for k in ("valid_rate", "rect_precision", "n_candidates")})
                          for t in THRESHOLDS])
    return metrics, chosen.reset_index(drop=True), curve


def predictions_figure(out_png, chosen: pd.DataFrame, test_table: pd.DataFrame, frames: pd.DataFrame, root,
                       n: int = 8) -> None:
    """A grid of test frames with their candidates: valid in green, invalid in red (the seed's Figure 7)."""
    from autograsp.io.images import read_rgb
    from autograsp.viz import _plt, draw_rects

    plt = _plt()
    keys = list(test_table["frame_key"])[:: max(len(test_table) // n, 1)][:n]
    cols = 4
    rows = (len(keys) + cols - 1) // cols
    fig, ax = plt.subplots(rows, cols, figsize=(4 * cols, 3.2 * rows), squeeze=False)
    root = Path(root)
    paths = dict(zip(keys_of(frames), frames["rgb_path"]))
    for a in ax.ravel():
        a.axis("off")
    for a, key in zip(ax.ravel(), keys):
        img = read_rgb(root / paths[key])
        c = chosen[chosen["frame_key"] == key]
        ok = c["valid"].fillna(False).astype(bool)
        img = draw_rects(img, R.from_frame(c[~ok]), color=(255, 40, 40), thickness=2)
        img = draw_rects(img, R.from_frame(c[ok]), color=(40, 255, 40), thickness=2)
        a.imshow(img)
        a.set_title(f"{key}: {int(c['valid'].sum())}/{len(c)} valid", fontsize=9)
    fig.tight_layout()
    Path(out_png).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_png, dpi=80, metadata={"Software": None})
    plt.close(fig)
