"""Label-quality metrics (reports/labels.json) and the QA review material, from the stage tables."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pandas as pd

from autograsp.io.images import read_depth, read_rgb
from autograsp.qa import fault_scores
from autograsp.validity import grasp_validity


def label_validity(grasps: pd.DataFrame, frames: pd.DataFrame, root, ev: dict) -> pd.DataFrame:
    """grasp_validity for every rectangle of ``grasps`` (columns split, sequence, frame, x..h) whose frame
    has truth. Returns the rectangles with the validity columns added."""
    root = Path(root)
    fr = frames.set_index(["split", "sequence", "frame"])
    out = []
    objects_cache: dict = {}
    for (split, seq, frame), g in grasps.groupby(["split", "sequence", "frame"], sort=True):
        f = fr.loc[(split, seq, frame)]
        if not f["seg_path"] or not f["objects_path"]:
            continue
        if f["objects_path"] not in objects_cache:
            objects_cache[f["objects_path"]] = pd.read_parquet(root / f["objects_path"])
        obj = objects_cache[f["objects_path"]]
        seg = cv2.imread(str(root / f["seg_path"]), cv2.IMREAD_UNCHANGED)
        v = grasp_validity(g[["x", "y", "theta", "w", "h"]].to_numpy(), seg, obj[obj["frame"] == frame], f["fx"],
                           ev["max_angle_deg"], ev["min_open"], ev["max_open"])
        out.append(pd.concat([g.reset_index(drop=True), v], axis=1))
    return pd.concat(out, ignore_index=True) if out else pd.DataFrame()


def labels_metrics(pairs, qa, grasps, manual, frames, root, ev: dict, bad_iou: float = 0.7) -> dict:
    kept = pairs.merge(qa, on="pair_id")
    kept = kept[kept["keep"]]
    iou = kept["truth_iou"].dropna()
    auto = grasps[grasps["pair_id"].isin(kept["pair_id"])]
    va = label_validity(auto, frames, root, ev)
    m = {
        "pairs": int(len(pairs)), "kept": int(len(kept)), "method": str(pairs["method"].iloc[0]) if len(pairs) else "",
        "mask_iou_median": float(iou.median()) if len(iou) else float("nan"),
        "mask_iou_p10": float(iou.quantile(0.10)) if len(iou) else float("nan"),
        "auto_rects": int(len(auto)),
        "label_valid_rate": float(va["valid"].mean()) if len(va) else float("nan"),
        "label_fail_share": {k: float((va["fail"] == k).mean()) for k in
                             ("off_log", "log_covered", "angle", "too_small", "too_big")} if len(va) else {},
    }
    if len(manual):
        man = manual[manual["split"] == "train"]
        vm = label_validity(man, frames, root, ev)
        m["manual_label_valid_rate"] = float(vm["valid"].mean()) if len(vm) else float("nan")
    m.update(fault_scores(pairs, qa, bad_iou))
    return m


def qa_items(pairs, qa, grasps, root) -> list[dict]:
    from autograsp.viz import thumbnail

    root = Path(root)
    df = pairs.merge(qa, on="pair_id")
    items = []
    for r in df.itertuples(index=False):
        try:
            rgb = read_rgb(root / r.rgb_path)
        except Exception:  # noqa: BLE001 - a thumbnail must not stop the report
            rgb = np.zeros((480, 640, 3), np.uint8)
        mask = cv2.imread(str(root / r.mask_path), cv2.IMREAD_GRAYSCALE) if r.mask_path else None
        g = grasps[grasps["pair_id"] == r.pair_id][["x", "y", "theta", "w", "h"]].to_numpy()
        info = f"area {r.area_px} px, IoU {r.truth_iou:.2f}" if np.isfinite(r.truth_iou) else f"area {r.area_px} px"
        if r.truth_fault and r.truth_fault != "none":
            info += f", injected: {r.truth_fault}"
        items.append(dict(pair_id=r.pair_id, keep=bool(r.keep), reasons=r.reasons,
                          thumb=thumbnail(rgb, mask, g), info=info))
    return items


def pipeline_figures(pairs, qa, diff: dict, refine: dict, grasps_cfg: dict, frames, root, out_dir, n: int = 3):
    """reports/figures/pipeline_<pair>.png for the first ``n`` kept pairs of the train split."""
    from autograsp.label.batch import grasp_pair, mask_pair
    from autograsp.label.diff import depth_change_metric, depth_change_paper
    from autograsp.label.spine import fit_spine
    from autograsp.viz import pipeline_figure

    root = Path(root)
    kept = pairs.merge(qa, on="pair_id")
    kept = kept[kept["keep"] & (kept["split"] == "train")].head(n)
    fr = frames.set_index(["split", "sequence", "frame"])
    for r in kept.itertuples(index=False):
        f = fr.loc[(r.split, r.sequence, r.frame_before)]
        b = read_depth(root / r.depth_before_path, f["depth_scale_m"])
        a = read_depth(root / r.depth_after_path, f["depth_scale_m"])
        rm, _ = mask_pair(b, a, diff, refine)
        rects, _ = grasp_pair(rm.mask, rm.bbox, b, f["fx"], grasps_cfg)
        if diff.get("method") == "paper":
            change = depth_change_paper(b, a, diff.get("paper_threshold", 8)).grew
        else:
            change = depth_change_metric(b, a, diff["min_m"], diff["a"], diff["b"], diff["c"]).grew
        pipeline_figure(Path(out_dir) / f"pipeline_{r.pair_id.replace('/', '_')}.png", b, a, change, rm.mask,
                        fit_spine(rm.mask, rm.bbox), rects, read_rgb(root / r.rgb_path), title=r.pair_id)
