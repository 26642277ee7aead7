"""DVC stage `evaluate`: the detector on the test frames -> reports/metrics.json, plots, figures."""

import sys
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import ROOT, logger, params  # noqa: E402

from autograsp.augment import read_shards  # noqa: E402
from autograsp.evaluate import evaluate, predictions_figure  # noqa: E402
from autograsp.io.tables import read_table, write_json, write_table  # noqa: E402
from autograsp.model.predict import Detector  # noqa: E402


def main() -> None:
    p = params()
    log = logger("evaluate")
    torch.set_num_threads(int(p["train"]["threads"]))
    det = Detector.load(ROOT / "models/detector.pt")
    test = read_shards(ROOT / "data/augmented/test")
    frames = read_table(ROOT / "data/frames.parquet")
    manual = read_table(ROOT / "data/manual.parquet")
    metrics, chosen, curve = evaluate(det, test, frames, manual, ROOT, p["evaluate"], p["train"]["labels"])
    write_json(ROOT / "reports/metrics.json", metrics)
    write_table(ROOT / "data/eval/candidates.parquet", chosen)
    (ROOT / "reports/plots").mkdir(parents=True, exist_ok=True)
    curve.to_csv(ROOT / "reports/plots/valid_vs_threshold.csv", index=False, float_format="%.6g")
    predictions_figure(ROOT / "reports/figures/predictions.png", chosen, test, frames, ROOT)
    log.info("valid rate %.3f over %d candidates on %d test images; rect top-1 %.3f, precision %.3f",
             metrics["valid_rate"], metrics["n_candidates"], metrics["n_test_images"],
             metrics["rect_top1_accuracy"], metrics["rect_precision"])


if __name__ == "__main__":
    main()
