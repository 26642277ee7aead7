"""Scatter against heap piles (``sim.pile``), frame 0 of N piles each (params.yaml otherwise). Prints a table.

    python bench/heap.py [N=6] [--record]

Per pile: logs; share resting on another log (``LogPile.rests_on``); layers (longest chain of logs resting
on one another, ``LogPile.layers``); the highest log centre in largest diameters; the share of logs seen
whole (both ends inside the 640x480 image) from the train and from the test eye; the steepest log axis
(deg above horizontal); seconds to build and settle the pile, and heaps built for it (``build_pile``
rebuilds a heap that collapsed); with ``--record`` also seconds for the whole
recording (build, clearing, rendering, sensor, PNG writes: ``simulate_sequence``) and its frames. One process.
"""

import dataclasses
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from autograsp.config import load_params
from autograsp.sim.pipeline import config_from_params
from autograsp.sim.record import build_pile, simulate_sequence
from autograsp.sim.scene import resting_share

ROOT = Path(__file__).resolve().parents[1]


def seen_whole(pile, cam) -> float:
    """Share of the logs whose two end points project inside the image."""
    ok = 0
    for lid in pile.present:
        pos, _ = pile.pose(lid)
        half = pile.rotation(lid)[:, 2] * pile.specs[lid].length / 2
        uv, z = cam.project(np.stack([pos - half, pos + half]))
        ok += bool(np.all(z > 0) and np.all((uv >= 0) & (uv <= [cam.intr.width - 1, cam.intr.height - 1])))
    return ok / len(pile.present)


def pile_row(cfgs: dict, seq: str, record: bool) -> dict:
    t = time.perf_counter()
    pile = build_pile(cfgs["train"], "train", seq)
    build_s = time.perf_counter() - t
    try:
        on = pile.rests_on()
        d_max = 2 * max(s.radius for s in pile.specs.values())
        row = dict(
            logs=len(pile.present),
            resting=resting_share(on),
            layers=max(pile.layers().values()),
            top=max(pile.pose(i)[0][2] for i in pile.present) / d_max,
            seen_train=seen_whole(pile, cfgs["train"].camera()),
            seen_test=seen_whole(pile, cfgs["test"].camera()),
            steepest=max(np.rad2deg(np.arcsin(min(1.0, abs(pile.rotation(i)[2, 2])))) for i in pile.present),
            build_s=build_s,
            attempts=pile.attempts,
        )
    finally:
        pile.close()
    if record:
        with tempfile.TemporaryDirectory() as tmp:
            t = time.perf_counter()
            s = simulate_sequence(Path(tmp) / seq, cfgs["train"], "train", seq, faults=False)
            row.update(record_s=time.perf_counter() - t, frames=s["frames"])
    return row


def main(n_piles: int = 6, record: bool = False) -> None:
    p = load_params(ROOT / "params.yaml")
    cols = ["logs", "resting", "layers", "top", "seen_train", "seen_test", "steepest", "build_s", "attempts"] + (
        ["record_s", "frames"] if record else []
    )
    print(f"{'pile':>7} {'seq':>7} " + " ".join(f"{c:>10}" for c in cols))
    for kind in ("scatter", "heap"):
        sim = dataclasses.replace(p.sim, pile=kind)
        cfgs = {split: config_from_params(sim, p.seed, split) for split in ("train", "test")}
        rows = [pile_row(cfgs, f"bench{i}", record) for i in range(n_piles)]
        for i, r in enumerate(rows):
            print(f"{kind:>7} {'bench' + str(i):>7} " + " ".join(f"{r[c]:>10.2f}" for c in cols))
        mean = {c: float(np.mean([r[c] for r in rows])) for c in cols}
        print(f"{kind:>7} {'mean':>7} " + " ".join(f"{mean[c]:>10.2f}" for c in cols))
        print(f"{kind:>7} {'min':>7} " + " ".join(f"{min(r[c] for r in rows):>10.2f}" for c in cols))
    print(
        "resting: share on another log in frame 0; top: highest centre / largest diameter; seen_*: share of "
        "logs with both ends in the 640x480 image; steepest: deg; times in s (1 process)"
    )


if __name__ == "__main__":
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    main(int(args[0]) if args else 6, "--record" in sys.argv)
