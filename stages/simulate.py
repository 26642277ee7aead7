"""DVC stage `simulate`: the embedded default data, pybullet log piles in the recording layout."""

import shutil
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import ROOT, logger, params  # noqa: E402

from autograsp.sim.pipeline import simulate_all  # noqa: E402


def main() -> None:
    p = params()
    log = logger("simulate")
    out = ROOT / p["sim"]["out_dir"]
    if out.exists():
        shutil.rmtree(out)
    summary = simulate_all(out, p["sim"], p["seed"], preview=ROOT / "reports/sim/preview.png", workers=p["workers"],
                           log=log.info)
    log.info("%d sequences, %d frames", len(summary), sum(s["frames"] for s in summary))


if __name__ == "__main__":
    main()
