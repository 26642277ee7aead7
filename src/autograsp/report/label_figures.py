"""Label review figures: the QA page's cards and the pipeline figure of a few pairs (drawing in viz)."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from autograsp.core import rect as R
from autograsp.report.viz import pipeline_figure, thumbnail


def qa_items(pairs, qa, grasps, root) -> list[dict]:
    """The cards of the QA page (:func:`write_qa_page`): one per pair, from the PAIRS, QA and GRASPS tables."""
    from autograsp.io.images import BadInput, read_rgb

    root = Path(root)
    df = pairs.merge(qa, on="pair_id")
    items = []
    for r in df.itertuples(index=False):
        try:
            rgb = read_rgb(root / r.rgb_path)
        except (BadInput, OSError):  # a thumbnail must not stop the report; the pair is 'unreadable' anyway
            rgb = np.zeros((480, 640, 3), np.uint8)
        mask = cv2.imread(str(root / r.mask_path), cv2.IMREAD_GRAYSCALE) if r.mask_path else None
        own = grasps[grasps["pair_id"] == r.pair_id]
        if "removal_rank" in own:  # the pair's own labels; propagated copies belong to earlier frames
            own = own[own["removal_rank"] == 0]
        g = R.from_frame(own)
        info = f"area {r.area_px} px, IoU {r.truth_iou:.2f}" if np.isfinite(r.truth_iou) else f"area {r.area_px} px"
        if r.truth_fault and r.truth_fault != "none":
            info += f", injected: {r.truth_fault}"
        items.append(
            dict(pair_id=r.pair_id, keep=bool(r.keep), reasons=r.reasons, thumb=thumbnail(rgb, mask, g), info=info)
        )
    return items


def pipeline_figures(pairs, qa, diff, refine, grasps_cfg, frames, root, out_dir, n: int = 3) -> None:
    """reports/figures/labels/pipeline_<pair>.png for the first ``n`` kept pairs of the train split
    (``diff``, ``refine``, ``grasps_cfg``: the params, as the masks and grasps stages used them)."""
    from autograsp.io.images import read_depth, read_rgb
    from autograsp.label.pair import grasp_pair, mask_pair
    from autograsp.label.diff import pair_change
    from autograsp.label.spine import fit_spine

    root = Path(root)
    kept = pairs.merge(qa, on="pair_id")
    kept = kept[kept["keep"] & (kept["split"] == "train")].head(n)
    fr = frames.set_index(["split", "sequence", "frame"])
    for r in kept.itertuples(index=False):
        f = fr.loc[(r.split, r.sequence, r.frame_before)]
        b = read_depth(root / r.depth_before_path, f["depth_scale_m"], f["depth_offset_m"])
        a = read_depth(root / r.depth_after_path, f["depth_scale_m"], f["depth_offset_m"])
        change = pair_change(b, a, diff)
        rm, _ = mask_pair(b, a, diff, refine, float(f["fx"]), float(f["fy"]), change=change)
        rects, _ = grasp_pair(rm.mask, rm.bbox, b, f["fx"], grasps_cfg)
        pipeline_figure(
            Path(out_dir) / f"pipeline_{r.pair_id.replace('/', '_')}.png",
            b,
            a,
            change[0].grew,
            rm.mask,
            fit_spine(rm.mask, rm.bbox, scale=grasps_cfg.skeleton_scale),
            rects,
            read_rgb(root / r.rgb_path),
            title=r.pair_id,
        )
