"""Simulate the default data set: train and test piles, with a preview contact sheet."""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from autograsp.sim.record import SimConfig, simulate_sequence
from autograsp.sim.sensor import NoiseModel


def config_from_params(sim: dict, seed: int, split: str) -> SimConfig:
    """SimConfig for one split from the ``sim`` params block (the test split: other eye, no faults)."""
    f = sim.get("faults", {})
    return SimConfig(
        seed=seed, logs_min=sim["logs_min"], logs_max=sim["logs_max"], radius_m=tuple(sim["radius_m"]),
        length_m=tuple(sim["length_m"]), taper=sim["taper"], spread_m=sim["spread_m"],
        depth_scale_m=sim["depth_scale_m"], jaw_width_m=sim.get("jaw_width_m", 0.04),
        manual_open_factor=sim.get("manual_open_factor", 1.3),
        eye=tuple(sim["train_eye"] if split == "train" else sim["test_eye"]),
        p_two_removed=f.get("two_removed", 0.0) if split == "train" else 0.0,
        p_nothing_removed=f.get("nothing_removed", 0.0) if split == "train" else 0.0,
        p_camera_bumped=f.get("camera_bumped", 0.0) if split == "train" else 0.0,
        noise=NoiseModel(sigma0_m=sim["noise_sigma0_m"], k_per_m=sim["noise_k_per_m"],
                         random_dropout=sim["random_dropout"]),
    )


def _one(args):
    out, cfg, split, seq = args
    return simulate_sequence(Path(out) / split / seq, cfg, split, seq, faults=split == "train")


def simulate_all(out_dir, sim: dict, seed: int, preview=None, workers: int = 2, log=print) -> list[dict]:
    jobs = []
    for split, n in (("train", sim["train_sequences"]), ("test", sim["test_sequences"])):
        cfg = config_from_params(sim, seed, split)
        jobs += [(str(out_dir), cfg, split, f"pile{i:02d}") for i in range(n)]
    if workers > 1:
        with ProcessPoolExecutor(workers) as ex:
            summary = list(ex.map(_one, jobs))
    else:
        summary = [_one(j) for j in jobs]
    for s in summary:
        log(f"{s['split']}/{s['sequence']}: {s['logs']} logs, {s['frames']} frames, faults {s['faults']}")
    if preview is not None:
        from autograsp.viz import sim_preview

        sim_preview(out_dir, preview)
    return summary
