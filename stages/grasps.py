"""DVC stage `grasps`: spine + dense rectangles per mask -> data/grasps.parquet, data/spines.parquet.

The labelling chain's step 2 (label/steps.py ``label_grasps``, which ``autograsp label`` runs too): with
``grasps.ablate`` one part swapped for the simulation truth (label/ablate.py), with ``grasps.propagate`` each
label also given to the earlier frames where its log was provably free (label/propagate.py, judged with the
``diff`` threshold); QA runs after this stage, so every pair's labels propagate here and augment keeps the
rows whose source pair QA kept."""

from _common import ROOT, logger, params, path

from autograsp import paths as P
from autograsp.io import schemas
from autograsp.io.tables import read_table, write_table
from autograsp.label.propagate import labels_per_frame
from autograsp.label.steps import label_grasps


def main() -> None:
    p = params()
    log = logger("grasps")
    frames = read_table(path(P.FRAMES), schemas.FRAMES)
    pairs = read_table(path(P.PAIRS), schemas.PAIRS)
    rects, spines = label_grasps(pairs, frames, ROOT, p.diff, p.grasps, workers=p.workers)
    n_pairs = rects["pair_id"].nunique()
    if p.grasps.ablate != "none":
        log.info("grasps.ablate %s: that part of the labels comes from the simulation truth", p.grasps.ablate)
    write_table(path(P.GRASPS), rects, schemas.GRASPS)
    write_table(path(P.SPINES), spines, schemas.SPINES)
    per = labels_per_frame(rects) if len(rects) else None
    log.info(
        "%d rectangles of %d pairs on %d frames (%.2f logs per frame)",
        len(rects),
        n_pairs,
        0 if per is None else len(per),
        0.0 if per is None else per["logs"].mean(),
    )


if __name__ == "__main__":
    main()
