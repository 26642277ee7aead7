"""DVC stage `masks`: removed-object masks from consecutive depth frames -> data/masks/, data/pairs.parquet.

The labelling chain's step 1 (label/steps.py ``label_masks``, which ``autograsp label`` runs too)."""

import shutil

from _common import ROOT, logger, params, path

from autograsp import paths as P
from autograsp.io import schemas
from autograsp.io.tables import read_table, write_table
from autograsp.label.steps import label_masks


def main() -> None:
    p = params()
    log = logger("masks")
    frames = read_table(path(P.FRAMES), schemas.FRAMES)
    out = path(P.MASKS)
    if out.exists():
        shutil.rmtree(out)
    pairs = label_masks(frames, ROOT, p.diff, p.refine, out, workers=p.workers)
    for r in pairs[pairs["error"] != ""].itertuples():
        log.warning("pair %s not processed: %s", r.pair_id, r.error)
    write_table(path(P.PAIRS), pairs, schemas.PAIRS)
    log.info("%d pairs (%s), median truth IoU %.3f", len(pairs), p.diff.method, pairs["truth_iou"].median())


if __name__ == "__main__":
    main()
