"""Labelling throughput: the whole labelling chain (masks, grasps, ablate, propagate, qa) per second, PNG
decoding and mask writing included.

The chain the masks, grasps and qa stages run (label/chain.py ``label_recording``: each depth PNG is decoded
in masks, grasps and propagation), on the pipeline's frames (data/frames.parquet, after `dvc repro`),
repeated to a few hundred pairs. Prints one line per worker count, each ending in '<number> pairs/s'.

Each line also gives the CPU milliseconds per pair (this process and its workers): on a machine shared with
other work the wall-clock rate falls, the CPU cost per pair much less. The labelling memo is off
(``AUTOGRASP_CACHE=off``): every pair is labelled.

Usage: python bench/label.py [repeat, default 4]
"""

import os
import resource
import sys
import tempfile
import time
from pathlib import Path

import pandas as pd

from autograsp.config import load_params
from autograsp.label.chain import label_recording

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
    os.environ["AUTOGRASP_CACHE"] = "off"
    for workers in (1, 2):
        ru0 = [resource.getrusage(w) for w in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN)]
        with tempfile.TemporaryDirectory() as tmp:
            t = time.perf_counter()
            labels = label_recording(frames, ROOT, p, tmp, workers=workers)
            dt = time.perf_counter() - t
        ru1 = [resource.getrusage(w) for w in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN)]
        cpu = sum(b.ru_utime + b.ru_stime - a.ru_utime - a.ru_stime for a, b in zip(ru0, ru1))
        print(
            f"masks+grasps+propagate+qa, {workers} worker(s): {len(labels.grasps)} rectangles in {dt:.2f} s, "
            f"{1e3 * cpu / n_pairs:.0f} CPU ms/pair (load {os.getloadavg()[0]:.1f}), {n_pairs / dt:.1f} pairs/s"
        )


if __name__ == "__main__":
    main(*(int(a) for a in sys.argv[1:2]))
