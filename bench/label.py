"""Labelling throughput: masks + grasps (+ qa) per second, PNG decoding and mask writing included.

The stages' own functions (masks then grasps: each depth PNG is decoded in both), on the pipeline's frames (data/frames.parquet, after `dvc repro`), repeated to a few hundred pairs.
Prints one line per worker count, each ending in '<number> pairs/s'.
"""

import sys
import tempfile
import time
from pathlib import Path

import pandas as pd

from autograsp.config import load_params
from autograsp.label.batch import compute_grasps, compute_masks
from autograsp.qa import qa_reasons

ROOT = Path(__file__).resolve().parents[1]


def main(repeat: int = 4) -> None:
    p = load_params(ROOT / "params.yaml")
    fpath = ROOT / "data/frames.parquet"
    if not fpath.is_file():
        sys.exit("bench/label.py: run `make demo` (or `dvc repro ingest`) first: it reads data/frames.parquet")
    frames = pd.read_parquet(fpath)
    # the same sequences several times under other names, so both workers stay busy
    frames = pd.concat([frames.assign(sequence=frames["sequence"] + f"_r{i}") for i in range(repeat)])
    n_pairs = int((frames.groupby(["split", "sequence"]).size() - 1).sum())
    w, h = int(frames["width"].iloc[0]), int(frames["height"].iloc[0])
    print(f"{n_pairs} pairs at {w}x{h}, diff.method={p.diff.method}, skeleton_scale={p.grasps.skeleton_scale}")
    for workers in (1, 2):
        with tempfile.TemporaryDirectory() as tmp:
            t = time.perf_counter()
            pairs = compute_masks(frames, ROOT, p.diff, p.refine, p.motion, tmp, workers=workers)
            rects, spines = compute_grasps(pairs, frames, ROOT, p.grasps, workers=workers)
            qa_reasons(pairs, spines, p.qa)
            dt = time.perf_counter() - t
        print(f"masks+grasps+qa, {workers} worker(s): {len(rects)} rectangles in {dt:.2f} s, "
              f"{n_pairs / dt:.1f} pairs/s")


if __name__ == "__main__":
    main()
