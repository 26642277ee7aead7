"""DVC stage `simulate`: the embedded default data, pybullet log piles in the recording layout."""

import shutil

from _common import logger, params, path

from autograsp import paths as P
from autograsp.sim.pipeline import simulate_all


def main() -> None:
    p = params()
    log = logger("simulate")
    out = path(P.RAW_SIM, p)
    if out.exists():
        shutil.rmtree(out)
    summary = simulate_all(out, p.sim, p.seed, preview=path(P.SIM_PREVIEW), workers=p.workers, log=log.info)
    log.info("%d sequences, %d frames", len(summary), sum(s["frames"] for s in summary))


if __name__ == "__main__":
    main()
