"""DVC stage `masks`: removed-object masks from consecutive depth frames -> data/masks/, data/pairs.parquet."""

import shutil
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import ROOT, logger, params  # noqa: E402

from autograsp.io.tables import read_table, write_table  # noqa: E402
from autograsp.label.batch import compute_masks  # noqa: E402


def main() -> None:
    p = params()
    log = logger("masks")
    frames = read_table(ROOT / "data/frames.parquet")
    out = ROOT / "data/masks"
    if out.exists():
        shutil.rmtree(out)
    pairs = compute_masks(frames, ROOT, p["diff"], p["refine"], out, workers=p["workers"])
    for r in pairs[pairs["error"] != ""].itertuples():
        log.warning("pair %s not processed: %s", r.pair_id, r.error)
    write_table(ROOT / "data/pairs.parquet", pairs)
    log.info("%d pairs (%s), median truth IoU %.3f", len(pairs), p["diff"]["method"], pairs["truth_iou"].median())


if __name__ == "__main__":
    main()
