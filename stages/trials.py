"""DVC stage `trials`: grasps executed by a simulated gripper on the rebuilt test scenes -> data/trials.parquet,
reports/trials.json (its own metrics file: grasp_success_rate, clearance_rate, oracle / naive rates, failure
shares; `dvc metrics diff` lists it beside reports/metrics.json), reports/figures/trials.png.

The scenes are rebuilt from simulation truth: on a real recording (truth/ absent) no trial runs, and the
stage says so and still writes an empty table, null rates each with a ``<key>_reason``, a "no trials" figure."""

import torch

from _common import ROOT, logger, params, path

from autograsp import paths as P
from autograsp.io import schemas
from autograsp.io.tables import read_table, write_table
from autograsp.model.predict import Detector
from autograsp.trials import run_trials, trials_figure, write_summary_json


def main() -> None:
    p = params()
    log = logger("trials")
    torch.set_num_threads(p.trials.threads)
    det = Detector.load(path(P.FINAL_MODEL))
    frames = read_table(path(P.FRAMES), schemas.FRAMES)
    manual = read_table(path(P.MANUAL), schemas.MANUAL)
    table, summary, figure = run_trials(
        frames,
        manual,
        ROOT,
        p.trials,
        p.seed,
        det,
        log=log.info,
        detector_path=path(P.FINAL_MODEL),
        workers=p.trials.workers,
    )
    write_table(path(P.TRIALS), table, schemas.TRIAL_OUTCOMES)
    write_summary_json(path(P.TRIALS_REPORT), summary)
    trials_figure(path(P.TRIALS_FIGURE), figure)
    if summary["n_trials"]:
        log.info(
            "%d trials on %d frames: detector %s, oracle %s, naive %s",
            summary["n_trials"],
            summary["n_frames"],
            summary["grasp_success_rate"],
            summary["oracle_success_rate"],
            summary["naive_success_rate"],
        )
    else:
        log.info("no frame trials: %s", summary["grasp_success_rate_reason"])
    if summary["clearance_rate"] is None:
        log.info("no clearance rate: %s", summary["clearance_rate_reason"])
    else:
        log.info("clearance %.3f over %d piles", summary["clearance_rate"], summary["n_piles"])


if __name__ == "__main__":
    main()
