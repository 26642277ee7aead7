"""DVC stage `grasps`: spine + dense rectangles per mask -> data/grasps.parquet, data/spines.parquet."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import ROOT, logger, params  # noqa: E402

from autograsp.io.tables import read_table, write_table  # noqa: E402
from autograsp.label.batch import compute_grasps  # noqa: E402


def main() -> None:
    p = params()
    log = logger("grasps")
    frames = read_table(ROOT / "data/frames.parquet")
    pairs = read_table(ROOT / "data/pairs.parquet")
    rects, spines = compute_grasps(pairs, frames, ROOT, p["grasps"], workers=p["workers"])
    write_table(ROOT / "data/grasps.parquet", rects)
    write_table(ROOT / "data/spines.parquet", spines)
    log.info("%d rectangles on %d pairs", len(rects), rects["pair_id"].nunique())


if __name__ == "__main__":
    main()
