"""DVC stage `qa`: checks with named reasons -> data/qa.parquet, reports/qa/, reports/labels.json, figures.

The verdicts are the labelling chain's step 3 (label/chain.py ``label_qa``, which ``autograsp label`` runs too).
Every output is written whatever QA keeps: with no train pair kept, reports/figures/labels/ is an empty folder,
and the log, labels.json (``train_kept``, ``train_reasons``) and the QA page's headline say so."""

import shutil

from _common import ROOT, logger, params, path

from autograsp import paths as P
from autograsp.io import schemas
from autograsp.io.tables import read_table, write_json, write_table
from autograsp.label.chain import label_qa
from autograsp.judge.label_quality import labels_metrics, summary_line
from autograsp.io.rejects import check_rejects, read_rejects
from autograsp.report.label_figures import pipeline_figures, qa_items
from autograsp.qa import kept_line, kept_summary
from autograsp.report.viz import write_qa_page


def main() -> None:
    p = params()
    log = logger("qa")
    frames = read_table(path(P.FRAMES), schemas.FRAMES)
    pairs = read_table(path(P.PAIRS), schemas.PAIRS)
    spines = read_table(path(P.SPINES), schemas.SPINES)
    grasps = read_table(path(P.GRASPS), schemas.GRASPS)
    manual = read_table(path(P.MANUAL), schemas.MANUAL)
    rejects = read_rejects(path(P.REJECTS))
    for pid in check_rejects(rejects, pairs["pair_id"]):
        log.warning("%s: pair %r is not a pair of this recording set (ignored)", P.REJECTS, pid)
    qa = label_qa(pairs, spines, p.qa, rejects, p.grasps.ablate)
    if p.grasps.ablate == "qa":
        log.info("grasps.ablate qa: the kept set is the true one (%d of %d)", qa["keep"].sum(), len(qa))
    write_table(path(P.QA), qa, schemas.QA)
    kept = kept_summary(pairs, qa, "train")
    metrics = labels_metrics(pairs, qa, grasps, manual, frames, ROOT, p.validity, p.qa.bad_iou)
    write_json(path(P.LABELS_REPORT), {**metrics, **kept})
    for d in (P.QA_PAGE, P.LABEL_FIGURES):
        if path(d).exists():
            shutil.rmtree(path(d))
    write_qa_page(path(P.QA_PAGE), qa_items(pairs, qa, grasps, ROOT), note=kept_line(kept))
    path(P.LABEL_FIGURES).mkdir(parents=True, exist_ok=True)  # the DVC output exists with no kept train pair
    pipeline_figures(pairs, qa, p.diff, p.refine, p.grasps, frames, ROOT, path(P.LABEL_FIGURES))
    (log.warning if kept["train_kept"] == 0 else log.info)("%s", kept_line(kept))
    log.info("%s", summary_line(metrics))


if __name__ == "__main__":
    main()
