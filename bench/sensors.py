"""Labels and QA on every simulated sensor profile with the SAME default params (issue: real sensors).

For each profile (d435, tof, normalised8, ideal) simulate fresh train piles (another seed than the default
data) with every fault rate at ``rate``, label them with params.yaml as it is (only ``sim.sensor`` and the
fault rates change) with the pipeline's labelling chain (label/chain.py: masks, grasps, propagation, QA),
and print one table row: pairs, mask IoU median / 10th percentile, QA fault recall,
false rejects of clean pairs, label valid rate, free-log label recall (label_quality.free_log_recall); on a mixed pile
a line of the clean pairs QA keeps per kind of the object taken (``kept by kind``: bowls and cups are the hollow
ones, labelled by their rim); then, per QA rule, what it catches that no other rule does
(on faulty pairs) and which clean pairs it alone rejects. Last line:
``worst recall=<r> worst false_rejects=<f> worst iou_median=<m> worst label_valid=<v>``.

The test split (``test`` as the third argument) is seen from ``sim.test_eye`` (oblique, farther: more logs
cut by the image border), with no faults, as the default data's test split; its fault recall is n/a.
Arguments ``block.key=value`` override params.yaml as ``dvc exp run -S`` does (values read as YAML), e.g.
``sim.pile=heap`` or ``grasps.border=keep``.

Usage: python bench/sensors.py [piles per profile, default 6] [fault rate, default 0.10] [split: train | test]
                               [block.key=value ...] [--profile NAME ...]
(``--profile`` runs only the profiles named, e.g. ``--profile tof``; default every one. ``--out DIR`` keeps the
simulated piles and masks in DIR instead of a temporary folder. Each clean pair QA rejects is named.)
"""

from __future__ import annotations

import contextlib
import sys
import tempfile
import time
from collections import Counter
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from autograsp.config import FaultParams, load_params
from autograsp.io.recording import scan_recordings
from autograsp.label.chain import label_recording
from autograsp.judge.label_quality import labels_metrics
from autograsp.qa import REASONS
from autograsp.sim.pipeline import config_from_params
from autograsp.sim.record import simulate_sequence
from autograsp.sim.sensor import SENSORS as PROFILES  # every profile, listed once

ROOT = Path(__file__).resolve().parents[1]


def _sim(args):
    raw, cfg, name, split = args
    simulate_sequence(Path(raw) / split / name, cfg, split, name, faults=split == "train")


def run_profile(
    p, sensor: str, piles: int, rate: float, tmp: Path, split: str = "train"
) -> tuple[dict, Counter, Counter]:
    sim = p.sim.replace(sensor=sensor, faults=FaultParams(rate, rate, rate))
    cfg = config_from_params(sim, p.seed + 1000, split)
    raw = tmp / sensor
    jobs = [(str(raw), cfg, f"s{i:02d}", split) for i in range(piles)]
    with ProcessPoolExecutor(p.workers) as ex:
        list(ex.map(_sim, jobs))
    res = scan_recordings(raw, root=raw)
    frames = res.frames
    labels = label_recording(frames, raw, p, tmp / f"masks-{sensor}", workers=p.workers)
    pairs, grasps, qa = labels.pairs, labels.grasps, labels.qa
    m = labels_metrics(pairs, qa, grasps, res.manual, frames, raw, p.validity, p.qa.bad_iou)
    df = pairs.merge(qa, on="pair_id")
    df["kind"] = removed_kind(pairs, frames, raw)
    if by := kept_by_kind(df, p.qa.bad_iou):
        print(f"  {sensor}: clean pairs kept by kind: {by}", flush=True)
    unique_catch, unique_false = Counter(), Counter()
    clean_rejected = df[(df["truth_fault"] == "none") & (df["truth_iou"] >= p.qa.bad_iou) & ~df["keep"]]
    for r in clean_rejected.itertuples():
        print(f"  {sensor}: clean pair rejected: {r.pair_id} ({r.reasons}; mask IoU {r.truth_iou:.3f})", flush=True)
    for r in df.itertuples():
        why = [w for w in r.reasons.split(";") if w]
        if len(why) != 1:
            continue
        if r.truth_fault not in ("", "none"):
            unique_catch[why[0]] += 1
        elif r.truth_fault == "none" and r.truth_iou >= p.qa.bad_iou:
            unique_false[why[0]] += 1
    return m, unique_catch, unique_false


def removed_kind(pairs, frames, root) -> list[str]:
    """The kind (truth/objects.parquet ``kind``: log, box, cylinder, bowl) of the object each pair's
    removal took, '+'-joined when several were, '' without truth or kinds; in the order of ``pairs``."""
    from autograsp.io.truth import TruthCache

    truth, out = TruthCache(root), []
    fr = frames.set_index(["split", "sequence", "frame"])
    for r in pairs.itertuples(index=False):
        row = fr.loc[(r.split, r.sequence, r.frame_before)]
        objs = truth.all_objects(row) if row["objects_path"] else None
        if objs is None or "kind" not in objs:
            out.append("")
            continue
        took = objs[(objs["frame"] == r.frame_before) & (objs["removal_frame"] == r.frame_before + 1)]
        out.append("+".join(sorted(took["kind"].astype(str))))
    return out


