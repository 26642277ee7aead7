"""Seconds per pile and per rendered frame of the simulator (default params). Prints a table."""

import sys
import tempfile
import time
from pathlib import Path


from autograsp.config import load_params
from autograsp.sim.pipeline import config_from_params
from autograsp.sim.record import simulate_sequence

ROOT = Path(__file__).resolve().parents[1]


def main(n_piles: int = 2) -> None:
    p = load_params(ROOT / "params.yaml")
    cfg = config_from_params(p.sim, p.seed, "train")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(n_piles):
            t = time.perf_counter()
            s = simulate_sequence(Path(tmp) / f"p{i}", cfg, "train", f"bench{i}", faults=False)
            rows.append((s["logs"], s["frames"], time.perf_counter() - t))
    print(f"{'pile':>4} {'logs':>5} {'frames':>7} {'s/pile':>8} {'s/frame':>8}")
    for i, (logs, frames, dt) in enumerate(rows):
        print(f"{i:>4} {logs:>5} {frames:>7} {dt:>8.2f} {dt / frames:>8.3f}")
    tot = sum(r[2] for r in rows)
    print(
        f"mean: {tot / len(rows):.2f} s per pile, {tot / sum(r[1] for r in rows):.3f} s per frame "
        "(build, settle, render 640x480 with ER_TINY_RENDERER, noise, PNG writes; 1 process)"
    )


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 2)
