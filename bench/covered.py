"""The ridge scan (src/autograsp/scene/covered.py) against the truth, on every simulated sensor profile: how many
of the grasps on a covered log it catches and how many on a free log it drops, detector-independent.

For each profile (as bench/sensors.py: fresh piles of another seed than the default data, params.yaml as it
is, no faults) and each frame, every visible log (at least 200 px) gets its true rectangles (evaluate's
``free_log_rects``: centres on the visible stretch of its axis, closing normal to it); the scan runs on the
frame's stored depth (with ``inference.covered_end: support`` also the heights above the frame's fitted support
plane). A log is *covered* when the truth says another one rests on it. Prints one table row
per profile and threshold: rectangles on covered / free logs, the share of each the scan drops.
Last line: ``worst free_dropped=<f> at rise_m=<r> worst covered_caught=<c>`` for ``inference.covered_rise_m``.

Usage: python bench/covered.py [piles per profile, default 6] [split: train | test, default test]
                               [block.key=value ...]
"""

from __future__ import annotations

import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import pandas as pd

from autograsp.config import FaultParams, load_params
from autograsp.scene.covered import ridge_rise
from autograsp.evaluate import free_log_rects
from autograsp.scene.height import height_map
from autograsp.io.images import read_depth
from autograsp.io.recording import scan_recordings
from autograsp.io.truth import TruthCache
from autograsp.sim.pipeline import config_from_params
from autograsp.sim.record import simulate_sequence
from autograsp.sim.sensor import SENSORS as PROFILES

ROOT = Path(__file__).resolve().parents[1]
RISES = (0.01, 0.015, 0.02)


def _sim(args):
    raw, cfg, name, split = args
    simulate_sequence(Path(raw) / split / name, cfg, split, name, faults=False)


def profile_rises(p, sensor: str, piles: int, split: str, tmp: Path) -> pd.DataFrame:
    """One row per true rectangle of a visible log: covered (bool), rise (m)."""
    sim = p.sim.replace(sensor=sensor, faults=FaultParams(0.0, 0.0, 0.0))
    cfg = config_from_params(sim, p.seed + 2000, split)
    raw = tmp / sensor
    with ProcessPoolExecutor(p.workers) as ex:
        list(ex.map(_sim, [(str(raw), cfg, f"s{i:02d}", split) for i in range(piles)]))
    frames = scan_recordings(raw, root=raw).frames
    truth = TruthCache(raw)
    rows = []
    for f in frames.itertuples(index=False):
        objs = truth.objects(f)
        seg = truth.seg(f)
        depth = read_depth(raw / f.depth_path, f.depth_scale_m, f.depth_offset_m)
        max_len = p.inference.covered_scan_m * f.fx / float(np.median(depth[depth > 0]))
        above = height_map(depth, f.fx, f.fy, f.cx, f.cy) if p.inference.covered_end == "support" else None
        for log in objs[objs["visible_px"] >= 200].itertuples(index=False):
            one = objs[objs["log_id"] == log.log_id].assign(free=True)
            r = free_log_rects(one, seg, f.fx, p.sim.jaw_width_m, p.sim.manual_open_factor, 5)
            if len(r):
                rise = ridge_rise(depth, r, max_len, height=above)
                rows += [dict(covered=not bool(log.free), rise=float(x)) for x in rise]
    return pd.DataFrame(rows)


def main(piles: int = 6, split: str = "test", overrides=()) -> None:
    p = load_params(ROOT / "params.yaml", overrides)
    print(
        f"{piles} {split} piles per profile, no faults; inference.covered_scan_m={p.inference.covered_scan_m}, "
        f"covered_end={p.inference.covered_end}; "
        f"overrides: {' '.join(overrides) or 'none'}"
    )
    print(
        "| sensor | rectangles on covered / free logs | "
        + " | ".join(f"rise > {r} m: covered caught / free dropped" for r in RISES)
        + " | s |"
    )
    print("|---|---|" + "---|" * len(RISES) + "---|")
    worst = {r: (1.0, 0.0) for r in RISES}
    with tempfile.TemporaryDirectory() as tmp:
        for sensor in PROFILES:
            t = time.perf_counter()
            d = profile_rises(p, sensor, piles, split, Path(tmp))
            cov, free = d[d["covered"]], d[~d["covered"]]
            cells = []
            for r in RISES:
                c, fr = float((cov["rise"] > r).mean()), float((free["rise"] > r).mean())
                worst[r] = (min(worst[r][0], c), max(worst[r][1], fr))
                cells.append(f"{c:.3f} / {fr:.3f}")
            print(
                f"| {sensor} | {len(cov)} / {len(free)} | " + " | ".join(cells) + f" | {time.perf_counter() - t:.0f} |",
                flush=True,
            )
    r = p.inference.covered_rise_m
    if r in worst:
        print(f"worst free_dropped={worst[r][1]:.3f} at rise_m={r} worst covered_caught={worst[r][0]:.3f}")


if __name__ == "__main__":
    pos = [a for a in sys.argv[1:] if "=" not in a]
    main(*([int(pos[0])] if pos else []), *pos[1:2], overrides=[a for a in sys.argv[1:] if "=" in a])
