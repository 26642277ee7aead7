"""DVC stage `evaluate`: the detector on the test frames -> reports/metrics.json, plots, figures (the dvc
plots also as PNGs: the training losses and the valid rate against the score threshold).

On a real recording (no simulation truth, perhaps no manual label) metrics.json still holds what can be
measured (candidates per image, scores, the agreement with the test frames' QA-kept auto labels) and
``null`` with a ``<key>_reason`` for the rest; with no test image at all it says so and writes every output."""

import torch

from _common import ROOT, logger, params, path

from autograsp import paths as P
from autograsp.augment import read_shards
from autograsp.evaluate import evaluate, kept_auto_rects, predictions_figure
from autograsp.io import schemas
from autograsp.io.atomic import atomic_path
from autograsp.io.tables import read_table, write_json, write_table
from autograsp.model.predict import Detector
from autograsp.report.plots import loss_curves_figure, read_dvclive_tsvs, valid_curve_figure


def _num(v) -> str:
    return "null" if v is None else f"{v:.3f}"


def main() -> None:
    p = params()
    log = logger("evaluate")
    torch.set_num_threads(p.train.threads)
    det = Detector.load(path(P.FINAL_MODEL))
    test_dir = path(P.AUGMENTED) / "test"
    if any(test_dir.glob("shard-*.parquet")):
        test = read_shards(test_dir)
    else:
        test = schemas.SHARD.empty_table().to_pandas()
        log.warning(
            "%s: no test images (no test frame was augmented): metrics say so, figures are empty", P.AUGMENTED + "/test"
        )
    frames = read_table(path(P.FRAMES), schemas.FRAMES)
    manual = read_table(path(P.MANUAL), schemas.MANUAL)
    auto = kept_auto_rects(read_table(path(P.GRASPS), schemas.GRASPS), read_table(path(P.QA), schemas.QA))
    source = (
        p.train.labels
        if p.finetune.frames == 0
        else f"{p.train.labels}, fine-tuned on {'all' if p.finetune.frames < 0 else p.finetune.frames} manual frames"
    )
    metrics, chosen, curve = evaluate(
        det,
        test,
        frames,
        manual,
        ROOT,
        p.evaluate,
        p.validity,
        source,
        p.sim.jaw_width_m,
        p.sim.manual_open_factor,
        p.seed,
        auto=auto,
    )
    write_json(path(P.METRICS), metrics)
    write_table(path(P.EVAL_DIR) / "candidates.parquet", chosen.drop(columns=["match_auto"]), schemas.CANDIDATES)
    with atomic_path(path(P.VALID_CURVE)) as tmp:
        curve.to_csv(tmp, index=False, float_format="%.6g")
    predictions_figure(path(P.PREDICTIONS_FIGURE), chosen, test, frames, ROOT)
    loss_curves_figure(path(P.LOSS_FIGURE), read_dvclive_tsvs(path(P.TRAIN_PLOTS)))
    valid_curve_figure(path(P.VALID_CURVE_FIGURE), curve, det.settings.score_threshold)
    m = metrics
    log.info(
        "%d candidates on %d test images (%s per image, median score %s)",
        m["n_candidates"],
        m["n_test_images"],
        _num(m["candidates_per_image"]),
        _num(m["score_p50"]),
    )
    for key, what in (
        ("valid_rate", "valid rate"),
        ("rect_top1_accuracy", "rect top-1 vs manual labels"),
        ("rect_top1_accuracy_free", "rect top-1 vs every free log"),
        ("auto_agreement_top1", "top-1 agreement with the QA-kept auto labels"),
    ):
        if m[key] is None:
            log.info("%s: null (%s)", what, m[f"{key}_reason"])
        else:
            log.info("%s %.3f [%s, %s]", what, m[key], *map(_num, m[f"{key}_ci"] or (None, None)))


if __name__ == "__main__":
    main()
