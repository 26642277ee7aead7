"""Seconds per simulated grasp trial, per policy, at the pipeline's resolution. Prints a table.

Simulates ``n_piles`` test piles with params.yaml's ``sim`` block (640x480, 9-12 logs, the test camera),
builds an *untrained* detector of params.yaml's ``model`` block (inference costs the same as a trained
one's), then times ``trials.frame_trials`` one policy at a time and ``trials.clear_pile`` per clearing
policy, and estimates the ``trials`` stage's time for params.yaml's ``trials`` budget. Success rates of
the untrained detector mean nothing; the oracle's and the naive baseline's do.

Usage: ``python bench/trials.py [n_piles] [max_frames]`` (defaults 1 and 8).
"""

import sys
import tempfile
import time
from pathlib import Path

import torch

from autograsp.config import load_params
from autograsp.io.recording import scan_recordings
from autograsp.model.detector import DetectorConfig, build_detector
from autograsp.model.predict import Detector
from autograsp.sim.pipeline import config_from_params
from autograsp.sim.rebuild import PileDynamics
from autograsp.sim.record import simulate_sequence
from autograsp.trials import POLICIES, clear_pile, clearing_policies, frame_trials, make_policies, select_frames

ROOT = Path(__file__).resolve().parents[1]


def main(n_piles: int = 1, max_frames: int = 8) -> None:
    p = load_params(ROOT / "params.yaml")
    tp = p.trials.replace(max_frames=max_frames)
    torch.set_num_threads(tp.threads)
    m, _ = p.effective_model_train()
    cfg = DetectorConfig.from_params(m, p.augment, p.sim.depth_scale_m)
    det = Detector(build_detector(cfg, pretrained=False, log=lambda *_: None), cfg)
    dyn = PileDynamics()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        t = time.perf_counter()
        for i in range(n_piles):
            simulate_sequence(
                tmp / "raw" / "test" / f"pile{i:02d}",
                config_from_params(p.sim, p.seed, "test"),
                "test",
                f"pile{i:02d}",
                faults=False,
            )
        print(f"simulated {n_piles} test pile(s) in {time.perf_counter() - t:.1f} s")
        res = scan_recordings(tmp / "raw", root=tmp)
        sel = select_frames(res.frames, res.manual, tp.max_frames)
        rows = []
        for name, pol in make_policies(POLICIES, tp, det).items():
            t = time.perf_counter()
            ft, _ = frame_trials(sel, res.manual, tmp, {name: pol}, tp.replace(figure_trials=0), p.seed, dyn)
            dt = time.perf_counter() - t
            rows.append(("frame", name, len(ft), dt, float(ft["success"].mean()) if len(ft) else float("nan")))
        logs = 0
        for name, pol in make_policies(clearing_policies(tp), tp, det).items():
            t = time.perf_counter()
            n = 0
            ok = 0
            for i in range(n_piles):
                c = clear_pile(
                    tmp / "raw" / "test" / f"pile{i:02d}", "test", f"pile{i:02d}", name, pol, tp, p.seed, dyn
                )
                n += len(c)
                ok += int(c["success"].sum())
                logs += int(c["n_logs"].iloc[0]) if name == "detector" and len(c) else 0
            rows.append(("clearing", name, n, time.perf_counter() - t, ok / max(n, 1)))
    print(f"{'mode':>8} {'policy':>8} {'trials':>6} {'seconds':>8} {'s/trial':>7} {'success':>7}")
    for mode, name, n, dt, rate in rows:
        print(f"{mode:>8} {name:>8} {n:>6} {dt:>8.1f} {dt / max(n, 1):>7.2f} {rate:>7.2f}")
    per_frame = sum(dt / max(n, 1) for mode, _, n, dt, _ in rows if mode == "frame")
    per_pile = sum(dt / n_piles for mode, _, _, dt, _ in rows if mode == "clearing")
    est = p.trials.max_frames * per_frame + p.trials.clearing_piles * per_pile
    print(
        f"estimate for params.yaml's budget (trials.max_frames={p.trials.max_frames}, "
        f"trials.clearing_piles={p.trials.clearing_piles}; clearing as long as here, an untrained detector "
        f"fails fast, a trained one picks longer): {est:.0f} s, plus loading"
    )


if __name__ == "__main__":
    main(*(int(a) for a in sys.argv[1:3]))
