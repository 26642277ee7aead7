"""DVC stage `evaluate`: the detector on the test frames -> reports/metrics.json, plots, figures (the dvc
plots also as PNGs: the training losses and the valid rate against the score threshold)."""

import torch

from _common import ROOT, logger, params, path

from autograsp import paths as P
from autograsp.augment import read_shards
from autograsp.evaluate import evaluate, predictions_figure
from autograsp.io import schemas
from autograsp.io.tables import read_table, write_json, write_table
from autograsp.model.predict import Detector
from autograsp.plots import loss_curves_figure, read_dvclive_tsvs, valid_curve_figure


def main() -> None:
    p = params()
    log = logger("evaluate")
    torch.set_num_threads(p.train.threads)
    det = Detector.load(path(P.FINAL_MODEL))
    test = read_shards(path(P.AUGMENTED) / "test")
    frames = read_table(path(P.FRAMES), schemas.FRAMES)
    manual = read_table(path(P.MANUAL), schemas.MANUAL)
    source = p.train.labels if p.finetune.frames == 0 else \
        f"{p.train.labels}, fine-tuned on {'all' if p.finetune.frames < 0 else p.finetune.frames} manual frames"
    metrics, chosen, curve = evaluate(det, test, frames, manual, ROOT, p.evaluate, p.validity, source,
                                      p.sim.jaw_width_m, p.sim.manual_open_factor, p.seed)
    write_json(path(P.METRICS), metrics)
    write_table(path(P.EVAL_DIR) / "candidates.parquet", chosen, schemas.CANDIDATES)
    path(P.VALID_CURVE).parent.mkdir(parents=True, exist_ok=True)
    tmp = path(P.VALID_CURVE).with_name(".valid_vs_threshold.csv.tmp")
    curve.to_csv(tmp, index=False, float_format="%.6g")
    tmp.replace(path(P.VALID_CURVE))
    predictions_figure(path(P.PREDICTIONS_FIGURE), chosen, test, frames, ROOT)
    loss_curves_figure(path(P.LOSS_FIGURE), read_dvclive_tsvs(path(P.TRAIN_PLOTS)))
    valid_curve_figure(path(P.VALID_CURVE_FIGURE), curve, p.evaluate.score_threshold)
    log.info("valid rate %.3f [%.3f, %.3f] over %d candidates on %d test images; rect top-1 %.3f, precision %.3f; "
             "against every free log: top-1 %.3f, precision %.3f", metrics["valid_rate"], *metrics["valid_rate_ci"],
             metrics["n_candidates"], metrics["n_test_images"], metrics["rect_top1_accuracy"],
             metrics["rect_precision"], metrics["rect_top1_accuracy_free"], metrics["rect_precision_free"])


if __name__ == "__main__":
    main()
