"""Simulate the default data set: train and test piles, with a preview contact sheet."""

from __future__ import annotations

import dataclasses
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from autograsp.config import SimParams
from autograsp.config.sensor import SensorBlocks
from autograsp.sim.record import SimConfig, simulate_sequence
from autograsp.sim.sensor import NoiseModel


def config_from_params(sim: SimParams | None = None, seed: int = 0, split: str = "train", **override) -> SimConfig:
    """The :class:`~autograsp.sim.record.SimConfig` of one split from the ``sim`` params block, then ``override``.

    Parameters
    ----------
    sim : SimParams, optional
        The checked ``sim:`` block (``SimParams.from_dict(yaml["sim"])``); default ``SimParams()``.
    seed : int
        The top-level ``seed``.
    split : {"train", "test"}
        The test split is seen from ``sim.test_eye``, has no injected faults and ``manual_logs`` ``next``.
    **override
        SimConfig fields to set after that (tests: a smaller camera, another sensor, fault rates).

    >>> cfg = config_from_params(split="test", sensor="ideal")
    >>> cfg.eye == SimParams().test_eye, cfg.p_camera_bumped, cfg.sensor, cfg.width
    (True, 0.0, 'ideal', 640)
    """
    if split not in ("train", "test"):
        raise ValueError(f"split {split!r}: expected train or test")
    sim = SimParams() if sim is None else sim
    train, f = split == "train", sim.faults
    cfg = SimConfig(
        seed=seed,
        pile=sim.pile,
        heap=sim.heap,
        objects=sim.objects,
        mixed=sim.mixed,
        domain=sim.domain,
        logs_min=sim.logs_min,
        logs_max=sim.logs_max,
        radius_m=tuple(sim.radius_m),
        length_m=tuple(sim.length_m),
        taper=sim.taper,
        spread_m=sim.spread_m,
        depth_scale_m=sim.depth_scale_m,
        jaw_width_m=sim.jaw_width_m,
        manual_open_factor=sim.manual_open_factor,
        eye=tuple(sim.train_eye if train else sim.test_eye),
        manual_logs=sim.manual_logs if train else "next",
        p_two_removed=f.two_removed if train else 0.0,
        p_nothing_removed=f.nothing_removed if train else 0.0,
        p_camera_bumped=f.camera_bumped if train else 0.0,
        sensor=sim.sensor,
        noise=NoiseModel(sigma0_m=sim.noise_sigma0_m, k_per_m=sim.noise_k_per_m, random_dropout=sim.random_dropout),
        rgb_drift=sim.rgb_drift,
        **{f.name: getattr(sim, f.name) for f in dataclasses.fields(SensorBlocks)},
    )
    return dataclasses.replace(cfg, **override) if override else cfg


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
        from autograsp.report.viz import sim_preview

        sim_preview(out_dir, preview)
    return summary
