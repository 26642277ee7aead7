"""DVC stage `grasps`: spine + dense rectangles per mask -> data/grasps.parquet, data/spines.parquet."""

from _common import ROOT, logger, params, path

from autograsp import paths as P
from autograsp.io import schemas
from autograsp.io.tables import read_table, write_table
from autograsp.label.batch import compute_grasps


def main() -> None:
    p = params()
    log = logger("grasps")
    frames = read_table(path(P.FRAMES), schemas.FRAMES)
    pairs = read_table(path(P.PAIRS), schemas.PAIRS)
    rects, spines = compute_grasps(pairs, frames, ROOT, p.grasps, workers=p.workers)
    write_table(path(P.GRASPS), rects, schemas.GRASPS)
    write_table(path(P.SPINES), spines, schemas.SPINES)
    log.info("%d rectangles on %d pairs", len(rects), rects["pair_id"].nunique())


if __name__ == "__main__":
    main()
