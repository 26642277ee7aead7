"""DVC stage `augment`: factor x random rotation/shift/crop/resize of QA-kept images -> data/augmented/."""

import shutil
import sys
from pathlib import Path

from tqdm import tqdm

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import ROOT, logger, params  # noqa: E402

from autograsp.augment import augment_jobs, write_shards  # noqa: E402
from autograsp.io.tables import read_table  # noqa: E402


def main() -> None:
    p = params()
    log = logger("augment")
    a = p["augment"]
    jobs = augment_jobs(read_table(ROOT / "data/frames.parquet"), read_table(ROOT / "data/pairs.parquet"),
                        read_table(ROOT / "data/qa.parquet"), read_table(ROOT / "data/grasps.parquet"),
                        read_table(ROOT / "data/manual.parquet"), ROOT, a["factor"])
    out = ROOT / "data/augmented"
    if out.exists():
        shutil.rmtree(out)
    cfg = dict(a, seed=p["seed"])
    with tqdm(total=len(jobs), desc="augment", unit="img", disable=None) as bar:
        counts = write_shards(jobs, cfg, out, workers=p["workers"], progress=bar.update)
    log.info("augmented images per split: %s", counts)


if __name__ == "__main__":
    main()
