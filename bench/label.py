"""Labelling throughput: masks + grasps (+ qa) per second, PNG decoding and mask writing included.

Runs on the pipeline's frames (data/frames.parquet, after `dvc repro`), repeated to a few hundred pairs.
Prints one line per worker count, each ending in '<number> pairs/s'.
"""

import sys
import tempfile
import time
from pathlib import Path

import pandas as pd
import yaml

from autograsp.label.batch import label_frames
from autograsp.qa import qa_reasons

ROOT = Path(__file__).resolve().parents[1]


def main(repeat: int = 4) -> None:
    p = yaml.safe_load((ROOT / "params.yaml").read_text())
    fpath = ROOT / "data/frames.parquet"
    if not fpath.is_file():
        sys.exit("bench/label.py: run `make demo` (or `dvc repro ingest`) first: it reads data/frames.parquet")
    frames = pd.read_parquet(fpath)
    # the same sequences several times under other names, so both workers stay busy
    frames = pd.concat([frames.assign(sequence=frames["sequence"] + f"_r{i}") for i in range(repeat)])
    n_pairs = int((frames.groupby(["split", "sequence"]).size() - 1).sum())
    w, h = int(frames["width"].iloc[0]), int(frames["height"].iloc[0])
    print(f"{n_pairs} pairs at {w}x{h}, diff.method={p['diff']['method']}, "
          f"skeleton_scale={p['grasps'].get('skeleton_scale', 1.0)}")
    for workers in (1, 2):
        with tempfile.TemporaryDirectory() as tmp:
            t = time.perf_counter()
            pairs, rects = label_frames(frames, ROOT, p["diff"], p["refine"], p["grasps"], mask_dir=tmp,
                                        workers=workers)
            spines = pairs[["pair_id", "spine_length_px", "elongation", "n_rects", "h_median_px"]]
            qa_reasons(pairs.drop(columns=spines.columns[1:]), spines, p["qa"])
            dt = time.perf_counter() - t
        print(f"masks+grasps+qa, {workers} worker(s): {len(rects)} rectangles in {dt:.2f} s, "
              f"{n_pairs / dt:.1f} pairs/s")


if __name__ == "__main__":
    main()