def kept_by_kind(df, bad_iou: float) -> str:
    """'kind kept/clean' of the clean pairs (no fault, mask IoU >= ``bad_iou``) per kind taken, '' for one kind."""
    clean = df[(df["truth_fault"] == "none") & (df["truth_iou"] >= bad_iou) & (df["kind"] != "")]
    if clean["kind"].nunique() < 2:
        return ""
    return ", ".join(f"{k} {int(g['keep'].sum())}/{len(g)}" for k, g in clean.groupby("kind"))


def _f(v, fmt: str) -> str:
    return "n/a" if v is None else format(v, fmt)


def main(
    piles: int = 6, rate: float = 0.10, split: str = "train", overrides=(), profiles=PROFILES, out: str | None = None
) -> None:
    p = load_params(ROOT / "params.yaml", overrides)
    print(
        f"{piles} {split} piles per profile, faults at {rate if split == 'train' else 0:.2f} per kind, "
        f"diff.method={p.diff.method} k={p.diff.k}, qa.objects={p.qa.objects}, sim.pile={p.sim.pile}, "
        f"grasps.border={p.grasps.border}, sim.objects={p.sim.objects}; overrides: {' '.join(overrides) or 'none'}"
    )
    head = (
        f"| {'sensor':<11} | pairs | faults | mask IoU median / p10 | QA fault recall | false rejects "
        f"| label valid rate | free-log recall | s |"
    )
    print(head)
    print("|---|---|---|---|---|---|---|---|---|")
    worst = dict(recall=1.0, false=0.0, iou=1.0, valid=1.0)
    catches, falses = {}, {}
    with contextlib.nullcontext(out) if out else tempfile.TemporaryDirectory() as tmp:
        for sensor in profiles:
            t = time.perf_counter()
            m, uc, uf = run_profile(p, sensor, piles, rate, Path(tmp), split)
            catches[sensor], falses[sensor] = uc, uf
            fs = m["label_fail_share"]
            print(
                f"| {sensor:<11} | {m['pairs']} | {m['qa_faults']} | {m['mask_iou_median']:.3f} / "
                f"{m['mask_iou_p10']:.3f} | {_f(m['qa_fault_recall'], '.2f')} | {m['qa_false_reject_rate']:.3f} "
                f"({round(m['qa_false_reject_rate'] * m['qa_clean_pairs'])} of {m['qa_clean_pairs']}) | "
                f"{m['label_valid_rate']:.3f} (too small {fs.get('too_small', 0):.3f}, on covered "
                f"{fs.get('log_covered', 0):.3f}) | {_f(m['free_log_recall'], '.3f')} | "
                f"{time.perf_counter() - t:.0f} |",
                flush=True,
            )
            if "label_valid_by_kind" in m:
                print(
                    "|   by kind | "
                    + ", ".join(f"{k} {v:.3f}" for k, v in sorted(m["label_valid_by_kind"].items()))
                    + " | | | | | | | |",
                    flush=True,
                )
            if m["qa_fault_recall"] is not None:
                worst["recall"] = min(worst["recall"], m["qa_fault_recall"])
            worst["false"] = max(worst["false"], m["qa_false_reject_rate"])
            worst["iou"] = min(worst["iou"], m["mask_iou_median"])
            worst["valid"] = min(worst["valid"], m["label_valid_rate"])
    print()
    print("QA rule: faulty pairs only it rejects / clean pairs only it rejects, per sensor")
    for rule in REASONS:
        cells = " ".join(f"{s}={catches[s][rule]}/{falses[s][rule]}" for s in profiles)
        print(f"  {rule:<17} {cells}")
    print(
        f"worst recall={worst['recall']:.3f} worst false_rejects={worst['false']:.3f} "
        f"worst iou_median={worst['iou']:.3f} worst label_valid={worst['valid']:.3f}"
    )


if __name__ == "__main__":
    args, chosen, out_dir = [], [], None
    it = iter(sys.argv[1:])
    for a in it:
        if a == "--out":
            out_dir = next(it, None)
        elif a == "--profile":
            name = next(it, "")
            if name not in PROFILES:
                raise SystemExit(f"--profile {name!r}: not one of {', '.join(PROFILES)}")
            chosen.append(name)
        else:
            args.append(a)
    pos = [a for a in args if "=" not in a]
    main(
        *([int(pos[0])] if pos else []),
        *([float(pos[1])] if len(pos) > 1 else []),
        *pos[2:3],
        overrides=[a for a in args if "=" in a],
        profiles=tuple(chosen) or PROFILES,
        out=out_dir,
    )
