"""Sizes of the detector's targets, for fitting anchors: the label rectangles of the augmentation shards as
the axis boxes the detector regresses (x extent h, y extent w, px at the ``augment.size`` input).

Prints percentiles of sqrt(w h) (an anchor's size) and w / h (torchvision's aspect ratio, height / width)
per split and label set, to compare with ``model.anchor_sizes`` and ``model.aspect_ratios``.

Usage: python bench/box_sizes.py [shards per split: 3]
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pandas as pd

from autograsp import paths as P

ROOT = Path(__file__).resolve().parents[1]
Q = (2, 10, 50, 90, 98)


def main(n_shards: str = "3") -> None:
    print(
        "| split | labels | rectangles | sqrt(w h) px, p"
        + "/".join(map(str, Q))
        + " | w / h, p"
        + "/".join(map(str, Q))
        + " |"
    )
    print("|---|---|---|---|---|")
    for split in ("train", "test"):
        files = sorted((ROOT / P.AUGMENTED / split).glob("*.parquet"))[: int(n_shards)]
        if not files:
            raise SystemExit(f"{ROOT / P.AUGMENTED / split}: no shards (run dvc repro augment)")
        t = pd.concat([pd.read_parquet(f, columns=["auto_rects", "manual_rects"]) for f in files])
        for col in ("auto_rects", "manual_rects"):
            r = np.array([x for rs in t[col] for x in rs], dtype=float).reshape(-1, 5)
            if not len(r):
                continue
            size, ratio = np.sqrt(r[:, 3] * r[:, 4]), r[:, 3] / r[:, 4]
            print(
                f"| {split} | {col.split('_')[0]} | {len(r)} | "
                f"{' / '.join(f'{v:.1f}' for v in np.percentile(size, Q))} | "
                f"{' / '.join(f'{v:.2f}' for v in np.percentile(ratio, Q))} |"
            )


if __name__ == "__main__":
    main(*sys.argv[1:])
