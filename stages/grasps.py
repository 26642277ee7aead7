"""DVC stage `grasps`: spine + dense rectangles per mask -> data/grasps.parquet, data/spines.parquet.

With ``grasps.propagate`` each label is also given to the earlier frames where its log was provably free
(label/propagate.py, judged with the ``diff`` threshold); QA runs after this stage, so every pair's labels
propagate here and augment keeps the rows whose source pair QA kept."""

from _common import ROOT, logger, params, path

from autograsp import paths as P
from autograsp.io import schemas
from autograsp.io.tables import read_table, write_table
from autograsp.label.ablate import ablate_grasps
from autograsp.label.batch import compute_grasps
from autograsp.label.propagate import labels_per_frame, propagate_labels


def main() -> None:
    p = params()
    log = logger("grasps")
    frames = read_table(path(P.FRAMES), schemas.FRAMES)
    pairs = read_table(path(P.PAIRS), schemas.PAIRS)
    rects, spines = compute_grasps(pairs, frames, ROOT, p.grasps, workers=p.workers)
    n_pairs = rects["pair_id"].nunique()
    if p.grasps.ablate != "none":
        rects = ablate_grasps(rects, pairs, frames, ROOT, p.grasps.ablate, p.grasps.open_margin, p.grasps.per_object)
        log.info("grasps.ablate %s: that part of the labels comes from the simulation truth", p.grasps.ablate)
    if p.grasps.propagate:
        rects = propagate_labels(rects, pairs, frames, ROOT, p.diff, p.grasps.propagate_margin_m,
                                 p.grasps.propagate_noise_px, workers=p.workers)
    else:
        rects = rects.assign(removal_rank=0)
    write_table(path(P.GRASPS), rects, schemas.GRASPS)
    write_table(path(P.SPINES), spines, schemas.SPINES)
    per = labels_per_frame(rects) if len(rects) else None
    log.info("%d rectangles of %d pairs on %d frames (%.2f logs per frame)", len(rects), n_pairs,
             0 if per is None else len(per), 0.0 if per is None else per["logs"].mean())


if __name__ == "__main__":
    main()
