"""How often a QA verdict flips when a pair's depth is perturbed by the noise the pair itself shows (issue 18).

For every pair of a data set, both depth frames are perturbed ``K`` times (seeded per data set, pair and
trial) by the noise measured on the pair (:func:`autograsp.label.noise.estimate_pair_noise`):

- Gaussian noise of the pair's own sigma(z) (metres, at each pixel's depth), rounded to whole multiples of
  the pair's quantum (so quantised depth stays on its grid: 1 mm for a RealSense, 5.1 mm for 8-bit depth);
- flicker: ``FLICKER`` of the readings within ``EDGE_BAND_PX`` of a depth edge (a 3x3 depth range above
  ``EDGE_JUMP_M``) drop to 0, and as many of the holes there are restored (the far side's reading: the
  3x3 maximum), independently in the two frames, as an active-stereo or ToF sensor does frame to frame.

Each perturbed pair is labelled again as the masks and grasps stages label it (``label.pair.label_pair``
then ``grasp_pair`` on the 0/255 mask), and its QA verdict taken by :func:`autograsp.qa.qa_reasons` on its
sequence's table with that one pair's row replaced (``opening_outlier`` compares with the sequence's
median). A flip is a trial whose ``keep`` differs from the unperturbed pair's; a reason change, per rule,
a trial where that rule applies and did not, or the other way round.

Data sets: the default data (``data/frames.parquet``, ``data/raw``: read only) and every sensor profile of
``sim.sensor`` (small simulated recordings: ``piles`` train piles per profile, every fault at ``rate``,
seed ``seed + 2000``, another seed than the default data and ``bench/sensors.py``), simulated into a
temporary folder, or ``--sim DIR`` (kept and reused when it holds the profiles already).

One table (rows: data set; columns: pairs, trials, keep flips, flip rate %, pairs that flipped at least
once, reason changes per rule), QA fault recall and false rejects of the unperturbed verdicts, and a last
line ``qa_flip_rate=<max over data sets, %>``. Deterministic for a seed.

``--rows DIR`` keeps the labelled statistics of every pair and trial (one parquet per data set) and reuses
them when present: QA rules (``qa.py``, the ``qa`` params) can then be re-scored in seconds. Delete the
folder after a change to ``label/*`` or the other params blocks.

Usage: python bench/qa_stability.py [--k 3] [--piles 3] [--rate 0.10] [--seed 0] [--only default,d435,...]
       [--sim DIR] [--rows DIR]
"""

from __future__ import annotations

import argparse
import tempfile
import time
import zlib
from pathlib import Path

import cv2
import numpy as np
import pandas as pd

from autograsp.config import FaultParams, load_params
from autograsp.io.depthcodec import decode_linear
from autograsp.io.images import BadInput, read_depth_raw, read_rgb
from autograsp.io.recording import scan_recordings
from autograsp.io.truth import TruthCache, pair_truth
from autograsp.core.keys import pair_id
from autograsp.label.noise import NOISE_STRIDE, estimate_pair_noise
from autograsp.label.pair import grasp_pair, label_pair
from autograsp.qa import REASONS, fault_scores, qa_reasons
from autograsp.sim.sensor import SENSORS

ROOT = Path(__file__).resolve().parents[1]
EDGE_JUMP_M = 0.01  # a 3x3 depth range above this (m) is a depth edge (sim d435.edge_jump_m)
EDGE_BAND_PX = 2  # flicker within this many px of an edge (sim d435.edge_band_px)
FLICKER = 0.03  # share of the readings (and of the holes) near edges that flicker per frame
SPINE_COLS = ("spine_length_cm", "elongation", "n_rects", "h_median_px")


def perturb(
    raw: np.ndarray, scale_m: float, offset_m: float, noise, rng: np.random.Generator, flicker: float = FLICKER
) -> np.ndarray:
    """A depth frame as stored (``raw``: integer values, 0 = no reading; metres = value * ``scale_m`` +
    ``offset_m``) with the pair's own noise added, decoded to float32 metres as ``read_depth`` decodes it:
    N(0, sigma(z)) rounded to whole quanta (``noise.quantum_m``, at least one stored step) on every reading,
    then ``flicker`` of the readings near depth edges dropped and as many holes there restored (the 3x3
    farthest reading). Values stay on the sensor's grid, so the perturbed pair's measured quantum is its own."""
    raw = np.asarray(raw)
    z = decode_linear(raw, scale_m, offset_m)
    hit = raw > 0
    step = max(int(round(float(noise.quantum_m) / scale_m)), 1)  # one quantum, in stored steps
    n = rng.standard_normal(z.shape) * noise.sigma(z) / (step * scale_m)
    top = 255 if raw.max() <= 255 else 65535  # 8-bit depth (linear8) saturates at 255
    out = np.where(hit, np.clip(raw.astype(np.int64) + step * np.round(n).astype(np.int64), 1, top), 0)
    k3 = np.ones((3, 3), np.uint8)
    far = cv2.dilate(z, k3)
    near = cv2.erode(np.where(hit, z, np.float32(np.inf)).astype(np.float32), k3)
    near = np.where(np.isfinite(near), near, far)
    edge = (far - near) > EDGE_JUMP_M
    band = cv2.dilate(edge.view(np.uint8), np.ones((2 * EDGE_BAND_PX + 1,) * 2, np.uint8)) > 0
    u = rng.random(z.shape)
    far_raw = cv2.dilate(raw.astype(np.uint16), k3).astype(np.int64)
    restore = band & ~hit & (far_raw > 0) & (u < flicker)
    out[band & hit & (u < flicker)] = 0
    out[restore] = far_raw[restore]
    return decode_linear(out.astype(raw.dtype if raw.dtype.kind == "u" else np.int64), scale_m, offset_m)


