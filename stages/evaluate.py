"""DVC stage `evaluate`: the detector on the test frames -> reports/metrics.json, plots, figures."""

import torch

from _common import ROOT, logger, params, path

from autograsp import paths as P
from autograsp.augment import read_shards
from autograsp.evaluate import evaluate, predictions_figure
from autograsp.io import schemas
from autograsp.io.tables import read_table, write_json, write_table
from autograsp.model.predict import Detector


def main() -> None:
    p = params()
    log = logger("evaluate")
    torch.set_num_threads(p.train.threads)
    det = Detector.load(path(P.MODEL))
    test = read_shards(path(P.AUGMENTED) / "test")
    frames = read_table(path(P.FRAMES), schemas.FRAMES)
    manual = read_table(path(P.MANUAL), schemas.MANUAL)
    metrics, chosen, curve = evaluate(det, test, frames, manual, ROOT, p.evaluate, p.validity, p.train.labels)
    write_json(path(P.METRICS), metrics)
    write_table(path(P.EVAL_DIR) / "candidates.parquet", chosen)
    path(P.VALID_CURVE).parent.mkdir(parents=True, exist_ok=True)
    curve.to_csv(path(P.VALID_CURVE), index=False, float_format="%.6g")
    predictions_figure(path(P.PREDICTIONS_FIGURE), chosen, test, frames, ROOT)
    log.info("valid rate %.3f over %d candidates on %d test images; rect top-1 %.3f, precision %.3f",
             metrics["valid_rate"], metrics["n_candidates"], metrics["n_test_images"],
             metrics["rect_top1_accuracy"], metrics["rect_precision"])


if __name__ == "__main__":
    main()
