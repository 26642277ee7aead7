"""DVC stage `qa`: checks with named reasons -> data/qa.parquet, reports/qa/, reports/labels.json, figures."""

import shutil
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import ROOT, logger, params  # noqa: E402

from autograsp.io.tables import read_table, write_json, write_table  # noqa: E402
from autograsp.labelling_report import labels_metrics, pipeline_figures, qa_items  # noqa: E402
from autograsp.qa import qa_reasons, read_rejects  # noqa: E402
from autograsp.viz import write_qa_page  # noqa: E402


def main() -> None:
    p = params()
    log = logger("qa")
    frames = read_table(ROOT / "data/frames.parquet")
    pairs = read_table(ROOT / "data/pairs.parquet")
    spines = read_table(ROOT / "data/spines.parquet")
    grasps = read_table(ROOT / "data/grasps.parquet")
    manual = read_table(ROOT / "data/manual.parquet")
    qa = qa_reasons(pairs, spines, p["qa"], read_rejects(ROOT / p["qa"]["rejects_csv"]))
    write_table(ROOT / "data/qa.parquet", qa)
    metrics = labels_metrics(pairs, qa, grasps, manual, frames, ROOT, p["evaluate"], p["qa"]["bad_iou"])
    write_json(ROOT / "reports/labels.json", metrics)
    for d in ("reports/qa", "reports/figures/labels"):
        if (ROOT / d).exists():
            shutil.rmtree(ROOT / d)
    write_qa_page(ROOT / "reports/qa", qa_items(pairs, qa, grasps, ROOT))
    pipeline_figures(pairs, qa, p["diff"], p["refine"], p["grasps"], frames, ROOT, ROOT / "reports/figures/labels")
    log.info("kept %d of %d pairs; mask IoU median %.3f; label valid rate %.3f; fault recall %.2f, "
             "false rejects %.3f", metrics["kept"], metrics["pairs"], metrics["mask_iou_median"],
             metrics["label_valid_rate"], metrics["qa_fault_recall"], metrics["qa_false_reject_rate"])


if __name__ == "__main__":
    main()