def _label(before, after, rgbs, p, fx, fy, truth, frow) -> dict:
    rm, st, mst = label_pair(before, after, rgbs[0], rgbs[1], p.diff, p.refine, fx, fy)
    mask = (rm.mask * 255).astype(np.uint8)  # as the grasps stage reads the mask PNG
    _, sp = grasp_pair(mask, rm.bbox, before if fx else None, fx, p.grasps)
    row = {**st, **mst, **{c: sp[c] for c in SPINE_COLS}}
    if truth is not None:
        row.update(pair_truth(truth, frow, rm.mask))
    return row


def label_trials(frames: pd.DataFrame, root: Path, p, k: int, seed: int, name: str, log=print) -> pd.DataFrame:
    """One row per pair and trial (trial 0: unperturbed, 1..k: perturbed): the PAIRS and SPINES columns QA
    reads, ``pair_id``, ``split``, ``sequence``, ``trial``."""
    truth = TruthCache(root)
    rows, t0 = [], time.perf_counter()
    for (split, seq), g in frames.groupby(["split", "sequence"], sort=True):
        fr = list(g.sort_values("frame").itertuples(index=False))
        for b, f in zip(fr[:-1], fr[1:]):
            pid = pair_id(b.split, b.sequence, b.frame)
            base = dict(pair_id=pid, split=split, sequence=seq)
            try:
                raw_b, raw_a = read_depth_raw(root / b.depth_path), read_depth_raw(root / f.depth_path)
                sc, off = float(b.depth_scale_m), float(b.depth_offset_m)
                before, after = decode_linear(raw_b, sc, off), decode_linear(raw_a, sc, off)
                rgbs = (read_rgb(root / b.rgb_path), read_rgb(root / f.rgb_path))
            except BadInput as e:
                rows.append({**base, "trial": 0, "error": str(e)})
                continue
            if not np.any(before > 0) or before.shape != after.shape:
                rows.append({**base, "trial": 0, "error": "unreadable"})
                continue
            fx, fy = float(b.fx), float(b.fy)
            noise = estimate_pair_noise(before, after, p.diff.k, stride=NOISE_STRIDE)
            rows.append({**base, "trial": 0, "error": "", **_label(before, after, rgbs, p, fx, fy, truth, b)})
            for t in range(1, k + 1):
                rng = np.random.default_rng([seed, zlib.crc32(f"{name}/{pid}".encode()), t])
                pb, pa = perturb(raw_b, sc, off, noise, rng), perturb(raw_a, sc, off, noise, rng)
                rows.append({**base, "trial": t, "error": "", **_label(pb, pa, rgbs, p, fx, fy, None, b)})
        log(f"  {name} {split}/{seq}: {len(rows)} rows, {time.perf_counter() - t0:.0f} s")
    return pd.DataFrame(rows)


def _tables(rows: pd.DataFrame):
    pairs = rows.drop(columns=list(SPINE_COLS) + ["trial"])
    pairs["error"] = pairs["error"].fillna("").astype(str)
    for c in ("area_cm2", "area_px"):
        pairs[c] = pairs[c].fillna(0)
    spines = rows.loc[rows["error"].fillna("") == "", ["pair_id", *SPINE_COLS]]
    return pairs, spines


def score(trials: pd.DataFrame, qa_params) -> dict:
    """Flips of the verdicts of ``trials`` (:func:`label_trials`) under ``qa_params``."""
    base = trials[trials["trial"] == 0].reset_index(drop=True)
    bp, bs = _tables(base)
    qa0 = qa_reasons(bp, bs, qa_params).set_index("pair_id")
    per_rule = dict.fromkeys(REASONS, 0)
    flips, n_trials, flipped = 0, 0, set()
    examples = []
    for t in sorted(set(trials["trial"]) - {0}):
        tr = trials[trials["trial"] == t].set_index("pair_id")
        for (split, seq), g in base.groupby(["split", "sequence"], sort=True):
            for pid in g["pair_id"]:
                if pid not in tr.index:
                    continue
                rep = pd.concat([g[g["pair_id"] != pid], tr.loc[[pid]].reset_index()], ignore_index=True)
                rp, rs = _tables(rep.drop(columns=["truth_removed", "truth_fault", "truth_iou"], errors="ignore"))
                v = qa_reasons(rp, rs, qa_params).set_index("pair_id").loc[pid]
                v0 = qa0.loc[pid]
                n_trials += 1
                if bool(v["keep"]) != bool(v0["keep"]):
                    flips += 1
                    flipped.add(pid)
                    examples.append((pid, t, v0["reasons"] or "kept", v["reasons"] or "kept"))
                a, b = set(filter(None, v0["reasons"].split(";"))), set(filter(None, v["reasons"].split(";")))
                for r in a ^ b:
                    if r in per_rule:
                        per_rule[r] += 1
    out = dict(
        pairs=len(base),
        trials=n_trials,
        flips=flips,
        rate=100.0 * flips / max(n_trials, 1),
        flipped_pairs=len(flipped),
        per_rule=per_rule,
        examples=examples,
        qa=qa0.reset_index(),
    )
    if "truth_fault" in base:
        tp = base.assign(truth_fault=base["truth_fault"].fillna("").astype(str))
        out["fault"] = fault_scores(tp, out["qa"], qa_params.bad_iou)
    return out


