"""QA precision on a fault-heavy simulation: simulate, label and QA with every fault rate raised.

The default data has only a handful of injected faults (5 % per step each); this raises the rates
(default 0.12 each) on fresh train piles (another seed) so the recall per fault kind has some support.
Prints injected and rejected counts per fault kind, the recall and the false-reject rate.
Usage: python bench/qa_faults.py [rate] [piles]
"""

import sys
import tempfile
from pathlib import Path

import yaml

from autograsp.io.recording import scan_recordings
from autograsp.label.batch import compute_grasps, compute_masks
from autograsp.qa import fault_scores, qa_reasons
from autograsp.sim.pipeline import config_from_params
from autograsp.sim.record import simulate_sequence

ROOT = Path(__file__).resolve().parents[1]


def main(rate: float = 0.12, piles: int = 8) -> None:
    p = yaml.safe_load((ROOT / "params.yaml").read_text())
    sim = dict(p["sim"], faults={k: rate for k in p["sim"]["faults"]})
    cfg = config_from_params(sim, p["seed"] + 1000, "train")
    with tempfile.TemporaryDirectory() as tmp:
        raw = Path(tmp) / "raw"
        for i in range(piles):
            simulate_sequence(raw / "train" / f"f{i:02d}", cfg, "train", f"f{i:02d}", faults=True)
        frames = scan_recordings(raw, root=raw).frames
        pairs = compute_masks(frames, raw, p["diff"], p["refine"], Path(tmp) / "masks")
        _, spines = compute_grasps(pairs, frames, raw, p["grasps"])
        qa = qa_reasons(pairs, spines, p["qa"])
    df = pairs.merge(qa, on="pair_id")
    clean_rej = df[(df["truth_fault"] == "none") & (df["truth_iou"] >= p["qa"]["bad_iou"]) & ~df["keep"]]
    missed = df[(df["truth_fault"] != "none") & df["keep"]]
    s = fault_scores(pairs, qa, p["qa"]["bad_iou"])
    print(f"{len(pairs)} pairs from {piles} piles, fault rate {rate} per kind, diff.method={p['diff']['method']}")
    print(f"{'fault':>16} {'injected':>9} {'rejected':>9}")
    for k, v in sorted(s["qa_per_fault"].items()):
        print(f"{k:>16} {v['n']:>9} {v['rejected']:>9}")
    print(f"qa_fault_recall {s['qa_fault_recall']:.3f}, qa_false_reject_rate {s['qa_false_reject_rate']:.3f} "
          f"({s['qa_clean_pairs']} clean pairs; {s['qa_bad_mask_pairs']} no-fault pairs with a bad mask, "
          f"{s['qa_bad_mask_rejected']} rejected)")
    for r in clean_rej.itertuples():
        print(f"  false reject {r.pair_id}: {r.reasons} (mask IoU {r.truth_iou:.2f})")
    for r in missed.itertuples():
        print(f"  missed {r.truth_fault} {r.pair_id} (outside change {r.outside_change_share:.3f})")


if __name__ == "__main__":
    main(*(float(a) if i == 0 else int(a) for i, a in enumerate(sys.argv[1:])))
