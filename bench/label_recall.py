"""How many of the free logs of each frame carry an auto label, and why the others do not (issue 10).

The detector is trained with every unlabelled region as background, so a free log without a label teaches
it that a free log is no grasp. This script measures that share on the default data (after ``dvc repro
qa``), with the simulation truth:

- a *free visible log* of a frame: truth ``free`` (no other log rests on it) and at least ``min_px``
  visible pixels;
- it is *labelled* when the rectangles of one source pair kept by QA, on that frame, have their centres on
  it (the truth segmentation's id at most of the centres);
- an unlabelled one is put down to the first reason that applies: its own removal pair was rejected by QA
  (with QA's reasons), it was never removed, its pair has no rectangle (a log along the image border,
  ``grasps.border``), or propagation back from its removal stopped. For the last, the
  pair that stopped it (the latest change on the log's guarded region) is named by the truth's fault of
  that step (``camera_bumped``) and by where the change was: on the log's own mask, or only in the guard
  band around it (``grasps.propagate_margin_m``: a neighbour taken away).

With ``margin_m`` given, the labels are propagated again with that guard band (the grasps stage's step,
label/steps.py ``propagate``) before counting, and each labelled log is also checked to lie on a free log.

Arguments ``block.key=value`` override params.yaml as ``dvc exp run -S`` does; a ``grasps.propagate*``
override propagates the labels again with it, as ``margin_m`` does (e.g. ``grasps.propagate_bumps=true``).

Usage: python bench/label_recall.py [split: train (default) | test] [margin_m: as params.yaml] [min_px: 200]
[block.key=value ...]
"""

from __future__ import annotations

import dataclasses
import sys
from collections import Counter
from pathlib import Path

import cv2
import numpy as np

from autograsp import paths as P
from autograsp.config import load_params
from autograsp.io import schemas
from autograsp.io.images import BadInput, read_depth
from autograsp.io.tables import read_table
from autograsp.io.truth import TruthCache
from autograsp.judge.label_quality import labelled_objects
from autograsp.label.propagate import change_mask, guarded_region, margin_px_at
from autograsp.label.steps import propagate

ROOT = Path(__file__).resolve().parents[1]


def main(split: str = "train", margin: str = "", min_px: str = "200", overrides=()) -> None:
    p = load_params(ROOT / "params.yaml", overrides)
    margin_m = float(margin) if margin else p.grasps.propagate_margin_m
    frames = read_table(ROOT / P.FRAMES, schemas.FRAMES)
    pairs = read_table(ROOT / P.PAIRS, schemas.PAIRS)
    grasps = read_table(ROOT / P.GRASPS, schemas.GRASPS)
    qa = read_table(ROOT / P.QA, schemas.QA)
    if margin or any(o.startswith("grasps.propagate") for o in overrides):
        g0 = grasps[grasps["removal_rank"] == 0].drop(columns="removal_rank")
        grasps = propagate(
            g0,
            pairs,
            frames,
            ROOT,
            p.diff,
            dataclasses.replace(p.grasps, propagate_margin_m=margin_m),
            workers=p.workers,
        )
    keep = dict(zip(qa["pair_id"], qa["keep"]))
    why = dict(zip(qa["pair_id"], qa["reasons"]))
    grasps = grasps[(grasps["split"] == split) & grasps["pair_id"].map(keep).fillna(False).astype(bool)]
    with_rects = set(grasps["pair_id"])
    truth = TruthCache(ROOT)
    reasons, n_free, n_lab, n_logs, n_wrong = Counter(), 0, 0, 0, 0
    for seq, sf in frames[frames["split"] == split].groupby("sequence", sort=True):
        sf = sf.sort_values("frame").reset_index(drop=True)
        if not truth.has_truth(sf.iloc[0]):
            raise SystemExit(f"{split}/{seq}: no simulation truth (this script needs the simulated data)")
        objs = truth.all_objects(sf.iloc[0])
        steps = truth.steps(sf.iloc[0])
        depths = []
        for f in sf.itertuples(index=False):
            try:
                depths.append(read_depth(ROOT / f.depth_path, f.depth_scale_m, f.depth_offset_m))
            except BadInput:
                depths.append(None)
        changes = [
            change_mask(a, b, p.diff, p.grasps.propagate_noise_px)
            if a is not None and b is not None and a.shape == b.shape
            else None
            for a, b in zip(depths[:-1], depths[1:])
        ]
        gseq = grasps[grasps["sequence"] == seq]
        for j, fr in sf.iterrows():
            seg = truth.seg(fr)
            o = objs[objs["frame"] == fr["frame"]]
            labelled = labelled_objects(gseq[gseq["frame"] == fr["frame"]], seg)
            free = set(o.loc[o["free"], "log_id"].astype(int))
            n_logs += len(labelled)
            n_wrong += sum(lid not in free for lid in labelled)
            for log in o[o["free"] & (o["visible_px"] >= int(min_px))].itertuples(index=False):
                n_free += 1
                if int(log.log_id) in labelled:
                    n_lab += 1
                    continue
                rf = int(log.removal_frame) if log.removal_frame == log.removal_frame else -1
                pid = f"{split}/{seq}/{rf - 1:04d}"
                if rf <= 0 or pid not in keep:
                    reasons["never removed (no pair)"] += 1
                elif not keep[pid]:
                    reasons[f"its pair rejected by QA: {why[pid]}"] += 1
                elif pid not in with_rects:
                    reasons["its pair has no rectangle (a log along the image border: grasps.border)"] += 1
                else:
                    k = int(np.flatnonzero(sf["frame"].to_numpy() == rf - 1)[0])
                    pr = pairs[pairs["pair_id"] == pid].iloc[0]
                    m = cv2.imread(str(ROOT / pr["mask_path"]), cv2.IMREAD_GRAYSCALE) > 0
                    band = guarded_region(m.astype(np.uint8), margin_px_at(margin_m, float(fr["fx"]), depths[k], m)) > 0
                    hit = next(
                        (i for i in range(k - 1, j - 1, -1) if changes[i] is None or (changes[i] & band).any()), None
                    )
                    if hit is None:
                        reasons["propagation stopped: no change found (a depth frame unreadable?)"] += 1
                        continue
                    fault = str(steps.loc[int(sf["frame"].iloc[hit + 1]), "fault"]) if steps is not None else ""
                    where = (
                        "unreadable depth"
                        if changes[hit] is None
                        else "on its mask"
                        if (changes[hit] & m).sum() > 20
                        else "in the guard band only"
                    )
                    reasons[f"propagation stopped: step fault {fault or 'none'}, change {where}"] += 1
    print(
        f"free-log label recall, {split} split, guard band {margin_m} m, free logs with >= {min_px} px visible; "
        f"overrides: {' '.join(overrides) or 'none'}"
    )
    print("| | logs | share |")
    print("|---|---|---|")
    print(f"| free visible logs in the frames | {n_free} | 1.000 |")
    print(f"| labelled | {n_lab} | {n_lab / max(n_free, 1):.3f} |")
    for r, n in reasons.most_common():
        print(f"| not labelled: {r} | {n} | {n / max(n_free, 1):.3f} |")
    print(
        f"\nlabelled logs (source pair x frame): {n_logs}, on a log that is not free: {n_wrong} "
        f"({n_wrong / max(n_logs, 1):.3f})"
    )


if __name__ == "__main__":
    main(*[a for a in sys.argv[1:] if "=" not in a], overrides=[a for a in sys.argv[1:] if "=" in a])
