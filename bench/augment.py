"""Augmentation throughput (images per second, PNG decode + warps + PNG encode + shard write), 1 and 2 workers.

Uses the pipeline's QA-kept train images (after `dvc repro qa`). Prints a table.
"""

import sys
import tempfile
import time
from pathlib import Path


from autograsp.augment import augment_jobs, write_shards
from autograsp.config import load_params
from autograsp.io.tables import read_table

ROOT = Path(__file__).resolve().parents[1]


def main(n_sources: int = 20, factor: int = 20) -> None:
    p = load_params(ROOT / "params.yaml")
    need = ["frames", "pairs", "qa", "grasps", "manual"]
    if not all((ROOT / f"data/{n}.parquet").is_file() for n in need):
        sys.exit("bench/augment.py: run `make demo` (or `dvc repro qa`) first")
    t = {n: read_table(ROOT / f"data/{n}.parquet") for n in need}
    jobs = [
        j
        for j in augment_jobs(t["frames"], t["pairs"], t["qa"], t["grasps"], t["manual"], ROOT, factor)
        if j["split"] == "train"
    ][:n_sources]
    print(
        f"{'workers':>7} {'images':>7} {'seconds':>8} {'images/s':>9}   ({len(jobs)} sources x {factor}, "
        f"{p.augment.size}x{p.augment.size}, depth {'on' if p.augment.with_depth else 'off'})"
    )
    for workers in (1, 2):
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            n = sum(write_shards(jobs, p.augment, p.seed, tmp, workers=workers).values())
            dt = time.perf_counter() - t0
        print(f"{workers:>7} {n:>7} {dt:>8.2f} {n / dt:>9.1f}")


if __name__ == "__main__":
    main()
