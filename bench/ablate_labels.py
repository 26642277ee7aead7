"""The label-level ablation (issue 10): each ``grasps.ablate`` swap on the default data, scored with the truth.

For each of none / axis / opening / centres / qa: the auto rectangles of ``data/pairs.parquet`` (run
``dvc repro masks`` first) with that part swapped for the simulation truth, propagated, and kept by QA (or
by the truth, for ``qa``), by the chain's own steps (label/steps.py ``label_grasps``, label/chain.py
``label_qa``: what the grasps and qa stages run with ``grasps.ablate`` set), then scored like
reports/labels.json: label valid
rate, its failure shares, labels and pairs kept. The detector-level table (trained and evaluated) comes
from ``dvc exp run --temp -S grasps.ablate=<part> evaluate``; this one shows what each part costs the
labels themselves, in a minute per row.

Usage: python bench/ablate_labels.py [split: train (default) | test | all] [grasps.open_margin: as params.yaml]
"""

from __future__ import annotations

import dataclasses
import sys
import time
from pathlib import Path

from autograsp import paths as P
from autograsp.config import load_params
from autograsp.io import schemas
from autograsp.io.tables import read_table
from autograsp.label.ablate import ABLATIONS
from autograsp.label.chain import label_qa
from autograsp.label.steps import label_grasps
from autograsp.judge.label_quality import labels_metrics

ROOT = Path(__file__).resolve().parents[1]


def main(split: str = "train", open_margin: str = "") -> None:
    p = load_params(ROOT / "params.yaml")
    if open_margin:
        p = dataclasses.replace(p, grasps=dataclasses.replace(p.grasps, open_margin=float(open_margin)))
    frames = read_table(ROOT / P.FRAMES, schemas.FRAMES)
    pairs = read_table(ROOT / P.PAIRS, schemas.PAIRS)
    manual = read_table(ROOT / P.MANUAL, schemas.MANUAL)
    if split != "all":
        pairs = pairs[pairs["split"] == split].reset_index(drop=True)
    print(
        f"label-level ablation on the {split} pairs ({len(pairs)}), default params, propagate "
        f"{p.grasps.propagate}, open_margin {p.grasps.open_margin}"
    )
    print("| ablate | pairs kept | labels | label valid | off log | angle | too small | too big | covered | s |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for what in ABLATIONS:
        t0 = time.perf_counter()
        rects, spines = label_grasps(
            pairs, frames, ROOT, p.diff, dataclasses.replace(p.grasps, ablate=what), workers=p.workers
        )
        qa = label_qa(pairs, spines, p.qa, None, what)
        m = labels_metrics(pairs, qa, rects, manual, frames, ROOT, p.validity, p.qa.bad_iou)
        f = m["label_fail_share"]
        print(
            f"| {what} | {m['kept']} | {m['auto_rects']} | {m['label_valid_rate']:.3f} | "
            f"{f.get('off_log', 0):.3f} | {f.get('angle', 0):.3f} | {f.get('too_small', 0):.3f} | "
            f"{f.get('too_big', 0):.3f} | {f.get('log_covered', 0):.3f} | {time.perf_counter() - t0:.0f} |",
            flush=True,
        )


if __name__ == "__main__":
    main(*sys.argv[1:3])