def _simulate(raw: Path, p, sensor: str, piles: int, rate: float, seed: int) -> None:
    from autograsp.sim.pipeline import config_from_params
    from autograsp.sim.record import simulate_sequence

    sim = p.sim.replace(sensor=sensor, faults=FaultParams(rate, rate, rate))
    cfg = config_from_params(sim, seed + 2000, "train")
    for i in range(piles):
        d = raw / "train" / f"s{i:02d}"
        if not (d / "truth" / "camera_poses.json").exists():  # written last
            simulate_sequence(d, cfg, "train", f"s{i:02d}", faults=True)


def datasets(p, piles: int, rate: float, seed: int, sim_dir: Path, only):
    """(name, frames table, root) per data set: the default data, then one per sensor profile."""
    if not only or "default" in only:
        yield "default", pd.read_parquet(ROOT / "data" / "frames.parquet"), ROOT
    for s in SENSORS:
        if only and s not in only:
            continue
        raw = sim_dir / s
        _simulate(raw, p, s, piles, rate, seed)
        yield s, scan_recordings(raw, root=raw).frames, raw


def main(argv=None) -> float:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--k", type=int, default=3, help="perturbed trials per pair")
    ap.add_argument("--piles", type=int, default=3, help="simulated train piles per sensor profile")
    ap.add_argument("--rate", type=float, default=0.10, help="fault rate per kind in the simulated piles")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--only", default="", help="comma-separated data sets (default and profile names)")
    ap.add_argument("--sim", default="", help="folder of the simulated profiles (kept, reused)")
    ap.add_argument("--rows", default="", help="folder keeping the labelled trials (reused when present)")
    ap.add_argument("--examples", action="store_true", help="list every flip")
    a = ap.parse_args(argv)
    p = load_params(ROOT / "params.yaml")
    only = set(filter(None, a.only.split(",")))
    print(
        f"K={a.k} trials per pair, seed {a.seed}, flicker {FLICKER:.0%} within {EDGE_BAND_PX} px of edges; "
        f"{a.piles} piles per profile, faults at {a.rate:.2f}; diff.method={p.diff.method} k={p.diff.k}"
    )
    rules = [r for r in REASONS if r != "unreadable"]
    short = {r: "".join(w[0] for w in r.split("_")) for r in rules}
    results = {}
    with tempfile.TemporaryDirectory() as tmp:
        sim_dir = Path(a.sim) if a.sim else Path(tmp)
        for name, frames, root in datasets(p, a.piles, a.rate, a.seed, sim_dir, only):
            cache = Path(a.rows) / f"{name}-k{a.k}-s{a.seed}.parquet" if a.rows else None
            if cache is not None and cache.exists():
                trials = pd.read_parquet(cache)
            else:
                trials = label_trials(frames, Path(root), p, a.k, a.seed, name)
                if cache is not None:
                    cache.parent.mkdir(parents=True, exist_ok=True)
                    trials.to_parquet(cache)
            results[name] = score(trials, p.qa)
    print()
    print(
        "| data | pairs | trials | keep flips | flip rate % | pairs flipped | recall | false rejects | "
        "reason changes per rule |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for name, r in results.items():
        f = r.get("fault", {})
        rc = " ".join(f"{short[k]}={v}" for k, v in r["per_rule"].items() if v) or "-"
        print(
            f"| {name} | {r['pairs']} | {r['trials']} | {r['flips']} | {r['rate']:.2f} | {r['flipped_pairs']} | "
            f"{f.get('qa_fault_recall', float('nan')):.2f} ({f.get('qa_faults', 0)}) | "
            f"{f.get('qa_false_reject_rate', float('nan')):.3f} of {f.get('qa_clean_pairs', 0)} | {rc} |"
        )
    print("rules: " + ", ".join(f"{v}={k}" for k, v in short.items()))
    if a.examples:
        for name, r in results.items():
            for pid, t, v0, v in r["examples"]:
                print(f"  flip {name} {pid} trial {t}: {v0} -> {v}")
    worst = max((r["rate"] for r in results.values()), default=float("nan"))
    print(f"qa_flip_rate={worst:.2f}")
    return worst


if __name__ == "__main__":
    main()
