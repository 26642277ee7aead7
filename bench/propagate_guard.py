"""The propagation guard against the truth, crossing by crossing: the bench its threshold is set with.

Propagation carries a removed log's labels back to earlier frames until a pair's change touches the log's
guarded region (its mask and the guard band). The ``beside`` guard (``grasps.propagate_guard``) decides whether
such a *crossing* is something taken away beside the log (cross it) or something that rested on it (stop). This
script takes every crossing of every source log (a pair QA keeps, with rectangles), back from its removal until
the truth says the log was covered, and asks the guard about it, with params.yaml's thresholds (and overrides):

- ``rests``: crossings where the truth says what left had rested on the log (it was covered before the pair,
  free after it). The guard must stop every one: ``passed`` counts the ones it let through (labels on a
  covered log);
- ``free``: crossings where the log was free before the pair too. ``stopped`` counts the ones it stopped
  (labels lost).

Bumped pairs are left out (their later frame would have to be warped first, as propagation does). The
data: the default data (``data/``, after ``dvc repro qa``) and fresh piles of every sensor profile, simulated
as ``bench/sensors.py`` does (another seed, the train faults at ``rate``; ``test``: the oblique test camera).

Usage: python bench/propagate_guard.py [piles per profile, default 6; 0: the default data only]
[fault rate, default 0.10] [split: train | test | both, default both] [block.key=value ...] [--profile NAME ...] [--no-default]
[--seed-offset N: the fresh piles' seed is params.yaml's seed + N, default 1000 (bench/sensors.py's piles); another
N gives piles the thresholds were not set on, e.g. 2000]
Last line: ``rests=<n> rests_passed_beside=<n> free=<n> free_stopped_beside=<r>`` (a share of the free crossings).
"""

from __future__ import annotations

import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import cv2
import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bench"))

from autograsp import paths as P  # noqa: E402
from autograsp.config import FaultParams, load_params  # noqa: E402
from autograsp.io import schemas  # noqa: E402
from autograsp.io.images import read_depth  # noqa: E402
from autograsp.io.recording import scan_recordings  # noqa: E402
from autograsp.io.tables import read_table  # noqa: E402
from autograsp.io.truth import TruthCache  # noqa: E402
from autograsp.label.chain import label_recording  # noqa: E402
from autograsp.label.propagate import beside_only, change_mask, guarded_region, margin_px_at  # noqa: E402
from autograsp.sim.pipeline import config_from_params  # noqa: E402
from autograsp.sim.sensor import SENSORS as PROFILES  # noqa: E402
from sensors import _sim  # noqa: E402


def _mask(root: Path, path: str) -> np.ndarray | None:
    for cand in (Path(path), root / path, ROOT / path):
        if cand.is_file():
            m = cv2.imread(str(cand), cv2.IMREAD_GRAYSCALE)
            return None if m is None else m > 0
    return None


def crossings(root: Path, frames: pd.DataFrame, pairs: pd.DataFrame, sources: set, p) -> pd.DataFrame:
    """One row per crossing: ``rested`` (truth), ``free`` (the log free before the pair too, truth),
    ``beside`` (True: the guard crosses it), with where it happened."""
    g = p.grasps
    truth = TruthCache(root)
    rows = []
    for (split, seq), sf in frames.groupby(["split", "sequence"], sort=True):
        sf = sf.sort_values("frame").reset_index(drop=True)
        f0 = sf.iloc[0]
        K = (float(f0.fx), float(f0.fy), float(f0.cx), float(f0.cy))
        objs, steps = truth.all_objects(f0), truth.steps(f0)
        depths = [read_depth(root / f.depth_path, f.depth_scale_m, f.depth_offset_m) for f in sf.itertuples()]
        segs = [truth.seg(sf.iloc[i]) for i in range(len(sf))]
        changes = [change_mask(a, b, p.diff, g.propagate_noise_px) for a, b in zip(depths[:-1], depths[1:])]
        free = {(int(r.frame), int(r.log_id)): bool(r.free) for r in objs.itertuples()}
        sp = pairs[(pairs["split"] == split) & (pairs["sequence"] == seq)]
        for pr in sp.itertuples():
            if pr.pair_id not in sources:
                continue
            k = int(np.flatnonzero(sf["frame"].to_numpy() == pr.frame_before)[0])
            m = _mask(root, pr.mask_path)
            if m is None or not m.any():
                continue
            ids, cnt = np.unique(segs[k][m], return_counts=True)
            cnt[ids == 0] = 0
            if cnt.max() == 0:
                continue
            a = int(ids[np.argmax(cnt)])
            mpx = margin_px_at(g.propagate_margin_m, K[0], depths[k], m)
            reg = guarded_region(m, mpx)
            for i in range(k - 1, -1, -1):
                c = changes[i]
                if not (c & reg).any():
                    continue
                fb, fa = int(sf["frame"].iloc[i]), int(sf["frame"].iloc[i + 1])
                if (fb, a) not in free or (fa, a) not in free:
                    break
                fault = steps.loc[fa, "fault"] if fa in steps.index else "none"
                if fault == "camera_bumped":
                    break
                before, after = depths[i], depths[i + 1]
                beside = beside_only(c, m, reg, before, after, mpx, g.propagate_above_m)
                rows.append(
                    dict(
                        split=split,
                        sequence=seq,
                        pair_id=pr.pair_id,
                        i=i,
                        log=a,
                        fault=fault,
                        rested=(not free[(fb, a)]) and free[(fa, a)],
                        free=free[(fb, a)],
                        beside=bool(beside),
                    )
                )
                if not free[(fb, a)]:
                    break
    return pd.DataFrame(rows, columns=["split", "sequence", "pair_id", "i", "log", "fault", "rested", "free", "beside"])


