"""Simulate the default data set: train and test piles, with a preview contact sheet."""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from autograsp.config import SimParams
from autograsp.sim.record import SimConfig, simulate_sequence
from autograsp.sim.sensor import NoiseModel


def config_from_params(sim: SimParams, seed: int, split: str) -> SimConfig:
    """SimConfig for one split from the ``sim`` params block (the test split: other eye, no faults).

    Parameters
    ----------
    sim : SimParams
        The checked ``sim:`` block (``SimParams.from_dict(yaml["sim"])``).
    seed : int
        The top-level ``seed``.
    split : {"train", "test"}
        The test split is seen from ``sim.test_eye`` and has no injected faults.
    """
    train = split == "train"
    f = sim.faults
    return SimConfig(
        seed=seed, pile=sim.pile, heap=sim.heap, logs_min=sim.logs_min, logs_max=sim.logs_max,
        radius_m=tuple(sim.radius_m), length_m=tuple(sim.length_m), taper=sim.taper, spread_m=sim.spread_m,
        depth_scale_m=sim.depth_scale_m, jaw_width_m=sim.jaw_width_m, manual_open_factor=sim.manual_open_factor,
        eye=tuple(sim.train_eye if train else sim.test_eye),
        manual_logs=sim.manual_logs if train else "next",
        p_two_removed=f.two_removed if train else 0.0,
        p_nothing_removed=f.nothing_removed if train else 0.0,
        p_camera_bumped=f.camera_bumped if train else 0.0,
        sensor=sim.sensor,
        noise=NoiseModel(sigma0_m=sim.noise_sigma0_m, k_per_m=sim.noise_k_per_m, random_dropout=sim.random_dropout),
        d435=sim.d435, tof=sim.tof, normalised8=sim.normalised8, rgb_drift=sim.rgb_drift,
    )


def _one(args):
    out, cfg, split, seq = args
    return simulate_sequence(Path(out) / split / seq, cfg, split, seq, faults=split == "train")


def simulate_all(out_dir, sim: SimParams, seed: int, preview=None, workers: int = 2, log=print) -> list[dict]:
    """Simulate ``sim.train_sequences`` train and ``sim.test_sequences`` test piles into ``out_dir``."""
    jobs = []
    for split, n in (("train", sim.train_sequences), ("test", sim.test_sequences)):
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
