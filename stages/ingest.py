"""DVC stage `ingest`: validate recordings -> data/frames.parquet, data/manual.parquet, reports/ingest.json."""

import sys

from _common import ROOT, logger, params, path

from autograsp import paths as P
from autograsp.io import schemas
from autograsp.io.recording import scan_recordings
from autograsp.io.tables import write_json, write_table


def main() -> None:
    p = params()
    log = logger("ingest")
    res = scan_recordings(path(P.RAW, p), root=ROOT)
    for s in res.skipped:
        log.warning("skipped %s: %s", s["sequence"], s["reason"])
    for w in res.warnings:
        log.warning("%s", w)
    if res.frames.empty:
        sys.exit(f"ingest: no usable sequence under {p.ingest.raw_dir} ({len(res.skipped)} skipped)")
    write_table(path(P.FRAMES), res.frames, schemas.FRAMES)
    write_table(path(P.MANUAL), res.manual, schemas.MANUAL)
    counts = res.frames.groupby("split").agg(sequences=("sequence", "nunique"), frames=("frame", "size"))
    write_json(
        path(P.INGEST_REPORT),
        {
            "sequences": int(res.frames.groupby(["split", "sequence"]).ngroups),
            "frames": int(len(res.frames)),
            "manual_rects": int(len(res.manual)),
            "per_split": {k: {c: int(v) for c, v in row.items()} for k, row in counts.iterrows()},
            "skipped": res.skipped,
            "warnings": res.warnings,
        },
    )
    log.info(
        "%d frames in %d sequences, %d skipped",
        len(res.frames),
        res.frames.groupby(["split", "sequence"]).ngroups,
        len(res.skipped),
    )


if __name__ == "__main__":
    main()