def fresh(p, sensor: str, piles: int, rate: float, split: str, tmp: Path, seed_offset: int = 1000) -> pd.DataFrame:
    """:func:`crossings` of fresh piles of one profile, simulated and labelled as bench/sensors.py does (seed
    ``p.seed + seed_offset``)."""
    sim = p.sim.replace(sensor=sensor, faults=FaultParams(rate, rate, rate))
    cfg = config_from_params(sim, p.seed + seed_offset, split)
    raw = tmp / f"{sensor}-{split}"
    with ProcessPoolExecutor(p.workers) as ex:
        list(ex.map(_sim, [(str(raw), cfg, f"s{i:02d}", split) for i in range(piles)]))
    frames = scan_recordings(raw, root=raw).frames
    labels = label_recording(frames, raw, p, tmp / f"masks-{sensor}-{split}", workers=p.workers)
    keep = set(labels.qa.loc[labels.qa["keep"], "pair_id"])
    sources = set(labels.grasps.loc[labels.grasps["removal_rank"] == 0, "pair_id"]) & keep
    return crossings(raw, frames, labels.pairs, sources, p)


def row(name: str, c: pd.DataFrame) -> dict:
    r, f = c[c["rested"]], c[c["free"]]
    out = dict(name=name, n=len(c), rests=len(r), free=len(f))
    out["passed_beside"] = int(r["beside"].sum())
    out["stopped_beside"] = int((~f["beside"]).sum())
    return out


def main(
    piles: int = 6,
    rate: float = 0.10,
    split: str = "both",
    overrides=(),
    profiles=PROFILES,
    default: bool = True,
    seed_offset: int = 1000,
) -> None:
    p = load_params(ROOT / "params.yaml", overrides)
    g = p.grasps
    print(
        f"the guard against the truth; band {g.propagate_margin_m} m, beside above_m {g.propagate_above_m}; "
        f"overrides: {' '.join(overrides) or 'none'}; fresh piles' seed: params seed + {seed_offset}"
    )
    print("| data | crossings | rests | rests passed | free | free stopped | s |")
    print("|---|---|---|---|---|---|---|")
    rows = []
    splits = ("train", "test") if split == "both" else (split,)

    def show(r, s):
        print(
            f"| {r['name']} | {r['n']} | {r['rests']} | {r['passed_beside']} | {r['free']} "
            f"| {r['stopped_beside']} | {s:.0f} |",
            flush=True,
        )

    if default and (ROOT / P.PAIRS).is_file():
        t = time.perf_counter()
        frames = read_table(ROOT / P.FRAMES, schemas.FRAMES)
        pairs = read_table(ROOT / P.PAIRS, schemas.PAIRS)
        grasps = read_table(ROOT / P.GRASPS, schemas.GRASPS)
        qa = read_table(ROOT / P.QA, schemas.QA)
        sources = set(grasps.loc[grasps["removal_rank"] == 0, "pair_id"]) & set(qa.loc[qa["keep"], "pair_id"])
        c = crossings(ROOT, frames, pairs, sources, p)
        for s in splits:
            rows.append(row(f"default {s}", c[c["split"] == s]))
            show(rows[-1], time.perf_counter() - t)
    with tempfile.TemporaryDirectory() as tmp:
        for sensor in profiles if piles > 0 else ():
            for s in splits:
                t = time.perf_counter()
                rows.append(row(f"{sensor} {s}", fresh(p, sensor, piles, rate, s, Path(tmp), seed_offset)))
                show(rows[-1], time.perf_counter() - t)
    tot = pd.DataFrame(rows).sum(numeric_only=True)
    fr = max(int(tot["free"]), 1)
    print(
        f"rests={int(tot['rests'])} rests_passed_beside={int(tot['passed_beside'])} free={int(tot['free'])} "
        f"free_stopped_beside={tot['stopped_beside'] / fr:.3f}"
    )


if __name__ == "__main__":
    args, chosen, use_default, offset = [], [], True, 1000
    it = iter(sys.argv[1:])
    for a in it:
        if a == "--seed-offset":
            offset = int(next(it, "1000"))
            continue
        if a == "--profile":
            name = next(it, "")
            if name not in PROFILES:
                raise SystemExit(f"--profile {name!r}: not one of {', '.join(PROFILES)}")
            chosen.append(name)
        elif a == "--no-default":
            use_default = False
        else:
            args.append(a)
    pos = [a for a in args if "=" not in a]
    if len(pos) > 2 and pos[2] not in ("train", "test", "both"):
        raise SystemExit(f"split {pos[2]!r}: train, test or both")
    main(
        *([int(pos[0])] if pos else []),
        *([float(pos[1])] if len(pos) > 1 else []),
        *pos[2:3],
        overrides=[a for a in args if "=" in a],
        profiles=tuple(chosen) or PROFILES,
        default=use_default,
        seed_offset=offset,
    )
