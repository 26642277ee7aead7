"""Where the pipeline's files live (relative to the repository root), and what each stage reads and writes.

The stage scripts take every path from here; ``dvc.yaml`` lists the same files, and
``tests/test_dvc_deps.py`` fails when the two disagree, so a stage cannot read a file DVC does not know of.
``${...}`` entries are params (the raw recordings folder is ``ingest.raw_dir``; the simulator writes
``sim.out_dir``).
"""

from __future__ import annotations

RAW_SIM = "${sim.out_dir}"
RAW = "${ingest.raw_dir}"
FRAMES = "data/frames.parquet"
MANUAL = "data/manual.parquet"
INGEST_REPORT = "reports/ingest.json"
SIM_PREVIEW = "reports/sim/preview.png"
MASKS = "data/masks"
PAIRS = "data/pairs.parquet"
GRASPS = "data/grasps.parquet"
SPINES = "data/spines.parquet"
QA = "data/qa.parquet"
QA_PAGE = "reports/qa"
LABEL_FIGURES = "reports/figures/labels"
LABELS_REPORT = "reports/labels.json"
REJECTS = "qa/rejects.csv"
AUGMENTED = "data/augmented"
MODEL = "models/detector.pt"
CHECKPOINTS = "models/checkpoints"  # resume state: working files, not a DVC output
TRAIN_LIVE = "reports/train"
TRAIN_PLOTS = "reports/train/plots"
TRAIN_METRICS = "reports/train/metrics.json"
TRAIN_SUMMARY = "reports/train/summary.json"
TRAIN_TIMING = "reports/train/timing.json"  # wall-clock seconds: git-ignored, not hashed by DVC
FINAL_MODEL = "models/final.pt"  # what evaluate and trials use: detector.pt, fine-tuned when finetune.frames != 0
FINETUNE_REPORT = "reports/finetune.json"
EVAL_DIR = "data/eval"
METRICS = "reports/metrics.json"
VALID_CURVE = "reports/plots/valid_vs_threshold.csv"
PREDICTIONS_FIGURE = "reports/figures/predictions.png"
LOSS_FIGURE = "reports/figures/loss_curves.png"  # the dvc plots as PNGs (plots.py)
VALID_CURVE_FIGURE = "reports/figures/valid_vs_threshold.png"
TRIALS = "data/trials.parquet"
TRIALS_REPORT = "reports/trials.json"  # a metrics file of its own: dvc metrics diff shows it beside metrics.json
TRIALS_FIGURE = "reports/figures/trials.png"

#: stage -> (data it reads, files it writes), as dvc.yaml must list them (code deps are checked apart).
STAGE_IO: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "simulate": ((), (RAW_SIM, SIM_PREVIEW)),
    "ingest": ((RAW,), (FRAMES, MANUAL, INGEST_REPORT)),
    "masks": ((FRAMES, RAW), (MASKS, PAIRS)),
    "grasps": ((FRAMES, PAIRS, MASKS, RAW), (GRASPS, SPINES)),
    "qa": ((FRAMES, PAIRS, SPINES, GRASPS, MANUAL, MASKS, REJECTS, RAW), (QA, QA_PAGE, LABEL_FIGURES, LABELS_REPORT)),
    "augment": ((FRAMES, PAIRS, QA, GRASPS, MANUAL, RAW), (AUGMENTED,)),
    "train": ((AUGMENTED, FRAMES), (MODEL, TRAIN_PLOTS, TRAIN_METRICS, TRAIN_SUMMARY)),
    "finetune": ((MODEL, AUGMENTED), (FINAL_MODEL, FINETUNE_REPORT)),
    "evaluate": (
        (FINAL_MODEL, AUGMENTED, FRAMES, MANUAL, GRASPS, QA, RAW, TRAIN_PLOTS),
        (EVAL_DIR, PREDICTIONS_FIGURE, METRICS, VALID_CURVE, LOSS_FIGURE, VALID_CURVE_FIGURE),
    ),
    "trials": ((FINAL_MODEL, FRAMES, MANUAL, RAW), (TRIALS, TRIALS_REPORT, TRIALS_FIGURE)),
}
