"""DVC stage `ingest`: validate recordings -> data/frames.parquet, data/manual.parquet, reports/ingest.json."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import ROOT, logger, params  # noqa: E402

from autograsp.io.recording import scan_recordings  # noqa: E402
from autograsp.io.tables import write_json, write_table  # noqa: E402


def main() -> None:
    p = params()
    log = logger("ingest")
    res = scan_recordings(ROOT / p["ingest"]["raw_dir"], root=ROOT)
    for s in res.skipped:
        log.warning("skipped %s: %s", s["sequence"], s["reason"])
    for w in res.warnings:
        log.warning("%s", w)
    if res.frames.empty:
        sys.exit(f"ingest: no usable sequence under {p['ingest']['raw_dir']} ({len(res.skipped)} skipped)")
    write_table(ROOT / "data/frames.parquet", res.frames)
    write_table(ROOT / "data/manual.parquet", res.manual)
    counts = res.frames.groupby("split").agg(sequences=("sequence", "nunique"), frames=("frame", "size"))
    write_json(ROOT / "reports/ingest.json", {
        "sequences": int(res.frames.groupby(["split", "sequence"]).ngroups),
        "frames": int(len(res.frames)),
        "manual_rects": int(len(res.manual)),
        "per_split": {k: {c: int(v) for c, v in row.items()} for k, row in counts.iterrows()},
        "skipped": res.skipped,
        "warnings": res.warnings,
    })
    log.info("%d frames in %d sequences, %d skipped", len(res.frames),
             res.frames.groupby(["split", "sequence"]).ngroups, len(res.skipped))


if __name__ == "__main__":
    main()
