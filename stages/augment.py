"""DVC stage `augment`: factor x random rotation/shift/crop/resize of QA-kept images -> data/augmented/ (train,
test; with augment.cleared_views > 0 also background: the cleared frames, no grasp)."""

import shutil

from tqdm import tqdm

from _common import ROOT, logger, params, path

from autograsp import paths as P
from autograsp.augment import augment_jobs, cleared_jobs, write_shards
from autograsp.io import schemas
from autograsp.io.tables import read_table


def main() -> None:
    p = params()
    log = logger("augment")
    frames = read_table(path(P.FRAMES), schemas.FRAMES)
    channel = "height" if p.model.input == "rgh" else "depth"
    jobs = augment_jobs(
        frames,
        read_table(path(P.PAIRS), schemas.PAIRS),
        read_table(path(P.QA), schemas.QA),
        read_table(path(P.GRASPS), schemas.GRASPS),
        read_table(path(P.MANUAL), schemas.MANUAL),
        ROOT,
        p.augment.factor,
        channel=channel,
    )
    jobs += cleared_jobs(frames, ROOT, p.augment.cleared_views, channel, log=log.warning)
    out = path(P.AUGMENTED)
    if out.exists():
        shutil.rmtree(out)
    with tqdm(total=len(jobs), desc="augment", unit="img", disable=None) as bar:
        counts = write_shards(jobs, p.augment, p.seed, out, workers=p.workers, progress=bar.update)
    out.mkdir(parents=True, exist_ok=True)  # the DVC output exists even when there is nothing to augment
    log.info("augmented images per split: %s", counts)
    for split, why in (
        ("train", "no train frame has an auto label of a QA-kept pair"),
        ("test", "no test frame (a test sequence with manual labels contributes its labelled frames)"),
    ):
        if not counts.get(split):
            log.warning("%s/%s: no images: %s", P.AUGMENTED, split, why)


if __name__ == "__main__":
    main()
