"""Where a labelled pair's time goes: CPU milliseconds per pair of each step of the labeller, timed one by one on
the first sequences of the pipeline's frames (``data/frames.parquet``, after ``dvc repro ingest``), one process.

The steps as ``label/batch.py`` and ``label/pair.py`` run them: decoding both frames' depth and RGB, the change
(noise estimate, difference, fill), the mask (refinement and statistics), the registration with its depth check,
the two PNGs the masks step writes, the simulation truth, the grasps, and the decodes the grasps step and
propagation repeat (depth, mask, change). CPU time (``time.process_time``): a loaded machine distorts it less
than wall time. Prints a markdown table; the last line: ``cpu_ms_per_pair=<total>``.

Usage: python bench/label_steps.py [sequences, default 5]
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import cv2
import numpy as np
import pandas as pd

from autograsp.config import load_params
from autograsp.io.images import encode_png, read_depth, read_rgb
from autograsp.io.truth import TruthCache, pair_truth
from autograsp.label.diff import pair_change
from autograsp.label.pair import grasp_pair, grown_region, margin_px, mask_pair, register_pair

ROOT = Path(__file__).resolve().parents[1]


def main(n_seq: int = 5) -> None:
    p = load_params(ROOT / "params.yaml")
    fpath = ROOT / "data/frames.parquet"
    if not fpath.is_file():
        sys.exit("bench/label_steps.py: run `make demo` (or `dvc repro ingest`) first: it reads data/frames.parquet")
    frames = pd.read_parquet(fpath)
    seqs = [g.sort_values("frame") for _, g in frames.groupby(["split", "sequence"], sort=True)][:n_seq]
    cost: dict[str, float] = {}
    truth = TruthCache(ROOT)

    def timed(step, fn):
        t = time.process_time()
        out = fn()
        cost[step] = cost.get(step, 0.0) + time.process_time() - t
        return out

    n = 0
    for g in seqs:
        rows = list(g.itertuples(index=False))
        for b, a in zip(rows[:-1], rows[1:]):
            n += 1
            depth = lambda r: read_depth(ROOT / r.depth_path, r.depth_scale_m, r.depth_offset_m)  # noqa: E731
            db = timed("decode depth, both frames", lambda: depth(b))
            da = timed("decode depth, both frames", lambda: depth(a))
            rb = timed("decode RGB, both frames", lambda: read_rgb(ROOT / b.rgb_path))
            ra = timed("decode RGB, both frames", lambda: read_rgb(ROOT / a.rgb_path))
            ch = timed("change: noise + difference + fill", lambda: pair_change(db, da, p.diff))
            rm, st = timed(
                "mask: refinement + statistics",
                lambda: mask_pair(db, da, p.diff, p.refine, float(b.fx), float(b.fy), change=ch),
            )

            def register():
                mx, my = margin_px(st["z_median_m"], float(b.fx), float(b.fy))
                return register_pair(rb, ra, db, da, ch[2], grown_region(rm.refined > 0, mx, my), ch[0])

            timed("registration + depth check", register)
            timed(
                "encode mask + change PNG",
                lambda: (
                    encode_png(rm.mask * 255),
                    encode_png((ch[0].grew | ch[0].shrank).view(np.uint8) * np.uint8(255)),
                ),
            )
            timed("truth (simulation only)", lambda: pair_truth(truth, b, rm.mask))
            timed("grasps: spine + rectangles", lambda: grasp_pair(rm.mask, rm.bbox, db, float(b.fx), p.grasps))
            png = encode_png(rm.mask * 255)
            timed(
                "decoded again: depth + mask (grasps), mask + change (propagation)",
                lambda: (
                    depth(b),
                    [cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_GRAYSCALE) for _ in range(3)],
                ),
            )
    print(f"{n} pairs of {len(seqs)} sequences, load {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    print("| step | CPU ms per pair |\n|---|---|")
    for step, s in cost.items():
        print(f"| {step} | {1e3 * s / n:.1f} |")
    total = 1e3 * sum(cost.values()) / n
    print(f"| total (each frame decoded once per pair here; the chain shares it between two pairs) | {total:.1f} |")
    # what the PNG files alone cost a pair in the chain: one frame's depth and RGB decoded (a frame is the
    # later one of a pair and the earlier one of the next), the two PNGs written, the re-reads of the later steps
    io = (
        1e3
        * (
            cost["decode depth, both frames"] / 2
            + cost["decode RGB, both frames"] / 2
            + cost["encode mask + change PNG"]
            + cost["decoded again: depth + mask (grasps), mask + change (propagation)"]
        )
        / n
    )
    workers = os.cpu_count() or 1
    print(
        f"PNG reading and writing alone: {io:.1f} CPU ms a pair in the chain, so at most "
        f"{1e3 * workers / io:.0f} pairs/s on {workers} workers with every computation free"
    )
    print(f"cpu_ms_per_pair={total:.1f} png_io_ms_per_pair={io:.1f}")


if __name__ == "__main__":
    main(*(int(a) for a in sys.argv[1:2]))
